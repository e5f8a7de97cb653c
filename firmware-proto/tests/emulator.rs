//! The emulator on real links: a pseudo-terminal pair (the test holds the master, the
//! emulator opens the slave by path through `protocol::link`), UDP, and the binary itself.
use firmware_proto::emu::{self, EmuConfig, End, Summary, WireProtocol};
use firmware_proto::launch::G_MPS2;
use firmware_proto::{parse_sequence, BoardConfig, Gains, Mode, SequenceTable};
use protocol::link::{self, LinkSpec};
use protocol::mavlink::{
    encode_mavlink, sensor_frame_to_hil_sensor, MavMessage, MavlinkParser, HOST_COMPONENT_ID,
    HOST_SYSTEM_ID, STATUS_SHIFT_IN_FLAGS,
};
use protocol::{
    encode, fresh, status, Decoder, FinCommand, Heartbeat, Hello, Message, SensorFrame,
    MAX_FRAME_LEN, PROTOCOL_VERSION,
};
use serialport::{SerialPort, TTYPort};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const ANSWER_TIMEOUT: Duration = Duration::from_secs(3);

const SEQ_CSV: &str = "t_s,fin_a_deg,fin_b_deg,fin_c_deg,fin_d_deg,tvc_pitch_deg,tvc_yaw_deg
0.03,5,0,-5,0,0,0
0.06,0,3,0,-3,0,0
";

fn sequence() -> SequenceTable {
    let mut t = SequenceTable::new();
    parse_sequence(SEQ_CSV, &mut t).unwrap();
    t
}

/// What SEQ_CSV commands `since_us` after the launch, deg.
fn seq_deg(since_us: u64) -> [f32; 4] {
    match since_us {
        0..=29_999 => [0.0; 4],
        30_000..=59_999 => [5.0, 0.0, -5.0, 0.0],
        _ => [0.0, 3.0, 0.0, -3.0],
    }
}

fn host_hello() -> Hello {
    Hello {
        protocol_version: PROTOCOL_VERSION,
        role: 0,
        frame_rate_hz: 1000,
        accel_range_mps2: 160.0,
        gyro_range_radps: 35.0,
        max_fin_rad: 0.5,
    }
}

fn frame(seq: u32, time_us: u64, ax: f32, gyro: [f32; 3]) -> SensorFrame {
    SensorFrame {
        seq,
        time_us,
        fresh: fresh::ALL,
        accel_mps2: [ax, 0.0, 0.0],
        gyro_radps: gyro,
        mag_ut: [20.0, 0.0, 44.0],
        pressure_pa: 98_000.0,
        temperature_c: 15.0,
    }
}

fn framed(m: &Message) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = encode(m, &mut out).unwrap();
    out[..n].to_vec()
}

/// The host's side of a postcard link over any byte pipe.
struct Host<T> {
    io: T,
    decoder: Decoder,
    inbox: VecDeque<Message>,
}

trait Pipe {
    fn put(&mut self, bytes: &[u8]);
    /// Bytes that arrive within `timeout` (empty if none).
    fn get(&mut self, buf: &mut [u8], timeout: Duration) -> usize;
}

impl<P: Pipe + ?Sized> Pipe for &mut P {
    fn put(&mut self, bytes: &[u8]) {
        (**self).put(bytes)
    }
    fn get(&mut self, buf: &mut [u8], timeout: Duration) -> usize {
        (**self).get(buf, timeout)
    }
}

impl Pipe for TTYPort {
    fn put(&mut self, bytes: &[u8]) {
        self.write_all(bytes).unwrap();
    }
    fn get(&mut self, buf: &mut [u8], timeout: Duration) -> usize {
        self.set_timeout(timeout.max(Duration::from_millis(1)))
            .unwrap();
        match self.read(buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
            Err(e) => panic!("pty read: {e}"),
        }
    }
}

struct Udp(UdpSocket, std::net::SocketAddr);

impl Pipe for Udp {
    fn put(&mut self, bytes: &[u8]) {
        self.0.send_to(bytes, self.1).unwrap();
    }
    fn get(&mut self, buf: &mut [u8], timeout: Duration) -> usize {
        self.0
            .set_read_timeout(Some(timeout.max(Duration::from_millis(1))))
            .unwrap();
        match self.0.recv(buf) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                0
            }
            Err(e) => panic!("udp recv: {e}"),
        }
    }
}

