//! MAVLink HIL mapping (feature `mavlink`, std): our messages to and from the `common`
//! dialect's HIL_SENSOR, HIL_ACTUATOR_CONTROLS, HEARTBEAT and HIL_STATE_QUATERNION, a MAVLink 2
//! frame encoder and a resynchronising MAVLink 2 stream parser with error counters.
//!
//! Axes need no conversion: our body frame (x nose, y right fin, z belly) is MAVLink's
//! forward-right-down, and our quaternions (Hamilton, scalar first, body to reference) are
//! MAVLink's `w, x, y, z` body-to-NED attitude.
//!
//! # Pairing sensor frames and fin commands
//!
//! MAVLink has no sequence number for HIL: as PX4 does, the board's HIL_ACTUATOR_CONTROLS
//! *echoes* the `time_usec` of the HIL_SENSOR it answers. The host remembers the `seq` it sent
//! with each `time_us` and recovers `FinCommand::seq` from the echoed time; that is why
//! [`hil_actuator_controls_to_fin_command`] takes the `seq` from the caller.
//!
//! # Identities
//!
//! The board is a rocket ([`MavType::MAV_TYPE_ROCKET`], [`MavAutopilot::MAV_AUTOPILOT_GENERIC`],
//! system [`BOARD_SYSTEM_ID`], component `MAV_COMP_ID_AUTOPILOT1`). The host (sim-host) is not
//! a vehicle: it announces itself as a ground station ([`MavType::MAV_TYPE_GCS`],
//! [`MavAutopilot::MAV_AUTOPILOT_INVALID`], system [`HOST_SYSTEM_ID`] 255, component
//! `MAV_COMP_ID_MISSIONPLANNER` 190), the conventional identity of a GCS, so ground tools do
//! not list the simulator as a second vehicle.
use std::vec::Vec;

pub use ::mavlink::dialects::common::{
    HilActuatorControlsFlags, HilSensorUpdatedFlags, MavAutopilot, MavCmd, MavMessage, MavModeFlag,
    MavResult, MavState, MavType, COMMAND_ACK_DATA, COMMAND_LONG_DATA, HEARTBEAT_DATA,
    HIL_ACTUATOR_CONTROLS_DATA, HIL_SENSOR_DATA, HIL_STATE_QUATERNION_DATA,
};
pub use ::mavlink::MavHeader;
use ::mavlink::{MAVLinkV2MessageRaw, MavlinkVersion, Message as _};

use crate::message::{
    actuator_test, fresh, status, ActuatorTest, ActuatorTestAck, FinCommand, Heartbeat,
    InvalidValue, SensorFrame,
};

/// The board's MAVLink system id.
pub const BOARD_SYSTEM_ID: u8 = 1;
/// The board's component id (`MAV_COMP_ID_AUTOPILOT1`).
pub const BOARD_COMPONENT_ID: u8 = 1;
/// The host's system id (the conventional GCS id).
pub const HOST_SYSTEM_ID: u8 = 255;
/// The host's component id (`MAV_COMP_ID_MISSIONPLANNER`).
pub const HOST_COMPONENT_ID: u8 = 190;

/// Standard gravity, for the milli-g of HIL_STATE_QUATERNION.
pub const G0_MPS2: f64 = 9.80665;

/// HIL_SENSOR bits set for a fresh accelerometer sample.
pub const ACCEL_FIELDS: HilSensorUpdatedFlags = HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_XACC
    .union(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_YACC)
    .union(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_ZACC);
/// HIL_SENSOR bits set for a fresh gyro sample.
pub const GYRO_FIELDS: HilSensorUpdatedFlags = HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_XGYRO
    .union(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_YGYRO)
    .union(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_ZGYRO);
/// HIL_SENSOR bits set for a fresh magnetometer sample.
pub const MAG_FIELDS: HilSensorUpdatedFlags = HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_XMAG
    .union(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_YMAG)
    .union(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_ZMAG);
/// HIL_SENSOR bits set for a fresh barometer sample (pressure, its altitude, its temperature).
pub const BARO_FIELDS: HilSensorUpdatedFlags =
    HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_ABS_PRESSURE
        .union(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_PRESSURE_ALT)
        .union(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_TEMPERATURE);

