//! `sim-host preflight` against the emulator (docs/bench-features.md): a good board passes in
//! both protocols (and MAVLink over UDP), a reversed or short fin fails naming the fin and
//! the check, the trims are reported as configured, a trim beyond the limit fails, a board
//! outside rate damping skips the damping check, and a silent board is a timeout error.
mod common;

use common::*;
use firmware_proto::emu::{EmuConfig, Summary};
use firmware_proto::{BoardConfig, Mode};
use sim_host::cli::preflight::{self, Args, Outcome};
use sim_host::hil::codec::ProtocolKind;

/// `sim-host preflight --link LINK --protocol P` with a latency limit for a loaded 2-core
/// test machine (the figure is measured either way) and short settling.
fn args(link: String, protocol: ProtocolKind) -> Args {
    Args {
        max_latency_ms: Some(200.0),
        timeout_ms: 2000,
        ..Args::new(link, protocol)
    }
}

/// A damping board with trims (deg) and the servo faults `setup` adds.
fn board(p: ProtocolKind, trims_deg: [f32; 4], setup: impl FnOnce(&mut EmuConfig)) -> EmuConfig {
    let mut cfg = EmuConfig {
        board: BoardConfig {
            mode: Mode::RateDamping,
            trim_rad: trims_deg.map(f32::to_radians),
            ..Default::default()
        },
        protocol: wire(p),
        ..Default::default()
    };
    setup(&mut cfg);
    cfg.board.check().expect("a valid board configuration");
    cfg
}

/// The check over a pty with the emulator on the master.
fn on_pty(mut a: Args, emu: &EmuConfig) -> (Result<Outcome, String>, Summary) {
    let (master, slave, path) = pty();
    a.link = format!("serial:{path}");
    let (r, b) =
        sim_host::cli::demo::with_emulator_on_pty(master, emu, || Ok(preflight::preflight(&a)))
            .expect("pty");
    drop(slave);
    (
        r.expect("host").map_err(|e| format!("{e:#}")),
        b.expect("the emulator thread panicked"),
    )
}

fn table_of(o: &Outcome, a: &Args) -> String {
    preflight::table(o, a)
}

fn failed(o: &Outcome) -> Vec<(String, Option<char>)> {
    o.checks
        .iter()
        .filter(|c| c.passed == Some(false))
        .map(|c| (c.name.clone(), c.fin))
        .collect()
}

fn a_good_board_passes_and_its_trims_are_reported_as_configured(p: ProtocolKind) {
    let trims = [1.0, -0.5, 0.0, 2.5];
    let a = args(String::new(), p);
    let (o, b) = on_pty(a.clone(), &board(p, trims, |_| {}));
    let o = o.expect("preflight ran");
    let t = table_of(&o, &a);
    eprintln!("{t}{b}");
    assert!(o.passed(), "{t}");
    assert!(t.ends_with("PREFLIGHT PASSED\n"), "{t}");
    for (got, want) in o.trims_deg.iter().zip(trims) {
        assert!(
            (got - f64::from(want)).abs() < 1e-3,
            "trims {:?}",
            o.trims_deg
        );
    }
    // Every fin went through every step to the angle expected about its trim.
    assert_eq!(o.steps.len(), 4);
    for (i, steps) in o.steps.iter().enumerate() {
        assert_eq!(steps.len(), 5);
        let travel = 15.0 - f64::from(trims[i]).abs();
        for s in steps {
            let want = f64::from(trims[i]) + f64::from(s.target) * travel;
            assert!((s.expected_deg - want).abs() < 1e-4, "fin {i}: {s:?}");
            let got = s.measured_deg.expect("answered");
            assert!((got - want).abs() < 0.01, "fin {i}: {s:?}");
            assert!(s.others_off_deg < 0.01);
        }
    }
    // The damping check ran (the board is in rate damping) and passed for each axis.
    for axis in ["damping roll", "damping pitch", "damping yaw"] {
        let c = o.checks.iter().find(|c| c.name == axis).unwrap();
        assert_eq!(c.passed, Some(true), "{c:?}");
        assert!(c.detail.contains("opposes"), "{c:?}");
    }
    assert!(o.latency["count"].as_u64().unwrap() as usize >= o.frames_answered / 2);
    assert!(
        o.frames_answered as u64 + 5 >= o.frames_sent,
        "{} of {}",
        o.frames_answered,
        o.frames_sent
    );
    assert_eq!(o.board_failsafes, 0);
    // The board went back to its mode: no launch, no test in force at the end.
    assert!(b.launch_us.is_none());
}
both!(a_good_board_passes_and_its_trims_are_reported_as_configured);

