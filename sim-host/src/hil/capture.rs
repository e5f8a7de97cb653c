//! Link capture (`sim-host run --capture FILE`): every byte the host writes to the link and
//! every byte it reads, with the time, in the text format of docs/bench-features.md:
//!
//! ```text
//! # sim-host link capture v1
//! # protocol=postcard
//! # link=serial:/dev/pts/3
//! t_ns,dir,hex
//! 1843221,h2b,1502000000...
//! 1902337,b2h,0c02ac02...
//! ```
//!
//! `t_ns` is nanoseconds of the host's monotonic clock since the capture started, `dir` is
//! `h2b` (host to board: what one write sent) or `b2h` (board to host: what one read got),
//! `hex` the bytes. Lines are in time order.
//!
//! The link halves are wrapped ([`CaptureTx`], [`CaptureRx`]): after each successful write or
//! read they copy the bytes, with a small header, into a lock-free byte ring (one per
//! direction, never blocking: a full ring counts the chunk as lost). A writer thread drains
//! both rings and writes the file, so the physics thread (which owns the link in lockstep)
//! does no I/O and allocates nothing for the capture.
use super::clock::{Clock, MonotonicClock};
use protocol::link::{LinkPair, LinkRx, LinkTx};
use std::io::{self, Write};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Bytes each direction's ring holds (about 10 s of a 500 Hz MAVLink link).
const RING_BYTES: usize = 1 << 20;
/// Record header in the ring: t_ns (u64 LE), length (u32 LE).
const HEADER: usize = 12;
/// Records younger than this stay in the writer until the other direction has caught up, so
/// the file comes out in time order.
const REORDER_WINDOW_NS: u64 = 200_000_000;

/// Direction of a captured chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dir {
    HostToBoard,
    BoardToHost,
}

impl Dir {
    pub fn tag(self) -> &'static str {
        match self {
            Dir::HostToBoard => "h2b",
            Dir::BoardToHost => "b2h",
        }
    }
}

/// Shared by both wrappers and the writer.
#[derive(Debug, Default)]
pub struct CaptureCounters {
    pub chunks: AtomicU64,
    pub bytes: AtomicU64,
    /// Chunks that did not fit in a ring (the writer fell behind).
    pub lost_chunks: AtomicU64,
}

fn push(q: &mut rtrb::Producer<u8>, c: &CaptureCounters, t_ns: u64, bytes: &[u8]) {
    let n = HEADER + bytes.len();
    match q.write_chunk_uninit(n) {
        Ok(chunk) => {
            let header = t_ns
                .to_le_bytes()
                .into_iter()
                .chain((bytes.len() as u32).to_le_bytes());
            chunk.fill_from_iter(header.chain(bytes.iter().copied()));
            c.chunks.fetch_add(1, Ordering::Relaxed);
            c.bytes.fetch_add(bytes.len() as u64, Ordering::Relaxed);
        }
        Err(_) => {
            c.lost_chunks.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The sending half, capturing what it sent.
pub struct CaptureTx {
    inner: Box<dyn LinkTx>,
    q: rtrb::Producer<u8>,
    c: Arc<CaptureCounters>,
    t0_ns: u64,
}

impl LinkTx for CaptureTx {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        let r = self.inner.send(bytes);
        if r.is_ok() {
            let t = MonotonicClock.now_ns().saturating_sub(self.t0_ns);
            push(&mut self.q, &self.c, t, bytes);
        }
        r
    }
}

/// The receiving half, capturing what it read.
pub struct CaptureRx {
    inner: Box<dyn LinkRx>,
    q: rtrb::Producer<u8>,
    c: Arc<CaptureCounters>,
    t0_ns: u64,
}

impl LinkRx for CaptureRx {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let n = self.inner.recv(buf, timeout)?;
        if n > 0 {
            let t = MonotonicClock.now_ns().saturating_sub(self.t0_ns);
            push(&mut self.q, &self.c, t, &buf[..n]);
        }
        Ok(n)
    }
    fn local_addr(&self) -> Option<SocketAddr> {
        self.inner.local_addr()
    }
}

/// A running capture: its writer thread.
pub struct Capture {
    stop: Arc<AtomicBool>,
    writer: Option<std::thread::JoinHandle<io::Result<u64>>>,
    pub counters: Arc<CaptureCounters>,
}

impl Drop for Capture {
    /// A capture dropped without [`Capture::finish`] (the run failed early) still ends its
    /// writer, which flushes what it has.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
    }
}