/// Where our `status` byte travels in HIL_ACTUATOR_CONTROLS `flags` (bits 8..=15; MAVLink
/// defines only bit 0, LOCKSTEP, and receivers ignore the others).
pub const STATUS_SHIFT_IN_FLAGS: u32 = 8;

/// The HIL_ACTUATOR_CONTROLS channel of the recovery (deploy) output: `controls[4]` is 1.0
/// while DEPLOY is raised, else 0 (so that MAVLink 2's trimming still drops it).
pub const DEPLOY_CONTROL_INDEX: usize = 4;

/// ISA (troposphere) pressure altitude, m, of a static pressure in Pa.
pub fn pressure_altitude_m(pressure_pa: f32) -> f32 {
    44_330.77 * (1.0 - (pressure_pa / 101_325.0).powf(0.190_263))
}

/// SensorFrame to HIL_SENSOR: accel m/s^2, gyro rad/s (body FRD, unchanged), mag gauss
/// (= uT / 100), `abs_pressure` hPa (= Pa / 100), `pressure_alt` ISA altitude m,
/// `diff_pressure` 0 (no pitot), temperature deg C, `time_usec` = `time_us`, `id` 0.
/// `fields_updated` per `fresh`: ACCEL, GYRO and MAG set their three axes, BARO sets
/// ABS_PRESSURE, PRESSURE_ALT and TEMPERATURE; other bits stay clear.
pub fn sensor_frame_to_hil_sensor(f: &SensorFrame) -> HIL_SENSOR_DATA {
    let mut fields = HilSensorUpdatedFlags::empty();
    for (bit, set) in [
        (fresh::ACCEL, ACCEL_FIELDS),
        (fresh::GYRO, GYRO_FIELDS),
        (fresh::MAG, MAG_FIELDS),
        (fresh::BARO, BARO_FIELDS),
    ] {
        if f.fresh & bit != 0 {
            fields |= set;
        }
    }
    HIL_SENSOR_DATA {
        time_usec: f.time_us,
        xacc: f.accel_mps2[0],
        yacc: f.accel_mps2[1],
        zacc: f.accel_mps2[2],
        xgyro: f.gyro_radps[0],
        ygyro: f.gyro_radps[1],
        zgyro: f.gyro_radps[2],
        xmag: f.mag_ut[0] / 100.0,
        ymag: f.mag_ut[1] / 100.0,
        zmag: f.mag_ut[2] / 100.0,
        abs_pressure: f.pressure_pa / 100.0,
        diff_pressure: 0.0,
        pressure_alt: pressure_altitude_m(f.pressure_pa),
        temperature: f.temperature_c,
        fields_updated: fields,
        id: 0,
    }
}

/// HIL_SENSOR to SensorFrame (the inverse units); `seq` is the caller's. A `fresh` bit is set
/// when any of its HIL_SENSOR bits is (BARO: ABS_PRESSURE). `pressure_alt`, `diff_pressure`,
/// `id` and the RESET bit are dropped.
pub fn hil_sensor_to_sensor_frame(h: &HIL_SENSOR_DATA, seq: u32) -> SensorFrame {
    let mut bits = 0;
    for (bit, set) in [
        (fresh::ACCEL, ACCEL_FIELDS),
        (fresh::GYRO, GYRO_FIELDS),
        (fresh::MAG, MAG_FIELDS),
        (
            fresh::BARO,
            HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_ABS_PRESSURE,
        ),
    ] {
        if h.fields_updated.intersects(set) {
            bits |= bit;
        }
    }
    SensorFrame {
        seq,
        time_us: h.time_usec,
        fresh: bits,
        accel_mps2: [h.xacc, h.yacc, h.zacc],
        gyro_radps: [h.xgyro, h.ygyro, h.zgyro],
        mag_ut: [h.xmag * 100.0, h.ymag * 100.0, h.zmag * 100.0],
        pressure_pa: h.abs_pressure * 100.0,
        temperature_c: h.temperature,
    }
}

fn usable_limit(max_fin_rad: f32) -> Option<f32> {
    (max_fin_rad.is_finite() && max_fin_rad > 0.0).then_some(max_fin_rad)
}

/// `fin / max` clamped to [-1, 1]; NaN (or an unusable limit) gives 0, the neutral fin.
fn to_control(fin_rad: f32, max_fin_rad: f32) -> f32 {
    match usable_limit(max_fin_rad) {
        Some(max) if !fin_rad.is_nan() => (fin_rad / max).clamp(-1.0, 1.0),
        _ => 0.0,
    }
}

