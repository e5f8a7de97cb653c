//! Synthetic recorded flights: a flight log in the documented CSV format (docs/flight-log.md
//! / the format) with chosen or drawn effects and full sensor errors, and the truth
//! (what was drawn) kept apart for the benchmark.
//!
//! The generator is deliberately finer than the model the diagnosis fits: RK4 at 5 kHz (the
//! fit flies 1 kHz), Dryden turbulence realisations whenever the wind effect is present, a
//! second-order Butterworth anti-alias filter on the IMU's truth before it is sampled, and the
//! vehicle's own water model (the thermodynamic, polytropic one when the vehicle or the
//! `thrust_curve` effect has it).
//!
//! Timeline: flight time t = 0 is ignition. The log starts `pad_s` before it with the rocket
//! at rest on the pad; the log's `t_s` is the logger's clock, `t_s = t + time_offset_s`
//! (a random offset in every flight: loggers never start at launch). The accelerometer may
//! start late (`accel_start_s`, in flight time: the thesis' started 1 s after launch), which
//! leaves a gap at the start of its stream. The log runs to `after_landing_s` past the ground
//! contact, or to `max_duration_s` of flight time.
use super::effects::{Effect, EffectName, EffectSpec, Scenario};
use crate::model::dynamics::{Mode, State};
use crate::model::frames::{dcm_b_to_ref_from_quat, dcm_eci_to_ecf, quat_from_dcm_b_to_ref};
use crate::model::sequence::Commands;
use crate::model::sim::{EventKind, Flight};
use crate::sensors::{SensorSetup, Sensors, SensorsConfig, Truth};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The log's column header (the format).
pub const HEADER: &str =
    "t_s,ax_mps2,ay_mps2,az_mps2,gx_radps,gy_radps,gz_radps,mx_ut,my_ut,mz_ut,p_pa";

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthSpec {
    /// The nominal scenario (vehicle, site, sensors) the effects are applied to.
    pub scenario: Scenario,
    /// Names for the truth file.
    pub vehicle_label: String,
    pub site_label: String,
    pub effects: Vec<EffectSpec>,
    pub seed: u64,
    /// Seconds at rest on the pad before ignition.
    pub pad_s: f64,
    /// Flight time of the accelerometer's first sample (None: with the log).
    pub accel_start_s: Option<f64>,
    pub physics_rate_hz: f64,
    /// Anti-alias low-pass cut-off on the IMU truth (None: a quarter of the faster IMU rate).
    pub anti_alias_hz: Option<f64>,
    /// Logger clock offset of ignition (None: pad_s + U(1, 60) s drawn from the seed).
    pub clock_offset_s: Option<f64>,
    /// Draw the residual errors of calibrated sensors (bias, scale, misalignment).
    pub sensor_errors: bool,
    pub after_landing_s: f64,
    pub max_duration_s: f64,
}

impl SynthSpec {
    /// Defaults: 2 s on the pad, 5 kHz, sensor errors drawn, to 1 s after landing (at most
    /// 120 s).
    pub fn new(scenario: Scenario, vehicle_label: &str, site_label: &str, seed: u64) -> Self {
        SynthSpec {
            scenario,
            vehicle_label: vehicle_label.to_string(),
            site_label: site_label.to_string(),
            effects: Vec::new(),
            seed,
            pad_s: 2.0,
            accel_start_s: None,
            physics_rate_hz: 5000.0,
            anti_alias_hz: None,
            clock_offset_s: None,
            sensor_errors: true,
            after_landing_s: 1.0,
            max_duration_s: 120.0,
        }
    }
}

/// The residual errors drawn for calibrated sensors (before the effects add theirs).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorErrors {
    pub accel_bias_mps2: [f64; 3],
    pub accel_scale: [f64; 3],
    pub accel_misalignment_rad: [f64; 3],
    pub gyro_bias_radps: [f64; 3],
    pub gyro_scale: [f64; 3],
    pub mag_bias_ut: [f64; 3],
    pub baro_bias_pa: f64,
}

