//! `sim-host simulate`: fly a vehicle offline and print a summary.
use super::flightlog::FlightLog;
use crate::model::integrate::Tolerance;
use crate::model::sequence::{Commands, Sequence};
use crate::model::sim::{
    fly, EventKind, Flight, FlyOptions, Integrator, SiteConfig, Until, SITE_PRESETS,
};
use crate::model::vehicle::Vehicle;
use anyhow::Context;
use serde_json::json;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A built-in vehicle (`sim-host vehicles`) or a vehicle TOML file.
    #[arg(long, default_value = "elektron-1")]
    pub vehicle: String,
    /// A built-in site (default, spaceport-america, cape-canaveral) or a site TOML file;
    /// default: the vehicle's own default site, else `default`.
    #[arg(long)]
    pub site: Option<String>,
    /// A command sequence CSV (t_s,fin_a_deg,...,tvc_yaw_deg).
    #[arg(long)]
    pub sequence: Option<String>,
    /// apogee, impact, or a time in seconds.
    #[arg(long, default_value = "impact", allow_hyphen_values = true)]
    pub until: String,
    /// Fixed-step RK4 rate.
    #[arg(long, default_value_t = 1000.0, allow_hyphen_values = true)]
    pub rate_hz: f64,
    /// rk4 (fixed step at --rate-hz) or dopri (adaptive Dormand-Prince 5(4) at --rtol).
    #[arg(long, default_value = "rk4")]
    pub integrator: String,
    /// Relative tolerance of the adaptive integrator.
    #[arg(long, default_value_t = 1e-6, allow_hyphen_values = true)]
    pub rtol: f64,
    /// Interval between rows of the CSV log.
    #[arg(long, default_value_t = 0.01, allow_hyphen_values = true)]
    pub output_interval_s: f64,
    /// Write the flight log (CSV) here.
    #[arg(long)]
    pub out: Option<String>,
    /// Print the summary as one JSON object on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Parse `--until`.
pub fn parse_until(s: &str) -> anyhow::Result<Until> {
    Ok(match s {
        "apogee" => Until::Apogee,
        "impact" => Until::Impact,
        t => {
            let v: f64 = t.parse().map_err(|_| {
                anyhow::anyhow!("--until must be apogee, impact or a number of seconds, got `{t}`")
            })?;
            if !(v.is_finite() && v > 0.0) {
                anyhow::bail!("--until seconds must be > 0, got {t}");
            }
            Until::Time(v)
        }
    })
}

/// Load the vehicle and its site and build the flight on the rail.
pub fn build_flight(vehicle: &str, site: Option<&str>) -> anyhow::Result<(Flight, SiteConfig)> {
    let v = Vehicle::load(vehicle)?;
    let site_name = site
        .map(str::to_string)
        .or_else(|| v.default_site.clone())
        .unwrap_or_else(|| "default".into());
    let site = SiteConfig::load(&site_name).map_err(anyhow::Error::msg)?;
    let model = site.model(v).map_err(|e| {
        let file = if SITE_PRESETS.iter().any(|(n, _)| *n == site_name) {
            format!("site preset {site_name}")
        } else {
            site_name.clone()
        };
        anyhow::anyhow!("{file}: {}", keyed(&e))
    })?;
    Ok((Flight::on_rail(model, &site), site))
}

/// Put a model error of the form "some.key: reason" into the `key `some.key`: reason` form
/// the vehicle and site checks use; other messages pass unchanged.
fn keyed(e: &str) -> String {
    if e.starts_with("key `") {
        return e.to_string();
    }
    match e.split_once(": ") {
        Some((k, r))
            if !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_.[]".contains(c)) =>
        {
            format!("key `{k}`: {r}")
        }
        _ => e.to_string(),
    }
}

