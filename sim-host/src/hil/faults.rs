//! Scripted faults for `sim-host run --faults FILE` (docs/bench-features.md), and the watch
//! on what the board did (its status flags as they changed).
//!
//! The TOML file is parsed and checked before the flight into a [`FaultSchedule`] of at most
//! [`MAX_FAULTS`] entries; the physics thread then only calls its methods, which never
//! allocate, lock or block: each tick [`FaultSchedule::update`] starts and ends faults on the
//! run time or on flight and board events, and the hooks apply the active ones to the sensor
//! sample, the fin commands, the frames sent and the answers received.
use super::session::Arrived;
use crate::model::sim::{EventKind, Flight};
use crate::sensors::SensorSample;
use protocol::status;
use serde::Deserialize;

/// The most faults one file may script (the schedule is a fixed array).
pub const MAX_FAULTS: usize = 32;
/// Commands an added latency can hold at once.
const DELAY_SLOTS: usize = 256;
/// Board events remembered.
pub const MAX_BOARD_EVENTS: usize = 256;

/// What a fault does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// One fin stops moving: held at `angle_deg`, or where the actuator was when it stuck.
    StuckFin,
    /// A sensor repeats its last reading.
    SensorFreeze,
    /// A sensor delivers no samples (the frames' `fresh` bit stays clear).
    SensorDropout,
    /// A sensor's readings clipped into `range`.
    SensorSaturation,
    /// Gaussian noise of `sigma` added to every sample.
    SensorNoise,
    /// A constant `bias` added to every sample (a step).
    SensorBias,
    /// The link is cut: frames are not sent (`to_board`), answers are lost (`to_host`), or both.
    LinkOutage,
    /// One bit of the checksum flipped in every `every_n`-th frame sent (`to_board`) or byte
    /// chunk received (`to_host`).
    CorruptBytes,
    /// The board's answers take effect `latency_ms` later (in simulation time).
    AddedLatency,
}

/// Which sensor a sensor fault hits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorId {
    Accel,
    Gyro,
    Mag,
    Baro,
}

/// Which way a link fault acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    #[default]
    Both,
    ToBoard,
    ToHost,
}

/// What starts a fault: a flight event, or a board event seen in its status flags. Written
/// in the file as the event's name (`apogee`, ..., `launch_detected`, `deploy_commanded`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trigger {
    Flight(EventKind),
    /// The first answer with LAUNCHED.
    LaunchDetected,
    /// The first answer with DEPLOY.
    DeployCommanded,
}

impl Trigger {
    /// Every name `at_event` accepts: the flight events' names, then the board's.
    pub const NAMES: [&'static str; EventKind::ALL.len() + 2] = {
        let mut names = ["launch_detected"; EventKind::ALL.len() + 2];
        let mut i = 0;
        while i < EventKind::ALL.len() {
            names[i] = EventKind::ALL[i].name();
            i += 1;
        }
        names[i + 1] = "deploy_commanded";
        names
    };

    pub fn name(&self) -> &'static str {
        match self {
            Trigger::Flight(k) => k.name(),
            Trigger::LaunchDetected => "launch_detected",
            Trigger::DeployCommanded => "deploy_commanded",
        }
    }

    pub fn from_name(name: &str) -> Option<Trigger> {
        match name {
            "launch_detected" => Some(Trigger::LaunchDetected),
            "deploy_commanded" => Some(Trigger::DeployCommanded),
            _ => EventKind::ALL
                .iter()
                .find(|k| k.name() == name)
                .map(|k| Trigger::Flight(*k)),
        }
    }
}

impl<'de> Deserialize<'de> for Trigger {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        const NAMES: &[&str] = &Trigger::NAMES;
        let s = String::deserialize(d)?;
        Trigger::from_name(&s).ok_or_else(|| serde::de::Error::unknown_variant(&s, NAMES))
    }
}

