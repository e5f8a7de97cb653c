//! Loopback HIL flights with the board emulator, no hardware: over a pseudo-terminal pair
//! (as `sim-host demo`) in both protocols, lockstep and realtime, and over UDP and TCP.
#[macro_use]
mod common;

use common::*;
use firmware_proto::emu::{self, EmuConfig, Summary};
use firmware_proto::Mode;
use protocol::link::LinkSpec;
use sim_host::cli::run::ModeArg;
use sim_host::hil::codec::ProtocolKind;
use std::sync::atomic::{AtomicBool, Ordering};

/// Every frame answered once, nothing lost or corrupt, in either direction.
fn assert_all_answered(r: &HostRun, b: &Summary, what: &str) {
    // First, as it explains the rest: a board that fails safe during a lockstep flight went
    // more than 100 ms without a frame, i.e. the host was waiting for an answer it had lost;
    // the board's failsafe command then reaches the host as a stale answer. One failsafe
    // after the last frame is the documented end of every run (the frames stop; the test's
    // teardown can take longer than 100 ms on a loaded machine): the host never reads that
    // command, so it shows as one board command more than frames and no stale answer.
    let frames = r.n("frames");
    let trailing = b.failsafes == 1
        && b.commands == frames + 1
        && r.n("stale_commands") == 0
        && r.n("commands_received") == frames;
    assert!(
        b.failsafes == 0 || trailing,
        "{what}: the board failed safe {} times during the flight: the host lost answers and waited; {b}; {}",
        b.failsafes,
        r.summary
    );
    assert!(frames > 0, "{what}: no frames");
    assert_eq!(r.n("frames_sent"), frames, "{what}: {}", r.summary);
    assert_eq!(r.n("commands_received"), frames, "{what}: {}", r.summary);
    assert_eq!(r.n("commands_applied"), frames, "{what}: {}", r.summary);
    assert_eq!(r.n("dropped"), 0, "{what}");
    assert_eq!(r.n("crc_errors"), 0, "{what}");
    assert_eq!(r.n("decode_errors"), 0, "{what}");
    assert_eq!(r.n("stale_commands"), 0, "{what}");
    assert_eq!(r.n("lockstep_timeouts"), 0, "{what}");
    assert_eq!(r.n("send_errors"), 0, "{what}");
    assert!(r.result.physics.stopped_by_timeout.is_none(), "{what}");
    // The board saw every frame and rejected none.
    assert_eq!(u64::from(b.frames), frames, "{what}: {b}");
    assert_eq!(b.rejected, 0, "{what}: {b}");
    assert_eq!(b.commands, frames + u64::from(b.failsafes), "{what}: {b}");
}

fn event(r: &HostRun, name: &str) -> Option<f64> {
    r.event(name)
}

