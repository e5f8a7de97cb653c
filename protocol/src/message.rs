//! The messages both sides exchange. Field units are in the names; floats are IEEE-754 f32
//! (what the board computes with), times are u64 microseconds since the run started.
use serde::{Deserialize, Serialize};

/// Version announced in [`Hello`]; a peer with another major version is refused.
pub const PROTOCOL_VERSION: u16 = 1;

/// `SensorFrame::fresh` bits: which fields carry a new sample this frame.
pub mod fresh {
    pub const ACCEL: u8 = 1 << 0;
    pub const GYRO: u8 = 1 << 1;
    pub const MAG: u8 = 1 << 2;
    pub const BARO: u8 = 1 << 3;
    pub const ALL: u8 = ACCEL | GYRO | MAG | BARO;
}

/// `FinCommand::flags` / `Heartbeat::flags` bits: what the board is doing.
pub mod status {
    /// The board has detected the launch.
    pub const LAUNCHED: u8 = 1 << 0;
    /// Frames stopped for longer than the failsafe timeout: fins neutral.
    pub const FAILSAFE: u8 = 1 << 1;
    /// The board's controller is closed-loop (rate damping).
    pub const CLOSED_LOOP: u8 = 1 << 2;
    /// Recovery deployment output raised (the bench-extras issue).
    pub const DEPLOY: u8 = 1 << 3;
    /// An actuator test ([`super::ActuatorTest`]) drives the fins: this answer's angles are
    /// the test's, not the flight controller's.
    pub const ACTUATOR_TEST: u8 = 1 << 4;
}

/// [`ActuatorTest`] / [`ActuatorTestAck`] constants.
pub mod actuator_test {
    /// Fins A, B, C, D are `fin` 0, 1, 2, 3.
    pub const FIN_COUNT: u8 = 4;
    /// `fin` of the controller check: the board's rate-damping controller drives all four
    /// fins on the pad from the frames' gyro (it normally waits for the launch).
    pub const CONTROLLER: u8 = 4;
    /// Longest hold a request may ask for, ms (a test always ends by itself).
    pub const MAX_HOLD_MS: u16 = 10_000;

    /// `ActuatorTestAck::result` codes.
    pub mod result {
        /// The test runs from the next sensor frame on.
        pub const ACCEPTED: u8 = 0;
        /// Refused: the launch has been detected (tests run only on the pad).
        pub const REFUSED_LAUNCHED: u8 = 1;
        /// Refused: the board is in failsafe (no sensor frames: it commands no angles).
        pub const REFUSED_FAILSAFE: u8 = 2;
        /// Refused: the controller check asked of a board whose mode is not rate damping.
        pub const REFUSED_NOT_DAMPING: u8 = 3;
        /// Refused: a value out of range ([`super::super::ActuatorTest::check`]). Both
        /// decoders refuse such a request, so only a caller of the board core can send one.
        pub const REFUSED_INVALID: u8 = 4;
        /// The largest code defined.
        pub const LAST: u8 = REFUSED_INVALID;
    }
}

/// Host to board: one sample of every sensor (only the `fresh` ones are new).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SensorFrame {
    /// Increments by one per frame sent.
    pub seq: u32,
    /// Simulation time of the sample, us since the run started.
    pub time_us: u64,
    /// Bit set of [`fresh`].
    pub fresh: u8,
    /// Specific force at the IMU, body axes (x nose, y right fin, z belly), m/s^2.
    pub accel_mps2: [f32; 3],
    /// Body rates, rad/s.
    pub gyro_radps: [f32; 3],
    /// Magnetic field, body axes, microtesla.
    pub mag_ut: [f32; 3],
    /// Static pressure, Pa.
    pub pressure_pa: f32,
    /// Air temperature at the barometer, deg C.
    pub temperature_c: f32,
}

/// Board to host: the fin angles answering a sensor frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct FinCommand {
    /// `seq` of the sensor frame this answers.
    pub seq: u32,
    /// Commanded deflections of fins A, B, C, D (see docs/CONVENTIONS.md), rad.
    pub fin_rad: [f32; 4],
    /// Bit set of [`status`].
    pub flags: u8,
}

/// Either side, first: who it is and what it expects.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Hello {
    pub protocol_version: u16,
    /// 0 = host (sim-host), 1 = board.
    pub role: u8,
    /// Sensor frame rate the host sends, Hz.
    pub frame_rate_hz: u16,
    /// Accelerometer full scale, m/s^2 (the board may check its own range).
    pub accel_range_mps2: f32,
    /// Gyro full scale, rad/s.
    pub gyro_range_radps: f32,
    /// Fin deflection limit, rad.
    pub max_fin_rad: f32,
}