/// Everything the generator drew: the diagnosis never reads it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SynthTruth {
    pub seed: u64,
    pub vehicle: String,
    pub site: String,
    /// The effects with all their parameters (given and drawn), in the order applied.
    pub effects: Vec<Effect>,
    /// Log time of ignition (the logger clock offset), s.
    pub time_offset_s: f64,
    /// IMU latency added by the effects, s.
    pub latency_s: f64,
    pub pad_s: f64,
    pub accel_start_s: Option<f64>,
    pub physics_rate_hz: f64,
    pub anti_alias_hz: f64,
    pub sensor_errors: SensorErrors,
    /// The sensor suite flown (errors and effects included).
    pub sensors: SensorsConfig,
    /// Flight events in log time (`liftoff`, `rail_exit`, `water_exhausted`, `burnout`,
    /// `apogee`, `impact`).
    pub events_log_s: BTreeMap<String, f64>,
    /// Log time of the first and last rows.
    pub log_start_s: f64,
    pub log_end_s: f64,
}

/// One log row: the logger time and each stream's sample, if one is due.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    pub t_s: f64,
    pub accel_mps2: Option<[f64; 3]>,
    pub gyro_radps: Option<[f64; 3]>,
    pub mag_ut: Option<[f64; 3]>,
    pub pressure_pa: Option<f64>,
}

/// A generated flight: its log (rows and CSV text) and its truth.
#[derive(Clone, Debug)]
pub struct Synth {
    pub header: Vec<(String, String)>,
    pub rows: Vec<Row>,
    pub truth: SynthTruth,
}

impl Synth {
    /// The log as CSV text.
    pub fn csv(&self) -> String {
        write_log(&self.header, &self.rows)
    }
}

/// Write a log: `# key=value` lines, the header, one row per sample time, empty fields for
/// streams without a sample. Numbers in Rust's shortest round-trip form, times to 1 us.
pub fn write_log(header: &[(String, String)], rows: &[Row]) -> String {
    let mut s = String::with_capacity(64 * rows.len() + 256);
    for (k, v) in header {
        let _ = writeln!(s, "# {k}={v}");
    }
    s.push_str(HEADER);
    s.push('\n');
    let put = |s: &mut String, v: Option<f64>| {
        s.push(',');
        if let Some(x) = v {
            let _ = write!(s, "{x}");
        }
    };
    for r in rows {
        let _ = write!(s, "{:.6}", r.t_s);
        for i in 0..3 {
            put(&mut s, r.accel_mps2.map(|a| a[i]));
        }
        for i in 0..3 {
            put(&mut s, r.gyro_radps.map(|a| a[i]));
        }
        for i in 0..3 {
            put(&mut s, r.mag_ut.map(|a| a[i]));
        }
        put(&mut s, r.pressure_pa);
        s.push('\n');
    }
    s
}

/// Second-order Butterworth low-pass (bilinear transform with pre-warping), per component of
/// a vector, started at its first input's steady state.
#[derive(Clone, Copy, Debug)]
struct Butterworth2 {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    x1: [f64; 3],
    x2: [f64; 3],
    y1: [f64; 3],
    y2: [f64; 3],
    started: bool,
}

impl Butterworth2 {
    fn new(cutoff_hz: f64, rate_hz: f64) -> Self {
        let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
        let s2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + s2 * k + k * k);
        let b0 = k * k * norm;
        Butterworth2 {
            b0,
            b1: 2.0 * b0,
            b2: b0,
            a1: 2.0 * (k * k - 1.0) * norm,
            a2: (1.0 - s2 * k + k * k) * norm,
            x1: [0.0; 3],
            x2: [0.0; 3],
            y1: [0.0; 3],
            y2: [0.0; 3],
            started: false,
        }
    }

    fn filter(&mut self, x: Vector3<f64>) -> Vector3<f64> {
        let x: [f64; 3] = x.into();
        if !self.started {
            self.started = true;
            self.x1 = x;
            self.x2 = x;
            self.y1 = x;
            self.y2 = x;
        }
        let mut y = [0.0; 3];
        for i in 0..3 {
            y[i] = self.b0 * x[i] + self.b1 * self.x1[i] + self.b2 * self.x2[i]
                - self.a1 * self.y1[i]
                - self.a2 * self.y2[i];
        }
        self.x2 = self.x1;
        self.x1 = x;
        self.y2 = self.y1;
        self.y1 = y;
        Vector3::from(y)
    }
}

