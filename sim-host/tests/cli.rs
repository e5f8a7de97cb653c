//! The command line, run as a process: `simulate` (summary, `--json`, the CSV log, `--until`,
//! determinism), `atmosphere`, `gravity` and `vehicles`, and how usage and I/O errors look.
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

const BIN: &str = env!("CARGO_BIN_EXE_sim-host");

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("cannot start sim-host")
}

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).expect("output is UTF-8")
}

/// Run, expect success, return stdout.
fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "sim-host {args:?} failed ({:?}):\n{}",
        o.status.code(),
        text(&o.stderr)
    );
    text(&o.stdout)
}

/// Run with `--json`, expect exactly one JSON object on one line of stdout.
fn json(args: &[&str]) -> Value {
    let out = ok(args);
    assert_eq!(
        out.matches('\n').count(),
        1,
        "--json must print one line, got:\n{out}"
    );
    let v: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert!(v.is_object(), "not an object: {out}");
    v
}

/// Run, expect failure with a message on stderr, nothing on stdout and no panic; return stderr.
fn fails(args: &[&str]) -> (i32, String) {
    let o = run(args);
    let err = text(&o.stderr);
    assert!(!o.status.success(), "sim-host {args:?} should fail");
    assert!(
        o.stdout.is_empty(),
        "stdout should be empty: {:?}",
        text(&o.stdout)
    );
    assert!(!err.trim().is_empty(), "no message on stderr");
    assert!(!err.contains("panicked"), "panic: {err}");
    (o.status.code().expect("exit code"), err)
}

/// A unique path in the temp folder (removed by `Tmp`'s drop).
struct Tmp(PathBuf);

