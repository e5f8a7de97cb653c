//! The sensor suite's TOML schema: `SensorsConfig { accel, gyro, mag, baro }`, every key
//! optional, unknown keys refused, errors naming the key.
//!
//! Units are the model's SI units, per sensor: accelerometer m/s^2, gyro rad/s, magnetometer
//! microtesla, barometer Pa (its temperature channel K). Noise densities are per sqrt(Hz) of
//! those units; the white-noise standard deviation of one sample is
//! `noise_density * sqrt(rate_hz / 2)` (the sample's bandwidth is its Nyquist frequency).
//!
//! The defaults are a plausible hobby avionics board: a TDK InvenSense ICM-20948 (accel, gyro,
//! and its AK09916 magnetometer) and a Bosch BMP388 barometer, calibrated (no bias, scale or
//! alignment error). The datasheet figures used are named at each default below.
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::marker::PhantomData;

/// Standard gravity (m/s^2), for datasheet figures in g.
pub const G0_MPS2: f64 = 9.806_65;

/// The whole sensor suite (`--sensors FILE`, or a vehicle file's `[sensors]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorsConfig {
    /// Run seed: each sensor draws from its own ChaCha8 stream of this seed, so the same seed
    /// gives the same bits and adding or changing one sensor leaves the others' noise alone.
    pub seed: u64,
    /// Lateral position of the IMU (body y, z) off the body axis; its station along the axis is
    /// the vehicle's `structure.imu_from_nose_m`.
    pub imu_offset_yz_m: [f64; 2],
    /// Where the magnetometer's WMM field is evaluated: `"vehicle"` (at the c.g.'s geodetic
    /// position on each magnetometer sample, ~0.5 us each) or `"site"` (once, at the launch
    /// site).
    pub mag_field: MagFieldAt,
    pub accel: AccelConfig,
    pub gyro: GyroConfig,
    pub mag: MagConfig,
    pub baro: BaroConfig,
}

impl Default for SensorsConfig {
    fn default() -> Self {
        SensorsConfig {
            seed: 1,
            imu_offset_yz_m: [0.0, 0.0],
            mag_field: MagFieldAt::Vehicle,
            accel: AccelConfig::default(),
            gyro: GyroConfig::default(),
            mag: MagConfig::default(),
            baro: BaroConfig::default(),
        }
    }
}

/// Where the World Magnetic Model is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MagFieldAt {
    /// At the vehicle's current geodetic position, on each magnetometer tick (held between).
    Vehicle,
    /// Once, at the launch site, when the suite is built.
    Site,
}

/// Marker of the accelerometer's defaults (specific force, m/s^2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Accel;
/// Marker of the gyro's defaults (inertial body rates, rad/s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gyro;
/// Marker of the magnetometer's defaults (microtesla).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mag;

/// `[accel]`: three-axis accelerometer, m/s^2.
pub type AccelConfig = VectorSensorConfig<Accel>;
/// `[gyro]`: three-axis gyro, rad/s.
pub type GyroConfig = VectorSensorConfig<Gyro>;
/// `[mag]`: three-axis magnetometer, microtesla.
pub type MagConfig = VectorSensorConfig<Mag>;

/// The defaults of one kind of three-axis sensor.
pub trait SensorKind: Clone + Copy + fmt::Debug + Default + PartialEq {
    /// Its table's name (`accel`, `gyro`, `mag`), for error messages.
    const KEY: &'static str;
    fn defaults() -> VectorSensorConfig<Self>;
}

