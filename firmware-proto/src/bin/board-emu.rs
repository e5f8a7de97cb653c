//! `board-emu`: the nose-cone unit's core on the host, standing in for the board on a link.
//!
//! ```text
//! board-emu --link LINK --protocol postcard|mavlink [--mode neutral|sequence|damping]
//!           [--sequence FILE] [--latency-us N] [--failsafe-ms N] [--gains kp,kq,kr]
//!           [--max-fin-deg D] [--launch-threshold-mps2 A] [--launch-hold-ms N]
//!           [--recovery] [--deploy-backup-s S] [--trim-deg A,B,C,D]
//!           [--reverse-fin FIN]... [--short-fin FIN:FRACTION]... [--max-seconds S]
//!           [--quiet] [--verbose]
//! ```
//!
//! `--trim-deg` sets the servo trims of the board's configuration (at most 3 deg each: more
//! is a configuration error, exit 2). `--reverse-fin` and `--short-fin` play a miswired or
//! short servo, so that `sim-host preflight` can be seen to fail.
//!
//! It runs until `--max-seconds` pass, SIGINT/SIGTERM, or the link ends: a `tcpout` peer that
//! closes, a serial device that vanishes (or a receive error on any link). `tcpin` serves one
//! host connection after another and UDP links never end by themselves: a host may go away
//! and come back. It then prints a one-line summary on stdout (unless `--quiet`). Exit
//! status: 0 after a clean end, 1 when the link could not be opened or failed (a serial device
//! that vanished), 2 for a bad command line, sequence file or configuration (a trim too large).
use clap::{Parser, ValueEnum};
use firmware_proto::emu::{self, BoardFaults, EmuConfig, End, WireProtocol};
use firmware_proto::{BoardConfig, LaunchConfig, Mode};
use protocol::link::LinkSpec;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ProtocolArg {
    Postcard,
    Mavlink,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ModeArg {
    Neutral,
    Sequence,
    Damping,
}

/// The ELEKTRON I nose-cone unit's board core, emulated on the host for HIL runs.
#[derive(Parser, Debug)]
#[command(name = "board-emu", version)]
struct Args {
    /// serial:PATH[:BAUD], udpin:ADDR:PORT, udpout:HOST:PORT, tcpin:ADDR:PORT, tcpout:HOST:PORT.
    #[arg(long)]
    link: String,
    /// Wire format.
    #[arg(long, value_enum)]
    protocol: ProtocolArg,
    /// Controller mode [default: sequence with --sequence, else neutral].
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Tilt-sequence CSV (t_s counted from the detected launch).
    #[arg(long, value_name = "FILE")]
    sequence: Option<String>,
    /// Processing latency added before each answer, us.
    #[arg(long, default_value_t = 0, value_name = "N")]
    latency_us: u64,
    /// Failsafe timeout without sensor frames, ms.
    #[arg(long, default_value_t = 100, value_name = "N")]
    failsafe_ms: u64,
    /// Rate-damping gains kp,kq,kr, rad of deflection per rad/s.
    #[arg(long, value_name = "KP,KQ,KR")]
    gains: Option<String>,
    /// Fin deflection limit, deg (a smaller limit in the host's Hello wins).
    #[arg(long, default_value_t = 15.0, value_name = "D")]
    max_fin_deg: f32,
    /// Launch threshold on the axial specific force, m/s^2.
    #[arg(long, default_value_t = 19.6, value_name = "A")]
    launch_threshold_mps2: f32,
    /// Launch hold time above the threshold, ms.
    #[arg(long, default_value_t = 20, value_name = "N")]
    launch_hold_ms: u64,
    /// Detect apogee (barometer while coasting, timer backup) and raise the deploy output.
    #[arg(long)]
    recovery: bool,
    /// The deploy timer backup, s after the detected launch (implies --recovery).
    #[arg(long, value_name = "S")]
    deploy_backup_s: Option<f64>,
    /// Servo trims of fins A-D, deg (each at most 3 deg either way).
    #[arg(long, value_name = "A,B,C,D", allow_hyphen_values = true)]
    trim_deg: Option<String>,
    /// Test fault: this fin's servo is reversed (its angle's sign flips). Repeatable.
    #[arg(long, value_name = "FIN")]
    reverse_fin: Vec<String>,
    /// Test fault: this fin reaches only FRACTION of its travel (e.g. C:0.5). Repeatable.
    #[arg(long, value_name = "FIN:FRACTION")]
    short_fin: Vec<String>,
    /// Stop after this many seconds.
    #[arg(long, value_name = "S")]
    max_seconds: Option<f64>,
    /// No summary line.
    #[arg(long, short)]
    quiet: bool,
    /// Report events (hello, launch, failsafe, rejected frames) on stderr.
    #[arg(long, short)]
    verbose: bool,
}

static STOP: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_signal(_: libc::c_int) {
    // Async-signal-safe: a relaxed store only.
    STOP.store(true, Ordering::Relaxed);
}

fn install_signal_handlers() {
    #[cfg(unix)]
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        let h = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, h);
        libc::signal(libc::SIGTERM, h);
    }
}