/// The MAVLink mode bits our status implies: HIL_ENABLED always, SAFETY_ARMED once launched,
/// STABILIZE_ENABLED while closed-loop.
pub fn mode_flags(status_bits: u8) -> MavModeFlag {
    let mut mode = MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED;
    if status_bits & status::LAUNCHED != 0 {
        mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    if status_bits & status::CLOSED_LOOP != 0 {
        mode |= MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    }
    mode
}

/// FinCommand to HIL_ACTUATOR_CONTROLS.
///
/// - `controls[0..4]` = fins A, B, C, D as `fin_rad / max_fin_rad`, clamped to [-1, 1] (NaN,
///   or a `max_fin_rad` that is not finite and positive, gives 0); `controls[4]` (the
///   recovery channel, [`DEPLOY_CONTROL_INDEX`]) = 1.0 while DEPLOY is set, else 0;
///   `controls[5..16]` = 0.
/// - `time_usec` = `time_usec_echo`, the `time_usec` of the HIL_SENSOR this answers.
/// - `mode` = 0. MAVLink 2 trims a payload's trailing zero bytes, and `mode` is the last
///   field: left 0, the 48 zero bytes of `controls[4..16]` go too (93 -> 45 bytes a frame,
///   board to host at 500 Hz on 921600 baud: 50.6 % -> 24 % of the link). The board's status
///   travels losslessly in `flags` instead ([`mode_flags`] gives its MAV_MODE view).
/// - `flags` = `HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP` (every sensor frame is answered by one
///   command) | `FinCommand::flags << 8` ([`STATUS_SHIFT_IN_FLAGS`], our extension: lossless).
pub fn fin_command_to_hil_actuator_controls(
    cmd: &FinCommand,
    time_usec_echo: u64,
    max_fin_rad: f32,
) -> HIL_ACTUATOR_CONTROLS_DATA {
    let mut controls = [0.0f32; 16];
    for (c, &fin) in controls.iter_mut().zip(&cmd.fin_rad) {
        *c = to_control(fin, max_fin_rad);
    }
    if cmd.flags & status::DEPLOY != 0 {
        controls[DEPLOY_CONTROL_INDEX] = 1.0;
    }
    HIL_ACTUATOR_CONTROLS_DATA {
        time_usec: time_usec_echo,
        flags: HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
            | HilActuatorControlsFlags::from_bits_retain(
                u64::from(cmd.flags) << STATUS_SHIFT_IN_FLAGS,
            ),
        controls,
        mode: MavModeFlag::empty(),
    }
}

/// HIL_ACTUATOR_CONTROLS to FinCommand: `fin_rad[i] = controls[i].clamp(-1, 1) * max_fin_rad`
/// (NaN gives 0), `flags` from bits 8..=15 of `flags`, plus DEPLOY when the recovery channel
/// `controls[4]` is above 0.5 (a board that drives only the channel). `seq` is recovered by the caller from
/// `time_usec` (the echo of the HIL_SENSOR answered; see the module docs).
pub fn hil_actuator_controls_to_fin_command(
    h: &HIL_ACTUATOR_CONTROLS_DATA,
    max_fin_rad: f32,
    seq: u32,
) -> FinCommand {
    let max = usable_limit(max_fin_rad).unwrap_or(0.0);
    let mut fin_rad = [0.0f32; 4];
    for (fin, &c) in fin_rad.iter_mut().zip(&h.controls) {
        *fin = if c.is_nan() {
            0.0
        } else {
            c.clamp(-1.0, 1.0) * max
        };
    }
    let mut flags = (h.flags.bits() >> STATUS_SHIFT_IN_FLAGS) as u8;
    if h.controls[DEPLOY_CONTROL_INDEX] > 0.5 {
        flags |= status::DEPLOY;
    }
    FinCommand {
        seq,
        fin_rad,
        flags,
    }
}

/// The board's HEARTBEAT: MAV_TYPE_ROCKET, MAV_AUTOPILOT_GENERIC; `base_mode` = [`mode_flags`]
/// | CUSTOM_MODE_ENABLED; `custom_mode` = `mode | flags << 8` (our controller mode and status
/// byte); `system_status` CRITICAL in failsafe, else ACTIVE once launched, else STANDBY.
pub fn board_heartbeat(hb: &Heartbeat) -> HEARTBEAT_DATA {
    let system_status = if hb.flags & status::FAILSAFE != 0 {
        MavState::MAV_STATE_CRITICAL
    } else if hb.flags & status::LAUNCHED != 0 {
        MavState::MAV_STATE_ACTIVE
    } else {
        MavState::MAV_STATE_STANDBY
    };
    HEARTBEAT_DATA {
        custom_mode: u32::from(hb.mode) | u32::from(hb.flags) << 8,
        mavtype: MavType::MAV_TYPE_ROCKET,
        autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
        base_mode: mode_flags(hb.flags) | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        system_status,
        mavlink_version: 3,
    }
}

/// `(flags, mode)` from a board HEARTBEAT made by [`board_heartbeat`] (None without
/// CUSTOM_MODE_ENABLED). Uptime and frame counters have no HEARTBEAT field.
pub fn board_heartbeat_status(h: &HEARTBEAT_DATA) -> Option<(u8, u8)> {
    h.base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        .then_some(((h.custom_mode >> 8) as u8, h.custom_mode as u8))
}

/// The host's HEARTBEAT: MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, no mode bits, ACTIVE.
pub fn host_heartbeat() -> HEARTBEAT_DATA {
    HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    }
}

