//! The board emulator's link loop (feature `std`): the same [`Board`] core as the firmware,
//! driven by a link from `protocol::link` and the host's monotonic clock.
//!
//! # Clocks
//!
//! - The controller and the launch detector run on the frames' `time_us` (the simulation's
//!   clock): in lockstep the host waits for each answer, so the board's outputs depend only on
//!   the frames, never on the pace of the run.
//! - The emulator's own clock (`Instant` since [`run`] started, the board's "uptime") drives
//!   only the failsafe timer, the heartbeat period and the processing latency.
//!
//! # What it sends
//!
//! Nothing until the host has spoken. Then, in postcard mode: a `Hello` for each `Hello`
//! (ours, also when the host's version is refused), a `FinCommand` for each `SensorFrame`
//! (`latency` after the bytes that completed it arrived), a `Heartbeat` every
//! `heartbeat_period` (1 s) from the first message heard, and one failsafe `FinCommand`
//! (fins zero, FAILSAFE flag, `seq` of the last frame) plus an immediate `Heartbeat` when the
//! frames stop for longer than the failsafe timeout. In MAVLink mode the same with
//! HIL_SENSOR -> HIL_ACTUATOR_CONTROLS (`time_usec` echoed, `controls[0..4]` = fins A-D over
//! the deflection limit, our status byte in `flags` bits 8-15) and HEARTBEAT; the failsafe
//! HIL_ACTUATOR_CONTROLS echoes the last HIL_SENSOR's `time_usec`. A host pairing answers by
//! `seq` (or echoed time) must skip heartbeats and discard a stale failsafe answer.
//!
//! An `ActuatorTest` is answered with an `ActuatorTestAck` (MAVLink: COMMAND_LONG
//! MAV_CMD_ACTUATOR_TEST with COMMAND_ACK; an invalid one gets MAV_RESULT_FAILED, any other
//! COMMAND_LONG MAV_RESULT_UNSUPPORTED). [`BoardFaults`] miswires servos on purpose, for the
//! preflight check's tests: they change the angles the emulator reports.
use crate::board::{Board, BoardConfig, HelloError};
use protocol::link::{self, LinkRx, LinkSpec, LinkTx, UDP_RECV_BUF};
use protocol::mavlink::{
    actuator_test_ack_to_command_ack, board_heartbeat, command_long_to_actuator_test,
    encode_mavlink, fin_command_to_hil_actuator_controls, hil_sensor_to_sensor_frame, MavCmd,
    MavMessage, MavResult, MavlinkParser, BOARD_COMPONENT_ID, BOARD_SYSTEM_ID, COMMAND_ACK_DATA,
    COMMAND_LONG_DATA, HOST_COMPONENT_ID, HOST_SYSTEM_ID,
};
use protocol::message::{status, ActuatorTestAck, FinCommand, Message};
use protocol::{encode, Decoder, FrameError, MAX_FRAME_LEN};
use std::fmt;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::string::{String, ToString};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use std::vec::Vec;
use std::{eprintln, format, vec};

/// The wire format on the link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireProtocol {
    /// The project's framing: postcard + CRC-32 + COBS (`protocol::frame`).
    Postcard,
    /// MAVLink 2, `common` dialect HIL messages (`protocol::mavlink`).
    Mavlink,
}

impl std::str::FromStr for WireProtocol {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "postcard" => Ok(WireProtocol::Postcard),
            "mavlink" => Ok(WireProtocol::Mavlink),
            o => Err(format!("protocol must be postcard or mavlink, got `{o}`")),
        }
    }
}

/// Servo faults the emulator can play (`board-emu --reverse-fin`, `--short-fin`): the angle
/// it reports for a fin is what a miswired or short servo would give. Off by default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardFaults {
    /// The fin's servo is reversed: its angle's sign flips (`-fin`).
    pub reversed: [bool; 4],
    /// The fin's travel about its trim is this fraction of the commanded one (1: none).
    pub travel_scale: [f32; 4],
}

impl Default for BoardFaults {
    fn default() -> Self {
        BoardFaults {
            reversed: [false; 4],
            travel_scale: [1.0; 4],
        }
    }
}

