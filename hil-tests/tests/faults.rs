//! Link faults between the host and the board, injected by a byte proxy on two pty pairs
//! (`common::proxy`): garbage, flipped bits, truncated and oversize frames, dropped,
//! duplicated and reordered frames, a board that falls silent, frames that stop reaching the
//! board (its failsafe), and a serial device that disappears.
//!
//! Whatever happens: no panic, the physics loop keeps its rate to the end, the run log has a
//! row for every frame, and the counters say what happened — exactly: the proxy decodes what
//! it wrote with the same decoder as the receiving side, so the board's `rejected`, the
//! host's `crc_errors` / `decode_errors` and the frames each side could decode are known.
//!
//! Lockstep runs use `--on-timeout continue` with a 150 ms timeout (some five times the
//! worst frame-to-answer latency seen with two of these runs sharing the two cores) and a
//! board whose failsafe waits 1 s (these runs are not about it), so every lost frame is
//! exactly one lockstep timeout.
#[macro_use]
mod common;

use common::proxy::{pass, Ctx, Fault, Kind, Plan, Proxy, ProxyReport};
use common::*;
use firmware_proto::emu::{End, Summary};
use firmware_proto::Mode;
use protocol::status;
use sim_host::cli::run::{Args as RunArgs, ModeArg, OnTimeoutArg};
use sim_host::hil::codec::ProtocolKind;
use std::time::Duration;

/// Sensor frames the faults hit in the lockstep runs (seq; at 500 Hz, t = (seq + 1) * 2 ms).
const AT: [u64; 5] = [150, 350, 550, 750, 950];

fn at(ctx: &Ctx) -> bool {
    ctx.kind == Kind::Sensor && AT.contains(&ctx.index)
}

/// Deterministic noise (an LCG), `n` bytes.
fn noise(n: usize, seed: u64) -> Vec<u8> {
    let mut x = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (x >> 56) as u8
        })
        .collect()
}

/// Noise that holds no frame delimiter (postcard 0x00) and no frame start (MAVLink 0xFD).
fn plain_noise(n: usize, seed: u64) -> Vec<u8> {
    noise(n, seed)
        .into_iter()
        .map(|b| match b {
            0x00 => 0x01,
            0xFD => 0xFE,
            b => b,
        })
        .collect()
}

/// A MAVLink HEARTBEAT with a broken checksum: garbage that looks like a frame.
fn bogus_mavlink_frame() -> Vec<u8> {
    let mut v = Vec::new();
    protocol::mavlink::encode_mavlink(
        &protocol::mavlink::MavMessage::HEARTBEAT(protocol::mavlink::host_heartbeat()),
        7,
        42,
        1,
        &mut v,
    );
    let n = v.len();
    v[n - 1] ^= 0x5A;
    v
}

struct FaultRun {
    protocol: ProtocolKind,
    r: HostRun,
    b: Summary,
    px: ProxyReport,
    csv: Csv,
    what: String,
}

