//! U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562, "the standard") from 0 to 1000 km geometric
//! altitude: kinetic temperature, pressure and density everywhere, speed of sound and dynamic
//! viscosity up to 86 km where the standard defines them.
//!
//! # Sources and band split
//!
//! * **Up to 86 km geometric** (84.852 km geopotential) the standard's defining equations are
//!   evaluated directly: geopotential altitude H = r0 Z / (r0 + Z) (eq. 18); molecular-scale
//!   temperature linear in H within each layer of Table 4 (eq. 23, thesis eq. 3.41); pressure by
//!   the gradient and isothermal barometric formulas (eqs. 33a, 33b); density ρ = P M0 / (R* T_M)
//!   (eq. 42, thesis eq. 3.47); speed of sound from T_M (eq. 50); Sutherland viscosity from the
//!   kinetic temperature (eq. 51). The kinetic temperature is T = T_M (M / M0) (eq. 22), with
//!   M / M0 = 1 below 80 km and interpolated linearly in Z in Table 8 between 80 and 86 km. The
//!   thesis' single power law (eq. 3.40) is replaced by this layered standard per the project's
//!   errata. The layer base temperatures and pressures are `const`s computed from T0 = 288.15 K
//!   and P0 = 101325 Pa with the standard's constants (the test
//!   `base_values_follow_from_the_layer_equations` recomputes them).
//! * **Above 86 km** the kinetic temperature follows the standard's four segments in geometric
//!   altitude Z (eqs. 25, 27, 29, 31; thesis eqs. 3.42-3.46): isothermal to 91 km, elliptical to
//!   110 km, linear to 120 km, exponential towards T∞ = 1000 K above. Pressure and density come
//!   from the table `UPPER_TABLE`, interpolated log-linearly in Z; the standard obtains them by
//!   integrating the diffusion equations of each species, far too costly here. The table was
//!   generated with the PyPI package `ussa1976` version 0.3.4 (an independent implementation of
//!   the standard that integrates the species number densities), except its first row, which is
//!   this module's own 86 km value so that the two bands join exactly. Interpolation error against
//!   that package is below 1.2e-3 relative everywhere from 86 to 1000 km.
//!
//! # Outside 0-1000 km
//!
//! * Below 0 m the first layer (L = −6.5 K/km) is extended down to −5 km, where T = 320.68 K and
//!   P = 1.7776e5 Pa. Below −5 km the −5 km values are returned (the input is clamped): the
//!   standard says nothing there and eq. 18 is singular at Z = −r0.
//! * Above 1000 km the temperature keeps following eq. 31 (it tends to T∞ = 1000 K) and pressure
//!   and density are extrapolated log-linearly from the last table interval (990-1000 km), i.e.
//!   they keep decaying with the scale heights of that interval (about 290 km for pressure and
//!   230 km for density) and underflow to 0 far out. No finite input panics or gives NaN;
//!   +∞ gives T = 1000 K and P = ρ = 0; NaN gives NaN.
//!
//! # Small departures from the printed standard
//!
//! * Table 8 prints M / M0 = 0.999579 at 86 km, which with T_M7 = 186.946 K gives 186.8672 K rather
//!   than the standard's T7 = 186.8673 K. The last Table 8 entry is therefore taken as
//!   T7 / T_M7 = 0.99957951 (5e-7 off, the table's print resolution), so that the kinetic
//!   temperature is continuous at 86 km.
//! * The elliptical segment's constants Tc, A and a (printed as 263.1905 K, −76.3232 K and
//!   −19.9429 km) are carried to full precision from the conditions that define them in the
//!   standard's Appendix B (T and dT/dZ continuous at 91 and 110 km). With the rounded a the
//!   segment ends 2.7e-4 K below 240 K at 110 km.
//!
//! # Cost
//!
//! No allocation, no locks, no lazy initialisation: every base value is a `const`. Below 86 km one
//! evaluation is a layer search over at most seven bases, one `exp` (and one `ln` in a gradient layer), two square roots
//! and a few divisions; above, a binary search in the table and three `powf`/`exp`.

/// Effective Earth radius r0 used for geopotential altitude (m).
const R0_M: f64 = 6_356_766.0;
/// Effective Earth radius r0 in the kilometre form of the upper-band equations (km).
const R0_KM: f64 = R0_M / 1000.0;
/// Sea-level gravity g0 (m/s^2); numerically g0' of eq. 33 in geopotential metres.
const G0_MPS2: f64 = 9.80665;
/// Universal gas constant R* as adopted by the standard (J/(mol K)).
const R_STAR_JPMOLK: f64 = 8.31432;
/// Sea-level mean molar mass M0 (kg/mol).
const M0_KGPMOL: f64 = 0.0289644;
/// Ratio of specific heats of air for eq. 50 (dimensionless).
const GAMMA_AIR: f64 = 1.4;
/// Sutherland constant β of eq. 51 (kg/(m s K^0.5)).
const SUTHERLAND_BETA_KGPMSSQRTK: f64 = 1.458e-6;
/// Sutherland temperature S of eq. 51 (K).
const SUTHERLAND_S_K: f64 = 110.4;
/// Hydrostatic constant g0 M0 / R* of eqs. 33a and 33b (K/m).
const G0_M0_OVER_R_STAR_KPM: f64 = G0_MPS2 * M0_KGPMOL / R_STAR_JPMOLK;

/// Lowest altitude evaluated; below it the input is clamped (m).
const MIN_ALTITUDE_M: f64 = -5_000.0;
/// Z7, the top of the layered band and start of the upper band (m).
const Z7_M: f64 = 86_000.0;

/// One layer of Table 4: T_M = T_Mb + L_Mb (H − H_b) from H_b up to the next base.
#[derive(Clone, Copy, Debug)]
struct Layer {
    base_geopotential_m: f64,
    base_temperature_k: f64,
    lapse_rate_kpm: f64,
    base_pressure_pa: f64,
}

/// Table 4 with the base temperatures and pressures that eqs. 23 and 33a/33b give from
/// T0 = 288.15 K and P0 = 101325 Pa (full f64 precision; recomputed by a test).
const LAYERS: [Layer; 7] = [
    Layer {
        base_geopotential_m: 0.0,
        base_temperature_k: 288.15,
        lapse_rate_kpm: -6.5e-3,
        base_pressure_pa: 101_325.0,
    },
    Layer {
        base_geopotential_m: 11_000.0,
        base_temperature_k: 216.65,
        lapse_rate_kpm: 0.0,
        base_pressure_pa: 22_632.063_973_462_92,
    },
    Layer {
        base_geopotential_m: 20_000.0,
        base_temperature_k: 216.65,
        lapse_rate_kpm: 1.0e-3,
        base_pressure_pa: 5_474.888_669_677_776,
    },
    Layer {
        base_geopotential_m: 32_000.0,
        base_temperature_k: 228.65,
        lapse_rate_kpm: 2.8e-3,
        base_pressure_pa: 868.018_684_755_228_3,
    },
    Layer {
        base_geopotential_m: 47_000.0,
        base_temperature_k: 270.65,
        lapse_rate_kpm: 0.0,
        base_pressure_pa: 110.906_305_554_965_98,
    },
    Layer {
        base_geopotential_m: 51_000.0,
        base_temperature_k: 270.65,
        lapse_rate_kpm: -2.8e-3,
        base_pressure_pa: 66.938_873_118_687_33,
    },
    Layer {
        base_geopotential_m: 71_000.0,
        base_temperature_k: 214.65,
        lapse_rate_kpm: -2.0e-3,
        base_pressure_pa: 3.956_420_428_040_730_5,
    },
];