impl BoardFaults {
    /// The angles of `cmd` as the faulty servos (with trims `trim_rad`) take them.
    pub fn apply(&self, cmd: &FinCommand, trim_rad: [f32; 4]) -> FinCommand {
        let mut out = *cmd;
        for (i, f) in out.fin_rad.iter_mut().enumerate() {
            if self.travel_scale[i] != 1.0 {
                *f = trim_rad[i] + self.travel_scale[i] * (*f - trim_rad[i]);
            }
            if self.reversed[i] {
                *f = -*f;
            }
        }
        out
    }
}

/// How the emulator runs.
#[derive(Clone, Debug)]
pub struct EmuConfig {
    pub board: BoardConfig,
    pub protocol: WireProtocol,
    /// Processing latency: each answer leaves this long after its frame arrived.
    pub latency: Duration,
    /// Heartbeat period (1 s).
    pub heartbeat_period: Duration,
    /// Stop after this long (None: until the link ends or `stop` is set).
    pub max_duration: Option<Duration>,
    /// Print events (launch, failsafe, hello) to stderr.
    pub verbose: bool,
    /// Servo faults played on purpose (none by default).
    pub faults: BoardFaults,
}

impl Default for EmuConfig {
    fn default() -> Self {
        EmuConfig {
            board: BoardConfig::default(),
            protocol: WireProtocol::Postcard,
            latency: Duration::ZERO,
            heartbeat_period: Duration::from_secs(1),
            max_duration: None,
            verbose: false,
            faults: BoardFaults::default(),
        }
    }
}

/// Why [`run`] returned.
#[derive(Debug)]
pub enum End {
    /// `stop` was set (a signal, or a test).
    Stopped,
    /// `max_duration` passed.
    MaxDuration,
    /// The link's receiver failed: the peer closed (`UnexpectedEof`) or the device vanished.
    Link(io::Error),
}

impl fmt::Display for End {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            End::Stopped => f.write_str("stopped"),
            End::MaxDuration => f.write_str("time limit reached"),
            End::Link(e) => write!(f, "link ended: {e}"),
        }
    }
}

/// What a run did.
#[derive(Debug)]
pub struct Summary {
    /// Sensor frames handled.
    pub frames: u32,
    /// Fin commands sent (answers and failsafe commands).
    pub commands: u64,
    /// Frames the decoder rejected (bad CRC, COBS, oversize, malformed; MAVLink candidates).
    pub rejected: u32,
    /// Sends that failed (the link stayed open).
    pub send_errors: u64,
    pub hellos: u32,
    pub hellos_refused: u32,
    pub failsafes: u32,
    /// The detected launch time `t_L` (frame time, us), if detected in the current run.
    pub launch_us: Option<u64>,
    /// When (frame time, us) and why the deploy output was raised in the current run.
    pub deploy: Option<(u64, crate::recovery::DeployReason)>,
    pub end: End,
}

impl Summary {
    /// A run that saw nothing.
    pub fn empty(end: End) -> Summary {
        Summary {
            frames: 0,
            commands: 0,
            rejected: 0,
            send_errors: 0,
            hellos: 0,
            hellos_refused: 0,
            failsafes: 0,
            launch_us: None,
            deploy: None,
            end,
        }
    }

    /// Rejected frames, refused hellos and failed sends.
    pub fn errors(&self) -> u64 {
        u64::from(self.rejected) + u64::from(self.hellos_refused) + self.send_errors
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "board-emu: {} frames, {} commands, {} errors ({} rejected, {} refused hellos, {} failed sends), {} hellos, {} failsafes, ",
            self.frames,
            self.commands,
            self.errors(),
            self.rejected,
            self.hellos_refused,
            self.send_errors,
            self.hellos,
            self.failsafes,
        )?;
        match self.launch_us {
            Some(t) => write!(f, "launch at {:.6} s", t as f64 / 1e6)?,
            None => f.write_str("no launch")?,
        }
        if let Some((t, why)) = self.deploy {
            write!(f, ", deploy at {:.6} s ({why:?})", t as f64 / 1e6)?;
        }
        write!(f, "; {}", self.end)
    }
}