impl<T: Pipe> Host<T> {
    fn new(io: T) -> Self {
        Host {
            io,
            decoder: Decoder::new(),
            inbox: VecDeque::new(),
        }
    }

    fn send(&mut self, m: &Message) {
        self.io.put(&framed(m));
    }

    /// The next message from the board within `timeout`.
    fn next(&mut self, timeout: Duration) -> Option<Message> {
        let deadline = Instant::now() + timeout;
        let mut buf = vec![0u8; 65_536];
        loop {
            if let Some(m) = self.inbox.pop_front() {
                return Some(m);
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            let n = self.io.get(&mut buf, deadline - now);
            let inbox = &mut self.inbox;
            self.decoder.push_slice(&buf[..n], |r| {
                inbox.push_back(r.expect("the board sends only valid frames"))
            });
        }
    }

    /// Waits for a message `pick` accepts, dropping others (heartbeats, stale answers).
    fn wait_for<R>(
        &mut self,
        timeout: Duration,
        mut pick: impl FnMut(&Message) -> Option<R>,
    ) -> Option<R> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let m = self.next(left)?;
            if let Some(r) = pick(&m) {
                return Some(r);
            }
        }
    }

    fn hello(&mut self, h: Hello) -> Hello {
        self.send(&Message::Hello(h));
        self.wait_for(ANSWER_TIMEOUT, |m| match m {
            Message::Hello(h) => Some(*h),
            _ => None,
        })
        .expect("a Hello answer")
    }

    /// Sends a frame and returns the FinCommand answering it.
    fn exchange(&mut self, f: SensorFrame) -> FinCommand {
        self.send(&Message::SensorFrame(f));
        self.wait_for(ANSWER_TIMEOUT, |m| match m {
            Message::FinCommand(c) if c.seq == f.seq => Some(*c),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no answer to seq {}", f.seq))
    }

    fn heartbeat(&mut self, timeout: Duration) -> Option<Heartbeat> {
        self.wait_for(timeout, |m| match m {
            Message::Heartbeat(h) => Some(*h),
            _ => None,
        })
    }
}

/// Runs the emulator on the slave of a fresh pty pair while `host` drives the master.
/// The master stays open until the emulator has stopped (closing it is a hang-up).
fn on_pty<R>(cfg: EmuConfig, host: impl FnOnce(&mut TTYPort) -> R) -> (R, Summary) {
    let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
    let path = slave.name().expect("the slave's path");
    let spec: LinkSpec = format!("serial:{path}").parse().unwrap();
    let (mut tx, mut rx) = link::open(&spec).expect("the emulator opens the pty slave");
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let emu = s.spawn(|| emu::run(tx.as_mut(), rx.as_mut(), &cfg, &stop));
        let r = host(&mut master);
        stop.store(true, Ordering::Relaxed);
        let summary = emu.join().expect("the emulator thread does not panic");
        drop(master);
        drop(slave);
        (r, summary)
    })
}

fn close_deg(got_rad: [f32; 4], want_deg: [f32; 4]) -> bool {
    got_rad
        .iter()
        .zip(want_deg)
        .all(|(g, w)| (g - w.to_radians()).abs() < 1e-6)
}

