//! Sim-to-real gap diagnosis (issue 4): recorded flight logs, their alignment to the model's
//! clock, and the residuals between a log and a prediction.
pub mod align;
pub mod log;
pub mod residuals;
#[cfg(test)]
pub(crate) mod testgen;
