//! `sim-host preflight --link LINK --protocol P`: the check before flight.
//!
//! The host opens the link as `run` does (`replay_log::connect`: the Hello exchange in
//! postcard), streams pad sensor frames at the frame rate (the vehicle at rest on the rail
//! before ignition, through the same sensor models and noise as `run`), and then:
//!
//! 1. takes the board's answers on the pad as its **trims** (the controller asks nothing
//!    before the launch, so each fin sits at its trim) and fails a trim beyond
//!    `--max-trim-deg`;
//! 2. asks each fin A-D in turn to go to each `--steps` target (-1..1 of its travel about its
//!    trim, `max_fin - |trim|`) and checks the answered angle: **direction** (a larger target,
//!    a larger angle: a positive deflection, which per docs/CONVENTIONS.md pushes A -z, B +y,
//!    C +z, D -y), **travel** (`trim + target * travel` within `--tolerance-deg`, so +1 and -1
//!    are symmetric about the trim) and that the **other fins** stay at their trims;
//! 3. where the board is in rate damping, runs its controller check: a roll, pitch and yaw
//!    rate of `--damping-rate-dps` each way on the pad frames' gyro, and the fins must give the
//!    moment that opposes it (docs/CONVENTIONS.md: all four positive roll negatively,
//!    A - C > 0 pitches up, B - D > 0 yaws right) and none on the other axes;
//! 4. measures the frame-to-command latency (p50/p99/max) over every answered frame.
//!
//! It prints a pass/fail table (`--json`: one object) and exits non-zero on any fail. A board
//! that does not answer is an error after `--timeout-ms` (postcard: no Hello in 3 s).
use super::replay_log::{connect, BoardLink};
use super::run::{build_sensors, check_rates, vehicle_max_fin_rad};
use super::simulate::build_flight;
use crate::hil::clock::{Clock, MonotonicClock};
use crate::hil::codec::ProtocolKind;
use crate::hil::session::{frame_of, merge, Arrived, Outgoing};
use crate::sensors::{SensorSample, Sensors, Truth};
use nalgebra::Vector3;
use protocol::link::LinkSpec;
use protocol::mavlink::ActuatorTestError;
use protocol::{actuator_test, status, ActuatorTest, ActuatorTestAck, FinCommand, SensorFrame};
use serde_json::json;
use std::time::Duration;

use firmware_proto::board::FIN_NAMES as FINS;
/// Where a positive deflection of each fin pushes (docs/CONVENTIONS.md, "Canards A-D").
const PUSHES: [&str; 4] = ["-z", "+y", "+z", "-y"];

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// serial:PATH[:BAUD], udpin:ADDR:PORT, udpout:HOST:PORT, tcpin:ADDR:PORT, tcpout:HOST:PORT.
    #[arg(long)]
    pub link: String,
    #[arg(long, value_enum, default_value = "postcard")]
    pub protocol: ProtocolKind,
    /// The vehicle whose sensors read the pad (a built-in or a vehicle TOML file).
    #[arg(long, default_value = "elektron-1")]
    pub vehicle: String,
    /// A built-in site or a site TOML file (default: the vehicle's).
    #[arg(long)]
    pub site: Option<String>,
    /// Sensor error models (TOML); default: the vehicle file's [sensors], else built-in.
    #[arg(long)]
    pub sensors: Option<String>,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Rate the sensor models are stepped at, Hz.
    #[arg(long, default_value_t = 1000)]
    pub rate_hz: u64,
    /// Sensor frame rate, Hz (must divide --rate-hz).
    #[arg(long, default_value_t = 500)]
    pub frame_rate_hz: u64,
    /// The deflection limit the host announces, deg (default: the vehicle's, as `run`); in
    /// MAVLink (no Hello) also the scale of the board's controls, so it must be the board's
    /// limit. Postcard uses the board's Hello.
    #[arg(long)]
    pub max_fin_deg: Option<f32>,
    /// The targets each fin is asked for, -1..1 of its travel about its trim.
    #[arg(long, default_value = "-1,-0.5,0,0.5,1", allow_hyphen_values = true)]
    pub steps: String,
    /// How far an answered angle may be from the expected one, deg.
    #[arg(long, default_value_t = 0.5)]
    pub tolerance_deg: f64,
    /// The largest trim that passes, deg (the board's own configuration limit,
    /// `firmware_proto::MAX_TRIM_RAD`, is 3 deg).
    #[arg(long, default_value_t = 3.0)]
    pub max_trim_deg: f64,
    /// The body rate fed on the pad frames' gyro for the damping check, deg/s.
    #[arg(long, default_value_t = 30.0)]
    pub damping_rate_dps: f64,
    /// Frames streamed at each step before its answer is read, ms.
    #[arg(long, default_value_t = 20)]
    pub settle_ms: u64,
    /// The p99 frame-to-command latency that passes, ms [default: one frame period].
    #[arg(long)]
    pub max_latency_ms: Option<f64>,
    /// How long to wait for the board's first answers and for each actuator-test answer, ms.
    #[arg(long, default_value_t = 1000)]
    pub timeout_ms: u64,
    #[arg(long)]
    pub json: bool,
}