#[test]
fn postcard_over_a_pty_hello_seq_echo_launch_sequence_failsafe_and_garbage() {
    let cfg = EmuConfig {
        board: BoardConfig {
            mode: Mode::Sequence,
            sequence: sequence(),
            ..Default::default()
        },
        protocol: WireProtocol::Postcard,
        latency: Duration::from_micros(200),
        ..Default::default()
    };
    let ignition_us = 100_000;
    let ((), summary) = on_pty(cfg, |master| {
        let mut host = Host::new(master);
        let h = host.hello(host_hello());
        assert_eq!(
            (h.protocol_version, h.role, h.frame_rate_hz),
            (PROTOCOL_VERSION, 1, 1000)
        );
        assert!((h.max_fin_rad - 15f32.to_radians()).abs() < 1e-7);

        // On the pad, then 5 g from 100 ms: the answers echo the seq; LAUNCHED from t_L + hold.
        let mut seq = 0u32;
        let mut first_launched = None;
        for k in 0..200u64 {
            let t = k * 1000;
            let ax = if t >= ignition_us {
                5.0 * G_MPS2
            } else {
                G_MPS2
            };
            let c = host.exchange(frame(seq, t, ax, [0.0; 3]));
            assert_eq!(c.seq, seq);
            assert_eq!(c.flags & status::FAILSAFE, 0);
            if c.flags & status::LAUNCHED == 0 {
                assert_eq!(c.fin_rad, [0.0; 4], "t = {t}");
            } else {
                first_launched.get_or_insert(t);
                assert!(
                    close_deg(c.fin_rad, seq_deg(t - ignition_us)),
                    "t = {t}: {c:?}"
                );
            }
            seq += 1;
        }
        assert_eq!(first_launched, Some(ignition_us + 20_000));

        // Silence: one failsafe command (fins zero, last seq), flagged, within the timeout.
        let silent_at = Instant::now();
        let fs = host
            .wait_for(Duration::from_secs(2), |m| match m {
                Message::FinCommand(c) => Some(*c),
                _ => None,
            })
            .expect("a failsafe command");
        let waited = silent_at.elapsed();
        assert!(waited >= Duration::from_millis(95), "{waited:?}");
        assert_eq!(fs.flags, status::LAUNCHED | status::FAILSAFE);
        assert_eq!(fs.fin_rad, [0.0; 4]);
        assert_eq!(fs.seq, seq - 1);
        let hb = host.heartbeat(Duration::from_secs(2)).expect("a heartbeat");
        assert_ne!(hb.flags & status::FAILSAFE, 0);

        // Frames resume: the failsafe is left and the sequence goes on (frame time).
        let c = host.exchange(frame(seq, 200_000, 5.0 * G_MPS2, [0.0; 3]));
        assert_eq!(c.flags, status::LAUNCHED);
        assert!(close_deg(c.fin_rad, seq_deg(100_000)));
        seq += 1;

        // Garbage (no delimiter, a bad CRC, an oversize run) costs nothing after it.
        let mut bad = framed(&Message::SensorFrame(frame(seq, 201_000, 0.0, [0.0; 3])));
        bad[5] ^= 0x55;
        host.io.put(&[0x13, 0x37, 0xff, 0x00]);
        host.io.put(&bad);
        host.io.put(&[0x42; 300]);
        host.io.put(&[0x00]);
        let c = host.exchange(frame(seq, 202_000, 5.0 * G_MPS2, [0.0; 3]));
        assert_eq!(c.seq, seq);
        assert_eq!(c.flags, status::LAUNCHED);
        // Silent again: the second failsafe, then its heartbeat with the counters.
        let fs = host
            .wait_for(Duration::from_secs(2), |m| match m {
                Message::FinCommand(c) => Some(*c),
                _ => None,
            })
            .expect("a second failsafe command");
        assert_eq!(
            (fs.seq, fs.flags),
            (seq, status::LAUNCHED | status::FAILSAFE)
        );
        let hb = host
            .heartbeat(Duration::from_millis(2500))
            .expect("a heartbeat");
        assert_eq!(hb.mode, 1);
        assert_eq!(hb.flags, status::LAUNCHED | status::FAILSAFE);
        assert_eq!(hb.frames_received, 202);
        assert!(hb.frames_rejected >= 3, "{hb:?}");
    });
    assert!(matches!(summary.end, End::Stopped), "{summary}");
    assert_eq!(summary.frames, 202);
    assert_eq!(summary.commands, 204); // 202 answers + 2 failsafe commands
    assert_eq!(summary.failsafes, 2);
    assert_eq!(summary.hellos, 1);
    assert_eq!(summary.launch_us, Some(ignition_us));
    assert!(summary.rejected >= 3);
    let line = summary.to_string();
    assert!(
        line.starts_with("board-emu: 202 frames, 204 commands"),
        "{line}"
    );
}