/// The IMU's sample rate for its anti-alias filter: the faster of the enabled accelerometer
/// and gyro, at least 40 Hz.
pub fn imu_rate_hz(sensors: &SensorsConfig) -> f64 {
    [
        (sensors.accel.enabled, sensors.accel.rate_hz),
        (sensors.gyro.enabled, sensors.gyro.rate_hz),
    ]
    .iter()
    .filter(|(e, _)| *e)
    .map(|(_, r)| *r)
    .fold(0.0, f64::max)
    .max(40.0)
}

/// Group delay of a second-order Butterworth low-pass well below its cut-off `cutoff_hz`:
/// `sqrt(2) / (2 pi f_c)` (1.80 ms at 125 Hz; the bilinear filter at 5 kHz is within 0.3 %).
pub fn butterworth2_delay_s(cutoff_hz: f64) -> f64 {
    std::f64::consts::SQRT_2 / (2.0 * std::f64::consts::PI * cutoff_hz)
}

/// Random streams of the generator (apart from the sensors' and the turbulence's own).
const STREAM_EFFECTS: u64 = 0x5e_0001;
const STREAM_SENSOR_ERRORS: u64 = 0x5e_0002;
const STREAM_CLOCK: u64 = 0x5e_0003;

fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(id);
    r
}

/// Residual errors of calibrated hobby sensors: accelerometer bias 0.02 m/s^2 (2 mg), scale
/// 0.2 %, misalignment 0.1 deg per axis; gyro bias 0.1 deg/s, scale 0.5 %; magnetometer hard
/// iron 1 uT; barometer offset 20 Pa (BMP388 absolute accuracy +/-50 Pa). One sigma each.
fn draw_sensor_errors(cfg: &mut SensorsConfig, rng: &mut ChaCha8Rng) -> SensorErrors {
    let mut n = |sigma: f64| -> f64 {
        Normal::new(0.0, sigma)
            .map(|d| d.sample(rng))
            .unwrap_or(0.0)
    };
    let mut v3 = |sigma: f64| [n(sigma), n(sigma), n(sigma)];
    let e = SensorErrors {
        accel_bias_mps2: v3(0.02),
        accel_scale: v3(0.002),
        accel_misalignment_rad: v3(0.1_f64.to_radians()),
        gyro_bias_radps: v3(0.1_f64.to_radians()),
        gyro_scale: v3(0.005),
        mag_bias_ut: v3(1.0),
        baro_bias_pa: n(20.0),
    };
    let add = |a: &mut [f64; 3], b: &[f64; 3]| {
        for (x, y) in a.iter_mut().zip(b) {
            *x += y;
        }
    };
    add(&mut cfg.accel.bias, &e.accel_bias_mps2);
    add(&mut cfg.gyro.bias, &e.gyro_bias_radps);
    add(&mut cfg.mag.bias, &e.mag_bias_ut);
    cfg.baro.bias += e.baro_bias_pa;
    let scale = |ppm: &mut Option<[f64; 3]>, gain: &mut Option<[f64; 3]>, k: &[f64; 3]| match gain {
        Some(g) => {
            for (g, k) in g.iter_mut().zip(k) {
                *g *= 1.0 + k;
            }
        }
        None => {
            let mut p = ppm.unwrap_or([0.0; 3]);
            for (p, k) in p.iter_mut().zip(k) {
                *p += k * 1e6;
            }
            *ppm = Some(p);
        }
    };
    scale(
        &mut cfg.accel.scale_factor_ppm,
        &mut cfg.accel.scale_factor,
        &e.accel_scale,
    );
    scale(
        &mut cfg.gyro.scale_factor_ppm,
        &mut cfg.gyro.scale_factor,
        &e.gyro_scale,
    );
    if cfg.accel.misalignment_matrix.is_none() {
        let mut m = cfg.accel.misalignment_rad.unwrap_or([0.0; 3]);
        add(&mut m, &e.accel_misalignment_rad);
        cfg.accel.misalignment_rad = Some(m);
    }
    e
}

