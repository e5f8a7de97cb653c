//! MAVLink mapping: units, round trips, golden frames (`vectors/mavlink.txt`) and the
//! resynchronising MAVLink 2 parser.
#![cfg(feature = "mavlink")]
mod common;

use std::fmt::Write as _;

use common::{golden, Rng};
use protocol::mavlink::*;
use protocol::message::{
    actuator_test, fresh, status, ActuatorTest, ActuatorTestAck, FinCommand, Heartbeat,
    InvalidValue, Message, SensorFrame,
};
use protocol::vectors::{parse_hex, records, write_hex};

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/vectors/mavlink.txt");
const FILE: &str = include_str!("../vectors/mavlink.txt");

fn golden_msg(name: &str) -> Message {
    golden().into_iter().find(|(n, _)| *n == name).unwrap().1
}

fn on_pad() -> SensorFrame {
    match golden_msg("sensor_frame_on_pad") {
        Message::SensorFrame(f) => f,
        _ => unreachable!(),
    }
}

const MAX_FIN_RAD: f32 = 0.261_799_4; // 15 deg

fn truth() -> TruthState {
    let h = std::f32::consts::FRAC_1_SQRT_2;
    TruthState {
        time_us: 1_500_000,
        q_b_to_ned: [h, 0.0, h, 0.0], // nose up: pitch +90 deg
        rates_radps: [0.1, -0.02, 0.03],
        lat_deg: 50.075_5,
        lon_deg: 14.437_8,
        alt_m: 312.5,
        v_ned_mps: [0.5, -0.25, -20.0],
        accel_mps2: [29.42, 0.1, -0.2],
        ind_airspeed_mps: 19.5,
        true_airspeed_mps: 20.0,
    }
}

/// The golden MAVLink frames: (name, seq, sysid, compid, message).
fn mavlink_golden() -> Vec<(&'static str, u8, u8, u8, MavMessage)> {
    let Message::FinCommand(cmd) = golden_msg("fin_command_typical") else {
        unreachable!()
    };
    let Message::Heartbeat(hb) = golden_msg("heartbeat_board") else {
        unreachable!()
    };
    let Message::ActuatorTest(test) = golden_msg("actuator_test_fin_b_full_travel") else {
        unreachable!()
    };
    let Message::ActuatorTestAck(ack) = golden_msg("actuator_test_ack_accepted") else {
        unreachable!()
    };
    let Message::ActuatorTest(check) = golden_msg("actuator_test_controller_check") else {
        unreachable!()
    };
    vec![
        (
            "hil_sensor_on_pad",
            42,
            HOST_SYSTEM_ID,
            HOST_COMPONENT_ID,
            MavMessage::HIL_SENSOR(sensor_frame_to_hil_sensor(&on_pad())),
        ),
        (
            "hil_actuator_controls_typical",
            7,
            BOARD_SYSTEM_ID,
            BOARD_COMPONENT_ID,
            MavMessage::HIL_ACTUATOR_CONTROLS(fin_command_to_hil_actuator_controls(
                &cmd,
                on_pad().time_us,
                MAX_FIN_RAD,
            )),
        ),
        (
            "hil_actuator_controls_deploy",
            8,
            BOARD_SYSTEM_ID,
            BOARD_COMPONENT_ID,
            MavMessage::HIL_ACTUATOR_CONTROLS(fin_command_to_hil_actuator_controls(
                &FinCommand {
                    seq: 0,
                    fin_rad: [0.0; 4],
                    flags: status::LAUNCHED | status::DEPLOY,
                },
                6_000_000,
                MAX_FIN_RAD,
            )),
        ),
        (
            "heartbeat_board",
            0,
            BOARD_SYSTEM_ID,
            BOARD_COMPONENT_ID,
            MavMessage::HEARTBEAT(board_heartbeat(&hb)),
        ),
        (
            "heartbeat_host",
            0,
            HOST_SYSTEM_ID,
            HOST_COMPONENT_ID,
            MavMessage::HEARTBEAT(host_heartbeat()),
        ),
        (
            "hil_state_quaternion",
            3,
            HOST_SYSTEM_ID,
            HOST_COMPONENT_ID,
            MavMessage::HIL_STATE_QUATERNION(truth_to_hil_state_quaternion(&truth())),
        ),
        (
            "command_long_actuator_test_fin_b",
            9,
            HOST_SYSTEM_ID,
            HOST_COMPONENT_ID,
            MavMessage::COMMAND_LONG(actuator_test_to_command_long(&test)),
        ),
        (
            "command_long_controller_check",
            10,
            HOST_SYSTEM_ID,
            HOST_COMPONENT_ID,
            MavMessage::COMMAND_LONG(actuator_test_to_command_long(&check)),
        ),
        (
            "command_ack_actuator_test_accepted",
            11,
            BOARD_SYSTEM_ID,
            BOARD_COMPONENT_ID,
            MavMessage::COMMAND_ACK(actuator_test_ack_to_command_ack(&ack)),
        ),
    ]
}

