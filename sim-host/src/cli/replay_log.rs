//! `sim-host replay-log --log FLIGHT.csv --link LINK --protocol P`: a recorded flight's
//! sensor streams (docs/flight-log.md, parsed by gap/log.rs) fed to the board at their
//! recorded timing, open loop, and what the board commanded recorded: what would this
//! controller have done in that real flight?
//!
//! One sensor frame per log row, `time_us` from the first row, `fresh` bits for the streams
//! with a sample in that row (the others repeat their last value, as the host's frames do);
//! the temperature, which the log does not carry, is 15 deg C. `--mode realtime` (default)
//! sends each frame at its recorded time; `--mode lockstep` waits for each answer instead
//! (the board's outputs depend only on the frames, so both give the same commands unless the
//! board falls behind).
use super::run::ModeArg;
use crate::gap::log::{FlightLog, Stream};
use crate::hil::clock::{Clock, MonotonicClock};
use crate::hil::codec::{self, ProtocolKind};
use crate::hil::link_io::{Receiver, Sender, SentFrames};
use crate::hil::session::{LinkCounters, Outgoing};
use protocol::link::LinkSpec;
use protocol::{status, FinCommand, SensorFrame};
use serde_json::json;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The recorded flight (docs/flight-log.md; a HIL RUN.csv works too).
    #[arg(long)]
    pub log: String,
    /// serial:PATH[:BAUD], udpin:..., udpout:..., tcpin:..., tcpout:...
    #[arg(long)]
    pub link: String,
    #[arg(long, value_enum, default_value = "postcard")]
    pub protocol: ProtocolKind,
    /// realtime: the recorded timing; lockstep: each frame after the previous answer.
    #[arg(long, value_enum, default_value = "realtime")]
    pub mode: ModeArg,
    /// The board's deflection limit announced in the Hello (and MAVLink's control scale), deg.
    #[arg(long, default_value_t = 15.0)]
    pub max_fin_deg: f32,
    /// Lockstep: how long to wait for each answer.
    #[arg(long, default_value_t = 1000)]
    pub timeout_ms: u64,
    /// Write the commands (one row per frame) here.
    #[arg(long)]
    pub out: Option<String>,
    #[arg(long)]
    pub json: bool,
}

/// The frames of a log: (log time of the row, frame).
pub fn frames_of(log: &FlightLog) -> Vec<(f64, SensorFrame)> {
    let t0 = log.rows_t_s.first().copied().unwrap_or(0.0);
    let mut frames: Vec<(f64, SensorFrame)> = log
        .rows_t_s
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            (
                t,
                SensorFrame {
                    seq: i as u32,
                    time_us: ((t - t0) * 1e6).round().max(0.0) as u64,
                    temperature_c: 15.0,
                    ..Default::default()
                },
            )
        })
        .collect();
    for s in &log.streams {
        let bit = match s.stream {
            Stream::Accel => protocol::fresh::ACCEL,
            Stream::Gyro => protocol::fresh::GYRO,
            Stream::Mag => protocol::fresh::MAG,
            Stream::Baro => protocol::fresh::BARO,
        };
        for (k, &row) in s.row.iter().enumerate() {
            let v = |c: usize| s.values[c][k] as f32;
            let f = &mut frames[row].1;
            f.fresh |= bit;
            match s.stream {
                Stream::Accel => f.accel_mps2 = [v(0), v(1), v(2)],
                Stream::Gyro => f.gyro_radps = [v(0), v(1), v(2)],
                Stream::Mag => f.mag_ut = [v(0), v(1), v(2)],
                Stream::Baro => f.pressure_pa = v(0),
            }
        }
    }
    // Hold each stream's last value in the frames without a sample (the board reads only the
    // fresh ones; this keeps the frames readable).
    for i in 1..frames.len() {
        let prev = frames[i - 1].1;
        let f = &mut frames[i].1;
        if f.fresh & protocol::fresh::ACCEL == 0 {
            f.accel_mps2 = prev.accel_mps2;
        }
        if f.fresh & protocol::fresh::GYRO == 0 {
            f.gyro_radps = prev.gyro_radps;
        }
        if f.fresh & protocol::fresh::MAG == 0 {
            f.mag_ut = prev.mag_ut;
        }
        if f.fresh & protocol::fresh::BARO == 0 {
            f.pressure_pa = prev.pressure_pa;
        }
    }
    frames
}