impl Tmp {
    fn new(tag: &str) -> Tmp {
        static N: AtomicUsize = AtomicUsize::new(0);
        let p = std::env::temp_dir().join(format!(
            "sim-host-cli-{}-{}-{tag}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&p).unwrap();
        Tmp(p)
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    fn s(&self, name: &str) -> String {
        self.path(name).to_str().unwrap().to_string()
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn num(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("`{k}` is not a number in {v}"))
}

fn event(v: &Value, name: &str) -> Option<f64> {
    v["events"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == name)
        .map(|e| e["t_s"].as_f64().unwrap())
}

struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn read(p: &Path) -> Csv {
        let t = std::fs::read_to_string(p).unwrap();
        let mut lines = t.lines();
        let header = lines
            .next()
            .unwrap()
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        Csv { header, rows }
    }
    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }
    fn f(&self, row: usize, name: &str) -> f64 {
        self.rows[row][self.col(name)].parse().unwrap()
    }
    fn last_t(&self) -> f64 {
        self.f(self.rows.len() - 1, "t_s")
    }
}

// ---------------------------------------------------------------------------------- simulate

#[test]
fn simulate_json_is_one_object_with_the_summary() {
    let v = json(&["simulate", "--vehicle", "elektron-1", "--json"]);
    for k in [
        "apogee_m",
        "apogee_msl_m",
        "apogee_time_s",
        "max_speed_mps",
        "max_accel_mps2",
        "max_specific_force_mps2",
        "burnout_time_s",
        "rail_exit_speed_mps",
    ] {
        assert!(num(&v, k).is_finite(), "`{k}` must be a finite number: {v}");
    }
    // The built-in site is 300 m above the ellipsoid.
    assert!((num(&v, "apogee_msl_m") - num(&v, "apogee_m") - 300.0).abs() < 1e-9);
    assert!(
        num(&v, "apogee_m") > 50.0 && num(&v, "apogee_m") < 1000.0,
        "{v}"
    );
    assert_eq!(v["apogee_reached"], true);
    assert_eq!(v["end_reason"], "impact");
    // Specific force and kinematic acceleration are different quantities (gravity).
    assert!(num(&v, "max_specific_force_mps2") != num(&v, "max_accel_mps2"));
    let events = v["events"].as_array().unwrap();
    let names: Vec<&str> = events.iter().map(|e| e["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "liftoff",
            "rail_exit",
            "water_exhausted",
            "burnout",
            "apogee",
            "deploy",
            "impact"
        ]
    );
    let mut last = f64::NEG_INFINITY;
    for e in events {
        assert_eq!(
            e.as_object().unwrap().len(),
            2,
            "event is {{name, t_s}}: {e}"
        );
        let t = e["t_s"].as_f64().unwrap();
        assert!(t >= last, "events out of order: {v}");
        last = t;
    }
    assert_eq!(event(&v, "apogee"), Some(num(&v, "apogee_time_s")));
    assert_eq!(event(&v, "burnout"), Some(num(&v, "burnout_time_s")));
}

#[test]
fn simulate_text_summary() {
    let out = ok(&["simulate", "--vehicle", "elektron-1"]);
    assert!(out.starts_with("elektron-1 from 300 m MSL"), "{out}");
    for k in ["apogee", "max speed", "rail exit", "burnout", "impact"] {
        assert!(out.contains(k), "no `{k}` in:\n{out}");
    }
    assert!(!out.trim_start().starts_with('{'));
}

#[test]
fn json_is_a_flag_anywhere_and_takes_no_value() {
    let a = ok(&["simulate", "--json", "--until", "1"]);
    let b = ok(&["simulate", "--until", "1", "--json"]);
    assert_eq!(a, b);
    // A value after it is a usage error (exit 2), reported on stderr.
    let (code, err) = fails(&["simulate", "--json", "true", "--until", "1"]);
    assert_eq!(code, 2, "{err}");
    let (code, err) = fails(&["simulate", "--json=false", "--until", "1"]);
    assert_eq!(code, 2, "{err}");
}

/// Every column carries a unit suffix except the quaternion's components, Mach and the mode.
#[test]
fn flight_log_columns_units_and_numbers() {
    let tmp = Tmp::new("log");
    let out = tmp.s("flight.csv");
    ok(&["simulate", "--until", "3", "--out", &out, "--json"]);
    let csv = Csv::read(Path::new(&out));
    let units = [
        "_s", "_m", "_mps", "_mps2", "_deg", "_radps", "_pa", "_k", "_kgpm3", "_n", "_kg", "_kgps",
        "_nm",
    ];
    let unitless = ["q0", "q1", "q2", "q3", "mach", "mode"];
    let mut seen = std::collections::HashSet::new();
    for c in &csv.header {
        assert!(seen.insert(c), "column {c} twice");
        if !unitless.contains(&c.as_str()) {
            assert!(
                units.iter().any(|u| c.ends_with(u)),
                "column `{c}` has no unit suffix"
            );
        }
    }
    // What the issue asks the log to hold.
    for c in [
        "t_s",
        "x_eci_m",
        "y_eci_m",
        "z_eci_m",
        "lat_deg",
        "lon_deg",
        "alt_m",
        "vx_eci_mps",
        "v_north_mps",
        "yaw_ned_deg",
        "pitch_ned_deg",
        "roll_ned_deg",
        "q0",
        "q3",
        "p_radps",
        "q_radps",
        "r_radps",
        "alpha_deg",
        "beta_deg",
        "mach",
        "qbar_pa",
        "thrust_n",
        "mass_kg",
        "f_aero_x_n",
        "f_thrust_z_n",
        "m_aero_y_nm",
        "m_fins_z_nm",
        "fin_a_deg",
        "fin_d_deg",
        "mode",
    ] {
        csv.col(c);
    }
    assert_eq!(csv.header.last().unwrap(), "mode");
    let mode = csv.col("mode");
    for (i, r) in csv.rows.iter().enumerate() {
        assert_eq!(r.len(), csv.header.len(), "row {i} has {} fields", r.len());
        for (j, x) in r.iter().enumerate() {
            if j == mode {
                assert!(["rail", "free", "landed"].contains(&x.as_str()), "mode {x}");
            } else {
                let v: f64 = x
                    .parse()
                    .unwrap_or_else(|_| panic!("row {i} {}: `{x}`", csv.header[j]));
                assert!(v.is_finite(), "row {i} {}: {x}", csv.header[j]);
            }
        }
    }
    // The unit quaternion, and the mode sequence rail -> free.
    for i in 0..csv.rows.len() {
        let n: f64 = ["q0", "q1", "q2", "q3"]
            .iter()
            .map(|c| csv.f(i, c).powi(2))
            .sum();
        assert!((n - 1.0).abs() < 1e-9, "row {i}: |q|^2 = {n}");
    }
    assert_eq!(csv.rows[0][mode], "rail");
    assert_eq!(csv.rows.last().unwrap()[mode], "free");
}

#[test]
fn until_seconds_stops_there_and_rows_follow_the_interval() {
    let tmp = Tmp::new("until3");
    let out = tmp.s("f.csv");
    let v = json(&["simulate", "--until", "3", "--out", &out, "--json"]);
    assert_eq!(num(&v, "flight_time_s"), 3.0);
    assert_eq!(v["end_reason"], "time");
    assert_eq!(v["apogee_reached"], false);
    assert_eq!(event(&v, "apogee"), None);
    assert_eq!(event(&v, "impact"), None);
    let csv = Csv::read(Path::new(&out));
    // 0, 0.01, ..., 3.00: duration / interval + 1 rows.
    assert_eq!(csv.rows.len(), 301);
    assert_eq!(csv.last_t(), 3.0);
    for i in 0..csv.rows.len() {
        assert!((csv.f(i, "t_s") - i as f64 * 0.01).abs() < 1e-9, "row {i}");
    }
    // Another interval and rate.
    let v = json(&[
        "simulate",
        "--until",
        "2.5",
        "--rate-hz",
        "2000",
        "--output-interval-s",
        "0.05",
        "--out",
        &out,
        "--json",
    ]);
    assert_eq!(num(&v, "flight_time_s"), 2.5);
    let csv = Csv::read(Path::new(&out));
    assert_eq!(csv.rows.len(), 51);
    assert!((csv.last_t() - 2.5).abs() < 1e-12);
}

#[test]
fn until_apogee_stops_at_the_apogee_event() {
    let tmp = Tmp::new("apogee");
    let out = tmp.s("f.csv");
    let v = json(&["simulate", "--until", "apogee", "--out", &out, "--json"]);
    let t_apo = event(&v, "apogee").expect("apogee event");
    assert_eq!(
        v["events"].as_array().unwrap().last().unwrap()["name"],
        "apogee"
    );
    assert_eq!(v["end_reason"], "apogee");
    // The run stops at the step that found the apogee (1 ms steps at the default 1 kHz).
    let t_end = num(&v, "flight_time_s");
    assert!(
        t_end >= t_apo && t_end <= t_apo + 1e-3 + 1e-9,
        "{t_end} vs {t_apo}"
    );
    let csv = Csv::read(Path::new(&out));
    assert!((csv.last_t() - t_end).abs() < 1e-9);
    // Rows every 0.01 s, plus the final one at the stop.
    assert_eq!(csv.rows.len(), (t_end / 0.01).floor() as usize + 2);
    // The last row is at (or just past) the top: the vertical speed has just turned.
    let n = csv.rows.len() - 1;
    assert!(csv.f(n, "v_down_mps") >= 0.0 && csv.f(n - 1, "v_down_mps") < 0.0);
    let alt_max = (0..=n).map(|i| csv.f(i, "alt_m")).fold(f64::MIN, f64::max);
    assert!(num(&v, "apogee_msl_m") >= alt_max - 1e-9);
    assert!(num(&v, "apogee_msl_m") - alt_max < 0.01);
    // The same apogee as the full flight: the same steps up to there.
    let full = json(&["simulate", "--json"]);
    assert_eq!(full["apogee_msl_m"], v["apogee_msl_m"]);
    assert_eq!(full["apogee_time_s"], v["apogee_time_s"]);
    assert_eq!(full["max_speed_mps"], v["max_speed_mps"]);
}

#[test]
fn until_impact_ends_landed_on_the_ground() {
    let tmp = Tmp::new("impact");
    let out = tmp.s("f.csv");
    let v = json(&["simulate", "--out", &out, "--json"]);
    let t_imp = event(&v, "impact").expect("impact event");
    assert_eq!(v["impact_time_s"].as_f64(), Some(t_imp));
    let csv = Csv::read(Path::new(&out));
    let n = csv.rows.len() - 1;
    assert_eq!(csv.rows[n][csv.col("mode")], "landed");
    assert!(csv.last_t() >= t_imp && csv.last_t() <= t_imp + 1e-3 + 1e-9);
    assert!(csv.f(n, "alt_m") <= 300.0 && csv.f(n, "alt_m") > 299.0);
}

#[test]
fn same_inputs_same_bits() {
    let tmp = Tmp::new("det");
    let (a, b) = (tmp.s("a.csv"), tmp.s("b.csv"));
    let seq = tmp.s("seq.csv");
    std::fs::write(
        &seq,
        "t_s,fin_a_deg,fin_b_deg,fin_c_deg,fin_d_deg,tvc_pitch_deg,tvc_yaw_deg\n\
         1.0,5,0,-5,0,0,0\n2.0,0,0,0,0,0,0\n",
    )
    .unwrap();
    let args = |out: &str| {
        vec![
            "simulate".to_string(),
            "--sequence".into(),
            seq.clone(),
            "--until".into(),
            "apogee".into(),
            "--out".into(),
            out.into(),
            "--json".into(),
        ]
    };
    let oa = Command::new(BIN).args(args(&a)).output().unwrap();
    let ob = Command::new(BIN).args(args(&b)).output().unwrap();
    assert!(oa.status.success() && ob.status.success());
    assert_eq!(oa.stdout, ob.stdout);
    let (ca, cb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(ca.len() > 10_000);
    assert!(ca == cb, "the two flight logs differ");
    // The sequence moved the canards (so this is not the unsteered flight).
    let csv = Csv::read(Path::new(&a));
    assert!((0..csv.rows.len()).any(|i| csv.f(i, "fin_a_deg") > 4.0));
    let plain = ok(&["simulate", "--until", "apogee", "--json"]);
    assert_ne!(text(&oa.stdout), plain);
}

#[test]
fn adaptive_integrator_agrees_with_rk4() {
    let rk4 = json(&["simulate", "--until", "apogee", "--json"]);
    let dp = json(&[
        "simulate",
        "--until",
        "apogee",
        "--integrator",
        "dopri",
        "--rtol",
        "1e-8",
        "--json",
    ]);
    let rel = |k: &str| (num(&rk4, k) - num(&dp, k)).abs() / num(&rk4, k).abs();
    assert!(rel("apogee_m") < 1e-3, "{rk4}\n{dp}");
    assert!(rel("max_speed_mps") < 1e-3, "{rk4}\n{dp}");
}

#[test]
fn out_to_an_unwritable_path_is_a_clear_error() {
    let tmp = Tmp::new("unwritable");
    let missing = tmp.s("no/such/folder/f.csv");
    let (code, err) = fails(&["simulate", "--until", "1", "--out", &missing, "--json"]);
    assert_eq!(code, 1);
    assert!(
        err.contains(&missing) && err.contains("flight log"),
        "{err}"
    );
    // A folder is not a file.
    let dir = tmp.s("");
    let (_, err) = fails(&["simulate", "--until", "1", "--out", &dir]);
    assert!(err.contains("cannot create"), "{err}");
}

#[test]
fn bad_simulate_options_are_errors() {
    for (args, want) in [
        (vec!["--until", "soon"], "--until"),
        (vec!["--until", "0"], "--until"),
        (vec!["--until", "-3"], "--until"),
        (vec!["--rate-hz", "0"], "--rate-hz"),
        (vec!["--rate-hz", "nan"], "--rate-hz"),
        (vec!["--output-interval-s", "0"], "--output-interval-s"),
        (vec!["--output-interval-s", "-0.1"], "--output-interval-s"),
        (vec!["--integrator", "euler"], "--integrator"),
        (vec!["--integrator", "dopri", "--rtol", "0"], "--rtol"),
        (vec!["--vehicle", "no-such-rocket"], "no-such-rocket"),
        (vec!["--site", "no-such-site"], "no-such-site"),
        (vec!["--sequence", "/no/such/seq.csv"], "/no/such/seq.csv"),
    ] {
        let mut a = vec!["simulate"];
        a.extend(&args);
        a.push("--json");
        let (code, err) = fails(&a);
        assert!(code == 1 || code == 2, "{args:?}: exit {code}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    // A name that is neither a preset nor a file lists the presets.
    let (_, err) = fails(&["simulate", "--vehicle", "no-such-rocket"]);
    assert!(
        err.contains("elektron-1") && err.contains("calisto"),
        "{err}"
    );
}

#[test]
fn built_in_and_file_sites() {
    let tmp = Tmp::new("site");
    // The vehicle's default site, a named site and the same site from a file.
    let cal = json(&[
        "simulate",
        "--vehicle",
        "calisto",
        "--until",
        "apogee",
        "--json",
    ]);
    assert!((num(&cal, "apogee_msl_m") - num(&cal, "apogee_m") - 1400.0).abs() < 1e-9);
    let named = json(&[
        "simulate",
        "--vehicle",
        "calisto",
        "--site",
        "spaceport-america",
        "--until",
        "apogee",
        "--json",
    ]);
    assert_eq!(cal, named);
    let site = tmp.s("site.toml");
    std::fs::write(
        &site,
        "lat_deg = 32.990254\nlon_deg = -106.974998\nalt_m = 1400.0\nrail_length_m = 5.2\n\
         rail_azimuth_deg = 0.0\nrail_elevation_deg = 85.0\ndate = \"2022-06-17\"\n",
    )
    .unwrap();
    let file = json(&[
        "simulate",
        "--vehicle",
        "calisto",
        "--site",
        &site,
        "--until",
        "apogee",
        "--json",
    ]);
    assert_eq!(cal, file);
}

#[test]
fn run_stops_at_the_time_limit_with_a_warning() {
    let o = run(&["simulate", "--until", "5000", "--json"]);
    assert!(o.status.success());
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["end_reason"], "time_limit");
    assert_eq!(num(&v, "flight_time_s"), 3600.0);
    assert!(
        text(&o.stderr).contains("3600 s limit"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn sequence_for_an_actuator_the_vehicle_lacks_is_warned_about() {
    let tmp = Tmp::new("seqwarn");
    let seq = tmp.s("tvc.csv");
    std::fs::write(
        &seq,
        "t_s,fin_a_deg,fin_b_deg,fin_c_deg,fin_d_deg,tvc_pitch_deg,tvc_yaw_deg\n0.5,0,0,0,0,2,0\n",
    )
    .unwrap();
    let o = run(&["simulate", "--sequence", &seq, "--until", "1", "--json"]);
    assert!(o.status.success());
    let err = text(&o.stderr);
    assert!(err.contains("TVC") && err.contains("[tvc]"), "{err}");
}

// -------------------------------------------------------------------------------- atmosphere

#[test]
fn atmosphere_at_sea_level() {
    let v = json(&["atmosphere", "--altitude-m", "0", "--json"]);
    assert!((num(&v, "temperature_k") - 288.15).abs() < 1e-9);
    assert!((num(&v, "pressure_pa") - 101325.0).abs() < 1e-6);
    assert!((num(&v, "density_kgpm3") - 1.225).abs() < 5e-4);
    assert!((num(&v, "speed_of_sound_mps") - 340.29).abs() < 5e-3);
    let t = ok(&["atmosphere", "--altitude-m", "0"]);
    assert!(t.contains("288.15") && t.contains("340.29"), "{t}");
}

#[test]
fn atmosphere_in_the_stratosphere_and_above_86_km() {
    // Table I of the standard: 11 km, 216.65 K, 22632 Pa.
    let v = json(&["atmosphere", "--altitude-m", "11000", "--json"]);
    assert!((num(&v, "temperature_k") - 216.774).abs() < 0.01, "{v}");
    let v = json(&["atmosphere", "--altitude-m", "11019.1", "--json"]);
    assert!((num(&v, "temperature_k") - 216.65).abs() < 0.01, "{v}");
    assert!((num(&v, "pressure_pa") - 22632.0).abs() < 2.0, "{v}");
    let v = json(&["atmosphere", "--altitude-m", "86000", "--json"]);
    assert!(v["speed_of_sound_mps"].is_number());
    for h in ["86001", "90000", "500000"] {
        let v = json(&["atmosphere", "--altitude-m", h, "--json"]);
        assert!(v["speed_of_sound_mps"].is_null(), "{h}: {v}");
        assert!(num(&v, "temperature_k") > 180.0 && num(&v, "pressure_pa") > 0.0);
    }
    let t = ok(&["atmosphere", "--altitude-m", "90000"]);
    assert!(t.contains("not defined"), "{t}");
}

#[test]
fn atmosphere_altitude_range() {
    // Negative altitudes parse (the first layer runs down to -5 km).
    let v = json(&["atmosphere", "--altitude-m", "-1000", "--json"]);
    assert!(num(&v, "temperature_k") > 288.15);
    let (_, err) = fails(&["atmosphere", "--altitude-m", "-6000", "--json"]);
    assert!(err.contains("-5000"), "{err}");
    fails(&["atmosphere", "--altitude-m", "nan"]);
    fails(&["atmosphere", "--altitude-m", "high"]);
    fails(&["atmosphere"]);
}

// ----------------------------------------------------------------------------------- gravity

#[test]
fn gravity_at_the_equator_with_j2_is_nescs_value() {
    // NESC check-cases README: 32.1988102 ft/s^2 at the equator, h = 0, J2 only.
    let v = json(&[
        "gravity",
        "--lat-deg",
        "0",
        "--lon-deg",
        "0",
        "--altitude-m",
        "0",
        "--model",
        "j2",
        "--json",
    ]);
    let want = 32.1988102 * 0.3048;
    assert!((num(&v, "magnitude_mps2") - want).abs() < 1e-6, "{v}");
    assert!((num(&v, "magnitude_mps2") - 9.81420).abs() < 5e-6);
    assert!((num(&v, "down_mps2") - want).abs() < 1e-6);
    assert!(num(&v, "north_mps2").abs() < 1e-12 && num(&v, "east_mps2").abs() < 1e-12);
}

#[test]
fn gravity_southern_and_western_coordinates() {
    let at = |lat: &str, lon: &str, model: &str| {
        json(&[
            "gravity",
            "--lat-deg",
            lat,
            "--lon-deg",
            lon,
            "--altitude-m",
            "1000",
            "--model",
            model,
            "--json",
        ])
    };
    // J2 is symmetric about the equator and the zonal field does not depend on longitude.
    let north = at("45", "10", "j2");
    let south = at("-45", "-10", "j2");
    assert!((num(&north, "down_mps2") - num(&south, "down_mps2")).abs() < 1e-12);
    assert!((num(&north, "north_mps2") + num(&south, "north_mps2")).abs() < 1e-12);
    // Gravitation alone (no centrifugal term) leans toward the equatorial plane less than
    // the ellipsoid normal does: a positive north component in the north.
    assert!(num(&north, "north_mps2") > 0.01 && num(&north, "north_mps2") < 0.03);
    assert!(num(&south, "east_mps2").abs() < 1e-12);
    // J3 (in the default J2-J4) makes the south a little different, by ~1e-5 m/s^2.
    let n4 = at("45", "10", "j2-j4");
    let s4 = at("-45.0", "-10", "j2-j4");
    let dd = num(&n4, "down_mps2") - num(&s4, "down_mps2");
    assert!(dd != 0.0 && dd.abs() < 1e-4, "{n4} {s4}");
    let m = num(&south, "magnitude_mps2");
    let n = num(&south, "north_mps2");
    let d = num(&south, "down_mps2");
    assert!((m - (n * n + d * d).sqrt()).abs() < 1e-12);
    // Spherical: GM / r^2 at the WGS84 equatorial radius.
    let s = json(&[
        "gravity",
        "--lat-deg",
        "0",
        "--lon-deg",
        "0",
        "--altitude-m",
        "0",
        "--model",
        "spherical",
        "--json",
    ]);
    let want = 3.986004418e14 / 6378137.0f64.powi(2);
    assert!((num(&s, "magnitude_mps2") - want).abs() < 1e-6, "{s}");
    let t = ok(&[
        "gravity",
        "--lat-deg",
        "-30.5",
        "--lon-deg",
        "-70",
        "--altitude-m",
        "0",
    ]);
    assert!(t.contains("m/s^2"), "{t}");
}

#[test]
fn gravity_bad_arguments() {
    let base = ["gravity", "--lon-deg", "0", "--altitude-m", "0"];
    for lat in ["91", "-90.5", "nan"] {
        let mut a = base.to_vec();
        a.extend(["--lat-deg", lat]);
        let (_, err) = fails(&a);
        assert!(err.contains("--lat-deg"), "{err}");
    }
    let mut a = base.to_vec();
    a.extend(["--lat-deg", "0", "--model", "j7"]);
    let (_, err) = fails(&a);
    assert!(err.contains("--model"), "{err}");
    // The Earth's centre.
    let (_, err) = fails(&[
        "gravity",
        "--lat-deg",
        "0",
        "--lon-deg",
        "0",
        "--altitude-m",
        "-6378137",
        "--json",
    ]);
    assert!(err.contains("not defined"), "{err}");
}

// ---------------------------------------------------------------------------------- vehicles

const PRESETS: &[&str] = &["elektron-1", "elektron-1-thesis", "falcon9-ft", "calisto"];

#[test]
fn vehicles_lists_the_presets() {
    let out = ok(&["vehicles"]);
    let names: Vec<&str> = out
        .lines()
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    assert_eq!(names, PRESETS);
    let v = json(&["vehicles", "--json"]);
    let names: Vec<&str> = v["vehicles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, PRESETS);
}

#[test]
fn vehicles_show_prints_the_toml() {
    for name in PRESETS {
        let t = ok(&["vehicles", "show", name]);
        let v: toml::Value = toml::from_str(&t).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(v["name"].as_str(), Some(*name));
        assert!(v.get("structure").is_some() && v.get("propulsion").is_some());
    }
    let (_, err) = fails(&["vehicles", "show", "saturn-v"]);
    assert!(
        err.contains("saturn-v") && err.contains("elektron-1"),
        "{err}"
    );
}

/// `vehicles show NAME > FILE; simulate --vehicle FILE` flies exactly the preset.
#[test]
fn shown_toml_flies_like_the_preset() {
    let tmp = Tmp::new("show");
    for (name, until) in [
        ("elektron-1", "impact"),
        ("elektron-1-thesis", "impact"),
        ("falcon9-ft", "20"),
    ] {
        let file = tmp.s(&format!("{name}.toml"));
        std::fs::write(&file, ok(&["vehicles", "show", name])).unwrap();
        let a = ok(&["simulate", "--vehicle", name, "--until", until, "--json"]);
        let b = ok(&["simulate", "--vehicle", &file, "--until", until, "--json"]);
        assert_eq!(a, b, "{name}");
    }
}

/// A preset that reads data files: `--out-dir` writes them next to the TOML.
#[test]
fn shown_preset_with_data_files_flies_like_the_preset() {
    let tmp = Tmp::new("showdata");
    let dir = tmp.s("calisto");
    let listed = ok(&["vehicles", "show", "calisto", "--out-dir", &dir]);
    let toml_path = Path::new(&dir).join("calisto.toml");
    assert!(
        listed.lines().any(|l| Path::new(l) == toml_path),
        "{listed}"
    );
    assert_eq!(
        std::fs::read_to_string(&toml_path).unwrap(),
        ok(&["vehicles", "show", "calisto"])
    );
    for f in [
        "data/calisto/Cesaroni_M1670.eng",
        "data/calisto/powerOnDragCurve.csv",
        "data/calisto/powerOffDragCurve.csv",
    ] {
        let want = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("presets")
                .join(f),
        )
        .unwrap();
        assert_eq!(
            std::fs::read_to_string(Path::new(&dir).join(f)).unwrap(),
            want,
            "{f}"
        );
    }
    let a = ok(&["simulate", "--vehicle", "calisto", "--json"]);
    let b = ok(&[
        "simulate",
        "--vehicle",
        toml_path.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(a, b);
    // The plain `show` says which files the TOML needs, on stderr.
    let o = run(&["vehicles", "show", "calisto"]);
    assert!(text(&o.stderr).contains("--out-dir"));
    // Without them the flight names the missing file.
    let bare = tmp.s("bare.toml");
    std::fs::write(&bare, text(&o.stdout)).unwrap();
    let (_, err) = fails(&["simulate", "--vehicle", &bare, "--json"]);
    assert!(
        err.contains("bare.toml") && err.contains("eng_file") && err.contains("Cesaroni_M1670.eng"),
        "{err}"
    );
}

#[test]
fn synth_writes_a_log_and_a_separate_truth_deterministically() {
    let d = Tmp::new("synth");
    let args = |out: &str, truth: &str| {
        vec![
            "synth".to_string(),
            "--vehicle".into(),
            "elektron-1-thesis".into(),
            "--effect".into(),
            "wind:north_mps=2".into(),
            "--effect".into(),
            "thrust_curve".into(),
            "--seed".into(),
            "7".into(),
            "--accel-start-s".into(),
            "1".into(),
            "--duration-s".into(),
            "3".into(),
            "--physics-rate-hz".into(),
            "2000".into(),
            "--out".into(),
            d.s(out),
            "--truth".into(),
            d.s(truth),
            "--json".into(),
        ]
    };
    let a: Vec<String> = args("a.csv", "a.json");
    let v = json(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(v["effects"], serde_json::json!(["wind", "thrust_curve"]));
    let b: Vec<String> = args("b.csv", "b.json");
    ok(&b.iter().map(String::as_str).collect::<Vec<_>>());
    let log = std::fs::read_to_string(d.path("a.csv")).unwrap();
    assert_eq!(log, std::fs::read_to_string(d.path("b.csv")).unwrap());
    assert!(log.starts_with("# lat_deg="));
    assert!(log.contains(
        "\nt_s,ax_mps2,ay_mps2,az_mps2,gx_radps,gy_radps,gz_radps,mx_ut,my_ut,mz_ut,p_pa\n"
    ));
    // The log never carries the truth; the truth has every parameter, given and drawn.
    assert!(!log.contains("wind") && !log.contains("seed"));
    let t: Value =
        serde_json::from_str(&std::fs::read_to_string(d.path("a.json")).unwrap()).unwrap();
    assert_eq!(t["seed"], 7);
    assert_eq!(t["effects"][0]["name"], "wind");
    assert_eq!(t["effects"][0]["params"]["north_mps"], 2.0);
    assert!(t["effects"][0]["params"]["w20_mps"].as_f64().unwrap() > 0.0);
    assert_eq!(t["accel_start_s"], 1.0);
    assert!(t["time_offset_s"].as_f64().unwrap() > 2.0);
}

#[test]
fn synth_errors_name_the_effect_and_the_key() {
    let d = Tmp::new("synth-err");
    let (out, truth) = (d.s("f.csv"), d.s("t.json"));
    let base = [
        "synth",
        "--vehicle",
        "elektron-1",
        "--out",
        &out,
        "--truth",
        &truth,
    ];
    let with = |e: &str| {
        let mut a = base.to_vec();
        a.extend(["--effect", e]);
        fails(&a)
    };
    let (c, e) = with("gusts");
    assert_eq!(c, 1);
    assert!(
        e.contains("unknown effect `gusts`") && e.contains("rail_friction"),
        "{e}"
    );
    let (_, e) = with("drag:factor=2");
    assert!(
        e.contains("drag") && e.contains("`factor`") && e.contains("scale"),
        "{e}"
    );
    let (_, e) = with("cg_offset:y_m=x");
    assert!(
        e.contains("cg_offset") && e.contains("y_m") && e.contains("not a number"),
        "{e}"
    );
    let (_, e) = fails(&[
        "synth",
        "--vehicle",
        "no-such.toml",
        "--out",
        &out,
        "--truth",
        &truth,
    ]);
    assert!(e.contains("no-such.toml"), "{e}");
    let (c, _) = fails(&["synth", "--vehicle", "elektron-1", "--out", &out]);
    assert_eq!(c, 2, "a missing --truth is a usage error");
    assert!(!d.path("f.csv").exists());
}

#[test]
fn diagnose_reads_a_synthetic_log_and_prints_the_documented_json() {
    let d = Tmp::new("diagnose");
    let (log, truth) = (d.s("f.csv"), d.s("t.json"));
    ok(&[
        "synth",
        "--vehicle",
        "elektron-1",
        "--effect",
        "drag:scale=1.3",
        "--seed",
        "3",
        "--out",
        &log,
        "--truth",
        &truth,
    ]);
    let plots = d.s("plots");
    let v = json(&[
        "diagnose",
        "--log",
        &log,
        "--vehicle",
        "elektron-1",
        "--json",
        "--out-dir",
        &plots,
    ]);
    for k in [
        "launch_time_s",
        "gaps",
        "where",
        "effects",
        "selected",
        "shrinkage_pct",
        "held_out",
        "indistinguishable",
    ] {
        assert!(v.get(k).is_some(), "missing {k}: {v}");
    }
    assert_eq!(v["selected"][0], "drag", "{}", v["selected"]);
    assert!(v["effects"][0]["delta_bic"].as_f64().unwrap() > 20.0);
    assert!(std::path::Path::new(&plots)
        .join("residuals_ax_mps2.svg")
        .exists());
    let csv = std::fs::read_to_string(std::path::Path::new(&plots).join("residuals.csv")).unwrap();
    assert!(csv.starts_with("channel,t_since_launch_s,phase,residual_before,residual_after"));
}

#[test]
fn diagnose_names_the_line_of_a_broken_log() {
    let d = Tmp::new("diagnose-bad");
    let log = d.s("bad.csv");
    std::fs::write(
        &log,
        "t_s,ax_mps2,ay_mps2,az_mps2\n0,9.8,0,0\n0.01,abc,0,0\n",
    )
    .unwrap();
    let (code, err) = fails(&["diagnose", "--log", &log]);
    assert_eq!(code, 1);
    assert!(
        err.contains("bad.csv:3") && err.contains("ax_mps2"),
        "{err}"
    );
}
