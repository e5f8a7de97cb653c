//! The real-time host: the physics thread, the link's I/O threads, and the tokio tasks that
//! write the run log and the live status line.
//!
//! ```text
//! physics thread (fixed rate or lockstep)      link threads          tokio (I/O only)
//!   take newest FinCommand  <-- SPSC --   receiver: read, decode
//!   step the model (RK4)
//!   sample sensors, frame   --- SPSC -->  sender: encode, write
//!   push a run record       --- SPSC ------------------------------>  log task: RUN.csv,
//!                                                                        dashboard tap
//!   atomics (t, alt)        ------------------------------------------>  status line
//! ```
//!
//! That is realtime. In lockstep there are no link threads: the physics thread writes each
//! frame and reads its answer itself (`PhysicsPorts::direct`), since it waits for it anyway.
pub mod capture;
pub mod clock;
pub mod codec;
pub mod faults;
pub mod link_io;
pub mod mavcodec;
pub mod runlog;
pub mod session;
pub mod stats;

use codec::ProtocolKind;
use link_io::{ReceiverReport, SentFrames};
use protocol::link::LinkSpec;
use session::Pace;
use session::{
    Arrived, HostCommands, LinkCounters, Outgoing, PhysicsPorts, PhysicsReport, RunConfig,
    RunRecord,
};
use std::sync::atomic::Ordering;
use std::sync::{Arc, OnceLock};

use crate::model::sim::Flight;
use crate::sensors::Sensors;

/// Everything a run needs.
pub struct RunSetup {
    pub flight: Flight,
    pub sensors: Sensors,
    pub cfg: RunConfig,
    pub link: Option<LinkSpec>,
    pub protocol: ProtocolKind,
    pub host_commands: HostCommands,
    /// RUN.csv writer, if logging.
    pub log: Option<runlog::RunLog<std::io::BufWriter<std::fs::File>>>,
    /// Print a live status line on stderr.
    pub status_line: bool,
    /// Fin deflection limit (for MAVLink's normalised controls and the Hello).
    pub max_fin_rad: f32,
    /// Send HIL_STATE_QUATERNION every this many frames (MAVLink; 0 = never).
    pub truth_every_frames: u64,
    /// Record every link byte here (`--capture FILE`, hil/capture.rs).
    pub capture: Option<String>,
    /// The live dashboard: the log task also hands every record to its tap.
    pub dashboard: Option<Arc<crate::views::dashboard::Hub>>,
}

/// A counter snapshot.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct CounterSnapshot {
    pub frames_sent: u64,
    pub commands_received: u64,
    pub crc_errors: u64,
    pub decode_errors: u64,
    pub stale_commands: u64,
    pub send_errors: u64,
    pub recv_errors: u64,
    pub bytes_sent: u64,
    pub bytes_received: u64,
    pub lockstep_timeouts: u64,
    pub log_overflow: u64,
    pub tx_overflow: u64,
}

impl CounterSnapshot {
    pub(crate) fn of(c: &LinkCounters) -> Self {
        let g = |a: &std::sync::atomic::AtomicU64| a.load(Ordering::Relaxed);
        CounterSnapshot {
            frames_sent: g(&c.frames_sent),
            commands_received: g(&c.commands_received),
            crc_errors: g(&c.crc_errors),
            decode_errors: g(&c.decode_errors),
            stale_commands: g(&c.stale_commands),
            send_errors: g(&c.send_errors),
            recv_errors: g(&c.recv_errors),
            bytes_sent: g(&c.bytes_sent),
            bytes_received: g(&c.bytes_received),
            lockstep_timeouts: g(&c.lockstep_timeouts),
            log_overflow: g(&c.log_overflow),
            tx_overflow: g(&c.tx_overflow),
        }
    }
}

/// What a run produced.
pub struct RunResult {
    pub physics: PhysicsReport,
    pub receiver: Option<ReceiverReport>,
    pub counters: CounterSnapshot,
    pub log_rows: u64,
    pub log_error: Option<String>,
    /// `--capture`: the lines written and the chunks lost (a full ring), or the error.
    pub capture: Option<Result<(u64, u64), String>>,
}

const LOG_QUEUE: usize = 32_768;
/// How long the host waits for the board's Hello before the flight.
pub const HELLO_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(3);

/// Before the flight: wait until `done` (the board's Hello, a peer's first datagram) or
/// `timeout`. In lockstep nobody else reads the link yet, so this reads it (and offers the
/// Hello, and the heartbeat) itself; commands arriving this early answer no frame and are
/// counted stale.
fn pre_flight_wait(
    ports: &mut PhysicsPorts,
    timeout: std::time::Duration,
    done: impl Fn(&LinkCounters) -> bool,
) -> bool {
    let t0 = std::time::Instant::now();
    let counters = ports.counters.clone();
    loop {
        if done(&counters) {
            return true;
        }
        if t0.elapsed() > timeout {
            return false;
        }
        match ports.direct.as_mut() {
            Some((tx, rx)) => {
                let now = clock::Clock::now_ns(&clock::MonotonicClock);
                tx.poll_hello(now);
                tx.poll_heartbeat(now);
                rx.poll(std::time::Duration::from_millis(2), &mut |_| {
                    counters.stale_commands.fetch_add(1, Ordering::Relaxed);
                });
            }
            None => std::thread::sleep(std::time::Duration::from_millis(1)),
        }
    }
}