fn config(a: &Args) -> Result<(LinkSpec, EmuConfig), String> {
    let spec: LinkSpec = a.link.parse().map_err(|e| format!("{e}"))?;
    let mode = match (a.mode, &a.sequence) {
        (Some(ModeArg::Neutral), _) | (None, None) => Mode::Neutral,
        (Some(ModeArg::Sequence), _) | (None, Some(_)) => Mode::Sequence,
        (Some(ModeArg::Damping), _) => Mode::RateDamping,
    };
    let sequence = match &a.sequence {
        Some(p) => emu::load_sequence(p)?,
        None if mode == Mode::Sequence => {
            return Err("--mode sequence needs --sequence FILE".into())
        }
        None => Default::default(),
    };
    let gains = match &a.gains {
        Some(g) => emu::parse_gains(g)?,
        None => Default::default(),
    };
    if !(a.max_fin_deg.is_finite() && a.max_fin_deg > 0.0) {
        return Err(format!("--max-fin-deg must be > 0, got {}", a.max_fin_deg));
    }
    if !a.launch_threshold_mps2.is_finite() {
        return Err("--launch-threshold-mps2 must be finite".into());
    }
    let max_duration = match a.max_seconds {
        Some(s) if s.is_finite() && s >= 0.0 => Some(Duration::from_secs_f64(s.min(1e9))),
        Some(s) => return Err(format!("--max-seconds must be >= 0, got {s}")),
        None => None,
    };
    let recovery = match a.deploy_backup_s {
        Some(s) if s.is_finite() && s > 0.0 => Some(firmware_proto::ApogeeConfig {
            backup_us: (s * 1e6) as u64,
            ..Default::default()
        }),
        Some(s) => return Err(format!("--deploy-backup-s must be > 0, got {s}")),
        None => a.recovery.then(firmware_proto::ApogeeConfig::default),
    };
    let board = BoardConfig {
        mode,
        gains,
        max_fin_rad: a.max_fin_deg.to_radians(),
        launch: LaunchConfig {
            threshold_mps2: a.launch_threshold_mps2,
            hold_us: a.launch_hold_ms.saturating_mul(1000),
        },
        failsafe_timeout_us: a.failsafe_ms.saturating_mul(1000),
        sequence,
        recovery,
        trim_rad: match &a.trim_deg {
            Some(t) => emu::parse_trims_deg(t).map_err(|e| format!("--trim-deg: {e}"))?,
            None => [0.0; 4],
        },
        ..Default::default()
    };
    board.check().map_err(|e| format!("--trim-deg: {e}"))?;
    let mut faults = BoardFaults::default();
    for f in &a.reverse_fin {
        faults.reversed[emu::parse_fin(f).map_err(|e| format!("--reverse-fin: {e}"))?] = true;
    }
    for f in &a.short_fin {
        let (fin, k) = emu::parse_short_fin(f).map_err(|e| format!("--short-fin: {e}"))?;
        faults.travel_scale[fin] = k;
    }
    Ok((
        spec,
        EmuConfig {
            board,
            protocol: match a.protocol {
                ProtocolArg::Postcard => WireProtocol::Postcard,
                ProtocolArg::Mavlink => WireProtocol::Mavlink,
            },
            latency: Duration::from_micros(a.latency_us),
            heartbeat_period: Duration::from_secs(1),
            max_duration,
            verbose: a.verbose,
            faults,
        },
    ))
}

fn main() -> ExitCode {
    let args = Args::parse();
    let (spec, cfg) = match config(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("board-emu: {e}");
            return ExitCode::from(2);
        }
    };
    install_signal_handlers();
    let summary = match emu::serve(&spec, &cfg, &STOP) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("board-emu: cannot open the link: {e}");
            return ExitCode::from(1);
        }
    };
    if !args.quiet {
        println!("{summary}");
    }
    match &summary.end {
        End::Link(e) if !emu::is_peer_closed(e) || matches!(spec, LinkSpec::Serial { .. }) => {
            let what = match spec {
                LinkSpec::Serial { .. } => "the serial device failed or vanished",
                _ => "the link failed",
            };
            eprintln!("board-emu: {what}: {e}");
            ExitCode::from(1)
        }
        _ => ExitCode::SUCCESS,
    }
}
