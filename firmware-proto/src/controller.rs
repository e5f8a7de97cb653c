//! The fin controller: neutral, preprogrammed tilt sequence, or rate damping.
//!
//! Signs (docs/CONVENTIONS.md, fins A +y, B +z, C -y, D -z, positive deflection right-handed
//! about the fin's outward span axis):
//! - `delta_A - delta_C > 0` pitches the nose up (`q_dot > 0`),
//! - `delta_B - delta_D > 0` yaws it right (`r_dot > 0`),
//! - all four positive roll it negatively (`p_dot < 0`).
//!
//! Rate damping opposes each body rate with the combination that produces the opposite
//! moment:
//! - roll: all four fins `+k_p * p` (a positive roll rate gets a negative roll moment),
//! - pitch: `delta_A - delta_C = -k_q * q`, split as `delta_A = -k_q q / 2`, `delta_C = +k_q q / 2`,
//! - yaw: `delta_B - delta_D = -k_r * r`, split as `delta_B = -k_r r / 2`, `delta_D = +k_r r / 2`,
//!
//! summed per fin and clamped to the deflection limit (each fin on its own).

use crate::sequence::SequenceTable;
use protocol::message::{fresh, SensorFrame};

/// Controller mode; [`Mode::code`] is what `Heartbeat::mode` carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Mode {
    /// All fins at zero, always.
    #[default]
    Neutral,
    /// The preprogrammed tilt sequence, in time since the detected launch.
    Sequence,
    /// Closed-loop body-rate damping from the gyro, after the launch.
    RateDamping,
}

impl Mode {
    /// 0 neutral, 1 tilt sequence, 2 rate damping.
    pub const fn code(self) -> u8 {
        match self {
            Mode::Neutral => 0,
            Mode::Sequence => 1,
            Mode::RateDamping => 2,
        }
    }

    pub const fn from_code(code: u8) -> Option<Mode> {
        match code {
            0 => Some(Mode::Neutral),
            1 => Some(Mode::Sequence),
            2 => Some(Mode::RateDamping),
            _ => None,
        }
    }
}

/// Rate-damping gains: rad of deflection per rad/s of body rate (i.e. seconds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    pub k_p: f32,
    pub k_q: f32,
    pub k_r: f32,
}

impl Default for Gains {
    /// 0.05 s on roll, 0.1 s on pitch and yaw: 1 rad/s of roll rate asks ~2.9 deg per fin.
    fn default() -> Self {
        Gains {
            k_p: 0.05,
            k_q: 0.1,
            k_r: 0.1,
        }
    }
}

/// Clamp to `[-limit, limit]`; NaN becomes 0 and a bad limit (NaN, negative) means 0. Never
/// panics, unlike `f32::clamp` on a bad range.
pub fn clamp_sym(x: f32, limit: f32) -> f32 {
    let limit = if limit > 0.0 { limit } else { 0.0 };
    if x.is_nan() {
        0.0
    } else if x > limit {
        limit
    } else if x < -limit {
        -limit
    } else {
        x
    }
}

/// Each fin clamped to `[-limit, limit]` (NaN to 0).
pub fn clamp_fins(fins: [f32; 4], limit: f32) -> [f32; 4] {
    fins.map(|f| clamp_sym(f, limit))
}

/// The damping mix for body rates `[p, q, r]` (rad/s), before clamping: fins A, B, C, D.
/// A non-finite rate contributes nothing.
pub fn damping_mix(gyro_radps: [f32; 3], gains: &Gains) -> [f32; 4] {
    let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
    let [p, q, r] = gyro_radps.map(finite);
    let roll = finite(gains.k_p * p);
    let pitch = finite(-gains.k_q * q); // wanted delta_A - delta_C
    let yaw = finite(-gains.k_r * r); // wanted delta_B - delta_D
    [
        roll + 0.5 * pitch,
        roll + 0.5 * yaw,
        roll - 0.5 * pitch,
        roll - 0.5 * yaw,
    ]
}

/// The controller: a mode, its settings, and the last fresh gyro sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Controller {
    pub mode: Mode,
    pub gains: Gains,
    /// Deflection limit, rad (> 0).
    pub max_fin_rad: f32,
    pub sequence: SequenceTable,
    last_gyro_radps: [f32; 3],
}