impl Args {
    /// The command line's defaults on `link` in `protocol` (for tests and other callers).
    pub fn new(link: String, protocol: ProtocolKind) -> Args {
        Args {
            link,
            protocol,
            vehicle: "elektron-1".into(),
            site: None,
            sensors: None,
            seed: 1,
            rate_hz: 1000,
            frame_rate_hz: 500,
            max_fin_deg: None,
            steps: "-1,-0.5,0,0.5,1".into(),
            tolerance_deg: 0.5,
            max_trim_deg: 3.0,
            damping_rate_dps: 30.0,
            settle_ms: 20,
            max_latency_ms: None,
            timeout_ms: 1000,
            json: false,
        }
    }
}

/// Pad sensor frames: the vehicle at rest on the rail before ignition, through `run`'s
/// sensor models, with an optional body rate added (the damping check).
pub struct PadFrames {
    /// The vehicle's deflection limit, rad (the default the host announces).
    pub vehicle_max_fin_rad: f32,
    sensors: Sensors,
    truth: Truth,
    rate_hz: u64,
    ticks_per_frame: u64,
    tick: u64,
    seq: u32,
}

impl PadFrames {
    pub fn new(a: &Args) -> anyhow::Result<PadFrames> {
        check_rates(a.rate_hz, a.frame_rate_hz)?;
        let (flight, site) = build_flight(&a.vehicle, a.site.as_deref())?;
        let sensors = build_sensors(a.sensors.as_deref(), &flight, &site, a.seed, a.rate_hz)?;
        // At rest on the rail a second before ignition (no thrust before t = 0).
        let (_, loads) = flight
            .model
            .derivative(-1.0, &flight.x, flight.mode, &flight.inputs);
        Ok(PadFrames {
            vehicle_max_fin_rad: vehicle_max_fin_rad(&flight),
            sensors,
            truth: Truth::from_flight_loads(&flight, &loads),
            rate_hz: a.rate_hz,
            ticks_per_frame: a.rate_hz / a.frame_rate_hz,
            tick: 0,
            seq: 0,
        })
    }

    /// The next frame, the sensors stepped over its ticks with `extra_radps` added to the
    /// body rates; `fresh` marks the samples that fell due, as in `run`.
    pub fn next_frame(&mut self, extra_radps: [f64; 3]) -> SensorFrame {
        let mut pending: Option<SensorSample> = None;
        for _ in 0..self.ticks_per_frame {
            let mut t = self.truth;
            t.t_s = self.tick as f64 / self.rate_hz as f64;
            t.omega_b_radps += Vector3::from(extra_radps);
            let s = self.sensors.sample(&t);
            match pending.as_mut() {
                Some(p) => merge(p, &s),
                None => pending = Some(s),
            }
            self.tick += 1;
        }
        let f = pending.map(|p| frame_of(self.seq, &p)).unwrap_or_default();
        self.seq = self.seq.wrapping_add(1);
        f
    }
}

/// The link, the pad frames on their schedule, and every answer by frame.
struct Bench {
    link: BoardLink,
    pad: PadFrames,
    clock: MonotonicClock,
    start_ns: u64,
    period_ns: u64,
    sent: u64,
    answers: Vec<Option<FinCommand>>,
    failsafes: u64,
    timeout: Duration,
}

impl Bench {
    /// Read answers until board time `until_ns` (at least one non-blocking read).
    fn read_until(&mut self, until_ns: u64) {
        let (answers, failsafes) = (&mut self.answers, &mut self.failsafes);
        let mut take = |a: Arrived| {
            if a.cmd.flags & status::FAILSAFE != 0 {
                *failsafes += 1;
            } else if let Some(slot) = answers.get_mut(a.cmd.seq as usize) {
                *slot = Some(a.cmd);
            }
        };
        self.link.rx.poll(Duration::ZERO, &mut take);
        loop {
            let now = self.clock.now_ns();
            if now >= until_ns {
                break;
            }
            let wait = Duration::from_nanos((until_ns - now).min(2_000_000));
            self.link.rx.poll(wait, &mut take);
        }
    }

