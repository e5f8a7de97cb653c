//! Apogee detection and the deploy output, from the board's own sensors (frame time).
//!
//! After the launch is detected ([`crate::launch`]) the detector waits for the **coast**: the
//! axial specific force `accel_mps2[0]` at or below `coast_accel_mps2` (drag only, the motor
//! is out) on consecutive fresh accelerometer samples for `coast_hold_us`. While coasting it
//! low-passes the static pressure (first order, time constant `baro_tau_us`, on the frames'
//! `time_us`) and keeps the filtered minimum; **apogee** is declared on the first fresh
//! barometer sample whose filtered pressure has risen `descent_margin_pa` above that minimum
//! (the vehicle is descending: about 12 Pa per metre near the ground), and never earlier than
//! `lockout_us` after the launch. A **timer backup** deploys `backup_us` after the launch
//! whatever the sensors say (a barometer that froze or dropped out, a coast never seen).
//!
//! The DEPLOY output latches for the run ([`crate::Board::reset_run`] re-arms it). Without a
//! fresh barometer sample nothing but the timer can fire; NaN samples are ignored.
//!
//! No `powf` (no libm in `no_std`): the detector works on pressure, not on an altitude.

use protocol::message::{fresh, SensorFrame};

/// Apogee detection settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApogeeConfig {
    /// Axial specific force at or below which the vehicle coasts, m/s^2.
    pub coast_accel_mps2: f32,
    /// How long the coast must be seen, us.
    pub coast_hold_us: u64,
    /// Time constant of the pressure low-pass, us.
    pub baro_tau_us: u64,
    /// Rise of the filtered pressure above its minimum that means descending, Pa.
    pub descent_margin_pa: f32,
    /// No barometric apogee earlier than this after the launch, us.
    pub lockout_us: u64,
    /// Timer backup: deploy this long after the launch, us.
    pub backup_us: u64,
}

impl Default for ApogeeConfig {
    /// Coast below 1 m/s^2 for 50 ms, 0.2 s pressure filter (the BMP388's 1.3 Pa rms noise at
    /// 50 Hz becomes ~0.3 Pa), 12 Pa (about 1 m) of descent, 1 s lockout, 8 s timer backup
    /// (ELEKTRON I's apogee comes ~5.6 s after the launch).
    fn default() -> Self {
        ApogeeConfig {
            coast_accel_mps2: 1.0,
            coast_hold_us: 50_000,
            baro_tau_us: 200_000,
            descent_margin_pa: 12.0,
            lockout_us: 1_000_000,
            backup_us: 8_000_000,
        }
    }
}

/// Why the board deployed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeployReason {
    /// Barometric apogee while coasting.
    Apogee,
    /// The timer backup.
    Timer,
}

/// The detector's state for one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ApogeeDetector {
    cfg: ApogeeConfig,
    /// First fresh accelerometer sample of the current coast run.
    coast_start_us: Option<u64>,
    coasting: bool,
    /// Filtered pressure and the time of its last update.
    filtered_pa: Option<(f32, u64)>,
    min_pa: f32,
    deployed: Option<(u64, DeployReason)>,
}

impl ApogeeDetector {
    pub fn new(cfg: ApogeeConfig) -> Self {
        ApogeeDetector {
            cfg,
            coast_start_us: None,
            coasting: false,
            filtered_pa: None,
            min_pa: f32::INFINITY,
            deployed: None,
        }
    }

    pub fn config(&self) -> &ApogeeConfig {
        &self.cfg
    }

    /// Back on the pad (a new run).
    pub fn reset(&mut self) {
        *self = ApogeeDetector::new(self.cfg);
    }

    /// When and why the deploy output was raised (frame time, us).
    pub fn deployed(&self) -> Option<(u64, DeployReason)> {
        self.deployed
    }

    pub fn coasting(&self) -> bool {
        self.coasting
    }