#[test]
fn a_refused_hello_is_answered_with_ours_and_a_new_hello_restarts_the_run() {
    let cfg = EmuConfig {
        board: BoardConfig {
            mode: Mode::RateDamping,
            ..Default::default()
        },
        ..Default::default()
    };
    let ((), summary) = on_pty(cfg, |master| {
        let mut host = Host::new(master);
        let mut h = host_hello();
        h.protocol_version = PROTOCOL_VERSION + 1;
        assert_eq!(host.hello(h).protocol_version, PROTOCOL_VERSION);
        assert_eq!(host.hello(host_hello()).role, 1);
        // Launch and damp a roll rate: all four fins positive, closed loop.
        let mut last = FinCommand::default();
        for k in 0..30u32 {
            last = host.exchange(frame(k, u64::from(k) * 1000, 40.0, [1.0, 0.0, 0.0]));
        }
        assert_eq!(last.flags, status::LAUNCHED | status::CLOSED_LOOP);
        assert!(last.fin_rad.iter().all(|&f| f > 0.0), "{last:?}");
        // The host restarts: a Hello re-arms the launch detector.
        host.hello(host_hello());
        let c = host.exchange(frame(0, 0, G_MPS2, [1.0, 0.0, 0.0]));
        assert_eq!((c.flags, c.fin_rad), (0, [0.0; 4]));
    });
    assert_eq!((summary.hellos, summary.hellos_refused), (3, 1));
    assert_eq!(summary.launch_us, None);
}

#[test]
fn mavlink_over_a_pty_echoes_time_and_heartbeats() {
    let cfg = EmuConfig {
        board: BoardConfig {
            mode: Mode::RateDamping,
            gains: Gains {
                k_p: 0.1,
                k_q: 0.2,
                k_r: 0.2,
            },
            ..Default::default()
        },
        protocol: WireProtocol::Mavlink,
        ..Default::default()
    };
    let max = 15f32.to_radians();
    let ((), summary) = on_pty(cfg, |master| {
        let mut parser = MavlinkParser::new();
        let mut inbox: VecDeque<MavMessage> = VecDeque::new();
        let mut buf = vec![0u8; 4096];
        let mut next = |master: &mut TTYPort, inbox: &mut VecDeque<MavMessage>, t: Duration| {
            let deadline = Instant::now() + t;
            loop {
                if let Some(m) = inbox.pop_front() {
                    return Some(m);
                }
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return None;
                }
                let n = master.get(&mut buf, left);
                parser.push_slice(&buf[..n], |r| {
                    inbox.push_back(r.expect("the board sends valid MAVLink").1)
                });
            }
        };
        let mut out = Vec::new();
        let mut heartbeats = 0;
        // Garbage first: skipped.
        master.put(&[
            0xfd, 0x09, 0x00, 0x00, 0x00, 0x01, 0x01, 0x00, 0x00, 0x00, 1, 2, 3,
        ]);
        for k in 0..40u64 {
            let t = 5_000 + k * 2_000;
            let f = frame(k as u32, t, 30.0, [0.0, 0.5, 0.0]);
            out.clear();
            let hs = MavMessage::HIL_SENSOR(sensor_frame_to_hil_sensor(&f));
            encode_mavlink(&hs, k as u8, HOST_SYSTEM_ID, HOST_COMPONENT_ID, &mut out);
            master.put(&out);
            let a = loop {
                match next(master, &mut inbox, ANSWER_TIMEOUT).expect("an answer") {
                    MavMessage::HIL_ACTUATOR_CONTROLS(a) => break a,
                    MavMessage::HEARTBEAT(_) => heartbeats += 1,
                    other => panic!("unexpected {other:?}"),
                }
            };
            assert_eq!(a.time_usec, t);
            assert!(a.controls[4..].iter().all(|&c| c == 0.0));
            let st = (a.flags.bits() >> STATUS_SHIFT_IN_FLAGS) as u8;
            if st & status::LAUNCHED != 0 {
                // Pitching up at q = 0.5: delta_A - delta_C = -0.1 rad.
                assert_eq!(st, status::LAUNCHED | status::CLOSED_LOOP);
                assert!(
                    (a.controls[0] + 0.05 / max).abs() < 1e-5,
                    "{:?}",
                    a.controls
                );
                assert!((a.controls[2] - 0.05 / max).abs() < 1e-5);
                assert_eq!((a.controls[1], a.controls[3]), (0.0, 0.0));
            } else {
                assert!(a.controls[..4].iter().all(|&c| c == 0.0));
            }
        }
        // A HEARTBEAT within about a second of the first message.
        while heartbeats == 0 {
            match next(master, &mut inbox, Duration::from_millis(2500)) {
                Some(MavMessage::HEARTBEAT(h)) => {
                    assert_eq!(h.mavtype, protocol::mavlink::MavType::MAV_TYPE_ROCKET);
                    heartbeats += 1;
                }
                Some(_) => {}
                None => panic!("no HEARTBEAT"),
            }
        }
    });
    assert_eq!(summary.frames, 40);
    // Launch at the first HIL_SENSOR above 2 g (t = 5 ms).
    assert_eq!(summary.launch_us, Some(5_000));
    assert!(summary.rejected >= 1, "{summary}");
}