fn encode(msg: &MavMessage, seq: u8, sys: u8, comp: u8) -> Vec<u8> {
    let mut out = Vec::new();
    let n = encode_mavlink(msg, seq, sys, comp, &mut out);
    assert_eq!(n, out.len());
    out
}

fn render() -> String {
    let mut s = String::from(
        "\
# Golden MAVLink 2 frames of the HIL mapping (protocol::mavlink), common dialect.
# GOLDEN: protocol's tests fail if the mapping or the encoder gives other bytes; regenerate
# with PROTOCOL_BLESS=1 cargo test -p protocol --test mavlink, and review the diff.
# Same record layout as frames.txt: name, desc (the MAVLink message; informative), hex (the
# whole unsigned MAVLink 2 frame: FD len incompat compat seq sysid compid msgid[3] payload crc).
",
    );
    for (name, seq, sys, comp, msg) in mavlink_golden() {
        let f = encode(&msg, seq, sys, comp);
        let mut hex = String::new();
        write_hex(&mut hex, &f).unwrap();
        writeln!(s).unwrap();
        writeln!(s, "name: {name}").unwrap();
        writeln!(s, "desc: seq {seq} sysid {sys} compid {comp} {msg:?}").unwrap();
        writeln!(s, "# {} bytes: {} payload", f.len(), f[1]).unwrap();
        writeln!(s, "hex: {hex}").unwrap();
    }
    s
}

#[test]
fn mavlink_txt_is_golden_and_parses_back() {
    let expected = render();
    if std::env::var_os("PROTOCOL_BLESS").is_some() {
        std::fs::write(PATH, &expected).unwrap();
        return;
    }
    assert!(
        FILE == expected,
        "vectors/mavlink.txt differs from the encoder; regenerate with PROTOCOL_BLESS=1 if deliberate"
    );
    let golden = mavlink_golden();
    let mut n = 0;
    for (rec, (name, seq, sys, comp, msg)) in records(FILE).zip(&golden) {
        let rec = rec.unwrap();
        assert_eq!(rec.name, *name);
        let mut buf = [0u8; MAVLINK_V2_MAX_FRAME_LEN];
        let len = parse_hex(rec.hex, &mut buf).unwrap();
        let mut p = MavlinkParser::new();
        let mut got = Vec::new();
        p.push_slice(&buf[..len], |r| got.push(r.unwrap()));
        assert_eq!(got.len(), 1, "{name}");
        let (h, m) = &got[0];
        assert_eq!(
            (h.sequence, h.system_id, h.component_id),
            (*seq, u32::from(*sys), *comp)
        );
        assert_eq!(m, msg, "{name}");
        n += 1;
    }
    assert_eq!(n, golden.len());
}

#[test]
fn encoder_matches_the_mavlink_crates_writer() {
    for (name, seq, sys, comp, msg) in mavlink_golden() {
        let mut w = Vec::new();
        let header = MavHeader {
            system_id: u32::from(sys),
            component_id: comp,
            sequence: seq,
        };
        mavlink::write_v2_msg(&mut w, header, &msg).unwrap();
        assert_eq!(encode(&msg, seq, sys, comp), w, "{name}");
    }
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1e-30)
}

