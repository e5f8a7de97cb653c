//! Link capture and the two replays, against the emulator over pseudo-terminals:
//! - `run --capture` records every byte both ways; `replay-capture` decodes it back to the
//!   frames and answers the run counted;
//! - the capture's board side played back (`replay-capture --serve`) to the same host gives
//!   the same RUN.csv, byte for byte: a host-side regression test without the board;
//! - `replay-log` feeds a recorded flight (here the RUN.csv of a HIL run, which is a flight
//!   log) to the board open loop, and the board commands what it commanded in that run.
#[macro_use]
mod common;

use common::*;
use firmware_proto::Mode;
use protocol::link::LinkSpec;
use sim_host::cli::capture::{board_script, decode, serve};
use sim_host::cli::replay_log::{frames_of, replay};
use sim_host::cli::run::ModeArg;
use sim_host::gap::log::FlightLog;
use sim_host::hil::capture::{CaptureFile, Dir};
use sim_host::hil::codec::ProtocolKind;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

fn read_capture(path: &str) -> CaptureFile {
    CaptureFile::parse(&std::fs::read_to_string(path).unwrap(), path).unwrap()
}

/// A lockstep run with the damping board, captured, logged.
fn captured_run(p: ProtocolKind, tmp: &Tmp, duration_s: f64) -> HostRun {
    let mut args = run_args(None, p, ModeArg::Lockstep, duration_s);
    args.out = Some(tmp.s("run.csv"));
    args.capture = Some(tmp.s("cap.csv"));
    fly_on_pty(args, &emu_cfg(p, Mode::RateDamping)).0
}

/// Every byte the host sent and received is in the capture, and decodes to exactly the
/// frames and answers the run counted.
fn the_capture_holds_every_byte_and_decodes_to_the_run(p: ProtocolKind) {
    let what = proto_name(p);
    let tmp = Tmp::new("capture");
    let r = captured_run(p, &tmp, 3.0);
    let cap = read_capture(&tmp.s("cap.csv"));
    assert_eq!(cap.meta("protocol"), Some(what));
    let bytes = |d: Dir| -> u64 {
        cap.chunks
            .iter()
            .filter(|c| c.dir == d)
            .map(|c| c.bytes.len() as u64)
            .sum()
    };
    assert_eq!(bytes(Dir::HostToBoard), r.n("bytes_sent"), "{what}");
    assert_eq!(bytes(Dir::BoardToHost), r.n("bytes_received"), "{what}");
    assert_eq!(r.summary["capture"]["lost_chunks"], 0);
    assert_eq!(
        r.summary["capture"]["chunks"].as_u64(),
        Some(cap.chunks.len() as u64)
    );
    let rows = decode(&cap, p);
    let n = |d: Dir, k: &str| rows.iter().filter(|x| x.dir == d && x.kind == k).count() as u64;
    assert_eq!(n(Dir::HostToBoard, "sensor_frame"), r.n("frames"), "{what}");
    assert_eq!(
        n(Dir::BoardToHost, "fin_command"),
        r.n("commands_received"),
        "{what}"
    );
    assert_eq!(
        n(Dir::HostToBoard, "error") + n(Dir::BoardToHost, "error"),
        0
    );
    assert_eq!(
        n(Dir::BoardToHost, "heartbeat"),
        r.n("board_heartbeats"),
        "{what}"
    );
    if p == ProtocolKind::Postcard {
        assert!(n(Dir::HostToBoard, "hello") >= 1 && n(Dir::BoardToHost, "hello") >= 1);
    }
    // In time order, the first sensor frame before its answer.
    assert!(cap.chunks.windows(2).all(|w| w[0].t_ns <= w[1].t_ns));
    let first_frame = rows.iter().position(|x| x.kind == "sensor_frame").unwrap();
    let first_cmd = rows.iter().position(|x| x.kind == "fin_command").unwrap();
    assert!(first_frame < first_cmd);
}
both!(the_capture_holds_every_byte_and_decodes_to_the_run);