/// The simulation's truth, for HIL_STATE_QUATERNION (ground truth for a MAVLink consumer).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TruthState {
    /// Simulation time, us since the run started.
    pub time_us: u64,
    /// Attitude, Hamilton scalar first, body (FRD) to NED.
    pub q_b_to_ned: [f32; 4],
    /// Body rates p, q, r, rad/s.
    pub rates_radps: [f32; 3],
    /// Geodetic latitude and longitude, deg.
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_m: f64,
    /// Velocity over ground, north, east, down, m/s.
    pub v_ned_mps: [f32; 3],
    /// Specific force in body axes (what an accelerometer reads), m/s^2.
    pub accel_mps2: [f32; 3],
    /// Indicated and true airspeed, m/s.
    pub ind_airspeed_mps: f32,
    pub true_airspeed_mps: f32,
}

fn round_i16(x: f64) -> i16 {
    x.round() as i16 // saturates; NaN gives 0
}

fn round_u16(x: f64) -> u16 {
    x.round() as u16
}

fn round_i32(x: f64) -> i32 {
    x.round() as i32
}

/// TruthState to HIL_STATE_QUATERNION: lat/lon degE7, alt mm, vx/vy/vz cm/s (NED), airspeeds
/// cm/s, xacc/yacc/zacc milli-g (1 g = 9.80665 m/s^2), body rates rad/s. Integers round to
/// nearest and saturate at their type's range (327.67 m/s for the i16 speeds); NaN gives 0.
pub fn truth_to_hil_state_quaternion(t: &TruthState) -> HIL_STATE_QUATERNION_DATA {
    let cm = |v: f32| round_i16(f64::from(v) * 100.0);
    let mg = |a: f32| round_i16(f64::from(a) / G0_MPS2 * 1000.0);
    HIL_STATE_QUATERNION_DATA {
        time_usec: t.time_us,
        attitude_quaternion: t.q_b_to_ned,
        rollspeed: t.rates_radps[0],
        pitchspeed: t.rates_radps[1],
        yawspeed: t.rates_radps[2],
        lat: round_i32(t.lat_deg * 1e7),
        lon: round_i32(t.lon_deg * 1e7),
        alt: round_i32(t.alt_m * 1000.0),
        vx: cm(t.v_ned_mps[0]),
        vy: cm(t.v_ned_mps[1]),
        vz: cm(t.v_ned_mps[2]),
        ind_airspeed: round_u16(f64::from(t.ind_airspeed_mps) * 100.0),
        true_airspeed: round_u16(f64::from(t.true_airspeed_mps) * 100.0),
        xacc: mg(t.accel_mps2[0]),
        yacc: mg(t.accel_mps2[1]),
        zacc: mg(t.accel_mps2[2]),
    }
}