/// Pop whole records from a ring.
fn drain(q: &mut rtrb::Consumer<u8>, dir: Dir, out: &mut Vec<(u64, Dir, Vec<u8>)>) {
    loop {
        let avail = q.slots();
        if avail < HEADER {
            return;
        }
        let mut h = [0u8; HEADER];
        {
            let Ok(chunk) = q.read_chunk(HEADER) else {
                return;
            };
            let (a, b) = chunk.as_slices();
            h[..a.len()].copy_from_slice(a);
            h[a.len()..].copy_from_slice(b);
            // Peek only (not committed): read again below with the payload.
        }
        let t = u64::from_le_bytes(h[..8].try_into().unwrap_or([0; 8]));
        let len = u32::from_le_bytes(h[8..].try_into().unwrap_or([0; 4])) as usize;
        if avail < HEADER + len {
            return; // the producer writes a record in one chunk: cannot happen, but wait
        }
        let Ok(chunk) = q.read_chunk(HEADER + len) else {
            return;
        };
        let (a, b) = chunk.as_slices();
        let mut bytes = Vec::with_capacity(len);
        bytes.extend(a.iter().chain(b).skip(HEADER).copied());
        chunk.commit_all();
        out.push((t, dir, bytes));
    }
}

/// Write one capture line.
pub fn write_line(w: &mut impl Write, t_ns: u64, dir: Dir, bytes: &[u8]) -> io::Result<()> {
    let mut line = String::with_capacity(24 + 2 * bytes.len());
    line.push_str(&t_ns.to_string());
    line.push(',');
    line.push_str(dir.tag());
    line.push(',');
    for b in bytes {
        line.push_str(&format!("{b:02x}"));
    }
    writeln!(w, "{line}")
}

/// The file's header lines.
pub fn header(protocol: &str, link: &str) -> String {
    format!("# sim-host link capture v1\n# protocol={protocol}\n# link={link}\nt_ns,dir,hex\n")
}