/// What the board answered to each frame (None: no answer) and its latency.
pub struct Replay {
    pub answers: Vec<Option<(FinCommand, f64)>>,
    pub failsafes: u64,
    pub board_hello: Option<protocol::Hello>,
}

/// An open link to the board: the host's sender and receiver halves, polled by the caller
/// (no threads), after the handshake.
pub struct BoardLink {
    pub tx: Sender,
    pub rx: Receiver,
    pub counters: Arc<LinkCounters>,
    /// The board's Hello (postcard; MAVLink has none).
    pub board_hello: Option<protocol::Hello>,
}

/// Open `spec` and, in postcard, exchange Hellos (the host announcing `max_fin_rad` and
/// `frame_rate_hz`; resent every 250 ms, 3 s at most) and check the board's version. Marks
/// the flight started (no Hello after it: a Hello starts a new run on the board).
pub fn connect(
    spec: &LinkSpec,
    protocol: ProtocolKind,
    max_fin_rad: f32,
    frame_rate_hz: u16,
) -> anyhow::Result<BoardLink> {
    let (tx, rx) =
        protocol::link::open(spec).map_err(|e| anyhow::anyhow!("cannot open link {spec}: {e}"))?;
    let counters = Arc::new(LinkCounters::default());
    let sent = Arc::new(SentFrames::default());
    let (enc, dec) = codec::split(protocol, max_fin_rad);
    let hello = protocol::Hello {
        protocol_version: protocol::PROTOCOL_VERSION,
        role: 0,
        frame_rate_hz,
        accel_range_mps2: 16.0 * 9.80665,
        gyro_range_radps: 2000f32.to_radians(),
        max_fin_rad,
    };
    let mut tx = Sender::new(
        tx,
        enc,
        sent.clone(),
        counters.clone(),
        (protocol == ProtocolKind::Postcard).then_some(hello),
    );
    let mut rx = Receiver::new(rx, dec, sent, counters.clone());
    let clock = MonotonicClock;
    let mut board_hello = None;
    if protocol == ProtocolKind::Postcard {
        let t0 = clock.now_ns();
        let timeout = crate::hil::HELLO_TIMEOUT;
        while counters.board_hello_version.load(Ordering::Acquire) == 0 {
            if clock.now_ns().saturating_sub(t0) > timeout.as_nanos() as u64 {
                anyhow::bail!(
                    "no Hello from the board within {} s on {spec}",
                    timeout.as_secs()
                );
            }
            tx.poll_hello(clock.now_ns());
            rx.poll(Duration::from_millis(2), &mut |_| {});
        }
        if let Some(h) = rx.report.board_hello {
            protocol::handshake::check_hello(&h, 1).map_err(|e| anyhow::anyhow!("{spec}: {e}"))?;
        }
        board_hello = rx.report.board_hello;
    }
    counters.flight_started.store(true, Ordering::Release);
    Ok(BoardLink {
        tx,
        rx,
        counters,
        board_hello,
    })
}

