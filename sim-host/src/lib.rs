//! `sim-host`: the ELEKTRON I HIL bench's host side.
//!
//! - [`model`]: the thesis' 6-DOF launch-vehicle model (frames, gravity, atmosphere, aero,
//!   fins, propulsion, rail, integrators), free of I/O.
//! - [`cli`]: the command-line front end (`sim-host simulate`, `atmosphere`, `gravity`,
//!   `vehicles`), and the CSV writer of flight logs.
//! - [`sensors`]: accelerometer, gyro, magnetometer and barometer synthesis from the model's
//!   truth, with their error models, for the real-time loop.
pub mod analysis;
pub mod cli;
pub mod gap;
pub mod hil;
pub mod model;
pub mod plotting;
pub mod sensors;
pub mod views;