/// Wrap a link's halves and start the writer of `path`. The file is created here (an error
/// names it); the writer stops with [`Capture::finish`].
pub fn start(
    path: &str,
    protocol: &str,
    link: &str,
    tx: Box<dyn LinkTx>,
    rx: Box<dyn LinkRx>,
) -> anyhow::Result<(LinkPair, Capture)> {
    let file = std::fs::File::create(path)
        .map_err(|e| anyhow::anyhow!("--capture {path}: cannot create: {e}"))?;
    let mut w = io::BufWriter::new(file);
    w.write_all(header(protocol, link).as_bytes())
        .map_err(|e| anyhow::anyhow!("--capture {path}: {e}"))?;
    let c = Arc::new(CaptureCounters::default());
    let (ptx, mut ctx) = rtrb::RingBuffer::<u8>::new(RING_BYTES);
    let (prx, mut crx) = rtrb::RingBuffer::<u8>::new(RING_BYTES);
    let t0_ns = MonotonicClock.now_ns();
    let stop = Arc::new(AtomicBool::new(false));
    let stop2 = stop.clone();
    let writer =
        std::thread::Builder::new()
            .name("capture".into())
            .spawn(move || -> io::Result<u64> {
                let mut pending: Vec<(u64, Dir, Vec<u8>)> = Vec::new();
                let mut lines = 0u64;
                loop {
                    let stopping = stop2.load(Ordering::Acquire);
                    drain(&mut ctx, Dir::HostToBoard, &mut pending);
                    drain(&mut crx, Dir::BoardToHost, &mut pending);
                    pending.sort_by_key(|r| r.0); // stable: a direction's order is kept
                    let now = MonotonicClock.now_ns().saturating_sub(t0_ns);
                    let cut = if stopping {
                        pending.len()
                    } else {
                        pending.partition_point(|r| r.0 + REORDER_WINDOW_NS < now)
                    };
                    for (t, d, b) in pending.drain(..cut) {
                        write_line(&mut w, t, d, &b)?;
                        lines += 1;
                    }
                    if stopping {
                        w.flush()?;
                        return Ok(lines);
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
            })?;
    Ok((
        (
            Box::new(CaptureTx {
                inner: tx,
                q: ptx,
                c: c.clone(),
                t0_ns,
            }),
            Box::new(CaptureRx {
                inner: rx,
                q: prx,
                c: c.clone(),
                t0_ns,
            }),
        ),
        Capture {
            stop,
            writer: Some(writer),
            counters: c,
        },
    ))
}

impl Capture {
    /// Stop the writer once the link halves are done; the lines written.
    pub fn finish(mut self) -> anyhow::Result<u64> {
        self.stop.store(true, Ordering::Release);
        self.writer
            .take()
            .ok_or_else(|| anyhow::anyhow!("the capture was already finished"))?
            .join()
            .map_err(|_| anyhow::anyhow!("the capture writer panicked"))?
            .map_err(|e| anyhow::anyhow!("writing the capture: {e}"))
    }
}

/// One line of a capture file.
#[derive(Clone, Debug, PartialEq)]
pub struct Chunk {
    pub t_ns: u64,
    pub dir: Dir,
    pub bytes: Vec<u8>,
}

/// A capture file read back.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptureFile {
    /// `# key=value` header lines (protocol, link).
    pub meta: Vec<(String, String)>,
    pub chunks: Vec<Chunk>,
}

impl CaptureFile {
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.meta
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Parse a capture; errors name the file and line.
    pub fn parse(text: &str, file: &str) -> Result<CaptureFile, String> {
        let mut meta = Vec::new();
        let mut chunks = Vec::new();
        let mut header_seen = false;
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            let line = line.trim_end_matches('\r');
            if line.trim().is_empty() {
                continue;
            }
            if let Some(c) = line.strip_prefix('#') {
                if let Some((k, v)) = c.split_once('=') {
                    meta.push((k.trim().to_string(), v.trim().to_string()));
                }
                continue;
            }
            if !header_seen {
                if line.trim() != "t_ns,dir,hex" {
                    return Err(format!(
                        "{file}: line {n}: expected the header `t_ns,dir,hex`, got `{line}`"
                    ));
                }
                header_seen = true;
                continue;
            }
            let mut f = line.split(',');
            let (Some(t), Some(d), Some(h), None) = (f.next(), f.next(), f.next(), f.next()) else {
                return Err(format!("{file}: line {n}: expected t_ns,dir,hex"));
            };
            let t_ns: u64 = t
                .trim()
                .parse()
                .map_err(|_| format!("{file}: line {n}: t_ns `{t}` is not a whole number"))?;
            let dir = match d.trim() {
                "h2b" => Dir::HostToBoard,
                "b2h" => Dir::BoardToHost,
                o => {
                    return Err(format!(
                        "{file}: line {n}: dir must be h2b or b2h, got `{o}`"
                    ))
                }
            };
            let h = h.trim();
            if h.len() % 2 != 0 {
                return Err(format!("{file}: line {n}: odd number of hex digits"));
            }
            let bytes = (0..h.len() / 2)
                .map(|k| u8::from_str_radix(&h[2 * k..2 * k + 2], 16))
                .collect::<Result<Vec<u8>, _>>()
                .map_err(|_| format!("{file}: line {n}: `{h}` is not hex"))?;
            if chunks.last().is_some_and(|c: &Chunk| c.t_ns > t_ns) {
                return Err(format!("{file}: line {n}: t_ns goes back in time"));
            }
            chunks.push(Chunk { t_ns, dir, bytes });
        }
        if !header_seen {
            return Err(format!("{file}: no `t_ns,dir,hex` header"));
        }
        Ok(CaptureFile { meta, chunks })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    struct Sink(Arc<Mutex<Vec<u8>>>);
    impl LinkTx for Sink {
        fn send(&mut self, b: &[u8]) -> io::Result<()> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(())
        }
    }
    struct Source(Vec<Vec<u8>>);
    impl LinkRx for Source {
        fn recv(&mut self, buf: &mut [u8], _: Duration) -> io::Result<usize> {
            match self.0.pop() {
                Some(v) => {
                    buf[..v.len()].copy_from_slice(&v);
                    Ok(v.len())
                }
                None => Ok(0),
            }
        }
    }

    #[test]
    fn both_directions_are_written_in_time_order_and_read_back() {
        let dir = std::env::temp_dir().join(format!("cap-{}", std::process::id()));
        let path = dir.with_extension("csv");
        let p = path.to_str().unwrap();
        let wire = Arc::new(Mutex::new(Vec::new()));
        let ((mut tx, mut rx), cap) = start(
            p,
            "postcard",
            "serial:/dev/null",
            Box::new(Sink(wire.clone())),
            Box::new(Source(vec![vec![0xAB], vec![0x01, 0x00]])),
        )
        .unwrap();
        tx.send(&[1, 2, 3]).unwrap();
        let mut buf = [0u8; 16];
        assert_eq!(rx.recv(&mut buf, Duration::ZERO).unwrap(), 2);
        tx.send(&[0xFF]).unwrap();
        assert_eq!(rx.recv(&mut buf, Duration::ZERO).unwrap(), 1);
        assert_eq!(rx.recv(&mut buf, Duration::ZERO).unwrap(), 0);
        // The wrapped link still carries the bytes.
        assert_eq!(*wire.lock().unwrap(), [1, 2, 3, 0xFF]);
        assert_eq!(cap.counters.chunks.load(Ordering::Relaxed), 4);
        assert_eq!(cap.finish().unwrap(), 4);
        let text = std::fs::read_to_string(p).unwrap();
        let _ = std::fs::remove_file(p);
        let c = CaptureFile::parse(&text, p).unwrap();
        assert_eq!(c.meta("protocol"), Some("postcard"));
        let got: Vec<(Dir, Vec<u8>)> = c.chunks.iter().map(|c| (c.dir, c.bytes.clone())).collect();
        assert_eq!(
            got,
            [
                (Dir::HostToBoard, vec![1, 2, 3]),
                (Dir::BoardToHost, vec![0x01, 0x00]),
                (Dir::HostToBoard, vec![0xFF]),
                (Dir::BoardToHost, vec![0xAB]),
            ]
        );
        assert!(c.chunks.windows(2).all(|w| w[0].t_ns <= w[1].t_ns));
    }

    #[test]
    fn malformed_captures_name_the_line() {
        let e = CaptureFile::parse("t_ns,dir,hex\n5,h2b,0g\n", "c.csv").unwrap_err();
        assert!(e.starts_with("c.csv: line 2:"), "{e}");
        let e = CaptureFile::parse("t_ns,dir,hex\n5,x2y,00\n", "c.csv").unwrap_err();
        assert!(e.contains("h2b or b2h"), "{e}");
        let e = CaptureFile::parse("t_ns,dir,hex\n5,h2b,00\n4,b2h,00\n", "c.csv").unwrap_err();
        assert!(e.contains("line 3") && e.contains("back in time"), "{e}");
        let e = CaptureFile::parse("# only\n", "c.csv").unwrap_err();
        assert!(e.contains("header"), "{e}");
    }
}
