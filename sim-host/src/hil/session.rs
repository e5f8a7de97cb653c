//! The run: the physics thread (fixed rate against absolute deadlines, or lockstep with the
//! board), and what it hands over to the I/O side through bounded lock-free SPSC queues.
//!
//! Once it runs, the physics thread never allocates, blocks on I/O, waits on a lock or logs:
//! it pushes sensor frames to the link's sender thread (and unparks it), takes the newest fin
//! command from the link's receiver thread, and pushes one record per sensor frame to the
//! log task. In realtime it only sleeps to its deadlines (pinned to its own CPU, memory
//! locked, see [`realtime_tuning`]). In lockstep, which waits for the board by definition, it
//! owns the link: it encodes and writes each frame and blocks reading until the answer (or a
//! timeout), without the two hand-offs through the link threads; the answers applied, and so
//! the bits of the flight, are the same either way.
use super::clock::{Clock, MonotonicClock, Ticker};
use super::faults::{BoardWatch, FaultSchedule};
use super::link_io::{Receiver, ReceiverReport, Sender};
use super::stats::Histogram;
use crate::model::sequence::{Commands, Sequence};
use crate::model::sim::{Flight, Record};
use crate::sensors::{SensorSample, Sensors, Truth};
use protocol::{FinCommand, SensorFrame};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// How the loop is paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// Wall clock: each physics tick at its absolute deadline.
    Realtime,
    /// Step until a frame is due, send it, wait for the command answering it.
    Lockstep,
}

/// What to do when the board does not answer in lockstep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnTimeout {
    Stop,
    Continue,
}

/// Run parameters.
#[derive(Clone, Debug)]
pub struct RunConfig {
    pub physics_rate_hz: u64,
    pub frame_rate_hz: u64,
    pub duration_s: f64,
    pub pace: Pace,
    pub lockstep_timeout: Duration,
    pub on_timeout: OnTimeout,
    pub realtime_priority: bool,
    /// Keep flying this long after impact before stopping.
    pub after_impact_s: f64,
    /// Realtime: where the physics and link threads run (None: wherever the kernel likes).
    pub cpu_plan: Option<super::clock::CpuPlan>,
    /// Hold the CPUs' wake-up latency at 0 while the loop runs ([`super::clock::CpuLatencyHold`]).
    pub hold_cpu_latency: bool,
    /// Scripted faults (`--faults FILE`), checked before the flight; empty: none.
    pub faults: FaultSchedule,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            physics_rate_hz: 1000,
            frame_rate_hz: 500,
            duration_s: 30.0,
            pace: Pace::Realtime,
            lockstep_timeout: Duration::from_millis(1000),
            on_timeout: OnTimeout::Stop,
            realtime_priority: true,
            after_impact_s: 0.5,
            cpu_plan: None,
            hold_cpu_latency: true,
            faults: FaultSchedule::default(),
        }
    }
}

/// Physics thread -> link sender.
#[derive(Clone, Copy, Debug)]
pub enum Outgoing {
    Frame(SensorFrame),
    /// Ground truth for MAVLink's HIL_STATE_QUATERNION (lower rate).
    Truth(protocol::mavlink::TruthState),
    /// A sensor frame to send with one bit flipped (the `corrupt_bytes` fault).
    Corrupt(SensorFrame),
    /// An actuator-test request (`sim-host preflight`; never from the physics thread).
    ActuatorTest(protocol::ActuatorTest),
}

/// Link receiver -> physics thread: a decoded fin command and when it arrived.
#[derive(Clone, Copy, Debug)]
pub struct Arrived {
    pub cmd: FinCommand,
    pub arrival_ns: u64,
}

/// One log row per sensor frame: what was sent, the truth, and the command in force.
#[derive(Clone, Copy, Debug)]
pub struct RunRecord {
    pub seq: u32,
    pub sample: SensorSample,
    pub truth: Record,
    /// The board's latest command applied at this time (None before the first).
    pub cmd: Option<FinCommand>,
    /// Lateness of this tick against its deadline (realtime), us.
    pub lateness_us: f64,
    /// Bit i set while scripted fault i is active.
    pub faults_active: u32,
}