/// A three-axis sensor's error model. The sensor reads
///
/// `y = Q(S(diag(1 + s) C x + b + b_rw + b_gm + n))`
///
/// with `x` the truth at the IMU `latency_s` ago, `C` the misalignment (body to sensor axes),
/// `s` the scale-factor errors, `b` the constant bias, `b_rw` a random walk, `b_gm` a
/// first-order Gauss-Markov bias ("bias instability"), `n` white noise, `S` the saturation at
/// +/- `range` and `Q` the quantisation to multiples of `resolution`.
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, bound = "")]
pub struct VectorSensorConfig<K: SensorKind> {
    /// `false` turns the sensor off (its outputs stay `None`).
    pub enabled: bool,
    /// Output data rate, at most the physics rate.
    pub rate_hz: f64,
    /// White-noise density (units/sqrt(Hz)); per-sample sigma = density * sqrt(rate_hz / 2).
    pub noise_density: f64,
    /// Constant bias, sensor axes.
    pub bias: [f64; 3],
    /// Bias random walk (units/sqrt(s)): the bias moves by `bias_random_walk * sqrt(dt) * N(0,1)`
    /// between samples dt apart, starting at zero.
    pub bias_random_walk: f64,
    /// Bias instability: standard deviation of a first-order Gauss-Markov bias with correlation
    /// time `bias_correlation_s` (started from its stationary distribution).
    pub bias_instability: f64,
    pub bias_correlation_s: f64,
    /// Scale-factor error per axis in parts per million (gain 1 + ppm * 1e-6); or give
    /// `scale_factor`, the gain itself; not both.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor_ppm: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor: Option<[f64; 3]>,
    /// Misalignment as a rotation vector (rad, body axes): the sensor triad is the body triad
    /// turned by this rotation, so the sensor reads `C x` with `C = R(theta)^T` (to first order
    /// `I - [theta]x`). Or give `misalignment_matrix`, the full 3x3 `C` (rows = sensor axes in
    /// body coordinates; it may include a mounting rotation, non-orthogonality or, for the
    /// magnetometer, soft iron); not both.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misalignment_rad: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misalignment_matrix: Option<[[f64; 3]; 3]>,
    /// Full-scale range: each axis saturates at +/- range (`inf` for none).
    pub range: f64,
    /// Quantisation step (one LSB); 0 for none.
    pub resolution: f64,
    /// Delay from the truth to the output: the sample emitted at t carries the truth at
    /// t - latency_s, rounded to the physics step.
    pub latency_s: f64,
    #[serde(skip)]
    _kind: PhantomData<K>,
}

// Derives would demand `K: Clone` etc. of the marker; spelled out to keep the bounds on K's
// trait (which already has them).
impl<K: SensorKind> Clone for VectorSensorConfig<K> {
    fn clone(&self) -> Self {
        VectorSensorConfig {
            enabled: self.enabled,
            rate_hz: self.rate_hz,
            noise_density: self.noise_density,
            bias: self.bias,
            bias_random_walk: self.bias_random_walk,
            bias_instability: self.bias_instability,
            bias_correlation_s: self.bias_correlation_s,
            scale_factor_ppm: self.scale_factor_ppm,
            scale_factor: self.scale_factor,
            misalignment_rad: self.misalignment_rad,
            misalignment_matrix: self.misalignment_matrix,
            range: self.range,
            resolution: self.resolution,
            latency_s: self.latency_s,
            _kind: PhantomData,
        }
    }
}

impl<K: SensorKind> PartialEq for VectorSensorConfig<K> {
    fn eq(&self, o: &Self) -> bool {
        self.enabled == o.enabled
            && self.rate_hz == o.rate_hz
            && self.noise_density == o.noise_density
            && self.bias == o.bias
            && self.bias_random_walk == o.bias_random_walk
            && self.bias_instability == o.bias_instability
            && self.bias_correlation_s == o.bias_correlation_s
            && self.scale_factor_ppm == o.scale_factor_ppm
            && self.scale_factor == o.scale_factor
            && self.misalignment_rad == o.misalignment_rad
            && self.misalignment_matrix == o.misalignment_matrix
            && self.range == o.range
            && self.resolution == o.resolution
            && self.latency_s == o.latency_s
    }
}

impl<K: SensorKind> fmt::Debug for VectorSensorConfig<K> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct(K::KEY)
            .field("enabled", &self.enabled)
            .field("rate_hz", &self.rate_hz)
            .field("noise_density", &self.noise_density)
            .field("bias", &self.bias)
            .field("bias_random_walk", &self.bias_random_walk)
            .field("bias_instability", &self.bias_instability)
            .field("bias_correlation_s", &self.bias_correlation_s)
            .field("scale_factor_ppm", &self.scale_factor_ppm)
            .field("scale_factor", &self.scale_factor)
            .field("misalignment_rad", &self.misalignment_rad)
            .field("misalignment_matrix", &self.misalignment_matrix)
            .field("range", &self.range)
            .field("resolution", &self.resolution)
            .field("latency_s", &self.latency_s)
            .finish()
    }
}