/// Flies through the proxy: the host on one pty, the emulator on the other.
fn fly_through(
    p: ProtocolKind,
    mode: ModeArg,
    duration_s: f64,
    board_mode: Mode,
    h2b: Plan,
    b2h: Plan,
    what: &str,
) -> FaultRun {
    // Realtime runs take turns: two at once on a 2-core machine make each other's answers
    // late, and these tests count exact answers.
    static REALTIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn =
        (mode == ModeArg::Realtime).then(|| REALTIME.lock().unwrap_or_else(|e| e.into_inner()));
    let tmp = Tmp::new("faults");
    let proxy = Proxy::start(p, h2b, b2h);
    let mut args: RunArgs = run_args(
        Some(format!("serial:{}", proxy.host_path)),
        p,
        mode,
        duration_s,
    );
    args.out = Some(tmp.s("run.csv"));
    let mut cfg = emu_cfg(p, board_mode);
    if mode == ModeArg::Lockstep {
        args.on_timeout = OnTimeoutArg::Continue;
        args.lockstep_timeout_ms = 150;
        cfg.board.failsafe_timeout_us = 1_000_000;
    }
    if p == ProtocolKind::Mavlink {
        // A board's processing time: keeps the MAVLink pairing race (loopback.rs,
        // lockstep_over_a_pty_every_frame_is_answered...: an answer back before the host
        // recorded its frame is lost) rare; what it still loses is counted apart.
        cfg.latency = Duration::from_millis(1);
    }
    let board = open(&format!("serial:{}", proxy.board_path));
    let (r, b) = with_emulator(board, &cfg, || {
        let r = fly(&args);
        // Let what is in flight reach the board before it stops (well within the board's
        // 100 ms failsafe timeout, which would otherwise count the end of the run).
        std::thread::sleep(Duration::from_millis(40));
        r
    });
    let px = proxy.finish();
    let csv = Csv::read(&tmp.s("run.csv"));
    let what = format!("{what} ({} {:?})", proto_name(p), mode);
    eprintln!(
        "{what}: latency {} host frames {} sent {} answered {} applied {} timeouts {} stale {} crc {} decode {} \
         send_err {} recv_err {} dups {}; board {b}; proxy h2b {:?}; b2h {:?}",
        r.summary["latency_us"],
        r.n("frames"),
        r.n("frames_sent"),
        r.n("commands_received"),
        r.n("commands_applied"),
        r.n("lockstep_timeouts"),
        r.n("stale_commands"),
        r.n("crc_errors"),
        r.n("decode_errors"),
        r.n("send_errors"),
        r.n("recv_errors"),
        r.result.receiver.as_ref().map(|x| x.duplicates).unwrap_or(0),
        px.h2b,
        px.b2h
    );
    FaultRun {
        protocol: p,
        r,
        b,
        px,
        csv,
        what,
    }
}

impl FaultRun {
    /// No panic (we got here), the loop flew the whole duration at its rate, every frame has
    /// its log row, and both sides counted exactly the errors the proxy's shadow decoders did.
    fn assert_survived(&self, duration_s: f64) {
        let (r, w) = (&self.r, &self.what);
        let frames = (duration_s * 500.0).round() as u64;
        assert_eq!(r.n("frames"), frames, "{w}");
        assert_eq!(r.result.physics.steps, frames * 2, "{w}");
        assert!(r.result.physics.stopped_by_timeout.is_none(), "{w}");
        assert!(r.result.log_error.is_none(), "{w}");
        assert_eq!(r.result.log_rows, frames, "{w}");
        assert_eq!(r.n("log_overflow"), 0, "{w}");
        assert_eq!(self.csv.len() as u64, frames, "{w}");
        for (i, s) in self.csv.column("frame_seq").iter().enumerate() {
            assert_eq!(*s as usize, i, "{w}: row {i}");
        }
        // The board decoded exactly the sensor frames that survived and counted every error.
        assert_eq!(u64::from(self.b.frames), self.px.h2b.sensor_out, "{w}");
        assert_eq!(
            u64::from(self.b.rejected),
            self.px.h2b.crc_errors + self.px.h2b.other_errors,
            "{w}"
        );
        // The host counted every corrupt answer.
        assert_eq!(r.n("crc_errors"), self.px.b2h.crc_errors, "{w}");
        assert_eq!(r.n("decode_errors"), self.px.b2h.other_errors, "{w}");
    }

    /// Valid answers that reached the host but were not taken: neither counted nor filtered
    /// as duplicates. MAVLink loses some to the pairing race (an answer back before the host
    /// recorded its frame, see loopback.rs); postcard none.
    fn unmatched(&self) -> u64 {
        let dups = self.r.result.receiver.as_ref().map_or(0, |x| x.duplicates);
        self.px.b2h.command_out - self.r.n("commands_received") - dups
    }

    /// Lockstep: each frame lost on the way (either way) is one timeout; all others are
    /// answered; the board never fails safe. (An answer lost to the MAVLink pairing race is
    /// a timeout too: counted apart, so that these tests count the injected faults.)
    fn assert_lockstep_counts(&self, lost: u64) {
        let (r, w) = (&self.r, &self.what);
        let unmatched = self.unmatched();
        if self.protocol == ProtocolKind::Postcard {
            assert_eq!(unmatched, 0, "{w}");
        } else if unmatched > 0 {
            eprintln!("{w}: {unmatched} answers lost to the MAVLink pairing race");
        }
        assert_eq!(r.n("lockstep_timeouts"), lost + unmatched, "{w}");
        assert_eq!(
            r.n("commands_received") + lost + unmatched,
            r.n("frames"),
            "{w}: every frame not lost is answered"
        );
        assert_eq!(self.b.failsafes, 0, "{w}");
    }

