//! `sim-host replay-capture FILE`: a link capture (`run --capture`, hil/capture.rs) decoded
//! into a readable table, and its board side played back to a host (`--serve LINK`) for a
//! host-side regression test: the same host against the same answers must fly the same bits.
use crate::hil::capture::{CaptureFile, Dir};
use crate::hil::codec::ProtocolKind;
use protocol::frame::{Decoder, FrameError};
use protocol::link::LinkSpec;
use protocol::mavlink::{MavMessage, MavlinkParser};
use protocol::Message;
use serde_json::json;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The capture file (`sim-host run --capture FILE`).
    pub file: String,
    /// The wire format (default: the capture's `# protocol=` line).
    #[arg(long, value_enum)]
    pub protocol: Option<ProtocolKind>,
    /// Write the decoded table as CSV here instead of printing it.
    #[arg(long)]
    pub out: Option<String>,
    /// Play the recorded board side back to a host on this link (answers paced by the host's
    /// frames) instead of printing the table.
    #[arg(long, value_name = "LINK")]
    pub serve: Option<String>,
    /// With --serve: stop after this long without a host frame once everything was sent.
    #[arg(long, default_value_t = 2.0)]
    pub idle_s: f64,
    #[arg(long)]
    pub json: bool,
}

/// One decoded message of a capture.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub t_s: f64,
    pub dir: Dir,
    /// The chunk's size (the first message of a chunk carries it; 0 for the others).
    pub bytes: usize,
    /// The message (Rust Debug form), or the decoder's error.
    pub message: String,
    /// Whether this is a sensor frame (host) or a fin command (board).
    pub kind: &'static str,
}

/// A stream decoder for one direction of either protocol.
enum StreamDecoder {
    Postcard(Box<Decoder>),
    Mavlink(Box<MavlinkParser>),
}

impl StreamDecoder {
    fn new(p: ProtocolKind) -> Self {
        match p {
            ProtocolKind::Postcard => StreamDecoder::Postcard(Box::default()),
            ProtocolKind::Mavlink => StreamDecoder::Mavlink(Box::new(MavlinkParser::new())),
        }
    }

    /// Every message (kind, text) the bytes complete.
    fn push(&mut self, bytes: &[u8], out: &mut Vec<(&'static str, String)>) {
        match self {
            StreamDecoder::Postcard(d) => d.push_slice(bytes, |r| {
                out.push(match r {
                    Ok(m) => (postcard_kind(&m), format!("{m:?}")),
                    Err(e) => ("error", format!("rejected: {}", frame_error(&e))),
                })
            }),
            StreamDecoder::Mavlink(p) => p.push_slice(bytes, |r| {
                out.push(match r {
                    Ok((h, m)) => (
                        mavlink_kind(&m),
                        format!(
                            "seq {} sysid {} compid {} {m:?}",
                            h.sequence, h.system_id, h.component_id
                        ),
                    ),
                    Err(e) => ("error", format!("rejected: {e}")),
                })
            }),
        }
    }
}

fn frame_error(e: &FrameError) -> String {
    format!("{e}")
}

fn postcard_kind(m: &Message) -> &'static str {
    match m {
        Message::Hello(_) => "hello",
        Message::SensorFrame(_) => "sensor_frame",
        Message::FinCommand(_) => "fin_command",
        Message::Heartbeat(_) => "heartbeat",
        Message::ActuatorTest(_) => "actuator_test",
        Message::ActuatorTestAck(_) => "actuator_test_ack",
    }
}

fn mavlink_kind(m: &MavMessage) -> &'static str {
    match m {
        MavMessage::HIL_SENSOR(_) => "sensor_frame",
        MavMessage::HIL_ACTUATOR_CONTROLS(_) => "fin_command",
        MavMessage::HEARTBEAT(_) => "heartbeat",
        MavMessage::HIL_STATE_QUATERNION(_) => "truth",
        MavMessage::COMMAND_LONG(_) => "actuator_test",
        MavMessage::COMMAND_ACK(_) => "actuator_test_ack",
        _ => "other",
    }
}

/// The capture's protocol: `--protocol`, else its header line.
pub fn protocol_of(
    c: &CaptureFile,
    arg: Option<ProtocolKind>,
    file: &str,
) -> anyhow::Result<ProtocolKind> {
    if let Some(p) = arg {
        return Ok(p);
    }
    match c.meta("protocol") {
        Some("postcard") => Ok(ProtocolKind::Postcard),
        Some("mavlink") => Ok(ProtocolKind::Mavlink),
        Some(o) => anyhow::bail!("{file}: `# protocol={o}` is neither postcard nor mavlink"),
        None => anyhow::bail!("{file}: no `# protocol=` line; give --protocol"),
    }
}