#[test]
fn a_vanished_serial_device_ends_the_run_with_an_error() {
    let (master, slave) = TTYPort::pair().unwrap();
    let spec: LinkSpec = format!("serial:{}", slave.name().unwrap()).parse().unwrap();
    let (mut tx, mut rx) = link::open(&spec).unwrap();
    let cfg = EmuConfig {
        max_duration: Some(Duration::from_secs(20)),
        ..Default::default()
    };
    let never = AtomicBool::new(false);
    let (summary, waited) = std::thread::scope(|s| {
        let emu = s.spawn(|| emu::run(tx.as_mut(), rx.as_mut(), &cfg, &never));
        let mut host = Host::new(master);
        host.hello(host_hello());
        host.exchange(frame(0, 0, G_MPS2, [0.0; 3]));
        let t = Instant::now();
        drop(host); // closes the pty master: the board's device hangs up
        let summary = emu.join().unwrap();
        (summary, t.elapsed())
    });
    drop(slave);
    assert!(matches!(summary.end, End::Link(_)), "{summary}");
    assert!(waited < Duration::from_secs(5), "{waited:?}");
    assert_eq!(summary.frames, 1);
}

#[test]
fn over_udp_a_host_that_disappears_and_comes_back_is_served_again() {
    let spec: LinkSpec = "udpin:127.0.0.1:0".parse().unwrap();
    let (mut tx, mut rx) = link::open(&spec).unwrap();
    let board_addr = rx.local_addr().unwrap();
    let cfg = EmuConfig {
        board: BoardConfig {
            mode: Mode::Sequence,
            sequence: sequence(),
            ..Default::default()
        },
        ..Default::default()
    };
    let stop = AtomicBool::new(false);
    let summary = std::thread::scope(|s| {
        let emu = s.spawn(|| emu::run(tx.as_mut(), rx.as_mut(), &cfg, &stop));
        for run in 0..2 {
            // A new host process each time: a new socket (a new source port).
            let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
            let mut host = Host::new(Udp(sock, board_addr));
            assert_eq!(host.hello(host_hello()).role, 1, "run {run}");
            let mut launched_at = None;
            for k in 0..100u32 {
                let t = u64::from(k) * 1000;
                let ax = if t >= 10_000 { 4.0 * G_MPS2 } else { G_MPS2 };
                let c = host.exchange(frame(k, t, ax, [0.0; 3]));
                if c.flags & status::LAUNCHED != 0 {
                    launched_at.get_or_insert(t);
                    assert!(
                        close_deg(c.fin_rad, seq_deg(t - 10_000)),
                        "run {run}, t = {t}"
                    );
                }
            }
            assert_eq!(launched_at, Some(30_000), "run {run}");
            // The host goes away for longer than the failsafe timeout.
            drop(host);
            std::thread::sleep(Duration::from_millis(250));
        }
        stop.store(true, Ordering::Relaxed);
        emu.join().unwrap()
    });
    assert_eq!(summary.frames, 200);
    assert_eq!(summary.hellos, 2);
    assert!(summary.failsafes >= 1, "{summary}");
}

#[test]
fn over_tcpin_one_host_connection_after_another_is_served() {
    let server = emu::TcpServer::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let addr = server.local_addr().unwrap();
    let cfg = EmuConfig::default();
    let stop = AtomicBool::new(false);
    let summary = std::thread::scope(|s| {
        let emu = s.spawn(|| emu::serve_tcp(&server, &cfg, &stop));
        for run in 0..2u32 {
            let stream = std::net::TcpStream::connect(addr).unwrap();
            let mut host = Host::new(Tcp(stream));
            assert_eq!(host.hello(host_hello()).role, 1, "run {run}");
            for k in 0..10 {
                assert_eq!(
                    host.exchange(frame(k, u64::from(k) * 1000, G_MPS2, [0.0; 3]))
                        .seq,
                    k
                );
            }
        }
        stop.store(true, Ordering::Relaxed);
        emu.join().unwrap().unwrap()
    });
    assert!(matches!(summary.end, End::Stopped), "{summary}");
    assert_eq!((summary.frames, summary.hellos), (20, 2));
}

