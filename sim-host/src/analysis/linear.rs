//! The linear model of thesis section 4.4: a trim condition, the Jacobians A and B of the
//! 13 states of eq. 4.3 and the inputs of eq. 4.4 by central differences, C = I, D = 0, the
//! eigenvalues with their modes named, and the zero-order-hold discrete model.
//!
//! The trim is the thesis' (4.3): vertical flight at a constant airspeed U in still air, the
//! thrust set to what holds the speed (drag plus weight; the thesis' A matrix has 2 g in its
//! velocity-quaternion entries, so its body force equalled the weight) and the atmosphere
//! held at the trim altitude ("the variations in air density were also neglected"); the
//! propellant state is frozen. A coasting trim (`Phase::Coast`) has no thrust and the
//! propellant state of burnout; it is not an equilibrium (the along-path deceleration is
//! reported), the linearisation is about that point of the trajectory.
use crate::model::dynamics::{Hold, Inputs, Mode, Model, State};
use crate::model::earth::Geodetic;
use crate::model::frames::dcm_b_to_ref_from_quat;
use crate::model::sequence::Commands;
use crate::model::sim::{free_initial_state, EventKind, Flight, InitialConditions, SiteConfig};
use crate::model::wind::Wind;
use nalgebra::{Complex, DMatrix, DVector, Quaternion, Vector3};

/// Number of states of eq. 4.3.
pub const N: usize = 13;

/// Names of the states of eq. 4.3, in order (ECI velocity, ECI position, inertial body
/// rates, quaternion body-to-ECI scalar first).
pub const STATE_NAMES: [&str; N] = [
    "vx_eci_mps",
    "vy_eci_mps",
    "vz_eci_mps",
    "x_eci_m",
    "y_eci_m",
    "z_eci_m",
    "p_radps",
    "q_radps",
    "r_radps",
    "q0",
    "q1",
    "q2",
    "q3",
];

/// The inputs of the linear model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputSet {
    /// Thrust-vector angles delta_theta, delta_psi (eq. 4.4), rad.
    Tvc,
    /// The four canard deflections A-D after the actuators, rad.
    Fins,
    /// No control input.
    None,
}

impl InputSet {
    /// The vehicle's inputs: its TVC if it has one, else its canards.
    pub fn of(model: &Model) -> InputSet {
        if model.vehicle.tvc.is_some() {
            InputSet::Tvc
        } else if model.vehicle.fins.is_some() {
            InputSet::Fins
        } else {
            InputSet::None
        }
    }
    pub fn names(&self) -> &'static [&'static str] {
        match self {
            InputSet::Tvc => &["tvc_pitch_rad", "tvc_yaw_rad"],
            InputSet::Fins => &["fin_a_rad", "fin_b_rad", "fin_c_rad", "fin_d_rad"],
            InputSet::None => &[],
        }
    }
    pub fn len(&self) -> usize {
        self.names().len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The model's inputs for an input vector `u` added to `base`.
    pub fn apply(&self, base: &Inputs, u: &[f64]) -> Inputs {
        let mut i = *base;
        match self {
            InputSet::Tvc => {
                i.tvc_pitch_rad += u[0];
                i.tvc_yaw_rad += u[1];
            }
            InputSet::Fins => {
                for (d, v) in i.fin_delta_rad.iter_mut().zip(u) {
                    *d += v;
                }
            }
            InputSet::None => {}
        }
        i
    }
    /// Commands for an offline flight with input vector `u`.
    pub fn commands(&self, u: &[f64]) -> Commands {
        let mut c = Commands::default();
        match self {
            InputSet::Tvc => {
                c.tvc_pitch_rad = u[0];
                c.tvc_yaw_rad = u[1];
            }
            InputSet::Fins => c.fin_rad.copy_from_slice(&u[..4]),
            InputSet::None => {}
        }
        c
    }
}

/// Powered (thrust holds the speed) or coasting trim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Powered,
    Coast,
}

/// What to trim at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrimSpec {
    /// Airspeed along the nose, vertical flight.
    pub speed_mps: f64,
    /// Height above the site's ground.
    pub altitude_m: f64,
    pub phase: Phase,
}