#[test]
fn hil_sensor_units_and_round_trip() {
    let f = on_pad();
    let h = sensor_frame_to_hil_sensor(&f);
    assert_eq!(h.time_usec, f.time_us);
    assert_eq!([h.xacc, h.yacc, h.zacc], f.accel_mps2); // m/s^2, FRD = our body axes
    assert_eq!([h.xgyro, h.ygyro, h.zgyro], f.gyro_radps);
    assert!(close(h.xmag, -0.442) && close(h.ymag, 0.013) && close(h.zmag, 0.201)); // gauss
    assert!(close(h.abs_pressure, 980.0)); // hPa
    assert_eq!(h.diff_pressure, 0.0);
    assert!((h.pressure_alt - 280.5).abs() < 0.5, "{}", h.pressure_alt); // ISA, m
    assert_eq!(h.temperature, 15.0);
    assert_eq!(h.id, 0);
    assert_eq!(
        h.fields_updated,
        ACCEL_FIELDS | GYRO_FIELDS | MAG_FIELDS | BARO_FIELDS
    );
    assert_eq!(h.fields_updated.bits(), 0x1BFF);
    let back = hil_sensor_to_sensor_frame(&h, f.seq);
    assert_eq!(back.seq, f.seq);
    assert_eq!(back.fresh, f.fresh);
    assert_eq!(back.time_us, f.time_us);
    assert_eq!(back.accel_mps2, f.accel_mps2);
    assert_eq!(back.gyro_radps, f.gyro_radps);
    for i in 0..3 {
        assert!(close(back.mag_ut[i], f.mag_ut[i]), "{back:?}");
    }
    assert!(close(back.pressure_pa, f.pressure_pa));
    assert_eq!(back.temperature_c, f.temperature_c);
}

#[test]
fn fields_updated_follow_fresh_bit_by_bit() {
    for bits in 0..=fresh::ALL {
        let f = SensorFrame {
            fresh: bits,
            ..on_pad()
        };
        let h = sensor_frame_to_hil_sensor(&f);
        assert_eq!(
            h.fields_updated.contains(ACCEL_FIELDS),
            bits & fresh::ACCEL != 0
        );
        assert_eq!(
            h.fields_updated.contains(GYRO_FIELDS),
            bits & fresh::GYRO != 0
        );
        assert_eq!(
            h.fields_updated.contains(MAG_FIELDS),
            bits & fresh::MAG != 0
        );
        assert_eq!(
            h.fields_updated.contains(BARO_FIELDS),
            bits & fresh::BARO != 0
        );
        assert!(!h
            .fields_updated
            .intersects(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_DIFF_PRESSURE));
        assert_eq!(hil_sensor_to_sensor_frame(&h, 0).fresh, bits);
    }
    // Bits we do not define are dropped.
    let f = SensorFrame {
        fresh: 0xF0,
        ..on_pad()
    };
    assert!(sensor_frame_to_hil_sensor(&f).fields_updated.is_empty());
}