    /// Send the next pad frame when it is due, reading answers meanwhile.
    fn frame(&mut self, extra_radps: [f64; 3]) {
        self.read_until(self.start_ns + self.sent * self.period_ns);
        let f = self.pad.next_frame(extra_radps);
        self.answers.push(None);
        self.link.tx.send_items(&[Outgoing::Frame(f)]);
        self.link.tx.poll_heartbeat(self.clock.now_ns());
        self.sent += 1;
    }

    /// Stream `n` frames; the answers to them that came by the time the next one is due.
    fn frames(&mut self, n: u64, extra_radps: [f64; 3]) -> Vec<FinCommand> {
        let first = self.answers.len();
        for _ in 0..n {
            self.frame(extra_radps);
        }
        self.read_until(self.start_ns + self.sent * self.period_ns);
        self.answers[first..].iter().flatten().copied().collect()
    }

    /// Stream `settle` frames, then more until an answer driven by the actuator test has
    /// come (a stalled host or a slow link), at most the timeout; the last such answer to
    /// the frames streamed here.
    fn tested_answer(&mut self, settle: u64, extra_radps: [f64; 3]) -> Option<FinCommand> {
        self.answer_where(settle, extra_radps, true)
    }

    /// [`Bench::tested_answer`] for an answer with (`tested`) or without the ACTUATOR_TEST bit.
    fn answer_where(
        &mut self,
        settle: u64,
        extra_radps: [f64; 3],
        tested: bool,
    ) -> Option<FinCommand> {
        let first = self.answers.len();
        self.frames(settle, extra_radps);
        let t0 = self.clock.now_ns();
        loop {
            let found = self.answers[first..]
                .iter()
                .flatten()
                .rev()
                .find(|c| (c.flags & status::ACTUATOR_TEST != 0) == tested);
            if let Some(c) = found {
                return Some(*c);
            }
            if self.clock.now_ns() - t0 > self.timeout.as_nanos() as u64 {
                return None;
            }
            self.frame(extra_radps);
        }
    }

    /// Ask for an actuator test and stream frames until its answer (or the timeout): the
    /// first answer after the request that names its fin (a late answer to an earlier
    /// request, for another fin, is skipped).
    fn request(&mut self, t: ActuatorTest) -> Result<ActuatorTestAck, String> {
        let n0 = self.link.rx.report.test_acks.len();
        self.link.tx.send_items(&[Outgoing::ActuatorTest(t)]);
        let t0 = self.clock.now_ns();
        loop {
            let answer = self.link.rx.report.test_acks
                [n0.min(self.link.rx.report.test_acks.len())..]
                .iter()
                .find(|r| r.as_ref().map_or(true, |a| a.fin == t.fin));
            if let Some(r) = answer {
                return (*r).map_err(|e: ActuatorTestError| format!("the board answered: {e}"));
            }
            if self.clock.now_ns() - t0 > self.timeout.as_nanos() as u64 {
                return Err(format!(
                    "no answer within {} ms (a board without actuator tests?)",
                    self.timeout.as_millis()
                ));
            }
            self.frame([0.0; 3]);
        }
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    pub name: String,
    pub fin: Option<char>,
    /// None: skipped (does not apply to this board).
    pub passed: Option<bool>,
    pub detail: String,
}

fn check(name: &str, fin: Option<char>, passed: bool, detail: String) -> Check {
    Check {
        name: name.to_string(),
        fin,
        passed: Some(passed),
        detail,
    }
}

fn refusal(r: u8) -> &'static str {
    match r {
        actuator_test::result::REFUSED_LAUNCHED => "refused: the board has detected a launch",
        actuator_test::result::REFUSED_FAILSAFE => "refused: the board is in failsafe",
        actuator_test::result::REFUSED_NOT_DAMPING => {
            "refused: the board is not in rate-damping mode"
        }
        actuator_test::result::REFUSED_INVALID => "refused: a value out of range",
        _ => "accepted",
    }
}

/// One fin's step: the target asked, the angle expected and the one answered (deg), and the
/// largest offset of the other fins from their trims.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub target: f32,
    pub expected_deg: f64,
    pub measured_deg: Option<f64>,
    pub others_off_deg: f64,
}

fn deg(rad: f32) -> f64 {
    f64::from(rad).to_degrees()
}

