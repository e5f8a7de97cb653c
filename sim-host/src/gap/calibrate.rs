//! Calibration: fit named vehicle-file parameters (the constants the thesis had to guess) to a
//! recorded flight with the diagnosis' machinery, and write a vehicle file carrying the fitted
//! values with their uncertainties as comments.
//!
//! A parameter is named by its key path in the vehicle file, e.g.
//! `propulsion.discharge_coefficient`, `propulsion.initial_pressure_pa`, `aero.drag.ca0`. Its
//! prior is the file's value with a 25 % standard deviation; the fit's uncertainty is inflated
//! by the misfit per degree of freedom and by the residuals' correlation, so it stays honest
//! when the model cannot match the log exactly.
use super::diagnose::{prepare, rms, shrinkage_star_pct, DiagnoseConfig, HeldOutOut, Subset};
use super::effects::Scenario;
use super::fit::Param;
use super::log::FlightLog;
use crate::model::vehicle::VehicleConfig;
use serde::Serialize;

/// One calibrated parameter.
#[derive(Clone, Debug, Serialize)]
pub struct CalibratedParam {
    pub path: String,
    pub before: f64,
    pub value: f64,
    pub sigma: f64,
}

/// The result of a calibration.
#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    pub params: Vec<CalibratedParam>,
    /// Noise-normalised residual RMS over all fitted samples, before and after.
    pub rms_before: f64,
    pub rms_after: f64,
    /// Refit on the pad-to-early-coast data, evaluated on the late coast.
    pub held_out: Option<HeldOutOut>,
    /// The vehicle file with the fitted values (comments and layout kept).
    #[serde(skip)]
    pub toml: String,
}

fn get_number(v: &toml::Value, path: &str) -> Result<f64, String> {
    let mut cur = v;
    for k in path.split('.') {
        cur = cur
            .get(k)
            .ok_or_else(|| format!("--params {path}: the vehicle has no key `{k}` there"))?;
    }
    match cur {
        toml::Value::Float(f) => Ok(*f),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(format!(
            "--params {path}: not a number in the vehicle file (it is a {})",
            other.type_str()
        )),
    }
}

fn set_number(v: &mut toml::Value, path: &str, x: f64) -> Result<(), String> {
    let keys: Vec<&str> = path.split('.').collect();
    let mut cur = v;
    for k in &keys[..keys.len() - 1] {
        cur = cur
            .get_mut(*k)
            .ok_or_else(|| format!("--params {path}: no key `{k}`"))?;
    }
    let last = keys[keys.len() - 1];
    let t = cur
        .as_table_mut()
        .ok_or_else(|| format!("--params {path}: not inside a table"))?;
    t.insert(last.to_string(), toml::Value::Float(x));
    Ok(())
}

/// Set the calibrated values in the vehicle file's text, keeping its comments: a header lists
/// every fit, and a value on its own line also gets its note beside it (TOML has no comments
/// inside an inline table).
fn edit_text(text: &str, params: &[CalibratedParam], log_name: &str) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e| format!("vehicle file: {e}"))?;
    let note = |p: &CalibratedParam| {
        format!(
            "calibrated to {log_name}: {:.6} +/- {:.2e} (1 sigma), was {}",
            p.value, p.sigma, p.before
        )
    };
    for p in params {
        let keys: Vec<&str> = p.path.split('.').collect();
        let mut item: &mut toml_edit::Item = doc.as_item_mut();
        let mut inline = false;
        for k in &keys {
            inline |= item.is_inline_table();
            item = item
                .get_mut(*k)
                .ok_or_else(|| format!("{}: key `{k}` not found in the text", p.path))?;
        }
        let slot = item
            .as_value_mut()
            .ok_or_else(|| format!("{}: not a value", p.path))?;
        let decor = slot.decor().clone();
        *slot = toml_edit::Value::from(p.value);
        if let Some(pre) = decor.prefix() {
            slot.decor_mut().set_prefix(pre.clone());
        }
        if inline {
            if let Some(suf) = decor.suffix() {
                slot.decor_mut().set_suffix(suf.clone());
            }
        } else {
            slot.decor_mut().set_suffix(format!("  # {}", note(p)));
        }
    }
    let header: String = params
        .iter()
        .map(|p| format!("# {} {}\n", p.path, note(p)))
        .collect();
    Ok(format!("{header}{doc}"))
}