    fn flags(&self, row: usize) -> Option<u8> {
        self.csv.opt(row, "board_flags").map(|f| f as u8)
    }
}

/// Sensor frames the board could not decode (lockstep: lost, so one timeout each).
fn lost_h2b(f: &FaultRun) -> u64 {
    f.r.n("frames") - f.px.h2b.sensor_out
}

fn lockstep_garbage_between_frames_costs_no_frame(p: ProtocolKind) {
    // Postcard: noise ending in a delimiter is its own chunk(s); MAVLink: noise without a
    // frame start is skipped, and a frame-like candidate with a bad checksum is rejected
    // at once (the frame behind it still decodes).
    let garbage = move |i: u64| match p {
        ProtocolKind::Postcard => {
            let mut g = noise(40, i);
            g.push(0);
            g
        }
        ProtocolKind::Mavlink => {
            let mut g = plain_noise(40, i);
            g.extend(bogus_mavlink_frame());
            g
        }
    };
    let plan: Plan = Box::new(move |c| {
        if at(c) {
            Fault::Before(garbage(c.index))
        } else {
            Fault::Pass
        }
    });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        plan,
        pass(),
        "garbage",
    );
    f.assert_survived(2.0);
    assert_eq!(lost_h2b(&f), 0, "{}", f.what);
    f.assert_lockstep_counts(0);
    assert!(f.b.rejected >= 5, "{}: {}", f.what, f.b);
}
both!(lockstep_garbage_between_frames_costs_no_frame);

#[test]
fn lockstep_garbage_glued_to_a_frame_costs_that_frame() {
    // Postcard only: noise without a delimiter merges with the frame after it (one error,
    // that frame lost, protocol/README.md section 5). Then an oversize burst: 300 bytes
    // without a 0x00, reported once, dropped up to the next delimiter, with the frame.
    let p = ProtocolKind::Postcard;
    let plan: Plan = Box::new(|c| {
        if at(c) {
            let n = if c.index < 500 { 20 } else { 300 };
            Fault::Before(plain_noise(n, c.index))
        } else {
            Fault::Pass
        }
    });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        plan,
        pass(),
        "glued garbage and oversize",
    );
    f.assert_survived(2.0);
    assert_eq!(lost_h2b(&f), 5, "{}", f.what);
    assert_eq!(f.b.rejected, 5);
    f.assert_lockstep_counts(5);
}

#[test]
fn lockstep_oversize_mavlink_noise_is_skipped() {
    // MAVLink has no delimiter: 300 bytes of noise without a frame start are skipped.
    let p = ProtocolKind::Mavlink;
    let plan: Plan = Box::new(|c| {
        if at(c) {
            Fault::Before(plain_noise(300, c.index))
        } else {
            Fault::Pass
        }
    });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        plan,
        pass(),
        "oversize noise",
    );
    f.assert_survived(2.0);
    assert_eq!(lost_h2b(&f), 0);
    assert_eq!(f.b.rejected, 0);
    f.assert_lockstep_counts(0);
}

fn lockstep_flipped_bits_are_caught_by_the_crc_and_cost_one_frame_each(p: ProtocolKind) {
    // A bit in the payload (byte 20) of the frame.
    let plan: Plan = Box::new(|c| {
        if at(c) {
            Fault::Flip(vec![20 * 8 + (c.index % 8) as usize])
        } else {
            Fault::Pass
        }
    });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        plan,
        pass(),
        "bit flips",
    );
    f.assert_survived(2.0);
    assert_eq!(lost_h2b(&f), 5, "{}", f.what);
    assert_eq!(f.px.h2b.crc_errors, 5, "{}", f.what);
    f.assert_lockstep_counts(5);
}
both!(lockstep_flipped_bits_are_caught_by_the_crc_and_cost_one_frame_each);

fn lockstep_corrupt_answers_are_counted_by_the_host(p: ProtocolKind) {
    let plan: Plan = Box::new(|c| {
        if c.kind == Kind::Command && AT.contains(&c.index) {
            Fault::Flip(vec![12 * 8 + 1])
        } else {
            Fault::Pass
        }
    });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        pass(),
        plan,
        "corrupt answers",
    );
    f.assert_survived(2.0);
    assert_eq!(lost_h2b(&f), 0);
    assert_eq!(f.r.n("crc_errors"), 5, "{}", f.what);
    f.assert_lockstep_counts(5);
}
both!(lockstep_corrupt_answers_are_counted_by_the_host);