/// Counters shared between the threads (atomics only).
#[derive(Debug, Default)]
pub struct LinkCounters {
    pub frames_sent: AtomicU64,
    pub commands_received: AtomicU64,
    pub crc_errors: AtomicU64,
    pub decode_errors: AtomicU64,
    pub stale_commands: AtomicU64,
    pub send_errors: AtomicU64,
    pub recv_errors: AtomicU64,
    pub bytes_sent: AtomicU64,
    pub bytes_received: AtomicU64,
    pub lockstep_timeouts: AtomicU64,
    pub log_overflow: AtomicU64,
    pub tx_overflow: AtomicU64,
    pub stop: AtomicBool,
    /// The board's Hello (protocol version + 1, 0 while none has arrived).
    pub board_hello_version: AtomicU64,
    /// Set when the physics starts: no more Hello resends after it (a Hello resets a board).
    pub flight_started: AtomicBool,
    /// A `corrupt_bytes` fault toward the host: the receiver flips a bit in every n-th byte
    /// chunk it reads (0: off); `rx_corrupted` counts them.
    pub rx_corrupt_every: AtomicU64,
    pub rx_corrupted: AtomicU64,
    /// Frame-to-command latency so far (sum, count) and its maximum since a reader last
    /// swapped it to 0, ns: for the live dashboard.
    pub latency_sum_ns: AtomicU64,
    pub latency_count: AtomicU64,
    pub latency_max_ns: AtomicU64,
}

/// What the physics thread reports at the end.
#[derive(Debug)]
pub struct PhysicsReport {
    pub flight: Flight,
    pub steps: u64,
    pub jitter: Histogram,
    pub missed_deadlines: u64,
    pub late_ticks: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub frames: u64,
    pub commands_applied: u64,
    pub realtime_priority: Result<(), String>,
    /// What the real-time tuning got (CPU pinning, locked memory, timer slack), for the
    /// summary; empty in lockstep.
    pub tuning: Vec<String>,
    pub stopped_by_timeout: Option<String>,
    /// Lockstep: the link's receiving side ran on this thread; its report.
    pub receiver: Option<ReceiverReport>,
    /// The scripted faults, with when each started and ended.
    pub faults: FaultSchedule,
    /// The board's status changes as its answers were applied.
    pub board: BoardWatch,
}

/// The physics thread's end of the queues.
pub struct PhysicsPorts {
    pub out: Option<rtrb::Producer<Outgoing>>,
    pub cmd_in: Option<rtrb::Consumer<Arrived>>,
    pub log: Option<rtrb::Producer<RunRecord>>,
    /// The link sender thread, unparked after each push.
    pub sender: Option<std::thread::Thread>,
    /// Lockstep: the link itself. The physics thread writes each frame and reads the answer
    /// (it waits for it anyway), which saves two thread hand-offs per frame.
    pub direct: Option<(Sender, Receiver)>,
    pub counters: Arc<LinkCounters>,
}

/// Where commands come from when no board is attached.
pub enum HostCommands {
    None,
    Sequence(Sequence),
}

fn commands_from(cmd: &FinCommand) -> Commands {
    Commands {
        fin_rad: cmd.fin_rad.map(f64::from),
        tvc_pitch_rad: 0.0,
        tvc_yaw_rad: 0.0,
    }
}

/// What the applied answers left in force.
struct InForce {
    last_cmd: Option<FinCommand>,
    commands: Commands,
    applied: u64,
    board: BoardWatch,
}

impl InForce {
    /// An answer arrived: through the scripted faults (which may drop or hold it back; with
    /// none it passes), then applied.
    fn arrive(&mut self, a: Arrived, faults: &mut FaultSchedule, flight: &mut Flight) {
        if let Some(a) = faults.command_in(flight.t_s, a) {
            self.apply(&a.cmd, flight);
        }
    }

    /// Apply a board answer at run time `flight.t_s`: its fins, and its DEPLOY output (the
    /// parachute, model/recovery.rs).
    fn apply(&mut self, cmd: &FinCommand, flight: &mut Flight) {
        self.last_cmd = Some(*cmd);
        self.commands = commands_from(cmd);
        self.applied += 1;
        self.board.observe(flight.t_s, cmd.flags);
        if cmd.flags & protocol::status::DEPLOY != 0 {
            flight.command_deploy(flight.t_s);
        }
    }
}