impl serde::Serialize for Trigger {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// One `[[fault]]` as written.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultConfig {
    #[serde(default)]
    pub name: Option<String>,
    pub kind: FaultKind,
    /// Start at this run time, s (exclusive with `at_event`).
    #[serde(default)]
    pub at_s: Option<f64>,
    /// Start at this event plus `offset_s`.
    #[serde(default)]
    pub at_event: Option<Trigger>,
    #[serde(default)]
    pub offset_s: f64,
    /// How long it lasts, s (default: to the end of the run).
    #[serde(default)]
    pub duration_s: Option<f64>,
    #[serde(default)]
    pub sensor: Option<SensorId>,
    /// Stuck fin: "A", "B", "C" or "D".
    #[serde(default)]
    pub fin: Option<String>,
    #[serde(default)]
    pub angle_deg: Option<f64>,
    /// Saturation: [min, max] in the sensor's units (m/s^2, rad/s, uT, Pa).
    #[serde(default)]
    pub range: Option<[f64; 2]>,
    /// Noise: standard deviation, sensor units.
    #[serde(default)]
    pub sigma: Option<f64>,
    /// Bias step, sensor units (every axis).
    #[serde(default)]
    pub bias: Option<f64>,
    #[serde(default)]
    pub direction: Direction,
    /// Corrupt bytes: every n-th frame or chunk (default 1).
    #[serde(default)]
    pub every_n: Option<u64>,
    #[serde(default)]
    pub latency_ms: Option<f64>,
    /// Seed of the noise burst's generator (default 1).
    #[serde(default)]
    pub seed: Option<u64>,
}

/// The file: `[[fault]]` tables.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultsFile {
    #[serde(default)]
    pub fault: Vec<FaultConfig>,
}

/// What a checked fault does, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    StuckFin {
        fin: usize,
        angle_rad: Option<f64>,
    },
    Sensor {
        sensor: SensorId,
        effect: SensorEffect,
    },
    Outage(Direction),
    Corrupt {
        direction: Direction,
        every_n: u64,
    },
    Latency {
        latency_s: f64,
    },
}

/// A sensor fault's effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorEffect {
    Freeze,
    Dropout,
    Saturate { min: f64, max: f64 },
    Noise { sigma: f64 },
    Bias { bias: f64 },
}

/// When a fault starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    At(f64),
    After(Trigger, f64),
}

/// One scheduled fault and what happened to it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    pub name: [u8; 48],
    pub name_len: usize,
    pub kind: FaultKind,
    pub action: Action,
    pub start: Start,
    pub duration_s: f64,
    /// Run time it started and ended (None: not yet / still on).
    pub started_s: Option<f64>,
    pub ended_s: Option<f64>,
    /// Frames not sent, answers dropped or delayed, frames or chunks corrupted.
    pub hits: u64,
    /// Freeze: the held reading; stuck fin: the held angle.
    held: [f64; 3],
    held_set: bool,
    rng: u64,
}

impl Fault {
    pub fn name(&self) -> &str {
        std::str::from_utf8(&self.name[..self.name_len]).unwrap_or("")
    }
    fn active(&self) -> bool {
        self.started_s.is_some() && self.ended_s.is_none()
    }
}

/// A board event: a status flag that changed in the answers applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoardEventKind {
    LaunchDetected,
    FailsafeEntered,
    FailsafeLeft,
    ClosedLoopOn,
    ClosedLoopOff,
    DeployCommanded,
}

/// The board's status as the host saw it change: fixed capacity, no allocation.
#[derive(Clone, Copy, Debug)]
pub struct BoardWatch {
    last: Option<u8>,
    events: [(f64, BoardEventKind); MAX_BOARD_EVENTS],
    n: usize,
    /// Events that did not fit.
    pub overflow: u64,
    pub launch_detected_s: Option<f64>,
    pub deploy_commanded_s: Option<f64>,
}

impl Default for BoardWatch {
    fn default() -> Self {
        BoardWatch {
            last: None,
            events: [(0.0, BoardEventKind::LaunchDetected); MAX_BOARD_EVENTS],
            n: 0,
            overflow: 0,
            launch_detected_s: None,
            deploy_commanded_s: None,
        }
    }
}

impl BoardWatch {
    fn push(&mut self, t_s: f64, k: BoardEventKind) {
        if self.n < MAX_BOARD_EVENTS {
            self.events[self.n] = (t_s, k);
            self.n += 1;
        } else {
            self.overflow += 1;
        }
    }