/// The moments (roll, pitch, yaw sense) a set of deflections gives, per CONVENTIONS.md:
/// all four positive roll negatively, A - C > 0 pitches up, B - D > 0 yaws right.
pub fn moment_senses(d: [f64; 4]) -> [f64; 3] {
    [-(d[0] + d[1] + d[2] + d[3]), d[0] - d[2], d[1] - d[3]]
}

/// What the whole check found.
pub struct Outcome {
    pub checks: Vec<Check>,
    pub trims_deg: [f64; 4],
    pub max_fin_deg: f64,
    pub steps: Vec<Vec<Step>>,
    pub latency: serde_json::Value,
    pub frames_sent: u64,
    pub frames_answered: usize,
    pub board_failsafes: u64,
}

impl Outcome {
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed != Some(false))
    }
}

/// Targets per fin at most: four fins' worth and the controller check stay within the
/// answers the host keeps ([`crate::hil::link_io::MAX_TEST_ACKS`]).
const MAX_STEPS: usize = 32;

fn parse_steps(s: &str) -> anyhow::Result<Vec<f32>> {
    let mut v = Vec::new();
    for x in s.split(',') {
        let t: f32 = x
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("--steps: `{x}` is not a number"))?;
        if !(-1.0..=1.0).contains(&t) {
            anyhow::bail!("--steps: {t} is outside -1..1");
        }
        v.push(t);
    }
    v.sort_by(f32::total_cmp);
    v.dedup();
    if !(v.contains(&-1.0) && v.contains(&1.0) && v.len() >= 2) {
        anyhow::bail!("--steps must include -1 and 1 (the full travel), got `{s}`");
    }
    if v.len() > MAX_STEPS {
        anyhow::bail!(
            "--steps: {} targets, at most {MAX_STEPS} (the host keeps {} answers per run)",
            v.len(),
            crate::hil::link_io::MAX_TEST_ACKS
        );
    }
    Ok(v)
}

