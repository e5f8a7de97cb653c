//! Sim-to-real gap diagnosis (issue 4): the effects a nominal model can lack and the
//! synthetic recorded flights that carry them.
pub mod effects;
pub mod synth;
