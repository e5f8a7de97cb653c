//! Noise-free prediction of a flight log's channels from the model: what an ideal logger with
//! only the deterministic sensor errors (bias, scale, misalignment, latency) would have read.
//!
//! The diagnosis calls this hundreds of times per log, so it flies the model once at a
//! fitting rate (RK4, default 500 Hz), keeps the IMU truth of every step, and reads any
//! channel at any time since launch by linear interpolation, shifted by the stream's latency.
//! The latency is continuous (not rounded to the step as [`crate::sensors::Sensors`] does) so
//! that a fit sees a smooth dependence on it.
use crate::model::dynamics::Mode;
use crate::model::frames;
use crate::model::sequence::Commands;
use crate::model::sim::{EventKind, Flight, SiteConfig};
use crate::model::vehicle::Vehicle;
use crate::sensors::config::{SensorsConfig, VectorSensorConfig};
use crate::sensors::magfield;
use crate::sensors::truth::{ImuTruth, Truth};
use nalgebra::{Matrix3, Vector3};

use super::Stream;

/// Boundaries of the flight phases, seconds since launch (`None` when the flight never got
/// there within the flown time).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Phases {
    pub rail_exit_s: Option<f64>,
    /// End of the water phase (start of the air pulse).
    pub water_out_s: Option<f64>,
    /// End of the air pulse (or of any thrust).
    pub thrust_end_s: Option<f64>,
    pub apogee_s: Option<f64>,
    pub impact_s: Option<f64>,
}

impl Phases {
    /// The phase a time since launch falls in: `pad`, `rail`, `thrust`, `air_pulse`, `coast`.
    pub fn phase_at(&self, t_s: f64) -> &'static str {
        let before = |b: Option<f64>| b.is_none_or(|b| t_s < b);
        if t_s < 0.0 {
            "pad"
        } else if before(self.rail_exit_s) {
            "rail"
        } else if before(self.water_out_s) {
            "thrust"
        } else if before(self.thrust_end_s) {
            "air_pulse"
        } else {
            "coast"
        }
    }
}

/// The model's IMU truth along a flight, every `h_s` from launch (`imu[k]` at `k h_s`).
#[derive(Clone, Debug)]
pub struct Truths {
    pub h_s: f64,
    pub imu: Vec<ImuTruth>,
    /// At rest on the pad before release (the model's flight starts with the release, so
    /// `imu[0]` already carries the thrust).
    pub pad: ImuTruth,
    pub phases: Phases,
}

/// The deterministic part of a three-axis sensor's error model:
/// `y(t) = diag(gain) C x(t - latency) + bias` (the error model of
/// [`crate::sensors::config::VectorSensorConfig`] without noise, saturation and quantisation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisErrors {
    pub c: Matrix3<f64>,
    pub gain: Vector3<f64>,
    pub bias: Vector3<f64>,
    pub latency_s: f64,
}

impl Default for AxisErrors {
    fn default() -> Self {
        AxisErrors {
            c: Matrix3::identity(),
            gain: Vector3::repeat(1.0),
            bias: Vector3::zeros(),
            latency_s: 0.0,
        }
    }
}

impl AxisErrors {
    /// The deterministic errors a sensor config declares.
    pub fn from_config<K: crate::sensors::config::SensorKind>(c: &VectorSensorConfig<K>) -> Self {
        AxisErrors {
            c: c.misalignment(),
            gain: c.scale(),
            bias: Vector3::from(c.bias),
            latency_s: c.latency_s,
        }
    }

    /// The reading of a true vector.
    #[inline]
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        (self.c * x).component_mul(&self.gain) + self.bias
    }
}

/// Deterministic errors of the whole suite.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SuiteErrors {
    pub accel: AxisErrors,
    pub gyro: AxisErrors,
    pub mag: AxisErrors,
    pub baro_bias_pa: f64,
    pub baro_gain: f64,
    pub baro_latency_s: f64,
}

impl SuiteErrors {
    pub fn from_config(c: &SensorsConfig) -> SuiteErrors {
        SuiteErrors {
            accel: AxisErrors::from_config(&c.accel),
            gyro: AxisErrors::from_config(&c.gyro),
            mag: AxisErrors::from_config(&c.mag),
            baro_bias_pa: c.baro.bias,
            baro_gain: c
                .baro
                .scale_factor
                .unwrap_or(1.0 + c.baro.scale_factor_ppm.unwrap_or(0.0) * 1e-6),
            baro_latency_s: c.baro.latency_s,
        }
    }
}