/// Why a run ended: the event `--until` asked for, its time, or the hard time limit.
pub fn end_reason(f: &Flight, opts: &FlyOptions) -> &'static str {
    match opts.until {
        Until::Apogee if f.event_time(EventKind::Apogee).is_some() => "apogee",
        Until::Apogee | Until::Impact if f.finished() => "impact",
        Until::Time(t) if t <= opts.max_time_s => "time",
        _ => "time_limit",
    }
}

/// Whether a record holds only finite numbers (the integration has not diverged).
fn record_is_finite(r: &crate::model::sim::Record) -> bool {
    let v = |x: nalgebra::Vector3<f64>| x.iter().all(|c| c.is_finite());
    r.t_s.is_finite()
        && v(r.r_eci_m)
        && v(r.v_eci_mps)
        && v(r.omega_b_radps)
        && r.q_b_to_eci.coords.iter().all(|c| c.is_finite())
        && r.alt_m.is_finite()
        && r.loads.mach.is_finite()
        && r.loads.qbar_pa.is_finite()
}

/// Which command columns of a sequence file are ever non-zero: (fins, TVC).
fn sequence_uses(text: &str) -> (bool, bool) {
    let (mut fins, mut tvc) = (false, false);
    let rows = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .skip(1); // the header
    for row in rows {
        for (i, f) in row.split(',').enumerate() {
            let nonzero = f.trim().parse::<f64>().map(|x| x != 0.0).unwrap_or(false);
            match i {
                1..=4 => fins |= nonzero,
                5 | 6 => tvc |= nonzero,
                _ => {}
            }
        }
    }
    (fins, tvc)
}

/// The summary object shared by `--json` and the text output.
pub fn summary_json(f: &Flight, site: &SiteConfig) -> serde_json::Value {
    let s = &f.stats;
    let events: Vec<_> = f
        .events()
        .map(|e| json!({"name": e.kind.name(), "t_s": e.t_s}))
        .collect();
    json!({
        "vehicle": f.model.vehicle.name,
        "apogee_reached": f.event_time(EventKind::Apogee).is_some(),
        "apogee_m": s.apogee_msl_m - site.alt_m,
        "apogee_msl_m": s.apogee_msl_m,
        "apogee_time_s": f.event_time(EventKind::Apogee).unwrap_or(s.apogee_t_s),
        "max_speed_mps": s.max_speed_mps,
        "max_speed_time_s": s.max_speed_t_s,
        "max_accel_mps2": s.max_accel_mps2,
        "max_specific_force_mps2": s.max_specific_force_mps2,
        "max_mach": s.max_mach,
        "max_qbar_pa": s.max_qbar_pa,
        "burnout_time_s": f.event_time(EventKind::Burnout),
        "liftoff_time_s": f.event_time(EventKind::Liftoff),
        "rail_exit_time_s": f.event_time(EventKind::RailExit),
        "rail_exit_speed_mps": s.rail_exit_speed_mps,
        "impact_time_s": f.event_time(EventKind::Impact),
        "impact_speed_mps": f.event_time(EventKind::Impact).map(|_| s.impact_speed_mps),
        "flight_time_s": f.t_s,
        "events": events,
        "recovery": f.recovery_report(),
    })
}

