//! Shared by the loopback tests: run arguments, the host run, the board emulator on a pty,
//! a UDP/TCP link or behind a fault-injecting proxy, temp files and RUN.csv reading.
//!
//! Every run here is the library path of `sim-host run` (`cli::run::setup` + `hil::run`)
//! against the library path of `board-emu` (`firmware_proto::emu::run`), in one process.
#![allow(dead_code)] // each test binary uses its own subset

pub mod proxy;

/// `name::postcard` and `name::mavlink`: the test body `name(p)` in each protocol.
#[macro_export]
macro_rules! both {
    ($name:ident) => {
        mod $name {
            #[test]
            fn postcard() {
                super::$name(sim_host::hil::codec::ProtocolKind::Postcard)
            }
            #[test]
            fn mavlink() {
                super::$name(sim_host::hil::codec::ProtocolKind::Mavlink)
            }
        }
    };
}

use firmware_proto::emu::{self, EmuConfig, Summary, WireProtocol};
use firmware_proto::{BoardConfig, Mode};
use protocol::link::{self, LinkPair, LinkSpec};
use serialport::SerialPort;
use sim_host::cli::run::{run_summary, setup, Args as RunArgs, ModeArg, OnTimeoutArg};
use sim_host::hil::codec::ProtocolKind;
use sim_host::hil::{self, RunResult};
use sim_host::model::sim::SiteConfig;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("hil-tests sits in the workspace")
        .to_path_buf()
}

/// A fresh folder under cargo's test tmpdir, removed on drop.
pub struct Tmp(PathBuf);

impl Tmp {
    pub fn new(tag: &str) -> Tmp {
        static N: AtomicU64 = AtomicU64::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let p = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("hil-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Tmp(p)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    pub fn s(&self, name: &str) -> String {
        self.path(name).display().to_string()
    }

    pub fn write(&self, name: &str, text: &str) -> String {
        std::fs::write(self.path(name), text).unwrap();
        self.s(name)
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// `sim-host run` arguments: elektron-1, 1 kHz physics, 500 Hz frames, seed 1, no SCHED_FIFO
/// (tests share two cores), a lockstep timeout long enough for any VM stall.
pub fn run_args(
    link: Option<String>,
    protocol: ProtocolKind,
    mode: ModeArg,
    duration_s: f64,
) -> RunArgs {
    RunArgs {
        vehicle: "elektron-1".into(),
        site: None,
        seed: 1,
        link,
        protocol,
        mode,
        rate_hz: 1000,
        frame_rate_hz: 500,
        sequence: None,
        duration_s,
        after_impact_s: 0.5,
        sensors: None,
        on_timeout: OnTimeoutArg::Stop,
        lockstep_timeout_ms: 5000,
        no_rt: true,
        out: None,
        faults: None,
        capture: None,
        quiet: true,
        json: false,
        views: Default::default(),
    }
}

/// What a host run returns, with its `--json` summary.
pub struct HostRun {
    pub result: RunResult,
    pub site: SiteConfig,
    pub summary: serde_json::Value,
}

impl HostRun {
    /// The time of a flight event (`flight.events`) of the summary.
    pub fn event(&self, name: &str) -> Option<f64> {
        self.summary["flight"]["events"]
            .as_array()?
            .iter()
            .find(|e| e["name"] == name)
            .and_then(|e| e["t_s"].as_f64())
    }

    pub fn n(&self, key: &str) -> u64 {
        self.summary[key]
            .as_u64()
            .unwrap_or_else(|| panic!("summary has no integer `{key}`: {}", self.summary))
    }
}

/// Fly `args` as `sim-host run` does (setup, run, summary); the run's own errors panic.
pub fn fly(args: &RunArgs) -> HostRun {
    let (s, site) = setup(args).expect("run setup");
    let result = hil::run(s).expect("hil::run");
    let summary = run_summary(&result, &site, args);
    HostRun {
        result,
        site,
        summary,
    }
}

/// The emulator's configuration: `mode` for the board, default everything else.
pub fn emu_cfg(protocol: ProtocolKind, mode: Mode) -> EmuConfig {
    EmuConfig {
        board: BoardConfig {
            mode,
            ..Default::default()
        },
        protocol: wire(protocol),
        ..Default::default()
    }
}

pub fn wire(p: ProtocolKind) -> WireProtocol {
    match p {
        ProtocolKind::Postcard => WireProtocol::Postcard,
        ProtocolKind::Mavlink => WireProtocol::Mavlink,
    }
}

pub fn proto_name(p: ProtocolKind) -> &'static str {
    match p {
        ProtocolKind::Postcard => "postcard",
        ProtocolKind::Mavlink => "mavlink",
    }
}

/// The emulator runs on `board_link` in a thread while `host` runs here; it is stopped when
/// the host returns. Returns the host's value and the emulator's summary.
pub fn with_emulator<T>(
    board_link: LinkPair,
    cfg: &EmuConfig,
    host: impl FnOnce() -> T,
) -> (T, Summary) {
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let board = s.spawn(|| {
            let (mut tx, mut rx) = board_link;
            emu::run(tx.as_mut(), rx.as_mut(), cfg, &stop)
        });
        let r = host();
        stop.store(true, Ordering::Relaxed);
        (r, board.join().expect("the emulator thread panicked"))
    })
}