/// The whole flight, pad to impact, lockstep over a pty: every one of its ~6 500 frames is
/// answered, and applied before the next frame, the board detects the launch on the first
/// frames of the water thrust, and the flight ends on the ground.
///
/// Failed in MAVLink before 06fda76 fixed it; the bug as found (`lockstep_over_a_pty_every_frame_is_answered_and_the_flight_
/// completes::mavlink`): the host's sender records which `time_usec` it sent (for pairing the
/// echoed answers) only after the write returned, so an answer that comes back first is
/// unmatched and silently dropped; the host then waits until the board's failsafe command
/// (100 ms later, fins zero, same echoed time) arrives and takes that for the answer. A few
/// percent of the frames, so a lockstep flight takes seconds instead of 0.3 s and flies on
/// failsafe commands.
fn lockstep_over_a_pty_every_frame_is_answered_and_the_flight_completes(p: ProtocolKind) {
    let what = proto_name(p);
    let tmp = Tmp::new("loopback");
    let mut args = run_args(None, p, ModeArg::Lockstep, 15.0);
    args.out = Some(tmp.s("run.csv"));
    let (r, b) = fly_on_pty(args, &emu_cfg(p, Mode::RateDamping));
    eprintln!(
        "{what} lockstep pty: {} frames, wall {:.3} s, board {b}",
        r.n("frames"),
        r.result.physics.wall_time_s
    );
    assert_all_answered(&r, &b, what);
    // Each frame's answer was in force from that frame on: the row of frame n (the command
    // in force up to it) holds the answer to frame n - 1, never a failsafe.
    let run = Csv::read(&tmp.s("run.csv"));
    assert_eq!(run.len() as u64, r.n("frames"));
    for i in 1..run.len() {
        assert_eq!(run.f(i, "cmd_seq"), (i - 1) as f64, "{what}: row {i}");
        let flags = run.f(i, "board_flags") as u8;
        assert_eq!(flags & protocol::status::FAILSAFE, 0, "{what}: row {i}");
    }
    // The flight completes: impact, then the host's 0.5 s after it.
    let impact = event(&r, "impact").unwrap_or_else(|| panic!("{what}: no impact"));
    assert!(event(&r, "apogee").is_some(), "{what}");
    assert!(r.result.physics.flight.finished(), "{what}");
    let end = r.result.physics.sim_time_s;
    assert!(
        end < 15.0 && (end - impact - 0.5).abs() < 0.01,
        "{what}: end {end}, impact {impact}"
    );
    assert_eq!(r.n("frames"), r.result.physics.steps / 2, "{what}");
    // Launch: the water thrust (> 2 g from the first step) is detected at once: t_L is
    // the first frame (2 ms), detected 20 ms later.
    let t_l = b
        .launch_us
        .unwrap_or_else(|| panic!("{what}: no launch: {b}"));
    assert_eq!(t_l, 2_000, "{what}");
    // Postcard shakes hands (Hello both ways); MAVLink has no Hello.
    assert_eq!(
        r.summary["board_hello"].is_null(),
        p == ProtocolKind::Mavlink
    );
}
both!(lockstep_over_a_pty_every_frame_is_answered_and_the_flight_completes);

/// Realtime over a pty: the host keeps its 500 Hz and nearly every frame is answered in time
/// (asserted loosely: the machine is shared).
fn realtime_over_a_pty_most_frames_are_answered(p: ProtocolKind) {
    let what = proto_name(p);
    let args = run_args(None, p, ModeArg::Realtime, 2.0);
    let (r, b) = fly_on_pty(args, &emu_cfg(p, Mode::RateDamping));
    eprintln!(
        "{what} realtime pty: {} frames, {} answered, {} missed deadlines, wall {:.3} s; {b}",
        r.n("frames"),
        r.n("commands_received"),
        r.n("missed_deadlines"),
        r.result.physics.wall_time_s
    );
    assert_eq!(r.n("frames"), 1000, "{what}");
    assert_eq!(r.n("frames_sent"), 1000, "{what}");
    let answered = r.n("commands_received");
    assert!(answered >= 900, "{what}: {}", r.summary);
    assert!(r.n("commands_applied") >= 900, "{what}");
    assert_eq!(r.n("crc_errors"), 0, "{what}");
    assert_eq!(r.n("decode_errors"), 0, "{what}");
    assert_eq!(b.rejected, 0, "{what}: {b}");
    assert_eq!(u64::from(b.frames), 1000, "{what}: {b}");
    assert!(b.launch_us.is_some(), "{what}");
    // The run finished (generous: it is 2 s of wall time).
    assert!(r.result.physics.wall_time_s < 30.0);
}
both!(realtime_over_a_pty_most_frames_are_answered);

/// The emulator serves `spec` in a thread (as `board-emu --link SPEC` does) while the host
/// flies.
fn with_served_emulator<T>(spec: &str, cfg: &EmuConfig, host: impl FnOnce() -> T) -> (T, Summary) {
    let spec: LinkSpec = spec.parse().unwrap();
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let board = s.spawn(|| emu::serve(&spec, cfg, &stop).expect("emulator link"));
        let r = host();
        stop.store(true, Ordering::Relaxed);
        (r, board.join().expect("the emulator thread panicked"))
    })
}