fn lockstep_truncated_frames_are_rejected(p: ProtocolKind) {
    let plan: Plan = Box::new(|c| {
        if at(c) {
            Fault::Truncate(30)
        } else {
            Fault::Pass
        }
    });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        plan,
        pass(),
        "truncated",
    );
    f.assert_survived(2.0);
    let lost = lost_h2b(&f);
    // Postcard: the stub has no delimiter and takes the next frame with it (the next
    // sensor frame, or a heartbeat if one came first); MAVLink: the parser retries at the
    // next frame start, so only the stub is lost.
    match p {
        ProtocolKind::Postcard => assert!((5..=10).contains(&lost), "{}: {lost}", f.what),
        ProtocolKind::Mavlink => assert_eq!(lost, 5, "{}", f.what),
    }
    f.assert_lockstep_counts(lost);
}
both!(lockstep_truncated_frames_are_rejected);

fn lockstep_dropped_frames_time_out_once_each(p: ProtocolKind) {
    let plan: Plan = Box::new(|c| if at(c) { Fault::Drop } else { Fault::Pass });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        plan,
        pass(),
        "dropped",
    );
    f.assert_survived(2.0);
    assert_eq!(lost_h2b(&f), 5);
    assert_eq!(f.b.rejected, 0);
    f.assert_lockstep_counts(5);
}
both!(lockstep_dropped_frames_time_out_once_each);

fn lockstep_duplicated_frames_are_answered_twice_and_counted_once(p: ProtocolKind) {
    let plan: Plan = Box::new(|c| if at(c) { Fault::Duplicate } else { Fault::Pass });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        plan,
        pass(),
        "duplicated",
    );
    f.assert_survived(2.0);
    assert_eq!(u64::from(f.b.frames), 1005, "{}", f.what);
    f.assert_lockstep_counts(0);
    let dups = f.r.result.receiver.as_ref().unwrap().duplicates;
    assert_eq!(dups, 5, "{}", f.what);
    // The launch survives a repeated frame.
    assert_eq!(f.b.launch_us, Some(2_000), "{}", f.what);
}
both!(lockstep_duplicated_frames_are_answered_twice_and_counted_once);

/// LAUNCHED must stay set in every answer once the launch is detected.
fn assert_launch_kept(f: &FaultRun) {
    let first = (0..f.csv.len())
        .find(|&i| f.flags(i).unwrap_or(0) & status::LAUNCHED != 0)
        .unwrap_or_else(|| panic!("{}: no launch", f.what));
    let forgot: Vec<u64> = (first..f.csv.len())
        .filter(|&i| f.flags(i).unwrap_or(0) & status::LAUNCHED == 0)
        .map(|i| f.csv.f(i, "frame_seq") as u64)
        .collect();
    assert!(
        forgot.is_empty(),
        "{}: the board forgot the launch in the answers of {} frames after seq {:?}; board {}",
        f.what,
        forgot.len(),
        forgot.first(),
        f.b
    );
    assert_eq!(f.b.launch_us, Some(2_000), "{}: {}", f.what, f.b);
}

/// A frame overtaken by the next one (UDP may reorder; here a frame held back on the line).
///
/// Failed before 06fda76 fixed it; the bug as found: `Board::on_sensor_frame` takes any frame earlier than the previous one for a
/// host restart and starts a new run, so one late frame mid-flight makes the board forget the
/// launch (after burnout the axial force never exceeds 2 g again: rate damping and the tilt
/// sequence stay off for the rest of the flight).
fn lockstep_a_reordered_frame_is_answered_and_the_board_keeps_the_launch(p: ProtocolKind) {
    let plan: Plan = Box::new(|c| if at(c) { Fault::Hold } else { Fault::Pass });
    let f = fly_through(
        p,
        ModeArg::Lockstep,
        2.0,
        Mode::RateDamping,
        plan,
        pass(),
        "reordered",
    );
    f.assert_survived(2.0);
    // The held frame reaches the board behind the next one: late, so one timeout each,
    // but answered (stale at the host).
    assert_eq!(u64::from(f.b.frames), 1000, "{}", f.what);
    assert_eq!(f.r.n("lockstep_timeouts"), 5 + f.unmatched(), "{}", f.what);
    assert_launch_kept(&f);
}
both!(lockstep_a_reordered_frame_is_answered_and_the_board_keeps_the_launch);