/// The loop's state: the board, the decoders and the clocks.
struct Emu<'a> {
    cfg: &'a EmuConfig,
    board: Board,
    start: Instant,
    tx: &'a mut dyn LinkTx,
    decoder: Decoder,
    mav: MavlinkParser,
    mav_out_seq: u8,
    /// HIL_SENSOR messages received (their SensorFrame seq).
    mav_in_count: u32,
    /// `time_usec` of the last HIL_SENSOR (echoed by a failsafe command).
    mav_last_time_usec: u64,
    heard: bool,
    next_heartbeat: Option<Instant>,
    commands: u64,
    send_errors: u64,
    launch_reported: bool,
    deploy_reported: bool,
    out: Vec<u8>,
}

impl Emu<'_> {
    fn now_us(&self, at: Instant) -> u64 {
        u64::try_from(at.saturating_duration_since(self.start).as_micros()).unwrap_or(u64::MAX)
    }

    fn log(&self, what: fmt::Arguments<'_>) {
        if self.cfg.verbose {
            eprintln!("board-emu: {what}");
        }
    }

    fn send_bytes(&mut self) {
        if self.out.is_empty() {
            return;
        }
        let r = self.tx.send(&self.out);
        self.out.clear();
        if let Err(e) = r {
            self.send_errors += 1;
            // One line per failure would flood a host that stopped reading; every 100th.
            if self.send_errors % 100 == 1 {
                self.log(format_args!(
                    "send failed ({} so far): {e}",
                    self.send_errors
                ));
            }
        }
    }

    fn queue_postcard(&mut self, m: &Message) {
        let mut buf = [0u8; MAX_FRAME_LEN];
        match encode(m, &mut buf) {
            Ok(n) => self.out.extend_from_slice(buf.get(..n).unwrap_or(&[])),
            // Cannot happen for a message of this protocol version; never panic regardless.
            Err(FrameError::BufferTooSmall) | Err(_) => self.send_errors += 1,
        }
    }

    fn queue_mavlink(&mut self, m: &MavMessage) {
        encode_mavlink(
            m,
            self.mav_out_seq,
            BOARD_SYSTEM_ID,
            BOARD_COMPONENT_ID,
            &mut self.out,
        );
        self.mav_out_seq = self.mav_out_seq.wrapping_add(1);
    }

    fn queue_command(&mut self, cmd: &FinCommand, time_usec_echo: u64) {
        self.commands += 1;
        let cmd = &self.cfg.faults.apply(cmd, self.board.trim_rad());
        match self.cfg.protocol {
            WireProtocol::Postcard => self.queue_postcard(&Message::FinCommand(*cmd)),
            WireProtocol::Mavlink => {
                let a = fin_command_to_hil_actuator_controls(
                    cmd,
                    time_usec_echo,
                    self.board.max_fin_rad(),
                );
                self.queue_mavlink(&MavMessage::HIL_ACTUATOR_CONTROLS(a));
            }
        }
    }

    fn log_ack(&self, a: &ActuatorTestAck) {
        self.log(format_args!(
            "actuator test of {}: {}",
            match a.fin {
                0..=3 => format!("fin {}", crate::board::FIN_NAMES[usize::from(a.fin)]),
                _ => "the controller".to_string(),
            },
            match a.result {
                0 => "accepted",
                1 => "refused: launched",
                2 => "refused: failsafe",
                3 => "refused: not in rate damping",
                _ => "refused: a value out of range",
            }
        ));
    }

    /// A MAVLink COMMAND_LONG: an actuator test answered with its COMMAND_ACK, an invalid
    /// one with FAILED, any other command with UNSUPPORTED.
    fn on_command_long(&mut self, c: &COMMAND_LONG_DATA, now_us: u64, arrival: Instant) {
        let ack = match command_long_to_actuator_test(c) {
            Ok(t) => {
                let a = self.board.on_actuator_test(&t, now_us);
                self.log_ack(&a);
                actuator_test_ack_to_command_ack(&a)
            }
            Err(e) => {
                self.log(format_args!("COMMAND_LONG refused: {e}"));
                COMMAND_ACK_DATA {
                    command: c.command,
                    result: if c.command == MavCmd::MAV_CMD_ACTUATOR_TEST {
                        MavResult::MAV_RESULT_FAILED
                    } else {
                        MavResult::MAV_RESULT_UNSUPPORTED
                    },
                    progress: 0,
                    result_param2: 0,
                    target_system: HOST_SYSTEM_ID,
                    target_component: HOST_COMPONENT_ID,
                }
            }
        };
        self.wait_latency(arrival);
        self.queue_mavlink(&MavMessage::COMMAND_ACK(ack));
        self.send_bytes();
    }

    fn queue_heartbeat(&mut self, now: Instant) {
        let hb = self.board.heartbeat(self.now_us(now));
        match self.cfg.protocol {
            WireProtocol::Postcard => self.queue_postcard(&Message::Heartbeat(hb)),
            WireProtocol::Mavlink => {
                self.queue_mavlink(&MavMessage::HEARTBEAT(board_heartbeat(&hb)))
            }
        }
    }

    /// Waits out the processing latency of bytes that arrived at `arrival`.
    fn wait_latency(&self, arrival: Instant) {
        let due = arrival + self.cfg.latency;
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }

    fn heard_from_host(&mut self, at: Instant) {
        if !self.heard {
            self.heard = true;
            self.next_heartbeat = Some(at + self.cfg.heartbeat_period);
        }
    }

    fn after_frame(&mut self) {
        if !self.launch_reported {
            if let Some(t) = self.board.launch_us() {
                self.launch_reported = true;
                self.log(format_args!(
                    "launch detected: t_L = {:.6} s (frame time)",
                    t as f64 / 1e6
                ));
            }
        } else if self.board.launch_us().is_none() {
            // A new run (Hello or time running backwards).
            self.launch_reported = false;
        }
        match self.board.deployed() {
            Some((t, why)) if !self.deploy_reported => {
                self.deploy_reported = true;
                self.log(format_args!(
                    "deploy output raised: {why:?} at {:.6} s (frame time)",
                    t as f64 / 1e6
                ));
            }
            None => self.deploy_reported = false,
            _ => {}
        }
    }

    /// Handles received bytes (that arrived at `arrival`).
    fn on_bytes(&mut self, bytes: &[u8], arrival: Instant) {
        let now_us = self.now_us(arrival);
        match self.cfg.protocol {
            WireProtocol::Postcard => {
                let mut msgs = Vec::new();
                self.decoder.push_slice(bytes, |r| msgs.push(r));
                for r in msgs {
                    let m = match r {
                        Ok(m) => m,
                        Err(e) => {
                            self.board.note_rejected();
                            self.log(format_args!("frame rejected: {e}"));
                            continue;
                        }
                    };
                    self.heard_from_host(arrival);
                    let was_failsafe = self.board.in_failsafe();
                    if let Message::Hello(h) = &m {
                        match self.board.on_hello(h) {
                            Ok(_) => self.log(format_args!(
                                "hello from the host (role {}, {} Hz): new run",
                                h.role, h.frame_rate_hz
                            )),
                            Err(e @ HelloError::VersionMismatch { .. }) => {
                                self.log(format_args!("hello refused: {e}"))
                            }
                        }
                        let reply = Message::Hello(self.board.hello());
                        self.wait_latency(arrival);
                        self.queue_postcard(&reply);
                        self.send_bytes();
                        continue;
                    }
                    let reply = self.board.on_message(&m, now_us);
                    if was_failsafe && !self.board.in_failsafe() {
                        self.log(format_args!("frames resumed: failsafe left"));
                    }
                    match reply {
                        Some(Message::FinCommand(c)) => {
                            self.after_frame();
                            self.wait_latency(arrival);
                            self.queue_command(&c, 0);
                            self.send_bytes();
                        }
                        Some(Message::ActuatorTestAck(a)) => {
                            self.log_ack(&a);
                            self.wait_latency(arrival);
                            self.queue_postcard(&Message::ActuatorTestAck(a));
                            self.send_bytes();
                        }
                        _ => {}
                    }
                }
            }
            WireProtocol::Mavlink => {
                let mut msgs = Vec::new();
                self.mav.push_slice(bytes, |r| msgs.push(r));
                for r in msgs {
                    let (_, m) = match r {
                        Ok(x) => x,
                        Err(e) => {
                            self.board.note_rejected();
                            self.log(format_args!("MAVLink frame rejected: {e}"));
                            continue;
                        }
                    };
                    self.heard_from_host(arrival);
                    if let MavMessage::COMMAND_LONG(c) = &m {
                        self.on_command_long(c, now_us, arrival);
                    } else if let MavMessage::HIL_SENSOR(h) = m {
                        let f = hil_sensor_to_sensor_frame(&h, self.mav_in_count);
                        self.mav_in_count = self.mav_in_count.wrapping_add(1);
                        self.mav_last_time_usec = h.time_usec;
                        let was_failsafe = self.board.in_failsafe();
                        let c = self.board.on_sensor_frame(&f, now_us);
                        if was_failsafe {
                            self.log(format_args!("frames resumed: failsafe left"));
                        }
                        self.after_frame();
                        self.wait_latency(arrival);
                        self.queue_command(&c, h.time_usec);
                        self.send_bytes();
                    }
                    // HEARTBEAT and anything else from the host: heard, nothing to answer.
                }
            }
        }
    }

    /// Failsafe timer and heartbeat at `now`.
    fn on_tick(&mut self, now: Instant) {
        if let Some(c) = self.board.poll(self.now_us(now)) {
            self.log(format_args!(
                "no frame for {} ms: failsafe (fins neutral)",
                self.cfg.board.failsafe_timeout_us / 1000
            ));
            debug_assert!(c.flags & status::FAILSAFE != 0);
            let echo = self.mav_last_time_usec;
            self.queue_command(&c, echo);
            self.queue_heartbeat(now);
            self.send_bytes();
        }
        if let Some(t) = self.next_heartbeat {
            if now >= t {
                self.queue_heartbeat(now);
                self.send_bytes();
                // Keep the 1 Hz grid; after a long stall, restart it from now.
                let next = t + self.cfg.heartbeat_period;
                self.next_heartbeat = Some(if next > now {
                    next
                } else {
                    now + self.cfg.heartbeat_period
                });
            }
        }
    }

    /// The longest the receiver may block before a timer is due.
    fn recv_timeout(&self, now: Instant, deadline: Option<Instant>) -> Duration {
        let mut t = Duration::from_millis(50);
        let mut until = |at: Instant| t = t.min(at.saturating_duration_since(now));
        if let Some(h) = self.next_heartbeat {
            until(h);
        }
        if let Some(us) = self.board.failsafe_deadline_us() {
            until(self.start + Duration::from_micros(us));
        }
        if let Some(d) = deadline {
            until(d);
        }
        t.max(Duration::from_micros(100))
    }

    fn summary(&self, end: End) -> Summary {
        let c = self.board.counters();
        Summary {
            frames: c.frames_received,
            commands: self.commands,
            rejected: c.frames_rejected,
            send_errors: self.send_errors,
            hellos: c.hellos,
            hellos_refused: c.hellos_refused,
            failsafes: c.failsafe_entries,
            launch_us: self.board.launch_us(),
            deploy: self.board.deployed(),
            end,
        }
    }
}

