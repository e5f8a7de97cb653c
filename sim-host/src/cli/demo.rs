//! `sim-host demo`: a loopback HIL flight with no hardware. The board emulator (the same
//! `firmware-proto` core a board would run) serves one end of a pseudo-terminal pair in a
//! thread; sim-host flies `elektron-1` in real time over the other end, as it would over a
//! USB serial adapter to the real nose-cone unit, and prints the run summary.
use super::run::{report, setup, Args as RunArgs, ModeArg, OnTimeoutArg};
use crate::hil;
use crate::hil::codec::ProtocolKind;
use firmware_proto::emu::{self, EmuConfig, WireProtocol};
use firmware_proto::{BoardConfig, Mode};
use serialport::SerialPort;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoardMode {
    Neutral,
    Sequence,
    Damping,
}

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[arg(long, default_value = "elektron-1")]
    pub vehicle: String,
    #[arg(long, value_enum, default_value = "postcard")]
    pub protocol: ProtocolKind,
    #[arg(long, value_enum, default_value = "realtime")]
    pub mode: ModeArg,
    /// What the emulated board's controller does after it detects the launch.
    #[arg(long, value_enum, default_value = "damping")]
    pub board_mode: BoardMode,
    /// The board's tilt sequence (CSV, t_s from its detected launch) for --board-mode sequence.
    #[arg(long)]
    pub board_sequence: Option<String>,
    /// Processing latency of the emulated board.
    #[arg(long, default_value_t = 0)]
    pub board_latency_us: u64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 12.0)]
    pub duration_s: f64,
    /// Keep the loop running this long after impact (e.g. for a long timing run).
    #[arg(long, default_value_t = 0.5)]
    pub after_impact_s: f64,
    #[arg(long)]
    pub out: Option<String>,
    #[arg(long)]
    pub quiet: bool,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub views: crate::views::dashboard::DashboardArgs,
}

/// Run the board emulator on `master` (one end of a pty pair) in a thread while `host` runs;
/// stop the emulator when the host is done. Returns the host's result and the emulator's
/// summary. The loopback tests use this too.
pub fn with_emulator_on_pty<T>(
    master: serialport::TTYPort,
    emu_cfg: &EmuConfig,
    host: impl FnOnce() -> anyhow::Result<T>,
) -> anyhow::Result<(anyhow::Result<T>, std::thread::Result<emu::Summary>)> {
    with_emulator_on_pty_pinned(master, emu_cfg, None, host)
}

/// [`with_emulator_on_pty`] with the emulator's thread pinned to `emu_cpus` (in a realtime
/// demo, the CPUs the physics thread leaves to the link threads: the emulator stands in for
/// separate hardware and must not delay the physics ticks).
pub fn with_emulator_on_pty_pinned<T>(
    master: serialport::TTYPort,
    emu_cfg: &EmuConfig,
    emu_cpus: Option<Vec<usize>>,
    host: impl FnOnce() -> anyhow::Result<T>,
) -> anyhow::Result<(anyhow::Result<T>, std::thread::Result<emu::Summary>)> {
    let (tx, rx) = protocol::link::from_serial_port(Box::new(master))
        .map_err(|e| anyhow::anyhow!("pseudo-terminal: {e}"))?;
    let stop = AtomicBool::new(false);
    Ok(std::thread::scope(|s| {
        let board = s.spawn(|| {
            // No RT priority: the emulator's loop is not audited for spinning.
            if let Some(c) = &emu_cpus {
                let _ = crate::hil::clock::pin_current_thread(c);
            }
            let (mut tx, mut rx) = (tx, rx);
            emu::run(tx.as_mut(), rx.as_mut(), emu_cfg, &stop)
        });
        let r = host();
        stop.store(true, Ordering::Relaxed);
        (r, board.join())
    }))
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let (master, slave) = serialport::TTYPort::pair()
        .map_err(|e| anyhow::anyhow!("cannot open a pseudo-terminal pair: {e}"))?;
    let path = slave
        .name()
        .ok_or_else(|| anyhow::anyhow!("the pseudo-terminal has no path"))?;
    let mut board = BoardConfig {
        mode: match a.board_mode {
            BoardMode::Neutral => Mode::Neutral,
            BoardMode::Sequence => Mode::Sequence,
            BoardMode::Damping => Mode::RateDamping,
        },
        ..Default::default()
    };
    if let Some(p) = &a.board_sequence {
        board.sequence = emu::load_sequence(p).map_err(anyhow::Error::msg)?;
    }
    let emu_cfg = EmuConfig {
        board,
        protocol: if a.protocol == ProtocolKind::Mavlink {
            WireProtocol::Mavlink
        } else {
            WireProtocol::Postcard
        },
        latency: std::time::Duration::from_micros(a.board_latency_us),
        ..Default::default()
    };
    let run_args = RunArgs {
        vehicle: a.vehicle.clone(),
        site: None,
        seed: a.seed,
        link: Some(format!("serial:{path}")),
        protocol: a.protocol,
        mode: a.mode,
        rate_hz: 1000,
        frame_rate_hz: 500,
        sequence: None,
        duration_s: a.duration_s,
        after_impact_s: a.after_impact_s,
        sensors: None,
        on_timeout: OnTimeoutArg::Stop,
        lockstep_timeout_ms: 1000,
        no_rt: false,
        out: a.out.clone(),
        faults: None,
        capture: None,
        quiet: a.quiet,
        json: a.json,
        views: a.views.clone(),
    };
    let emu_cpus = (a.mode != ModeArg::Lockstep)
        .then(hil::clock::CpuPlan::current)
        .flatten()
        .map(|p| p.others);
    let (result, board_summary) = with_emulator_on_pty_pinned(master, &emu_cfg, emu_cpus, || {
        let (mut setup_v, site) = setup(&run_args)?;
        let dash = super::run::start_dashboard(&run_args, &mut setup_v)?;
        let r = hil::run(setup_v);
        run_args.views.hold(dash);
        Ok((r?, site))
    })?;
    drop(slave);
    let (result, site) = result?;
    if !a.json {
        if let Ok(b) = &board_summary {
            println!(
                "  board emulator: {} frames, {} commands, launch detected at {}, {} failsafes, {} rejected",
                b.frames,
                b.commands,
                b.launch_us.map(|t| format!("{:.3} s", t as f64 * 1e-6)).unwrap_or_else(|| "never".into()),
                b.failsafes,
                b.rejected
            );
        }
    }
    report(&result, &site, &run_args)
}