/// How [`fly_truths`] steps through the phases of a flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSchedule {
    /// RK4 sub-steps per fitting step on the rail.
    pub rail_substeps: usize,
    /// ...in the water phase and in the air pulse's first [`AIR_BLAST_S`] (its long weak tail
    /// is smooth).
    pub powered_substeps: usize,
    /// ...in the step in which the water runs out, flown again: the thrust jumps inside it.
    pub water_out_substeps: usize,
    /// After the blast one RK4 step spans this many fitting steps, whose truths are linear
    /// between its ends, while the body turns by less than [`STRIDE_MAX_TURN_RAD`] over it.
    pub coast_stride: usize,
}

impl StepSchedule {
    /// The diagnosis' schedule. Two sub-steps are too few for the blast (25 m/s^2 off);
    /// four are enough (the `fitting_schedule_stays_near_the_fine_one` test). On the rail
    /// eight: the speed it leaves sets the pitch-over on an inclined rail (with four, one
    /// `rail_friction` of the bench's pairs went unnamed). How far RK4 smears the water-out
    /// jump shows in the roll of a rolling flight (the residual over the noise in
    /// `the_anti_alias_filters_delay_is_modelled...`: 1.075 with 4 sub-steps, 0.990 with 8;
    /// 0.997, 1.016 and 1.029 with 16, 32 and 64, against the generator's 5 kHz).
    pub const FITTING: StepSchedule = StepSchedule {
        rail_substeps: 8,
        powered_substeps: 4,
        water_out_substeps: 8,
        coast_stride: 2,
    };
    /// The schedule of the diagnosis before 2026-12-21 (what `diagnose-bench` measured
    /// until then): eight sub-steps under thrust, single steps after.
    pub const FINE: StepSchedule = StepSchedule {
        rail_substeps: 8,
        powered_substeps: 8,
        water_out_substeps: 8,
        coast_stride: 1,
    };
}

const AIR_BLAST_S: f64 = 0.2;
/// A vector linear across a turn by theta is off by up to theta^2 / 8 of its length: under
/// 0.07 uT of a 50 uT field.
const STRIDE_MAX_TURN_RAD: f64 = 0.1;

/// Fly `vehicle` from `site` with the fins neutral, RK4 at `rate_hz`, for `t_end_s` seconds
/// since launch or to impact, and keep the IMU truth of every step.
pub fn fly_truths(
    vehicle: Vehicle,
    site: &SiteConfig,
    sensors: &SensorsConfig,
    rate_hz: f64,
    t_end_s: f64,
) -> Result<Truths, String> {
    fly_truths_scheduled(
        vehicle,
        site,
        sensors,
        rate_hz,
        t_end_s,
        StepSchedule::FITTING,
    )
}