#[test]
fn hil_actuator_controls_scaling_clamping_echo_and_flags() {
    let cmd = FinCommand {
        seq: 9,
        fin_rad: [0.1, -MAX_FIN_RAD, 2.0 * MAX_FIN_RAD, f32::NAN],
        flags: status::LAUNCHED | status::CLOSED_LOOP | status::DEPLOY,
    };
    let h = fin_command_to_hil_actuator_controls(&cmd, 123_456, MAX_FIN_RAD);
    assert_eq!(h.time_usec, 123_456, "echoes the HIL_SENSOR time");
    assert!(close(h.controls[0], 0.1 / MAX_FIN_RAD));
    assert_eq!(h.controls[1], -1.0);
    assert_eq!(h.controls[2], 1.0, "clamped");
    assert_eq!(h.controls[3], 0.0, "NaN is neutral");
    assert_eq!(h.controls[4], 1.0, "DEPLOY drives the recovery channel");
    assert!(h.controls[5..].iter().all(|&c| c == 0.0));
    assert!(h
        .flags
        .contains(HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP));
    assert_eq!(h.flags.bits(), 1 | (u64::from(cmd.flags) << 8));
    // mode stays 0 so MAVLink 2 trims controls[4..16]; the MAV_MODE view of the status:
    assert!(h.mode.is_empty());
    assert_eq!(
        mode_flags(cmd.flags),
        MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED
            | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
    );
    let back = hil_actuator_controls_to_fin_command(&h, MAX_FIN_RAD, cmd.seq);
    assert_eq!(back.seq, 9);
    assert_eq!(back.flags, cmd.flags);
    assert!(close(back.fin_rad[0], 0.1));
    assert_eq!(back.fin_rad[1], -MAX_FIN_RAD);
    assert_eq!(back.fin_rad[2], MAX_FIN_RAD);
    assert_eq!(back.fin_rad[3], 0.0);
    // A pre-launch open-loop command is HIL only; an unusable limit gives neutral fins.
    let idle = fin_command_to_hil_actuator_controls(&FinCommand::default(), 0, f32::NAN);
    assert_eq!(idle.mode, MavModeFlag::empty());
    assert!(idle.controls.iter().all(|&c| c == 0.0));
    let wild = fin_command_to_hil_actuator_controls(
        &FinCommand {
            fin_rad: [1.0; 4],
            ..FinCommand::default()
        },
        0,
        -1.0,
    );
    assert!(wild.controls.iter().all(|&c| c == 0.0));
    // Out-of-spec controls from a peer are clamped, NaN neutral.
    let mut h2 = h;
    h2.controls[0] = 7.0;
    h2.controls[1] = f32::NAN;
    let b2 = hil_actuator_controls_to_fin_command(&h2, MAX_FIN_RAD, 0);
    assert_eq!((b2.fin_rad[0], b2.fin_rad[1]), (MAX_FIN_RAD, 0.0));
    // Without DEPLOY the recovery channel stays 0; a board that drives only the channel
    // (status byte 0) still reads as deploying, one at 0.5 or below does not.
    let quiet = fin_command_to_hil_actuator_controls(
        &FinCommand {
            flags: status::LAUNCHED,
            ..FinCommand::default()
        },
        0,
        MAX_FIN_RAD,
    );
    assert_eq!(quiet.controls[DEPLOY_CONTROL_INDEX], 0.0);
    let mut only_channel = quiet;
    only_channel.flags = HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP;
    only_channel.controls[DEPLOY_CONTROL_INDEX] = 0.9;
    let b3 = hil_actuator_controls_to_fin_command(&only_channel, MAX_FIN_RAD, 0);
    assert_eq!(b3.flags, status::DEPLOY);
    only_channel.controls[DEPLOY_CONTROL_INDEX] = 0.5;
    assert_eq!(
        hil_actuator_controls_to_fin_command(&only_channel, MAX_FIN_RAD, 0).flags,
        0
    );
}

#[test]
fn heartbeats() {
    let hb = Heartbeat {
        uptime_ms: 1,
        flags: status::LAUNCHED | status::FAILSAFE,
        mode: 2,
        frames_received: 0,
        frames_rejected: 0,
    };
    let b = board_heartbeat(&hb);
    assert_eq!(b.mavtype, MavType::MAV_TYPE_ROCKET);
    assert_eq!(b.autopilot, MavAutopilot::MAV_AUTOPILOT_GENERIC);
    assert_eq!(b.system_status, MavState::MAV_STATE_CRITICAL);
    assert!(b.base_mode.contains(
        MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
    ));
    assert_eq!(board_heartbeat_status(&b), Some((hb.flags, hb.mode)));
    let idle = board_heartbeat(&Heartbeat::default());
    assert_eq!(idle.system_status, MavState::MAV_STATE_STANDBY);
    let flying = board_heartbeat(&Heartbeat {
        flags: status::LAUNCHED,
        ..Heartbeat::default()
    });
    assert_eq!(flying.system_status, MavState::MAV_STATE_ACTIVE);
    let h = host_heartbeat();
    assert_eq!(h.mavtype, MavType::MAV_TYPE_GCS);
    assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_INVALID);
    assert_eq!(board_heartbeat_status(&h), None);
    assert_eq!(h.mavlink_version, 3);
}

