//! A small generator of pad + launch logs for the alignment and residual tests: a vertical
//! pad, a water-thrust step, a coast, white Gaussian noise of known sigma on every channel.
use super::log::{Channel, FlightLog, Metadata, Series, Stream};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const G_MPS2: f64 = 9.80665;
/// Thrust phase length and its specific force above the pad level.
pub const BURN_S: f64 = 0.12;
pub const THRUST_MPS2: f64 = 90.0;
pub const P0_PA: f64 = 95_000.0;
/// Pressure per metre of climb.
pub const DP_DH_PA_PER_M: f64 = 11.5;

#[derive(Clone, Debug)]
pub struct Gen {
    pub seed: u64,
    /// Launch in the log clock.
    pub launch_s: f64,
    /// Log clock span.
    pub t_end_s: f64,
    pub accel_hz: f64,
    pub gyro_hz: f64,
    pub baro_hz: f64,
    pub sigma_accel_mps2: f64,
    pub sigma_gyro_radps: f64,
    pub sigma_baro_pa: f64,
    /// Accelerometer starts this long after launch (None: at the log's start).
    pub accel_late_s: Option<f64>,
    /// Gyro samples missing in this log-clock span.
    pub gyro_dropout_s: Option<(f64, f64)>,
    /// A bump added to ay_mps2: (start since launch, end since launch, amplitude).
    pub bump_ay: Option<(f64, f64, f64)>,
}

impl Default for Gen {
    fn default() -> Self {
        Gen {
            seed: 1,
            launch_s: 5.1234,
            t_end_s: 9.0,
            accel_hz: 500.0,
            gyro_hz: 500.0,
            baro_hz: 50.0,
            sigma_accel_mps2: 0.04,
            sigma_gyro_radps: 0.003,
            sigma_baro_pa: 1.3,
            accel_late_s: None,
            gyro_dropout_s: None,
            bump_ay: None,
        }
    }
}

/// Altitude of the synthetic climb (m) at a time since launch.
fn altitude_m(tau: f64) -> f64 {
    if tau <= 0.0 {
        0.0
    } else if tau < BURN_S {
        0.5 * THRUST_MPS2 * tau * tau
    } else {
        let v = THRUST_MPS2 * BURN_S;
        let c = tau - BURN_S;
        0.5 * THRUST_MPS2 * BURN_S * BURN_S + v * c - 0.5 * G_MPS2 * c * c
    }
}

/// The noise-free channel values (the prediction a perfect model would give).
pub fn truth(ch: Channel, tau: f64) -> f64 {
    match ch {
        Channel::Ax => {
            if tau < 0.0 {
                G_MPS2
            } else if tau < BURN_S {
                G_MPS2 + THRUST_MPS2
            } else {
                -1.5 * (-(tau - BURN_S)).exp()
            }
        }
        Channel::Ay | Channel::Az => 0.0,
        Channel::Gx => {
            if tau < 0.0 {
                0.0
            } else {
                0.2 * tau.min(2.0)
            }
        }
        Channel::Gy | Channel::Gz => 0.0,
        Channel::Mx | Channel::My | Channel::Mz => 0.0,
        Channel::P => P0_PA - DP_DH_PA_PER_M * altitude_m(tau),
    }
}

impl Gen {
    fn series(&self, stream: Stream, hz: f64, rng: &mut ChaCha8Rng, sigma: f64) -> Series {
        let n = (self.t_end_s * hz).floor() as usize;
        let noise = Normal::new(0.0, sigma).unwrap();
        let mut s = Series {
            stream,
            t_s: Vec::new(),
            row: Vec::new(),
            values: vec![Vec::new(); stream.channels().len()],
            clipped: Vec::new(),
            clip_rule: super::log::ClipRule::RepeatedExtreme,
        };
        for i in 0..=n {
            let t = i as f64 / hz;
            let tau = t - self.launch_s;
            let skip = match stream {
                Stream::Accel => self.accel_late_s.is_some_and(|l| tau < l),
                Stream::Gyro => self.gyro_dropout_s.is_some_and(|(a, b)| t > a && t < b),
                _ => false,
            };
            // The noise is drawn whether or not the sample is kept (same noise per seed).
            let vals: Vec<f64> = stream
                .channels()
                .iter()
                .map(|c| {
                    let mut v = truth(*c, tau) + noise.sample(rng);
                    if let (Channel::Ay, Some((a, b, amp))) = (c, self.bump_ay) {
                        if tau >= a && tau < b {
                            v += amp;
                        }
                    }
                    v
                })
                .collect();
            if skip {
                continue;
            }
            s.t_s.push(t);
            for (col, v) in s.values.iter_mut().zip(vals) {
                col.push(v);
            }
        }
        s
    }

    pub fn log(&self) -> FlightLog {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let streams = vec![
            self.series(
                Stream::Accel,
                self.accel_hz,
                &mut rng,
                self.sigma_accel_mps2,
            ),
            self.series(Stream::Gyro, self.gyro_hz, &mut rng, self.sigma_gyro_radps),
            self.series(Stream::Baro, self.baro_hz, &mut rng, self.sigma_baro_pa),
        ];
        // Through the text, as a recorded file would come.
        let log = FlightLog::from_streams("gen.csv", Metadata::default(), streams).unwrap();
        FlightLog::parse(&log.to_text(), "gen.csv").unwrap()
    }
}