/// [`fly_truths`] with a given step schedule.
pub fn fly_truths_scheduled(
    vehicle: Vehicle,
    site: &SiteConfig,
    sensors: &SensorsConfig,
    rate_hz: f64,
    t_end_s: f64,
    sch: StepSchedule,
) -> Result<Truths, String> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(format!("fit rate: must be > 0 Hz, got {rate_hz}"));
    }
    let imu_from_nose_m = vehicle.imu_from_nose_m;
    let field_ned_ut = if sensors.mag.enabled {
        magfield::site_field(site.lat_deg, site.lon_deg, site.alt_m, &site.date)?.ned_ut
    } else {
        Vector3::zeros()
    };
    let model = site.model(vehicle)?;
    let mut flight = Flight::on_rail(model, site);
    let h_s = 1.0 / rate_hz;
    let n_max = (t_end_s.max(0.0) * rate_hz).ceil() as usize + 1;
    let mut imu = Vec::with_capacity(n_max);
    let at_imu =
        |t: &Truth| ImuTruth::at_imu(t, imu_from_nose_m, sensors.imu_offset_yz_m, &field_ned_ut);
    imu.push(at_imu(&Truth::from_flight(&flight)));
    let pad = pad_truth(&flight, imu[0]);
    let cmd = Commands::default();
    let mut n = 0usize;
    while imu.len() < n_max && !flight.finished() {
        // Under strong thrust (and on the rail), finer sub-steps: the water phase and the air
        // blast are violent, and on an inclined rail the speed they leave sets the pitch-over.
        use crate::model::propulsion::Phase;
        let air_s = match (
            flight.loads.phase,
            flight.event_time(EventKind::WaterExhausted),
        ) {
            (Some(Phase::AirPulse), Some(t)) => flight.t_s - t,
            _ => 0.0,
        };
        let on_rail = flight.mode == Mode::Rail;
        let water = flight.loads.phase == Some(Phase::WaterPhase);
        let powered = water || (flight.loads.phase == Some(Phase::AirPulse) && air_s < AIR_BLAST_S);
        let last = imu[imu.len() - 1];
        let turn_rad = Vector3::from(last.gyro_radps).norm() * sch.coast_stride as f64 * h_s;
        let (substeps, stride) = if on_rail {
            (sch.rail_substeps, 1)
        } else if powered {
            (sch.powered_substeps, 1)
        } else if turn_rad <= STRIDE_MAX_TURN_RAD {
            (1, sch.coast_stride.min(n_max - imu.len()))
        } else {
            (1, 1)
        };
        // The mode the last sub-step was flown in: its end loads are the truth's unless an
        // event (rail exit, landing) changed the mode.
        let span_s = h_s * stride as f64;
        let before = water.then(|| flight.clone());
        let mut mode = fly_substeps(&mut flight, substeps, span_s, &cmd);
        if let Some(b) = before {
            if flight.loads.phase != Some(Phase::WaterPhase) {
                flight = b;
                mode = fly_substeps(&mut flight, sch.water_out_substeps, span_s, &cmd);
            }
        }
        n += stride;
        flight.t_s = n as f64 * h_s;
        if !flight.x.0.iter().all(|v| v.is_finite()) {
            return Err(format!(
                "the model diverged at t = {:.3} s since launch",
                flight.t_s
            ));
        }
        // The step's end loads are those of its end state (one derivative fewer per step).
        let truth = if flight.mode == mode {
            Truth::from_flight_loads(&flight, &flight.loads)
        } else {
            Truth::from_flight(&flight)
        };
        let end = at_imu(&truth);
        for k in 1..stride {
            imu.push(last.lerp(&end, k as f64 / stride as f64));
        }
        imu.push(end);
    }
    let phases = Phases {
        rail_exit_s: flight.event_time(EventKind::RailExit),
        water_out_s: flight.event_time(EventKind::WaterExhausted),
        thrust_end_s: flight.event_time(EventKind::Burnout),
        apogee_s: flight.event_time(EventKind::Apogee),
        impact_s: flight.event_time(EventKind::Impact),
    };
    Ok(Truths {
        h_s,
        imu,
        pad,
        phases,
    })
}

/// `substeps` RK4 steps over `span_s`; the mode the last one was flown in.
fn fly_substeps(flight: &mut Flight, substeps: usize, span_s: f64, cmd: &Commands) -> Mode {
    let mut mode = flight.mode;
    for _ in 0..substeps {
        mode = flight.mode;
        flight.step_rk4(span_s / substeps as f64, cmd);
    }
    mode
}

/// The IMU at rest on the pad: the specific force of a body turning with the Earth,
/// `C_eci->b (omega x (omega x r) - g)`, the Earth's rate, the pad's field and pressure.
fn pad_truth(f: &Flight, at_release: ImuTruth) -> ImuTruth {
    let (_, l) = f.model.derivative(f.t_s, &f.x, f.mode, &f.inputs);
    let c_b_to_eci = frames::dcm_b_to_ref_from_quat(&f.x.q_b_to_eci());
    let w = f.model.planet.omega_vec();
    let a_rest_eci = w.cross(&w.cross(&f.x.r_eci_m()));
    let f_b = c_b_to_eci.transpose() * (a_rest_eci - l.gravity_eci_mps2);
    ImuTruth {
        accel_mps2: f_b.into(),
        ..at_release
    }
}

