//! `sim-host run`: fly in real time (or lockstep) against the board or its emulator.
use super::simulate::{build_flight, summary_json};
use crate::hil::codec::ProtocolKind;
use crate::hil::runlog::RunLog;
use crate::hil::session::{HostCommands, OnTimeout, Pace, RunConfig};
use crate::hil::{self, RunResult, RunSetup};
use crate::model::sequence::Sequence;
use crate::model::sim::{Flight, SiteConfig};
use crate::sensors::{SensorSetup, Sensors, SensorsConfig};
use crate::views::dashboard::{Dashboard, DashboardArgs};
use anyhow::Context;
use protocol::link::LinkSpec;
use serde_json::json;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeArg {
    Realtime,
    Lockstep,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnTimeoutArg {
    Stop,
    Continue,
}

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A built-in vehicle or a vehicle TOML file.
    #[arg(long, default_value = "elektron-1")]
    pub vehicle: String,
    /// A built-in site or a site TOML file (default: the vehicle's).
    #[arg(long)]
    pub site: Option<String>,
    /// Seed of the sensor noise (same seed, same bits in lockstep).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// serial:PATH[:BAUD], udpin:ADDR:PORT, udpout:HOST:PORT, tcpin:ADDR:PORT, tcpout:HOST:PORT.
    /// Without it the run has no board.
    #[arg(long)]
    pub link: Option<String>,
    #[arg(long, value_enum, default_value = "postcard")]
    pub protocol: ProtocolKind,
    #[arg(long, value_enum, default_value = "realtime")]
    pub mode: ModeArg,
    /// Physics rate.
    #[arg(long, default_value_t = 1000)]
    pub rate_hz: u64,
    /// Sensor frame rate (frames carry every sample that fell due since the last one).
    #[arg(long, default_value_t = 500)]
    pub frame_rate_hz: u64,
    /// A tilt sequence replayed host-side (only without --link: a board runs its own).
    #[arg(long)]
    pub sequence: Option<String>,
    #[arg(long, default_value_t = 15.0)]
    pub duration_s: f64,
    /// Keep the loop (and the frames) running this long after impact before stopping.
    #[arg(long, default_value_t = 0.5)]
    pub after_impact_s: f64,
    /// Sensor error models (TOML); default: the vehicle file's [sensors], else built-in.
    #[arg(long)]
    pub sensors: Option<String>,
    /// In lockstep: stop (default) or log and continue when the board does not answer.
    #[arg(long, value_enum, default_value = "stop")]
    pub on_timeout: OnTimeoutArg,
    #[arg(long, default_value_t = 1000)]
    pub lockstep_timeout_ms: u64,
    /// Do not ask for SCHED_FIFO (nor, in realtime, CPU pinning and locked memory; nor, in
    /// either mode, the zero CPU wake-up latency hold of /dev/cpu_dma_latency).
    #[arg(long)]
    pub no_rt: bool,
    /// Write the run log (CSV) here.
    #[arg(long)]
    pub out: Option<String>,
    /// Scripted faults (TOML, docs/bench-features.md): stuck fin, sensor freeze, dropout,
    /// saturation, noise burst or bias step, link outage, corrupted bytes, added latency.
    #[arg(long, value_name = "FILE")]
    pub faults: Option<String>,
    /// Record every byte on the link, both directions, with timestamps (docs/bench-features.md).
    #[arg(long, value_name = "FILE")]
    pub capture: Option<String>,
    /// No live status line.
    #[arg(long)]
    pub quiet: bool,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub views: DashboardArgs,
}

/// The sensor configuration: `--sensors FILE`, else the vehicle file's `[sensors]`, else
/// the defaults.
pub fn sensors_config(
    path: Option<&str>,
    vehicle_sensors: Option<&toml::Value>,
    seed: u64,
) -> anyhow::Result<SensorsConfig> {
    let mut cfg: SensorsConfig = match (path, vehicle_sensors) {
        (Some(p), _) => {
            let t = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read sensors file {p}"))?;
            toml::from_str(&t).map_err(|e| anyhow::anyhow!("{p}: {}", e.message().trim()))?
        }
        (None, Some(v)) => v.clone().try_into().map_err(|e: toml::de::Error| {
            anyhow::anyhow!("vehicle file: key `sensors`: {}", e.message().trim())
        })?,
        (None, None) => SensorsConfig::default(),
    };
    cfg.seed = seed;
    cfg.check().map_err(|e| anyhow::anyhow!("sensors: {e}"))?;
    Ok(cfg)
}

