//! The command line (clap). One module per subcommand; conventions for all of them:
//! `--json` prints one JSON object on stdout instead of text, `--out FILE` names a file,
//! `--out-dir DIR` a folder. Errors go to stderr with exit code 1 (2 for usage errors).
pub mod atmosphere;
pub mod capture;
pub mod demo;
pub mod diagnose;
pub mod flightlog;
pub mod gravity;
pub mod linearize;
pub mod montecarlo;
pub mod preflight;
pub mod replay_log;
pub mod report;
pub mod run;
pub mod sensitivity;
pub mod simulate;
pub mod synth;
pub mod vehicles;
pub mod view;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "sim-host",
    version,
    about = "ELEKTRON I HIL bench: 6-DOF flight model, real-time host and analysis"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Fly a vehicle offline and print a summary.
    Simulate(simulate::Args),
    /// U.S. Standard Atmosphere 1976 at a geometric altitude.
    Atmosphere(atmosphere::Args),
    /// Gravitation (no centrifugal term) at a geodetic point, in local NED.
    Gravity(gravity::Args),
    /// List the built-in vehicles, or print one's TOML.
    Vehicles(vehicles::Args),
    /// Fly in real time (or lockstep) against the board or its emulator over a link.
    Run(run::Args),
    /// A loopback HIL flight with the board emulator over a pseudo-terminal (no hardware).
    Demo(demo::Args),
    /// Write a synthetic recorded flight with chosen or drawn effects, and its truth.
    Synth(synth::Args),
    /// Diagnose a recorded flight: where it departs from the model, which effect explains it.
    Diagnose(diagnose::Args),
    /// The diagnosis' blind benchmark on synthetic flights.
    DiagnoseBench(diagnose::BenchArgs),
    /// Fit named vehicle-file parameters to a recorded flight; write the calibrated file.
    Calibrate(diagnose::CalibrateArgs),
    /// Decode a link capture (`run --capture`) into a table, or play its board side back.
    ReplayCapture(capture::Args),
    /// Feed a recorded flight's sensor streams to the board, open loop; record its commands.
    ReplayLog(replay_log::Args),
    /// Check the board on the pad before flight: trims, each fin's direction and travel,
    /// rate-damping direction, latency; a pass/fail table.
    Preflight(preflight::Args),
    /// The linear model of thesis 4.4 at a trim: A, B, eigenvalues, modes, a ZOH discrete model.
    Linearize(linearize::Args),
    /// The poles against speed, inertia or the pitch-moment coefficient (thesis 4.4.1).
    Sensitivity(sensitivity::Args),
    /// Monte Carlo dispersion of apogee and landing over the vehicle's declared uncertainties.
    Montecarlo(montecarlo::Args),
    /// Serve the dashboard's page for a recorded or simulated flight, with a time slider.
    View(view::Args),
    /// Write PNG and SVG plots of a flight, a HIL run or a diagnosis, and an HTML page.
    Report(report::Args),
}

/// Run the CLI and map errors to exit codes.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Atmosphere(a) => atmosphere::run(&a),
        Command::Gravity(a) => gravity::run(&a),
        Command::Vehicles(a) => vehicles::run(&a),
        Command::Run(a) => run::run(&a),
        Command::Demo(a) => demo::run(&a),
        Command::Synth(a) => synth::run(&a),
        Command::Diagnose(a) => diagnose::run(&a),
        Command::DiagnoseBench(a) => diagnose::run_bench_cmd(&a),
        Command::Calibrate(a) => diagnose::run_calibrate(&a),
        Command::ReplayCapture(a) => capture::run(&a),
        Command::ReplayLog(a) => replay_log::run(&a),
        Command::Preflight(a) => preflight::run(&a),
        Command::Linearize(a) => linearize::run(&a),
        Command::Sensitivity(a) => sensitivity::run(&a),
        Command::Montecarlo(a) => montecarlo::run(&a),
        Command::View(a) => view::run(&a),
        Command::Report(a) => report::run(&a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sim-host: error: {}", one_line(&format!("{e:#}")));
            ExitCode::from(1)
        }
    }
}

/// An error message on one line (the TOML parser's messages can span several).
fn one_line(msg: &str) -> String {
    msg.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// Print a serde value as one line of JSON on stdout.
pub fn print_json(v: &serde_json::Value) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string(v)?);
    Ok(())
}