impl Truths {
    /// The IMU truth at `t_s` since launch, linear between steps; the pad's before launch,
    /// the last step's after the end.
    #[inline]
    fn lerp<F: Fn(&ImuTruth) -> Vector3<f64>>(&self, t_s: f64, get: F) -> Vector3<f64> {
        let u = t_s / self.h_s;
        if u < 0.0 {
            return get(&self.pad);
        }
        if self.imu.len() < 2 {
            return get(&self.imu[0]);
        }
        let k = u.floor() as usize;
        if k + 1 >= self.imu.len() {
            return get(&self.imu[self.imu.len() - 1]);
        }
        let w = u - k as f64;
        let (a, b) = (get(&self.imu[k]), get(&self.imu[k + 1]));
        a + (b - a) * w
    }

    /// The noise-free reading of a stream at `t_s` since launch (pressure in `x`).
    pub fn reading(&self, stream: Stream, e: &SuiteErrors, t_s: f64) -> Vector3<f64> {
        match stream {
            Stream::Accel => e
                .accel
                .apply(&self.lerp(t_s - e.accel.latency_s, |i| Vector3::from(i.accel_mps2))),
            Stream::Gyro => e
                .gyro
                .apply(&self.lerp(t_s - e.gyro.latency_s, |i| Vector3::from(i.gyro_radps))),
            Stream::Mag => e
                .mag
                .apply(&self.lerp(t_s - e.mag.latency_s, |i| Vector3::from(i.mag_ut))),
            Stream::Baro => {
                let p = self.lerp(t_s - e.baro_latency_s, |i| {
                    Vector3::new(i.pressure_pa, 0.0, 0.0)
                });
                Vector3::new(p.x * e.baro_gain + e.baro_bias_pa, 0.0, 0.0)
            }
        }
    }

