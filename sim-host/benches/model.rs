//! Performance benchmarks of the flight model (the figures are in BENCHMARKS.md).
//!
//! `cargo bench -p sim-host --bench model` runs these Criterion groups and then a report:
//!
//! - `elektron-1`: one RK4 step of the ELEKTRON I water rocket mid-burn (t = 0.5 s, free
//!   flight, water phase, canards deflected so the fin model runs): `rk4_step` around
//!   `Model::derivative` (the "one RK4 step"), `flight_step_rk4` (`Flight::step_rk4`:
//!   adds the actuators, the events and one more derivative evaluation), and `derivative`
//!   (one `Model::derivative`, for scale). `elektron-1+wind`: the same on a copy of the
//!   default site with a wind profile, so the wind model runs too (the preset site is calm).
//! - `calisto-to-apogee`: RocketPy's example rocket flown from its rail to apogee with
//!   adaptive Dormand-Prince at RocketPy's rtol 1e-6 (default step bound 0.1 s, and
//!   unbounded like RocketPy's), at rtol 1e-7 (about RocketPy's accuracy at 1e-6), and with
//!   fixed-step RK4 at 1 kHz.
//! - `fit-flight`: one flight of the gap diagnosis' fitted model (`gap::predict`), with the
//!   fitting step schedule and with the fine one it replaced.
//! - the report (bench mode only, not Criterion): the same flights timed one by one (median
//!   of individual flights, as `bench/rocketpy/calisto.py` times RocketPy), the apogees of a
//!   tolerance and step-rate sweep against the converged reference, the step counts, and a
//!   check of the pad hold. It prints a table and, when the environment variable
//!   `SIM_BENCH_REPORT` names a file, writes it there as JSON (for `bench/peer-bench.sh`).
//!   `SIM_BENCH_NO_REPORT=1` skips it. `SIM_BENCH_PEER_STDIO=1` runs none of this but serves
//!   timings on stdin/stdout for the interleaved comparison (`serve_peer`).
//!
//! `cargo test --workspace` does not build this file (benches are not test targets by
//! default). Under `cargo test --benches` or `--all-targets` Criterion runs every body once
//! (well under a second in all) and the report is skipped.
use criterion::{BatchSize, Criterion, SamplingMode};
use serde_json::json;
use sim_host::model::dynamics::{Inputs, Mode, Model};
use sim_host::model::integrate::{rk4_step, Tolerance};
use sim_host::model::propulsion::Phase;
use sim_host::model::sequence::Commands;
use sim_host::model::sim::{fly, EventKind, Flight, FlyOptions, Integrator, SiteConfig, Until};
use sim_host::model::vehicle::Vehicle;
use sim_host::model::wind::WindConfig;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// RK4 step of the real-time loop (1 kHz).
const H_S: f64 = 1e-3;
/// Where the ELEKTRON I step is taken: free flight, water phase (water runs out at ~0.9 s).
const T_MID_BURN_S: f64 = 0.5;

/// Canard commands for the step benchmarks: all four deflected, different angles.
fn fin_commands() -> Commands {
    Commands {
        fin_rad: [4.0f64, -3.0, 2.0, -5.0].map(f64::to_radians),
        tvc_pitch_rad: 0.0,
        tvc_yaw_rad: 0.0,
    }
}

/// ELEKTRON I from its default site (optionally with a wind profile), stepped at 1 kHz with
/// the canards commanded to `fin_commands()` until t = 0.5 s.
fn elektron_mid_burn(wind: bool) -> Flight {
    let v = Vehicle::load("elektron-1").expect("elektron-1 preset");
    let mut site =
        SiteConfig::load(v.default_site.as_deref().unwrap_or("default")).expect("site preset");
    if wind {
        site.wind = WindConfig::Profile {
            points: vec![
                [site.alt_m, 2.0, 1.0, 0.0],
                [site.alt_m + 50.0, 4.0, 2.5, 0.0],
                [site.alt_m + 200.0, 6.0, 3.0, 0.0],
            ],
        };
    }
    let model = site.model(v).expect("model");
    let mut f = Flight::on_rail(model, &site);
    let cmd = fin_commands();
    let n = (T_MID_BURN_S / H_S).round() as u64;
    for k in 1..=n {
        f.step_rk4(H_S, &cmd);
        f.t_s = k as f64 * H_S;
    }
    assert_eq!(
        f.mode,
        Mode::Free,
        "elektron-1 should be off the rail at 0.5 s"
    );
    assert_eq!(
        f.loads.phase,
        Some(Phase::WaterPhase),
        "elektron-1 should still expel water at 0.5 s"
    );
    assert!(
        f.inputs.fin_delta_rad.iter().all(|d| d.abs() > 1e-3),
        "canards should be deflected: {:?}",
        f.inputs.fin_delta_rad
    );
    f
}

