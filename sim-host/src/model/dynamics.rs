//! The equations of motion (thesis section 3.3, eq. 3.23, 3.24, 3.30, 3.13) and the launch
//! rail constraint.
//!
//! State (eq. 4.3 plus propulsion): ECI velocity and position of the c.g., body rates
//! p, q, r relative to inertial space (Euler's equations 3.30 hold in an inertial frame), the
//! attitude quaternion body-to-ECI, and the propulsion state. The thesis integrates the
//! attitude relative to its EG frame; on a rotating Earth that frame is not inertial, so the
//! model integrates the inertial attitude and derives the EG and NED attitudes from it
//! (`observe`). On a non-rotating planet the two coincide up to a constant rotation.
use super::atmosphere::{speed_of_sound_or_extended_mps, ussa76};
use super::earth::{Geodetic, Planet};
use super::fins::FIN_COUNT;
use super::frames::{self, dcm_b_to_ref_from_quat, dcm_eci_to_ecf, quat_derivative};
use super::propulsion::{Phase, PropState, PROP_STATES};
use super::vehicle::Vehicle;
use super::wind::Wind;
use nalgebra::{Matrix3, Quaternion, Vector3};

/// Distance up the rail within which the vehicle counts as resting on the pad.
pub const PAD_TOLERANCE_M: f64 = 1e-6;
/// Speed up the rail below which the vehicle counts as resting on the pad.
pub const PAD_TOLERANCE_MPS: f64 = 1e-6;

/// Number of integrated states: 13 (eq. 4.3) + propulsion.
pub const N_STATES: usize = 13 + PROP_STATES;

/// Integrated state as a flat array: v_eci (0..3), r_eci (3..6), omega_b (6..9),
/// q_b_to_eci (9..13, scalar first), propulsion (13..).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State(pub [f64; N_STATES]);

impl State {
    pub fn new(
        v_eci: Vector3<f64>,
        r_eci: Vector3<f64>,
        omega_b: Vector3<f64>,
        q: Quaternion<f64>,
        prop: PropState,
    ) -> State {
        let mut x = [0.0; N_STATES];
        x[0..3].copy_from_slice(v_eci.as_slice());
        x[3..6].copy_from_slice(r_eci.as_slice());
        x[6..9].copy_from_slice(omega_b.as_slice());
        x[9] = q.w;
        x[10] = q.i;
        x[11] = q.j;
        x[12] = q.k;
        x[13..].copy_from_slice(&prop);
        State(x)
    }
    #[inline]
    pub fn v_eci_mps(&self) -> Vector3<f64> {
        Vector3::new(self.0[0], self.0[1], self.0[2])
    }
    #[inline]
    pub fn r_eci_m(&self) -> Vector3<f64> {
        Vector3::new(self.0[3], self.0[4], self.0[5])
    }
    #[inline]
    pub fn omega_b_radps(&self) -> Vector3<f64> {
        Vector3::new(self.0[6], self.0[7], self.0[8])
    }
    #[inline]
    pub fn q_b_to_eci(&self) -> Quaternion<f64> {
        Quaternion::new(self.0[9], self.0[10], self.0[11], self.0[12])
    }
    #[inline]
    pub fn prop(&self) -> PropState {
        let mut p = [0.0; PROP_STATES];
        p.copy_from_slice(&self.0[13..]);
        p
    }
    /// Renormalise the quaternion (after each fixed step).
    #[inline]
    pub fn normalize_quaternion(&mut self) {
        let n = (self.0[9] * self.0[9]
            + self.0[10] * self.0[10]
            + self.0[11] * self.0[11]
            + self.0[12] * self.0[12])
            .sqrt();
        if n > 0.0 {
            for i in 9..13 {
                self.0[i] /= n;
            }
        }
    }
    /// self + h * d
    #[inline]
    pub fn add_scaled(&self, d: &State, h: f64) -> State {
        let mut x = self.0;
        for (a, b) in x.iter_mut().zip(d.0.iter()) {
            *a += h * b;
        }
        State(x)
    }
}

/// Control inputs held over a step (zero-order hold).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    /// Actual fin deflections A-D after the actuators.
    pub fin_delta_rad: [f64; FIN_COUNT],
    /// Thrust-vector angles delta_theta (about y) and delta_psi (about z) (eq. 3.72).
    pub tvc_pitch_rad: f64,
    pub tvc_yaw_rad: f64,
    /// Run time of the parachute's ejection (model/recovery.rs), once deployed.
    pub canopy_ejection_t_s: Option<f64>,
}