    /// Note the flags of an answer applied at run time `t_s`.
    pub fn observe(&mut self, t_s: f64, flags: u8) {
        let last = self.last.unwrap_or(0);
        let rose = |bit: u8| flags & bit != 0 && last & bit == 0;
        let fell = |bit: u8| flags & bit == 0 && last & bit != 0;
        if rose(status::LAUNCHED) {
            self.push(t_s, BoardEventKind::LaunchDetected);
            self.launch_detected_s.get_or_insert(t_s);
        }
        if rose(status::FAILSAFE) {
            self.push(t_s, BoardEventKind::FailsafeEntered);
        }
        if fell(status::FAILSAFE) {
            self.push(t_s, BoardEventKind::FailsafeLeft);
        }
        if rose(status::CLOSED_LOOP) {
            self.push(t_s, BoardEventKind::ClosedLoopOn);
        }
        if fell(status::CLOSED_LOOP) {
            self.push(t_s, BoardEventKind::ClosedLoopOff);
        }
        if rose(status::DEPLOY) {
            self.push(t_s, BoardEventKind::DeployCommanded);
            self.deploy_commanded_s.get_or_insert(t_s);
        }
        self.last = Some(flags);
    }

    pub fn events(&self) -> &[(f64, BoardEventKind)] {
        &self.events[..self.n]
    }
}

/// The checked faults of a run, and the commands an added latency holds back.
#[derive(Clone, Debug)]
pub struct FaultSchedule {
    faults: [Option<Fault>; MAX_FAULTS],
    n: usize,
    delayed: [Option<(f64, Arrived)>; DELAY_SLOTS],
    /// Commands an added latency could not hold (applied at once).
    pub delay_overflow: u64,
    frames_sent: u64,
}

impl Default for FaultSchedule {
    fn default() -> Self {
        FaultSchedule {
            faults: [None; MAX_FAULTS],
            n: 0,
            delayed: [None; DELAY_SLOTS],
            delay_overflow: 0,
            frames_sent: 0,
        }
    }
}