/// One line on the recovery: the deployment (or its absence), its flags, the descent and the
/// landing point.
pub fn recovery_text(r: &crate::model::recovery::RecoveryReport) -> String {
    let n = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.1}"));
    let mut s = match r.deploy_time_s {
        Some(t) => format!(
            "deployed at {t:.3} s, {} m above the site, airspeed {} m/s{}",
            n(r.deploy_altitude_m),
            n(r.deploy_airspeed_mps),
            if r.too_early { " (TOO EARLY)" } else { "" }
        ),
        None => "NEVER deployed".to_string(),
    };
    if r.descent_rate_mps.is_some() {
        s.push_str(&format!(
            "; touchdown at {} m/s down (canopy's steady rate {:.1} m/s), {} m from the pad ({} m N, {} m E)",
            n(r.descent_rate_mps),
            r.terminal_descent_rate_mps,
            n(r.landing_distance_m),
            n(r.landing_north_m),
            n(r.landing_east_m)
        ));
    }
    s
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let until = parse_until(&a.until)?;
    if !(a.rate_hz.is_finite() && a.rate_hz > 0.0) {
        anyhow::bail!("--rate-hz must be > 0, got {}", a.rate_hz);
    }
    if !(a.output_interval_s.is_finite() && a.output_interval_s > 0.0) {
        anyhow::bail!(
            "--output-interval-s must be > 0, got {}",
            a.output_interval_s
        );
    }
    let integrator = match a.integrator.as_str() {
        "rk4" => Integrator::Rk4 { rate_hz: a.rate_hz },
        "dopri" | "dp" | "dormand-prince" => {
            if !(a.rtol.is_finite() && a.rtol > 0.0 && a.rtol < 1.0) {
                anyhow::bail!("--rtol must be in (0, 1), got {}", a.rtol);
            }
            Integrator::DormandPrince(Tolerance {
                rtol: a.rtol,
                atol: a.rtol * 1e-3,
                ..Default::default()
            })
        }
        o => anyhow::bail!("--integrator must be rk4 or dopri, got `{o}`"),
    };
    let (mut flight, site) = build_flight(&a.vehicle, a.site.as_deref())?;
    // Offline there is no board: the host deploys the parachute at apogee (plus its delay).
    flight.deploy_at_apogee();
    let sequence = match &a.sequence {
        Some(p) => {
            let t = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read the sequence file {p}"))?;
            let s = Sequence::parse(&t).map_err(|e| anyhow::anyhow!("{p}: {e}"))?;
            let (fins, tvc) = sequence_uses(&t);
            let v = &flight.model.vehicle;
            if fins && v.fins.is_none() {
                eprintln!(
                    "sim-host: warning: {p} commands fins but {} has no [fins]; they are ignored",
                    v.name
                );
            }
            if tvc && v.tvc.is_none() {
                eprintln!(
                    "sim-host: warning: {p} commands TVC but {} has no [tvc]; it is ignored",
                    v.name
                );
            }
            Some(s)
        }
        None => None,
    };
    let mut log = match &a.out {
        Some(p) => {
            let f = std::fs::File::create(p)
                .with_context(|| format!("cannot create the flight log {p}"))?;
            Some(FlightLog::new(std::io::BufWriter::new(f))?)
        }
        None => None,
    };
    let mut io_err: Option<std::io::Error> = None;
    // Time of the first record with a non-finite number (the integration diverged).
    let mut diverged_at: Option<f64> = None;
    let mut last_finite_t = 0.0;
    let opts = FlyOptions {
        integrator,
        until,
        output_interval_s: a.output_interval_s,
        ..Default::default()
    };
    let mut commands = |t: f64| {
        sequence
            .as_ref()
            .map(|s| s.sample(t))
            .unwrap_or(Commands::default())
    };
    let mut sink = |r: &crate::model::sim::Record| {
        if diverged_at.is_none() {
            if record_is_finite(r) {
                last_finite_t = r.t_s;
            } else {
                diverged_at = Some(r.t_s);
            }
        }
        if let Some(l) = log.as_mut() {
            if io_err.is_none() {
                if let Err(e) = l.write(r) {
                    io_err = Some(e);
                }
            }
        }
    };
    let flight = fly(flight, &opts, &mut commands, &mut sink);
    if let Some(e) = io_err {
        let p = a.out.as_deref().unwrap_or("");
        return Err(e).with_context(|| format!("writing the flight log {p}"));
    }
    if let Some(l) = log {
        l.finish().with_context(|| {
            format!("writing the flight log {}", a.out.as_deref().unwrap_or(""))
        })?;
    }
    if diverged_at.is_some() || !flight.x.0.iter().all(|v| v.is_finite()) {
        let at = diverged_at.map_or_else(
            || format!("by t = {} s", flight.t_s),
            |t| format!("at t = {t} s"),
        );
        anyhow::bail!(
            "the integration diverged: the state is not finite {at} (last finite sample at \
             t = {last_finite_t} s){}; try a higher --rate-hz, --integrator dopri, or a shorter \
             --until",
            a.out
                .as_deref()
                .map(|p| format!("; the log up to there is in {p}"))
                .unwrap_or_default()
        );
    }
    let end = end_reason(&flight, &opts);
    if end == "time_limit" {
        let what = match opts.until {
            Until::Apogee => "apogee",
            Until::Impact => "impact",
            Until::Time(_) => "the requested time",
        };
        eprintln!(
            "sim-host: warning: the run stopped at the {} s limit before {what}",
            opts.max_time_s
        );
    }
    let mut summary = summary_json(&flight, &site);
    summary["end_reason"] = json!(end);
    if a.json {
        super::print_json(&summary)
    } else {
        let g = |k: &str| {
            summary[k]
                .as_f64()
                .map(|x| format!("{x:.3}"))
                .unwrap_or_else(|| "-".into())
        };
        println!("{} from {} m MSL", flight.model.vehicle.name, site.alt_m);
        if summary["apogee_reached"] == json!(true) {
            println!(
                "  apogee             {} m above the site ({} m MSL) at {} s",
                g("apogee_m"),
                g("apogee_msl_m"),
                g("apogee_time_s")
            );
        } else {
            println!(
                "  highest point      {} m above the site ({} m MSL) at {} s (no apogee before the run ended)",
                g("apogee_m"),
                g("apogee_msl_m"),
                g("apogee_time_s")
            );
        }
        println!(
            "  max speed          {} m/s at {} s, Mach {}",
            g("max_speed_mps"),
            g("max_speed_time_s"),
            g("max_mach")
        );
        println!(
            "  max acceleration   {} m/s^2 (kinematic), {} m/s^2 specific force",
            g("max_accel_mps2"),
            g("max_specific_force_mps2")
        );
        println!(
            "  rail exit          {} m/s at {} s; burnout at {} s",
            g("rail_exit_speed_mps"),
            g("rail_exit_time_s"),
            g("burnout_time_s")
        );
        println!("  events:");
        for e in flight.events() {
            println!("    {:<16} {:8.3} s", e.kind.name(), e.t_s);
        }
        if let Some(r) = flight.recovery_report() {
            println!("  recovery           {}", recovery_text(&r));
        }
        println!("  run ended          at {} s ({end})", g("flight_time_s"));
        if let Some(p) = &a.out {
            println!("  log written to {p}");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_messages_get_the_key_form() {
        assert_eq!(
            keyed("planet.shape: must be \"wgs84\" or \"sphere\""),
            "key `planet.shape`: must be \"wgs84\" or \"sphere\""
        );
        assert_eq!(keyed("wind.points[1]: x"), "key `wind.points[1]`: x");
        assert_eq!(keyed("key `lat_deg`: y"), "key `lat_deg`: y");
        assert_eq!(keyed("steady wind needs a: b"), "steady wind needs a: b");
    }

    #[test]
    fn which_actuators_a_sequence_moves() {
        let h = crate::model::sequence::HEADER;
        assert_eq!(
            sequence_uses(&format!("{h}\n1,0,0,0,0,0,0\n")),
            (false, false)
        );
        assert_eq!(
            sequence_uses(&format!("# c\n{h}\n1,0,2,0,0,0,0\n")),
            (true, false)
        );
        assert_eq!(
            sequence_uses(&format!("{h}\n1,0,0,0,0,0,-1\n")),
            (false, true)
        );
    }

    #[test]
    fn until_parses() {
        assert_eq!(parse_until("apogee").unwrap(), Until::Apogee);
        assert_eq!(parse_until("impact").unwrap(), Until::Impact);
        assert_eq!(parse_until("2.5").unwrap(), Until::Time(2.5));
        for bad in ["0", "-1", "inf", "nan", "soon", ""] {
            assert!(parse_until(bad).is_err(), "{bad}");
        }
    }
}
