//! The link's two I/O threads: the sender (encodes what the physics thread queued and writes
//! it) and the receiver (reads, decodes, pairs each command with its frame for the latency,
//! and queues it for the physics thread). They use the blocking link halves shared with the
//! board emulator (`protocol::link`); encoding and decoding happen here, never on the physics
//! thread.
use super::session::{Arrived, LinkCounters, Outgoing};
use super::stats::Histogram;
use protocol::{FinCommand, Heartbeat, Hello};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// What the receiver decoded.
#[derive(Clone, Copy, Debug)]
pub enum Decoded {
    Command(FinCommand),
    /// A MAVLink actuator message: the command without its seq, and the time it echoes.
    CommandEcho {
        cmd: FinCommand,
        time_usec: u64,
    },
    Hello(Hello),
    Heartbeat(Heartbeat),
    /// The board's answer to an actuator test (an error: a MAVLink COMMAND_ACK of
    /// MAV_CMD_ACTUATOR_TEST that is not one of the mapped answers, e.g. FAILED).
    TestAck(Result<protocol::ActuatorTestAck, protocol::mavlink::ActuatorTestError>),
    Other,
}

/// Encoding side of a protocol (runs on the sender thread, may allocate).
pub trait Encoder: Send {
    fn hello(&mut self, hello: &Hello, out: &mut Vec<u8>);
    fn heartbeat(&mut self, uptime_ms: u32, out: &mut Vec<u8>);
    fn encode(&mut self, item: &Outgoing, out: &mut Vec<u8>);
}

/// Decoding side (runs on the receiver thread).
pub trait Decoder: Send {
    fn decode(&mut self, bytes: &[u8], on: &mut dyn FnMut(Decoded));
    /// (crc errors, other decode errors) so far.
    fn errors(&self) -> (u64, u64);
}

const SLOTS: usize = 4096;

/// Which frame went out when: written by the sender, read by the receiver (atomics only).
pub struct SentFrames {
    seq: Box<[AtomicU32]>,
    time_us: Box<[AtomicU64]>,
    sent_ns: Box<[AtomicU64]>,
    latest: AtomicU64,
}

impl Default for SentFrames {
    fn default() -> Self {
        SentFrames {
            seq: (0..SLOTS).map(|_| AtomicU32::new(u32::MAX)).collect(),
            time_us: (0..SLOTS).map(|_| AtomicU64::new(u64::MAX)).collect(),
            sent_ns: (0..SLOTS).map(|_| AtomicU64::new(0)).collect(),
            latest: AtomicU64::new(u64::MAX),
        }
    }
}

impl SentFrames {
    pub fn record(&self, seq: u32, time_us: u64, sent_ns: u64) {
        let i = seq as usize % SLOTS;
        self.sent_ns[i].store(sent_ns, Ordering::Relaxed);
        self.time_us[i].store(time_us, Ordering::Relaxed);
        self.seq[i].store(seq, Ordering::Release);
        self.latest.store(seq as u64, Ordering::Release);
    }

    /// When frame `seq` was sent, if it is still remembered.
    pub fn sent_ns(&self, seq: u32) -> Option<u64> {
        let i = seq as usize % SLOTS;
        (self.seq[i].load(Ordering::Acquire) == seq)
            .then(|| self.sent_ns[i].load(Ordering::Relaxed))
    }

    /// The seq of the frame sent with `time_us` (MAVLink echoes the time, not a seq).
    pub fn seq_of_time(&self, time_us: u64) -> Option<u32> {
        let latest = self.latest.load(Ordering::Acquire);
        if latest == u64::MAX {
            return None;
        }
        for back in 0..SLOTS as u64 {
            let s = latest.checked_sub(back)? as u32;
            let i = s as usize % SLOTS;
            if self.seq[i].load(Ordering::Acquire) == s
                && self.time_us[i].load(Ordering::Relaxed) == time_us
            {
                return Some(s);
            }
        }
        None
    }
}

fn now_ns() -> u64 {
    use super::clock::Clock;
    super::clock::MonotonicClock.now_ns()
}

/// The sending side of a link: encodes and writes frames, the Hello (until answered, never
/// once the flight started) and a heartbeat at 1 Hz. The sender thread drives it in realtime;
/// in lockstep the physics thread owns it and writes each frame itself.
pub struct Sender {
    tx: Box<dyn protocol::link::LinkTx>,
    enc: Box<dyn Encoder>,
    buf: Vec<u8>,
    sent: Arc<SentFrames>,
    counters: Arc<LinkCounters>,
    hello: Option<Hello>,
    start_ns: u64,
    next_heartbeat_ns: u64,
    next_hello_ns: u64,
}