#[test]
fn hil_state_quaternion_units_saturation_and_round_trip() {
    let t = truth();
    let h = truth_to_hil_state_quaternion(&t);
    assert_eq!(h.time_usec, 1_500_000);
    assert_eq!(h.attitude_quaternion, t.q_b_to_ned);
    assert_eq!([h.rollspeed, h.pitchspeed, h.yawspeed], t.rates_radps);
    assert_eq!((h.lat, h.lon, h.alt), (500_755_000, 144_378_000, 312_500)); // degE7, mm
    assert_eq!((h.vx, h.vy, h.vz), (50, -25, -2000)); // cm/s
    assert_eq!((h.ind_airspeed, h.true_airspeed), (1950, 2000)); // cm/s
    assert_eq!((h.xacc, h.yacc, h.zacc), (3000, 10, -20)); // mG
    let back = hil_state_quaternion_to_truth(&h);
    assert!((back.lat_deg - t.lat_deg).abs() < 1e-7);
    assert!((back.alt_m - t.alt_m).abs() < 1e-3);
    for i in 0..3 {
        assert!((back.v_ned_mps[i] - t.v_ned_mps[i]).abs() <= 0.005);
        assert!((back.accel_mps2[i] - t.accel_mps2[i]).abs() <= 0.005);
    }
    // Saturation and NaN.
    let wild = truth_to_hil_state_quaternion(&TruthState {
        v_ned_mps: [1e4, -1e4, f32::NAN],
        accel_mps2: [1e6, -1e6, 0.0],
        true_airspeed_mps: -3.0,
        lat_deg: f64::NAN,
        ..t
    });
    assert_eq!((wild.vx, wild.vy, wild.vz), (i16::MAX, i16::MIN, 0));
    assert_eq!((wild.xacc, wild.yacc), (i16::MAX, i16::MIN));
    assert_eq!((wild.true_airspeed, wild.lat), (0, 0));
}

fn frames_stream() -> (Vec<u8>, Vec<MavMessage>) {
    frames_stream_of(|_| true)
}

/// The golden frames whose names `keep` takes, back to back.
fn frames_stream_of(keep: impl Fn(&str) -> bool) -> (Vec<u8>, Vec<MavMessage>) {
    let mut s = Vec::new();
    let mut msgs = Vec::new();
    for (_, seq, sys, comp, msg) in mavlink_golden().into_iter().filter(|g| keep(g.0)) {
        encode_mavlink(&msg, seq, sys, comp, &mut s);
        msgs.push(msg);
    }
    (s, msgs)
}

fn parse_all(p: &mut MavlinkParser, bytes: &[u8]) -> Vec<MavMessage> {
    let mut out = Vec::new();
    p.push_slice(bytes, |r| {
        if let Ok((_, m)) = r {
            out.push(m)
        }
    });
    out
}

#[test]
fn parser_survives_garbage_and_splits() {
    let (frames, msgs) = frames_stream();
    // Garbage before, between (including stray 0xFD and MAVLink 1 markers) and after.
    let mut s = vec![0x00, 0xFD, 0x01, 0xFE, 0x13, 0xFD];
    s.extend(&frames[..]);
    s.extend([0xFD, 0xFD, 0x55, 0xFE, 0x09]);
    s.extend(&frames[..]);
    let mut p = MavlinkParser::new();
    let got = parse_all(&mut p, &s);
    // The trailing 0xFD 0xFD garbage before the second copy claims a long frame; every frame
    // after it is still found because rejection retries from the next byte.
    assert_eq!(got.len(), 2 * msgs.len());
    assert_eq!(got[..msgs.len()], msgs[..]);
    assert_eq!(got[msgs.len()..], msgs[..]);
    assert_eq!(p.stats().frames_ok, 2 * msgs.len() as u64);
    assert_eq!(p.stats().bytes, s.len() as u64);
    // One byte at a time.
    let mut p = MavlinkParser::new();
    let mut got = Vec::new();
    for b in &s {
        got.extend(parse_all(&mut p, std::slice::from_ref(b)));
    }
    assert_eq!(got.len(), 2 * msgs.len());
}