/// Run: start the threads and tasks, fly, stop everything, flush the log.
pub fn run(setup: RunSetup) -> anyhow::Result<RunResult> {
    let RunSetup {
        flight,
        sensors,
        cfg,
        link,
        protocol,
        host_commands,
        log,
        status_line,
        max_fin_rad,
        truth_every_frames,
        capture,
        dashboard,
    } = setup;
    let mut capture_run = None;
    let counters = Arc::new(LinkCounters::default());
    let physics_thread: Arc<OnceLock<std::thread::Thread>> = Arc::new(OnceLock::new());
    let sent = Arc::new(SentFrames::default());

    let (log_p, mut log_c) = rtrb::RingBuffer::<RunRecord>::new(LOG_QUEUE);
    let mut ports = PhysicsPorts {
        out: None,
        cmd_in: None,
        log: (log.is_some() || dashboard.is_some()).then_some(log_p),
        sender: None,
        direct: None,
        counters: counters.clone(),
    };

    let mut sender_handle = None;
    let mut receiver_handle = None;
    if let Some(spec) = &link {
        let (tx, rx) = protocol::link::open(spec)
            .map_err(|e| anyhow::anyhow!("cannot open link {spec}: {e}"))?;
        let (tx, rx) = match &capture {
            Some(path) => {
                let name = protocol.name();
                let (pair, c) = capture::start(path, name, &spec.to_string(), tx, rx)?;
                capture_run = Some(c);
                pair
            }
            None => (tx, rx),
        };
        let (enc, dec) = codec::split(protocol, max_fin_rad);
        let hello = protocol::Hello {
            protocol_version: protocol::PROTOCOL_VERSION,
            role: 0,
            frame_rate_hz: cfg.frame_rate_hz as u16,
            accel_range_mps2: 16.0 * 9.80665,
            gyro_range_radps: 2000f32.to_radians(),
            max_fin_rad,
        };
        let send_hello = (protocol == ProtocolKind::Postcard).then_some(hello);
        let tx = link_io::Sender::new(tx, enc, sent.clone(), counters.clone(), send_hello);
        let rx = link_io::Receiver::new(rx, dec, sent.clone(), counters.clone());
        if cfg.pace == Pace::Lockstep {
            // Lockstep: the physics thread writes each frame and reads its answer itself.
            ports.direct = Some((tx, rx));
        } else {
            let (out_p, out_c) = rtrb::RingBuffer::<Outgoing>::new(4096);
            let (cmd_p, cmd_c) = rtrb::RingBuffer::<Arrived>::new(1024);
            ports.out = Some(out_p);
            ports.cmd_in = Some(cmd_c);
            // The link threads run at normal priority, on the CPUs the physics thread does
            // not use (when pinning). Measured (bench/hil-bench.sh): SCHED_FIFO link threads
            // sharing the physics thread's CPU made its p99 lateness worse on this 2-core VM
            // (~500 us against ~200 us).
            let io_cpus = cfg.cpu_plan.as_ref().map(|p| p.others.clone());
            let io_cpus2 = io_cpus.clone();
            let sh = std::thread::Builder::new()
                .name("link-tx".into())
                .spawn(move || {
                    if let Some(c) = io_cpus {
                        let _ = clock::pin_current_thread(&c);
                    }
                    link_io::sender_loop(tx, out_c)
                })?;
            ports.sender = Some(sh.thread().clone());
            sender_handle = Some(sh);
            let p3 = physics_thread.clone();
            receiver_handle = Some(std::thread::Builder::new().name("link-rx".into()).spawn(
                move || {
                    if let Some(c) = io_cpus2 {
                        let _ = clock::pin_current_thread(&c);
                    }
                    link_io::receiver_loop(rx, cmd_p, p3)
                },
            )?);
        }
    }

    // Postcard: the Hello handshake comes before the flight (its reply tells the version).
    if link.is_some() && protocol == ProtocolKind::Postcard {
        let answered = pre_flight_wait(&mut ports, HELLO_TIMEOUT, |c| {
            c.board_hello_version.load(Ordering::Acquire) != 0
        });
        if !answered {
            counters.stop.store(true, Ordering::Release);
            anyhow::bail!(
                "no Hello from the board within {} s on {} (is it connected and speaking postcard? try --protocol mavlink)",
                HELLO_TIMEOUT.as_secs(),
                link.as_ref().map(|l| l.to_string()).unwrap_or_default()
            );
        }
        let version = (counters.board_hello_version.load(Ordering::Acquire) - 1) as u16;
        if version != protocol::PROTOCOL_VERSION {
            counters.stop.store(true, Ordering::Release);
            anyhow::bail!("the board speaks protocol version {version}, this host {}: refusing to run (update the firmware or sim-host)", protocol::PROTOCOL_VERSION);
        }
    }

    // `udpin` cannot send before the peer has spoken: wait for its first datagram rather
    // than fly the first frames into nowhere.
    if let Some(spec @ LinkSpec::UdpIn(_)) = &link {
        let spoke = pre_flight_wait(&mut ports, protocol::link::DEFAULT_CONNECT_TIMEOUT, |c| {
            c.bytes_received.load(Ordering::Relaxed) != 0
        });
        if !spoke {
            counters.stop.store(true, Ordering::Release);
            anyhow::bail!(
                "{spec}: no peer spoke within {} s (udpin answers the last sender; have the board send first)",
                protocol::link::DEFAULT_CONNECT_TIMEOUT.as_secs()
            );
        }
    }

    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()?;
    let cfg2 = cfg.clone();
    let physics_cell = physics_thread.clone();
    let physics = std::thread::Builder::new()
        .name("physics".into())
        .spawn(move || {
            let _ = physics_cell.set(std::thread::current());
            session::physics_loop(
                flight,
                sensors,
                &cfg2,
                ports,
                &host_commands,
                truth_every_frames,
            )
        })?;

    // This thread runs the log task (and the dashboard's tap): in a realtime run it too keeps
    // off the physics CPU while the flight lasts (pinned after the spawn: the physics thread
    // pins itself, and a failed spawn leaves this thread as it was). Measured (bench/dashboard-bench.sh): with the
    // dashboard's tap on this unpinned thread the physics thread's p99.9 lateness grew.
    let restore_cpus = match (&cfg.cpu_plan, cfg.pace) {
        (Some(plan), Pace::Realtime) => {
            let all = clock::allowed_cpus();
            clock::pin_current_thread(&plan.others).ok().map(|()| all)
        }
        _ => None,
    };

    let c_status = counters.clone();
    let c_log = counters.clone();
    let mut tap = dashboard.map(|hub| {
        crate::views::dashboard::Tap::new(hub, counters.clone(), cfg.pace == Pace::Realtime)
    });
    let (log_rows, log_error) = rt.block_on(async move {
        let status = tokio::spawn(async move {
            if !status_line {
                return;
            }
            let mut iv = tokio::time::interval(std::time::Duration::from_millis(500));
            while !c_status.stop.load(Ordering::Relaxed) {
                iv.tick().await;
                let s = CounterSnapshot::of(&c_status);
                eprint!(
                    "\r  frames {:>7}  commands {:>7}  crc {:>3}  timeouts {:>3}   ",
                    s.frames_sent, s.commands_received, s.crc_errors, s.lockstep_timeouts
                );
            }
            eprintln!();
        });
        let mut log = log;
        let mut err: Option<String> = None;
        loop {
            let stopping = c_log.stop.load(Ordering::Acquire);
            while let Ok(r) = log_c.pop() {
                if let Some(t) = tap.as_mut() {
                    t.record(&r);
                }
                if let Some(l) = log.as_mut() {
                    if err.is_none() {
                        if let Err(e) = l.write(&r) {
                            err = Some(e.to_string());
                        }
                    }
                }
            }
            if let Some(t) = tap.as_mut() {
                t.publish_due();
            }
            if stopping && log_c.is_empty() {
                break;
            }
            tokio::time::sleep(std::time::Duration::from_millis(5)).await;
        }
        if let Some(t) = tap.as_mut() {
            t.finish();
        }
        let rows = log.as_ref().map(|l| l.rows).unwrap_or(0);
        if let Some(l) = log {
            if let Err(e) = l.finish() {
                err.get_or_insert(e.to_string());
            }
        }
        let _ = status.await;
        (rows, err)
    });
    let physics = physics
        .join()
        .map_err(|_| anyhow::anyhow!("the physics thread panicked"));
    if let Some(all) = restore_cpus {
        let _ = clock::pin_current_thread(&all);
    }
    let physics = physics?;
    counters.stop.store(true, Ordering::Release);
    if let Some(h) = sender_handle {
        h.thread().unpark();
        let _ = h.join();
    }
    let mut physics = physics;
    let receiver = receiver_handle
        .and_then(|h| h.join().ok())
        .or_else(|| physics.receiver.take());
    // The link halves are gone (their threads joined, or with the physics report): the
    // capture has every byte.
    let capture = capture_run.map(|c| {
        let lost = c.counters.lost_chunks.load(Ordering::Relaxed);
        c.finish().map(|n| (n, lost)).map_err(|e| e.to_string())
    });
    Ok(RunResult {
        physics,
        receiver,
        counters: CounterSnapshot::of(&counters),
        log_rows,
        log_error,
        capture,
    })
}