/// `--frame-rate-hz` must divide `--rate-hz`, both above 0.
pub fn check_rates(rate_hz: u64, frame_rate_hz: u64) -> anyhow::Result<()> {
    if rate_hz == 0
        || frame_rate_hz == 0
        || frame_rate_hz > rate_hz
        || !rate_hz.is_multiple_of(frame_rate_hz)
    {
        anyhow::bail!("--frame-rate-hz must divide --rate-hz (got {frame_rate_hz} and {rate_hz})");
    }
    Ok(())
}

/// The vehicle's fin deflection limit, rad (0.26 rad when it has no `[fins]`): what the host
/// announces, and MAVLink's control scale.
pub fn vehicle_max_fin_rad(flight: &Flight) -> f32 {
    flight
        .model
        .vehicle
        .fins
        .as_ref()
        .map(|f| f.max_deflection_rad as f32)
        .unwrap_or(0.26)
}

/// The sensor suite of a run of `flight` at `site`, stepped at `rate_hz`: `--sensors FILE`,
/// else the vehicle file's `[sensors]`, else the defaults ([`sensors_config`]).
pub fn build_sensors(
    path: Option<&str>,
    flight: &crate::model::sim::Flight,
    site: &SiteConfig,
    seed: u64,
    rate_hz: u64,
) -> anyhow::Result<Sensors> {
    let scfg = sensors_config(path, flight.model.vehicle.sensors.as_ref(), seed)?;
    Sensors::new(
        &scfg,
        &SensorSetup::new(site, &flight.model.vehicle, rate_hz as f64),
    )
    .map_err(|e| anyhow::anyhow!("sensors: {e}"))
}

/// Everything `run` and `demo` share: build the setup from the arguments.
pub fn setup(a: &Args) -> anyhow::Result<(RunSetup, SiteConfig)> {
    check_rates(a.rate_hz, a.frame_rate_hz)?;
    if !(a.duration_s.is_finite() && a.duration_s > 0.0) {
        anyhow::bail!("--duration-s must be > 0");
    }
    let (mut flight, site) = build_flight(&a.vehicle, a.site.as_deref())?;
    if a.link.is_none() {
        // No board: the host deploys the parachute at apogee, as `simulate` does.
        flight.deploy_at_apogee();
    }
    let faults = match &a.faults {
        Some(p) => {
            let t = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read the faults file {p}"))?;
            crate::hil::faults::FaultSchedule::from_toml(&t, p).map_err(anyhow::Error::msg)?
        }
        None => Default::default(),
    };
    if a.capture.is_some() && a.link.is_none() {
        anyhow::bail!("--capture records the link's bytes: it needs --link");
    }
    let sensors = build_sensors(a.sensors.as_deref(), &flight, &site, a.seed, a.rate_hz)?;
    let link: Option<LinkSpec> = match &a.link {
        Some(l) => Some(l.parse().map_err(|e| anyhow::anyhow!("--link {l}: {e}"))?),
        None => None,
    };
    let host_commands = match (&a.sequence, &link) {
        (Some(p), None) => {
            let t = std::fs::read_to_string(p).with_context(|| format!("cannot read sequence {p}"))?;
            HostCommands::Sequence(Sequence::parse(&t).map_err(|e| anyhow::anyhow!("{p}: {e}"))?)
        }
        (Some(_), Some(_)) => anyhow::bail!("--sequence replays a tilt sequence host-side without a board; with --link the board runs its own (board-emu --sequence)"),
        _ => HostCommands::None,
    };
    let log = match &a.out {
        Some(p) => {
            let f = std::fs::File::create(p).with_context(|| format!("cannot create {p}"))?;
            Some(RunLog::with_fault_column(
                std::io::BufWriter::new(f),
                !faults.is_empty(),
            )?)
        }
        None => None,
    };
    let max_fin_rad = vehicle_max_fin_rad(&flight);
    let cfg = RunConfig {
        physics_rate_hz: a.rate_hz,
        frame_rate_hz: a.frame_rate_hz,
        duration_s: a.duration_s,
        pace: if a.mode == ModeArg::Lockstep {
            Pace::Lockstep
        } else {
            Pace::Realtime
        },
        lockstep_timeout: std::time::Duration::from_millis(a.lockstep_timeout_ms),
        on_timeout: if a.on_timeout == OnTimeoutArg::Continue {
            OnTimeout::Continue
        } else {
            OnTimeout::Stop
        },
        realtime_priority: !a.no_rt,
        after_impact_s: a.after_impact_s.max(0.0),
        cpu_plan: (!a.no_rt && a.mode != ModeArg::Lockstep)
            .then(crate::hil::clock::CpuPlan::current)
            .flatten(),
        hold_cpu_latency: !a.no_rt,
        faults,
    };
    let truth_every_frames = (a.frame_rate_hz / 50).max(1);
    Ok((
        RunSetup {
            flight,
            sensors,
            cfg,
            link,
            protocol: a.protocol,
            host_commands,
            log,
            status_line: !a.quiet && !a.json,
            max_fin_rad,
            truth_every_frames,
            capture: a.capture.clone(),
            dashboard: None,
        },
        site,
    ))
}