/// A standard normal draw (xorshift64* and Box-Muller; no allocation).
fn gauss(state: &mut u64) -> f64 {
    let mut next = || {
        let mut x = *state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        *state = x;
        ((x.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let (u1, u2) = (next(), next());
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl FaultSchedule {
    /// Parse and check a faults file; errors name the file, the fault (its index and name)
    /// and the key.
    pub fn from_toml(text: &str, file: &str) -> Result<FaultSchedule, String> {
        let parsed: FaultsFile = toml::from_str(text).map_err(|e| {
            match crate::model::vehicle::toml_error(text, &e) {
                (k, r) if k.is_empty() => format!("{file}: {r}"),
                (k, r) => format!("{file}: key `{k}`: {r}"),
            }
        })?;
        if parsed.fault.len() > MAX_FAULTS {
            return Err(format!(
                "{file}: {} faults, at most {MAX_FAULTS}",
                parsed.fault.len()
            ));
        }
        let mut s = FaultSchedule::default();
        for (i, c) in parsed.fault.iter().enumerate() {
            let f = check(c).map_err(|e| {
                let n = c
                    .name
                    .as_deref()
                    .map(|n| format!(" ({n})"))
                    .unwrap_or_default();
                format!("{file}: fault[{i}]{n}: key `{e}")
            })?;
            s.faults[s.n] = Some(f);
            s.n += 1;
        }
        Ok(s)
    }

    /// Whether there is any fault.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn faults(&self) -> impl Iterator<Item = &Fault> {
        self.faults[..self.n].iter().flatten()
    }

    /// Bit i set while fault i is active.
    pub fn active_mask(&self) -> u32 {
        let mut m = 0;
        for (i, f) in self.faults[..self.n].iter().enumerate() {
            if f.is_some_and(|f| f.active()) {
                m |= 1 << i;
            }
        }
        m
    }

    /// Start and end faults at run time `t_s` (the tick's start), given the flight's events
    /// and the board's. Returns true when any fault is active.
    pub fn update(&mut self, t_s: f64, flight: &Flight, board: &BoardWatch) -> bool {
        let mut any = false;
        for f in self.faults[..self.n].iter_mut().flatten() {
            if f.started_s.is_none() {
                let at = match f.start {
                    Start::At(t) => Some(t),
                    Start::After(trig, off) => {
                        let t0 = match trig {
                            Trigger::LaunchDetected => board.launch_detected_s,
                            Trigger::DeployCommanded => board.deploy_commanded_s,
                            Trigger::Flight(k) => flight.event_time(k),
                        };
                        t0.map(|t| t + off)
                    }
                };
                if at.is_some_and(|a| t_s >= a) {
                    f.started_s = Some(t_s);
                    if let Action::StuckFin { fin, angle_rad } = f.action {
                        f.held[0] = angle_rad.unwrap_or(flight.actuators.delta_rad[fin]);
                        f.held_set = true;
                    }
                }
            }
            if let Some(s) = f.started_s {
                if f.ended_s.is_none() && t_s >= s + f.duration_s {
                    f.ended_s = Some(t_s);
                }
            }
            any |= f.active();
        }
        any
    }

    /// Apply the active sensor faults to one tick's sample.
    pub fn sensor(&mut self, s: &mut SensorSample) {
        for f in self.faults[..self.n].iter_mut().flatten() {
            if !f.active() {
                continue;
            }
            let Action::Sensor { sensor, effect } = f.action else {
                continue;
            };
            // The sensor's slot as up to three numbers (baro: pressure only).
            let (slot, n): (&mut Option<[f64; 3]>, usize) = match sensor {
                SensorId::Accel => (&mut s.accel_mps2, 3),
                SensorId::Gyro => (&mut s.gyro_radps, 3),
                SensorId::Mag => (&mut s.mag_ut, 3),
                SensorId::Baro => {
                    let mut v = s.pressure_pa.map(|p| [p, 0.0, 0.0]);
                    let fresh = v.is_some();
                    apply_effect(f, effect, &mut v, 1);
                    s.pressure_pa = v.map(|a| a[0]);
                    if s.pressure_pa.is_none() {
                        s.temperature_c = None;
                    } else if !fresh {
                        s.temperature_c = s.temperature_c.or(Some(15.0));
                    }
                    continue;
                }
            };
            apply_effect(f, effect, slot, n);
        }
    }

    /// The fin commands with the stuck fins held.
    pub fn fins(&mut self, fin_rad: &mut [f64; 4]) {
        for f in self.faults[..self.n].iter_mut().flatten() {
            if let (true, Action::StuckFin { fin, .. }) = (f.active(), f.action) {
                fin_rad[fin] = f.held[0];
                f.hits += 1;
            }
        }
    }

    /// Whether the next frame goes out, and whether one of its bits is to be flipped.
    pub fn frame_out(&mut self) -> (bool, bool) {
        self.frames_sent += 1;
        let (mut send, mut corrupt) = (true, false);
        let k = self.frames_sent;
        for f in self.faults[..self.n].iter_mut().flatten() {
            if !f.active() {
                continue;
            }
            match f.action {
                Action::Outage(Direction::Both | Direction::ToBoard) => {
                    send = false;
                    f.hits += 1;
                }
                Action::Corrupt {
                    direction: Direction::Both | Direction::ToBoard,
                    every_n,
                } if k.is_multiple_of(every_n) => {
                    corrupt = true;
                    f.hits += 1;
                }
                _ => {}
            }
        }
        (send, corrupt && send)
    }

    /// The active to-host `corrupt_bytes` fault's `every_n` (0: none): the link's receiver
    /// flips a bit in every n-th byte chunk it reads while it is set.
    pub fn rx_corrupt_every(&self) -> u64 {
        self.faults()
            .filter(|f| f.active())
            .find_map(|f| match f.action {
                Action::Corrupt {
                    direction: Direction::Both | Direction::ToHost,
                    every_n,
                } => Some(every_n),
                _ => None,
            })
            .unwrap_or(0)
    }

    /// Whether an active outage takes the board's answers (so lockstep must not wait).
    pub fn drops_answers(&self) -> bool {
        self.faults().any(|f| {
            f.active()
                && matches!(
                    f.action,
                    Action::Outage(Direction::Both | Direction::ToHost)
                )
        })
    }

    /// An answer arrived at run time `t_s`: None when a fault takes it (lost in an outage, or
    /// held back by an added latency: [`FaultSchedule::due`] gives it back later).
    pub fn command_in(&mut self, t_s: f64, a: Arrived) -> Option<Arrived> {
        let mut latency = 0.0f64;
        for f in self.faults[..self.n].iter_mut().flatten() {
            if !f.active() {
                continue;
            }
            match f.action {
                Action::Outage(Direction::Both | Direction::ToHost) => {
                    f.hits += 1;
                    return None;
                }
                Action::Latency { latency_s } => {
                    latency = latency.max(latency_s);
                    f.hits += 1;
                }
                _ => {}
            }
        }
        if latency <= 0.0 {
            return Some(a);
        }
        match self.delayed.iter_mut().find(|d| d.is_none()) {
            Some(slot) => {
                *slot = Some((t_s + latency, a));
                None
            }
            None => {
                self.delay_overflow += 1;
                Some(a)
            }
        }
    }

    /// The held-back answer due by run time `t_s` with the earliest due time, if any (call
    /// until None).
    pub fn due(&mut self, t_s: f64) -> Option<Arrived> {
        let mut best: Option<(usize, f64)> = None;
        for (i, d) in self.delayed.iter().enumerate() {
            if let Some((at, _)) = d {
                if *at <= t_s + 1e-12 && best.is_none_or(|(_, b)| *at < b) {
                    best = Some((i, *at));
                }
            }
        }
        let (i, _) = best?;
        self.delayed[i].take().map(|(_, a)| a)
    }
}

fn apply_effect(f: &mut Fault, effect: SensorEffect, slot: &mut Option<[f64; 3]>, n: usize) {
    match effect {
        SensorEffect::Dropout => {
            if slot.is_some() {
                f.hits += 1;
            }
            *slot = None;
        }
        SensorEffect::Freeze => {
            if let Some(v) = slot.as_mut() {
                if !f.held_set {
                    f.held = *v;
                    f.held_set = true;
                }
                *v = f.held;
                f.hits += 1;
            }
        }
        SensorEffect::Saturate { min, max } => {
            if let Some(v) = slot.as_mut() {
                for x in v.iter_mut().take(n) {
                    *x = x.clamp(min, max);
                }
                f.hits += 1;
            }
        }
        SensorEffect::Noise { sigma } => {
            if let Some(v) = slot.as_mut() {
                for x in v.iter_mut().take(n) {
                    *x += sigma * gauss(&mut f.rng);
                }
                f.hits += 1;
            }
        }
        SensorEffect::Bias { bias } => {
            if let Some(v) = slot.as_mut() {
                for x in v.iter_mut().take(n) {
                    *x += bias;
                }
                f.hits += 1;
            }
        }
    }
}

/// Check one `[[fault]]`; errors are "key`: reason".
fn check(c: &FaultConfig) -> Result<Fault, String> {
    let start = match (c.at_s, c.at_event) {
        (Some(t), None) if t.is_finite() && t >= 0.0 => Start::At(t),
        (Some(t), None) => return Err(format!("at_s`: must be a time >= 0, got {t}")),
        (None, Some(e)) if c.offset_s.is_finite() => Start::After(e, c.offset_s),
        (None, Some(_)) => return Err("offset_s`: must be finite".into()),
        (Some(_), Some(_)) => return Err("at_s`: give at_s or at_event, not both".into()),
        (None, None) => return Err("at_s`: give at_s (a run time) or at_event".into()),
    };
    let duration_s = match c.duration_s {
        Some(d) if d.is_finite() && d > 0.0 => d,
        Some(d) => return Err(format!("duration_s`: must be > 0, got {d}")),
        None => f64::INFINITY,
    };
    let need_sensor = || {
        c.sensor
            .ok_or_else(|| "sensor`: this kind needs sensor = accel|gyro|mag|baro".to_string())
    };
    let pos = |k: &str, v: Option<f64>| match v {
        Some(x) if x.is_finite() && x > 0.0 => Ok(x),
        Some(x) => Err(format!("{k}`: must be > 0, got {x}")),
        None => Err(format!("{k}`: missing for this kind")),
    };
    let action = match c.kind {
        FaultKind::StuckFin => {
            let fin = match c.fin.as_deref() {
                Some("A" | "a") => 0,
                Some("B" | "b") => 1,
                Some("C" | "c") => 2,
                Some("D" | "d") => 3,
                Some(o) => return Err(format!("fin`: must be A, B, C or D, got \"{o}\"")),
                None => return Err("fin`: a stuck fin needs fin = \"A\"..\"D\"".into()),
            };
            if let Some(a) = c.angle_deg {
                if !(a.is_finite() && a.abs() < 90.0) {
                    return Err(format!(
                        "angle_deg`: must be a finite angle below 90, got {a}"
                    ));
                }
            }
            Action::StuckFin {
                fin,
                angle_rad: c.angle_deg.map(f64::to_radians),
            }
        }
        FaultKind::SensorFreeze => Action::Sensor {
            sensor: need_sensor()?,
            effect: SensorEffect::Freeze,
        },
        FaultKind::SensorDropout => Action::Sensor {
            sensor: need_sensor()?,
            effect: SensorEffect::Dropout,
        },
        FaultKind::SensorSaturation => {
            let sensor = need_sensor()?;
            let [min, max] = c
                .range
                .ok_or_else(|| "range`: saturation needs range = [min, max]".to_string())?;
            if !(min.is_finite() && max.is_finite() && min < max) {
                return Err(format!(
                    "range`: must be [min, max] with min < max, got [{min}, {max}]"
                ));
            }
            Action::Sensor {
                sensor,
                effect: SensorEffect::Saturate { min, max },
            }
        }
        FaultKind::SensorNoise => Action::Sensor {
            sensor: need_sensor()?,
            effect: SensorEffect::Noise {
                sigma: pos("sigma", c.sigma)?,
            },
        },
        FaultKind::SensorBias => {
            let sensor = need_sensor()?;
            let bias = c
                .bias
                .filter(|b| b.is_finite())
                .ok_or_else(|| "bias`: a bias step needs a finite bias".to_string())?;
            Action::Sensor {
                sensor,
                effect: SensorEffect::Bias { bias },
            }
        }
        FaultKind::LinkOutage => Action::Outage(c.direction),
        FaultKind::CorruptBytes => Action::Corrupt {
            direction: c.direction,
            every_n: match c.every_n {
                Some(0) => return Err("every_n`: must be >= 1".into()),
                Some(n) => n,
                None => 1,
            },
        },
        FaultKind::AddedLatency => Action::Latency {
            latency_s: pos("latency_ms", c.latency_ms)? * 1e-3,
        },
    };
    let label = c.name.clone().unwrap_or_else(|| {
        serde_json::to_value(c.kind)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    });
    let mut name = [0u8; 48];
    let mut len = 0;
    for ch in label.chars() {
        let mut b = [0u8; 4];
        let e = ch.encode_utf8(&mut b).as_bytes();
        if len + e.len() > name.len() {
            break;
        }
        name[len..len + e.len()].copy_from_slice(e);
        len += e.len();
    }
    Ok(Fault {
        name,
        name_len: len,
        kind: c.kind,
        action,
        start,
        duration_s,
        started_s: None,
        ended_s: None,
        hits: 0,
        held: [0.0; 3],
        held_set: false,
        rng: c.seed.unwrap_or(1).wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1,
    })
}

/// Flip one bit (chosen by `k`) of the last non-zero byte of `bytes`: a frame's checksum
/// (postcard: the CRC's last byte before the 0x00 delimiter; MAVLink: its checksum), never
/// making a 0x00, so the receiver's check always catches it and the stream stays in step.
pub fn flip_bit(bytes: &mut [u8], k: u64) {
    let Some(i) = bytes.iter().rposition(|&b| b != 0) else {
        return;
    };
    let mut bit = (k % 8) as u32;
    if bytes[i] ^ (1 << bit) == 0 {
        bit = (bit + 1) % 8;
    }
    bytes[i] ^= 1 << bit;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sched(text: &str) -> FaultSchedule {
        FaultSchedule::from_toml(text, "f.toml").unwrap()
    }

    fn err(text: &str) -> String {
        FaultSchedule::from_toml(text, "f.toml").unwrap_err()
    }

    #[test]
    fn the_file_parses_and_errors_name_the_fault_and_key() {
        let s = sched(
            "[[fault]]\nkind = \"sensor_freeze\"\nsensor = \"baro\"\nat_s = 1.0\nduration_s = 2\n\
             [[fault]]\nname = \"late\"\nkind = \"added_latency\"\nat_event = \"apogee\"\nlatency_ms = 30\n",
        );
        let f: Vec<_> = s.faults().collect();
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].name(), "sensor_freeze");
        assert_eq!(f[1].name(), "late");
        assert_eq!(f[1].action, Action::Latency { latency_s: 0.03 });
        assert_eq!(f[1].duration_s, f64::INFINITY);
        let e = err("[[fault]]\nkind = \"sensor_freeze\"\nat_s = 1\n");
        assert!(e.contains("f.toml: fault[0]: key `sensor`"), "{e}");
        let e = err("[[fault]]\nname = \"x\"\nkind = \"stuck_fin\"\nfin = \"E\"\nat_s = 1\n");
        assert!(e.contains("fault[0] (x): key `fin`"), "{e}");
        let e = err("[[fault]]\nkind = \"link_outage\"\n");
        assert!(e.contains("key `at_s`"), "{e}");
        let e = err("[[fault]]\nkind = \"melt\"\nat_s = 1\n");
        assert!(e.starts_with("f.toml: key `fault"), "{e}");
        let e = err("[[fault]]\nkind = \"sensor_saturation\"\nsensor = \"accel\"\nrange = [5, 1]\nat_s = 1\n");
        assert!(e.contains("key `range`"), "{e}");
        let e = err("[[fault]]\nkind = \"link_outage\"\nat_s = 1\nduration_s = 0\n");
        assert!(e.contains("key `duration_s`"), "{e}");
    }

    #[test]
    fn every_event_name_is_a_trigger_and_a_wrong_one_lists_them() {
        assert_eq!(Trigger::NAMES.len(), EventKind::ALL.len() + 2);
        for n in Trigger::NAMES {
            assert_eq!(Trigger::from_name(n).map(|t| t.name()), Some(n));
        }
        for k in EventKind::ALL {
            assert_eq!(Trigger::from_name(k.name()), Some(Trigger::Flight(k)));
        }
        let s = sched("[[fault]]\nkind = \"link_outage\"\nat_event = \"launch_detected\"\n");
        let f: Vec<_> = s.faults().collect();
        assert_eq!(f[0].start, Start::After(Trigger::LaunchDetected, 0.0));
        let e = err("[[fault]]\nkind = \"link_outage\"\nat_event = \"landing\"\n");
        assert!(
            e.contains("landing") && e.contains("deploy_commanded"),
            "{e}"
        );
    }

    fn sample(p: f64) -> SensorSample {
        SensorSample {
            tick: 0,
            t_s: 0.0,
            accel_mps2: Some([1.0, 2.0, 3.0]),
            gyro_radps: Some([0.1, 0.2, 0.3]),
            mag_ut: None,
            pressure_pa: Some(p),
            temperature_c: Some(15.0),
            truth: Default::default(),
        }
    }

    fn start_all(s: &mut FaultSchedule) {
        for f in s.faults[..s.n].iter_mut().flatten() {
            f.started_s = Some(0.0);
        }
    }

    #[test]
    fn sensor_effects() {
        let mut s = sched(
            "[[fault]]\nkind = \"sensor_freeze\"\nsensor = \"baro\"\nat_s = 0\n\
             [[fault]]\nkind = \"sensor_dropout\"\nsensor = \"gyro\"\nat_s = 0\n\
             [[fault]]\nkind = \"sensor_saturation\"\nsensor = \"accel\"\nrange = [-1.5, 1.5]\nat_s = 0\n",
        );
        start_all(&mut s);
        let mut a = sample(90_000.0);
        s.sensor(&mut a);
        assert_eq!(a.pressure_pa, Some(90_000.0));
        assert_eq!(a.gyro_radps, None);
        assert_eq!(a.accel_mps2, Some([1.0, 1.5, 1.5]));
        let mut b = sample(80_000.0);
        s.sensor(&mut b);
        assert_eq!(b.pressure_pa, Some(90_000.0), "frozen at the first reading");
        let mut s = sched(
            "[[fault]]\nkind = \"sensor_bias\"\nsensor = \"accel\"\nbias = 2\nat_s = 0\n\
             [[fault]]\nkind = \"sensor_noise\"\nsensor = \"baro\"\nsigma = 10\nat_s = 0\n",
        );
        start_all(&mut s);
        let mut sum = 0.0;
        let mut sum2 = 0.0;
        for _ in 0..20_000 {
            let mut a = sample(90_000.0);
            s.sensor(&mut a);
            assert_eq!(a.accel_mps2, Some([3.0, 4.0, 5.0]));
            let d = a.pressure_pa.unwrap() - 90_000.0;
            sum += d;
            sum2 += d * d;
        }
        let mean = sum / 20_000.0;
        let sd = (sum2 / 20_000.0 - mean * mean).sqrt();
        assert!(mean.abs() < 0.3 && (sd - 10.0).abs() < 0.3, "{mean} {sd}");
    }

    #[test]
    fn link_faults_and_latency() {
        let mut s = sched(
            "[[fault]]\nkind = \"link_outage\"\ndirection = \"to_board\"\nat_s = 0\n\
             [[fault]]\nkind = \"corrupt_bytes\"\nevery_n = 3\nat_s = 0\n",
        );
        start_all(&mut s);
        assert_eq!(s.frame_out(), (false, false));
        s.faults[0].as_mut().unwrap().ended_s = Some(0.0);
        let out: Vec<_> = (0..6).map(|_| s.frame_out()).collect();
        assert_eq!(
            out,
            [
                (true, false),
                (true, true),
                (true, false),
                (true, false),
                (true, true),
                (true, false)
            ]
        );
        let a = Arrived {
            cmd: Default::default(),
            arrival_ns: 0,
        };
        // to_board outage: answers still arrive.
        assert!(s.command_in(0.0, a).is_some());
        let mut s = sched("[[fault]]\nkind = \"added_latency\"\nlatency_ms = 20\nat_s = 0\n");
        start_all(&mut s);
        let mut a1 = a;
        a1.cmd.seq = 1;
        let mut a2 = a;
        a2.cmd.seq = 2;
        assert!(s.command_in(1.000, a1).is_none());
        assert!(s.command_in(1.002, a2).is_none());
        assert!(s.due(1.019).is_none());
        assert_eq!(s.due(1.0205).map(|a| a.cmd.seq), Some(1));
        assert!(s.due(1.0205).is_none());
        assert_eq!(s.due(1.03).map(|a| a.cmd.seq), Some(2));
    }

    #[test]
    fn a_flipped_bit_keeps_the_delimiters() {
        for k in 0..1000u64 {
            let mut b = [0x05u8, 0x00, 0x7f, 0x01, 0x80, 0x00];
            let before = b;
            flip_bit(&mut b, k);
            let changed = b.iter().zip(&before).filter(|(x, y)| x != y).count();
            assert_eq!(changed, 1, "{k}: {b:?}");
            for i in 0..b.len() {
                assert_eq!(b[i] == 0, before[i] == 0, "{k}: {b:?}");
            }
        }
    }

    #[test]
    fn board_watch_records_flag_changes() {
        let mut w = BoardWatch::default();
        w.observe(0.1, 0);
        w.observe(0.2, status::LAUNCHED | status::CLOSED_LOOP);
        w.observe(0.3, status::LAUNCHED | status::FAILSAFE);
        w.observe(0.4, status::LAUNCHED | status::CLOSED_LOOP);
        w.observe(5.0, status::LAUNCHED | status::CLOSED_LOOP | status::DEPLOY);
        let k: Vec<_> = w.events().iter().map(|e| e.1).collect();
        use BoardEventKind::*;
        assert_eq!(
            k,
            [
                LaunchDetected,
                ClosedLoopOn,
                FailsafeEntered,
                ClosedLoopOff,
                FailsafeLeft,
                ClosedLoopOn,
                DeployCommanded
            ]
        );
        assert_eq!(w.launch_detected_s, Some(0.2));
        assert_eq!(w.deploy_commanded_s, Some(5.0));
    }
}
