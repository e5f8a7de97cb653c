//! Messages and helpers shared by the integration tests.
#![allow(dead_code)]

use protocol::frame::{encode, MAX_FRAME_LEN};
use protocol::message::{
    actuator_test, fresh, status, ActuatorTest, ActuatorTestAck, FinCommand, Heartbeat, Hello,
    Message, SensorFrame,
};

/// Encodes `msg` into a fresh Vec (tests only; the library never allocates).
pub fn frame(msg: &Message) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = encode(msg, &mut out).expect("every message fits MAX_FRAME_LEN");
    out[..n].to_vec()
}

/// A frame with a valid CRC around the canonical postcard bytes of `msg`, whatever its
/// values: what a buggy or hostile peer would send (the encoder refuses invalid values).
pub fn frame_unchecked(msg: &Message) -> Vec<u8> {
    let mut body = [0u8; 128];
    let body = postcard::to_slice(msg, &mut body).unwrap();
    let mut raw = body.to_vec();
    raw.extend(protocol::frame::frame_crc(body).to_le_bytes());
    // COBS; raw is shorter than 254 bytes, so one block per zero.
    let mut out = vec![0u8];
    let mut code_at = 0;
    for b in raw {
        if b == 0 {
            out[code_at] = (out.len() - code_at) as u8;
            code_at = out.len();
            out.push(0);
        } else {
            out.push(b);
        }
    }
    out[code_at] = (out.len() - code_at) as u8;
    out.push(0);
    out
}

/// Bitwise equality (NaN == NaN with the same bits, -0.0 != 0.0): equal postcard bytes.
pub fn same(a: &Message, b: &Message) -> bool {
    let mut x = [0u8; 128];
    let mut y = [0u8; 128];
    postcard::to_slice(a, &mut x).unwrap() == postcard::to_slice(b, &mut y).unwrap()
}

pub fn hello(role: u8) -> Hello {
    Hello {
        protocol_version: protocol::PROTOCOL_VERSION,
        role,
        frame_rate_hz: 500,
        accel_range_mps2: 16.0 * 9.80665,
        gyro_range_radps: 2000.0_f32.to_radians(),
        max_fin_rad: 15.0_f32.to_radians(),
    }
}

/// The golden vectors of `vectors/frames.txt`, in file order: one per message type plus
/// edge cases. Changing one changes the wire format: bump PROTOCOL_VERSION and regenerate.
pub fn golden() -> Vec<(&'static str, Message)> {
    vec![
        ("hello_host", Message::Hello(hello(0))),
        ("hello_board", Message::Hello(hello(1))),
        (
            "hello_extremes",
            Message::Hello(Hello {
                protocol_version: u16::MAX,
                role: u8::MAX,
                frame_rate_hz: u16::MAX,
                accel_range_mps2: f32::INFINITY,
                gyro_range_radps: f32::NAN,
                max_fin_rad: -0.0,
            }),
        ),
        (
            "sensor_frame_on_pad",
            Message::SensorFrame(SensorFrame {
                seq: 1,
                time_us: 2000,
                fresh: fresh::ALL,
                accel_mps2: [9.80665, 0.0, 0.0],
                gyro_radps: [0.001, -0.002, 0.0005],
                mag_ut: [-44.2, 1.3, 20.1],
                pressure_pa: 98_000.0,
                temperature_c: 15.0,
            }),
        ),
        (
            "sensor_frame_default",
            Message::SensorFrame(SensorFrame::default()),
        ),
        (
            "sensor_frame_extremes",
            Message::SensorFrame(SensorFrame {
                seq: u32::MAX,
                time_us: u64::MAX,
                fresh: u8::MAX,
                accel_mps2: [f32::NAN, f32::INFINITY, f32::NEG_INFINITY],
                gyro_radps: [-0.0, f32::MIN_POSITIVE, f32::from_bits(1)],
                mag_ut: [f32::MAX, f32::MIN, f32::EPSILON],
                pressure_pa: f32::NAN,
                temperature_c: f32::NEG_INFINITY,
            }),
        ),
        (
            "fin_command_typical",
            Message::FinCommand(FinCommand {
                seq: 300,
                fin_rad: [0.05, -0.05, 0.0, 0.1],
                flags: status::LAUNCHED | status::CLOSED_LOOP,
            }),
        ),
        (
            "fin_command_default",
            Message::FinCommand(FinCommand::default()),
        ),
        (
            "fin_command_extremes",
            Message::FinCommand(FinCommand {
                seq: u32::MAX,
                fin_rad: [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0],
                flags: u8::MAX,
            }),
        ),
        (
            "heartbeat_board",
            Message::Heartbeat(Heartbeat {
                uptime_ms: 12_345,
                flags: status::LAUNCHED | status::CLOSED_LOOP,
                mode: 2,
                frames_received: 6_000,
                frames_rejected: 3,
            }),
        ),
        (
            "heartbeat_default",
            Message::Heartbeat(Heartbeat::default()),
        ),
        (
            "heartbeat_extremes",
            Message::Heartbeat(Heartbeat {
                uptime_ms: u32::MAX,
                flags: u8::MAX,
                mode: u8::MAX,
                frames_received: u32::MAX,
                frames_rejected: u32::MAX,
            }),
        ),
        (
            "actuator_test_fin_b_full_travel",
            Message::ActuatorTest(ActuatorTest {
                fin: 1,
                target: 1.0,
                hold_ms: 400,
            }),
        ),
        (
            "actuator_test_fin_d_half_negative",
            Message::ActuatorTest(ActuatorTest {
                fin: 3,
                target: -0.5,
                hold_ms: actuator_test::MAX_HOLD_MS,
            }),
        ),
        (
            "actuator_test_controller_check",
            Message::ActuatorTest(ActuatorTest {
                fin: actuator_test::CONTROLLER,
                target: 0.0,
                hold_ms: 1500,
            }),
        ),
        (
            "actuator_test_ack_accepted",
            Message::ActuatorTestAck(ActuatorTestAck {
                fin: 1,
                result: actuator_test::result::ACCEPTED,
            }),
        ),
        (
            "actuator_test_ack_refused_launched",
            Message::ActuatorTestAck(ActuatorTestAck {
                fin: 0,
                result: actuator_test::result::REFUSED_LAUNCHED,
            }),
        ),
    ]
}

