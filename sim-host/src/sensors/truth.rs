//! What the sensors are fed from the model each physics tick, and the noise-free readings at
//! the IMU that follow from it.
use crate::model::dynamics::Loads;
use crate::model::frames;
use crate::model::sim::Flight;
use nalgebra::{Matrix3, Vector3};

/// The model's truth at one physics tick (what [`super::Sensors::sample`] needs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    pub t_s: f64,
    /// Specific force at the c.g., body axes (`Loads::specific_force_b_mps2`).
    pub specific_force_cg_b_mps2: Vector3<f64>,
    /// Inertial body rates (`State::omega_b_radps`).
    pub omega_b_radps: Vector3<f64>,
    /// Angular acceleration, body axes (`Loads::omega_dot_b_radps2`).
    pub omega_dot_b_radps2: Vector3<f64>,
    /// The c.g.'s station (`Loads::cg_from_nose_m`), for the lever arm to the IMU.
    pub cg_from_nose_m: f64,
    /// Body to local NED at the vehicle.
    pub dcm_b_to_ned: Matrix3<f64>,
    /// Geodetic position of the c.g. (WGS84 or the model's planet), for the magnetic field.
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub alt_m: f64,
    /// Static pressure and temperature at the c.g.'s altitude (`Loads`).
    pub pressure_pa: f64,
    pub temperature_k: f64,
}

impl Truth {
    /// The truth of a flight's current state. Evaluates the model's derivative once at the
    /// flight's time, state, mode and inputs, as `Flight::observe` does (so the loads match the
    /// state even on the step where the mode changes), and nothing else: no allocation.
    pub fn from_flight(f: &Flight) -> Truth {
        let (_, l) = f.model.derivative(f.t_s, &f.x, f.mode, &f.inputs);
        Self::from_flight_loads(f, &l)
    }

    /// The truth from a flight and loads already evaluated at its current state (e.g. a
    /// `Record`'s, or `Flight::loads` when the mode did not change on the last step).
    pub fn from_flight_loads(f: &Flight, l: &Loads) -> Truth {
        let c_b_to_ned = frames::dcm_ecf_to_ned(l.lat_rad, l.lon_rad) * f.dcm_b_to_ecf();
        Truth {
            t_s: f.t_s,
            specific_force_cg_b_mps2: l.specific_force_b_mps2,
            omega_b_radps: f.x.omega_b_radps(),
            omega_dot_b_radps2: l.omega_dot_b_radps2,
            cg_from_nose_m: l.cg_from_nose_m,
            dcm_b_to_ned: c_b_to_ned,
            lat_rad: l.lat_rad,
            lon_rad: l.lon_rad,
            alt_m: l.alt_m,
            pressure_pa: l.pressure_pa,
            temperature_k: l.temperature_k,
        }
    }
}

/// Noise-free, undelayed readings at the IMU (for logs, and the input of the error models).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuTruth {
    pub t_s: f64,
    /// Specific force at the IMU (body axes), with the lever-arm terms.
    pub accel_mps2: [f64; 3],
    /// Inertial body rates.
    pub gyro_radps: [f64; 3],
    /// The site's field in body axes.
    pub mag_ut: [f64; 3],
    pub pressure_pa: f64,
    pub temperature_c: f64,
}

/// The IMU's position relative to the c.g., body axes: a station `s` sits at body
/// `x = cg_from_nose_m - s` (CONVENTIONS.md, stations), plus the lateral offset.
#[inline]
pub fn lever_arm_b_m(
    cg_from_nose_m: f64,
    imu_from_nose_m: f64,
    offset_yz_m: [f64; 2],
) -> Vector3<f64> {
    Vector3::new(
        cg_from_nose_m - imu_from_nose_m,
        offset_yz_m[0],
        offset_yz_m[1],
    )
}

/// Specific force at a point r from the c.g. of a rigid body:
/// f = f_cg + w_dot x r + w x (w x r) (gravity taken as uniform over the vehicle).
#[inline]
pub fn specific_force_at(
    f_cg: &Vector3<f64>,
    omega: &Vector3<f64>,
    omega_dot: &Vector3<f64>,
    r: &Vector3<f64>,
) -> Vector3<f64> {
    f_cg + omega_dot.cross(r) + omega.cross(&omega.cross(r))
}

impl ImuTruth {
    /// The readings of ideal sensors at the IMU for a truth.
    #[inline]
    pub fn at_imu(
        t: &Truth,
        imu_from_nose_m: f64,
        offset_yz_m: [f64; 2],
        field_ned_ut: &Vector3<f64>,
    ) -> ImuTruth {
        let r = lever_arm_b_m(t.cg_from_nose_m, imu_from_nose_m, offset_yz_m);
        let f = specific_force_at(
            &t.specific_force_cg_b_mps2,
            &t.omega_b_radps,
            &t.omega_dot_b_radps2,
            &r,
        );
        let b = t.dcm_b_to_ned.tr_mul(field_ned_ut);
        ImuTruth {
            t_s: t.t_s,
            accel_mps2: f.into(),
            gyro_radps: t.omega_b_radps.into(),
            mag_ut: b.into(),
            pressure_pa: t.pressure_pa,
            temperature_c: t.temperature_k - 273.15,
        }
    }

    /// The truth a fraction `w` of the way from `self` to `b`, every field linear.
    pub fn lerp(&self, b: &ImuTruth, w: f64) -> ImuTruth {
        let l = |x: f64, y: f64| x + (y - x) * w;
        let l3 = |x: [f64; 3], y: [f64; 3]| [l(x[0], y[0]), l(x[1], y[1]), l(x[2], y[2])];
        ImuTruth {
            t_s: l(self.t_s, b.t_s),
            accel_mps2: l3(self.accel_mps2, b.accel_mps2),
            gyro_radps: l3(self.gyro_radps, b.gyro_radps),
            mag_ut: l3(self.mag_ut, b.mag_ut),
            pressure_pa: l(self.pressure_pa, b.pressure_pa),
            temperature_c: l(self.temperature_c, b.temperature_c),
        }
    }
}