/// Fold a tick's sample into the pending one: newer values replace older, time advances.
pub fn merge(pending: &mut SensorSample, s: &SensorSample) {
    pending.tick = s.tick;
    pending.t_s = s.t_s;
    pending.truth = s.truth;
    if s.accel_mps2.is_some() {
        pending.accel_mps2 = s.accel_mps2;
    }
    if s.gyro_radps.is_some() {
        pending.gyro_radps = s.gyro_radps;
    }
    if s.mag_ut.is_some() {
        pending.mag_ut = s.mag_ut;
    }
    if s.pressure_pa.is_some() {
        pending.pressure_pa = s.pressure_pa;
        pending.temperature_c = s.temperature_c;
    }
}

/// Convert a sensor sample into the frame that goes on the wire.
pub fn frame_of(seq: u32, s: &SensorSample) -> SensorFrame {
    let mut f = SensorFrame {
        seq,
        time_us: (s.t_s * 1e6).round() as u64,
        ..Default::default()
    };
    let v3 = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
    if let Some(a) = s.accel_mps2 {
        f.fresh |= protocol::fresh::ACCEL;
        f.accel_mps2 = v3(a);
    }
    if let Some(g) = s.gyro_radps {
        f.fresh |= protocol::fresh::GYRO;
        f.gyro_radps = v3(g);
    }
    if let Some(m) = s.mag_ut {
        f.fresh |= protocol::fresh::MAG;
        f.mag_ut = v3(m);
    }
    if let Some(p) = s.pressure_pa {
        f.fresh |= protocol::fresh::BARO;
        f.pressure_pa = p as f32;
        f.temperature_c = s.temperature_c.unwrap_or(15.0) as f32;
    }
    f
}

/// Before a realtime flight (FIFO requested): pin the physics thread to its CPU, lock the
/// memory and fault in the stack; without FIFO, at least take the timer slack down to 1 ns.
/// Returns what was done or refused, for the summary (each refusal only costs timing).
fn realtime_tuning(cfg: &RunConfig, fifo: bool) -> Vec<String> {
    use super::clock;
    let mut done = Vec::new();
    if let Some(plan) = &cfg.cpu_plan {
        done.push(match clock::pin_current_thread(&[plan.physics]) {
            Ok(()) => format!("physics on CPU {}", plan.physics),
            Err(e) => e,
        });
    }
    done.push(match clock::lock_memory() {
        Ok(()) => "memory locked".to_string(),
        Err(e) => e,
    });
    clock::prefault_stack();
    if !fifo {
        done.push(match clock::set_timer_slack_ns(1) {
            Ok(()) => "timer slack 1 ns".to_string(),
            Err(e) => e,
        });
    }
    done
}