/// Worst case (longest encoding) of each message type.
pub fn largest() -> [Message; 6] {
    [
        Message::Hello(Hello {
            protocol_version: u16::MAX,
            role: u8::MAX,
            frame_rate_hz: u16::MAX,
            ..Hello::default()
        }),
        Message::SensorFrame(SensorFrame {
            seq: u32::MAX,
            time_us: u64::MAX,
            ..SensorFrame::default()
        }),
        Message::FinCommand(FinCommand {
            seq: u32::MAX,
            ..FinCommand::default()
        }),
        Message::Heartbeat(Heartbeat {
            uptime_ms: u32::MAX,
            frames_received: u32::MAX,
            frames_rejected: u32::MAX,
            ..Heartbeat::default()
        }),
        Message::ActuatorTest(ActuatorTest {
            fin: actuator_test::CONTROLLER,
            target: 0.0,
            hold_ms: actuator_test::MAX_HOLD_MS,
        }),
        Message::ActuatorTestAck(ActuatorTestAck::default()),
    ]
}

/// Small deterministic PRNG (xorshift64*), so the fuzz tests need no extra crate.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
    pub fn fill(&mut self, buf: &mut [u8]) {
        for chunk in buf.chunks_mut(8) {
            let r = self.next_u64().to_le_bytes();
            chunk.copy_from_slice(&r[..chunk.len()]);
        }
    }
    /// A random valid actuator-test request: any fin, a target in -1..=1 (0 for the
    /// controller check), any hold up to the maximum.
    pub fn actuator_test(&mut self) -> ActuatorTest {
        let fin = self.below(5) as u8;
        let target = if fin == actuator_test::CONTROLLER {
            0.0
        } else {
            (self.below(2_000_001) as f32 / 1_000_000.0 - 1.0).clamp(-1.0, 1.0)
        };
        ActuatorTest {
            fin,
            target,
            hold_ms: self.below(u64::from(actuator_test::MAX_HOLD_MS) + 1) as u16,
        }
    }

    /// A random message with random field bits (any float bit pattern) where the message
    /// allows any, valid values where it restricts them (the actuator tests).
    pub fn message(&mut self) -> Message {
        let f = |r: &mut Rng| f32::from_bits(r.next_u64() as u32);
        match self.below(6) {
            4 => Message::ActuatorTest(self.actuator_test()),
            5 => Message::ActuatorTestAck(ActuatorTestAck {
                fin: self.below(5) as u8,
                result: self.below(u64::from(actuator_test::result::LAST) + 1) as u8,
            }),
            0 => Message::Hello(Hello {
                protocol_version: self.next_u64() as u16,
                role: self.next_u64() as u8,
                frame_rate_hz: self.next_u64() as u16,
                accel_range_mps2: f(self),
                gyro_range_radps: f(self),
                max_fin_rad: f(self),
            }),
            1 => Message::SensorFrame(SensorFrame {
                seq: self.next_u64() as u32 >> self.below(32),
                time_us: self.next_u64() >> self.below(64),
                fresh: self.next_u64() as u8,
                accel_mps2: [f(self), f(self), f(self)],
                gyro_radps: [f(self), f(self), f(self)],
                mag_ut: [f(self), f(self), f(self)],
                pressure_pa: f(self),
                temperature_c: f(self),
            }),
            2 => Message::FinCommand(FinCommand {
                seq: self.next_u64() as u32 >> self.below(32),
                fin_rad: [f(self), f(self), f(self), f(self)],
                flags: self.next_u64() as u8,
            }),
            _ => Message::Heartbeat(Heartbeat {
                uptime_ms: self.next_u64() as u32 >> self.below(32),
                flags: self.next_u64() as u8,
                mode: self.next_u64() as u8,
                frames_received: self.next_u64() as u32 >> self.below(32),
                frames_rejected: self.next_u64() as u32 >> self.below(32),
            }),
        }
    }
}