/// HIL_STATE_QUATERNION back to a TruthState (to the message's resolution).
pub fn hil_state_quaternion_to_truth(h: &HIL_STATE_QUATERNION_DATA) -> TruthState {
    let mps = |v: i16| (f64::from(v) / 100.0) as f32;
    let acc = |a: i16| (f64::from(a) / 1000.0 * G0_MPS2) as f32;
    TruthState {
        time_us: h.time_usec,
        q_b_to_ned: h.attitude_quaternion,
        rates_radps: [h.rollspeed, h.pitchspeed, h.yawspeed],
        lat_deg: f64::from(h.lat) / 1e7,
        lon_deg: f64::from(h.lon) / 1e7,
        alt_m: f64::from(h.alt) / 1000.0,
        v_ned_mps: [mps(h.vx), mps(h.vy), mps(h.vz)],
        accel_mps2: [acc(h.xacc), acc(h.yacc), acc(h.zacc)],
        ind_airspeed_mps: (f64::from(h.ind_airspeed) / 100.0) as f32,
        true_airspeed_mps: (f64::from(h.true_airspeed) / 100.0) as f32,
    }
}

/// COMMAND_LONG `param5` (ACTUATOR_OUTPUT_FUNCTION) of fin A's actuator test:
/// ACTUATOR_OUTPUT_FUNCTION_SERVO1; fins B, C, D are SERVO2..SERVO4 (34..36).
pub const SERVO1_OUTPUT_FUNCTION: u8 = 33;
/// COMMAND_LONG `param5` of the controller check (our extension):
/// ACTUATOR_OUTPUT_FUNCTION_NONE, "no single output": the controller drives all four fins.
pub const CONTROLLER_OUTPUT_FUNCTION: u8 = 0;

/// Why a COMMAND_LONG or COMMAND_ACK is not an actuator test (request or answer) we take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActuatorTestError {
    /// Another command than MAV_CMD_ACTUATOR_TEST (its id).
    OtherCommand(u32),
    /// `param5` is neither SERVO1..SERVO4 (33..=36) nor NONE (0, the controller check).
    OutputFunction(f32),
    /// `param2` (the timeout, s) is NaN, negative or longer than the maximum hold.
    Timeout(f32),
    /// A COMMAND_ACK result this mapping does not use (e.g. FAILED, IN_PROGRESS).
    Result(MavResult),
    /// The fields map to values the postcard message may not carry either.
    Invalid(InvalidValue),
}

impl core::fmt::Display for ActuatorTestError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ActuatorTestError::OtherCommand(c) => {
                write!(f, "command {c} is not MAV_CMD_ACTUATOR_TEST (310)")
            }
            ActuatorTestError::OutputFunction(p) => write!(
                f,
                "actuator test param5 {p}: the fins are outputs SERVO1..SERVO4 (33..36), the controller check 0"
            ),
            ActuatorTestError::Timeout(t) => write!(
                f,
                "actuator test timeout {t} s: must be 0..={} s",
                f32::from(actuator_test::MAX_HOLD_MS) / 1000.0
            ),
            ActuatorTestError::Result(r) => write!(f, "actuator test answered {r:?}"),
            ActuatorTestError::Invalid(v) => write!(f, "{v}"),
        }
    }
}

impl std::error::Error for ActuatorTestError {}

/// ActuatorTest to COMMAND_LONG MAV_CMD_ACTUATOR_TEST (310) for the board: `param1` = the
/// target (-1..1), `param2` = the hold (timeout) in s, `param5` = the output function (fin A-D
/// = SERVO1..SERVO4 = 33..36, the controller check 0); the other params 0, confirmation 0.
pub fn actuator_test_to_command_long(t: &ActuatorTest) -> COMMAND_LONG_DATA {
    let function = if t.fin >= actuator_test::CONTROLLER {
        CONTROLLER_OUTPUT_FUNCTION
    } else {
        SERVO1_OUTPUT_FUNCTION + t.fin
    };
    COMMAND_LONG_DATA {
        param1: t.target,
        param2: f32::from(t.hold_ms) / 1000.0,
        param3: 0.0,
        param4: 0.0,
        param5: f32::from(function),
        param6: 0.0,
        param7: 0.0,
        command: MavCmd::MAV_CMD_ACTUATOR_TEST,
        target_system: BOARD_SYSTEM_ID,
        target_component: BOARD_COMPONENT_ID,
        confirmation: 0,
    }
}