/// H7, the geopotential altitude of Z7 = 86 km, eq. 18 (m); the standard rounds it to 84852 m.
const H7_M: f64 = R0_M * Z7_M / (R0_M + Z7_M);
/// T_M7, the molecular-scale temperature at Z7, eq. 23 in the last layer (K).
const TM7_K: f64 = 214.65 - 2.0e-3 * (H7_M - 71_000.0);

/// Lowest altitude of Table 8 (m).
const MOLECULAR_WEIGHT_RATIO_BASE_M: f64 = 80_000.0;
/// Altitude step of Table 8 (m).
const MOLECULAR_WEIGHT_RATIO_STEP_M: f64 = 500.0;
/// M / M0 of Table 8 at 80.0, 80.5, ..., 86.0 km geometric; the last entry is T7 / T_M7 (printed
/// as 0.999579), see the module documentation.
const MOLECULAR_WEIGHT_RATIO: [f64; 13] = [
    1.0,
    0.999996,
    0.999989,
    0.999971,
    0.999941,
    0.999909,
    0.999870,
    0.999829,
    0.999786,
    0.999741,
    0.999694,
    0.999641,
    T7_K / TM7_K,
];

/// Z8, top of the isothermal segment above 86 km (km).
const Z8_KM: f64 = 91.0;
/// Z9, top of the elliptical segment (km).
const Z9_KM: f64 = 110.0;
/// Z10, top of the linear segment (km).
const Z10_KM: f64 = 120.0;
/// T7 = T8, kinetic temperature of the isothermal segment 86-91 km (K).
const T7_K: f64 = 186.8673;
/// T9, kinetic temperature at 110 km (K).
const T9_K: f64 = 240.0;
/// T10, kinetic temperature at 120 km (K).
const T10_K: f64 = 360.0;
/// Exospheric temperature T∞ (K).
const T_INF_K: f64 = 1000.0;
/// L_K9, kinetic temperature gradient of the linear segment 110-120 km (K/km).
const L_K9_KPKM: f64 = 12.0;
/// λ = L_K9 / (T∞ − T10) of eq. 31 (1/km).
const LAMBDA_PER_KM: f64 = 0.01875;
/// Tc of eq. 27, printed 263.1905 K (Appendix B, full precision; recomputed by a test).
const ELLIPSE_TC_K: f64 = 263.190_480_022_031_5;
/// A of eq. 27, printed −76.3232 K (Appendix B, full precision).
const ELLIPSE_A_K: f64 = -76.323_180_022_031_52;
/// a of eq. 27, printed −19.9429 km (Appendix B, full precision).
const ELLIPSE_A_KM: f64 = -19.942_874_919_000_1;

/// One evaluation of the standard atmosphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AtmosphereSample {
    /// Kinetic temperature.
    pub temperature_k: f64,
    /// Static pressure.
    pub pressure_pa: f64,
    /// Mass density.
    pub density_kgpm3: f64,
    /// Defined to 86 km geometric altitude only.
    pub speed_of_sound_mps: Option<f64>,
    /// Defined to 86 km geometric altitude only.
    pub dynamic_viscosity_pas: Option<f64>,
}

/// U.S. Standard Atmosphere 1976 at a geometric altitude.
#[must_use]
#[inline]
pub fn ussa76(altitude_m: f64) -> AtmosphereSample {
    // `clamp` keeps NaN as NaN; +∞ becomes f64::MAX so that eq. 31 stays finite.
    let z_m = altitude_m.clamp(MIN_ALTITUDE_M, f64::MAX);
    if z_m <= Z7_M {
        lower_atmosphere(z_m)
    } else {
        upper_atmosphere(z_m)
    }
}

/// Geopotential altitude from geometric (USSA76, r0 = 6356766 m).
#[must_use]
pub fn geopotential_altitude_m(geometric_m: f64) -> f64 {
    R0_M * geometric_m / (R0_M + geometric_m)
}

/// Speed of sound for the model's Mach number: the standard's value below 86 km; above, sqrt(gamma R T / M0) from the kinetic temperature (documented extension).
#[must_use]
pub fn speed_of_sound_or_extended_mps(s: &AtmosphereSample) -> f64 {
    s.speed_of_sound_mps
        .unwrap_or_else(|| speed_of_sound_mps(s.temperature_k))
}

/// Layered band up to 86 km: eqs. 18, 23, 33a/33b, 22, 42, 50 and 51 (thesis eqs. 3.41, 3.47).
#[inline]
fn lower_atmosphere(z_m: f64) -> AtmosphereSample {
    let h_m = geopotential_altitude_m(z_m);
    let layer = &LAYERS[layer_index(h_m)];
    let molecular_temperature_k = layer_molecular_temperature_k(layer, h_m);
    let pressure_pa = layer_pressure_pa(layer, h_m, molecular_temperature_k);
    let temperature_k = molecular_temperature_k * molecular_weight_ratio(z_m);
    AtmosphereSample {
        temperature_k,
        pressure_pa,
        density_kgpm3: density_kgpm3(pressure_pa, molecular_temperature_k),
        speed_of_sound_mps: Some(speed_of_sound_mps(molecular_temperature_k)),
        dynamic_viscosity_pas: Some(dynamic_viscosity_pas(temperature_k)),
    }
}

/// Index b of the Table 4 layer holding geopotential altitude H (the first layer below 0 m).
fn layer_index(h_m: f64) -> usize {
    let mut b = 0;
    while b + 1 < LAYERS.len() && h_m >= LAYERS[b + 1].base_geopotential_m {
        b += 1;
    }
    b
}

/// Molecular-scale temperature T_M = T_Mb + L_Mb (H − H_b), eq. 23 (thesis eq. 3.41).
fn layer_molecular_temperature_k(layer: &Layer, h_m: f64) -> f64 {
    layer.base_temperature_k + layer.lapse_rate_kpm * (h_m - layer.base_geopotential_m)
}