impl<K: SensorKind> Default for VectorSensorConfig<K> {
    fn default() -> Self {
        K::defaults()
    }
}

impl<K: SensorKind> VectorSensorConfig<K> {
    /// An ideal sensor at `rate_hz`: no noise, bias, scale or alignment error, no saturation,
    /// quantisation or latency (a starting point for tests and studies).
    pub fn ideal(rate_hz: f64) -> Self {
        VectorSensorConfig {
            enabled: true,
            rate_hz,
            noise_density: 0.0,
            bias: [0.0; 3],
            bias_random_walk: 0.0,
            bias_instability: 0.0,
            bias_correlation_s: 0.0,
            scale_factor_ppm: None,
            scale_factor: None,
            misalignment_rad: None,
            misalignment_matrix: None,
            range: f64::INFINITY,
            resolution: 0.0,
            latency_s: 0.0,
            _kind: PhantomData,
        }
    }

    /// Per-sample white-noise standard deviation: density * sqrt(rate / 2).
    pub fn noise_sigma(&self) -> f64 {
        self.noise_density * (self.rate_hz / 2.0).sqrt()
    }

    /// The misalignment matrix `C` (body to sensor axes): `misalignment_matrix` as given, or
    /// `R(theta)^T` of `misalignment_rad`, or the identity.
    pub fn misalignment(&self) -> Matrix3<f64> {
        match (self.misalignment_rad, self.misalignment_matrix) {
            (_, Some(m)) => Matrix3::from_fn(|i, j| m[i][j]),
            (Some(th), None) => *Rotation3::new(Vector3::from(th)).transpose().matrix(),
            (None, None) => Matrix3::identity(),
        }
    }

    /// Turn the sensor further by `c` (body-to-sensor): the misalignment becomes `c C`, kept as
    /// a full matrix.
    pub fn turn(&mut self, c: &Matrix3<f64>) {
        let m = c * self.misalignment();
        self.misalignment_rad = None;
        self.misalignment_matrix =
            Some(std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])));
    }

    /// The per-axis gains `1 + s`.
    pub fn scale(&self) -> Vector3<f64> {
        match (self.scale_factor_ppm, self.scale_factor) {
            (_, Some(s)) => Vector3::from(s),
            (Some(ppm), None) => Vector3::from(ppm.map(|p| 1.0 + p * 1e-6)),
            (None, None) => Vector3::repeat(1.0),
        }
    }

    fn check(&self) -> Result<(), String> {
        let k = K::KEY;
        check_rate(k, self.rate_hz)?;
        non_negative(k, "noise_density", self.noise_density)?;
        for (i, b) in self.bias.iter().enumerate() {
            finite(k, &format!("bias[{i}]"), *b)?;
        }
        check_bias_processes(
            k,
            self.bias_random_walk,
            self.bias_instability,
            self.bias_correlation_s,
        )?;
        if self.scale_factor_ppm.is_some() && self.scale_factor.is_some() {
            return Err(format!(
                "{k}.scale_factor: give scale_factor_ppm or scale_factor, not both"
            ));
        }
        if let Some(s) = self.scale_factor_ppm {
            for (i, v) in s.iter().enumerate() {
                finite(k, &format!("scale_factor_ppm[{i}]"), *v)?;
            }
        }
        if let Some(s) = self.scale_factor {
            for (i, v) in s.iter().enumerate() {
                finite(k, &format!("scale_factor[{i}]"), *v)?;
            }
        }
        if self.misalignment_rad.is_some() && self.misalignment_matrix.is_some() {
            return Err(format!(
                "{k}.misalignment_matrix: give misalignment_rad or misalignment_matrix, not both"
            ));
        }
        if let Some(m) = self.misalignment_rad {
            for (i, v) in m.iter().enumerate() {
                finite(k, &format!("misalignment_rad[{i}]"), *v)?;
            }
        }
        if let Some(m) = self.misalignment_matrix {
            for (i, row) in m.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    finite(k, &format!("misalignment_matrix[{i}][{j}]"), *v)?;
                }
            }
        }
        if self.range.is_nan() || self.range <= 0.0 {
            return Err(format!(
                "{k}.range: must be > 0 (inf for none), got {}",
                self.range
            ));
        }
        non_negative(k, "resolution", self.resolution)?;
        check_latency(k, self.latency_s)
    }
}