/// A trim condition and the held model about which the linear model is taken.
#[derive(Clone, Debug)]
pub struct Trim {
    pub model: Model,
    pub x: State,
    pub u: Inputs,
    pub inputs: InputSet,
    pub spec: TrimSpec,
    pub alt_msl_m: f64,
    pub density_kgpm3: f64,
    pub qbar_pa: f64,
    pub mach: f64,
    pub thrust_n: f64,
    pub mass_kg: f64,
    pub cg_from_nose_m: f64,
    pub inertia_kgm2: [f64; 3],
    /// Earth-relative acceleration along the flight path at the trim (0 when powered).
    pub along_path_accel_mps2: f64,
}

/// The Earth-relative acceleration along the Earth-relative velocity.
fn along_path_accel(model: &Model, x: &State, u: &Inputs) -> f64 {
    let (d, _) = model.derivative(0.0, x, Mode::Free, u);
    let w = model.planet.omega_vec();
    let r = x.r_eci_m();
    let v_rel = x.v_eci_mps() - w.cross(&r);
    let a = Vector3::new(d.0[0], d.0[1], d.0[2]);
    let a_rel = a - 2.0 * w.cross(&v_rel) - w.cross(&w.cross(&r));
    a_rel.dot(&v_rel.normalize())
}

/// The propellant state at burnout of the vehicle's nominal flight from `site`.
fn burnout_propellant(model: &Model, site: &SiteConfig) -> Result<[f64; 2], String> {
    let mut f = Flight::on_rail(model.clone(), site);
    let h = 1e-3;
    let mut n: u64 = 0;
    while f.event_time(EventKind::Burnout).is_none() {
        if f.finished() || n > 3_600_000 || !f.x.0.iter().all(|v| v.is_finite()) {
            return Err("the nominal flight ended before burnout (no coasting trim)".into());
        }
        f.step_rk4(h, &Commands::default());
        n += 1;
        f.t_s = n as f64 * h;
    }
    Ok(f.x.prop())
}

/// Find the trim condition of the thesis (see the module documentation).
pub fn trim(model: &Model, site: &SiteConfig, spec: &TrimSpec) -> Result<Trim, String> {
    if !(spec.speed_mps.is_finite() && spec.speed_mps > 0.0) {
        return Err(format!("speed must be > 0 m/s, got {}", spec.speed_mps));
    }
    if !spec.altitude_m.is_finite() {
        return Err("altitude must be finite".into());
    }
    let mut m = model.clone();
    m.wind = Wind::None;
    let alt_msl_m = site.alt_m + spec.altitude_m;
    let prop = match spec.phase {
        Phase::Powered => m.vehicle.propulsion.initial_state(),
        Phase::Coast => burnout_propellant(&m, site)?,
    };
    m.hold = Hold {
        thrust_n: Some(0.0),
        atmosphere_alt_m: Some(alt_msl_m),
    };
    // Nose up along the local vertical (pitch 90 deg against NED: body z points north),
    // climbing at U; the body turns with the air (no air-relative rate).
    let ic = InitialConditions {
        geodetic: Geodetic {
            lat_rad: site.lat_deg.to_radians(),
            lon_rad: site.lon_deg.to_radians(),
            alt_m: alt_msl_m,
        },
        v_ned_mps: Vector3::new(0.0, 0.0, -spec.speed_mps),
        euler_ned_rad: [0.0, 90f64.to_radians(), 0.0],
        omega_b_radps: Vector3::zeros(),
    };
    let mut x = free_initial_state(&m, &ic);
    x.0[13..].copy_from_slice(&prop);
    let c_b_to_eci = dcm_b_to_ref_from_quat(&x.q_b_to_eci());
    let omega_b = c_b_to_eci.transpose() * m.planet.omega_vec();
    x.0[6..9].copy_from_slice(omega_b.as_slice());
    let u = Inputs::default();
    let (_, l0) = m.derivative(0.0, &x, Mode::Free, &u);
    let mut along = along_path_accel(&m, &x, &u);
    let thrust_n = match spec.phase {
        Phase::Powered => {
            // The thrust acts along the nose, which is along the path at the trim: T/m
            // cancels the along-path deceleration exactly.
            let t = -along * l0.mass_kg;
            if t <= 0.0 {
                return Err(format!(
                    "no powered trim: drag and weight do not decelerate the vehicle at {} m/s",
                    spec.speed_mps
                ));
            }
            m.hold.thrust_n = Some(t);
            along = along_path_accel(&m, &x, &u);
            t
        }
        Phase::Coast => 0.0,
    };
    let (_, l) = m.derivative(0.0, &x, Mode::Free, &u);
    let (mp, _) = m.vehicle.mass_props(&prop, &[0.0; 2]);
    let d = mp.inertia_kgm2.diagonal();
    Ok(Trim {
        inputs: InputSet::of(&m),
        model: m,
        x,
        u,
        spec: *spec,
        alt_msl_m,
        density_kgpm3: l.density_kgpm3,
        qbar_pa: l.qbar_pa,
        mach: l.mach,
        thrust_n,
        mass_kg: l.mass_kg,
        cg_from_nose_m: l.cg_from_nose_m,
        inertia_kgm2: [d.x, d.y, d.z],
        along_path_accel_mps2: along,
    })
}