/// P = P_b (T_Mb / T_M)^(g0 M0 / (R* L_Mb)), eq. 33a; P_b exp(−g0 M0 (H − H_b) / (R* T_Mb)), eq. 33b.
fn layer_pressure_pa(layer: &Layer, h_m: f64, molecular_temperature_k: f64) -> f64 {
    if layer.lapse_rate_kpm == 0.0 {
        let exponent =
            -G0_M0_OVER_R_STAR_KPM * (h_m - layer.base_geopotential_m) / layer.base_temperature_k;
        layer.base_pressure_pa * exponent.exp()
    } else {
        // x^k as exp(k ln x): a quarter faster than `powf` and within a few ulp of it.
        let exponent = G0_M0_OVER_R_STAR_KPM / layer.lapse_rate_kpm;
        let ln_ratio = (layer.base_temperature_k / molecular_temperature_k).ln();
        layer.base_pressure_pa * (exponent * ln_ratio).exp()
    }
}

/// M / M0 of Table 8, linear in geometric altitude between 80 and 86 km, 1 below (enters eq. 22).
fn molecular_weight_ratio(z_m: f64) -> f64 {
    if z_m <= MOLECULAR_WEIGHT_RATIO_BASE_M {
        return 1.0;
    }
    let x = (z_m - MOLECULAR_WEIGHT_RATIO_BASE_M) / MOLECULAR_WEIGHT_RATIO_STEP_M;
    let i = (x as usize).min(MOLECULAR_WEIGHT_RATIO.len() - 2);
    let f = x - i as f64;
    MOLECULAR_WEIGHT_RATIO[i] + f * (MOLECULAR_WEIGHT_RATIO[i + 1] - MOLECULAR_WEIGHT_RATIO[i])
}

/// Density ρ = P M0 / (R* T_M), eq. 42 (thesis eq. 3.47).
fn density_kgpm3(pressure_pa: f64, molecular_temperature_k: f64) -> f64 {
    pressure_pa * M0_KGPMOL / (R_STAR_JPMOLK * molecular_temperature_k)
}

/// Speed of sound C_s = sqrt(γ R* T_M / M0), eq. 50.
fn speed_of_sound_mps(molecular_temperature_k: f64) -> f64 {
    (GAMMA_AIR * R_STAR_JPMOLK * molecular_temperature_k / M0_KGPMOL).sqrt()
}

/// Dynamic viscosity μ = β T^1.5 / (T + S), eq. 51.
fn dynamic_viscosity_pas(temperature_k: f64) -> f64 {
    SUTHERLAND_BETA_KGPMSSQRTK * temperature_k * temperature_k.sqrt()
        / (temperature_k + SUTHERLAND_S_K)
}

/// Band above 86 km: T by eqs. 25-31 (thesis eqs. 3.42-3.46), P and ρ from the table.
fn upper_atmosphere(z_m: f64) -> AtmosphereSample {
    let z_km = z_m / 1000.0;
    let (pressure_pa, density_kgpm3) = upper_pressure_density(z_km);
    AtmosphereSample {
        temperature_k: upper_temperature_k(z_km),
        pressure_pa,
        density_kgpm3,
        speed_of_sound_mps: None,
        dynamic_viscosity_pas: None,
    }
}

/// Kinetic temperature above 86 km by segment: eq. 25, 27, 29 or 31 (thesis eqs. 3.42-3.46).
fn upper_temperature_k(z_km: f64) -> f64 {
    if z_km <= Z8_KM {
        isothermal_temperature_k()
    } else if z_km <= Z9_KM {
        elliptical_temperature_k(z_km)
    } else if z_km <= Z10_KM {
        linear_temperature_k(z_km)
    } else {
        exponential_temperature_k(z_km)
    }
}

/// T = T7 = 186.8673 K from 86 to 91 km, eq. 25.
fn isothermal_temperature_k() -> f64 {
    T7_K
}

/// T = Tc + A sqrt(1 − ((Z − Z8) / a)^2) from 91 to 110 km, eq. 27.
fn elliptical_temperature_k(z_km: f64) -> f64 {
    ELLIPSE_TC_K + ELLIPSE_A_K * (1.0 - ((z_km - Z8_KM) / ELLIPSE_A_KM).powi(2)).sqrt()
}

/// T = T9 + L_K9 (Z − Z9) from 110 to 120 km, eq. 29.
fn linear_temperature_k(z_km: f64) -> f64 {
    T9_K + L_K9_KPKM * (z_km - Z9_KM)
}

/// T = T∞ − (T∞ − T10) exp(−λ ξ), ξ = (Z − Z10)(r0 + Z10) / (r0 + Z), above 120 km, eq. 31.
fn exponential_temperature_k(z_km: f64) -> f64 {
    let xi_km = (z_km - Z10_KM) * (R0_KM + Z10_KM) / (R0_KM + z_km);
    T_INF_K - (T_INF_K - T10_K) * (-LAMBDA_PER_KM * xi_km).exp()
}

/// P and ρ above 86 km: ln P, ln ρ linear in Z between table rows (extrapolated past 1000 km).
fn upper_pressure_density(z_km: f64) -> (f64, f64) {
    // Row i is the first above z_km; NaN gives i = 0 and then NaN, +∞ the last interval.
    let i = UPPER_TABLE
        .partition_point(|&(row_km, _, _)| row_km <= z_km)
        .clamp(1, UPPER_TABLE.len() - 1);
    let (z_a_km, p_a_pa, rho_a_kgpm3) = UPPER_TABLE[i - 1];
    let (z_b_km, p_b_pa, rho_b_kgpm3) = UPPER_TABLE[i];
    let f = (z_km - z_a_km) / (z_b_km - z_a_km);
    (
        p_a_pa * (p_b_pa / p_a_pa).powf(f),
        rho_a_kgpm3 * (rho_b_kgpm3 / rho_a_kgpm3).powf(f),
    )
}