/// Run the check on the link (the library path of `sim-host preflight`).
pub fn preflight(a: &Args) -> anyhow::Result<Outcome> {
    let steps = parse_steps(&a.steps)?;
    for (k, v) in [
        ("--tolerance-deg", a.tolerance_deg),
        ("--max-trim-deg", a.max_trim_deg),
        ("--damping-rate-dps", a.damping_rate_dps),
    ] {
        if !(v.is_finite() && v > 0.0) {
            anyhow::bail!("{k} must be > 0, got {v}");
        }
    }
    if let Some(m) = a.max_fin_deg.filter(|m| !(m.is_finite() && *m > 0.0)) {
        anyhow::bail!("--max-fin-deg must be > 0, got {m}");
    }
    let pad = PadFrames::new(a)?;
    let spec: LinkSpec = a
        .link
        .parse()
        .map_err(|e| anyhow::anyhow!("--link {}: {e}", a.link))?;
    let host_max_rad = a
        .max_fin_deg
        .map_or(pad.vehicle_max_fin_rad, f32::to_radians);
    let link = connect(
        &spec,
        a.protocol,
        host_max_rad,
        u16::try_from(a.frame_rate_hz).unwrap_or(u16::MAX),
    )?;
    // The limit in force: the board's Hello (postcard), else ours (MAVLink has no Hello).
    let max_rad = link
        .board_hello
        .map(|h| h.max_fin_rad)
        .filter(|m| m.is_finite() && *m > 0.0)
        .unwrap_or(host_max_rad);
    let clock = MonotonicClock;
    let period_ns = 1_000_000_000 / a.frame_rate_hz;
    let mut b = Bench {
        link,
        pad,
        clock,
        start_ns: clock.now_ns(),
        period_ns,
        sent: 0,
        answers: Vec::new(),
        failsafes: 0,
        timeout: Duration::from_millis(a.timeout_ms),
    };
    let settle = (a.settle_ms.saturating_mul(a.frame_rate_hz) / 1000).max(2);
    let tol = a.tolerance_deg;
    let mut checks = Vec::new();

    // The board answers, on the pad: its angles now are the trims.
    let mut warm = b.frames(settle, [0.0; 3]);
    let give_up = clock
        .now_ns()
        .saturating_add(u64::try_from(b.timeout.as_nanos()).unwrap_or(u64::MAX));
    while warm.is_empty() && clock.now_ns() < give_up {
        warm = b.frames(settle, [0.0; 3]);
    }
    let Some(pad_answer) = warm.last().copied() else {
        anyhow::bail!(
            "the board on {} answered none of {} sensor frames in {} ms (is it running, on this link, speaking {}?)",
            a.link,
            b.sent,
            a.timeout_ms,
            a.protocol.name()
        );
    };
    let on_pad = pad_answer.flags & status::LAUNCHED == 0;
    checks.push(check(
        "on the pad",
        None,
        on_pad,
        if on_pad {
            "no launch detected".into()
        } else {
            "the board reports a detected launch: tests are refused until a new run".into()
        },
    ));
    let trims_deg = pad_answer.fin_rad.map(deg);
    for (i, &t) in trims_deg.iter().enumerate() {
        checks.push(check(
            "trim",
            Some(FINS[i]),
            t.abs() <= a.max_trim_deg,
            format!("{t:+.2} deg (limit {:.1})", a.max_trim_deg),
        ));
    }

    // Each fin through the steps.
    let hold_ms = (a.settle_ms.saturating_add(a.timeout_ms).saturating_add(500))
        .min(u64::from(actuator_test::MAX_HOLD_MS)) as u16;
    let mut all_steps = Vec::new();
    for (fin, &fin_name) in FINS.iter().enumerate() {
        let name = Some(fin_name);
        let trim = f64::from(pad_answer.fin_rad[fin]);
        let travel = f64::from(max_rad) - trim.abs();
        let mut got = Vec::new();
        let mut refused = None;
        for &target in &steps {
            let req = ActuatorTest {
                fin: fin as u8,
                target,
                hold_ms,
            };
            match b.request(req) {
                Ok(ack) if ack.result == actuator_test::result::ACCEPTED => {}
                Ok(ack) => {
                    refused = Some(refusal(ack.result).to_string());
                    break;
                }
                Err(e) => {
                    refused = Some(e);
                    break;
                }
            }
            let answer = b.tested_answer(settle, [0.0; 3]);
            let others_off = answer.map_or(0.0, |c| {
                (0..4)
                    .filter(|&j| j != fin)
                    .map(|j| (deg(c.fin_rad[j]) - trims_deg[j]).abs())
                    .fold(0.0, f64::max)
            });
            got.push(Step {
                target,
                expected_deg: (trim + f64::from(target) * travel).to_degrees(),
                measured_deg: answer.map(|c| deg(c.fin_rad[fin])),
                others_off_deg: others_off,
            });
        }
        // End the test: the board goes back to its mode.
        let _ = b.request(ActuatorTest {
            fin: fin as u8,
            target: 0.0,
            hold_ms: 0,
        });
        if let Some(why) = refused {
            checks.push(check("actuator test", name, false, why));
            all_steps.push(got);
            continue;
        }
        checks.extend(fin_checks(fin, &got, tol));
        all_steps.push(got);
    }
    let back = b.answer_where(settle, [0.0; 3], false);
    let released =
        back.is_some_and(|c| (0..4).all(|j| (deg(c.fin_rad[j]) - trims_deg[j]).abs() <= tol));
    checks.push(check(
        "back to its mode",
        None,
        released,
        if released {
            "after the tests every fin is at its trim".into()
        } else {
            match back {
                Some(c) => format!(
                    "after the tests the board answers {:?} deg",
                    c.fin_rad.map(deg)
                ),
                None => "after the tests the board still answers with its test".into(),
            }
        },
    ));

    checks.extend(damping_checks(&mut b, a, settle));

    let latency = b.link.rx.report.latency.summary_json();
    let limit_ms = a.max_latency_ms.unwrap_or(1000.0 / a.frame_rate_hz as f64);
    let p99_us = latency["p99"].as_f64().unwrap_or(f64::INFINITY);
    checks.push(check(
        "latency",
        None,
        p99_us <= limit_ms * 1000.0,
        format!(
            "frame to command p50 {:.0} us, p99 {:.0} us, max {:.0} us over {} frames (p99 limit {:.0} us)",
            latency["p50"].as_f64().unwrap_or(0.0),
            p99_us,
            latency["max"].as_f64().unwrap_or(0.0),
            latency["count"],
            limit_ms * 1000.0
        ),
    ));
    let frames_answered = b.answers.iter().flatten().count();
    Ok(Outcome {
        checks,
        trims_deg,
        max_fin_deg: deg(max_rad),
        steps: all_steps,
        latency,
        frames_sent: b.sent,
        frames_answered,
        board_failsafes: b.failsafes,
    })
}