/// Decode a capture into rows, one per message (or decode error), in time order.
pub fn decode(c: &CaptureFile, p: ProtocolKind) -> Vec<Row> {
    let mut h2b = StreamDecoder::new(p);
    let mut b2h = StreamDecoder::new(p);
    let mut rows = Vec::new();
    let mut msgs = Vec::new();
    for ch in &c.chunks {
        msgs.clear();
        match ch.dir {
            Dir::HostToBoard => h2b.push(&ch.bytes, &mut msgs),
            Dir::BoardToHost => b2h.push(&ch.bytes, &mut msgs),
        }
        let t_s = ch.t_ns as f64 * 1e-9;
        if msgs.is_empty() {
            rows.push(Row {
                t_s,
                dir: ch.dir,
                bytes: ch.bytes.len(),
                message: "(part of a frame)".into(),
                kind: "partial",
            });
        }
        for (i, (kind, m)) in msgs.drain(..).enumerate() {
            rows.push(Row {
                t_s,
                dir: ch.dir,
                bytes: if i == 0 { ch.bytes.len() } else { 0 },
                message: m,
                kind,
            });
        }
    }
    rows
}

/// How far a host is, for pacing a playback: its sensor frames, plus 1 once it has sent a
/// Hello (a host may repeat its Hello until answered; only the first counts).
fn progress(frames: u64, hellos: u64) -> u64 {
    frames + hellos.min(1)
}

/// The recorded board side, each chunk with the host's [`progress`] when the board sent it.
pub fn board_script(c: &CaptureFile, p: ProtocolKind) -> Vec<(u64, Vec<u8>)> {
    let mut host = StreamDecoder::new(p);
    let (mut frames, mut hellos) = (0u64, 0u64);
    let mut msgs = Vec::new();
    let mut script = Vec::new();
    for ch in &c.chunks {
        match ch.dir {
            Dir::HostToBoard => {
                msgs.clear();
                host.push(&ch.bytes, &mut msgs);
                frames += msgs.iter().filter(|(k, _)| *k == "sensor_frame").count() as u64;
                hellos += msgs.iter().filter(|(k, _)| *k == "hello").count() as u64;
            }
            Dir::BoardToHost => script.push((progress(frames, hellos), ch.bytes.clone())),
        }
    }
    script
}

/// What a playback did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ServeReport {
    /// Sensor frames the host sent.
    pub host_frames: u64,
    pub chunks_sent: u64,
    pub chunks_total: u64,
    pub send_errors: u64,
}

/// Play `script` (see [`board_script`]) to the host on `tx`/`rx`: each chunk goes out as soon
/// as the host has sent as many frames as the board had received when it was recorded.
/// Returns when all is sent and the host has been quiet for `idle`, when `stop` is set, or
/// when the link fails.
pub fn serve(
    script: &[(u64, Vec<u8>)],
    p: ProtocolKind,
    tx: &mut dyn protocol::link::LinkTx,
    rx: &mut dyn protocol::link::LinkRx,
    idle: Duration,
    stop: &AtomicBool,
) -> ServeReport {
    let mut host = StreamDecoder::new(p);
    let mut rep = ServeReport {
        chunks_total: script.len() as u64,
        ..Default::default()
    };
    let mut next = 0usize;
    let mut hellos = 0u64;
    let mut buf = vec![0u8; 4096];
    let mut msgs = Vec::new();
    let mut last_heard = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        while next < script.len() && script[next].0 <= progress(rep.host_frames, hellos) {
            if tx.send(&script[next].1).is_err() {
                rep.send_errors += 1;
            }
            rep.chunks_sent += 1;
            next += 1;
        }
        if next == script.len() && last_heard.elapsed() > idle {
            break;
        }
        match rx.recv(&mut buf, Duration::from_millis(5)) {
            Ok(0) => {}
            Ok(n) => {
                last_heard = Instant::now();
                msgs.clear();
                host.push(&buf[..n], &mut msgs);
                rep.host_frames += msgs.iter().filter(|(k, _)| *k == "sensor_frame").count() as u64;
                hellos += msgs.iter().filter(|(k, _)| *k == "hello").count() as u64;
            }
            Err(_) => break,
        }
    }
    rep
}

