//! Analysis on top of the flight model (docs/analysis.md): the linear model of thesis 4.4
//! and its discrete form ([`linear`]), the sensitivity of its poles (4.4.1,
//! [`sensitivity`]), Monte Carlo dispersion ([`montecarlo`], [`uncertainty`]) and their
//! pictures ([`plots`]).
pub mod linear;
pub mod montecarlo;
pub mod plots;
pub mod sensitivity;
pub mod uncertainty;