/// COMMAND_LONG MAV_CMD_ACTUATOR_TEST to an ActuatorTest: the inverse of
/// [`actuator_test_to_command_long`] (the timeout rounded to the ms). Refuses another
/// command, an output function other than SERVO1..SERVO4 or NONE, a timeout that is NaN,
/// negative or above 10 s, and a target out of -1..=1 (NaN included), without panicking.
pub fn command_long_to_actuator_test(
    c: &COMMAND_LONG_DATA,
) -> Result<ActuatorTest, ActuatorTestError> {
    if c.command != MavCmd::MAV_CMD_ACTUATOR_TEST {
        return Err(ActuatorTestError::OtherCommand(c.command as u32));
    }
    let p5 = c.param5;
    let servo1 = f32::from(SERVO1_OUTPUT_FUNCTION);
    let fin = if p5 == f32::from(CONTROLLER_OUTPUT_FUNCTION) {
        actuator_test::CONTROLLER
    } else if (servo1..servo1 + f32::from(actuator_test::FIN_COUNT)).contains(&p5)
        && p5.fract() == 0.0
    {
        (p5 - servo1) as u8
    } else {
        return Err(ActuatorTestError::OutputFunction(p5));
    };
    let max_s = f32::from(actuator_test::MAX_HOLD_MS) / 1000.0;
    let t = c.param2;
    if !(0.0..=max_s).contains(&t) {
        return Err(ActuatorTestError::Timeout(t));
    }
    let test = ActuatorTest {
        fin,
        target: c.param1,
        hold_ms: (t * 1000.0).round() as u16,
    };
    test.check().map_err(ActuatorTestError::Invalid)?;
    Ok(test)
}

/// The COMMAND_ACK result of an ActuatorTestAck code: ACCEPTED; DENIED (launched: for the
/// rest of the flight); TEMPORARILY_REJECTED (failsafe: until frames resume); UNSUPPORTED
/// (controller check on a board not in rate damping); FAILED (a value out of range, as the
/// emulator answers a COMMAND_LONG that does not decode).
fn mav_result(code: u8) -> MavResult {
    use actuator_test::result::*;
    match code {
        ACCEPTED => MavResult::MAV_RESULT_ACCEPTED,
        REFUSED_LAUNCHED => MavResult::MAV_RESULT_DENIED,
        REFUSED_FAILSAFE => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        REFUSED_NOT_DAMPING => MavResult::MAV_RESULT_UNSUPPORTED,
        _ => MavResult::MAV_RESULT_FAILED,
    }
}

/// ActuatorTestAck to the board's COMMAND_ACK: `command` 310, `result` per the code (see
/// `mav_result`: ACCEPTED, DENIED, TEMPORARILY_REJECTED, UNSUPPORTED, FAILED),
/// `result_param2` = the request's fin (0..=4), `progress` 0, addressed to the host
/// (255/190).
pub fn actuator_test_ack_to_command_ack(a: &ActuatorTestAck) -> COMMAND_ACK_DATA {
    COMMAND_ACK_DATA {
        command: MavCmd::MAV_CMD_ACTUATOR_TEST,
        result: mav_result(a.result),
        progress: 0,
        result_param2: i32::from(a.fin),
        target_system: HOST_SYSTEM_ID,
        target_component: HOST_COMPONENT_ID,
    }
}

/// COMMAND_ACK of MAV_CMD_ACTUATOR_TEST to an ActuatorTestAck (the inverse of
/// [`actuator_test_ack_to_command_ack`]); another command, another result or a fin out of
/// range is an error.
pub fn command_ack_to_actuator_test_ack(
    c: &COMMAND_ACK_DATA,
) -> Result<ActuatorTestAck, ActuatorTestError> {
    use actuator_test::result::*;
    if c.command != MavCmd::MAV_CMD_ACTUATOR_TEST {
        return Err(ActuatorTestError::OtherCommand(c.command as u32));
    }
    let result = match c.result {
        MavResult::MAV_RESULT_ACCEPTED => ACCEPTED,
        MavResult::MAV_RESULT_DENIED => REFUSED_LAUNCHED,
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED => REFUSED_FAILSAFE,
        MavResult::MAV_RESULT_UNSUPPORTED => REFUSED_NOT_DAMPING,
        MavResult::MAV_RESULT_FAILED => REFUSED_INVALID,
        other => return Err(ActuatorTestError::Result(other)),
    };
    let fin = u8::try_from(c.result_param2)
        .map_err(|_| ActuatorTestError::Invalid(InvalidValue::Fin(u8::MAX)))?;
    let ack = ActuatorTestAck { fin, result };
    ack.check().map_err(ActuatorTestError::Invalid)?;
    Ok(ack)
}