/// Flight mode: guided by the rail (held on the pad until the net force lifts it), free, or
/// on the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Rail,
    Free,
    Landed,
}

/// The launch rail, fixed to the Earth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rail {
    /// c.g. position at launch, ECF.
    pub r0_ecf_m: Vector3<f64>,
    /// Unit vector along the rail (up the rail), ECF.
    pub dir_ecf: Vector3<f64>,
    /// c.g. travel along the rail until the vehicle leaves it.
    pub travel_m: f64,
    /// Coulomb friction coefficient on the rail's normal force (0 by default).
    pub friction_coefficient: f64,
}

/// Conditions held fixed for a linearisation (thesis 4.3: "the thrust was set equal to
/// dragging forces and velocity is maintained at a constant value. The variations in air
/// density were also neglected"). The default holds nothing: the flight model as it is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Hold {
    /// Thrust held at this value and the propellant state frozen (its derivative zero).
    pub thrust_n: Option<f64>,
    /// The atmosphere taken at this geometric altitude whatever the vehicle's altitude.
    pub atmosphere_alt_m: Option<f64>,
}

/// Vehicle + environment: everything the derivative needs.
#[derive(Clone, Debug)]
pub struct Model {
    pub vehicle: Vehicle,
    pub planet: Planet,
    pub wind: Wind,
    pub rail: Rail,
    /// Ground altitude (geodetic, m) below which a descending vehicle has landed.
    pub ground_alt_m: f64,
    /// Held conditions (linear analysis only; default none).
    pub hold: Hold,
}

/// What the derivative found on the way (loads and flow), for logs and events.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Loads {
    pub alt_m: f64,
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub density_kgpm3: f64,
    pub pressure_pa: f64,
    pub temperature_k: f64,
    pub speed_of_sound_mps: f64,
    pub alpha_rad: f64,
    pub beta_rad: f64,
    pub airspeed_mps: f64,
    pub mach: f64,
    pub qbar_pa: f64,
    pub thrust_n: f64,
    pub mass_kg: f64,
    pub cg_from_nose_m: f64,
    pub phase: Option<Phase>,
    pub mass_flow_kgps: f64,
    pub force_aero_b_n: Vector3<f64>,
    pub force_thrust_b_n: Vector3<f64>,
    pub force_fins_b_n: Vector3<f64>,
    pub moment_aero_b_nm: Vector3<f64>,
    pub moment_thrust_b_nm: Vector3<f64>,
    pub moment_fins_b_nm: Vector3<f64>,
    /// The parachute's pull and its moment about the c.g. (zero until the ejection).
    pub force_canopy_b_n: Vector3<f64>,
    pub moment_canopy_b_nm: Vector3<f64>,
    pub gravity_eci_mps2: Vector3<f64>,
    /// Inertial acceleration of the c.g. (after the rail constraint), ECI.
    pub accel_eci_mps2: Vector3<f64>,
    /// Specific force at the c.g. (what an accelerometer there reads), body axes.
    pub specific_force_b_mps2: Vector3<f64>,
    /// Angular acceleration, body axes.
    pub omega_dot_b_radps2: Vector3<f64>,
    /// Acceleration along the rail relative to the Earth (rail mode only).
    pub rail_accel_mps2: f64,
    /// Distance travelled along the rail.
    pub rail_s_m: f64,
    /// Earth-relative velocity, NED.
    pub v_ned_mps: Vector3<f64>,
}

impl Model {
    /// Time derivative of the state (eq. 3.23, 3.24, 3.30, 3.13) and the loads found.
    #[inline]
    pub fn derivative(&self, t_s: f64, x: &State, mode: Mode, u: &Inputs) -> (State, Loads) {
        self.derivative_with::<true>(t_s, x, mode, u)
    }

    /// The same time derivative as [`Self::derivative`], bit for bit, without the loads that
    /// only describe the flight (latitude, longitude, alpha, beta: four `atan2`); for the
    /// inner stages of an integrator step, whose loads nobody reads.
    #[inline]
    pub fn stage_derivative(&self, t_s: f64, x: &State, mode: Mode, u: &Inputs) -> State {
        self.derivative_with::<false>(t_s, x, mode, u).0
    }

