//! The board: launch detection, controller and failsafe behind one message-level interface.
//!
//! Two clocks, kept apart on purpose:
//! - **frame time** (`SensorFrame::time_us`, the simulation's clock) drives launch detection
//!   and the controller, so a lockstep run is deterministic whatever the host's pace;
//! - **board time** (`now_us`, the board's own monotonic clock since boot, any origin) drives
//!   only the failsafe timer and the heartbeat's uptime.
//!
//! The failsafe: once the first sensor frame has arrived, if no frame arrives for longer than
//! `failsafe_timeout_us` of board time, [`Board::poll`] enters the failsafe and returns one
//! [`FinCommand`] with all fins at zero and the `FAILSAFE` flag (its `seq` is the last frame's);
//! later polls return `None` while the failsafe lasts ([`Board::heartbeat`] keeps showing the
//! flag). The next sensor frame leaves it: its answer is the normal controller output.
//!
//! A run starts afresh (launch detector re-armed, held gyro sample forgotten) on an accepted
//! [`Hello`] and when a frame's `time_us` is earlier than the previous frame's (the host
//! restarted without a Hello, as a MAVLink host does).
//!
//! # Servo trims
//!
//! `BoardConfig::trim_rad` holds a per-fin offset (the angle at which the fin is
//! aerodynamically neutral), at most [`MAX_TRIM_RAD`] in magnitude ([`BoardConfig::check`]).
//! It is added to every commanded angle, the failsafe's neutral included, and the command
//! about it is limited to the travel left, `max_fin_rad - |trim|`, so every answer stays
//! within the deflection limit: `fin = trim + clamp(u, max_fin_rad - |trim|)`.
//!
//! # Actuator tests (on the pad only)
//!
//! An [`ActuatorTest`] ([`Board::on_actuator_test`]) is answered at once with an
//! [`ActuatorTestAck`]: refused once the launch is detected (for the rest of the run), in
//! failsafe or with a value out of range, and the controller check refused unless the mode
//! is rate damping. Accepted, it drives the answers to the sensor frames that arrive within
//! `hold_ms` of board time: fin `n` at `trim + target (max_fin_rad - |trim|)` and the other
//! fins at their trims, or, for the controller check, all four fins from the rate-damping
//! mix of the frames' gyro (which in flight waits for the launch). Those answers carry the
//! `ACTUATOR_TEST` status bit.
//! Then the board is back in its mode. A detected launch, the failsafe, a new run or a
//! request with `hold_ms = 0` end a test at once. The launch detector and the recovery
//! detector see every frame as usual during a test.

use crate::controller::{Controller, Gains, Mode};
use crate::launch::{LaunchConfig, LaunchDetector};
use crate::recovery::{ApogeeConfig, ApogeeDetector, DeployReason};
use crate::sequence::SequenceTable;
use core::fmt;
use protocol::message::{
    actuator_test, status, ActuatorTest, ActuatorTestAck, FinCommand, Heartbeat, Hello, Message,
    SensorFrame, PROTOCOL_VERSION,
};

/// Largest servo trim a configuration may hold, rad (3 deg: a fin that needs more is
/// misassembled, not trimmed).
pub const MAX_TRIM_RAD: f32 = 3.0 * (core::f32::consts::PI / 180.0);

/// `Hello::role` of the host.
pub const ROLE_HOST: u8 = 0;
/// `Hello::role` of the board.
pub const ROLE_BOARD: u8 = 1;

/// Everything the board is set up with.
#[derive(Clone, Debug, PartialEq)]
pub struct BoardConfig {
    pub mode: Mode,
    pub gains: Gains,
    /// The board's own deflection limit, rad (default 15 deg, ELEKTRON I's travel). A host's
    /// smaller `Hello::max_fin_rad` lowers it for the run.
    pub max_fin_rad: f32,
    pub launch: LaunchConfig,
    /// Board time without a sensor frame after which the failsafe engages, us (default 100 ms).
    pub failsafe_timeout_us: u64,
    /// Accelerometer full scale the board announces, m/s^2 (default 16 g).
    pub accel_range_mps2: f32,
    /// Gyro full scale the board announces, rad/s (default 2000 deg/s).
    pub gyro_range_radps: f32,
    /// The tilt sequence for [`Mode::Sequence`].
    pub sequence: SequenceTable,
    /// Apogee detection and the deploy output ([`crate::recovery`]); None: never deploys.
    pub recovery: Option<ApogeeConfig>,
    /// Servo trims of fins A-D, rad, added to every commanded angle (module docs); each at
    /// most [`MAX_TRIM_RAD`] in magnitude.
    pub trim_rad: [f32; 4],
}

/// What is wrong with a [`BoardConfig`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// Fin `fin` (0..=3 = A..D) has a trim that is not finite or above [`MAX_TRIM_RAD`].
    Trim { fin: usize, trim_rad: f32 },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ConfigError::Trim { fin, trim_rad } => write!(
                f,
                "trim of fin {} is {:.3} deg: the maximum is {:.1} deg either way",
                FIN_NAMES.get(fin).copied().unwrap_or('?'),
                trim_rad * (180.0 / core::f32::consts::PI),
                MAX_TRIM_RAD * (180.0 / core::f32::consts::PI)
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}

/// Fins A, B, C, D by index.
pub const FIN_NAMES: [char; 4] = ['A', 'B', 'C', 'D'];