/// Pressure and density of the standard from 86 to 1000 km: (geometric altitude km, pressure Pa,
/// density kg/m^3), every 1 km to 150 km, 2 km to 200 km, 5 km to 300 km and 10 km to 1000 km.
/// Generated with PyPI `ussa1976` 0.3.4 (`ussa1976.compute`, variables `p` and `rho`), except the
/// 86 km row, which is this module's eq. 33a and eq. 42 at Z7 (it agrees with `ussa1976` to 1.1e-5,
/// the package's M0 = 0.02896442528 kg/mol against the standard's 0.0289644).
#[rustfmt::skip]
const UPPER_TABLE: [(f64, f64, f64); 180] = [
    (   86.0, 3.733804618310581e-1, 6.957823781332482e-6),
    (   87.0,       3.125883746e-1,       5.823930829e-6),
    (   88.0,       2.617361925e-1,       4.875140662e-6),
    (   89.0,       2.191968878e-1,       4.081101596e-6),
    (   90.0,       1.836074241e-1,       3.416449393e-6),
    (   91.0,       1.538265457e-1,       2.859994699e-6),
    (   92.0,       1.289021147e-1,       2.392866576e-6),
    (   93.0,       1.080488151e-1,       2.000099119e-6),
    (   94.0,       9.060687603e-2,       1.670372396e-6),
    (   95.0,       7.602150354e-2,       1.393973538e-6),
    (   96.0,       6.382839912e-2,       1.162611369e-6),
    (   97.0,       5.364002187e-2,       9.692328572e-7),
    (   98.0,       4.513183635e-2,       8.078393122e-7),
    (   99.0,       3.802744152e-2,       6.732920136e-7),
    (  100.0,       3.209424052e-2,       5.612264961e-7),
    (  101.0,       2.726708932e-2,       4.702151161e-7),
    (  102.0,       2.321769550e-2,       3.941996020e-7),
    (  103.0,       1.981390220e-2,       3.306379095e-7),
    (  104.0,       1.695174270e-2,       2.775015391e-7),
    (  105.0,       1.454411084e-2,       2.330760575e-7),
    (  106.0,       1.251808989e-2,       1.959121327e-7),
    (  107.0,       1.081273808e-2,       1.647809886e-7),
    (  108.0,       9.377302263e-3,       1.386299014e-7),
    (  109.0,       8.169904984e-3,       1.165234452e-7),
    (  110.0,       7.157091581e-3,       9.749094316e-8),
    (  111.0,       6.311874616e-3,       8.148886666e-8),
    (  112.0,       5.602793212e-3,       6.871965415e-8),
    (  113.0,       5.002771292e-3,       5.842252693e-8),
    (  114.0,       4.490936145e-3,       5.003775144e-8),
    (  115.0,       4.051132210e-3,       4.314850194e-8),
    (  116.0,       3.670753982e-3,       3.744098087e-8),
    (  117.0,       3.339806667e-3,       3.267620675e-8),
    (  118.0,       3.050280489e-3,       2.867019975e-8),
    (  119.0,       2.795699510e-3,       2.527991106e-8),
    (  120.0,       2.570785282e-3,       2.239308953e-8),
    (  121.0,       2.371183644e-3,       1.992681009e-8),
    (  122.0,       2.193232793e-3,       1.781224602e-8),
    (  123.0,       2.033896799e-3,       1.598824977e-8),
    (  124.0,       1.890657488e-3,       1.440608895e-8),
    (  125.0,       1.761411626e-3,       1.302659309e-8),
    (  126.0,       1.644391225e-3,       1.181802634e-8),
    (  127.0,       1.538101161e-3,       1.075448461e-8),
    (  128.0,       1.441269925e-3,       9.814676080e-9),
    (  129.0,       1.352810421e-3,       8.980984960e-9),
    (  130.0,       1.271788552e-3,       8.238746783e-9),
    (  131.0,       1.197397880e-3,       7.575682962e-9),
    (  132.0,       1.128939066e-3,       6.981456391e-9),
    (  133.0,       1.065803090e-3,       6.447319701e-9),
    (  134.0,       1.007457479e-3,       5.965834975e-9),
    (  135.0,       9.534349547e-4,       5.530648963e-9),
    (  136.0,       9.033240092e-4,       5.136311666e-9),
    (  137.0,       8.567610516e-4,       4.778129053e-9),
    (  138.0,       8.134238285e-4,       4.452042801e-9),
    (  139.0,       7.730258831e-4,       4.154531560e-9),
    (  140.0,       7.353118681e-4,       3.882529466e-9),
    (  141.0,       7.000535646e-4,       3.633358568e-9),
    (  142.0,       6.670464850e-4,       3.404672527e-9),
    (  143.0,       6.361069649e-4,       3.194409496e-9),
    (  144.0,       6.070696626e-4,       3.000752543e-9),
    (  145.0,       5.797854042e-4,       2.822096244e-9),
    (  146.0,       5.541193187e-4,       2.657018422e-9),
    (  147.0,       5.299492201e-4,       2.504256114e-9),
    (  148.0,       5.071641993e-4,       2.362685099e-9),
    (  149.0,       4.856633961e-4,       2.231302378e-9),
    (  150.0,       4.653582782e-4,       2.109211792e-9),
    (  152.0,       4.281309408e-4,       1.890409161e-9),
    (  154.0,       3.945925779e-4,       1.699386474e-9),
    (  156.0,       3.643128408e-4,       1.532012965e-9),
    (  158.0,       3.371565965e-4,       1.385859004e-9),
    (  160.0,       3.125116465e-4,       1.256807900e-9),
    (  162.0,       2.900736275e-4,       1.142389226e-9),
    (  164.0,       2.697890024e-4,       1.041362998e-9),
    (  166.0,       2.512272654e-4,      9.511648116e-10),
    (  168.0,       2.342491523e-4,      8.705589195e-10),
    (  170.0,       2.187548602e-4,      7.985668822e-10),
    (  172.0,       2.044912520e-4,      7.337425397e-10),
    (  174.0,       1.914100276e-4,      6.754866250e-10),
    (  176.0,       1.793581061e-4,      6.228847741e-10),
    (  178.0,       1.682269115e-4,      5.752482165e-10),
    (  180.0,       1.579723587e-4,      5.321559240e-10),
    (  182.0,       1.484609395e-4,      4.929266855e-10),
    (  184.0,       1.396686437e-4,      4.572810439e-10),
    (  186.0,       1.315012312e-4,      4.247382306e-10),
    (  188.0,       1.239181954e-4,      3.950181309e-10),
    (  190.0,       1.168665488e-4,      3.678208435e-10),
    (  192.0,       1.102973397e-4,      3.428806973e-10),
    (  194.0,       1.041786542e-4,      3.199962882e-10),
    (  196.0,       9.846397022e-5,      2.989417121e-10),
    (  198.0,       9.313063197e-5,      2.795666628e-10),
    (  200.0,       8.813996801e-5,      2.616934490e-10),
    (  205.0,       7.701351144e-5,      2.227484922e-10),
    (  210.0,       6.753181011e-5,      1.906053726e-10),
    (  215.0,       5.941202531e-5,      1.638931316e-10),
    (  220.0,       5.242675016e-5,      1.415529205e-10),
    (  225.0,       4.638842032e-5,      1.227483786e-10),
    (  230.0,       4.115057547e-5,      1.068421276e-10),
    (  235.0,       3.659090892e-5,      9.332114310e-11),
    (  240.0,       3.260825658e-5,      8.177456907e-11),
    (  245.0,       2.911868740e-5,      7.187165142e-11),
    (  250.0,       2.605221313e-5,      6.334436230e-11),
    (  255.0,       2.335018892e-5,      5.597415388e-11),
    (  260.0,       2.096324751e-5,      4.958177969e-11),
    (  265.0,       1.884964841e-5,      4.401941423e-11),
    (  270.0,       1.697395136e-5,      3.916450844e-11),
    (  275.0,       1.530594498e-5,      3.491496624e-11),
    (  280.0,       1.381977700e-5,      3.118533369e-11),
    (  285.0,       1.249324491e-5,      2.790376986e-11),
    (  290.0,       1.130721468e-5,      2.500962501e-11),
    (  295.0,       1.024514226e-5,      2.245149370e-11),
    (  300.0,       9.292678119e-6,      2.018564125e-11),
    (  310.0,       7.666850219e-6,      1.638359034e-11),
    (  320.0,       6.347023800e-6,      1.336275203e-11),
    (  330.0,       5.272497378e-6,      1.095073089e-11),
    (  340.0,       4.392065771e-6,      9.008927906e-12),
    (  350.0,       3.668987100e-6,      7.439393925e-12),
    (  360.0,       3.072467865e-6,      6.163127796e-12),
    (  370.0,       2.579404048e-6,      5.121892857e-12),
    (  380.0,       2.169779721e-6,      4.267049593e-12),
    (  390.0,       1.829608699e-6,      3.564733041e-12),
    (  400.0,       1.545703323e-6,      2.984289427e-12),
    (  410.0,       1.308392135e-6,      2.503426992e-12),
    (  420.0,       1.109887357e-6,      2.104485162e-12),
    (  430.0,       9.434663301e-7,      1.772548334e-12),
    (  440.0,       8.033788393e-7,      1.495102219e-12),
    (  450.0,       6.854723071e-7,      1.263131599e-12),
    (  460.0,       5.861129057e-7,      1.068879608e-12),
    (  470.0,       5.022390209e-7,      9.058929420e-13),
    (  480.0,       4.313218948e-7,      7.688944730e-13),
    (  490.0,       3.712667250e-7,      6.535520529e-13),
    (  500.0,       3.203427119e-7,      5.562977685e-13),
    (  510.0,       2.770847949e-7,      4.741798057e-13),
    (  520.0,       2.402891907e-7,      4.047535645e-13),
    (  530.0,       2.089468221e-7,      3.459869278e-13),
    (  540.0,       1.822108326e-7,      2.961866532e-13),
    (  550.0,       1.593706225e-7,      2.539389412e-13),
    (  560.0,       1.398290207e-7,      2.180609886e-13),
    (  570.0,       1.230834838e-7,      1.875614829e-13),
    (  580.0,       1.087105652e-7,      1.616082605e-13),
    (  590.0,       9.635305146e-8,      1.395017381e-13),
    (  600.0,       8.570927863e-8,      1.206530117e-13),
    (  610.0,       7.652424062e-8,      1.045657521e-13),
    (  620.0,       6.858217244e-8,      9.082119527e-14),
    (  630.0,       6.168685569e-8,      7.904277460e-14),
    (  640.0,       5.569286343e-8,      6.894830449e-14),
    (  650.0,       5.047585685e-8,      6.029678630e-14),
    (  660.0,       4.592392413e-8,      5.287324237e-14),
    (  670.0,       4.194196520e-8,      4.649546066e-14),
    (  680.0,       3.844080872e-8,      4.099599795e-14),
    (  690.0,       3.535502459e-8,      3.624969156e-14),
    (  700.0,       3.263311755e-8,      3.215629625e-14),
    (  710.0,       3.022479577e-8,      2.862050516e-14),
    (  720.0,       2.808107841e-8,      2.555269932e-14),
    (  730.0,       2.616727766e-8,      2.288731138e-14),
    (  740.0,       2.445783133e-8,      2.057381993e-14),
    (  750.0,       2.292534856e-8,      1.856127572e-14),
    (  760.0,       2.153861882e-8,      1.679660862e-14),
    (  770.0,       2.028758510e-8,      1.525602678e-14),
    (  780.0,       1.915508903e-8,      1.390792479e-14),
    (  790.0,       1.811967458e-8,      1.271774317e-14),
    (  800.0,       1.717552145e-8,      1.167071892e-14),
    (  810.0,       1.631243143e-8,      1.074789255e-14),
    (  820.0,       1.551457095e-8,      9.925832257e-15),
    (  830.0,       1.478071355e-8,      9.197473344e-15),
    (  840.0,       1.410222826e-8,      8.548815416e-15),
    (  850.0,       1.347047800e-8,      7.967000370e-15),
    (  860.0,       1.288456024e-8,      7.447043551e-15),
    (  870.0,       1.233629212e-8,      6.977978782e-15),
    (  880.0,       1.182368467e-8,      6.554915378e-15),
    (  890.0,       1.134391198e-8,      6.172603296e-15),
    (  900.0,       1.089113330e-8,      5.823910639e-15),
    (  910.0,       1.046648639e-8,      5.507506279e-15),
    (  920.0,       1.006400520e-8,      5.217002608e-15),
    (  930.0,       9.684462636e-9,      4.951287177e-15),
    (  940.0,       9.324640531e-9,      4.706602196e-15),
    (  950.0,       8.983128472e-9,      4.480709561e-15),
    (  960.0,       8.659276230e-9,      4.272038501e-15),
    (  970.0,       8.350227845e-9,      4.077773209e-15),
    (  980.0,       8.057065162e-9,      3.897731437e-15),
    (  990.0,       7.776048446e-9,      3.728874541e-15),
    ( 1000.0,       7.509357304e-9,      3.571861643e-15),
];