/// The recorded board side, played back to the same host flying the same run, gives the
/// same RUN.csv: every answer in its place, no board needed.
fn the_replayed_board_side_reproduces_the_run_bit_for_bit(p: ProtocolKind) {
    let what = proto_name(p);
    let tmp = Tmp::new("replaycap");
    let a = captured_run(p, &tmp, 3.0);
    let cap = read_capture(&tmp.s("cap.csv"));
    let script = board_script(&cap, p);
    // Fly again against the playback on a fresh pty.
    let (master, slave, path) = pty();
    let (mut btx, mut brx) = protocol::link::from_serial_port(Box::new(master)).unwrap();
    let stop = AtomicBool::new(false);
    let mut args = run_args(Some(format!("serial:{path}")), p, ModeArg::Lockstep, 3.0);
    args.out = Some(tmp.s("run2.csv"));
    let (b, report) = std::thread::scope(|s| {
        let board = s.spawn(|| {
            serve(
                &script,
                p,
                btx.as_mut(),
                brx.as_mut(),
                Duration::from_millis(300),
                &stop,
            )
        });
        let b = fly(&args);
        stop.store(true, Ordering::Relaxed);
        (b, board.join().unwrap())
    });
    drop(slave);
    assert_eq!(
        report.chunks_sent, report.chunks_total,
        "{what}: {report:?}"
    );
    assert_eq!(b.n("frames"), a.n("frames"), "{what}");
    assert_eq!(b.n("commands_applied"), a.n("commands_applied"), "{what}");
    assert_eq!(b.n("lockstep_timeouts"), 0, "{what}");
    let run1 = std::fs::read_to_string(tmp.s("run.csv")).unwrap();
    let run2 = std::fs::read_to_string(tmp.s("run2.csv")).unwrap();
    assert!(
        run1 == run2,
        "{what}: the replayed run differs from the recorded one"
    );
}
both!(the_replayed_board_side_reproduces_the_run_bit_for_bit);

/// A recorded flight fed to the same board, open loop: the board answers every frame with
/// the command it gave in the flight (the RUN.csv row after a frame holds its answer).
fn replay_log_gives_the_commands_of_the_recorded_flight(p: ProtocolKind) {
    let what = proto_name(p);
    let tmp = Tmp::new("replaylog");
    let mut args = run_args(None, p, ModeArg::Lockstep, 3.0);
    args.out = Some(tmp.s("run.csv"));
    let (_, _) = fly_on_pty(args, &emu_cfg(p, Mode::RateDamping));
    let log = FlightLog::read(std::path::Path::new(&tmp.s("run.csv"))).unwrap();
    let frames = frames_of(&log);
    let run = Csv::read(&tmp.s("run.csv"));
    assert_eq!(frames.len(), run.len());
    let (master, slave, path) = pty();
    let spec: LinkSpec = format!("serial:{path}").parse().unwrap();
    let (r, board) =
        sim_host::cli::demo::with_emulator_on_pty(master, &emu_cfg(p, Mode::RateDamping), || {
            replay(
                &frames,
                &spec,
                p,
                true,
                15f32.to_radians(),
                Duration::from_secs(5),
            )
        })
        .unwrap();
    drop(slave);
    let r = r.unwrap();
    let board = board.unwrap();
    assert_eq!(
        u64::from(board.frames),
        frames.len() as u64,
        "{what}: {board}"
    );
    assert!(r.answers.iter().all(|a| a.is_some()), "{what}");
    let max_fin = 15f64.to_radians();
    for i in 0..run.len() - 1 {
        let (c, _) = r.answers[i].unwrap();
        assert_eq!(
            f64::from(c.flags),
            run.f(i + 1, "board_flags"),
            "{what}: frame {i}"
        );
        for (k, col) in ["a", "b", "c", "d"].iter().enumerate() {
            let recorded = run.f(i + 1, &format!("cmd_fin_{col}_deg"));
            let got = f64::from(c.fin_rad[k]).to_degrees();
            // Postcard carries the f32 exactly; MAVLink as a control in [-1, 1].
            let tol = if p == ProtocolKind::Postcard {
                1e-9
            } else {
                1e-6 * max_fin.to_degrees()
            };
            assert!(
                (got - recorded).abs() <= tol,
                "{what}: frame {i} fin {col}: {got} vs {recorded}"
            );
        }
    }
    // The board detected the launch on the same frame as in the flight.
    let launched = |i: usize| run.f(i, "board_flags") as u8 & protocol::status::LAUNCHED != 0;
    let row = (1..run.len()).find(|&i| launched(i)).unwrap();
    let (c, _) = r.answers[row - 1].unwrap();
    assert!(c.flags & protocol::status::LAUNCHED != 0);
    assert!(r.answers[row - 2].unwrap().0.flags & protocol::status::LAUNCHED == 0);
}
both!(replay_log_gives_the_commands_of_the_recorded_flight);
