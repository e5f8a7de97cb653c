//! The error model of one sensor channel (three-axis or scalar), its drift-free schedule and
//! its random streams. Built once; `measure` does no allocation.
use super::config::{BaroConfig, SensorKind, VectorSensorConfig};
use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Stream ids: `sensor id * 16 + process`, so that each sensor, and within it the white noise
/// and each bias process, draws from its own ChaCha8 stream of the run seed. Adding a sensor
/// or a process never shifts another's draws.
pub const ACCEL_ID: u64 = 1;
pub const GYRO_ID: u64 = 2;
pub const MAG_ID: u64 = 3;
pub const BARO_ID: u64 = 4;
const NOISE: u64 = 0;
const RANDOM_WALK: u64 = 1;
const GAUSS_MARKOV: u64 = 2;
const TEMPERATURE: u64 = 3;

/// An independent, reproducible stream: ChaCha8 keyed by the run seed (expanded by
/// `seed_from_u64`, PCG32, portable), on stream `id`.
pub fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(id);
    r
}

#[inline]
fn normal(r: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(r)
}

/// Due on a drift-free schedule: sample k is due at k / rate, and tick n is at n / physics
/// rate, so tick n emits when `n * rate >= k * physics_rate` (exact for integer rates).
#[derive(Clone, Debug)]
pub struct Schedule {
    rate_hz: f64,
    physics_rate_hz: f64,
    next_k: u64,
}

impl Schedule {
    pub fn new(rate_hz: f64, physics_rate_hz: f64) -> Schedule {
        Schedule {
            rate_hz,
            physics_rate_hz,
            next_k: 0,
        }
    }

    /// Whether tick `n` emits a sample (call once per tick, in order).
    #[inline]
    pub fn due(&mut self, n: u64) -> bool {
        let t = n as f64 * self.rate_hz;
        if t >= self.next_k as f64 * self.physics_rate_hz {
            // rate <= physics rate, so at most one sample per tick; skip any missed ones.
            while t >= self.next_k as f64 * self.physics_rate_hz {
                self.next_k += 1;
            }
            true
        } else {
            false
        }
    }
}

/// Saturation and quantisation: the nearest multiple of `res` within [lo, hi] (or the value
/// clamped to [lo, hi] when `res` is 0).
#[derive(Clone, Copy, Debug)]
pub struct Adc {
    res: f64,
    lo: f64,
    hi: f64,
    n_lo: f64,
    n_hi: f64,
}

impl Adc {
    pub fn new(res: f64, lo: f64, hi: f64) -> Adc {
        let (n_lo, n_hi) = if res > 0.0 {
            // The extreme codes inside the range (a hair of tolerance for range/res rounding).
            ((lo / res - 1e-6).ceil(), (hi / res + 1e-6).floor())
        } else {
            (0.0, 0.0)
        };
        Adc {
            res,
            lo,
            hi,
            n_lo,
            n_hi,
        }
    }

    #[inline]
    pub fn convert(&self, v: f64) -> f64 {
        if self.res > 0.0 {
            (v / self.res).round().clamp(self.n_lo, self.n_hi) * self.res
        } else {
            v.clamp(self.lo, self.hi)
        }
    }
}

/// Bias processes of one axis set: random walk and first-order Gauss-Markov.
#[derive(Clone, Debug)]
struct BiasProcesses<const N: usize> {
    rw: [f64; N],
    rw_step: f64,
    rng_rw: ChaCha8Rng,
    gm: [f64; N],
    gm_phi: f64,
    gm_step: f64,
    rng_gm: ChaCha8Rng,
}

impl<const N: usize> BiasProcesses<N> {
    fn new(seed: u64, id: u64, dt_s: f64, random_walk: f64, instability: f64, tau_s: f64) -> Self {
        let mut rng_gm = stream(seed, id * 16 + GAUSS_MARKOV);
        let (gm_phi, gm_step, gm) = if instability > 0.0 {
            let phi = (-dt_s / tau_s).exp();
            // Started from the stationary distribution N(0, instability^2).
            let gm = std::array::from_fn(|_| instability * normal(&mut rng_gm));
            (phi, instability * (1.0 - phi * phi).sqrt(), gm)
        } else {
            (0.0, 0.0, [0.0; N])
        };
        BiasProcesses {
            rw: [0.0; N],
            rw_step: random_walk * dt_s.sqrt(),
            rng_rw: stream(seed, id * 16 + RANDOM_WALK),
            gm,
            gm_phi,
            gm_step,
            rng_gm,
        }
    }

    #[inline]
    fn value(&self, i: usize) -> f64 {
        self.rw[i] + self.gm[i]
    }