/// Direction, travel and the other fins for one fin's steps (sorted by target).
pub fn fin_checks(fin: usize, steps: &[Step], tol_deg: f64) -> Vec<Check> {
    let (Some(&fin_name), false) = (FINS.get(fin), steps.is_empty()) else {
        return Vec::new();
    };
    let name = Some(fin_name);
    let missing: Vec<String> = steps
        .iter()
        .filter(|s| s.measured_deg.is_none())
        .map(|s| format!("{:+}", s.target))
        .collect();
    if !missing.is_empty() {
        return vec![check(
            "actuator test",
            name,
            false,
            format!(
                "no answer carried the test at target {}",
                missing.join(", ")
            ),
        )];
    }
    let m: Vec<f64> = steps.iter().filter_map(|s| s.measured_deg).collect();
    let (lo, hi) = (m[0], m[m.len() - 1]);
    let rising = m.windows(2).all(|w| w[1] > w[0]);
    let direction = check(
        "direction",
        name,
        rising,
        format!(
            "{:+} -> {lo:+.2} deg, {:+} -> {hi:+.2} deg ({} of +1 pushes {}){}",
            steps[0].target,
            steps[steps.len() - 1].target,
            FINS[fin],
            PUSHES[fin],
            if rising {
                ""
            } else {
                ": not rising with the target (reversed?)"
            }
        ),
    );
    let worst = steps
        .iter()
        .map(|s| {
            (
                s,
                (s.measured_deg.unwrap_or(f64::NAN) - s.expected_deg).abs(),
            )
        })
        .fold((&steps[0], 0.0), |w, x| if x.1 > w.1 { x } else { w });
    let travel = check(
        "travel",
        name,
        worst.1 <= tol_deg,
        format!(
            "worst {:.2} deg off at {:+} (expected {:+.2}, got {:+.2} deg)",
            worst.1,
            worst.0.target,
            worst.0.expected_deg,
            worst.0.measured_deg.unwrap_or(f64::NAN)
        ),
    );
    let others = steps.iter().map(|s| s.others_off_deg).fold(0.0, f64::max);
    let still = check(
        "other fins at trim",
        name,
        others <= tol_deg,
        format!("largest offset {others:.2} deg"),
    );
    vec![direction, travel, still]
}

/// The controller check: a rate on each axis, each way; the moment must oppose it.
fn damping_checks(b: &mut Bench, a: &Args, settle: u64) -> Vec<Check> {
    let names = ["damping roll", "damping pitch", "damping yaw"];
    let rate = a.damping_rate_dps.to_radians();
    let req = ActuatorTest {
        fin: actuator_test::CONTROLLER,
        target: 0.0,
        hold_ms: actuator_test::MAX_HOLD_MS,
    };
    let skipped = |why: String| -> Vec<Check> {
        names
            .iter()
            .map(|n| Check {
                name: n.to_string(),
                fin: None,
                passed: None,
                detail: why.clone(),
            })
            .collect()
    };
    match b.request(req) {
        Ok(ack) if ack.result == actuator_test::result::REFUSED_NOT_DAMPING => {
            return skipped("skipped: the board is not in rate-damping mode".into())
        }
        Ok(ack) if ack.result != actuator_test::result::ACCEPTED => {
            return names
                .iter()
                .map(|n| check(n, None, false, refusal(ack.result).into()))
                .collect()
        }
        Err(e) => {
            return names
                .iter()
                .map(|n| check(n, None, false, e.clone()))
                .collect()
        }
        Ok(_) => {}
    }
    // What the controller asks at rest (the gyro's bias and Earth rate), then each rate.
    let rest = b.tested_answer(settle, [0.0; 3]);
    let mut out = Vec::new();
    for axis in 0..3 {
        let mut ok = true;
        let mut detail = Vec::new();
        for sign in [1.0, -1.0] {
            let mut extra = [0.0; 3];
            extra[axis] = sign * rate;
            let got = b.tested_answer(settle, extra);
            let (Some(r), Some(g)) = (rest, got) else {
                ok = false;
                detail.push("no answer carried the controller check".to_string());
                break;
            };
            let d: [f64; 4] = core::array::from_fn(|i| deg(g.fin_rad[i]) - deg(r.fin_rad[i]));
            let m = moment_senses(d);
            let opposes = m[axis] * sign < -a.tolerance_deg;
            let cross = (0..3)
                .filter(|&k| k != axis)
                .map(|k| m[k].abs())
                .fold(0.0, f64::max);
            ok &= opposes && cross <= a.tolerance_deg;
            detail.push(format!(
                "{}{:.0} deg/s -> A {:+.2} B {:+.2} C {:+.2} D {:+.2} deg ({}{})",
                if sign > 0.0 { "+" } else { "-" },
                a.damping_rate_dps,
                d[0],
                d[1],
                d[2],
                d[3],
                if opposes {
                    "opposes"
                } else {
                    "does not oppose"
                },
                if cross > a.tolerance_deg {
                    format!(", {cross:.2} deg on another axis")
                } else {
                    String::new()
                }
            ));
        }
        out.push(check(names[axis], None, ok, detail.join("; ")));
    }
    let _ = b.request(ActuatorTest { hold_ms: 0, ..req });
    out
}

