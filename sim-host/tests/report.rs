//! `sim-host report` and `sim-host view` on the files the project writes: a simulated flight,
//! a HIL run (lockstep demo with the board emulator) and a diagnosis' residuals. The PNGs are
//! decoded and checked for size and content (not blank, axes drawn), the SVGs for their axis
//! text, the HTML page for its links.
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn sim_host(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_sim-host"))
        .args(args)
        .output()
        .expect("running sim-host");
    assert!(
        out.status.success(),
        "sim-host {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every PNG of the report: the chart's size, not blank (a white background with a fair
/// share of ink in several colours), axes drawn (long dark horizontal and vertical lines);
/// every SVG: axis text and a drawn line; the index links both.
fn check_report(dir: &Path, json: &serde_json::Value, must_have: &[&str]) {
    let figures: Vec<String> = json["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    for m in must_have {
        assert!(
            figures.iter().any(|f| f == m),
            "no figure {m} in {figures:?}"
        );
    }
    let index = std::fs::read_to_string(dir.join("index.html")).unwrap();
    for f in &figures {
        assert!(
            index.contains(&format!("src=\"{f}.png\"")),
            "index lacks {f}.png"
        );
        assert!(
            index.contains(&format!("href=\"{f}.svg\"")),
            "index lacks {f}.svg"
        );
        let stem = dir.join(f);
        common::assert_chart_png(&stem, (900, 420));
        common::assert_chart_svg(&stem);
    }
}

#[test]
fn report_of_a_simulated_flight() {
    let d = tmp("report-flight");
    let csv = d.join("flight.csv");
    sim_host(&[
        "simulate",
        "--vehicle",
        "elektron-1",
        "--out",
        csv.to_str().unwrap(),
        "--json",
    ]);
    let out = d.join("report");
    let j: serde_json::Value = serde_json::from_str(&sim_host(&[
        "report",
        csv.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    assert_eq!(j["kind"], "flight");
    check_report(
        &out,
        &j,
        &[
            "trajectory",
            "ground_trace",
            "altitude",
            "speed",
            "mach",
            "qbar",
            "thrust",
            "mass",
            "attitude",
            "fins",
            "atmosphere_temperature",
            "atmosphere_pressure",
            "atmosphere_density",
        ],
    );
    // A flight has no sensors or board: no such plots.
    assert!(!out.join("accel_x.png").exists());
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    for e in ["liftoff", "rail exit", "burnout", "apogee", "impact"] {
        assert!(index.contains(e), "index lacks the event {e}");
    }
    let svg = std::fs::read_to_string(out.join("altitude.svg")).unwrap();
    assert!(svg.contains("time since ignition (s)"));
}

#[test]
fn report_of_a_hil_run() {
    let d = tmp("report-run");
    let csv = d.join("run.csv");
    sim_host(&[
        "demo",
        "--mode",
        "lockstep",
        "--out",
        csv.to_str().unwrap(),
        "--json",
    ]);
    let out = d.join("report");
    let j: serde_json::Value = serde_json::from_str(&sim_host(&[
        "report",
        csv.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    assert_eq!(j["kind"], "hil-run");
    check_report(
        &out,
        &j,
        &[
            "trajectory",
            "fins",
            "accel_x",
            "accel_z",
            "gyro_y",
            "baro",
            "command_lag",
        ],
    );
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(index.contains("board: launch detected"), "{index}");
}

#[test]
fn report_of_a_diagnosis() {
    use sim_host::gap::log::Channel;
    use sim_host::gap::plots::{write_residual_plots, ChannelSeries};
    use sim_host::gap::residuals::Phases;
    let d = tmp("report-diagnosis");
    let rows = |k: f64| {
        (0..300)
            .map(|i| {
                let t = i as f64 * 0.01 - 0.5;
                let phase = if t < 0.0 {
                    "pad"
                } else if t < 1.0 {
                    "thrust"
                } else {
                    "coast"
                };
                (
                    t,
                    phase,
                    k * (3.0 * t).sin() + 0.2,
                    0.1 * k * (7.0 * t).cos(),
                )
            })
            .collect::<Vec<_>>()
    };
    let series = [
        ChannelSeries {
            channel: Channel::Ax,
            rows: rows(2.0),
        },
        ChannelSeries {
            channel: Channel::Gy,
            rows: rows(0.3),
        },
    ];
    let phases = Phases {
        rail_exit_s: 0.2,
        water_out_s: 0.6,
        air_pulse_end_s: 1.0,
        apogee_s: 2.0,
    };
    write_residual_plots(&d, &series, &phases, &["drag_scale".to_string()]).unwrap();
    let out = d.join("report");
    // The diagnosis' folder or its residuals.csv.
    for input in [d.clone(), d.join("residuals.csv")] {
        let j: serde_json::Value = serde_json::from_str(&sim_host(&[
            "report",
            input.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
            "--json",
        ]))
        .unwrap();
        assert_eq!(j["kind"], "diagnosis");
        check_report(&out, &j, &["residuals_ax_mps2", "residuals_gy_radps"]);
    }
    // The diagnosis' own SVGs went through the shared chart code too.
    let svg = std::fs::read_to_string(d.join("residuals_ax_mps2.svg")).unwrap();
    assert!(svg.contains("after: drag_scale") && svg.contains("rail exit"));
}

#[test]
fn report_and_view_name_the_file_and_line_of_bad_input() {
    let d = tmp("report-bad");
    let bad = d.join("bad.csv");
    std::fs::write(
        &bad,
        "channel,t_since_launch_s,phase,residual_before,residual_after\nax,0,pad,x,1\n",
    )
    .unwrap();
    for args in [
        vec![
            "report",
            bad.to_str().unwrap(),
            "--out-dir",
            d.to_str().unwrap(),
        ],
        vec!["view", bad.to_str().unwrap(), "--addr", "127.0.0.1:0"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_sim-host"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!(
                "{}:2: column `residual_before`: `x` is not a number",
                bad.display()
            )),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn view_serves_a_recorded_flight() {
    use std::io::{BufRead, BufReader, Read, Write};
    let d = tmp("view-flight");
    let csv = d.join("flight.csv");
    sim_host(&[
        "simulate",
        "--vehicle",
        "elektron-1",
        "--out",
        csv.to_str().unwrap(),
        "--json",
    ]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_sim-host"))
        .args([
            "view",
            csv.to_str().unwrap(),
            "--addr",
            "127.0.0.1:0",
            "--json",
        ])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let j: serde_json::Value = serde_json::from_str(&line).expect(&line);
    let url = j["url"]
        .as_str()
        .unwrap()
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_string();
    let mut s = std::net::TcpStream::connect(&url).unwrap();
    write!(
        s,
        "GET /state HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut resp = String::new();
    s.read_to_string(&mut resp).unwrap();
    let _ = child.kill();
    let _ = child.wait();
    let body = &resp[resp.find("\r\n\r\n").unwrap() + 4..];
    let v: serde_json::Value = serde_json::from_str(body).unwrap();
    assert_eq!(v["meta"]["mode"], "recorded");
    assert_eq!(v["done"], true);
    assert_eq!(
        v["points"].as_array().unwrap().len() as u64,
        j["rows"].as_u64().unwrap()
    );
    let names: Vec<&str> = v["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["liftoff", "rail exit", "burnout", "apogee", "impact"]
    );
}