impl BoardConfig {
    /// Whether the configuration holds values the board may run with (the trims).
    pub fn check(&self) -> Result<(), ConfigError> {
        for (fin, &t) in self.trim_rad.iter().enumerate() {
            if !(t.is_finite() && t.abs() <= MAX_TRIM_RAD) {
                return Err(ConfigError::Trim { fin, trim_rad: t });
            }
        }
        Ok(())
    }
}

impl Default for BoardConfig {
    fn default() -> Self {
        BoardConfig {
            mode: Mode::Neutral,
            gains: Gains::default(),
            max_fin_rad: 15.0 * (core::f32::consts::PI / 180.0),
            launch: LaunchConfig::default(),
            failsafe_timeout_us: 100_000,
            accel_range_mps2: 16.0 * crate::launch::G_MPS2,
            gyro_range_radps: 2000.0 * (core::f32::consts::PI / 180.0),
            sequence: SequenceTable::new(),
            recovery: None,
            trim_rad: [0.0; 4],
        }
    }
}

/// What the board has seen. Every counter saturates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Sensor frames handled.
    pub frames_received: u32,
    /// Bytes or frames the link layer could not decode ([`Board::note_rejected`]).
    pub frames_rejected: u32,
    /// Fin commands produced (answers and failsafe commands).
    pub commands: u32,
    /// Sensor frames whose `seq` was not the previous one plus one.
    pub seq_gaps: u32,
    /// Hellos received (accepted or refused).
    pub hellos: u32,
    /// Hellos refused for their protocol version.
    pub hellos_refused: u32,
    /// Times the failsafe engaged.
    pub failsafe_entries: u32,
    /// Runs restarted (accepted Hello, or frame time running backwards).
    pub run_resets: u32,
    /// Well-formed messages the board does not take (a `FinCommand` sent to the board).
    pub unexpected: u32,
    /// Actuator tests accepted and refused.
    pub actuator_tests: u32,
    pub actuator_tests_refused: u32,
}

/// Why a Hello was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HelloError {
    /// The peer speaks another protocol version. `reply` is the board's own Hello, which a
    /// link may still send so that the peer can report the mismatch.
    VersionMismatch {
        ours: u16,
        theirs: u16,
        reply: Hello,
    },
}