/// Fit the vehicle parameters at `paths` to the log. `vehicle_text` is the nominal vehicle
/// file's text (for the calibrated copy).
pub fn calibrate(
    log: &FlightLog,
    nominal: &Scenario,
    vehicle_text: &str,
    paths: &[String],
    cfg: &DiagnoseConfig,
) -> Result<Calibration, String> {
    if paths.is_empty() {
        return Err("--params: name at least one vehicle parameter".into());
    }
    let base = toml::Value::try_from(&nominal.vehicle).map_err(|e| e.to_string())?;
    let mut params = Vec::new();
    for p in paths {
        let v = get_number(&base, p)?;
        let sigma = if v != 0.0 { 0.25 * v.abs() } else { 1.0 };
        let (lo, hi) = if v > 0.0 {
            (v * 1e-3, v * 1e3)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
        params.push(Param::new(p, v, sigma, lo, hi));
    }
    let before: Vec<f64> = params.iter().map(|p| p.prior_mean).collect();
    let make = |x: &[f64]| -> Option<Scenario> {
        let mut v = base.clone();
        for (p, x) in paths.iter().zip(x) {
            set_number(&mut v, p, *x).ok()?;
        }
        let vc: VehicleConfig = v.try_into().ok()?;
        let mut sc = nominal.clone();
        sc.vehicle = vc;
        Some(sc)
    };
    // The calibrated file must build: check the prior's scenario first, with its reason.
    make(&before)
        .ok_or("the vehicle parameters could not be set")?
        .build_vehicle()?;
    let (_al, phases, apogee_s, eng) = prepare(log, nominal, cfg)?;
    let k = params.len();
    let nom_fit = eng
        .fit_scenario(Vec::new(), &|_| Some(nominal.clone()), Subset::All, 1.0)
        .ok_or("the nominal model cannot be flown")?;
    let r0 = eng
        .residuals_of(nominal, nom_fit.params[0], Subset::All, true)
        .unwrap_or_default();
    let fit1 = eng
        .fit_scenario(params.clone(), &make, Subset::All, 1.0)
        .ok_or("the calibration fit failed")?;
    let sc1 = make(&fit1.params[..k]).ok_or("the fitted parameters do not build")?;
    let r_w = eng
        .residuals_of(&sc1, fit1.params[k], Subset::All, false)
        .unwrap_or_default();
    let n = r_w.len().max(k + 2);
    let misfit = (fit1.chi2_data / (n - k - 1) as f64).max(1.0);
    let inflation = misfit / super::diagnose::effective_fraction(&r_w);
    let r1 = eng
        .residuals_of(&sc1, fit1.params[k], Subset::All, true)
        .unwrap_or_default();
    let out: Vec<CalibratedParam> = paths
        .iter()
        .enumerate()
        .map(|(i, p)| CalibratedParam {
            path: p.clone(),
            before: before[i],
            value: fit1.params[i],
            sigma: fit1.sigma[i] * inflation.sqrt(),
        })
        .collect();
    // Held out: the late coast.
    let split = phases.air_pulse_end_s + 0.5 * (apogee_s - phases.air_pulse_end_s);
    let held_out = (|| {
        let (fit_on, eval_on) = (Subset::Before(split), Subset::After(split));
        let nb = eng.fit_scenario(Vec::new(), &|_| Some(nominal.clone()), fit_on, 1.0)?;
        let fa = eng.fit_scenario(params.clone(), &make, fit_on, 1.0)?;
        let rb = eng.residuals_of(nominal, nb.params[0], eval_on, true)?;
        let sca = make(&fa.params[..k])?;
        let ra = eng.residuals_of(&sca, fa.params[k], eval_on, true)?;
        Some(HeldOutOut {
            fit_on: "pad, rail, thrust, air pulse and early coast".into(),
            evaluated_on: "late coast".into(),
            shrinkage_pct: shrinkage_star_pct(rms(&rb), rms(&ra), 1.0),
        })
    })();
    let toml = edit_text(vehicle_text, &out, &log.file)?;
    Ok(Calibration {
        params: out,
        rms_before: rms(&r0),
        rms_after: rms(&r1),
        held_out,
        toml,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_keeps_comments_and_sets_values() {
        let text = "# top\n[propulsion]\n# the nozzle\ndischarge_coefficient = 0.98 # guess\n";
        let p = CalibratedParam {
            path: "propulsion.discharge_coefficient".into(),
            before: 0.98,
            value: 0.91,
            sigma: 0.004,
        };
        let out = edit_text(text, &[p], "flight.csv").unwrap();
        assert!(
            out.contains("# top") && out.contains("# the nozzle"),
            "{out}"
        );
        let v: toml::Value = out.parse().unwrap();
        assert_eq!(
            v["propulsion"]["discharge_coefficient"].as_float(),
            Some(0.91)
        );
        assert!(
            out.contains("calibrated to flight.csv: 0.910000 +/- 4.00e-3"),
            "{out}"
        );
    }

    #[test]
    fn paths_that_are_not_numbers_are_refused() {
        let v: toml::Value = "[a]\nb = \"x\"\nc = 2\n".parse().unwrap();
        assert!(get_number(&v, "a.b").unwrap_err().contains("not a number"));
        assert!(get_number(&v, "a.z").unwrap_err().contains("no key `z`"));
        assert_eq!(get_number(&v, "a.c").unwrap(), 2.0);
    }
}
