use super::*;
use crate::analysis::montecarlo::run_rng;

const BASE: &str = include_str!("../../../presets/elektron-1.toml");

#[test]
fn the_elektron_1_preset_declares_its_default_set() {
    let u = UncertaintyConfig::from_vehicle_toml(BASE, "preset elektron-1")
        .unwrap()
        .unwrap();
    assert_eq!(
        u.declared(),
        vec![
            "mass_kg",
            "water_volume_m3",
            "initial_pressure_pa",
            "drag_scale",
            "wind_speed_mps",
            "wind_from_deg",
            "cg_offset_m",
            "thrust_misalignment_deg"
        ]
    );
    assert_eq!(
        u.mass_kg,
        Some(Dist::Normal {
            mean: None,
            sd: 0.010
        })
    );
}

#[test]
fn errors_name_the_key_and_line() {
    let bad = format!("{BASE}\nmass_g = {{ dist = \"normal\", sd = 1.0 }}\n");
    let e = UncertaintyConfig::from_vehicle_toml(&bad, "v.toml").unwrap_err();
    assert!(
        e.starts_with("v.toml: key `uncertainty.mass_g`") && e.contains("line"),
        "{e}"
    );
    let bad = BASE.replace("sd = 0.010 }", "sd = -0.010 }");
    let e = UncertaintyConfig::from_vehicle_toml(&bad, "v.toml").unwrap_err();
    assert!(
        e.contains("key `uncertainty.mass_kg`") && e.contains("sd >= 0"),
        "{e}"
    );
    let bad = BASE.replace(
        "dist = \"uniform\", min = 0.0, max = 3.0",
        "dist = \"triangle\", min = 0.0, max = 3.0",
    );
    let e = UncertaintyConfig::from_vehicle_toml(&bad, "v.toml").unwrap_err();
    assert!(
        e.contains("uncertainty.wind_speed_mps") && e.contains("triangle"),
        "{e}"
    );
    let bad = BASE.replace("min = 0.0, max = 360.0", "min = 360.0, max = 0.0");
    let e = UncertaintyConfig::from_vehicle_toml(&bad, "v.toml").unwrap_err();
    assert!(
        e.contains("uncertainty.wind_from_deg") && e.contains("min <= max"),
        "{e}"
    );
}

#[test]
fn water_inputs_need_a_water_rocket() {
    let text = format!(
        "{}\n[uncertainty]\nwater_volume_m3 = {{ dist = \"normal\", sd = 1e-4 }}\n",
        crate::model::vehicle::preset_text("falcon9-ft").unwrap()
    );
    let u = UncertaintyConfig::from_vehicle_toml(&text, "f.toml")
        .unwrap()
        .unwrap();
    let cfg: VehicleConfig = toml::from_str(&text).unwrap();
    let e = u.check_applicable(&cfg).unwrap_err();
    assert!(e.contains("water_volume_m3") && e.contains("water"), "{e}");
}

#[test]
fn draws_follow_their_distributions_and_apply_to_the_files() {
    let u = UncertaintyConfig::from_vehicle_toml(BASE, "p")
        .unwrap()
        .unwrap();
    let cfg: VehicleConfig = toml::from_str(BASE).unwrap();
    let site = SiteConfig::default();
    let n = 4000;
    let draws: Vec<Draw> = (0..n)
        .map(|i| u.draw(&cfg, &site, &mut run_rng(3, i)))
        .collect();
    let mean = |k: usize| draws.iter().map(|d| d[k]).sum::<f64>() / n as f64;
    let sd = |k: usize| {
        let m = mean(k);
        (draws.iter().map(|d| (d[k] - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    };
    // Normal with the nominal mean: 1.134 kg, sd 10 g (3 standard errors: 0.5 g).
    assert!((mean(0) - 1.134).abs() < 5e-4 && (sd(0) / 0.010 - 1.0).abs() < 0.05);
    // Uniform [0, 360): mean 180, sd 360 / sqrt(12).
    assert!((mean(5) - 180.0).abs() < 5.0 && (sd(5) / (360.0 / 12f64.sqrt()) - 1.0).abs() < 0.03);
    assert!(draws.iter().all(|d| (0.0..=3.0).contains(&d[4])));
    // c.g. offsets y and z are independent draws.
    assert_ne!(draws[0][6], draws[0][7]);
    let (c, s) = apply(&u, &draws[0], &cfg, &site);
    assert_eq!(c.structure.mass_kg, draws[0][0]);
    assert_eq!(c.structure.cg_offset_m, [draws[0][6], draws[0][7]]);
    assert_eq!(c.aero.drag_scale, draws[0][3]);
    match (&c.propulsion, &s.wind) {
        (
            PropulsionConfig::Water(w),
            WindConfig::Steady {
                speed_mps,
                from_deg,
                ..
            },
        ) => {
            assert_eq!(w.water_volume_m3, draws[0][1]);
            assert_eq!(w.initial_pressure_pa, draws[0][2]);
            assert_eq!(
                (*speed_mps, *from_deg),
                (Some(draws[0][4]), Some(draws[0][5]))
            );
        }
        o => panic!("{o:?}"),
    }
}
