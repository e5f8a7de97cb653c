//! Wire format shared by `sim-host` and the nose-cone unit (`no_std`).
//!
//! - [`message`]: the messages (sensor frame, fin command, hello, heartbeat, and the pad's
//!   actuator test with its answer).
//! - [`frame`]: postcard + CRC32 + COBS framing and a resynchronising stream decoder.
//! - [`handshake`]: the version check of the `Hello` exchange.
//! - [`vectors`]: the parser of the golden test vectors in `protocol/vectors/frames.txt`.
//! - `mavlink` (feature `mavlink`): the MAVLink HIL mapping and a MAVLink 2 stream parser.
//! - `link` (feature `link`): link specs and transports (serial, UDP, TCP) for both sides' hosts.
//!
//! The byte-level specification for a C implementer is `protocol/README.md`.
#![no_std]

#[cfg(feature = "std")]
extern crate std;

pub mod frame;
pub mod handshake;
pub mod message;
pub mod vectors;

#[cfg(feature = "link")]
pub mod link;
#[cfg(feature = "mavlink")]
pub mod mavlink;

pub use frame::{decode, encode, Decoder, DecoderStats, FrameError, MAX_FRAME_LEN};
pub use message::*;