/// The run summary (`--json` object).
pub fn run_summary(r: &RunResult, site: &SiteConfig, a: &Args) -> serde_json::Value {
    let p = &r.physics;
    let c = &r.counters;
    let latency = r.receiver.as_ref().map(|x| x.latency.summary_json());
    let dropped = c.frames_sent.saturating_sub(c.commands_received) + c.tx_overflow;
    json!({
        "steps": p.steps,
        "rate_hz": a.rate_hz,
        "frame_rate_hz": a.frame_rate_hz,
        "mode": if a.mode == ModeArg::Lockstep { "lockstep" } else { "realtime" },
        "protocol": a.protocol.name(),
        "link": a.link,
        "period_jitter_us": if a.mode == ModeArg::Realtime { p.jitter.summary_json() } else { serde_json::Value::Null },
        "missed_deadlines": p.missed_deadlines,
        "late_ticks": p.late_ticks,
        "sim_time_s": p.sim_time_s,
        "wall_time_s": p.wall_time_s,
        "realtime_factor": if p.wall_time_s > 0.0 { p.sim_time_s / p.wall_time_s } else { 0.0 },
        "realtime_priority": match &p.realtime_priority { Ok(()) => "SCHED_FIFO".to_string(), Err(e) => e.clone() },
        "realtime_tuning": p.tuning,
        "frames": p.frames,
        "frames_sent": c.frames_sent,
        "commands_received": c.commands_received,
        "commands_applied": p.commands_applied,
        "crc_errors": c.crc_errors,
        "decode_errors": c.decode_errors,
        "dropped": dropped,
        "stale_commands": c.stale_commands,
        "send_errors": c.send_errors,
        "recv_errors": c.recv_errors,
        "lockstep_timeouts": c.lockstep_timeouts,
        "log_rows": r.log_rows,
        "log_overflow": c.log_overflow,
        "bytes_sent": c.bytes_sent,
        "bytes_received": c.bytes_received,
        "latency_us": latency,
        "board_hello": r.receiver.as_ref().and_then(|x| x.board_hello).map(|h| json!({"protocol_version": h.protocol_version, "role": h.role})),
        "board_heartbeats": r.receiver.as_ref().map(|x| x.board_heartbeats),
        "stopped_by_timeout": p.stopped_by_timeout,
        "flight": summary_json(&p.flight, site),
        "faults": faults_json(p),
        "board_events": p.board.events().iter().map(|(t, k)| json!({"t_s": t, "event": k})).collect::<Vec<_>>(),
        "capture": r.capture.as_ref().map(|c| match c {
            Ok((lines, lost)) => json!({"file": a.capture, "chunks": lines, "lost_chunks": lost}),
            Err(e) => json!({"file": a.capture, "error": e}),
        }),
    })
}

/// Each scripted fault: what, when it started and ended, how often it acted.
fn faults_json(p: &crate::hil::session::PhysicsReport) -> serde_json::Value {
    p.faults
        .faults()
        .map(|f| {
            json!({
                "name": f.name(),
                "kind": f.kind,
                "started_s": f.started_s,
                "ended_s": f.ended_s,
                "hits": f.hits,
            })
        })
        .collect::<Vec<_>>()
        .into()
}