/// Appends `msg` as one unsigned MAVLink 2 frame to `out`; returns the bytes appended.
/// (Payload trailing zeros are trimmed as MAVLink 2 requires; 8-bit system id.)
pub fn encode_mavlink(
    msg: &MavMessage,
    seq: u8,
    sysid: u8,
    compid: u8,
    out: &mut Vec<u8>,
) -> usize {
    let mut raw = MAVLinkV2MessageRaw::new();
    let header = MavHeader {
        system_id: u32::from(sysid),
        component_id: compid,
        sequence: seq,
    };
    raw.serialize_message(header, msg);
    let bytes = raw.raw_bytes();
    out.extend_from_slice(bytes);
    bytes.len()
}

/// MAVLink 2 start-of-frame marker.
pub const MAVLINK_V2_STX: u8 = 0xFD;
const HEADER_LEN: usize = 10; // STX + 9 header bytes
const CHECKSUM_LEN: usize = 2;
const SIGNATURE_LEN: usize = 13;
const IFLAG_SIGNED: u8 = 0x01;
/// Largest MAVLink 2 frame: header, 255 payload bytes, checksum, signature.
pub const MAVLINK_V2_MAX_FRAME_LEN: usize = HEADER_LEN + 255 + CHECKSUM_LEN + SIGNATURE_LEN;

/// Why a MAVLink frame candidate was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MavlinkError {
    /// Checksum mismatch (noise, or a 0xFD inside garbage that was not a frame start).
    Crc { msgid: u32 },
    /// A message id the `common` dialect does not know (its CRC cannot be checked).
    UnknownMessage { msgid: u32 },
    /// Valid checksum, but the payload does not parse (e.g. an out-of-range enum).
    Parse { msgid: u32 },
    /// Incompatibility flags other than SIGNED (e.g. the non-standard 32-bit system id).
    UnsupportedFlags { flags: u8 },
}

impl core::fmt::Display for MavlinkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MavlinkError::Crc { msgid } => write!(f, "MAVLink checksum mismatch (msgid {msgid})"),
            MavlinkError::UnknownMessage { msgid } => {
                write!(f, "unknown MAVLink message id {msgid}")
            }
            MavlinkError::Parse { msgid } => {
                write!(f, "MAVLink payload of msgid {msgid} does not parse")
            }
            MavlinkError::UnsupportedFlags { flags } => {
                write!(
                    f,
                    "unsupported MAVLink 2 incompatibility flags 0x{flags:02x}"
                )
            }
        }
    }
}

impl std::error::Error for MavlinkError {}

/// Counters of a [`MavlinkParser`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MavlinkStats {
    pub frames_ok: u64,
    /// Candidates (a 0xFD and a complete frame's worth of bytes) with a bad checksum.
    pub crc_errors: u64,
    pub unknown_ids: u64,
    pub parse_errors: u64,
    pub unsupported_flags: u64,
    /// Frames accepted with the SIGNED flag; the signature is not checked (no key).
    pub signed_unverified: u64,
    /// Every byte pushed.
    pub bytes: u64,
    /// Bytes skipped while looking for a frame (garbage, rejected candidates' first bytes,
    /// MAVLink 1 frames).
    pub bytes_discarded: u64,
}

/// Streaming MAVLink 2 parser over pushed bytes. It looks for 0xFD, waits for the whole frame
/// the length byte announces, checks the CRC (with the message's CRC_EXTRA), and on any
/// rejection retries from the byte after that 0xFD, so a corrupted length byte or a 0xFD in
/// garbage never costs the frames behind it. MAVLink 1 frames are skipped as garbage.
#[derive(Debug)]
pub struct MavlinkParser {
    buf: Vec<u8>,
    start: usize,
    stats: MavlinkStats,
}

impl Default for MavlinkParser {
    fn default() -> Self {
        Self::new()
    }
}

impl MavlinkParser {
    pub fn new() -> Self {
        MavlinkParser {
            buf: Vec::with_capacity(4 * MAVLINK_V2_MAX_FRAME_LEN),
            start: 0,
            stats: MavlinkStats::default(),
        }
    }

