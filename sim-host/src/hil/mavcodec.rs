//! MAVLink on the host side: HIL_SENSOR out (with HIL_STATE_QUATERNION as ground truth at a
//! lower rate, HEARTBEAT at 1 Hz), HIL_ACTUATOR_CONTROLS and HEARTBEAT in. A MAVLink command
//! carries no seq: the receiver pairs it with its frame by the echoed `time_usec`.
use super::link_io::{Decoded, Decoder, Encoder};
use super::session::Outgoing;
use crate::model::frames;
use mavlink::dialects::common::MavMessage;
use protocol::mavlink::{self as pm, MavlinkParser};
use protocol::{Heartbeat, Hello};

/// The host's MAVLink system and component ids.
pub const HOST_SYSID: u8 = 255;
pub const HOST_COMPID: u8 = 190;

pub struct MavEncoder {
    seq: u8,
}

impl MavEncoder {
    fn push(&mut self, msg: &MavMessage, out: &mut Vec<u8>) {
        pm::encode_mavlink(msg, self.seq, HOST_SYSID, HOST_COMPID, out);
        self.seq = self.seq.wrapping_add(1);
    }
}

/// The model's record as MAVLink ground truth.
pub fn truth_of(r: &crate::model::sim::Record) -> pm::TruthState {
    let c_b_to_ned = frames::dcm_b_to_ref_from_quat(&frames::quat_from_euler(
        r.euler_ned_deg[0].to_radians(),
        r.euler_ned_deg[1].to_radians(),
        r.euler_ned_deg[2].to_radians(),
    ));
    let q = frames::quat_from_dcm_b_to_ref(&c_b_to_ned);
    let f = |v: nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    pm::TruthState {
        time_us: (r.t_s * 1e6).round() as u64,
        q_b_to_ned: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        rates_radps: f(r.omega_b_radps),
        lat_deg: r.lat_deg,
        lon_deg: r.lon_deg,
        alt_m: r.alt_m,
        v_ned_mps: f(r.v_ned_mps),
        accel_mps2: f(r.loads.specific_force_b_mps2),
        ind_airspeed_mps: r.loads.airspeed_mps as f32,
        true_airspeed_mps: r.loads.airspeed_mps as f32,
    }
}

impl Encoder for MavEncoder {
    fn hello(&mut self, _hello: &Hello, _out: &mut Vec<u8>) {}
    fn heartbeat(&mut self, _uptime_ms: u32, out: &mut Vec<u8>) {
        self.push(&MavMessage::HEARTBEAT(pm::host_heartbeat()), out);
    }
    fn encode(&mut self, item: &Outgoing, out: &mut Vec<u8>) {
        match item {
            Outgoing::Frame(f) | Outgoing::Corrupt(f) => self.push(
                &MavMessage::HIL_SENSOR(pm::sensor_frame_to_hil_sensor(f)),
                out,
            ),
            Outgoing::Truth(t) => self.push(
                &MavMessage::HIL_STATE_QUATERNION(pm::truth_to_hil_state_quaternion(t)),
                out,
            ),
            Outgoing::ActuatorTest(t) => self.push(
                &MavMessage::COMMAND_LONG(pm::actuator_test_to_command_long(t)),
                out,
            ),
        }
    }
}

pub struct MavDecoder {
    parser: MavlinkParser,
    max_fin_rad: f32,
}

impl Decoder for MavDecoder {
    fn decode(&mut self, bytes: &[u8], on: &mut dyn FnMut(Decoded)) {
        let max = self.max_fin_rad;
        self.parser.push_slice(bytes, |r| match r {
            Ok((_, MavMessage::HIL_ACTUATOR_CONTROLS(h))) => {
                on(Decoded::CommandEcho {
                    cmd: pm::hil_actuator_controls_to_fin_command(&h, max, 0),
                    time_usec: h.time_usec,
                });
            }
            Ok((_, MavMessage::HEARTBEAT(h))) => {
                let (flags, mode) = pm::board_heartbeat_status(&h).unwrap_or((0, 0));
                on(Decoded::Heartbeat(Heartbeat {
                    mode,
                    flags,
                    ..Default::default()
                }));
            }
            Ok((_, MavMessage::COMMAND_ACK(a))) => match pm::command_ack_to_actuator_test_ack(&a) {
                Err(pm::ActuatorTestError::OtherCommand(_)) => on(Decoded::Other),
                r => on(Decoded::TestAck(r)),
            },
            Ok(_) => on(Decoded::Other),
            Err(_) => {}
        });
    }
    fn errors(&self) -> (u64, u64) {
        let s = self.parser.stats();
        (
            s.crc_errors,
            s.parse_errors + s.unknown_ids + s.unsupported_flags,
        )
    }
}

pub fn split(max_fin_rad: f32) -> (Box<dyn Encoder>, Box<dyn Decoder>) {
    (
        Box::new(MavEncoder { seq: 0 }),
        Box::new(MavDecoder {
            parser: MavlinkParser::new(),
            max_fin_rad,
        }),
    )
}