#[cfg(test)]
mod tests {
    use super::*;

    /// 45 rows from 0 to 1000 km produced by PyPI `ussa1976` 0.3.4 (see the .md beside it).
    const REFERENCE_CSV: &str = include_str!("../../tests/data/ussa1976-reference.csv");

    /// Relative tolerance against the reference up to 86 km.
    const LOWER_BAND_REL_TOL: f64 = 1e-4;
    /// Relative tolerance against the reference above 86 km.
    const UPPER_BAND_REL_TOL: f64 = 1e-2;
    /// Largest relative step allowed across a boundary.
    const JUMP_REL_TOL: f64 = 1e-9;

    struct ReferenceRow {
        altitude_m: f64,
        temperature_k: f64,
        pressure_pa: f64,
        density_kgpm3: f64,
    }

    fn reference_rows() -> Vec<ReferenceRow> {
        let mut lines = REFERENCE_CSV.lines();
        assert_eq!(
            lines.next(),
            Some("altitude_m,temperature_k,pressure_pa,density_kgpm3")
        );
        lines
            .filter(|line| !line.trim().is_empty())
            .map(|line| {
                let v: Vec<f64> = line
                    .split(',')
                    .map(|field| field.trim().parse().expect("number in reference CSV"))
                    .collect();
                assert_eq!(v.len(), 4, "row {line}");
                ReferenceRow {
                    altitude_m: v[0],
                    temperature_k: v[1],
                    pressure_pa: v[2],
                    density_kgpm3: v[3],
                }
            })
            .collect()
    }

    fn rel_err(actual: f64, expected: f64) -> f64 {
        ((actual - expected) / expected).abs()
    }

    /// Geometric altitude of a geopotential altitude, the inverse of eq. 18 (eq. 19).
    fn geometric_altitude_m(geopotential_m: f64) -> f64 {
        R0_M * geopotential_m / (R0_M - geopotential_m)
    }