fn realtime_mixed_faults_are_counted_and_the_log_is_complete(p: ProtocolKind) {
    let d = 3.0;
    // Host to board, every 100th frame from 50 on, one fault of each kind in turn.
    let h2b: Plan = Box::new(move |c| {
        if c.kind != Kind::Sensor || c.index < 50 || c.index % 100 != 50 {
            return Fault::Pass;
        }
        match (c.index / 100) % 6 {
            0 => Fault::Before(match p {
                ProtocolKind::Postcard => {
                    let mut g = noise(40, c.index);
                    g.push(0);
                    g
                }
                ProtocolKind::Mavlink => bogus_mavlink_frame(),
            }),
            1 => Fault::Flip(vec![20 * 8 + 3]),
            2 => Fault::Truncate(30),
            3 => Fault::Before(plain_noise(300, c.index)),
            4 => Fault::Drop,
            _ => Fault::Duplicate,
        }
    });
    // Board to host: every 200th answer corrupt, one garbage burst.
    let b2h: Plan = Box::new(move |c| match (c.kind, c.index) {
        (Kind::Command, i) if i % 200 == 100 => Fault::Flip(vec![12 * 8 + 5]),
        (Kind::Command, 333) => Fault::Before(match p {
            ProtocolKind::Postcard => {
                let mut g = noise(25, 333);
                g.push(0);
                g
            }
            ProtocolKind::Mavlink => bogus_mavlink_frame(),
        }),
        _ => Fault::Pass,
    });
    let f = fly_through(
        p,
        ModeArg::Realtime,
        d,
        Mode::RateDamping,
        h2b,
        b2h,
        "mixed",
    );
    f.assert_survived(d);
    assert!(f.px.h2b.faults >= 14 && f.px.b2h.faults >= 8, "{}", f.what);
    assert!(f.b.rejected >= 5, "{}: {}", f.what, f.b);
    // Seven flipped answers, each caught: as a CRC error, or as a decode error when the
    // flipped bit made a 0x00 that split the frame (which depends on the answer's bytes).
    assert!(
        f.r.n("crc_errors") + f.r.n("decode_errors") >= 7,
        "{}",
        f.what
    );
    // Loosely: most frames answered, and never more than what reached the host.
    let answered = f.r.n("commands_received");
    assert!(answered >= 1300, "{}: {answered}", f.what);
    assert!(answered <= f.px.b2h.command_out, "{}", f.what);
}
both!(realtime_mixed_faults_are_counted_and_the_log_is_complete);

/// The board stops answering for 300 ms (its answers are lost; it still hears the frames),
/// then answers again. The host keeps its rate and logs every frame; the missing answers are
/// counted; the board, which never lost its frames, does not fail safe.
fn realtime_a_board_silent_for_300_ms_is_counted_and_the_host_keeps_its_rate(p: ProtocolKind) {
    let d = 2.0;
    let silent = |c: &Ctx| (400..550).contains(&c.sensors_seen);
    let b2h: Plan = Box::new(move |c| if silent(c) { Fault::Drop } else { Fault::Pass });
    let f = fly_through(
        p,
        ModeArg::Realtime,
        d,
        Mode::RateDamping,
        pass(),
        b2h,
        "silent",
    );
    f.assert_survived(d);
    assert_eq!(f.b.failsafes, 0, "{}", f.what);
    let missing = f.r.n("dropped");
    assert!(
        (140..=200).contains(&missing),
        "{}: {missing} answers missing",
        f.what
    );
    assert!(f.r.result.physics.wall_time_s < d + 10.0);
    // The command in force is held through the silence: the rows there show an old
    // answer, the rows after it fresh ones again.
    let lag = |i: usize| f.csv.f(i, "frame_seq") - f.csv.opt(i, "cmd_seq").unwrap_or(-1.0);
    let worst_in = (420..540).map(lag).fold(0.0, f64::max);
    let worst_after = (700..990).map(lag).fold(0.0, f64::max);
    assert!(worst_in > 100.0, "{}: {worst_in}", f.what);
    assert!(worst_after < 50.0, "{}: {worst_after}", f.what);
    assert_launch_kept(&f);
}
both!(realtime_a_board_silent_for_300_ms_is_counted_and_the_host_keeps_its_rate);

