//! Loopback integration tests of sim-host against the board emulator, no hardware. They
//! live in `tests/` (this library is empty on purpose):
//!
//! - `loopback`: lockstep and realtime flights over a pseudo-terminal pair in both protocols,
//!   MAVLink over UDP (both ways round) and both protocols over TCP.
//! - `control`: rate damping against open loop with misaligned canards (roll).
//! - `replay`: a tilt sequence host-side (bit for bit against `simulate --sequence`) and by
//!   the board from its detected launch (against `simulate` shifted by `t_L`).
//! - `pymavlink`: an independent MAVLink board in Python (`python/mav_board.py`, venv in
//!   `target/hil-venv` from `python/requirements.txt`).
//! - `faults`: a fault-injecting byte proxy between host and board (garbage, bit flips,
//!   truncated, oversize, dropped, duplicated and reordered frames, a silent board, the
//!   board's failsafe, a serial device that disappears).
//! - `preflight`: `sim-host preflight` against good and miswired emulated boards (both
//!   protocols, UDP), trims, a silent board.
//!
//! `tests/common` holds what they share, the proxy among it.