    #[test]
    fn matches_the_reference_csv_at_every_row() {
        let rows = reference_rows();
        assert_eq!(rows.len(), 45);
        // Worst relative errors [T, p, rho] up to 86 km and above.
        let mut worst_lower = [0.0_f64; 3];
        let mut worst_upper = [0.0_f64; 3];
        for row in &rows {
            let s = ussa76(row.altitude_m);
            let lower = row.altitude_m <= Z7_M;
            // `ussa1976` 0.3.4 reports the molecular-scale temperature up to 86 km (it does not
            // apply Table 8), so the like-for-like quantity there is T_M = T / (M / M0); the
            // kinetic temperature itself is checked in `kinetic_temperature_applies_table_8`.
            let temperature_k = if lower {
                s.temperature_k / molecular_weight_ratio(row.altitude_m)
            } else {
                s.temperature_k
            };
            let errors = [
                rel_err(temperature_k, row.temperature_k),
                rel_err(s.pressure_pa, row.pressure_pa),
                rel_err(s.density_kgpm3, row.density_kgpm3),
            ];
            let (tolerance, worst) = if lower {
                (LOWER_BAND_REL_TOL, &mut worst_lower)
            } else {
                (UPPER_BAND_REL_TOL, &mut worst_upper)
            };
            for (k, name) in ["temperature", "pressure", "density"].iter().enumerate() {
                assert!(
                    errors[k] <= tolerance,
                    "{name} at {} m: relative error {:e}",
                    row.altitude_m,
                    errors[k]
                );
                worst[k] = worst[k].max(errors[k]);
            }
        }
        for (band, [t, p, rho]) in [("0-86 km", worst_lower), ("86-1000 km", worst_upper)] {
            println!("worst relative error {band}: T {t:.2e}, p {p:.2e}, rho {rho:.2e}");
        }
    }

    #[test]
    fn interpolates_between_upper_table_rows() {
        // The reference CSV's rows above 86 km fall on table rows, so check between rows too:
        // (Z km, T K, p Pa, rho kg/m^3) from PyPI `ussa1976` 0.3.4 (`ussa1976.compute`) at
        // altitudes off the table grid, including where the interpolation error peaks.
        let between_rows = [
            (86.5, 186.867300, 3.416295442e-01, 6.365635280e-06),
            (88.5, 186.867300, 2.395183091e-01, 4.460469636e-06),
            (95.5, 188.835692, 6.965178620e-02, 1.273130643e-06),
            (105.5, 210.790258, 1.348746551e-02, 2.136678632e-07),
            (110.5, 246.000000, 6.715477138e-03, 8.902824802e-08),
            (115.5, 306.000000, 3.854192334e-03, 4.016344939e-08),
            (120.5, 365.971504, 2.468064737e-03, 2.111158145e-08),
            (122.4, 388.151413, 2.127415998e-03, 1.705075185e-08),
            (135.5, 521.078342, 9.279142994e-04, 5.328683794e-09),
            (152.9, 653.559573, 4.124488679e-04, 1.800557177e-09),
            (175.0, 769.810772, 1.852426024e-04, 6.484545032e-10),
            (199.0, 851.873310, 9.059413530e-05, 2.704511975e-10),
            (251.0, 942.377465, 2.548560320e-05, 6.178737632e-11),
            (305.0, 978.043861, 8.437338957e-06, 1.817472574e-11),
            (333.0, 986.605048, 4.989434202e-06, 1.032291444e-11),
            (512.5, 999.379607, 2.673257965e-07, 4.557254865e-13),
            (625.0, 999.901962, 6.500108579e-08, 8.468404816e-14),
            (761.2, 999.988644, 2.138238236e-08, 1.660143685e-14),
            (995.0, 999.999662, 7.640933854e-09, 3.648941284e-15),
        ];
        let mut worst = [0.0_f64; 3];
        for (z_km, t_k, p_pa, rho_kgpm3) in between_rows {
            let s = ussa76(z_km * 1000.0);
            let errors = [
                rel_err(s.temperature_k, t_k),
                rel_err(s.pressure_pa, p_pa),
                rel_err(s.density_kgpm3, rho_kgpm3),
            ];
            assert!(errors[0] < 1e-5, "T at {z_km} km: {:e}", errors[0]);
            assert!(errors[1] < 2e-3, "p at {z_km} km: {:e}", errors[1]);
            assert!(errors[2] < 2e-3, "rho at {z_km} km: {:e}", errors[2]);
            for k in 0..3 {
                worst[k] = worst[k].max(errors[k]);
            }
        }
        let [t, p, rho] = worst;
        println!("worst relative error between table rows: T {t:.2e}, p {p:.2e}, rho {rho:.2e}");
    }

    #[test]
    fn kinetic_temperature_applies_table_8() {
        // Below 80 km T = T_M.
        let s = ussa76(80_000.0);
        let h_m = geopotential_altitude_m(80_000.0);
        assert_eq!(s.temperature_k, 214.65 - 2.0e-3 * (h_m - 71_000.0));
        // The reference's T_M times Table 8's printed M / M0 (NOAA-S/T 76-1562 Table 8).
        let rows = reference_rows();
        for (z_m, printed_ratio) in [(84_000.0, 0.999786), (86_000.0, 0.999579)] {
            let row = rows
                .iter()
                .find(|row| row.altitude_m == z_m)
                .expect("row in reference CSV");
            let s = ussa76(row.altitude_m);
            let expected_k = row.temperature_k * printed_ratio;
            let error = rel_err(s.temperature_k, expected_k);
            assert!(error < 2e-6, "{} m: {error:e}", row.altitude_m);
            println!(
                "{} m: kinetic T {:.6} K, reference T_M {:.6} K (ratio {:.7})",
                row.altitude_m,
                s.temperature_k,
                row.temperature_k,
                s.temperature_k / row.temperature_k
            );
        }
        // At 86 km the kinetic temperature is the standard's T7 = 186.8673 K.
        assert!(rel_err(ussa76(Z7_M).temperature_k, 186.8673) < 1e-12);
        // Table 8's last entry is replaced within its print resolution.
        assert!((MOLECULAR_WEIGHT_RATIO[12] - 0.999579).abs() < 1e-6);
        // Viscosity uses the kinetic temperature (eq. 51), speed of sound T_M (eq. 50).
        let s = ussa76(85_000.0);
        let tm_k = s.temperature_k / molecular_weight_ratio(85_000.0);
        assert!(tm_k > s.temperature_k);
        assert_eq!(s.speed_of_sound_mps, Some(speed_of_sound_mps(tm_k)));
        assert_eq!(
            s.dynamic_viscosity_pas,
            Some(dynamic_viscosity_pas(s.temperature_k))
        );
    }