/// A pseudo-terminal pair: (master, slave path). Keep the slave alive while its path is used.
pub fn pty() -> (serialport::TTYPort, serialport::TTYPort, String) {
    let (master, slave) = serialport::TTYPort::pair().expect("pseudo-terminal pair");
    let path = slave.name().expect("pty path");
    (master, slave, path)
}

/// Lockstep or realtime over a pty with the emulator on the master (as `sim-host demo`).
pub fn fly_on_pty(mut args: RunArgs, emu: &EmuConfig) -> (HostRun, Summary) {
    let (master, slave, path) = pty();
    args.link = Some(format!("serial:{path}"));
    let (r, board) =
        sim_host::cli::demo::with_emulator_on_pty(master, emu, || Ok(fly(&args))).expect("pty");
    drop(slave);
    (
        r.expect("host run"),
        board.expect("the emulator thread panicked"),
    )
}

/// An unused local port (bind port 0, read it, let it go).
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

pub fn free_tcp_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

pub fn open(spec: &str) -> LinkPair {
    let spec: LinkSpec = spec.parse().unwrap();
    link::open(&spec).unwrap_or_else(|e| panic!("{spec}: {e}"))
}

/// A CSV file read into columns by name (RUN.csv or a flight log).
pub struct Csv {
    pub cols: HashMap<String, usize>,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    pub fn read(p: &str) -> Csv {
        let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{p}: {e}"));
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .expect("a header")
            .split(',')
            .map(str::to_string)
            .collect();
        let cols = header
            .iter()
            .enumerate()
            .map(|(i, c)| (c.clone(), i))
            .collect();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), header.len(), "{p}: row {i} has {} fields", r.len());
        }
        Csv { cols, header, rows }
    }

    pub fn col(&self, name: &str) -> usize {
        *self
            .cols
            .get(name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }

    pub fn s(&self, row: usize, name: &str) -> &str {
        &self.rows[row][self.col(name)]
    }

    /// A number; an empty field (a sensor without a fresh sample, no command yet) is None.
    pub fn opt(&self, row: usize, name: &str) -> Option<f64> {
        let v = self.s(row, name);
        (!v.is_empty()).then(|| {
            v.parse()
                .unwrap_or_else(|_| panic!("{name} row {row}: `{v}`"))
        })
    }

    pub fn f(&self, row: usize, name: &str) -> f64 {
        self.opt(row, name)
            .unwrap_or_else(|| panic!("{name} row {row} is empty"))
    }

    pub fn column(&self, name: &str) -> Vec<f64> {
        (0..self.rows.len()).map(|i| self.f(i, name)).collect()
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }
}

/// Waits for `flag` up to `timeout`.
pub fn wait_for(flag: impl Fn() -> bool, timeout: Duration) -> bool {
    let end = std::time::Instant::now() + timeout;
    while std::time::Instant::now() < end {
        if flag() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    flag()
}