    /// Flown time since launch.
    pub fn duration_s(&self) -> f64 {
        (self.imu.len().saturating_sub(1)) as f64 * self.h_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::config::G0_MPS2;

    fn elektron() -> (Vehicle, SiteConfig) {
        (
            Vehicle::load("elektron-1").unwrap(),
            SiteConfig::load("default").unwrap(),
        )
    }

    #[test]
    fn pad_reading_is_one_g_along_the_nose_on_a_vertical_rail() {
        // Reference: a body at rest on a vertical rail reads +g on x (CONVENTIONS.md).
        let (v, s) = elektron();
        let t = fly_truths(v, &s, &SensorsConfig::default(), 500.0, 0.5).unwrap();
        let a = t.reading(Stream::Accel, &SuiteErrors::default(), -1.0);
        // Local gravity at 50.1 deg N, 300 m is 9.8099 m/s^2 (WGS84 normal gravity 9.8106
        // at the surface, less 0.0009 for the height); the plumb line differs from the
        // ellipsoid normal the rail follows by a few 1e-6 rad, hence the tiny lateral part.
        assert!((a.x - 9.8099).abs() < 1e-3, "{a:?}");
        assert!(a.y.abs() < 1e-4 && a.z.abs() < 1e-4, "{a:?}");
        assert!((a.x - G0_MPS2).abs() < 0.01);
    }

    #[test]
    fn latency_shifts_the_reading_in_time() {
        let (v, s) = elektron();
        let t = fly_truths(v, &s, &SensorsConfig::default(), 500.0, 1.5).unwrap();
        let mut e = SuiteErrors::default();
        e.accel.latency_s = 0.1;
        let late = t.reading(Stream::Accel, &e, 0.6);
        let early = t.reading(Stream::Accel, &SuiteErrors::default(), 0.5);
        assert!((late - early).norm() < 1e-9);
    }

    #[test]
    fn bias_scale_and_misalignment_follow_the_sensor_config() {
        let mut c = SensorsConfig::default();
        c.accel.bias = [0.1, -0.2, 0.3];
        c.accel.scale_factor = Some([1.02, 1.0, 1.0]);
        c.accel.misalignment_rad = Some([0.0, 0.01, 0.0]);
        let e = AxisErrors::from_config(&c.accel);
        let y = e.apply(&Vector3::new(G0_MPS2, 0.0, 0.0));
        // C = R(theta)^T for a small rotation about y turns x toward +z by theta, so the
        // sensor sees the x vector rotated back: z component = +theta g (R^T x: [c,0,s]).
        let theta = 0.01f64;
        assert!((y.x - (G0_MPS2 * theta.cos() * 1.02 + 0.1)).abs() < 1e-12);
        assert!((y.z - (G0_MPS2 * theta.sin() + 0.3)).abs() < 1e-12, "{y:?}");
        assert!((y.y + 0.2).abs() < 1e-12);
    }

    #[test]
    fn phases_in_order_for_elektron() {
        let (v, s) = elektron();
        let t = fly_truths(v, &s, &SensorsConfig::default(), 500.0, 30.0).unwrap();
        let p = t.phases;
        let (r, w, e, a) = (
            p.rail_exit_s.unwrap(),
            p.water_out_s.unwrap(),
            p.thrust_end_s.unwrap(),
            p.apogee_s.unwrap(),
        );
        assert!(0.0 < r && r < w && w < e && e < a, "{p:?}");
        assert_eq!(p.phase_at(-0.1), "pad");
        assert_eq!(p.phase_at(r / 2.0), "rail");
        assert_eq!(p.phase_at((r + w) / 2.0), "thrust");
        assert_eq!(p.phase_at((w + e) / 2.0), "air_pulse");
        assert_eq!(p.phase_at(a), "coast");
        assert!(p.impact_s.is_some());
    }

    /// The largest difference of each stream's truth (accel, gyro, mag) between the fitting
    /// schedule and the fine one, both at 250 Hz, up to apogee + 1.5 s, outside the
    /// transients the diagnosis does not fit; and the fastest body rate.
    fn schedule_error(sc: &crate::gap::effects::Scenario) -> ([f64; 3], f64) {
        let fly = |sch: StepSchedule| {
            let v = sc.build_vehicle().unwrap();
            fly_truths_scheduled(v, &sc.site, &sc.sensors, 250.0, 7.6, sch).unwrap()
        };
        let (coarse, fine) = (fly(StepSchedule::FITTING), fly(StepSchedule::FINE));
        let mut worst = [0.0f64; 3];
        let mut rate_radps = 0.0f64;
        let p = fine.phases;
        let events = [Some(0.0), p.water_out_s, p.thrust_end_s];
        for (k, (c, f)) in coarse.imu.iter().zip(&fine.imu).enumerate() {
            // The diagnosis does not fit the IMU within 30 ms of these steps.
            let t_s = k as f64 * coarse.h_s;
            if events.iter().flatten().any(|e| (t_s - e).abs() < 0.03) {
                continue;
            }
            rate_radps = rate_radps.max(Vector3::from(f.gyro_radps).norm());
            let d = |a: [f64; 3], b: [f64; 3]| (Vector3::from(a) - Vector3::from(b)).norm();
            let e = [
                d(c.accel_mps2, f.accel_mps2),
                d(c.gyro_radps, f.gyro_radps),
                d(c.mag_ut, f.mag_ut),
            ];
            for i in 0..3 {
                worst[i] = worst[i].max(e[i]);
            }
        }
        (worst, rate_radps)
    }

    #[test]
    fn fitting_schedule_stays_near_the_fine_one() {
        // The fitting schedule (8 sub-steps on the rail and at the water-out, 4 in the rest
        // of the water phase and the blast, a double step in the coast while the body turns
        // slowly) against the fine one (8 sub-steps under thrust, single steps after) that
        // the diagnosis was first measured with, on the bench's 85-deg
        // rail: nominal, and with the bench's largest fin offset (3 deg: a roll of 32 rad/s,
        // where the coast keeps single steps). The bounds are a fifth of each stream's
        // per-sample noise in the built-in suite (0.036 m/s^2, 0.0041 rad/s) and 0.15 uT
        // for the magnetometer (its LSB).
        use crate::gap::effects::{EffectName, Scenario};
        let mut sc = Scenario::load("elektron-1", None, None).unwrap();
        sc.site.rail_elevation_deg = 85.0;
        let mut fin = sc.clone();
        EffectName::FinMisalignment.apply(&[3.0], &mut fin).unwrap();
        for (label, sc) in [("nominal", sc), ("fin 3 deg", fin)] {
            let ([a, g, m], rate_radps) = schedule_error(&sc);
            eprintln!("{label}: accel {a:.5} m/s^2, gyro {g:.6} rad/s, mag {m:.4} uT, rate {rate_radps:.1}");
            assert!(a < 0.036 / 5.0, "{label}: accel {a}");
            assert!(g < 0.0041 / 5.0, "{label}: gyro {g}");
            assert!(m < 0.15, "{label}: mag {m}");
        }
    }
}