/// Feed `frames` to the board on `spec`; the board's answers by frame.
pub fn replay(
    frames: &[(f64, SensorFrame)],
    spec: &LinkSpec,
    protocol: ProtocolKind,
    lockstep: bool,
    max_fin_rad: f32,
    timeout: Duration,
) -> anyhow::Result<Replay> {
    let BoardLink {
        mut tx,
        mut rx,
        board_hello,
        ..
    } = connect(spec, protocol, max_fin_rad, 0)?;
    let clock = MonotonicClock;
    let mut out = Replay {
        answers: vec![None; frames.len()],
        failsafes: 0,
        board_hello,
    };
    let take = |a: crate::hil::session::Arrived, out: &mut Replay, t_sent: &[u64]| {
        if a.cmd.flags & status::FAILSAFE != 0 {
            out.failsafes += 1;
            return;
        }
        let i = a.cmd.seq as usize;
        if let Some(slot) = out.answers.get_mut(i) {
            if slot.is_none() {
                let lat = a.arrival_ns.saturating_sub(t_sent[i]) as f64 * 1e-3;
                *slot = Some((a.cmd, lat));
            }
        }
    };
    let mut t_sent = vec![0u64; frames.len()];
    let start = clock.now_ns();
    let t_first = frames.first().map(|f| f.0).unwrap_or(0.0);
    for (i, (t, f)) in frames.iter().enumerate() {
        if !lockstep {
            // Wait for the frame's recorded time, reading answers meanwhile.
            let due = start + ((t - t_first) * 1e9) as u64;
            loop {
                let now = clock.now_ns();
                if now >= due {
                    break;
                }
                let wait = Duration::from_nanos((due - now).min(2_000_000));
                rx.poll(wait, &mut |a| take(a, &mut out, &t_sent));
            }
        }
        t_sent[i] = clock.now_ns();
        tx.send_items(&[Outgoing::Frame(*f)]);
        tx.poll_heartbeat(clock.now_ns());
        if lockstep {
            let limit = timeout.as_nanos() as u64;
            while out.answers[i].is_none() && clock.now_ns() - t_sent[i] < limit {
                rx.poll(Duration::from_millis(2), &mut |a| {
                    take(a, &mut out, &t_sent)
                });
            }
        } else {
            rx.poll(Duration::ZERO, &mut |a| take(a, &mut out, &t_sent));
        }
    }
    // The last answers.
    let end = clock.now_ns();
    while clock.now_ns() - end < 50_000_000 && out.answers.last().is_some_and(|a| a.is_none()) {
        rx.poll(Duration::from_millis(2), &mut |a| {
            take(a, &mut out, &t_sent)
        });
    }
    Ok(out)
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let log = FlightLog::read(Path::new(&a.log)).map_err(|e| anyhow::anyhow!("{e}"))?;
    let frames = frames_of(&log);
    if frames.is_empty() {
        anyhow::bail!("{}: no data rows", a.log);
    }
    let spec: LinkSpec = a
        .link
        .parse()
        .map_err(|e| anyhow::anyhow!("--link {}: {e}", a.link))?;
    if !(a.max_fin_deg.is_finite() && a.max_fin_deg > 0.0) {
        anyhow::bail!("--max-fin-deg must be > 0, got {}", a.max_fin_deg);
    }
    let r = replay(
        &frames,
        &spec,
        a.protocol,
        a.mode == ModeArg::Lockstep,
        a.max_fin_deg.to_radians(),
        Duration::from_millis(a.timeout_ms),
    )?;
    let summary = summarize(&frames, &r, a);
    if let Some(p) = &a.out {
        write_commands(p, &frames, &r)?;
    }
    if a.json {
        super::print_json(&summary)
    } else {
        let f = |k: &str| {
            summary[k]
                .as_f64()
                .map(|x| format!("{x:.3} s"))
                .unwrap_or_else(|| "never".into())
        };
        println!(
            "{} frames from {}, {} answered; launch detected {}, closed loop from {}, deploy {}; max |fin| {:.2} deg",
            summary["frames"],
            a.log,
            summary["answered"],
            f("launch_detected_t_s"),
            f("closed_loop_t_s"),
            f("deploy_t_s"),
            summary["max_abs_fin_deg"].as_f64().unwrap_or(0.0)
        );
        if let Some(p) = &a.out {
            println!("  commands written to {p}");
        }
        Ok(())
    }
}