impl Sender {
    pub fn new(
        tx: Box<dyn protocol::link::LinkTx>,
        enc: Box<dyn Encoder>,
        sent: Arc<SentFrames>,
        counters: Arc<LinkCounters>,
        hello: Option<Hello>,
    ) -> Self {
        let start_ns = now_ns();
        Sender {
            tx,
            enc,
            buf: Vec::with_capacity(512),
            sent,
            counters,
            hello,
            start_ns,
            next_heartbeat_ns: start_ns,
            next_hello_ns: start_ns,
        }
    }

    fn write_buf(&mut self) -> bool {
        if self.buf.is_empty() {
            return true;
        }
        match self.tx.send(&self.buf) {
            Ok(()) => {
                self.counters
                    .bytes_sent
                    .fetch_add(self.buf.len() as u64, Ordering::Relaxed);
                true
            }
            Err(_) => {
                self.counters.send_errors.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// The handshake: resend the Hello every 250 ms until the board answers, but never once
    /// the flight has started (an accepted Hello starts a new run on the board).
    pub fn poll_hello(&mut self, now: u64) {
        let Some(h) = self.hello else { return };
        if now >= self.next_hello_ns
            && self.counters.board_hello_version.load(Ordering::Acquire) == 0
            && !self.counters.flight_started.load(Ordering::Acquire)
        {
            self.buf.clear();
            self.enc.hello(&h, &mut self.buf);
            self.write_buf();
            self.next_hello_ns = now + 250_000_000;
        }
    }

    /// Encode `items` and write them in one go (one syscall, one wake-up of the other side).
    /// A frame is recorded as sent before it goes out: its answer can be back, and looked up
    /// by its echoed time, before `send` returns.
    pub fn send_items(&mut self, items: &[Outgoing]) {
        self.buf.clear();
        let mut frames = 0;
        for item in items {
            let at = self.buf.len();
            self.enc.encode(item, &mut self.buf);
            if let Outgoing::Frame(f) | Outgoing::Corrupt(f) = item {
                self.sent.record(f.seq, f.time_us, now_ns());
                frames += 1;
            }
            if let Outgoing::Corrupt(f) = item {
                // The scripted `corrupt_bytes` fault: one bit of this frame flipped.
                super::faults::flip_bit(&mut self.buf[at..], u64::from(f.seq));
            }
        }
        if self.write_buf() {
            self.counters
                .frames_sent
                .fetch_add(frames, Ordering::Relaxed);
        } else if frames > 1 {
            // One send error per frame that did not go out (write_buf counted the first).
            self.counters
                .send_errors
                .fetch_add(frames - 1, Ordering::Relaxed);
        }
    }

    /// The 1 Hz heartbeat, if due at `now`.
    pub fn poll_heartbeat(&mut self, now: u64) {
        if now >= self.next_heartbeat_ns {
            self.buf.clear();
            self.enc
                .heartbeat(((now - self.start_ns) / 1_000_000) as u32, &mut self.buf);
            self.write_buf();
            self.next_heartbeat_ns += 1_000_000_000;
            if self.next_heartbeat_ns <= now {
                self.next_heartbeat_ns = now + 1_000_000_000; // after a stall: no burst
            }
        }
    }

    /// Whether the Hello is still being offered (the sender thread polls faster then).
    fn offering_hello(&self) -> bool {
        self.hello.is_some() && !self.counters.flight_started.load(Ordering::Relaxed)
    }
}

/// The sender thread's loop: drain the queue, encode, write; heartbeat at 1 Hz.
pub fn sender_loop(mut s: Sender, mut queue: rtrb::Consumer<Outgoing>) {
    // What the physics thread queued since the last wake-up goes out in one write (a frame
    // and its ground truth, or a backlog after a stall), at most BATCH items at a time.
    const BATCH: usize = 16;
    let mut batch: Vec<Outgoing> = Vec::with_capacity(BATCH);
    loop {
        s.poll_hello(now_ns());
        let mut did = false;
        loop {
            batch.clear();
            while batch.len() < BATCH {
                match queue.pop() {
                    Ok(item) => batch.push(item),
                    Err(_) => break,
                }
            }
            if batch.is_empty() {
                break;
            }
            did = true;
            s.send_items(&batch);
        }
        s.poll_heartbeat(now_ns());
        if s.counters.stop.load(Ordering::Relaxed) && queue.is_empty() {
            break;
        }
        if !did {
            std::thread::park_timeout(Duration::from_millis(if s.offering_hello() {
                10
            } else {
                50
            }));
        }
    }
}

/// What the receiver saw, returned when it stops.
#[derive(Debug, Default)]
pub struct ReceiverReport {
    pub latency: Histogram,
    pub board_hello: Option<Hello>,
    pub board_heartbeats: u64,
    pub last_heartbeat: Option<Heartbeat>,
    pub duplicates: u64,
    /// The answers to actuator tests, in arrival order (`sim-host preflight`): at most
    /// [`MAX_TEST_ACKS`], in room reserved up front, since in lockstep the physics thread
    /// runs the receiver and must not allocate (an unasked answer from a board mid-flight
    /// lands here too).
    pub test_acks: Vec<Result<protocol::ActuatorTestAck, protocol::mavlink::ActuatorTestError>>,
    /// Answers beyond [`MAX_TEST_ACKS`], counted and dropped.
    pub test_acks_dropped: u64,
}

/// Room for actuator-test answers (a preflight asks about 30 questions).
pub const MAX_TEST_ACKS: usize = 256;

/// The receiving side of a link: reads, decodes, pairs each command with its frame (seq,
/// or the echoed time for MAVLink) for the latency, and hands it on. The receiver thread
/// drives it in realtime; in lockstep the physics thread reads the answers itself.
pub struct Receiver {
    rx: Box<dyn protocol::link::LinkRx>,
    dec: Box<dyn Decoder>,
    buf: Vec<u8>,
    sent: Arc<SentFrames>,
    counters: Arc<LinkCounters>,
    last_seq: Option<u32>,
    /// Byte chunks read while a to-host corruption was on.
    chunks: u64,
    pub report: ReceiverReport,
}

impl Receiver {
    pub fn new(
        rx: Box<dyn protocol::link::LinkRx>,
        dec: Box<dyn Decoder>,
        sent: Arc<SentFrames>,
        counters: Arc<LinkCounters>,
    ) -> Self {
        Receiver {
            rx,
            dec,
            buf: vec![0u8; 4096],
            sent,
            counters,
            last_seq: None,
            chunks: 0,
            report: ReceiverReport {
                test_acks: Vec::with_capacity(MAX_TEST_ACKS),
                ..ReceiverReport::default()
            },
        }
    }

    /// Wait up to `timeout` for bytes and decode them; `on_cmd` gets every new command in
    /// stream order. Returns how many commands it got. A receive error is counted and
    /// waited out for 5 ms (the link may come back; the caller's timeouts decide).
    pub fn poll(&mut self, timeout: Duration, on_cmd: &mut dyn FnMut(Arrived)) -> usize {
        let n = match self.rx.recv(&mut self.buf, timeout) {
            Ok(n) => n,
            Err(_) => {
                self.counters.recv_errors.fetch_add(1, Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(5));
                return 0;
            }
        };
        if n == 0 {
            return 0;
        }
        let now = now_ns();
        self.counters
            .bytes_received
            .fetch_add(n as u64, Ordering::Relaxed);
        let every = self.counters.rx_corrupt_every.load(Ordering::Relaxed);
        if every > 0 {
            // The scripted `corrupt_bytes` fault toward the host.
            self.chunks += 1;
            if self.chunks.is_multiple_of(every) {
                super::faults::flip_bit(&mut self.buf[..n], self.chunks);
                self.counters.rx_corrupted.fetch_add(1, Ordering::Relaxed);
            }
        }
        let mut got = 0;
        let (sent, counters, report, last_seq) = (
            &self.sent,
            &self.counters,
            &mut self.report,
            &mut self.last_seq,
        );
        self.dec.decode(&self.buf[..n], &mut |d| {
            let cmd = match d {
                Decoded::Command(c) => Some(c),
                Decoded::CommandEcho { mut cmd, time_usec } => {
                    sent.seq_of_time(time_usec).map(|s| {
                        cmd.seq = s;
                        cmd
                    })
                }
                Decoded::Hello(h) => {
                    report.board_hello = Some(h);
                    counters
                        .board_hello_version
                        .store(h.protocol_version as u64 + 1, Ordering::Release);
                    None
                }
                Decoded::Heartbeat(h) => {
                    report.board_heartbeats += 1;
                    report.last_heartbeat = Some(h);
                    None
                }
                Decoded::TestAck(a) => {
                    if report.test_acks.len() < MAX_TEST_ACKS {
                        report.test_acks.push(a);
                    } else {
                        report.test_acks_dropped += 1;
                    }
                    None
                }
                Decoded::Other => None,
            };
            if let Some(c) = cmd {
                // The board's failsafe command repeats the seq of the last frame it answered:
                // it is news (fins neutral), not a duplicate.
                if *last_seq == Some(c.seq) && c.flags & protocol::status::FAILSAFE == 0 {
                    report.duplicates += 1;
                    return;
                }
                *last_seq = Some(c.seq);
                if let Some(t) = sent.sent_ns(c.seq) {
                    let ns = now.saturating_sub(t);
                    report.latency.record_ns(ns);
                    counters.latency_sum_ns.fetch_add(ns, Ordering::Relaxed);
                    counters.latency_count.fetch_add(1, Ordering::Relaxed);
                    counters.latency_max_ns.fetch_max(ns, Ordering::Relaxed);
                }
                counters.commands_received.fetch_add(1, Ordering::Relaxed);
                got += 1;
                on_cmd(Arrived {
                    cmd: c,
                    arrival_ns: now,
                });
            }
        });
        let (crc, other) = self.dec.errors();
        self.counters.crc_errors.store(crc, Ordering::Relaxed);
        self.counters.decode_errors.store(other, Ordering::Relaxed);
        got
    }
}

/// The receiver thread's loop: read with a short timeout, decode, pair, queue, wake.
pub fn receiver_loop(
    mut r: Receiver,
    mut queue: rtrb::Producer<Arrived>,
    physics: Arc<std::sync::OnceLock<std::thread::Thread>>,
) -> ReceiverReport {
    let counters = r.counters.clone();
    while !counters.stop.load(Ordering::Relaxed) {
        let got = r.poll(Duration::from_millis(5), &mut |a| {
            if queue.push(a).is_err() {
                counters.stale_commands.fetch_add(1, Ordering::Relaxed);
            }
        });
        if got > 0 {
            if let Some(t) = physics.get() {
                t.unpark();
            }
        }
    }
    r.report
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    type Writes = Arc<Mutex<Vec<Vec<u8>>>>;

    /// Records each write; fails them all when `fail`.
    struct Wire {
        writes: Writes,
        fail: bool,
    }

    impl protocol::link::LinkTx for Wire {
        fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
            if self.fail {
                return Err(std::io::Error::new(std::io::ErrorKind::BrokenPipe, "gone"));
            }
            self.writes.lock().unwrap().push(bytes.to_vec());
            Ok(())
        }
    }

    fn frames(n: u32) -> Vec<Outgoing> {
        (0..n)
            .map(|seq| {
                Outgoing::Frame(protocol::SensorFrame {
                    seq,
                    time_us: 2000 * seq as u64,
                    ..Default::default()
                })
            })
            .collect()
    }

    fn sender(fail: bool) -> (Sender, Writes, Arc<LinkCounters>) {
        let writes = Arc::new(Mutex::new(Vec::new()));
        let counters = Arc::new(LinkCounters::default());
        let (enc, _) = super::super::codec::split(super::super::codec::ProtocolKind::Postcard, 0.3);
        let tx = Wire {
            writes: writes.clone(),
            fail,
        };
        let s = Sender::new(
            Box::new(tx),
            enc,
            Arc::new(SentFrames::default()),
            counters.clone(),
            None,
        );
        (s, writes, counters)
    }

    #[test]
    fn a_batch_goes_out_in_one_write_and_every_frame_is_recorded() {
        let (mut s, writes, c) = sender(false);
        s.send_items(&frames(3));
        let w = writes.lock().unwrap();
        assert_eq!(w.len(), 1);
        // three COBS frames, each ending in its 0 delimiter
        assert_eq!(w[0].iter().filter(|&&b| b == 0).count(), 3);
        assert_eq!(c.frames_sent.load(Ordering::Relaxed), 3);
        assert_eq!(c.bytes_sent.load(Ordering::Relaxed), w[0].len() as u64);
        assert_eq!(s.sent.seq_of_time(4000), Some(2));
        assert!(s.sent.sent_ns(1).is_some());
    }

    #[test]
    fn a_failed_batch_counts_one_send_error_per_frame() {
        let (mut s, _, c) = sender(true);
        s.send_items(&frames(3));
        s.send_items(&frames(1));
        assert_eq!(c.frames_sent.load(Ordering::Relaxed), 0);
        assert_eq!(c.send_errors.load(Ordering::Relaxed), 4);
    }
}
