//! Scripted faults (`sim-host run --faults FILE`, sim-host/src/hil/faults.rs) against the
//! emulator: each fault kind, and what the board did about it per its documented behaviour
//! (firmware-proto: the held gyro sample, the launch threshold, the failsafe after 100 ms
//! without frames, the barometric apogee and its timer backup). All lockstep, so the frames,
//! answers and rows are exact.
#[macro_use]
mod common;

use common::*;
use firmware_proto::emu::Summary;
use firmware_proto::{ApogeeConfig, DeployReason, Mode};
use sim_host::cli::run::{Args as RunArgs, ModeArg, OnTimeoutArg};
use sim_host::hil::codec::ProtocolKind;

struct Run {
    r: HostRun,
    b: Summary,
    csv: Csv,
}

fn fly_with_faults(
    p: ProtocolKind,
    faults: &str,
    duration_s: f64,
    board: firmware_proto::emu::EmuConfig,
    tweak: impl FnOnce(&mut RunArgs),
) -> Run {
    let tmp = Tmp::new("scripted");
    let mut args = run_args(None, p, ModeArg::Lockstep, duration_s);
    args.out = Some(tmp.s("run.csv"));
    args.faults = Some(tmp.write("faults.toml", faults));
    tweak(&mut args);
    let (r, b) = fly_on_pty(args, &board);
    let csv = Csv::read(&tmp.s("run.csv"));
    Run { r, b, csv }
}

fn damping(p: ProtocolKind) -> firmware_proto::emu::EmuConfig {
    emu_cfg(p, Mode::RateDamping)
}

/// The summary's record of fault `i`: (started_s, ended_s, hits).
fn fault(r: &HostRun, i: usize) -> (Option<f64>, Option<f64>, u64) {
    let f = &r.summary["faults"][i];
    (
        f["started_s"].as_f64(),
        f["ended_s"].as_f64(),
        f["hits"].as_u64().unwrap(),
    )
}

fn rows_between(csv: &Csv, t0: f64, t1: f64) -> Vec<usize> {
    (0..csv.len())
        .filter(|&i| {
            let t = csv.f(i, "t_s");
            t > t0 + 1e-9 && t < t1 - 1e-9
        })
        .collect()
}

