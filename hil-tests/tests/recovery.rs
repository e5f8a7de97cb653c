//! Recovery in the loop: the emulated board detects apogee from its own sensors (barometer
//! while coasting, timer backup; firmware-proto/src/recovery.rs) and raises DEPLOY in its
//! answers; the host ejects the canopy `deploy_delay_s` later (the elektron-1 preset: 0.3 s)
//! and flies the descent under it (sim-host/src/model/recovery.rs).
#[macro_use]
mod common;

use common::*;
use firmware_proto::emu::EmuConfig;
use firmware_proto::{ApogeeConfig, DeployReason, Mode};
use sim_host::cli::run::ModeArg;
use sim_host::hil::codec::ProtocolKind;

fn recovering_board(p: ProtocolKind, apogee: Option<ApogeeConfig>) -> EmuConfig {
    let mut e = emu_cfg(p, Mode::RateDamping);
    e.board.recovery = apogee;
    e
}

fn event(r: &HostRun, name: &str) -> Option<f64> {
    r.event(name)
}

fn rec(r: &HostRun, key: &str) -> serde_json::Value {
    r.summary["flight"]["recovery"][key].clone()
}

/// The board deploys after apogee on its barometer; the host ejects 0.3 s after the first
/// answer with DEPLOY, the vehicle lands under the canopy at its steady descent rate, and the
/// summary and RUN.csv say so.
fn barometric_apogee_deploys_and_the_vehicle_lands_under_the_canopy(p: ProtocolKind) {
    let what = proto_name(p);
    let tmp = Tmp::new("recovery");
    let mut args = run_args(None, p, ModeArg::Lockstep, 60.0);
    args.out = Some(tmp.s("run.csv"));
    let (r, b) = fly_on_pty(args, &recovering_board(p, Some(ApogeeConfig::default())));
    let (t_board_us, why) = b.deploy.unwrap_or_else(|| panic!("{what}: no deploy: {b}"));
    assert_eq!(why, DeployReason::Apogee, "{what}");
    let apogee = event(&r, "apogee").unwrap();
    let t_board = t_board_us as f64 * 1e-6;
    // After the true apogee, within the detector's ~1 m of descent plus its filter lag.
    assert!(
        t_board > apogee && t_board < apogee + 1.2,
        "{what}: board deploy {t_board}, apogee {apogee}"
    );
    // Lockstep: the host applies the answer to that frame at its time, and ejects 0.3 s on.
    let cmd = rec(&r, "command_time_s").as_f64().unwrap();
    assert!((cmd - t_board).abs() < 1e-6, "{what}: {cmd} vs {t_board}");
    let deploy = event(&r, "deploy").unwrap();
    assert!((deploy - (cmd + 0.3)).abs() < 1.5e-3, "{what}: {deploy}");
    assert_eq!(rec(&r, "deploy_time_s").as_f64(), Some(deploy));
    assert_eq!(rec(&r, "too_early"), false, "{what}");
    assert_eq!(rec(&r, "never"), false, "{what}");
    let v_dep = rec(&r, "deploy_airspeed_mps").as_f64().unwrap();
    assert!(v_dep < 15.0, "{what}: {v_dep}");
    let alt = rec(&r, "deploy_altitude_m").as_f64().unwrap();
    assert!(alt > 140.0 && alt < 148.5, "{what}: {alt}");
    // Lands at the canopy's steady rate (a ballistic fall from 148 m would hit at ~40 m/s).
    let descent = rec(&r, "descent_rate_mps").as_f64().unwrap();
    let terminal = rec(&r, "terminal_descent_rate_mps").as_f64().unwrap();
    assert!(
        (descent - terminal).abs() < 0.3,
        "{what}: {descent} vs {terminal}"
    );
    let impact = event(&r, "impact").unwrap();
    assert!(impact > 30.0 && impact < 40.0, "{what}: impact {impact}");
    assert!(r.result.physics.flight.finished(), "{what}");
    assert!(
        rec(&r, "landing_distance_m").as_f64().unwrap() < 5.0,
        "{what}"
    );
    // RUN.csv: DEPLOY is in board_flags from the deploying answer on, never before (a row
    // holds the command in force up to its frame: the answer to the previous one).
    let run = Csv::read(&tmp.s("run.csv"));
    let mut first = None;
    for i in 0..run.len() {
        let Some(f) = run.opt(i, "board_flags") else {
            continue;
        };
        let deploying = (f as u8) & protocol::status::DEPLOY != 0;
        if deploying {
            first.get_or_insert(run.f(i, "t_s"));
        } else {
            assert!(first.is_none(), "{what}: DEPLOY dropped at row {i}");
        }
    }
    assert!(
        (first.unwrap() - cmd - 0.002).abs() < 1e-9,
        "{what}: {first:?}"
    );
    // The board event list has the deployment.
    let ev = r.summary["board_events"].as_array().unwrap();
    assert!(
        ev.iter()
            .any(|e| e["event"] == "deploy_commanded" && e["t_s"].as_f64() == Some(cmd)),
        "{what}: {ev:?}"
    );
}
both!(barometric_apogee_deploys_and_the_vehicle_lands_under_the_canopy);

/// A board whose timer backup fires before apogee (2 s after launch, still climbing at
/// ~30 m/s): the deployment is flagged too early.
#[test]
fn an_early_timer_deployment_is_flagged_too_early() {
    let p = ProtocolKind::Postcard;
    let args = run_args(None, p, ModeArg::Lockstep, 60.0);
    let cfg = ApogeeConfig {
        backup_us: 2_000_000,
        ..Default::default()
    };
    let (r, b) = fly_on_pty(args, &recovering_board(p, Some(cfg)));
    assert_eq!(b.deploy, Some((2_002_000, DeployReason::Timer)), "{b}");
    assert_eq!(rec(&r, "too_early"), true);
    assert!(rec(&r, "deploy_airspeed_mps").as_f64().unwrap() > 15.0);
    assert!(event(&r, "deploy").unwrap() < event(&r, "apogee").unwrap());
}

/// A board without recovery never deploys: the summary says `never` and the vehicle falls
/// without a canopy.
#[test]
fn a_board_that_never_deploys_is_flagged() {
    let p = ProtocolKind::Postcard;
    let args = run_args(None, p, ModeArg::Lockstep, 30.0);
    let (r, b) = fly_on_pty(args, &recovering_board(p, None));
    assert_eq!(b.deploy, None);
    assert_eq!(rec(&r, "never"), true);
    assert!(rec(&r, "deploy_time_s").is_null());
    assert!(event(&r, "deploy").is_none());
    // Ballistic: it hits the ground far faster than under the canopy.
    assert!(rec(&r, "descent_rate_mps").as_f64().unwrap() > 20.0);
}

/// Without a board the host deploys at apogee itself, as `simulate` does, and a HIL run of
/// the host alone lands exactly like it.
#[test]
fn without_a_board_the_host_deploys_at_apogee() {
    let args = run_args(None, ProtocolKind::Postcard, ModeArg::Lockstep, 60.0);
    let r = fly(&args);
    let apogee = event(&r, "apogee").unwrap();
    assert_eq!(rec(&r, "command_time_s").as_f64(), Some(apogee));
    assert!((event(&r, "deploy").unwrap() - apogee - 0.3).abs() < 1.5e-3);
    assert_eq!(rec(&r, "too_early"), false);
}