struct Tcp(std::net::TcpStream);

impl Pipe for Tcp {
    fn put(&mut self, bytes: &[u8]) {
        self.0.write_all(bytes).unwrap();
    }
    fn get(&mut self, buf: &mut [u8], timeout: Duration) -> usize {
        self.0
            .set_read_timeout(Some(timeout.max(Duration::from_millis(1))))
            .unwrap();
        match self.0.read(buf) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                0
            }
            Err(e) => panic!("tcp read: {e}"),
        }
    }
}

fn board_emu() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_board-emu"))
}

#[test]
fn the_binary_serves_a_pty_and_prints_its_summary() {
    let (master, slave) = TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    let child = board_emu()
        .args([
            "--link",
            &format!("serial:{path}"),
            "--protocol",
            "postcard",
        ])
        .args([
            "--mode",
            "damping",
            "--gains",
            "0.1,0.1,0.1",
            "--latency-us",
            "500",
        ])
        .args(["--max-seconds", "2"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut host = Host::new(master);
    // The emulator may not have opened the device yet: repeat the Hello until answered.
    let mut answered = None;
    for _ in 0..40 {
        host.send(&Message::Hello(host_hello()));
        answered = host.wait_for(Duration::from_millis(100), |m| match m {
            Message::Hello(h) => Some(*h),
            _ => None,
        });
        if answered.is_some() {
            break;
        }
    }
    assert_eq!(answered.expect("the binary answers").role, 1);
    for k in 0..3u32 {
        let sent = Instant::now();
        let c = host.exchange(frame(k, u64::from(k) * 1000, G_MPS2, [0.0; 3]));
        assert_eq!(c.seq, k);
        assert!(sent.elapsed() >= Duration::from_micros(500));
    }
    let out = child.wait_with_output().unwrap();
    drop(slave);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Three answers, then the silence until the time limit engages the failsafe once.
    assert!(
        stdout.contains(" 3 frames, 4 commands, 0 errors"),
        "{stdout}"
    );
    assert!(stdout.contains("1 failsafes"), "{stdout}");
    assert!(stdout.contains("time limit reached"), "{stdout}");
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
}

#[test]
fn the_binary_refuses_a_bad_sequence_file_with_its_line() {
    let dir = std::env::temp_dir().join(format!("board-emu-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.csv");
    std::fs::write(&file, format!("{SEQ_CSV}0.05,1,2,3,4,5,6\n")).unwrap();
    let out = board_emu()
        .args([
            "--link",
            "udpin:127.0.0.1:0",
            "--protocol",
            "postcard",
            "--sequence",
        ])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 4: t_s must increase"), "{err}");
    let out = board_emu()
        .args([
            "--link",
            "udpin:127.0.0.1:0",
            "--protocol",
            "mavlink",
            "--mode",
            "sequence",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = board_emu()
        .args([
            "--link",
            "udpin:127.0.0.1:0",
            "--protocol",
            "postcard",
            "--gains",
            "1,2",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = board_emu()
        .args(["--link", "bogus:1", "--protocol", "postcard"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_binary_refuses_a_trim_beyond_the_limit_and_bad_fault_flags_with_exit_2() {
    let run = |extra: &[&str]| {
        board_emu()
            .args(["--link", "udpin:127.0.0.1:0", "--protocol", "postcard"])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&["--trim-deg", "0,0,-4.5,0"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--trim-deg: trim of fin C is -4.500 deg: the maximum is 3.0 deg either way"),
        "{err}"
    );
    let out = run(&["--trim-deg", "1,2,3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("four angles"));
    let out = run(&["--reverse-fin", "E"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--reverse-fin: fin must be A, B, C or D")
    );
    let out = run(&["--short-fin", "B:0"]);
    assert_eq!(out.status.code(), Some(2));
    // Within the limit it runs (and stops after --max-seconds).
    let out = run(&[
        "--trim-deg",
        "-3,0.5,0,3",
        "--reverse-fin",
        "b",
        "--short-fin",
        "C:0.5",
        "--max-seconds",
        "0.2",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