/// Runs the board on a link until `stop` is set, `max_duration` passes or the receiver fails
/// (peer closed, device vanished). Never panics on what arrives.
pub fn run(
    tx: &mut dyn LinkTx,
    rx: &mut dyn LinkRx,
    cfg: &EmuConfig,
    stop: &AtomicBool,
) -> Summary {
    run_inner(tx, rx, cfg, stop, false)
}

/// [`run`], but heartbeats from the start, before the host has spoken: on a `udpout` link
/// the host (on `udpin`) cannot send before a datagram has told it where we are.
pub fn run_announcing(
    tx: &mut dyn LinkTx,
    rx: &mut dyn LinkRx,
    cfg: &EmuConfig,
    stop: &AtomicBool,
) -> Summary {
    run_inner(tx, rx, cfg, stop, true)
}

fn run_inner(
    tx: &mut dyn LinkTx,
    rx: &mut dyn LinkRx,
    cfg: &EmuConfig,
    stop: &AtomicBool,
    announce: bool,
) -> Summary {
    let start = Instant::now();
    let mut emu = Emu {
        cfg,
        board: Board::new(cfg.board.clone()),
        start,
        tx,
        decoder: Decoder::new(),
        mav: MavlinkParser::new(),
        mav_out_seq: 0,
        mav_in_count: 0,
        mav_last_time_usec: 0,
        heard: false,
        next_heartbeat: announce.then_some(start),
        commands: 0,
        send_errors: 0,
        launch_reported: false,
        deploy_reported: false,
        out: Vec::with_capacity(512),
    };
    let deadline = cfg.max_duration.map(|d| start + d);
    let mut buf = vec![0u8; UDP_RECV_BUF];
    loop {
        if stop.load(Ordering::Relaxed) {
            return emu.summary(End::Stopped);
        }
        let now = Instant::now();
        if deadline.is_some_and(|d| now >= d) {
            return emu.summary(End::MaxDuration);
        }
        let timeout = emu.recv_timeout(now, deadline);
        match rx.recv(&mut buf, timeout) {
            Ok(0) => {}
            Ok(n) => {
                let arrival = Instant::now();
                emu.on_bytes(buf.get(..n).unwrap_or(&[]), arrival);
            }
            Err(e) => return emu.summary(End::Link(e)),
        }
        emu.on_tick(Instant::now());
    }
}