/// Central-difference Jacobian of `f: R^n -> R^m` at `x`, the step of component i being
/// `rel_step * max(|x_i|, 1)`: column i is (f(x + h e_i) - f(x - h e_i)) / 2h.
pub fn central_jacobian(
    f: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    x: &[f64],
    rel_step: f64,
) -> DMatrix<f64> {
    let m = f(x).len();
    let mut j = DMatrix::zeros(m, x.len());
    let mut xp = x.to_vec();
    for i in 0..x.len() {
        let h = rel_step * x[i].abs().max(1.0);
        xp[i] = x[i] + h;
        let fp = f(&xp);
        xp[i] = x[i] - h;
        let fm = f(&xp);
        xp[i] = x[i];
        for r in 0..m {
            j[(r, i)] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    j
}

/// The state derivative of eq. 4.1's nonlinear right-hand side: the first 13 components
/// of the model's derivative at (x13, u), the propellant state held at the trim's.
pub fn f13(trim: &Trim, x13: &[f64], u: &[f64]) -> Vec<f64> {
    let mut x = trim.x;
    x.0[..N].copy_from_slice(x13);
    let inputs = trim.inputs.apply(&trim.u, u);
    let (d, _) = trim.model.derivative(0.0, &x, Mode::Free, &inputs);
    d.0[..N].to_vec()
}

/// A continuous linear model x_dot = A x + B u, y = C x + D u (C = I, D = 0).
#[derive(Clone, Debug)]
pub struct Linear {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub inputs: InputSet,
}

/// A and B at the trim by central differences with relative step `rel_step`.
pub fn linearize(trim: &Trim, rel_step: f64) -> Linear {
    let x0: Vec<f64> = trim.x.0[..N].to_vec();
    let nu = trim.inputs.len();
    let u0 = vec![0.0; nu];
    let a = central_jacobian(&mut |x| f13(trim, x, &u0), &x0, rel_step);
    let b = if nu == 0 {
        DMatrix::zeros(N, 0)
    } else {
        central_jacobian(&mut |u| f13(trim, &x0, u), &u0, rel_step)
    };
    Linear {
        a,
        b,
        inputs: trim.inputs,
    }
}

/// A mode: an eigenvalue (with im >= 0 for a pair) and what it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode13 {
    pub re: f64,
    pub im: f64,
    /// "oscillatory pair", "real pole", "integrator" or "quaternion norm".
    pub kind: &'static str,
    /// The motion it mostly moves: "pitch", "yaw", "pitch/yaw", "roll", "axial speed",
    /// "position", "quaternion norm".
    pub motion: String,
}

impl Mode13 {
    /// Undamped natural frequency |lambda| (rad/s).
    pub fn natural_frequency_radps(&self) -> f64 {
        self.re.hypot(self.im)
    }
    /// Damping ratio -re / |lambda| (1 for a zero eigenvalue).
    pub fn damping_ratio(&self) -> f64 {
        let w = self.natural_frequency_radps();
        if w > 0.0 {
            -self.re / w
        } else {
            1.0
        }
    }
    /// "oscillatory pair (pitch)".
    pub fn label(&self) -> String {
        if self.kind == self.motion {
            self.kind.to_string()
        } else {
            format!("{} ({})", self.kind, self.motion)
        }
    }
}

/// Eigenvalues below this magnitude (1/s) are integrators: the position states, the
/// Earth-rotation and gravity-gradient couplings (about 1e-3 1/s and less).
pub const INTEGRATOR_TOL: f64 = 2e-3;

/// Imaginary parts up to this (rad/s) count as real: the Earth's rotation (7.3e-5 rad/s)
/// couples the pitch and yaw planes and splits their double real poles into pairs of that
/// order.
pub const OSCILLATION_TOL_RADPS: f64 = 1e-3;

/// The eigenvalues of A, sorted by real part (descending) then imaginary part.
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let mut ev: Vec<Complex<f64>> = a.clone().complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|x, y| {
        y.re.partial_cmp(&x.re)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(y.im.partial_cmp(&x.im).unwrap_or(std::cmp::Ordering::Equal))
    });
    ev
}

