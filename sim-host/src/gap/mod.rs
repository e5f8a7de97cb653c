//! Sim-to-real gap diagnosis (issue 4): recorded flight logs, their alignment to the model's
//! clock, the residuals between a log and the model, the effects a nominal model can lack,
//! synthetic flights that carry them, the fit that finds them, and how far the gap shrinks
//! once they are added.
pub mod align;
pub mod bench;
pub mod calibrate;
pub mod diagnose;
pub mod effects;
pub mod fit;
pub mod log;
pub mod plots;
pub mod predict;
pub mod residuals;
pub mod synth;
#[cfg(test)]
pub(crate) mod testgen;

pub use log::{Channel, Stream};