    /// [`Self::derivative`]; with `ANGLES = false` the loads' `lat_rad`, `lon_rad`,
    /// `alpha_rad` and `beta_rad` are left at 0 (nothing else depends on them).
    #[inline(always)]
    fn derivative_with<const ANGLES: bool>(
        &self,
        t_s: f64,
        x: &State,
        mode: Mode,
        u: &Inputs,
    ) -> (State, Loads) {
        let veh = &self.vehicle;
        let v_eci = x.v_eci_mps();
        let r_eci = x.r_eci_m();
        let omega_b = x.omega_b_radps();
        let q = x.q_b_to_eci();
        let prop = x.prop();

        // Frames: ECI -> ECF (eq. 3.1), body -> ECI (eq. 3.15 form).
        let c_eci_to_ecf = dcm_eci_to_ecf(self.planet.omega_radps * t_s);
        let c_b_to_eci = dcm_b_to_ref_from_quat(&q);
        let c_eci_to_b = c_b_to_eci.transpose();
        let omega_e = self.planet.omega_vec();
        let r_ecf = c_eci_to_ecf * r_eci;
        let (geo, trig) = self.planet.ecf_to_geodetic_trig(&r_ecf, ANGLES);
        let c_ecf_to_ned =
            frames::dcm_ecf_to_ned_trig(trig.sin_lat, trig.cos_lat, trig.sin_lon, trig.cos_lon);

        // Atmosphere at the geometric altitude; the air turns with the Earth and blows with
        // the wind, so v_air = v - omega_E x r - wind (eq. 3.50 extended).
        let atm = ussa76(self.hold.atmosphere_alt_m.unwrap_or(geo.alt_m));
        let a_sound = speed_of_sound_or_extended_mps(&atm);
        let v_rel_eci = v_eci - omega_e.cross(&r_eci);
        let v_ned = if ANGLES {
            c_ecf_to_ned * (c_eci_to_ecf * v_rel_eci)
        } else {
            Vector3::zeros() // only the loads report it
        };
        let mut v_air_b = c_eci_to_b * v_rel_eci;
        if !matches!(self.wind, Wind::None) {
            let wind_ned = self.wind.ned_mps(geo.alt_m);
            v_air_b -=
                c_eci_to_b * (c_eci_to_ecf.transpose() * (c_ecf_to_ned.transpose() * wind_ned));
        }
        let omega_air_b = omega_b - c_eci_to_b * omega_e;

        // Propulsion and mass properties.
        let mut pout = veh.propulsion.evaluate(t_s, &prop, atm.pressure_pa);
        if let Some(thrust_n) = self.hold.thrust_n {
            pout.thrust_n = thrust_n;
            pout.d_state = [0.0; PROP_STATES];
            pout.mass_flow_kgps = 0.0;
        }
        let (mp, j_dot) = veh.mass_props(&prop, &pout.d_state);
        let m = mp.mass_kg;
        let x_cg = mp.cg_from_nose_m;

        // Thrust along the (gimballed) nozzle axis at the gimbal point (eq. 3.72-3.73).
        let (f_thr, m_thr) = match &veh.tvc {
            Some(tvc) => {
                let lim = tvc.max_deflection_rad;
                let (dt, dp) = (
                    u.tvc_pitch_rad.clamp(-lim, lim),
                    u.tvc_yaw_rad.clamp(-lim, lim),
                );
                let t = pout.thrust_n;
                let f = Vector3::new(t * dp.cos() * dt.cos(), t * dp.sin(), t * dt.sin());
                let r_gim = Vector3::new(x_cg - tvc.gimbal_from_nose_m, 0.0, 0.0);
                (f, r_gim.cross(&f))
            }
            None if veh.thrust_misalignment_rad == [0.0, 0.0] => {
                (Vector3::new(pout.thrust_n, 0.0, 0.0), Vector3::zeros())
            }
            // A fixed misalignment: eq. 3.72-3.73 with the angles of the mounting error, at the
            // nozzle.
            None => {
                let [dt, dp] = veh.thrust_misalignment_rad;
                let t = pout.thrust_n;
                let f = Vector3::new(t * dp.cos() * dt.cos(), t * dp.sin(), t * dt.sin());
                let r_noz = Vector3::new(x_cg - veh.propulsion.nozzle_from_nose_m(), 0.0, 0.0);
                (f, r_noz.cross(&f))
            }
        };

        // Aerodynamics (eq. 3.48-3.68) and fins (3.4.3).
        let power_on = pout.thrust_n > 0.0;
        let aero = veh.aero.evaluate_with::<ANGLES>(
            &v_air_b,
            &omega_air_b,
            atm.density_kgpm3,
            a_sound,
            x_cg,
            power_on,
        );
        let fin = match &veh.fins {
            Some(f) => f.loads(
                &u.fin_delta_rad,
                &v_air_b,
                &omega_air_b,
                atm.density_kgpm3,
                x_cg,
            ),
            None => Default::default(),
        };

        // Gravitation at the c.g. (eq. 3.32-3.39).
        let g_eci = self.planet.gravitation(&r_eci);
        let mut f_b = aero.force_b_n + f_thr + fin.force_b_n;
        // The canopy (model/recovery.rs) pulls at its anchor once ejected.
        let mut f_canopy = Vector3::zeros();
        let mut m_canopy = Vector3::zeros();
        if let (Some(rec), Some(t_ej)) = (&veh.recovery, u.canopy_ejection_t_s) {
            if t_s > t_ej {
                f_canopy = super::recovery::canopy_drag_b_n(
                    rec.cd_area_m2(t_s - t_ej),
                    atm.density_kgpm3,
                    &v_air_b,
                );
                m_canopy =
                    super::recovery::canopy_moment_b_nm(&f_canopy, rec.attach_from_nose_m, x_cg);
                f_b += f_canopy;
            }
        }
        // eq. 3.23
        let mut a_eci = c_b_to_eci * f_b / m + g_eci;
        let mut m_b = aero.moment_b_nm + m_thr + fin.moment_b_nm;
        if u.canopy_ejection_t_s.is_some() {
            m_b += m_canopy;
        }
        if veh.dry_cg_offset_yz_m != [0.0, 0.0] {
            // Forces acting on the body axis have the extra moment r_axis x F about a c.g.
            // off the axis by e: r_axis = -e (the uneven mass, CONVENTIONS.md).
            let [ey, ez] = veh.cg_offset_yz_m(m);
            m_b += Vector3::new(0.0, -ey, -ez).cross(&f_b);
        }
        // eq. 3.30 with the inertia tensor's rate: J w_dot = M - w x (J w) - J_dot w
        let j = mp.inertia_kgm2;
        let mut omega_dot =
            solve_inertia(&j, &(m_b - omega_b.cross(&(j * omega_b)) - j_dot * omega_b));

        let mut rail_accel = 0.0;
        let mut rail_s = 0.0;
        match mode {
            Mode::Rail => {
                // Constrain the Earth-relative motion to the rail: keep the along-rail part of
                // the relative acceleration, held at zero on the pad while it points down.
                let rail_dir_eci = c_eci_to_ecf.transpose() * self.rail.dir_ecf;
                let coriolis_centrifugal =
                    2.0 * omega_e.cross(&v_rel_eci) + omega_e.cross(&omega_e.cross(&r_eci));
                let a_rel = a_eci - coriolis_centrifugal;
                let along = rail_dir_eci.dot(&a_rel);
                let v_s = rail_dir_eci.dot(&v_rel_eci);
                rail_s = self.rail.dir_ecf.dot(&(r_ecf - self.rail.r0_ecf_m));
                let mut a_s = along;
                if self.rail.friction_coefficient > 0.0 {
                    // Coulomb friction on the normal load (specific force across the rail).
                    let normal = (a_rel - rail_dir_eci * along).norm();
                    let fr = self.rail.friction_coefficient * normal;
                    if v_s > 1e-9 {
                        a_s -= fr;
                    } else if a_s.abs() <= fr {
                        a_s = 0.0;
                    } else {
                        a_s -= fr.copysign(a_s);
                    }
                }
                // Resting on the pad: held while the net force points down the rail. The
                // tolerances sit well above the roundoff of positions of 6.4e6 m (~1 nm) and
                // the nm-size stage offsets of an explicit RK on the turning Earth.
                if rail_s <= PAD_TOLERANCE_M && v_s <= PAD_TOLERANCE_MPS && a_s < 0.0 {
                    a_s = 0.0;
                }
                rail_accel = a_s;
                a_eci = rail_dir_eci * a_s + coriolis_centrifugal;
                omega_dot = Vector3::zeros(); // the body turns with the Earth
            }
            Mode::Landed => {
                a_eci = omega_e.cross(&omega_e.cross(&r_eci));
                omega_dot = Vector3::zeros();
            }
            Mode::Free => {}
        }

        // eq. 3.13: q_dot = 1/2 q (x) [0, omega_b]
        let q_dot = quat_derivative(&q, &omega_b);
        let mut d = [0.0; N_STATES];
        d[0..3].copy_from_slice(a_eci.as_slice());
        d[3..6].copy_from_slice(v_eci.as_slice()); // eq. 3.24
        d[6..9].copy_from_slice(omega_dot.as_slice());
        d[9] = q_dot.w;
        d[10] = q_dot.i;
        d[11] = q_dot.j;
        d[12] = q_dot.k;
        d[13..].copy_from_slice(&pout.d_state);

        let loads = Loads {
            alt_m: geo.alt_m,
            lat_rad: geo.lat_rad,
            lon_rad: geo.lon_rad,
            density_kgpm3: atm.density_kgpm3,
            pressure_pa: atm.pressure_pa,
            temperature_k: atm.temperature_k,
            speed_of_sound_mps: a_sound,
            alpha_rad: aero.alpha_rad,
            beta_rad: aero.beta_rad,
            airspeed_mps: aero.airspeed_mps,
            mach: aero.mach,
            qbar_pa: aero.qbar_pa,
            thrust_n: pout.thrust_n,
            mass_kg: m,
            cg_from_nose_m: x_cg,
            phase: Some(pout.phase),
            mass_flow_kgps: pout.mass_flow_kgps,
            force_aero_b_n: aero.force_b_n,
            force_thrust_b_n: f_thr,
            force_fins_b_n: fin.force_b_n,
            moment_aero_b_nm: aero.moment_b_nm,
            moment_thrust_b_nm: m_thr,
            moment_fins_b_nm: fin.moment_b_nm,
            force_canopy_b_n: f_canopy,
            moment_canopy_b_nm: m_canopy,
            gravity_eci_mps2: g_eci,
            accel_eci_mps2: a_eci,
            specific_force_b_mps2: c_eci_to_b * (a_eci - g_eci),
            omega_dot_b_radps2: omega_dot,
            rail_accel_mps2: rail_accel,
            rail_s_m: rail_s,
            v_ned_mps: v_ned,
        };
        (State(d), loads)
    }