/// Either side, about 1 Hz: alive, and how it sees the link.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Heartbeat {
    pub uptime_ms: u32,
    /// Bit set of [`status`].
    pub flags: u8,
    /// Controller mode: 0 neutral, 1 tilt sequence, 2 rate damping.
    pub mode: u8,
    pub frames_received: u32,
    pub frames_rejected: u32,
}

/// Host to board, on the pad only: drive one fin to a set deflection (or run the controller
/// check) for a while, then go back to the controller's mode. Answered by [`ActuatorTestAck`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct ActuatorTest {
    /// 0..=3: fin A..D; [`actuator_test::CONTROLLER`] (4): the controller check.
    pub fin: u8,
    /// Deflection asked, -1..=1 of the fin's travel about its trim (the board's deflection
    /// limit less the trim's magnitude), so 0 is the trim; 0 for the controller check.
    pub target: f32,
    /// How long the board holds it, ms (0..=[`actuator_test::MAX_HOLD_MS`]; 0 ends a test in
    /// progress at once).
    pub hold_ms: u16,
}

/// Board to host: the answer to an [`ActuatorTest`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct ActuatorTestAck {
    /// The request's `fin`.
    pub fin: u8,
    /// One of [`actuator_test::result`].
    pub result: u8,
}

/// Everything on the wire is one of these (postcard encodes the variant index first).
/// Variants are only ever appended, so the bytes of the older ones never change.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Message {
    Hello(Hello),
    SensorFrame(SensorFrame),
    FinCommand(FinCommand),
    Heartbeat(Heartbeat),
    /// Variant 4.
    ActuatorTest(ActuatorTest),
    /// Variant 5.
    ActuatorTestAck(ActuatorTestAck),
}

/// A field value a message may not carry (the decoders refuse such a frame, the encoder
/// will not write one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum InvalidValue {
    /// `fin` above [`actuator_test::CONTROLLER`].
    Fin(u8),
    /// `target` NaN, infinite or outside -1..=1 (or not 0 for the controller check).
    Target,
    /// `hold_ms` above [`actuator_test::MAX_HOLD_MS`].
    HoldMs(u16),
    /// An `ActuatorTestAck::result` code that is not defined.
    Result(u8),
}

impl core::fmt::Display for InvalidValue {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            InvalidValue::Fin(n) => write!(
                f,
                "fin index {n} out of range (0..=3 fins A-D, 4 the controller check)"
            ),
            InvalidValue::Target => f.write_str(
                "actuator-test target must be a number in -1..=1 (0 for the controller check)",
            ),
            InvalidValue::HoldMs(ms) => write!(
                f,
                "actuator-test hold {ms} ms above the maximum {} ms",
                actuator_test::MAX_HOLD_MS
            ),
            InvalidValue::Result(r) => write!(f, "actuator-test result code {r} is not defined"),
        }
    }
}

impl ActuatorTest {
    /// Whether the values are in range (see [`InvalidValue`]).
    pub fn check(&self) -> Result<(), InvalidValue> {
        if self.fin > actuator_test::CONTROLLER {
            return Err(InvalidValue::Fin(self.fin));
        }
        let in_range = (-1.0..=1.0).contains(&self.target); // false for NaN
        if !in_range || (self.fin == actuator_test::CONTROLLER && self.target != 0.0) {
            return Err(InvalidValue::Target);
        }
        if self.hold_ms > actuator_test::MAX_HOLD_MS {
            return Err(InvalidValue::HoldMs(self.hold_ms));
        }
        Ok(())
    }
}

impl ActuatorTestAck {
    /// Whether the values are in range (see [`InvalidValue`]).
    pub fn check(&self) -> Result<(), InvalidValue> {
        if self.fin > actuator_test::CONTROLLER {
            return Err(InvalidValue::Fin(self.fin));
        }
        if self.result > actuator_test::result::LAST {
            return Err(InvalidValue::Result(self.result));
        }
        Ok(())
    }
}

impl Message {
    /// Whether every field holds a value it may carry. Only the actuator-test messages
    /// restrict their values; the others carry any bits (a NaN sensor reading is news).
    pub fn check(&self) -> Result<(), InvalidValue> {
        match self {
            Message::ActuatorTest(t) => t.check(),
            Message::ActuatorTestAck(a) => a.check(),
            _ => Ok(()),
        }
    }
}