/// The physics loop. Runs on its own thread; returns when the duration is flown, the flight
/// has ended, or (lockstep) the board did not answer and `on_timeout` is `Stop`.
pub fn physics_loop(
    mut flight: Flight,
    mut sensors: Sensors,
    cfg: &RunConfig,
    mut ports: PhysicsPorts,
    host: &HostCommands,
    truth_every_frames: u64,
) -> PhysicsReport {
    let tune = cfg.realtime_priority && cfg.pace == Pace::Realtime;
    let realtime_priority = if tune {
        super::clock::request_realtime_priority(50)
    } else {
        Err("not requested".into())
    };
    let mut tuning = Vec::new();
    let mut locked = false;
    if tune {
        tuning = realtime_tuning(cfg, realtime_priority.is_ok());
        locked = tuning.iter().any(|t| t == "memory locked");
    }
    // Realtime and lockstep alike wake a thread at every tick or answer; held until the
    // loop returns (dropped with this frame).
    let _cpu_latency = if cfg.hold_cpu_latency {
        match super::clock::hold_cpu_latency_zero() {
            Ok(h) => {
                tuning.push("CPU wake-up latency held at 0 (cpu_dma_latency)".to_string());
                Some(h)
            }
            Err(e) => {
                tuning.push(e);
                None
            }
        }
    } else {
        None
    };
    let clock = MonotonicClock;
    let rate = cfg.physics_rate_hz.max(1);
    let h = 1.0 / rate as f64;
    let frame_every = (rate / cfg.frame_rate_hz.clamp(1, rate)).max(1);
    let n_steps = (cfg.duration_s * rate as f64).round() as u64;
    let mut jitter = Histogram::new();
    let mut late_ticks = 0u64;
    let mut now = InForce {
        last_cmd: None,
        commands: Commands::default(),
        applied: 0,
        board: BoardWatch::default(),
    };
    let mut faults = cfg.faults.clone();
    let scripted = !faults.is_empty();
    let mut seq: u32 = 0;
    let mut frames = 0u64;
    let mut stopped_by_timeout = None;
    let mut impact_step: Option<u64> = None;
    let counters = ports.counters.clone();
    let mut pending = sensors.sample(&Truth::from_flight_loads(&flight, &flight.loads));
    counters.flight_started.store(true, Ordering::Release);
    let mut ticker = Ticker::start(clock, rate);
    let start_ns = ticker.t0_ns();
    let mut k: u64 = 0;
    while k < n_steps && !counters.stop.load(Ordering::Relaxed) {
        let mut lateness_ns = 0;
        if cfg.pace == Pace::Realtime {
            let tick = ticker.wait_next();
            lateness_ns = tick.lateness_ns;
            jitter.record_ns(lateness_ns);
            if lateness_ns > 0 && lateness_ns > ticker.period_ns() / 10 {
                late_ticks += 1;
            }
        }
        // The newest command in force (zero-order hold until the next one).
        // (In lockstep the wait below applies exactly the answer to each frame; a late
        // answer left in the queue is counted stale there, never applied here.)
        let faulty = scripted && faults.update(flight.t_s, &flight, &now.board);
        if scripted {
            counters
                .rx_corrupt_every
                .store(faults.rx_corrupt_every(), Ordering::Relaxed);
            while let Some(a) = faults.due(flight.t_s) {
                now.apply(&a.cmd, &mut flight);
            }
        }
        if let Some(rx) = ports.cmd_in.as_mut().filter(|_| cfg.pace == Pace::Realtime) {
            while let Ok(a) = rx.pop() {
                now.arrive(a, &mut faults, &mut flight);
            }
        } else if let HostCommands::Sequence(s) = host {
            now.commands = s.sample(flight.t_s);
        }
        if faulty {
            let mut stuck = now.commands;
            faults.fins(&mut stuck.fin_rad);
            flight.step_rk4(h, &stuck);
        } else {
            flight.step_rk4(h, &now.commands);
        }
        k += 1;
        flight.t_s = k as f64 * h; // the clock never drifts
                                   // Sensors run at their own rates on every physics tick; a frame carries every
                                   // sample that fell due since the previous frame (the `fresh` bits).
        let mut tick_sample = sensors.sample(&Truth::from_flight_loads(&flight, &flight.loads));
        if faulty {
            faults.sensor(&mut tick_sample);
        }
        merge(&mut pending, &tick_sample);
        if k.is_multiple_of(frame_every) {
            let sample = pending;
            pending = SensorSample {
                accel_mps2: None,
                gyro_radps: None,
                mag_ut: None,
                pressure_pa: None,
                temperature_c: None,
                ..tick_sample
            };
            let frame = frame_of(seq, &sample);
            let with_truth = truth_every_frames > 0 && frames.is_multiple_of(truth_every_frames);
            // Scripted link faults: a frame held back (outage) or sent with a flipped bit.
            let (send, corrupt) = if faulty {
                faults.frame_out()
            } else {
                (true, false)
            };
            let item = if corrupt {
                Outgoing::Corrupt(frame)
            } else {
                Outgoing::Frame(frame)
            };
            if let Some((tx, _)) = ports.direct.as_mut().filter(|_| send) {
                // Lockstep: the frame and its ground truth in one write.
                if with_truth {
                    tx.send_items(&[
                        item,
                        Outgoing::Truth(super::mavcodec::truth_of(&flight.observe())),
                    ]);
                } else {
                    tx.send_items(&[item]);
                }
                tx.poll_heartbeat(clock.now_ns());
            }
            if let Some(out) = ports.out.as_mut().filter(|_| send) {
                if out.push(item).is_err() {
                    counters.tx_overflow.fetch_add(1, Ordering::Relaxed);
                }
                if with_truth
                    && out
                        .push(Outgoing::Truth(super::mavcodec::truth_of(
                            &flight.observe(),
                        )))
                        .is_err()
                {
                    counters.tx_overflow.fetch_add(1, Ordering::Relaxed);
                }
                if let Some(t) = &ports.sender {
                    t.unpark();
                }
            }
            if let Some(log) = ports.log.as_mut() {
                let rec = RunRecord {
                    seq,
                    sample,
                    truth: flight.observe(),
                    cmd: now.last_cmd,
                    lateness_us: lateness_ns as f64 / 1000.0,
                    faults_active: if scripted { faults.active_mask() } else { 0 },
                };
                if log.push(rec).is_err() {
                    counters.log_overflow.fetch_add(1, Ordering::Relaxed);
                }
            }
            frames += 1;
            // Lockstep: wait for the command answering this frame.
            // (A frame the fault held back, or whose answer an outage takes, is not waited for:
            // whatever the board sends meanwhile, e.g. its failsafe command, is taken as it
            // comes.)
            let expect_answer = send && !(faulty && faults.drops_answers());
            if cfg.pace == Pace::Lockstep && !expect_answer {
                if let Some((_, rx)) = ports.direct.as_mut() {
                    rx.poll(Duration::from_micros(1), &mut |a| {
                        now.arrive(a, &mut faults, &mut flight)
                    });
                }
            } else if cfg.pace == Pace::Lockstep {
                if let Some((_, rx)) = ports.direct.as_mut() {
                    let t_wait = clock.now_ns();
                    let limit = cfg.lockstep_timeout.as_nanos() as u64;
                    let mut answered = false;
                    loop {
                        // Every command read is looked at: the answer is applied, anything
                        // else (a late answer to an earlier frame) is counted stale.
                        rx.poll(
                            Duration::from_nanos(
                                limit
                                    .saturating_sub(clock.now_ns() - t_wait)
                                    .clamp(1_000, 5_000_000),
                            ),
                            &mut |a| {
                                if a.cmd.seq == seq {
                                    answered = true;
                                    now.arrive(a, &mut faults, &mut flight);
                                } else {
                                    counters.stale_commands.fetch_add(1, Ordering::Relaxed);
                                }
                            },
                        );
                        if answered {
                            break;
                        }
                        if clock.now_ns() - t_wait >= limit {
                            counters.lockstep_timeouts.fetch_add(1, Ordering::Relaxed);
                            break;
                        }
                    }
                    if !answered && cfg.on_timeout == OnTimeout::Stop {
                        stopped_by_timeout = Some(format!(
                            "lockstep: the board did not answer frame {seq} (t = {:.3} s) within {} ms; stopping (use --on-timeout continue to log it and go on)",
                            flight.t_s,
                            cfg.lockstep_timeout.as_millis()
                        ));
                        break;
                    }
                }
            }
            seq = seq.wrapping_add(1);
        }
        if flight.finished() {
            let i = *impact_step.get_or_insert(k);
            if (k - i) as f64 * h >= cfg.after_impact_s {
                break;
            }
        }
    }
    counters.stop.store(true, Ordering::Release);
    if let Some(t) = &ports.sender {
        t.unpark();
    }
    let wall = clock.now_ns() - start_ns;
    if locked {
        super::clock::unlock_memory();
    }
    PhysicsReport {
        steps: k,
        jitter,
        missed_deadlines: ticker.missed,
        late_ticks,
        sim_time_s: flight.t_s,
        wall_time_s: wall as f64 * 1e-9,
        frames,
        commands_applied: now.applied,
        realtime_priority,
        tuning,
        stopped_by_timeout,
        receiver: ports.direct.map(|(_, rx)| rx.report),
        flight,
        faults,
        board: now.board,
    }
}