/// Parses `--gains kp,kq,kr` (three finite numbers, rad per rad/s).
pub fn parse_gains(s: &str) -> Result<crate::Gains, String> {
    let [k_p, k_q, k_r] = parse_numbers(s, "gains must be kp,kq,kr (three numbers)", "gain")?;
    Ok(crate::Gains { k_p, k_q, k_r })
}

/// `N` comma-separated finite numbers; `usage` says what is expected (the error when the
/// count is wrong), `item` names one (the error when one is not a finite number).
fn parse_numbers<const N: usize>(s: &str, usage: &str, item: &str) -> Result<[f32; N], String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if v.len() != N {
        return Err(format!("{usage}, got `{s}`"));
    }
    let mut out = [0.0f32; N];
    for (o, x) in out.iter_mut().zip(&v) {
        *o = x
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{item} `{x}` is not a finite number"))?;
    }
    Ok(out)
}

/// Loads a sequence file into a table; errors name the file and line.
pub fn load_sequence(path: &str) -> Result<crate::SequenceTable, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut t = crate::SequenceTable::new();
    crate::parse_sequence(&text, &mut t).map_err(|e| format!("{path}: {e}"))?;
    Ok(t)
}

/// A receive error that means the peer closed (rather than failed).
pub fn is_peer_closed(e: &io::Error) -> bool {
    e.kind() == io::ErrorKind::UnexpectedEof
}