/// An eigenvector of A for the eigenvalue `lambda` by inverse iteration.
fn eigenvector(a: &DMatrix<f64>, lambda: Complex<f64>) -> DVector<Complex<f64>> {
    let n = a.nrows();
    let shift = lambda + Complex::new(1e-9 * (1.0 + lambda.norm()), 0.0);
    let mut m: DMatrix<Complex<f64>> = a.map(|v| Complex::new(v, 0.0));
    for i in 0..n {
        m[(i, i)] -= shift;
    }
    let lu = m.lu();
    let mut v = DVector::from_fn(n, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.05));
    for _ in 0..4 {
        match lu.solve(&v) {
            Some(w) if w.iter().all(|c| c.re.is_finite() && c.im.is_finite()) => {
                let norm = w.norm();
                if norm > 0.0 {
                    v = w.unscale(norm);
                }
            }
            _ => break,
        }
    }
    v
}

/// The modes of the linear model at a trim, one per real eigenvalue and one per pair.
pub fn modes(trim: &Trim, lin: &Linear) -> Vec<Mode13> {
    let ev = eigenvalues(&lin.a);
    let q = trim.x.q_b_to_eci();
    let c_eci_to_b = dcm_b_to_ref_from_quat(&q).transpose();
    let speed = trim.spec.speed_mps;
    let mut out = Vec::new();
    let mut norm_share = Vec::new();
    for &l in ev
        .iter()
        .filter(|l| l.im >= 0.0 || l.im.abs() <= OSCILLATION_TOL_RADPS)
    {
        let v = eigenvector(&lin.a, l);
        // Group weights of the eigenvector in physical units: attitude (body-axis angle of
        // the quaternion perturbation, rad), rates (rad/s divided by |lambda|), velocity in
        // body axes divided by U (rad of flow angle), position divided by U (s).
        let abs = |i: usize| v[i].norm();
        let dq = |i: usize| v[9 + i];
        // 2 q* ^-1 (x) dq: [norm, roll, pitch, yaw] parts (complex-linear in dq).
        let qc = [q.w, -q.i, -q.j, -q.k];
        let prod = |a: [f64; 4], b: [Complex<f64>; 4]| {
            [
                b[0] * a[0] - b[1] * a[1] - b[2] * a[2] - b[3] * a[3],
                b[1] * a[0] + b[0] * a[1] + b[3] * a[2] - b[2] * a[3],
                b[2] * a[0] - b[3] * a[1] + b[0] * a[2] + b[1] * a[3],
                b[3] * a[0] + b[2] * a[1] - b[1] * a[2] + b[0] * a[3],
            ]
        };
        let e = prod(qc, [dq(0), dq(1), dq(2), dq(3)]);
        let rate_scale = 1.0 / l.norm().max(1e-3);
        let vb: Vec<Complex<f64>> = (0..3)
            .map(|r| {
                (0..3)
                    .map(|c| v[c] * c_eci_to_b[(r, c)])
                    .sum::<Complex<f64>>()
                    / speed
            })
            .collect();
        let norm_w = e[0].norm();
        let roll = (2.0 * e[1].norm()).max(abs(6) * rate_scale);
        let pitch = (2.0 * e[2].norm())
            .max(abs(7) * rate_scale)
            .max(vb[2].norm());
        let yaw = (2.0 * e[3].norm())
            .max(abs(8) * rate_scale)
            .max(vb[1].norm());
        let axial = vb[0].norm();
        // Position as the speed it would take to move it in the mode's time scale.
        let position = (abs(3).hypot(abs(4)).hypot(abs(5))) * l.norm().max(INTEGRATOR_TOL) / speed;
        let groups = [
            ("quaternion norm", norm_w),
            ("roll", roll),
            ("pitch", pitch),
            ("yaw", yaw),
            ("axial speed", axial),
            ("position", position),
        ];
        let (mut best, mut wbest) = ("position", -1.0);
        for (n, w) in &groups[1..] {
            if *w > wbest {
                (best, wbest) = (n, *w);
            }
        }
        let motion =
            if (best == "pitch" && yaw > 0.3 * pitch) || (best == "yaw" && pitch > 0.3 * yaw) {
                "pitch/yaw".to_string()
            } else {
                best.to_string()
            };
        let kind = if l.norm() < INTEGRATOR_TOL {
            "integrator"
        } else if l.im > OSCILLATION_TOL_RADPS {
            "oscillatory pair"
        } else {
            "real pole"
        };
        let total: f64 = groups.iter().map(|g| g.1).sum();
        norm_share.push(if kind == "integrator" {
            norm_w / total.max(f64::MIN_POSITIVE)
        } else {
            -1.0
        });
        out.push(Mode13 {
            re: l.re,
            im: if kind == "oscillatory pair" {
                l.im
            } else {
                0.0
            },
            kind,
            motion,
        });
    }
    // The kinematics keep |q| (q . q_dot = 0): one zero eigenvalue is the quaternion-norm
    // direction, the integrator whose eigenvector moves the norm the most.
    if let Some((i, _)) = norm_share
        .iter()
        .enumerate()
        .filter(|(_, s)| **s > 0.0)
        .max_by(|a, b| a.1.partial_cmp(b.1).unwrap_or(std::cmp::Ordering::Equal))
    {
        out[i].kind = "quaternion norm";
        out[i].motion = "quaternion norm".into();
    }
    out
}