/// Print the summary (text or JSON) and turn a timeout stop into an error.
pub fn report(r: &RunResult, site: &SiteConfig, a: &Args) -> anyhow::Result<()> {
    let s = run_summary(r, site, a);
    if let Some(e) = &r.log_error {
        anyhow::bail!("writing the run log: {e}");
    }
    if let Some(Err(e)) = &r.capture {
        anyhow::bail!("--capture: {e}");
    }
    if a.json {
        super::print_json(&s)?;
    } else {
        let f = |v: &serde_json::Value| {
            v.as_f64()
                .map(|x| format!("{x:.1}"))
                .unwrap_or_else(|| "-".into())
        };
        println!(
            "{} run, {} steps at {} Hz, {} s simulated in {:.3} s wall ({})",
            s["mode"].as_str().unwrap_or(""),
            s["steps"],
            a.rate_hz,
            f(&s["sim_time_s"]),
            r.physics.wall_time_s,
            s["realtime_priority"].as_str().unwrap_or("")
        );
        if a.mode == ModeArg::Realtime {
            let j = &s["period_jitter_us"];
            println!(
                "  tick lateness us: p50 {} p99 {} p99.9 {} max {}; missed deadlines {}",
                f(&j["p50"]),
                f(&j["p99"]),
                f(&j["p999"]),
                f(&j["max"]),
                s["missed_deadlines"]
            );
        }
        println!(
            "  frames sent {}, commands received {}, CRC errors {}, dropped {}, timeouts {}",
            s["frames_sent"],
            s["commands_received"],
            s["crc_errors"],
            s["dropped"],
            s["lockstep_timeouts"]
        );
        if let Some(l) = s["latency_us"].as_object() {
            println!(
                "  frame-to-command latency us: p50 {} p99 {}",
                f(&l["p50"]),
                f(&l["p99"])
            );
        }
        let fl = &s["flight"];
        println!(
            "  flight: apogee {} m at {} s, max speed {} m/s",
            f(&fl["apogee_m"]),
            f(&fl["apogee_time_s"]),
            f(&fl["max_speed_mps"])
        );
        if let Some(rec) = r.physics.flight.recovery_report() {
            println!("  recovery: {}", super::simulate::recovery_text(&rec));
        }
        for f in r.physics.faults.faults() {
            let t = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.3} s"));
            println!(
                "  fault {:<24} started {}, ended {}, acted {} times",
                f.name(),
                t(f.started_s),
                t(f.ended_s),
                f.hits
            );
        }
        if !r.physics.faults.is_empty() || !r.physics.board.events().is_empty() {
            let ev: Vec<String> = r
                .physics
                .board
                .events()
                .iter()
                .map(|(t, k)| {
                    format!(
                        "{} at {t:.3} s",
                        serde_json::to_value(k)
                            .ok()
                            .and_then(|v| v.as_str().map(str::to_string))
                            .unwrap_or_default()
                    )
                })
                .collect();
            println!(
                "  board: {}",
                if ev.is_empty() {
                    "no status change".to_string()
                } else {
                    ev.join(", ")
                }
            );
        }
        if let Some(p) = &a.out {
            println!("  run log: {p} ({} rows)", r.log_rows);
        }
        if let (Some(p), Some(Ok((n, lost)))) = (&a.capture, &r.capture) {
            println!("  capture: {p} ({n} chunks, {lost} lost)");
        }
    }
    if let Some(msg) = &r.physics.stopped_by_timeout {
        anyhow::bail!("{msg}");
    }
    Ok(())
}

/// Start the dashboard if asked for and hand its hub to the run.
pub fn start_dashboard(a: &Args, setup: &mut RunSetup) -> anyhow::Result<Option<Dashboard>> {
    let meta = json!({
        "mode": "live",
        "title": format!("{} ({})", a.vehicle, a.link.as_deref().unwrap_or("no board")),
        "pace": if a.mode == ModeArg::Lockstep { "lockstep" } else { "realtime" },
        "protocol": a.protocol.name(),
        "duration_s": a.duration_s,
    });
    let cpus = setup.cfg.cpu_plan.as_ref().map(|p| p.others.clone());
    let d = a.views.start(meta, cpus)?;
    setup.dashboard = d.as_ref().map(|d| d.hub.clone());
    Ok(d)
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let (mut setup, site) = setup(a)?;
    let dash = start_dashboard(a, &mut setup)?;
    let r = hil::run(setup);
    a.views.hold(dash);
    report(&r?, &site, a)
}