#[test]
fn parser_counts_crc_errors_and_resyncs() {
    // The HIL frames only: the bogus length below must claim more than all that follows.
    let (frames, msgs) = frames_stream_of(|n| !n.starts_with("command_"));
    let first_len = usize::from(frames[1]) + 12;
    // Corrupt a payload byte of the first frame (HIL_SENSOR): one CRC error, the rest decode.
    let mut s = frames.clone();
    s[12] ^= 0x01;
    let mut p = MavlinkParser::new();
    let mut errors = Vec::new();
    let mut got = Vec::new();
    p.push_slice(&s, |r| match r {
        Ok((_, m)) => got.push(m),
        Err(e) => errors.push(e),
    });
    assert_eq!(got, msgs[1..]);
    assert!(errors.contains(&MavlinkError::Crc { msgid: 107 }));
    assert!(p.stats().crc_errors >= 1);
    assert_eq!(p.stats().frames_ok, msgs.len() as u64 - 1);

    // Corrupt the length byte of the second frame to 255: the parser must wait for 267
    // bytes before it can reject that candidate, so the frames behind it are delayed (not
    // lost): once enough bytes have arrived they are found from inside the bogus span.
    let mut s = frames.clone();
    s[first_len + 1] = 0xFF;
    let mut p = MavlinkParser::new();
    let first = parse_all(&mut p, &s);
    assert_eq!(first, msgs[..1]);
    let later = parse_all(&mut p, &frames);
    let mut expected = msgs[2..].to_vec();
    expected.extend(msgs.iter().cloned());
    assert_eq!(later, expected);
    assert!(p.stats().crc_errors >= 1);
}

#[test]
fn parser_accepts_signed_frames_and_rejects_unknown_ids_and_flags() {
    let msg = MavMessage::HEARTBEAT(host_heartbeat());
    let f = encode(&msg, 1, 2, 3);
    // Signed: set the flag, recompute the CRC (it covers the header), append 13 bytes.
    let mut signed = f.clone();
    signed[2] = 0x01;
    let crc_at = signed.len() - 2;
    let crc = mavlink::calculate_crc(&signed[1..crc_at], 50); // HEARTBEAT CRC_EXTRA
    signed[crc_at..].copy_from_slice(&crc.to_le_bytes());
    signed.extend([0xAA; 13]);
    let mut unknown = f.clone();
    unknown[7] = 0xEE; // msgid 0x0000EE is not in common
    unknown[8] = 0xEE;
    let mut flags = f.clone();
    flags[2] = 0x02; // 32-bit system id: not standard MAVLink 2
    let mut s = signed.clone();
    s.extend(&unknown);
    s.extend(&flags);
    s.extend(&f);
    let mut p = MavlinkParser::new();
    let mut errors = Vec::new();
    let mut got = Vec::new();
    p.push_slice(&s, |r| match r {
        Ok((h, m)) => got.push((h, m)),
        Err(e) => errors.push(e),
    });
    assert_eq!(got.len(), 2);
    assert!(got.iter().all(|(_, m)| *m == msg));
    assert_eq!(p.stats().signed_unverified, 1);
    assert!(errors.contains(&MavlinkError::UnknownMessage { msgid: 0xEEEE }));
    assert!(errors.contains(&MavlinkError::UnsupportedFlags { flags: 0x02 }));
}

#[test]
fn parser_fuzz_without_panic() {
    let (frames, _) = frames_stream();
    let mut rng = Rng(99);
    let mut p = MavlinkParser::new();
    let mut total = 0usize;
    let mut ok = 0u64;
    for round in 0..400 {
        let mut chunk = vec![0u8; 2500];
        rng.fill(&mut chunk);
        // Plenty of markers, sometimes valid frames, sometimes mutated ones.
        for b in chunk.iter_mut() {
            if *b < 8 {
                *b = 0xFD;
            }
        }
        if round % 2 == 0 {
            let mut f = frames.clone();
            if round % 4 == 0 {
                let i = rng.below(f.len() as u64) as usize;
                f[i] ^= 1 << rng.below(8);
            }
            chunk.extend(f);
        }
        total += chunk.len();
        let mut rest = &chunk[..];
        while !rest.is_empty() {
            let k = (1 + rng.below(300) as usize).min(rest.len());
            p.push_slice(&rest[..k], |r| ok += u64::from(r.is_ok()));
            rest = &rest[k..];
        }
    }
    assert!(total >= 1_000_000);
    assert_eq!(p.stats().bytes as usize, total);
    assert!(ok >= 100 * 4, "valid frames found amid garbage: {ok}");
}

