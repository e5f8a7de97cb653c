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

use crate::controller::{Controller, Gains, Mode};
use crate::launch::{LaunchConfig, LaunchDetector};
use crate::recovery::{ApogeeConfig, ApogeeDetector, DeployReason};
use crate::sequence::SequenceTable;
use core::fmt;
use protocol::message::{
    status, FinCommand, Heartbeat, Hello, Message, SensorFrame, PROTOCOL_VERSION,
};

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
}

impl Board {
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
        let fin_rad = self.controller.update(f, self.detector.launch_us());
        inc(&mut self.counters.commands);
        FinCommand {
            seq: f.seq,
            fin_rad,
            flags: self.flags(),
        }
    }

    /// Check the failsafe timer at board time `now_us`; call it whenever the link is idle.
    /// Returns the failsafe command once, when the failsafe engages.
    pub fn poll(&mut self, now_us: u64) -> Option<FinCommand> {
        let last = self.last_frame_now_us?;
        if self.failsafe || now_us.saturating_sub(last) <= self.failsafe_timeout_us {
            return None;
        }
        self.failsafe = true;
        inc(&mut self.counters.failsafe_entries);
        inc(&mut self.counters.commands);
        Some(FinCommand {
            seq: self.last_seq.unwrap_or(0),
            fin_rad: [0.0; 4],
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
    /// peer learns our version), SensorFrame -> FinCommand, a host Heartbeat -> nothing, a
    /// FinCommand -> nothing (counted as unexpected).
    pub fn on_message(&mut self, m: &Message, now_us: u64) -> Option<Message> {
        match m {
            Message::Hello(h) => Some(Message::Hello(match self.on_hello(h) {
                Ok(r) => r,
                Err(HelloError::VersionMismatch { reply, .. }) => reply,
            })),
            Message::SensorFrame(f) => Some(Message::FinCommand(self.on_sensor_frame(f, now_us))),
            Message::Heartbeat(_) => None,
            Message::FinCommand(_) => {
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
}