/// The short-period pair: the least damped oscillatory pair that moves pitch (or pitch and
/// yaw), else (at low speed, where it mixes with the flight path) the least damped
/// oscillatory pair that is not roll; `None` when there is none.
pub fn pitch_pair(modes: &[Mode13]) -> Option<&Mode13> {
    let least_damped = |f: &dyn Fn(&Mode13) -> bool| {
        modes
            .iter()
            .filter(|m| m.kind == "oscillatory pair" && f(m))
            .max_by(|a, b| a.re.partial_cmp(&b.re).unwrap_or(std::cmp::Ordering::Equal))
    };
    least_damped(&|m| m.motion.starts_with("pitch"))
        .or_else(|| least_damped(&|m| m.motion != "roll"))
}

/// A discrete model x[k+1] = Ad x[k] + Bd u[k] with the input held over each period.
#[derive(Clone, Debug)]
pub struct Discrete {
    pub dt_s: f64,
    pub ad: DMatrix<f64>,
    pub bd: DMatrix<f64>,
}

/// Zero-order-hold discretisation: exp([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]].
pub fn zoh(lin: &Linear, dt_s: f64) -> Discrete {
    let (n, m) = (lin.a.nrows(), lin.b.ncols());
    let mut big = DMatrix::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(&(&lin.a * dt_s));
    big.view_mut((0, n), (n, m)).copy_from(&(&lin.b * dt_s));
    let e = big.exp();
    Discrete {
        dt_s,
        ad: e.view((0, 0), (n, n)).into_owned(),
        bd: e.view((0, n), (n, m)).into_owned(),
    }
}

/// Pitch angle (body y, rad) of the attitude `q` relative to `q_ref`: 2 vec(q_ref^-1 q).y.
fn relative_pitch_rad(q_ref: &Quaternion<f64>, q: &Quaternion<f64>) -> f64 {
    let e = q_ref.conjugate() * q;
    2.0 * e.j * e.w.signum()
}

/// The thesis' check (figures 4.8-4.9): pitch angle and pitch rate after a pulse of input
/// `input` of `amplitude` held for `duration_s`, nonlinear (the held model minus its
/// unperturbed flight) and linear (the ZOH model at the same rate), sampled every step.
#[derive(Clone, Debug, Default)]
pub struct PulseResponse {
    pub t_s: Vec<f64>,
    pub pitch_nonlinear_rad: Vec<f64>,
    pub pitch_linear_rad: Vec<f64>,
    pub q_nonlinear_radps: Vec<f64>,
    pub q_linear_radps: Vec<f64>,
}