fn board_events(r: &HostRun) -> Vec<(String, f64)> {
    r.summary["board_events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["event"].as_str().unwrap().to_string(),
                e["t_s"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// Fin A stuck at 5 deg from 1 s to 2 s: the vehicle's fin A (the truth) sits at 5 deg while
/// the board keeps commanding it, and follows the commands again after.
fn a_stuck_fin_holds_its_angle_for_the_duration(p: ProtocolKind) {
    let f = "[[fault]]\nkind = \"stuck_fin\"\nfin = \"A\"\nangle_deg = 5.0\nat_s = 1.0\nduration_s = 1.0\n";
    let run = fly_with_faults(p, f, 4.0, damping(p), |_| {});
    assert_eq!(fault(&run.r, 0), (Some(1.0), Some(2.0), 1000));
    assert_eq!(run.r.summary["faults"][0]["kind"], "stuck_fin");
    // The fault_mask column marks the window.
    for i in rows_between(&run.csv, 1.0, 1.99) {
        assert_eq!(run.csv.f(i, "fault_mask"), 1.0, "row {i}");
    }
    for i in rows_between(&run.csv, 1.3, 1.99) {
        // The actuator has slewed to 5 deg (its 20 ms lag, 15 time constants).
        assert!(
            (run.csv.f(i, "truth_fin_a_deg") - 5.0).abs() < 1e-3,
            "row {i}"
        );
        assert!((run.csv.f(i, "cmd_fin_a_deg") - 5.0).abs() > 1.0, "row {i}");
    }
    for i in rows_between(&run.csv, 2.3, 4.0) {
        assert_eq!(run.csv.f(i, "fault_mask"), 0.0);
        assert!(
            (run.csv.f(i, "truth_fin_a_deg") - 5.0).abs() > 1.0,
            "row {i}"
        );
    }
}
both!(a_stuck_fin_holds_its_angle_for_the_duration);

/// A gyro dropout: the frames carry no gyro sample, and the damping board holds its last
/// sample, so its fin commands stay fixed for the dropout.
#[test]
fn a_gyro_dropout_freezes_the_damping_commands() {
    let p = ProtocolKind::Postcard;
    let f =
        "[[fault]]\nkind = \"sensor_dropout\"\nsensor = \"gyro\"\nat_s = 1.0\nduration_s = 0.5\n";
    let run = fly_with_faults(p, f, 3.0, damping(p), |_| {});
    let rows = rows_between(&run.csv, 1.01, 1.5);
    assert!(rows.len() > 200);
    let first = rows[0];
    for &i in &rows {
        assert!(
            run.csv.opt(i, "gx_radps").is_none(),
            "row {i} has a gyro sample"
        );
        // The command in force was answered to a frame without a gyro sample from row 1 on.
        for c in ["cmd_fin_a_deg", "cmd_fin_b_deg"] {
            assert_eq!(run.csv.f(i, c), run.csv.f(first, c), "row {i} {c}");
        }
    }
    // Before and after, the gyro is there and the commands move.
    assert!(run.csv.opt(rows[0] - 10, "gx_radps").is_some());
    let after = rows_between(&run.csv, 1.6, 2.0);
    assert!(after.iter().all(|&i| run.csv.opt(i, "gx_radps").is_some()));
    assert!(after
        .windows(2)
        .any(|w| run.csv.f(w[0], "cmd_fin_a_deg") != run.csv.f(w[1], "cmd_fin_a_deg")));
}

/// An accelerometer saturating at 1.5 g from the start: the axial force never exceeds the
/// board's 2 g launch threshold, so the launch is detected only once the fault ends (0.5 s).
#[test]
fn a_saturated_accelerometer_delays_the_launch_detection() {
    let p = ProtocolKind::Postcard;
    let f = "[[fault]]\nkind = \"sensor_saturation\"\nsensor = \"accel\"\nrange = [-14.7, 14.7]\nat_s = 0\nduration_s = 0.5\n";
    let run = fly_with_faults(p, f, 2.0, damping(p), |_| {});
    for i in rows_between(&run.csv, 0.0, 0.5) {
        if let Some(ax) = run.csv.opt(i, "ax_mps2") {
            assert!(ax <= 14.7, "row {i}: {ax}");
        }
    }
    // Without the fault t_L is the first frame (2 ms); now the first frame after 0.5 s.
    let t_l = run.b.launch_us.unwrap();
    assert!((500_000..=504_000).contains(&t_l), "{}", run.b);
    let ev = board_events(&run.r);
    assert_eq!(ev[0].0, "launch_detected");
    assert!(ev[0].1 > 0.52 && ev[0].1 < 0.53, "{ev:?}");
}

/// A gyro bias step of 1 rad/s in roll from 3 s for 1 s: the damping board answers with its
/// documented 0.05 s gain, ~2.9 deg on every fin on top of the true rates.
#[test]
fn a_gyro_bias_step_moves_every_fin_by_the_roll_gain() {
    let p = ProtocolKind::Postcard;
    let clean = fly_with_faults(p, "", 5.0, damping(p), |a| a.faults = None);
    let f = "[[fault]]\nkind = \"sensor_bias\"\nsensor = \"gyro\"\nbias = 1.0\nat_s = 3.0\nduration_s = 1.0\n";
    let run = fly_with_faults(p, f, 5.0, damping(p), |_| {});
    let want = (0.05f64).to_degrees();
    // The first answers to biased frames, before the fins (20 ms lag) have turned the flight
    // (later the closed loop drives the true roll rate to -1 rad/s and the shift fades).
    let rows = rows_between(&run.csv, 3.0035, 3.02);
    assert_eq!(rows.len(), 8);
    for i in rows {
        // p, q and r all get +1 rad/s: the roll part is +k_p on each fin; pitch and yaw
        // cancel between the fin pairs, so the four-fin mean moves by exactly the roll part.
        let mean = |c: &Csv| {
            ["a", "b", "c", "d"]
                .iter()
                .map(|f| c.f(i, &format!("cmd_fin_{f}_deg")))
                .sum::<f64>()
                / 4.0
        };
        let shift = mean(&run.csv) - mean(&clean.csv);
        assert!((shift - want).abs() < 0.3, "row {i}: {shift} vs {want}");
    }
    assert_eq!(fault(&run.r, 0).0, Some(3.0));
}

/// A noise burst on the barometer: the pressure in the frames scatters by sigma about the
/// clean run's, only inside the burst.
#[test]
fn a_noise_burst_scatters_the_readings_inside_its_window() {
    let p = ProtocolKind::Postcard;
    let clean = fly_with_faults(p, "", 3.0, damping(p), |a| a.faults = None);
    let f = "[[fault]]\nkind = \"sensor_noise\"\nsensor = \"baro\"\nsigma = 50.0\nat_s = 1.0\nduration_s = 1.0\nseed = 7\n";
    let run = fly_with_faults(p, f, 3.0, damping(p), |_| {});
    let diffs = |t0: f64, t1: f64| -> Vec<f64> {
        rows_between(&run.csv, t0, t1)
            .into_iter()
            .filter_map(|i| Some(run.csv.opt(i, "p_pa")? - clean.csv.opt(i, "p_pa")?))
            .collect()
    };
    let inside = diffs(1.0, 2.0);
    assert!(inside.len() >= 45, "{}", inside.len());
    let rms = (inside.iter().map(|d| d * d).sum::<f64>() / inside.len() as f64).sqrt();
    assert!(rms > 30.0 && rms < 75.0, "{rms}");
    // Before it, the same bits as the clean run (the same seed, the same flight).
    assert!(diffs(0.0, 0.99).iter().all(|&d| d == 0.0));
}

/// Frames stop reaching the board for 300 ms: it fails safe after its 100 ms timeout (fins
/// neutral, FAILSAFE), which the host applies as it comes, and leaves the failsafe with the
/// first frame after the outage. Realtime: the board's timeout runs on its own clock.
fn a_link_outage_puts_the_board_in_failsafe_and_out(p: ProtocolKind) {
    let f = "[[fault]]\nkind = \"link_outage\"\ndirection = \"to_board\"\nat_s = 3.0\nduration_s = 0.3\n";
    let run = fly_with_faults(p, f, 4.0, damping(p), |a| a.mode = ModeArg::Realtime);
    let (start, end, hits) = fault(&run.r, 0);
    assert_eq!(start, Some(3.0));
    assert!((end.unwrap() - 3.3).abs() < 1e-9, "{end:?}");
    assert_eq!(hits, 150, "frames held back");
    // Entered 100 ms into the outage (give or take the machine), left on the first answer
    // after it. (A loaded machine can starve the emulator's thread past its 100 ms timeout
    // elsewhere too: only the outage's own episode is asserted.)
    let ev = board_events(&run.r);
    let entered = ev
        .iter()
        .find(|e| e.0 == "failsafe_entered" && e.1 > 3.09 && e.1 < 3.3)
        .unwrap_or_else(|| panic!("no failsafe in the outage: {ev:?}"));
    let left = ev
        .iter()
        .find(|e| e.0 == "failsafe_left" && e.1 >= 3.3)
        .unwrap_or_else(|| panic!("the failsafe was not left: {ev:?}"));
    assert!(left.1 < 3.4, "{ev:?}");
    assert!(run.b.failsafes >= 1, "{}", run.b);
    assert_eq!(
        u64::from(run.b.frames),
        run.r.n("frames") - 150,
        "{}",
        run.b
    );
    // While failed safe the fins are commanded neutral.
    let row = (0..run.csv.len())
        .find(|&i| run.csv.f(i, "t_s") > entered.1 + 1e-9)
        .unwrap();
    for c in [
        "cmd_fin_a_deg",
        "cmd_fin_b_deg",
        "cmd_fin_c_deg",
        "cmd_fin_d_deg",
    ] {
        assert_eq!(run.csv.f(row, c), 0.0);
    }
}
both!(a_link_outage_puts_the_board_in_failsafe_and_out);

/// Every 25th frame sent with a flipped bit for 0.5 s: the board rejects exactly those (CRC)
/// and the host, which then gets no answer, times out once for each.
fn corrupted_frames_are_rejected_by_the_board(p: ProtocolKind) {
    let f = "[[fault]]\nkind = \"corrupt_bytes\"\ndirection = \"to_board\"\nevery_n = 25\nat_s = 2.0\nduration_s = 0.5\n";
    let run = fly_with_faults(p, f, 3.0, damping(p), |a| {
        a.on_timeout = OnTimeoutArg::Continue;
        a.lockstep_timeout_ms = 150;
    });
    let hits = fault(&run.r, 0).2;
    assert_eq!(hits, 10, "250 frames in the window");
    assert_eq!(u64::from(run.b.rejected), hits, "{}", run.b);
    assert_eq!(run.r.n("lockstep_timeouts"), hits);
}
both!(corrupted_frames_are_rejected_by_the_board);

/// Answers corrupted on their way to the host: caught by the host's CRC (postcard) or
/// checksum (MAVLink); each is a lost answer.
#[test]
fn corrupted_answers_are_counted_by_the_host() {
    let p = ProtocolKind::Postcard;
    let f = "[[fault]]\nkind = \"corrupt_bytes\"\ndirection = \"to_host\"\nevery_n = 50\nat_s = 2.0\nduration_s = 0.5\n";
    let run = fly_with_faults(p, f, 3.0, damping(p), |a| {
        a.on_timeout = OnTimeoutArg::Continue;
        a.lockstep_timeout_ms = 150;
    });
    let bad = run.r.n("crc_errors") + run.r.n("decode_errors");
    assert!(bad >= 4, "{}", run.r.summary);
    assert_eq!(run.b.rejected, 0);
}

/// A 20 ms added latency from 1 s: the command in force at each frame is the answer to the
/// frame 11 frames earlier (the first whose answer is 20 ms old at the tick before), instead
/// of the previous one.
#[test]
fn added_latency_delays_every_answer_by_its_time() {
    let p = ProtocolKind::Postcard;
    let f = "[[fault]]\nkind = \"added_latency\"\nlatency_ms = 20\nat_s = 1.0\nduration_s = 1.0\n";
    let run = fly_with_faults(p, f, 3.0, damping(p), |_| {});
    for i in rows_between(&run.csv, 1.03, 1.99) {
        let lag = run.csv.f(i, "frame_seq") - run.csv.f(i, "cmd_seq");
        assert_eq!(lag, 11.0, "row {i}");
    }
    for i in rows_between(&run.csv, 0.1, 0.99) {
        assert_eq!(run.csv.f(i, "frame_seq") - run.csv.f(i, "cmd_seq"), 1.0);
    }
    assert!(fault(&run.r, 0).2 >= 499);
}

/// A barometer frozen from just before apogee: the board's barometric apogee never sees the
/// descent, and its timer backup deploys (8 s after the launch) - the summary records both
/// the fault and the deployment.
#[test]
fn a_frozen_barometer_leaves_the_deployment_to_the_timer() {
    let p = ProtocolKind::Postcard;
    let mut board = damping(p);
    board.board.recovery = Some(ApogeeConfig::default());
    let f = "[[fault]]\nname = \"baro frozen\"\nkind = \"sensor_freeze\"\nsensor = \"baro\"\nat_event = \"apogee\"\noffset_s = -0.5\nduration_s = 10\n";
    let run = fly_with_faults(p, f, 12.0, board, |_| {});
    assert_eq!(
        run.b.deploy,
        Some((8_002_000, DeployReason::Timer)),
        "{}",
        run.b
    );
    let apogee = run.r.event("apogee").unwrap();
    let (start, _, _) = fault(&run.r, 0);
    // The apogee event is known only once passed: the fault starts at the first tick after
    // the apogee (its negative offset then is already behind).
    assert!(start.unwrap() >= apogee && start.unwrap() < apogee + 0.002);
    assert_eq!(run.r.summary["faults"][0]["name"], "baro frozen");
    let ev = board_events(&run.r);
    assert!(
        ev.iter()
            .any(|e| e.0 == "deploy_commanded" && (e.1 - 8.002).abs() < 1e-9),
        "{ev:?}"
    );
}