/// The state of `model`'s launch at flight time `t0_s` (before ignition): the site's initial
/// state, turned with the Earth to where the pad is at t0 (ECI = ECF at t = 0).
fn pad_state_at(flight0: &State, omega_radps: f64, t0_s: f64) -> State {
    let c_ecf_to_eci = dcm_eci_to_ecf(omega_radps * t0_s).transpose();
    let mut x = *flight0;
    let v = c_ecf_to_eci * flight0.v_eci_mps();
    let r = c_ecf_to_eci * flight0.r_eci_m();
    let q = quat_from_dcm_b_to_ref(&(c_ecf_to_eci * dcm_b_to_ref_from_quat(&flight0.q_b_to_eci())));
    x.0[0..3].copy_from_slice(v.as_slice());
    x.0[3..6].copy_from_slice(r.as_slice());
    x.0[9] = q.w;
    x.0[10] = q.i;
    x.0[11] = q.j;
    x.0[12] = q.k;
    x
}

/// Generate a flight log and its truth.
pub fn synth(spec: &SynthSpec) -> Result<Synth, String> {
    let phys = spec.physics_rate_hz;
    if !(phys.is_finite() && phys >= 100.0) {
        return Err(format!("physics rate: must be >= 100 Hz, got {phys}"));
    }
    if !(spec.pad_s.is_finite() && spec.pad_s >= 0.0) {
        return Err(format!("pad_s: must be >= 0, got {}", spec.pad_s));
    }
    if let Some(a) = spec.accel_start_s {
        if !a.is_finite() {
            return Err(format!("accel_start_s: must be finite, got {a}"));
        }
    }
    if !(spec.max_duration_s.is_finite() && spec.max_duration_s > 0.0) {
        return Err(format!(
            "max_duration_s: must be > 0, got {}",
            spec.max_duration_s
        ));
    }
    let mut sc = spec.scenario.clone();
    sc.seed = spec.seed;
    sc.sensors.seed = spec.seed;
    let sensor_errors = if spec.sensor_errors {
        draw_sensor_errors(
            &mut sc.sensors,
            &mut stream(spec.seed, STREAM_SENSOR_ERRORS),
        )
    } else {
        SensorErrors::default()
    };
    let clock = match spec.clock_offset_s {
        Some(c) => c,
        None => spec.pad_s + stream(spec.seed, STREAM_CLOCK).random_range(1.0..60.0),
    };
    sc.time_offset_s += clock;
    // Effects: each at most once, drawn where not given, applied in order.
    let mut rng = stream(spec.seed, STREAM_EFFECTS);
    let mut effects = Vec::new();
    for e in &spec.effects {
        if effects.iter().any(|x: &Effect| x.name == e.name) {
            return Err(format!("{}: effect given twice", e.name));
        }
        let eff = e.resolve(&sc, &mut rng);
        eff.apply(&mut sc)?;
        effects.push(eff);
    }
    // The IMU latency the effects add.
    let mut sensors_cfg = sc.sensors.clone();
    sensors_cfg.accel.latency_s += sc.latency_s;
    sensors_cfg.gyro.latency_s += sc.latency_s;
    sensors_cfg.check().map_err(|e| format!("sensors: {e}"))?;
    for (k, r) in [
        ("accel", sensors_cfg.accel.rate_hz),
        ("gyro", sensors_cfg.gyro.rate_hz),
        ("mag", sensors_cfg.mag.rate_hz),
        ("baro", sensors_cfg.baro.rate_hz),
    ] {
        if (phys / r).fract() != 0.0 {
            return Err(format!(
                "sensors: {k}.rate_hz: {r} Hz must divide the physics rate {phys} Hz"
            ));
        }
    }
    let vehicle = sc.build_vehicle()?;
    let setup = SensorSetup::new(&sc.site, &vehicle, phys);
    let model = sc.site.model(vehicle).map_err(|e| format!("site: {e}"))?;
    let x_launch = sc.site.initial_state(&model);
    let t0 = -spec.pad_s;
    let x0 = pad_state_at(&x_launch, model.planet.omega_radps, t0);
    let mut flight = Flight::with_state(model, x0, Mode::Rail);
    flight.t_s = t0;
    flight.loads = flight
        .model
        .derivative(t0, &flight.x, Mode::Rail, &flight.inputs)
        .1;
    let mut sensors = Sensors::new(&sensors_cfg, &setup)?;
    let fc = spec
        .anti_alias_hz
        .unwrap_or(0.25 * imu_rate_hz(&sensors_cfg));
    if !(fc.is_finite() && fc > 0.0 && fc < 0.5 * phys) {
        return Err(format!(
            "anti_alias_hz: must be in (0, {}) Hz, got {fc}",
            0.5 * phys
        ));
    }
    let mut lp_f = Butterworth2::new(fc, phys);
    let mut lp_w = Butterworth2::new(fc, phys);
    let mut lp_wd = Butterworth2::new(fc, phys);

    let h = 1.0 / phys;
    let cmd = Commands::default();
    let mut rows = Vec::new();
    let mut landed_at: Option<f64> = None;
    let mut n: u64 = 0;
    loop {
        let t = t0 + n as f64 * h;
        // Sample the current state (anti-aliased IMU truth).
        let mut truth = Truth::from_flight_loads(&flight, &flight.loads);
        truth.specific_force_cg_b_mps2 = lp_f.filter(truth.specific_force_cg_b_mps2);
        truth.omega_b_radps = lp_w.filter(truth.omega_b_radps);
        truth.omega_dot_b_radps2 = lp_wd.filter(truth.omega_dot_b_radps2);
        let s = sensors.sample(&truth);
        let accel = match spec.accel_start_s {
            Some(a) if t < a - 1e-9 => None,
            _ => s.accel_mps2,
        };
        if accel.is_some()
            || s.gyro_radps.is_some()
            || s.mag_ut.is_some()
            || s.pressure_pa.is_some()
        {
            rows.push(Row {
                t_s: sc.time_offset_s + t,
                accel_mps2: accel,
                gyro_radps: s.gyro_radps,
                mag_ut: s.mag_ut,
                pressure_pa: s.pressure_pa,
            });
        }
        if flight.finished() && landed_at.is_none() {
            landed_at = Some(t);
        }
        if t >= spec.max_duration_s - 1e-12
            || landed_at.is_some_and(|l| t >= l + spec.after_landing_s - 1e-12)
        {
            break;
        }
        if !flight.x.0.iter().all(|v| v.is_finite()) {
            return Err(format!("the flight diverged at t = {t} s"));
        }
        flight.step_rk4(h, &cmd);
        n += 1;
        flight.t_s = t0 + n as f64 * h;
    }
    let events_log_s = flight
        .events()
        .map(|e| (e.kind.name().to_string(), sc.time_offset_s + e.t_s))
        .collect();
    if flight.event_time(EventKind::Liftoff).is_none() {
        return Err("the rocket did not lift off".into());
    }
    let site = &sc.site;
    let header = vec![
        ("lat_deg".to_string(), format!("{}", site.lat_deg)),
        ("lon_deg".to_string(), format!("{}", site.lon_deg)),
        ("alt_m".to_string(), format!("{}", site.alt_m)),
        ("date".to_string(), site.date.clone()),
        (
            "rail_azimuth_deg".to_string(),
            format!("{}", site.rail_azimuth_deg),
        ),
        (
            "rail_elevation_deg".to_string(),
            format!("{}", site.rail_elevation_deg),
        ),
    ];
    let truth = SynthTruth {
        seed: spec.seed,
        vehicle: spec.vehicle_label.clone(),
        site: spec.site_label.clone(),
        effects,
        time_offset_s: sc.time_offset_s,
        latency_s: sc.latency_s,
        pad_s: spec.pad_s,
        accel_start_s: spec.accel_start_s,
        physics_rate_hz: phys,
        anti_alias_hz: fc,
        sensor_errors,
        sensors: sensors_cfg,
        events_log_s,
        log_start_s: rows.first().map_or(0.0, |r| r.t_s),
        log_end_s: rows.last().map_or(0.0, |r| r.t_s),
    };
    Ok(Synth {
        header,
        rows,
        truth,
    })
}

/// Parse effect specs (`NAME[:k=v,...]`) for [`SynthSpec::effects`].
pub fn parse_effects(specs: &[String]) -> Result<Vec<EffectSpec>, String> {
    specs.iter().map(|s| EffectSpec::parse(s)).collect()
}

/// All effect names (for help texts).
pub fn effect_names() -> String {
    EffectName::ALL.map(|e| e.as_str()).join(", ")
}

#[cfg(test)]
mod tests;