    /// Advance to the next sample.
    #[inline]
    fn advance(&mut self) {
        if self.rw_step > 0.0 {
            for b in self.rw.iter_mut() {
                *b += self.rw_step * normal(&mut self.rng_rw);
            }
        }
        if self.gm_step > 0.0 {
            for b in self.gm.iter_mut() {
                *b = self.gm_phi * *b + self.gm_step * normal(&mut self.rng_gm);
            }
        }
    }
}

/// A three-axis sensor's error model and schedule.
#[derive(Clone, Debug)]
pub struct VectorChannel {
    /// diag(1 + s) * C: truth (body axes) to sensor axes.
    pub gain: Matrix3<f64>,
    pub bias: Vector3<f64>,
    pub sigma: f64,
    adc: Adc,
    bias_proc: BiasProcesses<3>,
    rng_noise: ChaCha8Rng,
    pub schedule: Schedule,
    /// Latency in physics ticks.
    pub delay_ticks: usize,
}

impl VectorChannel {
    pub fn new<K: SensorKind>(
        c: &VectorSensorConfig<K>,
        id: u64,
        seed: u64,
        physics_rate_hz: f64,
        delay_ticks: usize,
    ) -> VectorChannel {
        let (misalign, scale) = (c.misalignment(), c.scale());
        let dt = 1.0 / c.rate_hz;
        VectorChannel {
            gain: Matrix3::from_diagonal(&scale) * misalign,
            bias: Vector3::from(c.bias),
            sigma: c.noise_sigma(),
            adc: Adc::new(c.resolution, -c.range, c.range),
            bias_proc: BiasProcesses::new(
                seed,
                id,
                dt,
                c.bias_random_walk,
                c.bias_instability,
                c.bias_correlation_s,
            ),
            rng_noise: stream(seed, id * 16 + NOISE),
            schedule: Schedule::new(c.rate_hz, physics_rate_hz),
            delay_ticks,
        }
    }

    /// One reading of the truth `x` (body axes). No allocation.
    #[inline]
    pub fn measure(&mut self, x: &[f64; 3]) -> [f64; 3] {
        let y = self.gain * Vector3::from(*x) + self.bias;
        let mut out = [0.0; 3];
        for (i, o) in out.iter_mut().enumerate() {
            let n = if self.sigma > 0.0 {
                self.sigma * normal(&mut self.rng_noise)
            } else {
                0.0
            };
            *o = self.adc.convert(y[i] + self.bias_proc.value(i) + n);
        }
        self.bias_proc.advance();
        out
    }
}

/// The barometer: pressure and temperature channels on one schedule.
#[derive(Clone, Debug)]
pub struct BaroChannel {
    gain: f64,
    bias: f64,
    sigma: f64,
    adc: Adc,
    bias_proc: BiasProcesses<1>,
    rng_noise: ChaCha8Rng,
    t_bias_k: f64,
    t_sigma_k: f64,
    t_adc: Adc,
    rng_t: ChaCha8Rng,
    pub schedule: Schedule,
    pub delay_ticks: usize,
}

impl BaroChannel {
    pub fn new(c: &BaroConfig, seed: u64, physics_rate_hz: f64, delay_ticks: usize) -> Self {
        let gain = match (c.scale_factor_ppm, c.scale_factor) {
            (_, Some(s)) => s,
            (Some(ppm), None) => 1.0 + ppm * 1e-6,
            (None, None) => 1.0,
        };
        BaroChannel {
            gain,
            bias: c.bias,
            sigma: c.noise_sigma(),
            adc: Adc::new(c.resolution, c.range[0], c.range[1]),
            bias_proc: BiasProcesses::new(
                seed,
                BARO_ID,
                1.0 / c.rate_hz,
                c.bias_random_walk,
                c.bias_instability,
                c.bias_correlation_s,
            ),
            rng_noise: stream(seed, BARO_ID * 16 + NOISE),
            t_bias_k: c.temperature_bias_k,
            t_sigma_k: c.temperature_noise_k,
            t_adc: Adc::new(
                c.temperature_resolution_k,
                c.temperature_range_c[0],
                c.temperature_range_c[1],
            ),
            rng_t: stream(seed, BARO_ID * 16 + TEMPERATURE),
            schedule: Schedule::new(c.rate_hz, physics_rate_hz),
            delay_ticks,
        }
    }

    /// One reading: (pressure Pa, temperature deg C) of the truth (Pa, deg C).
    #[inline]
    pub fn measure(&mut self, p_pa: f64, t_c: f64) -> (f64, f64) {
        let n = if self.sigma > 0.0 {
            self.sigma * normal(&mut self.rng_noise)
        } else {
            0.0
        };
        let p = self
            .adc
            .convert(self.gain * p_pa + self.bias + self.bias_proc.value(0) + n);
        self.bias_proc.advance();
        let nt = if self.t_sigma_k > 0.0 {
            self.t_sigma_k * normal(&mut self.rng_t)
        } else {
            0.0
        };
        (p, self.t_adc.convert(t_c + self.t_bias_k + nt))
    }
}