    pub fn stats(&self) -> &MavlinkStats {
        &self.stats
    }

    /// Feeds bytes; calls `on_msg` with every frame accepted and every candidate rejected, in
    /// stream order. A frame split across calls is completed by the later call.
    pub fn push_slice(
        &mut self,
        bytes: &[u8],
        mut on_msg: impl FnMut(Result<(MavHeader, MavMessage), MavlinkError>),
    ) {
        self.stats.bytes += bytes.len() as u64;
        self.buf.extend_from_slice(bytes);
        loop {
            let pending = &self.buf[self.start..];
            let Some(skip) = pending.iter().position(|&b| b == MAVLINK_V2_STX) else {
                self.stats.bytes_discarded += pending.len() as u64;
                self.start = self.buf.len();
                break;
            };
            self.stats.bytes_discarded += skip as u64;
            self.start += skip;
            match self.try_frame() {
                Step::NeedMore => break,
                Step::Reject(e) => {
                    self.stats.bytes_discarded += 1;
                    self.start += 1;
                    on_msg(Err(e));
                }
                Step::Frame(len, result) => {
                    self.start += len;
                    on_msg(result);
                }
            }
        }
        // Keep only the unfinished candidate (at most one frame's worth of bytes).
        self.buf.drain(..self.start);
        self.start = 0;
    }

    /// Examines the candidate at `self.start` (which is 0xFD).
    fn try_frame(&mut self) -> Step {
        let c = &self.buf[self.start..];
        if c.len() < HEADER_LEN {
            return Step::NeedMore;
        }
        let flags = c[2];
        if flags & !IFLAG_SIGNED != 0 {
            self.stats.unsupported_flags += 1;
            return Step::Reject(MavlinkError::UnsupportedFlags { flags });
        }
        let payload_len = usize::from(c[1]);
        let signed = flags & IFLAG_SIGNED != 0;
        let len = HEADER_LEN + payload_len + CHECKSUM_LEN + if signed { SIGNATURE_LEN } else { 0 };
        if c.len() < len {
            return Step::NeedMore;
        }
        let msgid = u32::from_le_bytes([c[7], c[8], c[9], 0]);
        if MavMessage::default_message_from_id(msgid).is_none() {
            self.stats.unknown_ids += 1;
            return Step::Reject(MavlinkError::UnknownMessage { msgid });
        }
        let crc_at = HEADER_LEN + payload_len;
        let sent = u16::from_le_bytes([c[crc_at], c[crc_at + 1]]);
        if ::mavlink::calculate_crc(&c[1..crc_at], MavMessage::extra_crc(msgid)) != sent {
            self.stats.crc_errors += 1;
            return Step::Reject(MavlinkError::Crc { msgid });
        }
        let header = MavHeader {
            sequence: c[4],
            system_id: u32::from(c[5]),
            component_id: c[6],
        };
        match MavMessage::parse(MavlinkVersion::V2, msgid, &c[HEADER_LEN..crc_at]) {
            Ok(msg) => {
                self.stats.frames_ok += 1;
                if signed {
                    self.stats.signed_unverified += 1;
                }
                Step::Frame(len, Ok((header, msg)))
            }
            Err(_) => {
                // The checksum says this was a real frame: skip all of it.
                self.stats.parse_errors += 1;
                Step::Frame(len, Err(MavlinkError::Parse { msgid }))
            }
        }
    }
}

// A transient return value, moved once: boxing the message would cost an allocation.
#[allow(clippy::large_enum_variant)]
enum Step {
    NeedMore,
    Reject(MavlinkError),
    Frame(usize, Result<(MavHeader, MavMessage), MavlinkError>),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_bits_are_mavlinks() {
        assert_eq!(ACCEL_FIELDS.bits(), 0b111);
        assert_eq!(GYRO_FIELDS.bits(), 0b111_000);
        assert_eq!(MAG_FIELDS.bits(), 0b111_000_000);
        assert_eq!(BARO_FIELDS.bits(), (1 << 9) | (1 << 11) | (1 << 12));
    }

    #[test]
    fn pressure_altitude_is_isa() {
        assert!(pressure_altitude_m(101_325.0).abs() < 1e-3);
        // ISA: 89 874.6 Pa at 1000 m.
        assert!((pressure_altitude_m(89_874.6) - 1000.0).abs() < 0.5);
    }
}
