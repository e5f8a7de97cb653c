//! The analysis subcommands run as a process: `linearize` (JSON keys, the discrete model
//! file), `sensitivity` (CSV and pole maps), `montecarlo` (stdout identical across thread
//! counts, files), and their errors.
mod common;

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_sim-host");

fn sim_host(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("cannot start sim-host")
}

fn stdout_of(args: &[&str]) -> String {
    let o = sim_host(args);
    assert!(
        o.status.success(),
        "sim-host {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sim-host-analysis-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn matrix(v: &Value, rows: usize, cols: usize) -> Vec<Vec<f64>> {
    let m: Vec<Vec<f64>> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(m.len(), rows);
    assert!(m.iter().all(|r| r.len() == cols));
    m
}

#[test]
fn linearize_json_has_a_b_eigenvalues_and_trim_and_writes_the_discrete_model() {
    let dir = scratch("lin");
    let out = dir.join("discrete.json");
    let s = stdout_of(&[
        "linearize",
        "--vehicle",
        "elektron-1",
        "--speed-mps",
        "30",
        "--altitude-m",
        "50",
        "--phase",
        "coast",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(s.matches('\n').count(), 1, "{s}");
    let v: Value = serde_json::from_str(&s).unwrap();
    let a = matrix(&v["a"], 13, 13);
    let b = matrix(&v["b"], 13, 4);
    // dq/dt of the quaternion rows is 1/2 q (x) [0, w]; fin A pitches the nose up.
    assert!(a[9..13].iter().flatten().any(|x| x.abs() > 0.1));
    assert!(b[7][0] > 0.0 && b[7][2] < 0.0);
    let ev = v["eigenvalues"].as_array().unwrap();
    assert_eq!(ev.len(), 13);
    assert!(ev.iter().all(|e| e["re"].is_f64() && e["im"].is_f64()));
    assert!(ev.iter().any(|e| e["im"].as_f64().unwrap() > 1.0));
    let t = &v["trim"];
    assert_eq!(t["speed_mps"], 30.0);
    assert_eq!(t["phase"], "coast");
    assert_eq!(t["thrust_n"], 0.0);
    assert_eq!(t["x"].as_array().unwrap().len(), 13);
    assert_eq!(v["inputs"][0], "fin_a_rad");
    // The discrete model at the HIL frame rate (500 Hz): Ad near I + A dt.
    let d: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(d["dt_s"], 0.002);
    let ad = matrix(&d["ad"], 13, 13);
    let bd = matrix(&d["bd"], 13, 4);
    for r in 0..13 {
        for c in 0..13 {
            let approx = if r == c { 1.0 } else { 0.0 } + a[r][c] * 0.002;
            assert!(
                (ad[r][c] - approx).abs() < 0.01 * (1.0 + approx.abs()),
                "ad[{r}][{c}]"
            );
        }
    }
    assert!((bd[7][0] / (b[7][0] * 0.002) - 1.0).abs() < 0.05);
    matrix(&d["c"], 13, 13);
    matrix(&d["d"], 13, 4);
}

#[test]
fn linearize_text_names_the_modes_and_errors_name_the_reason() {
    let s = stdout_of(&["linearize", "--vehicle", "falcon9-ft", "--speed-mps", "400"]);
    assert!(s.contains("oscillatory pair (pitch/yaw)"), "{s}");
    assert!(
        s.contains("real pole (roll)") && s.contains("quaternion norm"),
        "{s}"
    );
    let o = sim_host(&[
        "linearize",
        "--vehicle",
        "falcon9-ft",
        "--speed-mps",
        "400",
        "--phase",
        "glide",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--phase must be powered or coast"));
    let o = sim_host(&["linearize", "--vehicle", "falcon9-ft", "--speed-mps", "0"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("speed must be > 0"));
}

#[test]
fn sensitivity_writes_csv_and_pole_maps() {
    let dir = scratch("sens");
    let s = stdout_of(&[
        "sensitivity",
        "--vehicle",
        "falcon9-ft",
        "--sweep",
        "cm_alpha=0.02:0.1:3",
        "--out-dir",
        dir.to_str().unwrap(),
        "--json",
    ]);
    let v: Value = serde_json::from_str(&s).unwrap();
    assert_eq!(v["parameter"], "cm_alpha");
    assert_eq!(v["points"].as_array().unwrap().len(), 3);
    let csv = std::fs::read_to_string(dir.join("poles_cm_alpha.csv")).unwrap();
    assert!(csv.starts_with("cm_alpha,mode,kind,motion,re_per_s,im_radps"));
    let svg = std::fs::read_to_string(dir.join("poles_cm_alpha.svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("cm_alpha = 0.1"),
        "legend missing"
    );
    common::assert_chart_png(&dir.join("poles_cm_alpha"), (900, 640));
    common::assert_chart_svg(&dir.join("poles_cm_alpha"));
    let o = sim_host(&[
        "sensitivity",
        "--vehicle",
        "falcon9-ft",
        "--sweep",
        "mass=1:2:3",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("NAME=FROM:TO:COUNT"));
}

#[test]
fn montecarlo_stdout_is_byte_identical_across_thread_counts() {
    let dir = scratch("mc");
    let base = [
        "montecarlo",
        "--vehicle",
        "elektron-1",
        "--runs",
        "8",
        "--seed",
        "11",
        "--rate-hz",
        "250",
        "--quiet",
    ];
    let one = sim_host(&[&base[..], &["--threads", "1"]].concat());
    let two = sim_host(&[&base[..], &["--threads", "2", "--json"]].concat());
    let three = sim_host(&[&base[..], &["--threads", "3"]].concat());
    assert!(
        one.status.success(),
        "{}",
        String::from_utf8_lossy(&one.stderr)
    );
    assert_eq!(one.stdout, three.stdout);
    assert!(String::from_utf8_lossy(&one.stderr).contains("flights/s"));
    let v: Value = serde_json::from_slice(&two.stdout).unwrap();
    assert_eq!(v["runs"], 8);
    assert!(v["apogee_m"]["mean"].as_f64().unwrap() > 100.0);
    assert!(v["landing_ellipse"]["semi_major_95_m"].as_f64().unwrap() > 0.0);
    // The same experiment with files.
    let o = sim_host(
        &[
            &base[..],
            &["--threads", "2", "--out-dir", dir.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(o.status.success());
    let csv = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    assert_eq!(csv.lines().count(), 9);
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .starts_with("run,mass_kg,water_volume_m3"));
    for (f, size) in [
        ("apogee_histogram", (900, 480)),
        ("landing_distance_histogram", (900, 480)),
        ("landing_ellipse", (760, 760)),
    ] {
        common::assert_chart_png(&dir.join(f), size);
        common::assert_chart_svg(&dir.join(f));
    }
    let svg = std::fs::read_to_string(dir.join("landing_ellipse.svg")).unwrap();
    assert!(
        svg.contains("under the canopy"),
        "the title names the descent"
    );
}

#[test]
fn montecarlo_needs_an_uncertainty_table() {
    let o = sim_host(&[
        "montecarlo",
        "--vehicle",
        "falcon9-ft",
        "--runs",
        "2",
        "--seed",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("preset falcon9-ft: no [uncertainty] table"),
        "{e}"
    );
}