/// The frames stop reaching the board for 300 ms. board.rs: after the failsafe timeout
/// (100 ms) it sends one command with the fins at zero and the FAILSAFE flag (and a
/// heartbeat), and leaves the failsafe with the next frame, whose answer is the normal
/// controller output again.
///
/// Failed before 06fda76 fixed it; the bug as found: the host's receiver drops the failsafe command as a duplicate (it carries
/// the seq of the last frame answered, `link_io::receiver_loop`), so the host keeps flying
/// the board's last deflections while the board holds its fins neutral, and RUN.csv never
/// shows FAILSAFE.
fn realtime_frames_lost_for_300_ms_put_the_board_in_failsafe_and_out_again(p: ProtocolKind) {
    let d = 2.0;
    let lost = |c: &Ctx| (400..550).contains(&c.sensors_seen);
    let h2b: Plan = Box::new(move |c| if lost(c) { Fault::Drop } else { Fault::Pass });
    let f = fly_through(
        p,
        ModeArg::Realtime,
        d,
        Mode::RateDamping,
        h2b,
        pass(),
        "failsafe",
    );
    f.assert_survived(d);
    assert_eq!(f.b.failsafes, 1, "{}: {}", f.what, f.b);
    let fs_rows: Vec<usize> = (0..f.csv.len())
        .filter(|&i| f.flags(i).unwrap_or(0) & status::FAILSAFE != 0)
        .collect();
    assert!(
        !fs_rows.is_empty(),
        "{}: no RUN.csv row shows the board's FAILSAFE flag",
        f.what
    );
    // Only during the gap (frames 399..549 are lost; the failsafe command arrives after
    // 100 ms of it and holds until the first answer after it).
    assert!(
        fs_rows.iter().all(|&i| (440..=560).contains(&i)),
        "{}: FAILSAFE rows {:?}..{:?}",
        f.what,
        fs_rows.first(),
        fs_rows.last()
    );
    for &i in &fs_rows {
        for c in [
            "cmd_fin_a_deg",
            "cmd_fin_b_deg",
            "cmd_fin_c_deg",
            "cmd_fin_d_deg",
        ] {
            assert_eq!(f.csv.f(i, c), 0.0, "{}: row {i}", f.what);
        }
    }
    // Back to closed loop once frames resume, launch kept.
    let last = f.csv.len() - 1;
    assert_eq!(
        f.flags(last),
        Some(status::LAUNCHED | status::CLOSED_LOOP),
        "{}",
        f.what
    );
    assert_launch_kept(&f);
}
both!(realtime_frames_lost_for_300_ms_put_the_board_in_failsafe_and_out_again);

/// The serial device disappears mid-run (both pty masters closed at frame 400): the host
/// keeps its rate to the end, counts the failed sends and receives, and logs every frame;
/// the emulator ends with a link error.
#[test]
fn realtime_a_serial_device_that_disappears_is_survived() {
    let p = ProtocolKind::Postcard;
    let d = 2.0;
    let h2b: Plan = Box::new(|c| {
        if c.kind == Kind::Sensor && c.index >= 400 {
            Fault::Disconnect
        } else {
            Fault::Pass
        }
    });
    let f = fly_through(
        p,
        ModeArg::Realtime,
        d,
        Mode::RateDamping,
        h2b,
        pass(),
        "unplugged",
    );
    let (r, w) = (&f.r, &f.what);
    assert!(f.px.disconnected, "{w}");
    assert_eq!(r.n("frames"), 1000, "{w}");
    assert_eq!(r.result.log_rows, 1000, "{w}");
    assert_eq!(f.csv.len(), 1000, "{w}");
    assert!(r.result.physics.stopped_by_timeout.is_none(), "{w}");
    let (sent, send_err) = (r.n("frames_sent"), r.n("send_errors"));
    assert!(
        sent <= 410,
        "{w}: {sent} frames sent after the device vanished"
    );
    assert!(send_err >= 1000 - sent, "{w}: {send_err} send errors");
    assert!(r.n("recv_errors") > 0, "{w}");
    assert!(r.n("commands_received") <= 401, "{w}");
    assert!(
        matches!(f.b.end, End::Link(_)),
        "{w}: the emulator ended with {}",
        f.b.end
    );
    // The run finished (generous: 2 s of flight).
    assert!(r.result.physics.wall_time_s < d + 10.0, "{w}");
}