    #[test]
    fn base_values_follow_from_the_layer_equations() {
        assert_eq!(LAYERS[0].base_temperature_k, 288.15);
        assert_eq!(LAYERS[0].base_pressure_pa, 101_325.0);
        // Table 4 lapse rates (K/km) and bases (km geopotential).
        let lapse_kpkm = [-6.5, 0.0, 1.0, 2.8, 0.0, -2.8, -2.0];
        let base_km = [0.0, 11.0, 20.0, 32.0, 47.0, 51.0, 71.0];
        for (b, layer) in LAYERS.iter().enumerate() {
            assert_eq!(layer.lapse_rate_kpm, lapse_kpkm[b] / 1000.0);
            assert_eq!(layer.base_geopotential_m, base_km[b] * 1000.0);
        }
        for b in 1..LAYERS.len() {
            let below = &LAYERS[b - 1];
            let h_b_m = LAYERS[b].base_geopotential_m;
            let t_b_k = layer_molecular_temperature_k(below, h_b_m);
            let p_b_pa = layer_pressure_pa(below, h_b_m, t_b_k);
            assert!(
                rel_err(LAYERS[b].base_temperature_k, t_b_k) < 1e-14,
                "T_{b}"
            );
            assert!(rel_err(LAYERS[b].base_pressure_pa, p_b_pa) < 1e-13, "P_{b}");
        }
        // The standard's printed Table 4 base pressures, to their printed precision.
        let printed_pa = [
            101_325.0, 22_632.06, 5_474.889, 868.0187, 110.9063, 66.93887, 3.956420,
        ];
        for (layer, printed) in LAYERS.iter().zip(printed_pa) {
            assert!(rel_err(layer.base_pressure_pa, printed) < 1e-6);
        }
        // H7 and T_M7 (printed 84852 m and 186.946 K) and the first upper-table row.
        assert!((H7_M - 84_852.0).abs() < 0.5);
        assert!((TM7_K - 186.946).abs() < 5e-4);
        let last = &LAYERS[6];
        let p7_pa = layer_pressure_pa(last, H7_M, TM7_K);
        assert_eq!(UPPER_TABLE[0].0, 86.0);
        assert!(rel_err(UPPER_TABLE[0].1, p7_pa) < 1e-14);
        assert!(rel_err(UPPER_TABLE[0].2, density_kgpm3(p7_pa, TM7_K)) < 1e-14);
        // Appendix B: the ellipse through (Z8, T7) with zero slope that meets (Z9, T9) with
        // slope L_K9 (eqs. B-5, B-8, B-9), against the printed 263.1905 K, -76.3232 K, -19.9429 km.
        let dz_km = Z9_KM - Z8_KM;
        let tc_k = (L_K9_KPKM * dz_km * T9_K + T7_K * T7_K - T9_K * T9_K)
            / (L_K9_KPKM * dz_km + 2.0 * T7_K - 2.0 * T9_K);
        let a_k = T7_K - tc_k;
        let a_km = dz_km * a_k / (a_k * a_k - (T9_K - tc_k) * (T9_K - tc_k)).sqrt();
        assert!(rel_err(ELLIPSE_TC_K, tc_k) < 1e-14);
        assert!(rel_err(ELLIPSE_A_K, a_k) < 1e-13);
        assert!(rel_err(ELLIPSE_A_KM, a_km) < 1e-13);
        assert!((ELLIPSE_TC_K - 263.1905).abs() < 5e-5);
        assert!((ELLIPSE_A_K - -76.3232).abs() < 5e-5);
        assert!((ELLIPSE_A_KM - -19.9429).abs() < 5e-5);
        assert_eq!(LAMBDA_PER_KM, L_K9_KPKM / (T_INF_K - T10_K));
        // Upper table: strictly increasing altitude, decreasing pressure and density.
        for pair in UPPER_TABLE.windows(2) {
            assert!(pair[1].0 > pair[0].0 && pair[1].1 < pair[0].1 && pair[1].2 < pair[0].2);
        }
        assert_eq!(UPPER_TABLE[UPPER_TABLE.len() - 1].0, 1000.0);
    }

    fn assert_continuous_at(z_m: f64, what: &str) {
        // 1e-7 m either side: the physical change over that step is below 1e-10 relative.
        let below = ussa76(z_m - 1e-7);
        let above = ussa76(z_m + 1e-7);
        for (name, b, a) in [
            ("T", below.temperature_k, above.temperature_k),
            ("p", below.pressure_pa, above.pressure_pa),
            ("rho", below.density_kgpm3, above.density_kgpm3),
        ] {
            let jump = rel_err(a, b);
            assert!(
                jump < JUMP_REL_TOL,
                "{name} jumps by {jump:e} at {what} ({z_m} m)"
            );
        }
    }

    #[test]
    fn continuous_at_every_layer_boundary() {
        for layer in &LAYERS[1..] {
            let z_m = geometric_altitude_m(layer.base_geopotential_m);
            assert_continuous_at(z_m, "Table 4 layer base");
        }
        assert_continuous_at(MOLECULAR_WEIGHT_RATIO_BASE_M, "start of Table 8");
        for k in 1..MOLECULAR_WEIGHT_RATIO.len() - 1 {
            let z_m = MOLECULAR_WEIGHT_RATIO_BASE_M + k as f64 * MOLECULAR_WEIGHT_RATIO_STEP_M;
            assert_continuous_at(z_m, "Table 8 node");
        }
        assert_continuous_at(Z7_M, "86 km");
        assert_continuous_at(Z8_KM * 1000.0, "91 km");
        assert_continuous_at(Z9_KM * 1000.0, "110 km");
        assert_continuous_at(Z10_KM * 1000.0, "120 km");
        for &(z_km, _, _) in &UPPER_TABLE[1..UPPER_TABLE.len() - 1] {
            assert_continuous_at(z_km * 1000.0, "upper table node");
        }
        // The elliptical segment is also tangent to its neighbours (Appendix B).
        let slope_kpkm = |z_km: f64, dz_km: f64| {
            (upper_temperature_k(z_km + dz_km) - upper_temperature_k(z_km)) / dz_km
        };
        assert!(slope_kpkm(Z8_KM, 1e-4).abs() < 1e-2);
        assert!((slope_kpkm(Z9_KM, -1e-4) - L_K9_KPKM).abs() < 1e-2);
        assert!((slope_kpkm(Z9_KM, 1e-4) - L_K9_KPKM).abs() < 1e-9);
    }

    #[test]
    fn sea_level_values_of_the_standard() {
        // NOAA-S/T 76-1562, sea-level values: 288.15 K, 101325 Pa, 1.2250 kg/m^3, 340.294 m/s,
        // 1.7894e-5 Pa s.
        let s = ussa76(0.0);
        assert_eq!(s.temperature_k, 288.15);
        assert_eq!(s.pressure_pa, 101_325.0);
        assert!(rel_err(s.density_kgpm3, 1.225) < 1e-6);
        assert!((s.speed_of_sound_mps.unwrap() - 340.294).abs() < 5e-4);
        assert!((s.dynamic_viscosity_pas.unwrap() - 1.7894e-5).abs() < 5e-10);
        assert_eq!(geopotential_altitude_m(0.0), 0.0);
    }