fn csv_field(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.file)
        .map_err(|e| anyhow::anyhow!("cannot read the capture {}: {e}", a.file))?;
    let cap = CaptureFile::parse(&text, &a.file).map_err(anyhow::Error::msg)?;
    let p = protocol_of(&cap, a.protocol, &a.file)?;
    if let Some(link) = &a.serve {
        let spec: LinkSpec = link
            .parse()
            .map_err(|e| anyhow::anyhow!("--serve {link}: {e}"))?;
        let (mut tx, mut rx) =
            protocol::link::open(&spec).map_err(|e| anyhow::anyhow!("cannot open {spec}: {e}"))?;
        let script = board_script(&cap, p);
        let stop = AtomicBool::new(false);
        let rep = serve(
            &script,
            p,
            tx.as_mut(),
            rx.as_mut(),
            Duration::from_secs_f64(a.idle_s.max(0.0)),
            &stop,
        );
        if a.json {
            return super::print_json(&serde_json::to_value(&rep)?);
        }
        println!(
            "replayed {} of {} board chunks to {} host frames on {spec} ({} failed sends)",
            rep.chunks_sent, rep.chunks_total, rep.host_frames, rep.send_errors
        );
        return Ok(());
    }
    let rows = decode(&cap, p);
    if let Some(out) = &a.out {
        let f =
            std::fs::File::create(out).map_err(|e| anyhow::anyhow!("cannot create {out}: {e}"))?;
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "t_s,dir,bytes,kind,message")?;
        for r in &rows {
            writeln!(
                w,
                "{:.9},{},{},{},{}",
                r.t_s,
                r.dir.tag(),
                r.bytes,
                r.kind,
                csv_field(&r.message)
            )?;
        }
        w.flush()?;
    }
    let count = |d: Dir, k: &str| rows.iter().filter(|r| r.dir == d && r.kind == k).count();
    let summary = json!({
        "protocol": p.name(),
        "chunks": cap.chunks.len(),
        "h2b_bytes": cap.chunks.iter().filter(|c| c.dir == Dir::HostToBoard).map(|c| c.bytes.len()).sum::<usize>(),
        "b2h_bytes": cap.chunks.iter().filter(|c| c.dir == Dir::BoardToHost).map(|c| c.bytes.len()).sum::<usize>(),
        "sensor_frames": count(Dir::HostToBoard, "sensor_frame"),
        "fin_commands": count(Dir::BoardToHost, "fin_command"),
        "hellos": [count(Dir::HostToBoard, "hello"), count(Dir::BoardToHost, "hello")],
        "heartbeats": [count(Dir::HostToBoard, "heartbeat"), count(Dir::BoardToHost, "heartbeat")],
        "errors": [count(Dir::HostToBoard, "error"), count(Dir::BoardToHost, "error")],
        "duration_s": cap.chunks.last().map(|c| c.t_ns as f64 * 1e-9).unwrap_or(0.0),
    });
    if a.json {
        super::print_json(&summary)
    } else {
        if a.out.is_none() {
            println!("{:>12} {:<3} {:>5}  message", "t_s", "dir", "bytes");
            for r in &rows {
                println!(
                    "{:>12.6} {:<3} {:>5}  {}",
                    r.t_s,
                    r.dir.tag(),
                    if r.bytes > 0 {
                        r.bytes.to_string()
                    } else {
                        String::new()
                    },
                    r.message
                );
            }
        }
        println!(
            "{} chunks: {} sensor frames, {} fin commands, errors h2b {} b2h {}",
            summary["chunks"],
            summary["sensor_frames"],
            summary["fin_commands"],
            summary["errors"][0],
            summary["errors"][1]
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hil::capture::Chunk;
    use protocol::{FinCommand, SensorFrame};

    fn frame(m: &Message) -> Vec<u8> {
        let mut b = [0u8; protocol::MAX_FRAME_LEN];
        let n = protocol::encode(m, &mut b).unwrap();
        b[..n].to_vec()
    }

    fn capture() -> CaptureFile {
        let sf = |seq| {
            Message::SensorFrame(SensorFrame {
                seq,
                ..Default::default()
            })
        };
        let fc = |seq| {
            Message::FinCommand(FinCommand {
                seq,
                ..Default::default()
            })
        };
        let c = |t_ns, dir, bytes| Chunk { t_ns, dir, bytes };
        let mut two = frame(&sf(1));
        two.extend(frame(&sf(2)));
        let f2 = frame(&fc(2));
        CaptureFile {
            meta: vec![("protocol".into(), "postcard".into())],
            chunks: vec![
                c(10, Dir::HostToBoard, frame(&sf(0))),
                c(20, Dir::BoardToHost, frame(&fc(0))),
                c(30, Dir::HostToBoard, two),
                c(40, Dir::BoardToHost, frame(&fc(1))),
                c(50, Dir::BoardToHost, f2[..5].to_vec()),
                c(60, Dir::BoardToHost, f2[5..].to_vec()),
                c(70, Dir::BoardToHost, vec![1, 2, 3, 0]),
            ],
        }
    }

    #[test]
    fn the_table_has_one_row_per_message_and_the_decode_errors() {
        let rows = decode(&capture(), ProtocolKind::Postcard);
        let kinds: Vec<_> = rows.iter().map(|r| (r.dir.tag(), r.kind)).collect();
        assert_eq!(
            kinds,
            [
                ("h2b", "sensor_frame"),
                ("b2h", "fin_command"),
                ("h2b", "sensor_frame"),
                ("h2b", "sensor_frame"),
                ("b2h", "fin_command"),
                ("b2h", "partial"),
                ("b2h", "fin_command"),
                ("b2h", "error"),
            ]
        );
        assert!(rows[2].message.contains("seq: 1") && rows[3].message.contains("seq: 2"));
        assert_eq!(rows[3].bytes, 0, "the second message of a chunk");
        assert!((rows[1].t_s - 20e-9).abs() < 1e-18);
    }

    #[test]
    fn the_board_script_keys_each_answer_to_the_frames_before_it() {
        let s = board_script(&capture(), ProtocolKind::Postcard);
        let keys: Vec<u64> = s.iter().map(|x| x.0).collect();
        assert_eq!(keys, [1, 3, 3, 3, 3]);
    }
}