/// MAVLink over UDP with the host listening (`udpin`) and the board sending to it
/// (`udpout`), the usual MAVLink arrangement (a GCS listens, the vehicle talks): lockstep,
/// every frame answered.
///
/// Failed before 06fda76 fixed it; the bug as found: neither side speaks first (and after that, the pairing race). `udpin` cannot send before a datagram arrives
/// (`protocol::link`), the emulator sends nothing before the host has spoken
/// (`firmware_proto::emu`), and the host sends its first frame at once and never again, so
/// frame 0 is dropped and lockstep stops on its timeout.
#[test]
fn mavlink_over_udp_host_udpin_board_udpout_lockstep_all_answered() {
    let port = free_udp_port();
    let p = ProtocolKind::Mavlink;
    let cfg = emu_cfg(p, Mode::RateDamping);
    let mut args = run_args(
        Some(format!("udpin:127.0.0.1:{port}")),
        p,
        ModeArg::Lockstep,
        4.0,
    );
    args.lockstep_timeout_ms = 3000;
    let (r, b) = with_served_emulator(&format!("udpout:127.0.0.1:{port}"), &cfg, || fly(&args));
    eprintln!("udpin host / udpout board: {}; {b}", r.summary);
    assert!(
        r.result.physics.stopped_by_timeout.is_none(),
        "udpin/udpout: {} (bytes received: {}; board: {b})",
        r.result.physics.stopped_by_timeout.as_deref().unwrap_or(""),
        r.n("bytes_received")
    );
    assert_eq!(r.n("frames"), 2000, "{}", r.summary);
    assert_all_answered(&r, &b, "udpin/udpout");
}

/// The other arrangement, host `udpout`, board `udpin`: the host's heartbeat and first frame
/// tell the board where to answer.
///
/// Failed before 06fda76 fixed it; the bug as found: the MAVLink pairing race (see
/// `lockstep_over_a_pty_every_frame_is_answered_and_the_flight_completes`).
#[test]
fn mavlink_over_udp_host_udpout_board_udpin_lockstep_all_answered() {
    let p = ProtocolKind::Mavlink;
    let cfg = emu_cfg(p, Mode::RateDamping);
    // Bind the board first on an ephemeral port, then point the host at it.
    let board = open("udpin:127.0.0.1:0");
    let port = board.1.local_addr().unwrap().port();
    let args = run_args(
        Some(format!("udpout:127.0.0.1:{port}")),
        p,
        ModeArg::Lockstep,
        4.0,
    );
    let (r, b) = with_emulator(board, &cfg, || fly(&args));
    eprintln!("udpout host / udpin board: {} frames; {b}", r.n("frames"));
    assert_eq!(r.n("frames"), 2000);
    assert_all_answered(&r, &b, "udpout/udpin");
    assert!(b.launch_us.is_some());
}

/// Over TCP (board listening, host connecting), lockstep.
///
/// Failed in MAVLink before 06fda76 fixed it; the bug as found: the pairing race (see
/// `lockstep_over_a_pty_every_frame_is_answered_and_the_flight_completes`).
fn over_tcp_lockstep_all_answered(p: ProtocolKind) {
    let what = proto_name(p);
    let listener = protocol::link::listen_tcp("127.0.0.1:0".parse().unwrap()).unwrap();
    let port = listener.local_addr().unwrap().port();
    let cfg = emu_cfg(p, Mode::RateDamping);
    let args = run_args(
        Some(format!("tcpout:127.0.0.1:{port}")),
        p,
        ModeArg::Lockstep,
        4.0,
    );
    let stop = AtomicBool::new(false);
    let (r, b) = std::thread::scope(|s| {
        let board = s.spawn(|| {
            let (mut tx, mut rx) = listener
                .accept(std::time::Duration::from_secs(30))
                .expect("a TCP peer");
            emu::run(tx.as_mut(), rx.as_mut(), &cfg, &stop)
        });
        let r = fly(&args);
        stop.store(true, Ordering::Relaxed);
        (r, board.join().unwrap())
    });
    eprintln!("{what} tcp: {} frames; {b}", r.n("frames"));
    assert_eq!(r.n("frames"), 2000, "{what}");
    assert_all_answered(&r, &b, what);
}
both!(over_tcp_lockstep_all_answered);