    #[test]
    fn speed_of_sound_in_the_11_to_20_km_layer_is_295_07() {
        // NOAA-S/T 76-1562 tables (speed of sound and viscosity columns): C_s = 295.07 m/s and
        // mu = 1.4216e-5 Pa s throughout the isothermal layer 11-20 km geopotential (T = 216.65 K).
        for z_m in [geometric_altitude_m(11_000.0), 15_000.0, 20_000.0] {
            let s = ussa76(z_m);
            assert!(
                (s.speed_of_sound_mps.unwrap() - 295.07).abs() < 5e-3,
                "{z_m} m"
            );
            assert!(
                (s.dynamic_viscosity_pas.unwrap() - 1.4216e-5).abs() < 5e-10,
                "{z_m} m"
            );
        }
    }

    #[test]
    fn speed_of_sound_and_viscosity_end_at_86_km() {
        for z_m in [85_999.0, Z7_M] {
            let s = ussa76(z_m);
            assert!(s.speed_of_sound_mps.is_some() && s.dynamic_viscosity_pas.is_some());
            assert_eq!(
                speed_of_sound_or_extended_mps(&s),
                s.speed_of_sound_mps.unwrap()
            );
        }
        for z_m in [86_000.001, 90_000.0, 150_000.0, 1.0e6, 5.0e6] {
            let s = ussa76(z_m);
            assert_eq!(s.speed_of_sound_mps, None, "{z_m} m");
            assert_eq!(s.dynamic_viscosity_pas, None, "{z_m} m");
            let extended = (1.4 * 8.31432 * s.temperature_k / 0.0289644).sqrt();
            assert!(rel_err(speed_of_sound_or_extended_mps(&s), extended) < 1e-15);
        }
        // The extension uses kinetic T, the standard T_M: a 2e-4 step in speed of sound at 86 km.
        let below = speed_of_sound_or_extended_mps(&ussa76(Z7_M));
        let above = speed_of_sound_or_extended_mps(&ussa76(Z7_M + 1e-3));
        assert!(rel_err(above, below) < 3e-4);
    }

    #[test]
    fn below_sea_level_extends_the_first_layer_to_minus_5_km() {
        let s = ussa76(-5_000.0);
        let h_m = geopotential_altitude_m(-5_000.0);
        assert!(h_m < -5_000.0);
        let t_k = 288.15 - 6.5e-3 * h_m;
        assert!(rel_err(s.temperature_k, t_k) < 1e-15);
        let p_pa = 101_325.0 * (288.15 / t_k).powf(G0_M0_OVER_R_STAR_KPM / -6.5e-3);
        assert!(rel_err(s.pressure_pa, p_pa) < 1e-14);
        assert!((s.temperature_k - 320.68).abs() < 5e-3);
        assert!((s.pressure_pa - 1.7776e5).abs() < 50.0);
        assert!(s.speed_of_sound_mps.is_some() && s.dynamic_viscosity_pas.is_some());
        // Monotone from sea level down.
        let mut previous = ussa76(0.0);
        for k in 1..=50 {
            let next = ussa76(-100.0 * k as f64);
            assert!(next.temperature_k > previous.temperature_k);
            assert!(next.pressure_pa > previous.pressure_pa);
            assert!(next.density_kgpm3 > previous.density_kgpm3);
            previous = next;
        }
        // Clamped below -5 km, including through the singularity of eq. 18 at -r0.
        for z_m in [
            -5_000.001,
            -6_000.0,
            -R0_M,
            -1.0e300,
            f64::MIN,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(ussa76(z_m), s, "{z_m} m");
        }
    }

    #[test]
    fn above_1000_km_extrapolates_without_nan() {
        let top = ussa76(1.0e6);
        let mut previous = top;
        for z_m in [
            1.0e6 + 1.0,
            1.1e6,
            1.5e6,
            1.0e7,
            1.0e9,
            1.0e15,
            1.0e300,
            f64::MAX,
        ] {
            let s = ussa76(z_m);
            assert!(
                s.temperature_k.is_finite() && s.pressure_pa.is_finite(),
                "{z_m} m"
            );
            assert!(s.temperature_k >= top.temperature_k && s.temperature_k <= T_INF_K);
            assert!(s.pressure_pa >= 0.0 && s.pressure_pa <= previous.pressure_pa);
            assert!(s.density_kgpm3 >= 0.0 && s.density_kgpm3 <= previous.density_kgpm3);
            assert!(speed_of_sound_or_extended_mps(&s).is_finite());
            previous = s;
        }
        // Continuing the 990-1000 km interval: one more interval beyond is one more factor.
        let beyond = ussa76(1.01e6);
        let before = ussa76(0.99e6);
        assert!(
            rel_err(
                beyond.pressure_pa / top.pressure_pa,
                top.pressure_pa / before.pressure_pa
            ) < 1e-12
        );
        let s = ussa76(f64::INFINITY);
        assert_eq!(
            (s.temperature_k, s.pressure_pa, s.density_kgpm3),
            (T_INF_K, 0.0, 0.0)
        );
    }

    #[test]
    fn nan_in_gives_nan_out_without_panic() {
        let s = ussa76(f64::NAN);
        assert!(s.temperature_k.is_nan() && s.pressure_pa.is_nan() && s.density_kgpm3.is_nan());
        assert!(speed_of_sound_or_extended_mps(&s).is_nan());
    }

    #[test]
    fn profile_is_finite_and_monotone_from_minus_5_to_1100_km() {
        let mut previous = ussa76(-5_000.0);
        let mut z_m = -5_000.0;
        while z_m < 1.1e6 {
            z_m += 50.0;
            let s = ussa76(z_m);
            assert!(
                s.temperature_k > 186.8 && s.temperature_k < 1000.0,
                "{z_m} m"
            );
            assert!(
                s.pressure_pa > 0.0 && s.pressure_pa < previous.pressure_pa,
                "{z_m} m"
            );
            assert!(
                s.density_kgpm3 > 0.0 && s.density_kgpm3 < previous.density_kgpm3,
                "{z_m} m"
            );
            previous = s;
        }
    }

    #[test]
    #[ignore = "timing only: cargo test --release -- --ignored --nocapture"]
    fn time_one_million_calls_at_5_km() {
        use std::hint::black_box;
        use std::time::Instant;
        let calls = 1_000_000;
        let start = Instant::now();
        let mut sum = 0.0;
        for _ in 0..calls {
            let s = ussa76(black_box(5_000.0));
            sum += s.density_kgpm3 + s.speed_of_sound_mps.unwrap_or(0.0);
        }
        let elapsed = start.elapsed();
        black_box(sum);
        println!(
            "ussa76 at 5 km: {:.1} ns/call",
            elapsed.as_secs_f64() * 1e9 / calls as f64
        );
    }
}