/// Serves `spec` until the end (see [`run`]). A `tcpin` link serves one peer after another
/// ([`serve_tcp`]); every other link is opened once with `protocol::link::open`.
pub fn serve(spec: &LinkSpec, cfg: &EmuConfig, stop: &AtomicBool) -> io::Result<Summary> {
    match spec {
        LinkSpec::TcpIn(addr) => {
            let server = TcpServer::bind(*addr)
                .map_err(|e| io::Error::new(e.kind(), format!("{spec}: {e}")))?;
            serve_tcp(&server, cfg, stop)
        }
        _ => {
            let (mut tx, mut rx) = link::open(spec)?;
            if cfg.verbose {
                eprintln!("board-emu: serving {spec}");
            }
            let announce = matches!(spec, LinkSpec::UdpOut(_));
            Ok(run_inner(tx.as_mut(), rx.as_mut(), cfg, stop, announce))
        }
    }
}

/// A `tcpin` listener that stays bound for the emulator's whole life, so that a host that
/// closes its connection can connect again (a connection made while another is served waits
/// in the backlog until that one ends). Accepting checks a stop flag, unlike
/// `protocol::link`'s one-shot `tcpin`.
pub struct TcpServer {
    listener: TcpListener,
}

impl TcpServer {
    pub fn bind(addr: SocketAddr) -> io::Result<Self> {
        let listener = TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        Ok(TcpServer { listener })
    }

    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    /// Waits for the next peer until `deadline` or `stop`; `None` if none came.
    pub fn accept(
        &self,
        deadline: Option<Instant>,
        stop: &AtomicBool,
    ) -> io::Result<Option<(TcpTx, TcpRx)>> {
        loop {
            match self.listener.accept() {
                Ok((stream, _)) => {
                    stream.set_nonblocking(false)?;
                    stream.set_nodelay(true)?; // small frames, real time: no Nagle delay
                    stream.set_write_timeout(Some(link::WRITE_TIMEOUT))?;
                    let tx = TcpTx(stream.try_clone()?);
                    return Ok(Some((tx, TcpRx { stream })));
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
                    ) =>
                {
                    if stop.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() >= d)
                    {
                        return Ok(None);
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(e) => return Err(e),
            }
        }
    }
}

/// Sending half of a [`TcpServer`] connection (the semantics of `protocol::link`'s TCP).
pub struct TcpTx(TcpStream);

/// Receiving half of a [`TcpServer`] connection: `Ok(0)` on a timeout, `UnexpectedEof` when
/// the peer closed.
pub struct TcpRx {
    stream: TcpStream,
}

impl LinkTx for TcpTx {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.0.write_all(bytes)
    }
}