fn bench_step(c: &mut Criterion) {
    for (label, wind) in [("elektron-1", false), ("elektron-1+wind", true)] {
        let flight = elektron_mid_burn(wind);
        let (model, t0, x0, u): (_, f64, _, Inputs) =
            (&flight.model, flight.t_s, flight.x, flight.inputs);
        let mut g = c.benchmark_group(label);
        g.bench_function("derivative", |b| {
            b.iter(|| model.derivative(black_box(t0), black_box(&x0), Mode::Free, black_box(&u)))
        });
        g.bench_function("rk4_step", |b| {
            let mut f = |t: f64, x: &_| model.derivative(t, x, Mode::Free, &u).0;
            b.iter(|| rk4_step(&mut f, black_box(t0), black_box(&x0), black_box(H_S)))
        });
        g.bench_function("rk4_step_as_flown", |b| {
            // The RK4 step as `Flight::step_rk4` takes it: the first stage with the loads
            // (kept), the three inner ones by `stage_derivative` (the same state derivative
            // without latitude, longitude, alpha and beta). The state it returns is the
            // `rk4_step` group's, bit for bit.
            b.iter(|| {
                let mut first = None;
                let mut f = |t: f64, x: &_| {
                    if first.is_none() {
                        let (d, l) = model.derivative(t, x, Mode::Free, &u);
                        first = Some(l);
                        d
                    } else {
                        model.stage_derivative(t, x, Mode::Free, &u)
                    }
                };
                let x1 = rk4_step(&mut f, black_box(t0), black_box(&x0), black_box(H_S));
                black_box(first);
                x1
            })
        });
        g.bench_function("flight_step_rk4", |b| {
            // Step the same flight from the same state each time: restore the public state
            // (a copy of about 30 numbers, included in the time), then step. No event fires
            // between 0.5 and 0.501 s, so the private bookkeeping is unchanged too.
            let mut f = flight.clone();
            let (a0, loads0, cmd) = (flight.actuators, flight.loads, fin_commands());
            b.iter(|| {
                f.t_s = t0;
                f.x = x0;
                f.actuators = a0;
                f.loads = loads0;
                f.step_rk4(black_box(H_S), black_box(&cmd));
                black_box(&f.x);
            })
        });
        g.finish();
    }
}

/// Calisto at its default site (Spaceport America), ready to fly: (model, site).
fn calisto() -> (Model, SiteConfig) {
    let v = Vehicle::load("calisto").expect("calisto preset");
    let site = SiteConfig::load(v.default_site.as_deref().unwrap_or("default")).expect("site");
    (site.model(v).expect("model"), site)
}

/// Dormand-Prince at `rtol` and one `atol` for every state, the default step bounds
/// (h_max 0.1 s) unless `h_max_s` is given.
fn dopri(rtol: f64, atol: f64, h_max_s: Option<f64>) -> Integrator {
    let d = Tolerance::default();
    Integrator::DormandPrince(Tolerance {
        rtol,
        atol,
        h_max_s: h_max_s.unwrap_or(d.h_max_s),
        ..d
    })
}

/// The flight compared with RocketPy at its default tolerance (rtol 1e-6).
///
/// RocketPy's atol is per state: 1e-3 on positions (m), velocities (m/s) and body rates
/// (rad/s), 1e-6 on the quaternion. Ours is one number for every state, applied to the
/// position's displacement from the start (`integrate.rs`); 1e-6 is RocketPy's quaternion
/// value and 1000 times tighter than its others, so no state is controlled more loosely than
/// in RocketPy. The step bound stays at our default 0.1 s (RocketPy's is unbounded; the
/// report shows that variant too).
fn peer_dopri() -> Integrator {
    dopri(1e-6, 1e-6, None)
}

const RK4_1KHZ: Integrator = Integrator::Rk4 { rate_hz: 1000.0 };

fn opts(integrator: Integrator) -> FlyOptions {
    FlyOptions {
        integrator,
        until: Until::Apogee,
        // One record at the start and one at apogee: no output work in the timing.
        output_interval_s: 1e9,
        ..Default::default()
    }
}

/// Build the flight on the rail (the counterpart of RocketPy's `Flight(...)`, whose time
/// includes its construction) and fly it to apogee. The model is built beforehand, as
/// `calisto.py` builds the rocket and the motor outside its timing.
fn fly_to_apogee(model: Model, site: &SiteConfig, o: &FlyOptions) -> Flight {
    let f = Flight::on_rail(model, site);
    fly(f, o, &mut |_| Commands::default(), &mut |_| {})
}