fn json_of(o: &Outcome, a: &Args) -> serde_json::Value {
    json!({
        "passed": o.passed(),
        "link": a.link,
        "protocol": a.protocol.name(),
        "max_fin_deg": o.max_fin_deg,
        "tolerance_deg": a.tolerance_deg,
        "max_trim_deg": a.max_trim_deg,
        "trims_deg": o.trims_deg,
        "checks": o.checks.iter().map(|c| json!({
            "check": c.name,
            "fin": c.fin.map(String::from),
            "result": match c.passed { Some(true) => "pass", Some(false) => "fail", None => "skipped" },
            "detail": c.detail,
        })).collect::<Vec<_>>(),
        "fins": o.steps.iter().enumerate().map(|(i, s)| json!({
            "fin": FINS[i].to_string(),
            "trim_deg": o.trims_deg[i],
            "steps": s.iter().map(|s| json!({
                "target": s.target,
                "expected_deg": s.expected_deg,
                "measured_deg": s.measured_deg,
                "others_off_deg": s.others_off_deg,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "latency_us": o.latency,
        "frames_sent": o.frames_sent,
        "frames_answered": o.frames_answered,
        "board_failsafes": o.board_failsafes,
    })
}

/// The table, as printed.
pub fn table(o: &Outcome, a: &Args) -> String {
    let mut s = format!(
        "preflight on {} ({}): deflection limit {:.2} deg, tolerance {:.2} deg\n",
        a.link,
        a.protocol.name(),
        o.max_fin_deg,
        a.tolerance_deg
    );
    s += &format!("{:<20} {:<3} {:<7} detail\n", "check", "fin", "result");
    for c in &o.checks {
        s += &format!(
            "{:<20} {:<3} {:<7} {}\n",
            c.name,
            c.fin.map_or("-".to_string(), String::from),
            match c.passed {
                Some(true) => "pass",
                Some(false) => "FAIL",
                None => "skip",
            },
            c.detail
        );
    }
    let failed = o.checks.iter().filter(|c| c.passed == Some(false)).count();
    s += &if failed == 0 {
        "PREFLIGHT PASSED\n".to_string()
    } else {
        format!("PREFLIGHT FAILED: {failed} of {} checks\n", o.checks.len())
    };
    s
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let o = preflight(a)?;
    if a.json {
        super::print_json(&json_of(&o, a))?;
    } else {
        print!("{}", table(&o, a));
    }
    if !o.passed() {
        let failed: Vec<String> = o
            .checks
            .iter()
            .filter(|c| c.passed == Some(false))
            .map(|c| match c.fin {
                Some(f) => format!("{} {f}", c.name),
                None => c.name.clone(),
            })
            .collect();
        anyhow::bail!("preflight failed: {}", failed.join(", "));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(target: f32, expected: f64, measured: f64) -> Step {
        Step {
            target,
            expected_deg: expected,
            measured_deg: Some(measured),
            others_off_deg: 0.0,
        }
    }

    #[test]
    fn a_reversed_or_short_fin_fails_direction_or_travel() {
        let good = [
            step(-1.0, -15.0, -15.0),
            step(0.0, 0.0, 0.0),
            step(1.0, 15.0, 14.9),
        ];
        let c = fin_checks(1, &good, 0.5);
        assert!(c.iter().all(|c| c.passed == Some(true)), "{c:?}");
        assert!(c[0].detail.contains("B of +1 pushes +y"), "{}", c[0].detail);
        let reversed = [
            step(-1.0, -15.0, 15.0),
            step(0.0, 0.0, 0.0),
            step(1.0, 15.0, -15.0),
        ];
        let c = fin_checks(1, &reversed, 0.5);
        assert_eq!(
            (c[0].name.as_str(), c[0].passed),
            ("direction", Some(false))
        );
        assert_eq!(c[1].passed, Some(false));
        let short = [
            step(-1.0, -15.0, -7.5),
            step(0.0, 0.0, 0.0),
            step(1.0, 15.0, 7.5),
        ];
        let c = fin_checks(2, &short, 0.5);
        assert_eq!(c[0].passed, Some(true));
        assert_eq!((c[1].name.as_str(), c[1].passed), ("travel", Some(false)));
        assert!(c[1].detail.contains("7.50 deg off"), "{}", c[1].detail);
        let mut missing = good;
        missing[2].measured_deg = None;
        let c = fin_checks(0, &missing, 0.5);
        assert_eq!((c.len(), c[0].passed), (1, Some(false)));
    }

    #[test]
    fn moment_senses_follow_the_conventions() {
        // All four positive: a negative roll; A up C down: nose up; B - D > 0: yaw right.
        assert_eq!(moment_senses([1.0; 4]), [-4.0, 0.0, 0.0]);
        assert_eq!(moment_senses([1.0, 0.0, -1.0, 0.0]), [0.0, 2.0, 0.0]);
        assert_eq!(moment_senses([0.0, 1.0, 0.0, -1.0]), [0.0, 0.0, 2.0]);
    }

    #[test]
    fn steps_must_span_the_travel() {
        assert_eq!(
            parse_steps("1,-1,0,0.5").unwrap(),
            vec![-1.0, 0.0, 0.5, 1.0]
        );
        assert!(parse_steps("0,1").is_err());
        assert!(parse_steps("-1,2").is_err());
        assert!(parse_steps("-1,x,1").is_err());
        // At most 32 targets per fin: the host keeps 256 answers per run.
        let many: Vec<String> = (0..=32)
            .map(|i| format!("{}", -1.0 + i as f32 / 16.0))
            .collect();
        let e = parse_steps(&many.join(",")).unwrap_err().to_string();
        assert!(e.contains("33 targets, at most 32"), "{e}");
    }

    #[test]
    fn the_announced_limit_defaults_to_the_vehicles() {
        // presets/elektron-1.toml: max_deflection_deg = 15.0; the same vehicle edited to 10.
        let mut a = Args::new("udpout:127.0.0.1:9".into(), ProtocolKind::Mavlink);
        let limit = |a: &Args| PadFrames::new(a).unwrap().vehicle_max_fin_rad.to_degrees();
        assert!((limit(&a) - 15.0).abs() < 1e-4);
        let text = crate::model::vehicle::preset_text("elektron-1").unwrap();
        assert!(text.contains("max_deflection_deg = 15.0"));
        let path =
            std::env::temp_dir().join(format!("preflight-limit-{}.toml", std::process::id()));
        std::fs::write(
            &path,
            text.replace("max_deflection_deg = 15.0", "max_deflection_deg = 10.0"),
        )
        .unwrap();
        a.vehicle = path.display().to_string();
        let ten = limit(&a);
        let _ = std::fs::remove_file(&path);
        assert!((ten - 10.0).abs() < 1e-4, "{ten}");
    }

    #[test]
    fn fin_checks_of_no_steps_or_no_such_fin_are_empty() {
        assert!(fin_checks(0, &[], 0.5).is_empty());
        let one = [step(-1.0, -15.0, -15.0), step(1.0, 15.0, 15.0)];
        assert!(fin_checks(4, &one, 0.5).is_empty());
        assert!(!fin_checks(0, &one, 0.5).is_empty());
    }

    #[test]
    fn pad_frames_read_the_rocket_at_rest_on_the_rail() {
        let a = Args::new("udpout:127.0.0.1:9".into(), ProtocolKind::Postcard);
        let mut p = PadFrames::new(&a).unwrap();
        let mut accel = Vec::new();
        for k in 0..500u32 {
            let f = p.next_frame([0.0; 3]);
            assert_eq!((f.seq, f.time_us), (k, u64::from(k) * 2000 + 1000));
            if f.fresh & protocol::fresh::ACCEL != 0 {
                accel.push(f.accel_mps2);
            }
            if f.fresh & protocol::fresh::BARO != 0 {
                assert!(
                    f.pressure_pa > 90_000.0 && f.pressure_pa < 105_000.0,
                    "{f:?}"
                );
            }
        }
        assert!(accel.len() >= 250);
        let n = accel.len() as f32;
        let mean_x = accel.iter().map(|a| a[0]).sum::<f32>() / n;
        assert!((mean_x - 9.81).abs() < 0.3, "{mean_x}"); // +g on body x, no thrust
                                                          // The damping check's rate reaches the gyro.
        let f = (0..20)
            .map(|_| p.next_frame([0.5, 0.0, 0.0]))
            .filter(|f| f.fresh & protocol::fresh::GYRO != 0)
            .last()
            .expect("gyro samples");
        assert!((f.gyro_radps[0] - 0.5).abs() < 0.05, "{:?}", f.gyro_radps);
    }
}