impl LinkRx for TcpRx {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        self.stream
            .set_read_timeout(Some(timeout.max(Duration::from_micros(1))))?;
        match self.stream.read(buf) {
            Ok(0) => Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "TCP peer closed",
            )),
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(e),
        }
    }

    fn local_addr(&self) -> Option<SocketAddr> {
        self.stream.local_addr().ok()
    }
}

/// Serves the peers of `server` one after another until `stop`, `max_duration`, or a link
/// failure other than the peer closing; the summary adds up every connection's.
pub fn serve_tcp(server: &TcpServer, cfg: &EmuConfig, stop: &AtomicBool) -> io::Result<Summary> {
    let deadline = cfg.max_duration.map(|d| Instant::now() + d);
    let mut total: Option<Summary> = None;
    loop {
        if cfg.verbose {
            eprintln!(
                "board-emu: waiting for a TCP peer on {}",
                server
                    .local_addr()
                    .map(|a| a.to_string())
                    .unwrap_or_default()
            );
        }
        let Some((mut tx, mut rx)) = server.accept(deadline, stop)? else {
            let end = if stop.load(Ordering::Relaxed) {
                End::Stopped
            } else {
                End::MaxDuration
            };
            return Ok(match total {
                Some(mut t) => {
                    t.end = end;
                    t
                }
                None => Summary::empty(end),
            });
        };
        let run_cfg = EmuConfig {
            max_duration: deadline.map(|d| d.saturating_duration_since(Instant::now())),
            ..cfg.clone()
        };
        let s = run(&mut tx, &mut rx, &run_cfg, stop);
        let peer_closed = matches!(&s.end, End::Link(e) if is_peer_closed(e));
        if cfg.verbose && peer_closed {
            eprintln!("board-emu: TCP peer closed");
        }
        let s = match total.take() {
            Some(t) => t.merge(s),
            None => s,
        };
        if !peer_closed {
            return Ok(s);
        }
        total = Some(s);
    }
}

