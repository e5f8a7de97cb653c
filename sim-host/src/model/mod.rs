//! The 6-DOF flight model of a launch vehicle in the lift-off phase (thesis chapter 3).
//! No I/O: vehicle and data files reach it as text through the caller.
pub mod aero;
pub mod atmosphere;
pub mod barrowman;
pub mod dynamics;
pub mod earth;
pub mod fins;
pub mod frames;
pub mod integrate;
pub mod propulsion;
pub mod recovery;
pub mod sequence;
pub mod sim;
pub mod vehicle;
pub mod wind;

#[cfg(test)]
mod extension_tests;