/// The timed flights: (name, integrator, Criterion samples, Criterion seconds, report flights).
/// `dopri_rtol1e-7` is there for a comparison at equal accuracy: its apogee error is about
/// RocketPy's own at rtol 1e-6 (BENCHMARKS.md).
fn timed_cases() -> [(&'static str, Integrator, usize, u64, usize); 4] {
    [
        ("dopri_rtol1e-6", peer_dopri(), 50, 5, 201),
        ("dopri_rtol1e-7", dopri(1e-7, 1e-7, None), 50, 5, 201),
        (
            "dopri_rtol1e-6_hmax_inf",
            dopri(1e-6, 1e-6, Some(f64::INFINITY)),
            50,
            5,
            201,
        ),
        ("rk4_1khz", RK4_1KHZ, 20, 10, 21),
    ]
}

fn bench_flight(c: &mut Criterion) {
    let (model, site) = calisto();
    let mut g = c.benchmark_group("calisto-to-apogee");
    g.sampling_mode(SamplingMode::Flat);
    for (name, integ, samples, secs, _) in timed_cases() {
        let o = opts(integ);
        g.sample_size(samples);
        g.measurement_time(Duration::from_secs(secs));
        g.bench_function(name, |b| {
            b.iter_batched(
                || model.clone(),
                |m| fly_to_apogee(m, &site, &o),
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

/// One flight of the diagnosis' fitted model (`gap::predict::fly_truths_scheduled`): the
/// bench's ELEKTRON I on its 85-deg rail to apogee + 1.5 s at 250 Hz, with the fitting step
/// schedule and with the fine one it replaced.
fn bench_fit_flight(c: &mut Criterion) {
    use sim_host::gap::predict::{fly_truths_scheduled, StepSchedule};
    let sc = sim_host::gap::bench::bench_scenario().expect("bench scenario");
    let vehicle = sc.build_vehicle().expect("bench vehicle");
    let mut g = c.benchmark_group("fit-flight");
    g.sample_size(30);
    for (name, sch) in [
        ("fitting", StepSchedule::FITTING),
        ("fine", StepSchedule::FINE),
    ] {
        g.bench_function(name, |b| {
            b.iter_batched(
                || vehicle.clone(),
                |v| fly_truths_scheduled(v, &sc.site, &sc.sensors, 250.0, 7.6, sch),
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

/// What one flight to apogee gave.
struct Outcome {
    apogee_agl_m: f64,
    apogee_t_s: f64,
    liftoff_t_s: f64,
    rail_exit_t_s: f64,
    rail_exit_speed_mps: f64,
    steps: u64,
    /// Lowest vertical speed while on the rail: it should be 0 on the pad (to roundoff),
    /// a negative value means the vehicle sank through the pad before lift-off.
    rail_min_vz_mps: f64,
}

/// Fly to apogee counting the steps: the loop of `fly` with no output interval, checked
/// against `fly` itself.
fn fly_counting(model: &Model, site: &SiteConfig, i: Integrator) -> Outcome {
    let mut f = Flight::on_rail(model.clone(), site);
    let cmd = Commands::default();
    let (mut steps, mut vz_min) = (0u64, 0.0f64);
    let done = |f: &Flight| f.event_time(EventKind::Apogee).is_some() || f.finished();
    let stop_t = opts(i).max_time_s;
    while f.t_s < stop_t - 1e-12 && !done(&f) {
        match i {
            Integrator::Rk4 { rate_hz } => {
                let h = 1.0 / rate_hz;
                f.step_rk4(h, &cmd);
                f.t_s = (steps + 1) as f64 * h; // as `fly` keeps its clock
            }
            Integrator::DormandPrince(t) => {
                f.step_adaptive(t, stop_t - f.t_s, &cmd);
            }
        }
        steps += 1;
        if f.mode == Mode::Rail {
            vz_min = vz_min.min(-f.loads.v_ned_mps.z);
        }
    }
    let full = fly_to_apogee(model.clone(), site, &opts(i));
    assert_eq!(
        full.stats.apogee_msl_m, f.stats.apogee_msl_m,
        "the counting loop should fly exactly as fly() does"
    );
    let ev = |k| f.event_time(k).unwrap_or(f64::NAN);
    Outcome {
        apogee_agl_m: f.stats.apogee_msl_m - site.alt_m,
        apogee_t_s: ev(EventKind::Apogee),
        liftoff_t_s: ev(EventKind::Liftoff),
        rail_exit_t_s: ev(EventKind::RailExit),
        rail_exit_speed_mps: f.stats.rail_exit_speed_mps,
        steps,
        rail_min_vz_mps: vz_min,
    }
}

/// CPU time this thread has run (`clock_gettime(CLOCK_THREAD_CPUTIME_ID)`, ns resolution), on
/// 64-bit Linux; `None` elsewhere. If it tracks the wall clock, a slow run was a slow CPU
/// (e.g. a busy VM host), not the thread waiting for one.
#[cfg(all(target_os = "linux", target_pointer_width = "64"))]
fn thread_cpu_s() -> Option<f64> {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    extern "C" {
        fn clock_gettime(clock_id: i32, tp: *mut Timespec) -> i32;
    }
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut ts = Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: glibc's clock_gettime with a valid clock id writes one timespec (two 64-bit
    // integers on 64-bit Linux) to the pointer it is given.
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

#[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
fn thread_cpu_s() -> Option<f64> {
    None
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Wall and CPU times of individual flights to apogee, in seconds.
struct Timings {
    wall_s: Vec<f64>,
    cpu_s: Option<Vec<f64>>,
}

/// Time `n` individual flights to apogee.
fn time_flights(model: &Model, site: &SiteConfig, i: Integrator, n: usize) -> Timings {
    let o = opts(i);
    for _ in 0..n.div_ceil(10) {
        black_box(fly_to_apogee(model.clone(), site, &o)); // warm-up
    }
    let (mut wall, mut cpu) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        let m = model.clone();
        let c0 = thread_cpu_s();
        let t0 = Instant::now();
        let f = fly_to_apogee(m, site, &o);
        let dt = t0.elapsed().as_secs_f64();
        let c1 = thread_cpu_s();
        wall.push(dt);
        if let (Some(a), Some(b)) = (c0, c1) {
            cpu.push(b - a);
        }
        black_box(&f);
    }
    let cpu_s = (cpu.len() == n).then_some(cpu);
    Timings {
        wall_s: wall,
        cpu_s,
    }
}

/// The reference apogee: Dormand-Prince at rtol = atol = 1e-12, checked against 1e-11 (the
/// report prints the difference). Before the pad fix of c673e36 the vehicle crept down the
/// rail at 1e-12 and the two differed by 17 mm; `rail_min_vz_mps` would show that again.
const REFERENCE: &str = "dopri_rtol1e-12";
/// The tolerance the reference is checked against.
const REFERENCE_CHECK: &str = "dopri_rtol1e-11";

/// The peer report: individual-flight timings, apogees, convergence, step counts.
fn report() {
    let (model, site) = calisto();
    println!("\n== calisto to apogee: report (individual flights, median)");
    let mut timings = serde_json::Map::new();
    for (name, integ, _, _, n) in timed_cases() {
        let t = time_flights(&model, &site, integ, n);
        let w = &t.wall_s;
        let (med, lo, hi) = (
            median(w),
            w.iter().copied().fold(f64::INFINITY, f64::min),
            w.iter().copied().fold(0.0, f64::max),
        );
        let cpu_med = t.cpu_s.as_deref().map(median);
        println!(
            "  {name:<24} median {:9.3} ms  (min {:.3}, max {:.3}, n = {n}; CPU time median {})  \
             {:.0} flights/s",
            med * 1e3,
            lo * 1e3,
            hi * 1e3,
            cpu_med.map_or("-".into(), |c| format!("{:.3} ms", c * 1e3)),
            1.0 / med
        );
        timings.insert(
            name.into(),
            json!({"median_s": med, "min_s": lo, "max_s": hi, "n": n,
                   "flights_per_s": 1.0 / med, "all_s": w,
                   "cpu_median_s": cpu_med, "cpu_all_s": t.cpu_s}),
        );
    }
    let mut cases: Vec<(String, Integrator)> = vec![
        ("dopri_rtol1e-6".into(), peer_dopri()),
        (
            "dopri_rtol1e-6_hmax_inf".into(),
            dopri(1e-6, 1e-6, Some(f64::INFINITY)),
        ),
        ("dopri_rtol1e-6_atol1e-3".into(), dopri(1e-6, 1e-3, None)),
        ("dopri_rtol1e-6_atol1e-9".into(), dopri(1e-6, 1e-9, None)),
    ];
    for e in 7..=13 {
        let r = 10f64.powi(-e);
        cases.push((format!("dopri_rtol1e-{e}"), dopri(r, r, None)));
    }
    for hz in [100u32, 250, 500, 1000, 2000, 4000, 8000] {
        let rate_hz = f64::from(hz);
        let name = if hz % 1000 == 0 {
            format!("rk4_{}khz", hz / 1000)
        } else {
            format!("rk4_{hz}hz")
        };
        cases.push((name, Integrator::Rk4 { rate_hz }));
    }
    let outcomes: Vec<(String, Outcome)> = cases
        .into_iter()
        .map(|(n, i)| {
            let o = fly_counting(&model, &site, i);
            (n, o)
        })
        .collect();
    let apogee_of = |name: &str| {
        outcomes
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, o)| o.apogee_agl_m)
            .expect("reference case")
    };
    let reference = apogee_of(REFERENCE);
    let convergence_m = apogee_of(REFERENCE_CHECK) - reference;
    println!(
        "  apogee above the site; reference: {REFERENCE} ({REFERENCE_CHECK} differs by \
         {convergence_m:+.2e} m); min v_z on the rail < 0: the vehicle sank"
    );
    let mut flights = serde_json::Map::new();
    for (n, o) in &outcomes {
        let d = o.apogee_agl_m - reference;
        println!(
            "  {n:<24} {:10.4} m at {:7.4} s  {:+8.4} m  {:6} steps  \
             lift-off {:.5} s  rail exit {:.5} s {:.4} m/s  min v_z on rail {:+.1e} m/s",
            o.apogee_agl_m,
            o.apogee_t_s,
            d,
            o.steps,
            o.liftoff_t_s,
            o.rail_exit_t_s,
            o.rail_exit_speed_mps,
            o.rail_min_vz_mps
        );
        flights.insert(
            n.clone(),
            json!({"apogee_agl_m": o.apogee_agl_m, "apogee_t_s": o.apogee_t_s,
                   "minus_reference_m": d, "steps": o.steps,
                   "liftoff_t_s": o.liftoff_t_s, "rail_exit_t_s": o.rail_exit_t_s,
                   "rail_exit_speed_mps": o.rail_exit_speed_mps,
                   "rail_min_vz_mps": o.rail_min_vz_mps}),
        );
    }
    let out = json!({
        "reference": REFERENCE,
        "reference_apogee_agl_m": reference,
        "reference_check": REFERENCE_CHECK,
        "reference_check_minus_reference_m": convergence_m,
        "site_alt_m": site.alt_m,
        "timings": timings,
        "flights": flights,
    });
    if let Ok(path) = std::env::var("SIM_BENCH_REPORT") {
        std::fs::write(&path, serde_json::to_string_pretty(&out).unwrap() + "\n")
            .unwrap_or_else(|e| panic!("cannot write {path}: {e}"));
        println!("  written to {path}");
    }
}

/// `SIM_BENCH_PEER_STDIO=1`: the Rust half of `bench/peer-bench.sh`'s interleaved comparison.
/// For each line `n` on stdin, time n flights of each timed case (a tenth of that, at least
/// one, for RK4) and print one JSON line of their medians; stop at end of input. Interleaving
/// single RocketPy flights with these batches puts both under the same machine speed, which
/// on a shared VM drifts by tens of percent within a minute.
fn serve_peer() {
    use std::io::{BufRead, Write};
    let (model, site) = calisto();
    let stdin = std::io::stdin();
    let mut stdout = std::io::stdout();
    for line in stdin.lock().lines() {
        let n: usize = match line.ok().and_then(|l| l.trim().parse().ok()) {
            Some(n) if n > 0 => n,
            _ => break,
        };
        let mut out = serde_json::Map::new();
        for (name, integ, _, _, n_report) in timed_cases() {
            let k = if n_report < 100 { (n / 10).max(1) } else { n };
            let t = time_flights(&model, &site, integ, k);
            out.insert(name.into(), json!({"median_s": median(&t.wall_s), "n": k}));
        }
        writeln!(stdout, "{}", serde_json::Value::Object(out)).expect("stdout");
        stdout.flush().expect("stdout");
    }
}

fn main() {
    if std::env::var_os("SIM_BENCH_PEER_STDIO").is_some() {
        serve_peer();
        return;
    }
    // The same reading of the arguments as Criterion's: `cargo bench` passes --bench,
    // `cargo test --benches` does not (and Criterion then runs each body once).
    let args: Vec<String> = std::env::args().collect();
    let has = |a: &str| args.iter().any(|x| x == a);
    let bench_mode = has("--bench") && !has("--test") && !has("--list") && !has("--profile-time");
    let mut c = Criterion::default().configure_from_args();
    bench_step(&mut c);
    bench_flight(&mut c);
    bench_fit_flight(&mut c);
    c.final_summary();
    if bench_mode && std::env::var_os("SIM_BENCH_NO_REPORT").is_none() {
        report();
    }
}