    /// Feed one frame with the detected launch time `t_L` (None on the pad). Returns the
    /// reason on the frame that raises the output (only once).
    pub fn update(&mut self, f: &SensorFrame, launch_us: Option<u64>) -> Option<DeployReason> {
        let t_l = launch_us?;
        if self.deployed.is_some() {
            return None;
        }
        let t = f.time_us;
        let since = t.saturating_sub(t_l);
        // Pressure low-pass (runs from the launch on, so it has settled by the coast).
        if f.fresh & fresh::BARO != 0 && f.pressure_pa.is_finite() {
            let p = f.pressure_pa;
            let filtered = match self.filtered_pa {
                Some((y, t0)) if t > t0 => {
                    let dt = (t - t0) as f32;
                    let a = dt / (self.cfg.baro_tau_us as f32 + dt);
                    y + a * (p - y)
                }
                Some((y, _)) => y,
                None => p,
            };
            self.filtered_pa = Some((filtered, t));
            if self.coasting {
                if filtered < self.min_pa {
                    self.min_pa = filtered;
                }
                if since >= self.cfg.lockout_us
                    && filtered - self.min_pa >= self.cfg.descent_margin_pa
                {
                    self.deployed = Some((t, DeployReason::Apogee));
                    return Some(DeployReason::Apogee);
                }
            }
        }
        if f.fresh & fresh::ACCEL != 0 && !self.coasting {
            let ax = f.accel_mps2[0];
            if ax <= self.cfg.coast_accel_mps2 {
                let s = *self.coast_start_us.get_or_insert(t);
                if t.saturating_sub(s) >= self.cfg.coast_hold_us {
                    self.coasting = true;
                }
            } else {
                // Above the threshold, or NaN: not coasting (yet).
                self.coast_start_us = None;
            }
        }
        if since >= self.cfg.backup_us {
            self.deployed = Some((t, DeployReason::Timer));
            return Some(DeployReason::Timer);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertical flight: thrust for 1 s, then a coast with pressure falling to a minimum at
    /// `apogee_us` and rising again (12 Pa per metre, a parabola in altitude).
    fn frame(t_us: u64, apogee_us: u64, baro: bool) -> SensorFrame {
        let t = t_us as f32 * 1e-6;
        let ta = apogee_us as f32 * 1e-6;
        let alt = 150.0 - 0.5 * 9.81 * (t - ta) * (t - ta);
        SensorFrame {
            time_us: t_us,
            fresh: fresh::ACCEL | if baro { fresh::BARO } else { 0 },
            accel_mps2: [if t < 1.0 { 40.0 } else { -0.5 }, 0.0, 0.0],
            pressure_pa: 97_000.0 - 12.0 * alt,
            ..Default::default()
        }
    }

    fn fly(d: &mut ApogeeDetector, apogee_us: u64, baro: bool) -> Option<(u64, DeployReason)> {
        for k in 0..10_000u64 {
            let t = k * 2000;
            // Barometer at 50 Hz, every 10th frame.
            if let Some(r) = d.update(&frame(t, apogee_us, baro && k % 10 == 0), Some(0)) {
                return Some((t, r));
            }
        }
        None
    }

    #[test]
    fn apogee_is_found_shortly_after_the_pressure_minimum() {
        let mut d = ApogeeDetector::new(ApogeeConfig::default());
        let (t, r) = fly(&mut d, 5_000_000, true).unwrap();
        assert_eq!(r, DeployReason::Apogee);
        // 1 m of descent takes 0.45 s of free fall, plus the filter's lag (~0.2 s).
        assert!(t > 5_000_000 && t < 6_000_000, "{t}");
        assert_eq!(d.deployed(), Some((t, DeployReason::Apogee)));
        // Latched: nothing more.
        assert_eq!(d.update(&frame(t + 2000, 5_000_000, true), Some(0)), None);
    }

    #[test]
    fn without_a_barometer_the_timer_deploys() {
        let mut d = ApogeeDetector::new(ApogeeConfig::default());
        let (t, r) = fly(&mut d, 5_000_000, false).unwrap();
        assert_eq!((t, r), (8_000_000, DeployReason::Timer));
    }

    #[test]
    fn nothing_happens_on_the_pad_or_under_thrust() {
        let mut d = ApogeeDetector::new(ApogeeConfig::default());
        // On the pad (no launch), even past the backup time.
        assert_eq!(d.update(&frame(9_000_000, 0, true), None), None);
        // Apogee "at" 0.5 s while still under thrust (a pressure glitch): not coasting.
        let mut d = ApogeeDetector::new(ApogeeConfig::default());
        for k in 0..450u64 {
            assert_eq!(d.update(&frame(k * 2000, 500_000, true), Some(0)), None);
        }
        assert!(!d.coasting());
    }

    #[test]
    fn the_lockout_holds_an_early_baro_apogee_until_it_ends() {
        let cfg = ApogeeConfig {
            lockout_us: 7_000_000,
            ..Default::default()
        };
        let mut d = ApogeeDetector::new(cfg);
        let (t, r) = fly(&mut d, 3_000_000, true).unwrap();
        assert_eq!(r, DeployReason::Apogee);
        assert!((7_000_000..7_100_000).contains(&t), "{t}");
    }

    #[test]
    fn reset_rearms() {
        let mut d = ApogeeDetector::new(ApogeeConfig::default());
        fly(&mut d, 5_000_000, true).unwrap();
        d.reset();
        assert_eq!(d.deployed(), None);
        assert!(!d.coasting());
    }
}