    /// Distance travelled along the rail by a state at time t (as [`Loads::rail_s_m`]).
    #[inline]
    pub fn rail_s_m(&self, t_s: f64, x: &State) -> f64 {
        let r_ecf = dcm_eci_to_ecf(self.planet.omega_radps * t_s) * x.r_eci_m();
        self.rail.dir_ecf.dot(&(r_ecf - self.rail.r0_ecf_m))
    }

    /// Geodetic position of a state at time t.
    pub fn geodetic(&self, t_s: f64, x: &State) -> Geodetic {
        let r_ecf = dcm_eci_to_ecf(self.planet.omega_radps * t_s) * x.r_eci_m();
        self.planet.ecf_to_geodetic(&r_ecf)
    }
}

/// J^-1 b for the inertia tensor J (eq. 3.30 solved for omega_dot): three divisions when J
/// is diagonal (the principal axes are the body axes, as in every preset), else the general
/// inverse; 0 when J is singular.
#[inline]
fn solve_inertia(j: &Matrix3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    let off_diagonal_zero = j[(0, 1)] == 0.0
        && j[(0, 2)] == 0.0
        && j[(1, 0)] == 0.0
        && j[(1, 2)] == 0.0
        && j[(2, 0)] == 0.0
        && j[(2, 1)] == 0.0;
    if off_diagonal_zero {
        let d = j.diagonal();
        if d.x != 0.0 && d.y != 0.0 && d.z != 0.0 {
            Vector3::new(b.x / d.x, b.y / d.y, b.z / d.z)
        } else {
            Vector3::zeros()
        }
    } else {
        j.try_inverse().unwrap_or_else(Matrix3::zeros) * b
    }
}