impl SensorKind for Accel {
    const KEY: &'static str = "accel";
    /// ICM-20948 accelerometer (DS-000189 rev 1.3, table 2) at ACCEL_FS = +/-16 g: 2048 LSB/g,
    /// noise spectral density 230 ug/sqrt(Hz). Sampled at 500 Hz. Latency 2 ms: the delay of
    /// InvenSense's ~180 Hz digital low-pass setting (assumed, the datasheet gives the filter's
    /// bandwidth, not its delay). Datasheet tolerances not applied by default: sensitivity
    /// +/-0.5 %, cross-axis +/-2 %, zero-g offset +/-25 mg (component level).
    fn defaults() -> AccelConfig {
        AccelConfig {
            rate_hz: 500.0,
            noise_density: 230e-6 * G0_MPS2,
            range: 16.0 * G0_MPS2,
            resolution: G0_MPS2 / 2048.0,
            latency_s: 0.002,
            ..AccelConfig::ideal(500.0)
        }
    }
}

impl SensorKind for Gyro {
    const KEY: &'static str = "gyro";
    /// ICM-20948 gyro (DS-000189 rev 1.3, table 1) at GYRO_FS = +/-2000 dps: 16.4 LSB/dps,
    /// rate noise spectral density 0.015 dps/sqrt(Hz). Sampled at 500 Hz, 2 ms latency as the
    /// accelerometer. (16.4 LSB/dps puts 2000 dps at 32800 LSB, a hair past the 16-bit code
    /// 32767: the output saturates at the range.) Tolerances not applied by default:
    /// sensitivity +/-1.5 %, zero-rate output +/-5 dps.
    fn defaults() -> GyroConfig {
        GyroConfig {
            rate_hz: 500.0,
            noise_density: 0.015_f64.to_radians(),
            range: 2000.0_f64.to_radians(),
            resolution: (1.0 / 16.4_f64).to_radians(),
            latency_s: 0.002,
            ..GyroConfig::ideal(500.0)
        }
    }
}

impl SensorKind for Mag {
    const KEY: &'static str = "mag";
    /// ICM-20948's AK09916 magnetometer (DS-000189 rev 1.3, table 3): +/-4900 uT full scale,
    /// 0.15 uT/LSB, 100 Hz output data rate. The datasheet gives no noise figure: assumed
    /// 0.3 uT rms (2 LSB) at 100 Hz, i.e. 0.3 / sqrt(50) uT/sqrt(Hz). Latency 5 ms (assumed,
    /// about one measurement time). Zero-field tolerance (+/-2000 LSB = +/-300 uT, i.e. the hard
    /// iron a calibration removes) not applied by default.
    fn defaults() -> MagConfig {
        MagConfig {
            rate_hz: 100.0,
            noise_density: 0.3 / 50.0_f64.sqrt(),
            range: 4900.0,
            resolution: 0.15,
            latency_s: 0.005,
            ..MagConfig::ideal(100.0)
        }
    }
}

/// `[baro]`: barometer (static pressure, Pa) with its temperature output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaroConfig {
    pub enabled: bool,
    pub rate_hz: f64,
    /// White-noise density (Pa/sqrt(Hz)); per-sample sigma = density * sqrt(rate_hz / 2).
    pub noise_density: f64,
    /// Constant offset (Pa).
    pub bias: f64,
    /// As the three-axis sensors' (Pa/sqrt(s); Pa; s).
    pub bias_random_walk: f64,
    pub bias_instability: f64,
    pub bias_correlation_s: f64,
    /// Scale-factor error (ppm) or gain; not both.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor_ppm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor: Option<f64>,
    /// Output range [min, max] (Pa): the reading saturates there.
    pub range: [f64; 2],
    /// Quantisation step (Pa); 0 for none.
    pub resolution: f64,
    /// Delay from the truth to the output (both pressure and temperature).
    pub latency_s: f64,
    /// Temperature channel: white noise (K rms per sample), offset (K), step (K; 0 for none),
    /// range [min, max] (deg C). It reads the static air temperature of the model.
    pub temperature_noise_k: f64,
    pub temperature_bias_k: f64,
    pub temperature_resolution_k: f64,
    pub temperature_range_c: [f64; 2],
}