impl Controller {
    pub fn new(mode: Mode, gains: Gains, max_fin_rad: f32, sequence: SequenceTable) -> Self {
        Controller {
            mode,
            gains,
            max_fin_rad,
            sequence,
            last_gyro_radps: [0.0; 3],
        }
    }

    /// Forget the held gyro sample (a new run).
    pub fn reset(&mut self) {
        self.last_gyro_radps = [0.0; 3];
    }

    /// Whether the output is closed-loop for this launch state.
    pub fn closed_loop(&self, launched: bool) -> bool {
        self.mode == Mode::RateDamping && launched
    }

    /// The rate-damping mix of the last fresh gyro sample, clamped: what [`Mode::RateDamping`]
    /// commands in flight (the board's controller check runs it on the pad).
    pub fn damping_output(&self) -> [f32; 4] {
        clamp_fins(
            damping_mix(self.last_gyro_radps, &self.gains),
            self.max_fin_rad,
        )
    }

    /// Fin angles A-D answering `frame`, given the detected launch time `t_L` (frame time, us).
    /// Always within the deflection limit.
    pub fn update(&mut self, frame: &SensorFrame, launch_us: Option<u64>) -> [f32; 4] {
        if frame.fresh & fresh::GYRO != 0 {
            self.last_gyro_radps = frame.gyro_radps;
        }
        let Some(t_l) = launch_us else {
            return [0.0; 4];
        };
        let raw = match self.mode {
            Mode::Neutral => [0.0; 4],
            Mode::Sequence => {
                // Time since the launch; a frame before t_L (not possible once detected,
                // except on a reset run) is negative and samples zero.
                let since = if frame.time_us >= t_l {
                    i64::try_from(frame.time_us - t_l).unwrap_or(i64::MAX)
                } else {
                    i64::try_from(t_l - frame.time_us)
                        .map(|d| -d)
                        .unwrap_or(i64::MIN)
                };
                self.sequence.sample(since)
            }
            Mode::RateDamping => return self.damping_output(),
        };
        clamp_fins(raw, self.max_fin_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::{parse_sequence, SequenceTable};

    /// Moment direction (sign of p_dot, q_dot, r_dot) a fin set produces, per CONVENTIONS:
    /// only the combinations named there.
    fn moment_signs(f: [f32; 4]) -> [f32; 3] {
        let [a, b, c, d] = f;
        [-(a + b + c + d), a - c, b - d]
    }

    fn damping(gyro: [f32; 3]) -> [f32; 4] {
        let mut c = Controller::new(
            Mode::RateDamping,
            Gains::default(),
            15f32.to_radians(),
            SequenceTable::new(),
        );
        let f = SensorFrame {
            fresh: fresh::ALL,
            gyro_radps: gyro,
            ..Default::default()
        };
        c.update(&f, Some(0))
    }

    #[test]
    fn positive_roll_rate_gets_all_four_fins_positive_and_a_negative_roll_moment() {
        let f = damping([1.0, 0.0, 0.0]);
        assert!(f.iter().all(|&x| x > 0.0), "{f:?}");
        assert!(f.iter().all(|&x| (x - 0.05).abs() < 1e-7));
        let m = moment_signs(f);
        assert!(m[0] < 0.0 && m[1] == 0.0 && m[2] == 0.0, "{m:?}");
        let m = moment_signs(damping([-1.0, 0.0, 0.0]));
        assert!(m[0] > 0.0);
    }

    #[test]
    fn pitch_rate_is_opposed_through_a_minus_c() {
        let f = damping([0.0, 1.0, 0.0]);
        assert!(
            f[0] < 0.0 && f[2] > 0.0 && f[1] == 0.0 && f[3] == 0.0,
            "{f:?}"
        );
        assert!((f[0] - f[2] + 0.1).abs() < 1e-7); // delta_A - delta_C = -k_q q
        let m = moment_signs(f);
        assert!(m[1] < 0.0 && m[0] == 0.0 && m[2] == 0.0, "{m:?}");
        assert!(moment_signs(damping([0.0, -2.0, 0.0]))[1] > 0.0);
    }

    #[test]
    fn yaw_rate_is_opposed_through_b_minus_d() {
        let f = damping([0.0, 0.0, 1.0]);
        assert!(
            f[1] < 0.0 && f[3] > 0.0 && f[0] == 0.0 && f[2] == 0.0,
            "{f:?}"
        );
        assert!((f[1] - f[3] + 0.1).abs() < 1e-7);
        let m = moment_signs(f);
        assert!(m[2] < 0.0 && m[0] == 0.0 && m[1] == 0.0, "{m:?}");
    }

    #[test]
    fn combined_rates_mix_and_clamp_per_fin() {
        let f = damping([0.2, 0.4, -0.6]);
        let m = moment_signs(f);
        assert!(m[0] < 0.0 && m[1] < 0.0 && m[2] > 0.0, "{m:?}");
        let max = 15f32.to_radians();
        let f = damping([100.0, -100.0, 100.0]);
        assert!(f.iter().all(|x| x.abs() <= max), "{f:?}");
        assert_eq!(f[0], max);
        // Non-finite rates contribute nothing.
        assert_eq!(damping([f32::NAN, f32::INFINITY, 0.0]), [0.0; 4]);
    }

    #[test]
    fn damping_is_off_before_the_launch_and_holds_a_stale_gyro() {
        let mut c = Controller::new(
            Mode::RateDamping,
            Gains::default(),
            0.3,
            SequenceTable::new(),
        );
        let mut f = SensorFrame {
            fresh: fresh::ALL,
            gyro_radps: [1.0, 0.0, 0.0],
            ..Default::default()
        };
        assert_eq!(c.update(&f, None), [0.0; 4]);
        assert!(!c.closed_loop(false) && c.closed_loop(true));
        f.fresh = fresh::ACCEL;
        f.gyro_radps = [0.0; 3]; // not fresh: the last fresh sample (p = 1) is used
        assert!(c.update(&f, Some(0)).iter().all(|&x| x > 0.0));
    }

    #[test]
    fn neutral_is_zero_always() {
        let mut c = Controller::new(Mode::Neutral, Gains::default(), 0.3, SequenceTable::new());
        let f = SensorFrame {
            fresh: fresh::ALL,
            gyro_radps: [5.0, 5.0, 5.0],
            ..Default::default()
        };
        assert_eq!(c.update(&f, Some(0)), [0.0; 4]);
        assert_eq!(c.update(&f, None), [0.0; 4]);
    }

    #[test]
    fn sequence_runs_in_time_since_the_launch() {
        let mut t = SequenceTable::new();
        parse_sequence(
            "t_s,fin_a_deg,fin_b_deg,fin_c_deg,fin_d_deg,tvc_pitch_deg,tvc_yaw_deg\n0.1,5,0,-5,0,0,0\n0.2,30,0,0,0,0,0\n",
            &mut t,
        )
        .unwrap();
        let max = 15f32.to_radians();
        let mut c = Controller::new(Mode::Sequence, Gains::default(), max, t);
        let at = |c: &mut Controller, time_us, launch| {
            let f = SensorFrame {
                time_us,
                fresh: fresh::ALL,
                ..Default::default()
            };
            c.update(&f, launch)
        };
        // Before the launch: zero, whatever the time.
        assert_eq!(at(&mut c, 5_000_000, None), [0.0; 4]);
        // Launch at 1 s: zero until 1.1 s, then the pitch-up pair (A - C > 0), then clamped.
        assert_eq!(at(&mut c, 1_099_999, Some(1_000_000)), [0.0; 4]);
        let f = at(&mut c, 1_100_000, Some(1_000_000));
        assert!((f[0] - 5f32.to_radians()).abs() < 1e-6 && (f[2] + 5f32.to_radians()).abs() < 1e-6);
        assert!(moment_signs(f)[1] > 0.0);
        assert_eq!(at(&mut c, 9_000_000, Some(1_000_000))[0], max);
        // A frame before t_L samples negative time: zero.
        assert_eq!(at(&mut c, 0, Some(1_000_000)), [0.0; 4]);
    }

    #[test]
    fn clamp_never_panics() {
        assert_eq!(clamp_sym(1.0, f32::NAN), 0.0);
        assert_eq!(clamp_sym(1.0, -1.0), 0.0);
        assert_eq!(clamp_sym(f32::NAN, 1.0), 0.0);
        assert_eq!(clamp_sym(f32::NEG_INFINITY, 1.0), -1.0);
        assert_eq!(clamp_sym(0.5, f32::INFINITY), 0.5);
    }

    #[test]
    fn mode_codes_round_trip() {
        for m in [Mode::Neutral, Mode::Sequence, Mode::RateDamping] {
            assert_eq!(Mode::from_code(m.code()), Some(m));
        }
        assert_eq!(Mode::from_code(3), None);
    }
}