fn a_reversed_fin_fails_naming_the_fin_and_the_check(p: ProtocolKind) {
    let a = args(String::new(), p);
    let emu = board(p, [0.0; 4], |c| c.faults.reversed[1] = true);
    let (o, _) = on_pty(a.clone(), &emu);
    let o = o.expect("preflight ran");
    let t = table_of(&o, &a);
    eprintln!("{t}");
    assert!(!o.passed());
    let f = failed(&o);
    assert!(f.contains(&("direction".into(), Some('B'))), "{f:?}\n{t}");
    assert!(f.contains(&("travel".into(), Some('B'))), "{f:?}");
    // The other fins pass their own checks; the yaw damping (B - D) does not oppose.
    assert!(
        !f.iter()
            .any(|(n, fin)| n == "direction" && *fin != Some('B')),
        "{f:?}"
    );
    assert!(f.contains(&("damping yaw".into(), None)), "{f:?}");
    assert!(t.contains("PREFLIGHT FAILED"), "{t}");
}
both!(a_reversed_fin_fails_naming_the_fin_and_the_check);

#[test]
fn a_short_fin_fails_its_travel_and_the_command_exits_with_an_error() {
    let p = ProtocolKind::Postcard;
    let (master, slave, path) = pty();
    let a = args(format!("serial:{path}"), p);
    let emu = board(p, [0.0; 4], |c| c.faults.travel_scale[2] = 0.5);
    let (r, _) =
        sim_host::cli::demo::with_emulator_on_pty(master, &emu, || Ok(preflight::run(&a))).unwrap();
    drop(slave);
    let e = r.unwrap().expect_err("a short fin fails").to_string();
    assert!(e.starts_with("preflight failed: travel C"), "{e}");
    assert!(!e.contains("direction"), "{e}");
}

#[test]
fn a_trim_beyond_the_limit_fails_and_the_board_refuses_one_beyond_its_own() {
    let p = ProtocolKind::Postcard;
    let mut a = args(String::new(), p);
    a.max_trim_deg = 1.5;
    let (o, _) = on_pty(a, &board(p, [0.0, 0.0, 2.0, -1.0], |_| {}));
    let o = o.unwrap();
    assert_eq!(failed(&o), vec![("trim".to_string(), Some('C'))]);
    let c = o
        .checks
        .iter()
        .find(|c| c.name == "trim" && c.fin == Some('C'))
        .unwrap();
    assert_eq!(c.detail, "+2.00 deg (limit 1.5)");
    // The board's configuration limit (3 deg) is a configuration error on the board side.
    let cfg = BoardConfig {
        trim_rad: [0.0, 4f32.to_radians(), 0.0, 0.0],
        ..Default::default()
    };
    let e = cfg.check().unwrap_err().to_string();
    assert!(e.starts_with("trim of fin B is 4.000 deg"), "{e}");
}

#[test]
fn a_board_outside_rate_damping_skips_the_damping_check_and_passes() {
    let p = ProtocolKind::Mavlink;
    let a = args(String::new(), p);
    let emu = board(p, [0.0; 4], |c| c.board.mode = Mode::Neutral);
    let (o, _) = on_pty(a.clone(), &emu);
    let o = o.unwrap();
    assert!(o.passed(), "{}", table_of(&o, &a));
    let skipped: Vec<_> = o.checks.iter().filter(|c| c.passed.is_none()).collect();
    assert_eq!(skipped.len(), 3);
    assert!(skipped
        .iter()
        .all(|c| c.detail.contains("not in rate-damping mode")));
}

#[test]
fn mavlink_over_udp_passes() {
    let p = ProtocolKind::Mavlink;
    let emu = board(p, [0.5, 0.0, -0.5, 0.0], |_| {});
    let board_link = open("udpin:127.0.0.1:0");
    let port = board_link.1.local_addr().unwrap().port();
    let a = args(format!("udpout:127.0.0.1:{port}"), p);
    let (o, _) = with_emulator(board_link, &emu, || preflight::preflight(&a));
    let o = o.unwrap();
    assert!(o.passed(), "{}", table_of(&o, &a));
    assert!((o.trims_deg[0] - 0.5).abs() < 1e-3 && (o.trims_deg[2] + 0.5).abs() < 1e-3);
}

fn a_silent_board_is_a_timeout_error(p: ProtocolKind) {
    // A UDP socket that nobody reads: the datagrams arrive, nothing comes back.
    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = sink.local_addr().unwrap().port();
    let mut a = args(format!("udpout:127.0.0.1:{port}"), p);
    a.timeout_ms = 300;
    let t0 = std::time::Instant::now();
    let e = preflight::preflight(&a)
        .err()
        .expect("a silent board is an error")
        .to_string();
    drop(sink);
    let want = match p {
        ProtocolKind::Postcard => "no Hello from the board within 3 s",
        ProtocolKind::Mavlink => "answered none of",
    };
    assert!(e.contains(want), "{e}");
    assert!(t0.elapsed() < std::time::Duration::from_secs(10));
}
both!(a_silent_board_is_a_timeout_error);