impl Default for BaroConfig {
    /// Bosch BMP388 (BST-BMP388-DS001) in its recommended "drone" setting: normal mode, x8
    /// pressure and x1 temperature oversampling, IIR coefficient 2, 50 Hz output, RMS noise
    /// 11 cm of altitude, i.e. 11 cm * 12 Pa/m = 1.32 Pa per sample (density 1.32 / sqrt(25)
    /// Pa/sqrt(Hz)). Operating range 300-1250 hPa, output resolution 0.016 Pa. Latency 10 ms:
    /// about half the x8/x1 conversion time (234 + 392 + 8 * 2020 + 163 + 2020 us = 19 ms) -
    /// assumed. Temperature: resolution 0.005 K, noise 0.01 K rms (assumed), operating range
    /// -40..85 deg C. Absolute accuracy (+/-50 Pa, +/-0.5 K) not applied by default.
    fn default() -> Self {
        BaroConfig {
            enabled: true,
            rate_hz: 50.0,
            noise_density: 0.11 * 12.0 / 25.0_f64.sqrt(),
            bias: 0.0,
            bias_random_walk: 0.0,
            bias_instability: 0.0,
            bias_correlation_s: 0.0,
            scale_factor_ppm: None,
            scale_factor: None,
            range: [30_000.0, 125_000.0],
            resolution: 0.016,
            latency_s: 0.010,
            temperature_noise_k: 0.01,
            temperature_bias_k: 0.0,
            temperature_resolution_k: 0.005,
            temperature_range_c: [-40.0, 85.0],
        }
    }
}

impl BaroConfig {
    /// An ideal barometer at `rate_hz` (no noise, offset, quantisation, latency; no range).
    pub fn ideal(rate_hz: f64) -> Self {
        BaroConfig {
            enabled: true,
            rate_hz,
            noise_density: 0.0,
            bias: 0.0,
            bias_random_walk: 0.0,
            bias_instability: 0.0,
            bias_correlation_s: 0.0,
            scale_factor_ppm: None,
            scale_factor: None,
            range: [f64::NEG_INFINITY, f64::INFINITY],
            resolution: 0.0,
            latency_s: 0.0,
            temperature_noise_k: 0.0,
            temperature_bias_k: 0.0,
            temperature_resolution_k: 0.0,
            temperature_range_c: [f64::NEG_INFINITY, f64::INFINITY],
        }
    }

    /// Per-sample pressure noise sigma: density * sqrt(rate / 2).
    pub fn noise_sigma(&self) -> f64 {
        self.noise_density * (self.rate_hz / 2.0).sqrt()
    }

    fn check(&self) -> Result<(), String> {
        let k = "baro";
        check_rate(k, self.rate_hz)?;
        non_negative(k, "noise_density", self.noise_density)?;
        finite(k, "bias", self.bias)?;
        check_bias_processes(
            k,
            self.bias_random_walk,
            self.bias_instability,
            self.bias_correlation_s,
        )?;
        if self.scale_factor_ppm.is_some() && self.scale_factor.is_some() {
            return Err(
                "baro.scale_factor: give scale_factor_ppm or scale_factor, not both".into(),
            );
        }
        if let Some(s) = self.scale_factor_ppm {
            finite(k, "scale_factor_ppm", s)?;
        }
        if let Some(s) = self.scale_factor {
            finite(k, "scale_factor", s)?;
        }
        check_interval(k, "range", self.range)?;
        non_negative(k, "resolution", self.resolution)?;
        check_latency(k, self.latency_s)?;
        non_negative(k, "temperature_noise_k", self.temperature_noise_k)?;
        finite(k, "temperature_bias_k", self.temperature_bias_k)?;
        non_negative(k, "temperature_resolution_k", self.temperature_resolution_k)?;
        check_interval(k, "temperature_range_c", self.temperature_range_c)
    }
}

