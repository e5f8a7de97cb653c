//! The nose-cone unit's board-side core (`no_std`, no alloc, no panics on any input), shared
//! by a flashable firmware and the host emulator `board-emu`.
//!
//! - [`launch`]: launch detection from the axial specific force (threshold + hold time).
//! - [`controller`]: neutral, tilt-sequence and rate-damping fin commands.
//! - [`recovery`]: apogee detection (barometer while coasting, timer backup), the deploy output.
//! - [`sequence`]: the fixed-capacity tilt-sequence table and its CSV parser.
//! - [`board`]: [`Board`] ties them together behind the protocol's messages, with the
//!   failsafe timer, heartbeat and counters, the servo trims and the pad's actuator tests.
//! - `emu` (feature `std`): the emulator's link loop (postcard or MAVLink) around [`Board`].
#![no_std]

#[cfg(any(test, feature = "std"))]
extern crate std;

pub mod board;
pub mod controller;
pub mod launch;
pub mod recovery;
pub mod sequence;

#[cfg(feature = "std")]
pub mod emu;

pub use board::{Board, BoardConfig, ConfigError, Counters, HelloError, MAX_TRIM_RAD};
pub use controller::{Gains, Mode};
pub use launch::{LaunchConfig, LaunchDetector};
pub use recovery::{ApogeeConfig, ApogeeDetector, DeployReason};
pub use sequence::{parse_sequence, SeqError, SeqErrorReason, SequenceTable};

/// The protocol version this core speaks.
pub const SPEAKS_PROTOCOL: u16 = protocol::PROTOCOL_VERSION;

#[cfg(test)]
mod tests {
    #[test]
    fn speaks_the_shared_protocol() {
        assert_eq!(super::SPEAKS_PROTOCOL, protocol::PROTOCOL_VERSION);
    }
}