/// The replay's summary: answered frames, when the board's status bits first rose (in the
/// log's clock), the largest deflection and the latency.
pub fn summarize(frames: &[(f64, SensorFrame)], r: &Replay, a: &Args) -> serde_json::Value {
    let first = |bit: u8| {
        frames
            .iter()
            .zip(&r.answers)
            .find(|(_, x)| x.is_some_and(|(c, _)| c.flags & bit != 0))
            .map(|((t, _), _)| *t)
    };
    let answered: Vec<_> = r.answers.iter().flatten().collect();
    let max_fin = answered
        .iter()
        .flat_map(|(c, _)| c.fin_rad)
        .fold(0.0f64, |m, x| m.max(f64::from(x).abs().to_degrees()));
    let mut lat: Vec<f64> = answered.iter().map(|(_, l)| *l).collect();
    lat.sort_by(f64::total_cmp);
    let pct =
        |p: f64| (!lat.is_empty()).then(|| lat[((lat.len() - 1) as f64 * p).round() as usize]);
    json!({
        "log": a.log,
        "link": a.link,
        "protocol": a.protocol.name(),
        "mode": if a.mode == ModeArg::Lockstep { "lockstep" } else { "realtime" },
        "frames": frames.len(),
        "answered": answered.len(),
        "failsafes": r.failsafes,
        "launch_detected_t_s": first(status::LAUNCHED),
        "closed_loop_t_s": first(status::CLOSED_LOOP),
        "deploy_t_s": first(status::DEPLOY),
        "max_abs_fin_deg": max_fin,
        "latency_us": {"p50": pct(0.5), "p99": pct(0.99), "max": lat.last()},
    })
}

/// One row per frame: the log time, the frame, and the board's answer to it.
fn write_commands(path: &str, frames: &[(f64, SensorFrame)], r: &Replay) -> anyhow::Result<()> {
    let f =
        std::fs::File::create(path).map_err(|e| anyhow::anyhow!("cannot create {path}: {e}"))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(
        w,
        "t_s,frame_seq,frame_time_us,answered,latency_us,cmd_fin_a_deg,cmd_fin_b_deg,cmd_fin_c_deg,cmd_fin_d_deg,board_flags"
    )?;
    for ((t, fr), ans) in frames.iter().zip(&r.answers) {
        match ans {
            Some((c, lat)) => {
                let d = c.fin_rad.map(|x| f64::from(x).to_degrees());
                writeln!(
                    w,
                    "{t},{},{},1,{lat:.1},{},{},{},{},{}",
                    fr.seq, fr.time_us, d[0], d[1], d[2], d[3], c.flags
                )?;
            }
            None => writeln!(w, "{t},{},{},0,,,,,,", fr.seq, fr.time_us)?,
        }
    }
    w.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_frame_per_row_with_the_streams_fresh_where_they_have_samples() {
        let text = "t_s,ax_mps2,ay_mps2,az_mps2,gx_radps,gy_radps,gz_radps,p_pa\n\
                    12.000,9.8,0,0,0.1,0,0,95000\n\
                    12.002,9.9,0,0,,,,\n\
                    12.004,,,,0.3,0,0,94990\n";
        let log = FlightLog::parse(text, "t.csv").unwrap();
        let f = frames_of(&log);
        assert_eq!(f.len(), 3);
        assert_eq!(f[0].1.time_us, 0);
        assert_eq!(f[2].1.time_us, 4000);
        assert_eq!(f[2].0, 12.004);
        use protocol::fresh::*;
        assert_eq!(f[0].1.fresh, ACCEL | GYRO | BARO);
        assert_eq!(f[1].1.fresh, ACCEL);
        assert_eq!(f[2].1.fresh, GYRO | BARO);
        assert_eq!(f[1].1.gyro_radps, [0.1, 0.0, 0.0], "held");
        assert_eq!(f[2].1.accel_mps2, [9.9, 0.0, 0.0], "held");
        assert_eq!(f[2].1.pressure_pa, 94990.0);
        assert_eq!((f[0].1.seq, f[2].1.seq), (0, 2));
    }
}