fn check_rate(k: &str, r: f64) -> Result<(), String> {
    if r.is_finite() && r > 0.0 {
        Ok(())
    } else {
        Err(format!("{k}.rate_hz: must be > 0, got {r}"))
    }
}

fn finite(k: &str, name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{k}.{name}: must be finite, got {v}"))
    }
}

fn non_negative(k: &str, name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(format!("{k}.{name}: must be >= 0, got {v}"))
    }
}

/// Longest latency accepted (its ring buffer holds one truth per physics step).
pub const MAX_LATENCY_S: f64 = 1.0;

fn check_latency(k: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && (0.0..=MAX_LATENCY_S).contains(&v) {
        Ok(())
    } else {
        Err(format!(
            "{k}.latency_s: must be in [0, {MAX_LATENCY_S}], got {v}"
        ))
    }
}

fn check_interval(k: &str, name: &str, r: [f64; 2]) -> Result<(), String> {
    if r[0] < r[1] && !r[0].is_nan() && !r[1].is_nan() {
        Ok(())
    } else {
        Err(format!(
            "{k}.{name}: must be [min, max] with min < max, got [{}, {}]",
            r[0], r[1]
        ))
    }
}

fn check_bias_processes(k: &str, rw: f64, bi: f64, tau: f64) -> Result<(), String> {
    non_negative(k, "bias_random_walk", rw)?;
    non_negative(k, "bias_instability", bi)?;
    non_negative(k, "bias_correlation_s", tau)?;
    if bi > 0.0 && tau <= 0.0 {
        return Err(format!(
            "{k}.bias_correlation_s: must be > 0 when bias_instability is set"
        ));
    }
    Ok(())
}

impl SensorsConfig {
    /// Check every value; the error is "key: reason" with the key's path in this table
    /// (`accel.rate_hz: must be > 0, got -1`).
    pub fn check(&self) -> Result<(), String> {
        for (i, v) in self.imu_offset_yz_m.iter().enumerate() {
            if !v.is_finite() {
                return Err(format!("imu_offset_yz_m[{i}]: must be finite, got {v}"));
            }
        }
        self.accel.check()?;
        self.gyro.check()?;
        self.mag.check()?;
        self.baro.check()
    }

    /// Parse and check a sensors file; errors name the file, the line and the key.
    pub fn from_toml(text: &str, file: &str) -> Result<SensorsConfig, String> {
        let cfg: SensorsConfig = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            match e.span() {
                Some(s) => {
                    let (line, key) = key_at(text, s.start);
                    match key {
                        Some(k) => format!("{file}: line {line}: key `{k}`: {msg}"),
                        None => format!("{file}: line {line}: {msg}"),
                    }
                }
                None => format!("{file}: {msg}"),
            }
        })?;
        cfg.check().map_err(|e| match e.split_once(": ") {
            Some((k, r)) => format!("{file}: key `{k}`: {r}"),
            None => format!("{file}: {e}"),
        })?;
        Ok(cfg)
    }

    /// Load a sensors file.
    pub fn load(path: &str) -> Result<SensorsConfig, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
        Self::from_toml(&text, path)
    }
}

/// The line number (1-based) of a byte offset and the dotted key written on that line, if
/// the line is a `key = value` inside some `[table]`.
fn key_at(text: &str, offset: usize) -> (usize, Option<String>) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line_no = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let mut table: Option<&str> = None;
    for l in before[..line_start].lines() {
        let t = l.trim();
        if t.starts_with('[') {
            table = Some(t.trim_matches(|c| c == '[' || c == ']').trim());
        }
    }
    let key = line
        .split_once('=')
        .map(|(k, _)| k.trim())
        .filter(|k| !k.is_empty() && !k.starts_with('#'))
        .map(|k| match table {
            Some(t) if !t.is_empty() => format!("{t}.{k}"),
            _ => k.to_string(),
        });
    (line_no, key)
}