impl Summary {
    /// Adds a later run's counts (a `tcpin` link served one peer after another); the later
    /// run's `end` and launch win.
    pub fn merge(mut self, later: Summary) -> Summary {
        self.frames = self.frames.saturating_add(later.frames);
        self.commands += later.commands;
        self.rejected = self.rejected.saturating_add(later.rejected);
        self.send_errors += later.send_errors;
        self.hellos = self.hellos.saturating_add(later.hellos);
        self.hellos_refused = self.hellos_refused.saturating_add(later.hellos_refused);
        self.failsafes = self.failsafes.saturating_add(later.failsafes);
        self.launch_us = later.launch_us.or(self.launch_us);
        self.deploy = later.deploy.or(self.deploy);
        self.end = later.end;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_parse() {
        let g = parse_gains("0.1, 0.2,0.3").unwrap();
        assert_eq!((g.k_p, g.k_q, g.k_r), (0.1, 0.2, 0.3));
        assert!(parse_gains("1,2").is_err());
        assert!(parse_gains("1,2,x").is_err());
        assert!(parse_gains("1,2,inf").is_err());
        assert!(parse_gains("1,2,3,4").is_err());
    }

    #[test]
    fn protocol_names() {
        assert_eq!("postcard".parse(), Ok(WireProtocol::Postcard));
        assert_eq!("mavlink".parse(), Ok(WireProtocol::Mavlink));
        assert!("mav".parse::<WireProtocol>().is_err());
    }
}

/// `--trim-deg a,b,c,d`: four trims in degrees, fins A-D, as radians.
pub fn parse_trims_deg(s: &str) -> Result<[f32; 4], String> {
    let deg: [f32; 4] = parse_numbers(
        s,
        "trims must be four angles a,b,c,d in degrees (fins A-D)",
        "trim (degrees)",
    )?;
    Ok(deg.map(f32::to_radians))
}

/// A fin letter (A-D, either case) as its index.
pub fn parse_fin(s: &str) -> Result<usize, String> {
    match s.trim() {
        "A" | "a" => Ok(0),
        "B" | "b" => Ok(1),
        "C" | "c" => Ok(2),
        "D" | "d" => Ok(3),
        o => Err(format!("fin must be A, B, C or D, got `{o}`")),
    }
}

/// `--short-fin C:0.5`: a fin and the fraction of its travel it reaches (0 < k <= 1).
pub fn parse_short_fin(s: &str) -> Result<(usize, f32), String> {
    let (fin, k) = s
        .split_once(':')
        .ok_or_else(|| format!("short fin must be FIN:FRACTION (e.g. C:0.5), got `{s}`"))?;
    let k: f32 = k
        .trim()
        .parse()
        .ok()
        .filter(|k: &f32| *k > 0.0 && *k <= 1.0)
        .ok_or_else(|| format!("travel fraction `{k}` must be a number in (0, 1]"))?;
    Ok((parse_fin(fin)?, k))
}

#[cfg(test)]
mod fault_tests {
    use super::*;

    #[test]
    fn faults_flip_or_shorten_the_reported_angle_about_the_trim() {
        let trims = [0.01, 0.02, 0.0, 0.0];
        let cmd = FinCommand {
            seq: 5,
            fin_rad: [0.2, 0.2, 0.2, -0.1],
            flags: status::ACTUATOR_TEST,
        };
        assert_eq!(BoardFaults::default().apply(&cmd, trims), cmd);
        let mut f = BoardFaults::default();
        f.reversed[0] = true;
        f.travel_scale[1] = 0.5;
        let out = f.apply(&cmd, trims);
        assert_eq!((out.seq, out.flags), (5, status::ACTUATOR_TEST));
        assert_eq!(out.fin_rad[0], -0.2);
        assert!((out.fin_rad[1] - (0.02 + 0.5 * 0.18)).abs() < 1e-7);
        assert_eq!(&out.fin_rad[2..], &cmd.fin_rad[2..]);
    }

    #[test]
    fn fault_and_trim_flags_parse_and_name_what_is_wrong() {
        let t = parse_trims_deg("1, -2,0,3").unwrap();
        assert!((t[1] + 2f32.to_radians()).abs() < 1e-7);
        assert!(parse_trims_deg("1,2,3")
            .unwrap_err()
            .contains("four angles"));
        assert!(parse_trims_deg("1,2,x,3").unwrap_err().contains("`x`"));
        assert_eq!(parse_fin("b"), Ok(1));
        assert!(parse_fin("E").unwrap_err().contains("A, B, C or D"));
        assert_eq!(parse_short_fin("C:0.5"), Ok((2, 0.5)));
        assert!(parse_short_fin("C:1.5").is_err());
        assert!(parse_short_fin("C").is_err());
        assert!(parse_short_fin("C:nan").is_err());
    }
}