impl fmt::Display for HelloError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HelloError::VersionMismatch { ours, theirs, .. } => write!(
                f,
                "peer speaks protocol version {theirs}, this board speaks {ours}"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for HelloError {}

fn inc(c: &mut u32) {
    *c = c.saturating_add(1);
}

/// The nose-cone unit's logic, independent of any link or clock source.
#[derive(Clone, Debug)]
pub struct Board {
    cfg_max_fin_rad: f32,
    failsafe_timeout_us: u64,
    accel_range_mps2: f32,
    gyro_range_radps: f32,
    detector: LaunchDetector,
    apogee: Option<ApogeeDetector>,
    controller: Controller,
    counters: Counters,
    /// Host's frame rate from its Hello, Hz (0 before one).
    frame_rate_hz: u16,
    /// Board time of the last sensor frame; `None` before the first (failsafe disarmed).
    last_frame_now_us: Option<u64>,
    last_seq: Option<u32>,
    last_time_us: Option<u64>,
    /// `time_us` of the run's first frame.
    first_time_us: Option<u64>,
    failsafe: bool,
    /// Servo trims (checked, or clamped into range by [`Board::new`]).
    trim_rad: [f32; 4],
    /// The actuator test in force and the board time it ends at.
    test: Option<(ActuatorTest, u64)>,
}

impl Board {
    /// A board with `cfg`, which should have passed [`BoardConfig::check`]; a trim out of
    /// range is clamped to [`MAX_TRIM_RAD`] (NaN to 0) rather than panicking.
    pub fn new(cfg: BoardConfig) -> Self {
        Board {
            cfg_max_fin_rad: cfg.max_fin_rad,
            failsafe_timeout_us: cfg.failsafe_timeout_us,
            accel_range_mps2: cfg.accel_range_mps2,
            gyro_range_radps: cfg.gyro_range_radps,
            detector: LaunchDetector::new(cfg.launch),
            apogee: cfg.recovery.map(ApogeeDetector::new),
            controller: Controller::new(cfg.mode, cfg.gains, cfg.max_fin_rad, cfg.sequence),
            counters: Counters::default(),
            frame_rate_hz: 0,
            last_frame_now_us: None,
            last_seq: None,
            last_time_us: None,
            first_time_us: None,
            failsafe: false,
            trim_rad: cfg
                .trim_rad
                .map(|t| crate::controller::clamp_sym(t, MAX_TRIM_RAD)),
            test: None,
        }
    }

    /// The board's Hello (role 1, our protocol version, our ranges and limit).
    pub fn hello(&self) -> Hello {
        Hello {
            protocol_version: PROTOCOL_VERSION,
            role: ROLE_BOARD,
            frame_rate_hz: self.frame_rate_hz,
            accel_range_mps2: self.accel_range_mps2,
            gyro_range_radps: self.gyro_range_radps,
            max_fin_rad: self.max_fin_rad(),
        }
    }

    /// Answer a host's Hello. Accepted (same protocol version): a new run starts, the host's
    /// frame rate is noted and its deflection limit adopted if smaller than the board's; the
    /// reply is [`Board::hello`], which echoes the frame rate. Refused: nothing changes.
    pub fn on_hello(&mut self, h: &Hello) -> Result<Hello, HelloError> {
        inc(&mut self.counters.hellos);
        if h.protocol_version != PROTOCOL_VERSION {
            inc(&mut self.counters.hellos_refused);
            return Err(HelloError::VersionMismatch {
                ours: PROTOCOL_VERSION,
                theirs: h.protocol_version,
                reply: self.hello(),
            });
        }
        self.frame_rate_hz = h.frame_rate_hz;
        let host = h.max_fin_rad;
        self.controller.max_fin_rad =
            if host.is_finite() && host > 0.0 && host < self.cfg_max_fin_rad {
                host
            } else {
                self.cfg_max_fin_rad
            };
        self.reset_run();
        Ok(self.hello())
    }

    /// Start a new run: re-arm launch detection, forget the held gyro sample and the failsafe
    /// state (the failsafe timer re-arms with the next frame). Counters are kept.
    pub fn reset_run(&mut self) {
        inc(&mut self.counters.run_resets);
        self.detector.reset();
        if let Some(a) = self.apogee.as_mut() {
            a.reset();
        }
        self.controller.reset();
        self.last_frame_now_us = None;
        self.last_seq = None;
        self.last_time_us = None;
        self.first_time_us = None;
        self.failsafe = false;
        self.test = None;
    }

    /// Answer a sensor frame received at board time `now_us`.
    pub fn on_sensor_frame(&mut self, f: &SensorFrame, now_us: u64) -> FinCommand {
        // Time running back to the run's first frame (or by more than the failsafe timeout)
        // is a restarted host; a frame a little older than the last one is a late
        // (reordered) frame of this run: answered, but time does not go back.
        if let (Some(t), Some(first)) = (self.last_time_us, self.first_time_us) {
            if f.time_us < t && (f.time_us <= first || t - f.time_us > self.failsafe_timeout_us) {
                self.reset_run();
            }
        }
        self.first_time_us.get_or_insert(f.time_us);
        inc(&mut self.counters.frames_received);
        if let Some(s) = self.last_seq {
            if f.seq != s.wrapping_add(1) {
                inc(&mut self.counters.seq_gaps);
            }
        }
        if self.failsafe {
            self.failsafe = false;
        } else if let Some(last) = self.last_frame_now_us {
            // A silence that nobody polled during still counts as a failsafe episode.
            if now_us.saturating_sub(last) > self.failsafe_timeout_us {
                inc(&mut self.counters.failsafe_entries);
            }
        }
        self.last_frame_now_us = Some(now_us);
        self.last_seq = Some(f.seq);
        self.last_time_us = Some(self.last_time_us.map_or(f.time_us, |t| t.max(f.time_us)));
        self.detector.update(f);
        if let Some(a) = self.apogee.as_mut() {
            a.update(f, self.detector.launch_us());
        }
        let mut u = self.controller.update(f, self.detector.launch_us());
        if self.detector.launched() || self.test.is_some_and(|(_, end)| now_us >= end) {
            self.test = None;
        }
        if let Some((t, _)) = self.test {
            u = match usize::from(t.fin) {
                fin @ 0..=3 => {
                    let mut u = [0.0; 4];
                    u[fin] = t.target * self.travel_rad(fin);
                    u
                }
                _ => self.controller.damping_output(),
            };
        }
        inc(&mut self.counters.commands);
        FinCommand {
            seq: f.seq,
            fin_rad: self.trimmed(u),
            flags: self.flags(),
        }
    }

    /// The trim of fin `fin` in force: the configured trim, within the deflection limit (a
    /// limit set below the trim, by the config or a host's Hello, caps the trim too).
    fn trim_in_force_rad(&self, fin: usize) -> f32 {
        let trim = self.trim_rad.get(fin).copied().unwrap_or(0.0);
        crate::controller::clamp_sym(trim, self.max_fin_rad())
    }

    /// The travel of fin `fin` about its trim: the deflection limit less the trim's size.
    pub fn travel_rad(&self, fin: usize) -> f32 {
        let travel = self.max_fin_rad() - self.trim_in_force_rad(fin).abs();
        if travel > 0.0 {
            travel
        } else {
            0.0
        }
    }

    /// `trim + clamp(u, travel)` per fin: the angles commanded for controller outputs `u`.
    fn trimmed(&self, u: [f32; 4]) -> [f32; 4] {
        let mut out = [0.0; 4];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.trim_in_force_rad(i) + crate::controller::clamp_sym(u[i], self.travel_rad(i));
        }
        out
    }

    /// Answer an actuator test received at board time `now_us` (module docs): refused after
    /// the launch, in failsafe, with values out of range (which the decoders refuse), or (the
    /// controller check) outside rate damping; `hold_ms = 0` ends a test in progress.
    pub fn on_actuator_test(&mut self, t: &ActuatorTest, now_us: u64) -> ActuatorTestAck {
        use actuator_test::result::*;
        let result = if self.detector.launched() {
            REFUSED_LAUNCHED
        } else if self.failsafe {
            REFUSED_FAILSAFE
        } else if t.check().is_err() {
            REFUSED_INVALID
        } else if t.fin >= actuator_test::CONTROLLER && self.controller.mode != Mode::RateDamping {
            REFUSED_NOT_DAMPING
        } else {
            ACCEPTED
        };
        if result == ACCEPTED {
            inc(&mut self.counters.actuator_tests);
            self.test =
                (t.hold_ms > 0).then(|| (*t, now_us.saturating_add(u64::from(t.hold_ms) * 1000)));
        } else {
            inc(&mut self.counters.actuator_tests_refused);
        }
        ActuatorTestAck {
            fin: t.fin.min(actuator_test::CONTROLLER),
            result,
        }
    }

    /// The servo trims in force, rad (each within the deflection limit).
    pub fn trim_rad(&self) -> [f32; 4] {
        core::array::from_fn(|i| self.trim_in_force_rad(i))
    }

    /// Whether an actuator test drives the fins.
    pub fn in_actuator_test(&self) -> bool {
        self.test.is_some()
    }

    /// Check the failsafe timer at board time `now_us`; call it whenever the link is idle.
    /// Returns the failsafe command once, when the failsafe engages.
    pub fn poll(&mut self, now_us: u64) -> Option<FinCommand> {
        let last = self.last_frame_now_us?;
        if self.failsafe || now_us.saturating_sub(last) <= self.failsafe_timeout_us {
            return None;
        }
        self.failsafe = true;
        self.test = None;
        inc(&mut self.counters.failsafe_entries);
        inc(&mut self.counters.commands);
        Some(FinCommand {
            seq: self.last_seq.unwrap_or(0),
            fin_rad: self.trim_rad(),
            flags: self.flags(),
        })
    }

    /// Board time at which [`Board::poll`] would engage the failsafe, if it is armed and not
    /// engaged (for a link loop's read timeout).
    pub fn failsafe_deadline_us(&self) -> Option<u64> {
        if self.failsafe {
            return None;
        }
        self.last_frame_now_us
            .map(|t| t.saturating_add(self.failsafe_timeout_us).saturating_add(1))
    }

    /// The board's heartbeat at board time `now_us` (uptime is `now_us` in ms, saturating).
    pub fn heartbeat(&self, now_us: u64) -> Heartbeat {
        Heartbeat {
            uptime_ms: u32::try_from(now_us / 1000).unwrap_or(u32::MAX),
            flags: self.flags(),
            mode: self.controller.mode.code(),
            frames_received: self.counters.frames_received,
            frames_rejected: self.counters.frames_rejected,
        }
    }

    /// Any message in, the answer (if any) out: Hello -> Hello (also when refused, so the
    /// peer learns our version), SensorFrame -> FinCommand, ActuatorTest -> ActuatorTestAck,
    /// a host Heartbeat -> nothing, a FinCommand or ActuatorTestAck -> nothing (counted as
    /// unexpected).
    pub fn on_message(&mut self, m: &Message, now_us: u64) -> Option<Message> {
        match m {
            Message::Hello(h) => Some(Message::Hello(match self.on_hello(h) {
                Ok(r) => r,
                Err(HelloError::VersionMismatch { reply, .. }) => reply,
            })),
            Message::SensorFrame(f) => Some(Message::FinCommand(self.on_sensor_frame(f, now_us))),
            Message::ActuatorTest(t) => {
                Some(Message::ActuatorTestAck(self.on_actuator_test(t, now_us)))
            }
            Message::Heartbeat(_) => None,
            Message::FinCommand(_) | Message::ActuatorTestAck(_) => {
                inc(&mut self.counters.unexpected);
                None
            }
        }
    }

    /// Count a frame the link layer could not decode (bad CRC, bad COBS, unknown message).
    pub fn note_rejected(&mut self) {
        inc(&mut self.counters.frames_rejected);
    }

    /// Current `status` flags: LAUNCHED once detected, FAILSAFE while engaged, CLOSED_LOOP
    /// while rate damping is flying (launched, not in failsafe), DEPLOY once the recovery
    /// output is raised (latched for the run).
    pub fn flags(&self) -> u8 {
        let launched = self.detector.launched();
        let mut f = 0;
        if launched {
            f |= status::LAUNCHED;
        }
        if self.deployed().is_some() {
            f |= status::DEPLOY;
        }
        if self.failsafe {
            f |= status::FAILSAFE;
        } else if self.controller.closed_loop(launched) {
            f |= status::CLOSED_LOOP;
        }
        if self.test.is_some() {
            f |= status::ACTUATOR_TEST;
        }
        f
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The detected launch time `t_L` (frame time, us).
    pub fn launch_us(&self) -> Option<u64> {
        self.detector.launch_us()
    }

    /// When (frame time, us) and why the deploy output was raised in this run.
    pub fn deployed(&self) -> Option<(u64, DeployReason)> {
        self.apogee.as_ref().and_then(|a| a.deployed())
    }

    pub fn launch_detector(&self) -> &LaunchDetector {
        &self.detector
    }

    pub fn in_failsafe(&self) -> bool {
        self.failsafe
    }

    pub fn mode(&self) -> Mode {
        self.controller.mode
    }

    /// The deflection limit in force, rad.
    pub fn max_fin_rad(&self) -> f32 {
        self.controller.max_fin_rad
    }

    /// The host's announced frame rate, Hz (0 before a Hello).
    pub fn frame_rate_hz(&self) -> u16 {
        self.frame_rate_hz
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::launch::G_MPS2;
    use crate::sequence::parse_sequence;
    use protocol::message::fresh;
    use std::string::ToString;

    fn host_hello() -> Hello {
        Hello {
            protocol_version: PROTOCOL_VERSION,
            role: ROLE_HOST,
            frame_rate_hz: 1000,
            accel_range_mps2: 160.0,
            gyro_range_radps: 35.0,
            max_fin_rad: 0.5,
        }
    }

    fn frame(seq: u32, time_us: u64, ax: f32, gyro: [f32; 3]) -> SensorFrame {
        SensorFrame {
            seq,
            time_us,
            fresh: fresh::ALL,
            accel_mps2: [ax, 0.0, 0.0],
            gyro_radps: gyro,
            ..Default::default()
        }
    }

    #[test]
    fn hello_is_answered_as_the_board_and_another_version_is_refused() {
        let mut b = Board::new(BoardConfig::default());
        let r = b.on_hello(&host_hello()).unwrap();
        assert_eq!(r.protocol_version, PROTOCOL_VERSION);
        assert_eq!(r.role, ROLE_BOARD);
        assert_eq!(r.frame_rate_hz, 1000);
        // The host's 0.5 rad is above our 15 deg: ours holds.
        assert!((r.max_fin_rad - 15f32.to_radians()).abs() < 1e-7);
        let mut h = host_hello();
        h.max_fin_rad = 0.1;
        assert_eq!(b.on_hello(&h).unwrap().max_fin_rad, 0.1);
        h.max_fin_rad = f32::NAN;
        assert!((b.on_hello(&h).unwrap().max_fin_rad - 15f32.to_radians()).abs() < 1e-7);
        h.protocol_version = PROTOCOL_VERSION + 1;
        match b.on_hello(&h) {
            Err(HelloError::VersionMismatch {
                ours,
                theirs,
                reply,
            }) => {
                assert_eq!((ours, theirs), (PROTOCOL_VERSION, PROTOCOL_VERSION + 1));
                assert_eq!(reply.role, ROLE_BOARD);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(b.counters().hellos, 4);
        assert_eq!(b.counters().hellos_refused, 1);
        // on_message answers even a refused Hello with ours.
        match b.on_message(&Message::Hello(h), 0) {
            Some(Message::Hello(r)) => assert_eq!(r.protocol_version, PROTOCOL_VERSION),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn answers_echo_the_seq_and_count_gaps() {
        let mut b = Board::new(BoardConfig::default());
        for (i, seq) in [7u32, 8, 9, 11].into_iter().enumerate() {
            let c = b.on_sensor_frame(&frame(seq, i as u64 * 1000, G_MPS2, [0.0; 3]), 0);
            assert_eq!(c.seq, seq);
            assert_eq!(c.fin_rad, [0.0; 4]);
            assert_eq!(c.flags, 0);
        }
        assert_eq!(b.counters().frames_received, 4);
        assert_eq!(b.counters().seq_gaps, 1);
        assert_eq!(b.counters().commands, 4);
        // seq wraps without a gap.
        let mut b = Board::new(BoardConfig::default());
        b.on_sensor_frame(&frame(u32::MAX, 0, G_MPS2, [0.0; 3]), 0);
        b.on_sensor_frame(&frame(0, 1000, G_MPS2, [0.0; 3]), 0);
        assert_eq!(b.counters().seq_gaps, 0);
    }

    #[test]
    fn failsafe_engages_after_the_timeout_once_and_leaves_with_the_next_frame() {
        let mut b = Board::new(BoardConfig {
            mode: Mode::RateDamping,
            ..Default::default()
        });
        // Disarmed before the first frame.
        assert_eq!(b.poll(10_000_000), None);
        assert_eq!(b.failsafe_deadline_us(), None);
        // Launch, with a roll rate so the fins are off zero.
        let mut seq = 0;
        let mut last = None;
        for k in 0..30u64 {
            last = Some(b.on_sensor_frame(
                &frame(seq, k * 1000, 50.0, [1.0, 0.0, 0.0]),
                5_000_000 + k * 1000,
            ));
            seq += 1;
        }
        let last = last.unwrap();
        assert_eq!(last.flags, status::LAUNCHED | status::CLOSED_LOOP);
        assert!(last.fin_rad.iter().all(|&x| x > 0.0));
        let t_last = 5_000_000 + 29 * 1000;
        assert_eq!(b.failsafe_deadline_us(), Some(t_last + 100_001));
        // Exactly the timeout is not longer than it.
        assert_eq!(b.poll(t_last + 100_000), None);
        let fs = b.poll(t_last + 100_001).unwrap();
        assert_eq!(fs.seq, 29);
        assert_eq!(fs.fin_rad, [0.0; 4]);
        assert_eq!(fs.flags, status::LAUNCHED | status::FAILSAFE);
        assert!(b.in_failsafe());
        assert_eq!(b.poll(t_last + 500_000), None);
        assert_eq!(
            b.heartbeat(t_last + 500_000).flags & status::FAILSAFE,
            status::FAILSAFE
        );
        assert_eq!(b.counters().failsafe_entries, 1);
        // Frames resume: back to damping at once.
        let c = b.on_sensor_frame(&frame(seq, 30_000, 50.0, [1.0, 0.0, 0.0]), t_last + 600_000);
        assert_eq!(c.flags, status::LAUNCHED | status::CLOSED_LOOP);
        assert!(c.fin_rad.iter().all(|&x| x > 0.0));
        assert!(!b.in_failsafe());
        // A silence nobody polled through is still counted.
        b.on_sensor_frame(&frame(seq + 1, 31_000, 50.0, [0.0; 3]), t_last + 800_000);
        assert_eq!(b.counters().failsafe_entries, 2);
    }

    #[test]
    fn sequence_replays_from_the_detected_launch() {
        let mut table = SequenceTable::new();
        parse_sequence(
            "t_s,fin_a_deg,fin_b_deg,fin_c_deg,fin_d_deg,tvc_pitch_deg,tvc_yaw_deg\n0,2,0,-2,0,0,0\n0.05,0,4,0,-4,0,0\n",
            &mut table,
        )
        .unwrap();
        let mut b = Board::new(BoardConfig {
            mode: Mode::Sequence,
            sequence: table,
            ..Default::default()
        });
        b.on_hello(&host_hello()).unwrap();
        let ignition_us = 200_000;
        let mut first_launched = None;
        for k in 0..400u64 {
            let t = k * 1000;
            let ax = if t >= ignition_us {
                4.0 * G_MPS2
            } else {
                G_MPS2
            };
            let c = b.on_sensor_frame(&frame(k as u32, t, ax, [0.0; 3]), t);
            if c.flags & status::LAUNCHED == 0 {
                assert_eq!(c.fin_rad, [0.0; 4], "t = {t}");
            } else {
                first_launched.get_or_insert(t);
                let since = t - ignition_us;
                let want: [f32; 4] = if since < 50_000 {
                    [2.0, 0.0, -2.0, 0.0]
                } else {
                    [0.0, 4.0, 0.0, -4.0]
                };
                for (g, w) in c.fin_rad.iter().zip(want) {
                    assert!(
                        (g - w.to_radians()).abs() < 1e-6,
                        "t = {t}: {:?}",
                        c.fin_rad
                    );
                }
            }
        }
        // Detected at t_L + hold; t_L is the first frame above the threshold.
        assert_eq!(first_launched, Some(ignition_us + 20_000));
        assert_eq!(b.launch_us(), Some(ignition_us));
        assert_eq!(b.heartbeat(0).mode, 1);
    }

    #[test]
    fn frame_time_running_backwards_starts_a_new_run() {
        let mut b = Board::new(BoardConfig::default());
        for k in 0..30u64 {
            b.on_sensor_frame(&frame(k as u32, k * 1000, 50.0, [0.0; 3]), 0);
        }
        assert!(b.launch_us().is_some());
        let c = b.on_sensor_frame(&frame(0, 0, G_MPS2, [0.0; 3]), 0);
        assert_eq!(c.flags, 0);
        assert_eq!(b.launch_us(), None);
        assert_eq!(b.counters().run_resets, 1);
        // A new seq 0 after the reset is no gap.
        assert_eq!(b.counters().seq_gaps, 0);
    }

    #[test]
    fn heartbeat_reports_state_and_counters() {
        let mut b = Board::new(BoardConfig {
            mode: Mode::RateDamping,
            ..Default::default()
        });
        b.note_rejected();
        b.on_sensor_frame(&frame(0, 0, G_MPS2, [0.0; 3]), 0);
        let h = b.heartbeat(12_345_678);
        assert_eq!(h.uptime_ms, 12_345);
        assert_eq!(h.mode, 2);
        assert_eq!((h.frames_received, h.frames_rejected), (1, 1));
        assert_eq!(h.flags, 0);
        assert_eq!(b.heartbeat(u64::MAX).uptime_ms, u32::MAX);
        assert_eq!(
            b.on_message(&Message::FinCommand(FinCommand::default()), 0),
            None
        );
        assert_eq!(
            b.on_message(&Message::Heartbeat(Heartbeat::default()), 0),
            None
        );
        assert_eq!(b.counters().unexpected, 1);
    }

    #[test]
    fn hostile_frames_never_panic_and_stay_within_the_limit() {
        let mut b = Board::new(BoardConfig {
            mode: Mode::RateDamping,
            gains: Gains {
                k_p: f32::INFINITY,
                k_q: f32::NAN,
                k_r: -1e30,
            },
            ..Default::default()
        });
        let max = b.max_fin_rad();
        let vals = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            -f32::MAX,
            0.0,
            1e-40,
        ];
        let mut n = 0u64;
        for &a in &vals {
            for &g in &vals {
                for &t in &[0u64, 1, u64::MAX, u64::MAX / 2, 5] {
                    let f = SensorFrame {
                        seq: n as u32 ^ 0xdead_beef,
                        time_us: t,
                        fresh: (n % 256) as u8,
                        accel_mps2: [a, g, a],
                        gyro_radps: [g, a, g],
                        mag_ut: [a; 3],
                        pressure_pa: g,
                        temperature_c: a,
                    };
                    let c = b.on_sensor_frame(&f, n.wrapping_mul(0x9e37_79b9_7f4a_7c15));
                    assert!(
                        c.fin_rad.iter().all(|x| x.is_finite() && x.abs() <= max),
                        "{c:?}"
                    );
                    let _ = b.poll(u64::MAX - n);
                    let _ = b.heartbeat(n);
                    n += 1;
                }
            }
        }
        // A broken deflection limit commands zero rather than panicking.
        let mut b = Board::new(BoardConfig {
            mode: Mode::RateDamping,
            max_fin_rad: f32::NAN,
            ..Default::default()
        });
        for k in 0..30u64 {
            let c = b.on_sensor_frame(&frame(k as u32, k * 1000, 50.0, [1.0; 3]), 0);
            assert_eq!(c.fin_rad, [0.0; 4]);
        }
    }

    fn test_req(fin: u8, target: f32, hold_ms: u16) -> ActuatorTest {
        ActuatorTest {
            fin,
            target,
            hold_ms,
        }
    }

    #[test]
    fn trims_are_checked_and_added_to_every_command_within_the_limit() {
        let trims = [0.02, -0.01, 0.0, MAX_TRIM_RAD];
        let cfg = BoardConfig {
            mode: Mode::RateDamping,
            trim_rad: trims,
            ..Default::default()
        };
        assert_eq!(cfg.check(), Ok(()));
        let mut b = Board::new(cfg.clone());
        // On the pad the controller asks nothing: the fins sit at their trims.
        let c = b.on_sensor_frame(&frame(0, 0, G_MPS2, [1.0, 0.0, 0.0]), 0);
        assert_eq!(c.fin_rad, trims);
        // In flight a large roll rate saturates every fin at trim + travel = the limit.
        for k in 1..40u64 {
            b.on_sensor_frame(
                &frame(k as u32, k * 1000, 50.0, [100.0, 0.0, 0.0]),
                k * 1000,
            );
        }
        let c = b.on_sensor_frame(&frame(40, 40_000, 50.0, [100.0, 0.0, 0.0]), 40_000);
        let max = b.max_fin_rad();
        for (i, &f) in c.fin_rad.iter().enumerate() {
            let want = trims[i] + (max - trims[i].abs());
            assert!((f - want).abs() < 1e-6 && f <= max + 1e-7, "fin {i}: {f}");
        }
        let c = b.on_sensor_frame(&frame(41, 41_000, 50.0, [-100.0, 0.0, 0.0]), 41_000);
        for (i, &f) in c.fin_rad.iter().enumerate() {
            let want = trims[i] - (max - trims[i].abs());
            assert!((f - want).abs() < 1e-6, "fin {i}: {f}");
        }
        // The failsafe's neutral is the trim.
        assert_eq!(b.poll(1_000_000).unwrap().fin_rad, trims);
        // Beyond the maximum (or NaN): a config error naming the fin; Board::new clamps.
        let bad = BoardConfig {
            trim_rad: [0.0, 0.0, -0.06, 0.0],
            ..Default::default()
        };
        assert_eq!(
            bad.check(),
            Err(ConfigError::Trim {
                fin: 2,
                trim_rad: -0.06
            })
        );
        assert!(bad
            .check()
            .unwrap_err()
            .to_string()
            .starts_with("trim of fin C is -3.438 deg"));
        let nan = BoardConfig {
            trim_rad: [f32::NAN, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        assert!(nan.check().is_err());
        assert_eq!(Board::new(bad).trim_rad()[2], -MAX_TRIM_RAD);
        assert_eq!(Board::new(nan).trim_rad()[0], 0.0);
    }

    #[test]
    fn a_deflection_limit_below_a_trim_caps_the_trim_on_the_pad_in_flight_and_in_failsafe() {
        // A 3-degree trim (the most allowed) with a 2-degree limit: the fin never goes past
        // 2 degrees, whatever asks for it.
        let deg = core::f32::consts::PI / 180.0;
        let cfg = BoardConfig {
            mode: Mode::RateDamping,
            trim_rad: [MAX_TRIM_RAD, 0.0, 0.0, -MAX_TRIM_RAD],
            max_fin_rad: 2.0 * deg,
            ..Default::default()
        };
        assert_eq!(cfg.check(), Ok(()));
        let mut b = Board::new(cfg);
        let max = b.max_fin_rad();
        assert_eq!(b.trim_rad(), [max, 0.0, 0.0, -max]);
        assert_eq!(b.travel_rad(0), 0.0);
        let c = b.on_sensor_frame(&frame(0, 0, G_MPS2, [0.0, 0.0, 0.0]), 0);
        assert_eq!(c.fin_rad, [max, 0.0, 0.0, -max]);
        for k in 1..40u64 {
            let c = b.on_sensor_frame(
                &frame(k as u32, k * 1000, 50.0, [-100.0, 0.0, 0.0]),
                k * 1000,
            );
            assert!(c.fin_rad.iter().all(|f| f.abs() <= max + 1e-7), "{c:?}");
        }
        let f = b.poll(1_000_000).unwrap();
        assert_eq!(f.fin_rad, [max, 0.0, 0.0, -max]);
    }

    #[test]
    fn an_actuator_test_drives_one_fin_about_its_trim_then_the_mode_returns() {
        let trims = [0.0, 0.03, 0.0, -0.02];
        let mut b = Board::new(BoardConfig {
            trim_rad: trims,
            ..Default::default()
        });
        b.on_hello(&host_hello()).unwrap();
        let max = b.max_fin_rad();
        let t0 = 1_000_000;
        let ack = b.on_actuator_test(&test_req(1, 1.0, 100), t0);
        assert_eq!(ack, ActuatorTestAck { fin: 1, result: 0 });
        let c = b.on_sensor_frame(&frame(0, 0, G_MPS2, [0.0; 3]), t0 + 1000);
        assert_eq!(c.flags, status::ACTUATOR_TEST);
        assert!((c.fin_rad[1] - max).abs() < 1e-6, "{:?}", c.fin_rad); // trim + (max - trim)
        assert_eq!(
            [c.fin_rad[0], c.fin_rad[2], c.fin_rad[3]],
            [0.0, 0.0, -0.02]
        );
        // -1 is symmetric about the trim; a new request replaces the old one.
        b.on_actuator_test(&test_req(1, -1.0, 100), t0 + 2000);
        let c = b.on_sensor_frame(&frame(1, 2000, G_MPS2, [0.0; 3]), t0 + 3000);
        assert!((c.fin_rad[1] - (0.03 - (max - 0.03))).abs() < 1e-6);
        b.on_actuator_test(&test_req(3, 0.5, 100), t0 + 4000);
        let c = b.on_sensor_frame(&frame(2, 4000, G_MPS2, [0.0; 3]), t0 + 5000);
        assert!((c.fin_rad[3] - (-0.02 + 0.5 * (max - 0.02))).abs() < 1e-6);
        assert_eq!(c.fin_rad[1], 0.03);
        // The hold ends on board time: back to the mode (neutral: the trims), no flag.
        let c = b.on_sensor_frame(&frame(3, 6000, G_MPS2, [0.0; 3]), t0 + 4000 + 100_000);
        assert_eq!((c.fin_rad, c.flags), (trims, 0));
        assert!(!b.in_actuator_test());
        // hold 0 ends a test at once.
        b.on_actuator_test(&test_req(0, 1.0, 5000), t0 + 200_000);
        assert!(b.in_actuator_test());
        b.on_actuator_test(&test_req(0, 0.0, 0), t0 + 201_000);
        assert!(!b.in_actuator_test());
        assert_eq!(b.counters().actuator_tests, 5);
        // Through on_message too.
        assert_eq!(
            b.on_message(&Message::ActuatorTest(test_req(2, 0.1, 10)), t0),
            Some(Message::ActuatorTestAck(ActuatorTestAck {
                fin: 2,
                result: 0
            }))
        );
    }

    #[test]
    fn actuator_tests_are_refused_in_flight_and_in_failsafe_and_a_launch_ends_one() {
        use actuator_test::result::*;
        let mut b = Board::new(BoardConfig::default());
        b.on_sensor_frame(&frame(0, 0, G_MPS2, [0.0; 3]), 0);
        assert_eq!(
            b.on_actuator_test(&test_req(0, 1.0, 5000), 1000).result,
            ACCEPTED
        );
        // Ignition during the test: the launch ends it at its detection.
        let mut last = None;
        for k in 1..30u64 {
            last = Some(b.on_sensor_frame(&frame(k as u32, k * 1000, 50.0, [0.0; 3]), k * 1000));
        }
        let c = last.unwrap();
        assert_eq!(c.flags, status::LAUNCHED);
        assert_eq!(c.fin_rad, [0.0; 4]);
        let ack = b.on_actuator_test(&test_req(2, 1.0, 100), 40_000);
        assert_eq!(
            ack,
            ActuatorTestAck {
                fin: 2,
                result: REFUSED_LAUNCHED
            }
        );
        let c = b.on_sensor_frame(&frame(30, 30_000, 50.0, [0.0; 3]), 41_000);
        assert_eq!((c.fin_rad, c.flags), ([0.0; 4], status::LAUNCHED));
        // Failsafe: refused until frames resume.
        let mut b = Board::new(BoardConfig::default());
        b.on_sensor_frame(&frame(0, 0, G_MPS2, [0.0; 3]), 0);
        b.poll(500_000).unwrap();
        assert_eq!(
            b.on_actuator_test(&test_req(0, 1.0, 100), 500_001).result,
            REFUSED_FAILSAFE
        );
        assert_eq!(b.counters().actuator_tests_refused, 1);
        // The controller check needs rate damping.
        b.on_sensor_frame(&frame(1, 2000, G_MPS2, [0.0; 3]), 600_000);
        assert_eq!(
            b.on_actuator_test(&test_req(actuator_test::CONTROLLER, 0.0, 100), 600_001)
                .result,
            REFUSED_NOT_DAMPING
        );
        // Out-of-range values (the decoders refuse them) are refused, never panic nor move a
        // fin; a valid request is then accepted.
        let refused = b.counters().actuator_tests_refused;
        let ack = b.on_actuator_test(&test_req(200, f32::NAN, 60_000), 600_002);
        assert_eq!(ack.fin, actuator_test::CONTROLLER);
        assert_eq!(ack.result, REFUSED_INVALID);
        assert!(!b.in_actuator_test());
        for bad in [test_req(1, 1.5, 100), test_req(1, 0.5, 60_000)] {
            assert_eq!(b.on_actuator_test(&bad, 600_003).result, REFUSED_INVALID);
            assert!(!b.in_actuator_test());
        }
        assert_eq!(b.counters().actuator_tests_refused, refused + 3);
        assert_eq!(
            b.on_actuator_test(&test_req(1, 0.5, 100), 600_004).result,
            ACCEPTED
        );
        assert!(b.in_actuator_test());
    }

    #[test]
    fn the_controller_check_runs_rate_damping_on_the_pad() {
        let trims = [0.01, 0.0, 0.0, 0.0];
        let mut b = Board::new(BoardConfig {
            mode: Mode::RateDamping,
            trim_rad: trims,
            ..Default::default()
        });
        // Without the check the pad output ignores the gyro.
        let c = b.on_sensor_frame(&frame(0, 0, G_MPS2, [0.0, 1.0, 0.0]), 0);
        assert_eq!(c.fin_rad, trims);
        let ack = b.on_actuator_test(&test_req(actuator_test::CONTROLLER, 0.0, 500), 1000);
        assert_eq!(ack.result, actuator_test::result::ACCEPTED);
        // A nose-up pitch rate: delta_A - delta_C = -k_q q about the trims.
        let c = b.on_sensor_frame(&frame(1, 2000, G_MPS2, [0.0, 1.0, 0.0]), 2000);
        assert_eq!(c.flags, status::ACTUATOR_TEST);
        let d: [f32; 4] = core::array::from_fn(|i| c.fin_rad[i] - trims[i]);
        assert!(
            (d[0] - d[2] + 0.1).abs() < 1e-6 && d[1] == 0.0 && d[3] == 0.0,
            "{d:?}"
        );
        assert!(b.launch_us().is_none());
    }
}