impl PulseResponse {
    /// Largest |linear - nonlinear| over the peak |nonlinear|, for (pitch, pitch rate).
    pub fn relative_errors(&self) -> (f64, f64) {
        let rel = |a: &[f64], b: &[f64]| {
            let peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let err = a
                .iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            err / peak
        };
        (
            rel(&self.pitch_nonlinear_rad, &self.pitch_linear_rad),
            rel(&self.q_nonlinear_radps, &self.q_linear_radps),
        )
    }
}

/// Fly the pulse (RK4 at `rate_hz`) on the nonlinear held model and on the linear model.
pub fn pulse_response(
    trim: &Trim,
    lin: &Linear,
    input: usize,
    amplitude: f64,
    duration_s: f64,
    horizon_s: f64,
    rate_hz: f64,
) -> PulseResponse {
    let h = 1.0 / rate_hz;
    let nu = trim.inputs.len();
    let disc = zoh(lin, h);
    let steps = (horizon_s * rate_hz).round() as usize;
    let mut reference = Flight::with_state(trim.model.clone(), trim.x, Mode::Free);
    let mut pulsed = reference.clone();
    let mut dx = DVector::<f64>::zeros(N);
    let q_star = trim.x.q_b_to_eci();
    let mut out = PulseResponse::default();
    let quiet = trim.inputs.commands(&vec![0.0; nu]);
    for k in 0..steps {
        let t = k as f64 * h;
        let mut u = vec![0.0; nu];
        if t < duration_s - 1e-12 {
            u[input] = amplitude;
        }
        reference.step_rk4(h, &quiet);
        pulsed.step_rk4(h, &trim.inputs.commands(&u));
        dx = &disc.ad * &dx + &disc.bd * DVector::from_vec(u);
        let t1 = (k + 1) as f64 * h;
        reference.t_s = t1;
        pulsed.t_s = t1;
        let dq_lin = Quaternion::new(
            q_star.w + dx[9],
            q_star.i + dx[10],
            q_star.j + dx[11],
            q_star.k + dx[12],
        );
        out.t_s.push(t1);
        out.pitch_nonlinear_rad.push(relative_pitch_rad(
            &reference.x.q_b_to_eci(),
            &pulsed.x.q_b_to_eci(),
        ));
        out.pitch_linear_rad
            .push(relative_pitch_rad(&q_star, &dq_lin));
        out.q_nonlinear_radps.push(pulsed.x.0[7] - reference.x.0[7]);
        out.q_linear_radps.push(dx[7]);
    }
    out
}

/// Trim, linearise and name the modes: what `sim-host linearize` prints.
pub fn state_space(
    model: &Model,
    site: &SiteConfig,
    spec: &TrimSpec,
    rel_step: f64,
) -> Result<(Trim, Linear, Vec<Mode13>), String> {
    let t = trim(model, site, spec)?;
    let lin = linearize(&t, rel_step);
    let m = modes(&t, &lin);
    Ok((t, lin, m))
}

/// A matrix as rows of numbers (for JSON).
pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect())
        .collect()
}

/// The trim as JSON.
pub fn trim_json(t: &Trim) -> serde_json::Value {
    serde_json::json!({
        "speed_mps": t.spec.speed_mps,
        "altitude_m": t.spec.altitude_m,
        "altitude_msl_m": t.alt_msl_m,
        "phase": match t.spec.phase { Phase::Powered => "powered", Phase::Coast => "coast" },
        "density_kgpm3": t.density_kgpm3,
        "qbar_pa": t.qbar_pa,
        "mach": t.mach,
        "thrust_n": t.thrust_n,
        "mass_kg": t.mass_kg,
        "cg_from_nose_m": t.cg_from_nose_m,
        "inertia_kgm2": t.inertia_kgm2,
        "along_path_accel_mps2": t.along_path_accel_mps2,
        "x": &t.x.0[..N],
        "u": vec![0.0; t.inputs.len()],
    })
}

#[cfg(test)]
mod tests;