#[test]
fn actuator_test_maps_to_command_long_and_back() {
    let t = ActuatorTest {
        fin: 2,
        target: -0.25,
        hold_ms: 750,
    };
    let c = actuator_test_to_command_long(&t);
    assert_eq!(c.command, MavCmd::MAV_CMD_ACTUATOR_TEST);
    assert_eq!(c.command as u32, 310);
    assert_eq!((c.param1, c.param2, c.param5), (-0.25, 0.75, 35.0)); // fin C = SERVO3
    assert_eq!(
        (c.target_system, c.target_component),
        (BOARD_SYSTEM_ID, BOARD_COMPONENT_ID)
    );
    assert_eq!(command_long_to_actuator_test(&c), Ok(t));
    for fin in 0..=actuator_test::CONTROLLER {
        let target = if fin == actuator_test::CONTROLLER {
            0.0
        } else {
            1.0
        };
        let t = ActuatorTest {
            fin,
            target,
            hold_ms: actuator_test::MAX_HOLD_MS,
        };
        assert_eq!(
            command_long_to_actuator_test(&actuator_test_to_command_long(&t)),
            Ok(t)
        );
    }
    assert_eq!(
        actuator_test_to_command_long(&ActuatorTest {
            fin: actuator_test::CONTROLLER,
            ..t
        })
        .param5,
        0.0
    );
    for code in 0..=actuator_test::result::LAST {
        for fin in 0..=actuator_test::CONTROLLER {
            let a = ActuatorTestAck { fin, result: code };
            let m = actuator_test_ack_to_command_ack(&a);
            assert_eq!(m.result_param2, i32::from(fin));
            assert_eq!(command_ack_to_actuator_test_ack(&m), Ok(a));
        }
    }
    let refused = actuator_test_ack_to_command_ack(&ActuatorTestAck {
        fin: 0,
        result: actuator_test::result::REFUSED_LAUNCHED,
    });
    assert_eq!(refused.result, MavResult::MAV_RESULT_DENIED);
}

#[test]
fn bad_actuator_tests_are_refused_without_panicking() {
    let good = actuator_test_to_command_long(&ActuatorTest {
        fin: 0,
        target: 0.5,
        hold_ms: 100,
    });
    let with = |f: &dyn Fn(&mut COMMAND_LONG_DATA)| {
        let mut c = good.clone();
        f(&mut c);
        command_long_to_actuator_test(&c)
    };
    assert_eq!(
        with(&|c| c.param1 = f32::NAN),
        Err(ActuatorTestError::Invalid(InvalidValue::Target))
    );
    assert_eq!(
        with(&|c| c.param1 = 1.5),
        Err(ActuatorTestError::Invalid(InvalidValue::Target))
    );
    for p5 in [1.0, 32.0, 37.0, 33.5, f32::NAN, -1.0, f32::INFINITY] {
        assert!(
            matches!(
                with(&|c| c.param5 = p5),
                Err(ActuatorTestError::OutputFunction(_))
            ),
            "param5 {p5}"
        );
    }
    for t in [f32::NAN, -0.1, 10.001, f32::INFINITY] {
        assert!(
            matches!(with(&|c| c.param2 = t), Err(ActuatorTestError::Timeout(_))),
            "timeout {t}"
        );
    }
    // The controller check takes no target.
    assert_eq!(
        with(&|c| c.param5 = 0.0),
        Err(ActuatorTestError::Invalid(InvalidValue::Target))
    );
    assert_eq!(
        with(&|c| c.command = MavCmd::MAV_CMD_DO_SET_SERVO),
        Err(ActuatorTestError::OtherCommand(183))
    );
    let mut ack = actuator_test_ack_to_command_ack(&ActuatorTestAck::default());
    ack.result_param2 = 9;
    assert!(command_ack_to_actuator_test_ack(&ack).is_err());
    ack.result_param2 = -1;
    assert!(command_ack_to_actuator_test_ack(&ack).is_err());
    ack.result_param2 = 0;
    ack.result = MavResult::MAV_RESULT_IN_PROGRESS;
    assert!(matches!(
        command_ack_to_actuator_test_ack(&ack),
        Err(ActuatorTestError::Result(_))
    ));
    // Random params never panic.
    let mut rng = Rng(77);
    for _ in 0..100_000 {
        let mut c = good.clone();
        c.param1 = f32::from_bits(rng.next_u64() as u32);
        c.param2 = f32::from_bits(rng.next_u64() as u32);
        c.param5 = match rng.below(3) {
            0 => f32::from_bits(rng.next_u64() as u32),
            _ => rng.below(40) as f32,
        };
        if let Ok(t) = command_long_to_actuator_test(&c) {
            assert!(t.check().is_ok(), "{c:?}");
        }
    }
}
