//! Property and fuzz tests of the stream decoder.
//!
//! The resynchronisation contract under test (see `protocol::frame`): the stream is split at
//! every 0x00; a valid frame is decoded iff it is the first thing in the stream or the byte
//! before it is 0x00; every other non-empty chunk yields exactly one error (an oversize chunk
//! as soon as it overflows), empty chunks yield nothing.
mod common;

use common::{frame, frame_unchecked, same, Rng};
use proptest::prelude::*;
use protocol::frame::{decode, Decoder, FrameError, MAX_FRAME_LEN};
use protocol::message::{
    actuator_test, ActuatorTest, ActuatorTestAck, FinCommand, Heartbeat, Hello, Message,
    SensorFrame,
};

fn f32_bits() -> BoxedStrategy<f32> {
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(-0.0f32),
        -1e3f32..1e3,
    ]
    .boxed()
}

fn message() -> BoxedStrategy<Message> {
    prop_oneof![
        (
            any::<u16>(),
            any::<u8>(),
            any::<u16>(),
            [f32_bits(), f32_bits(), f32_bits()]
        )
            .prop_map(|(v, role, rate, [a, g, f])| Message::Hello(Hello {
                protocol_version: v,
                role,
                frame_rate_hz: rate,
                accel_range_mps2: a,
                gyro_range_radps: g,
                max_fin_rad: f,
            })),
        (
            any::<u32>(),
            any::<u64>(),
            any::<u8>(),
            proptest::array::uniform3(f32_bits()),
            proptest::array::uniform3(f32_bits()),
            proptest::array::uniform3(f32_bits()),
            f32_bits(),
            f32_bits()
        )
            .prop_map(|(seq, t, fresh, a, g, m, p, temp)| {
                Message::SensorFrame(SensorFrame {
                    seq,
                    time_us: t,
                    fresh,
                    accel_mps2: a,
                    gyro_radps: g,
                    mag_ut: m,
                    pressure_pa: p,
                    temperature_c: temp,
                })
            }),
        (
            any::<u32>(),
            proptest::array::uniform4(f32_bits()),
            any::<u8>()
        )
            .prop_map(|(seq, fin_rad, flags)| Message::FinCommand(FinCommand {
                seq,
                fin_rad,
                flags
            })),
        (
            any::<u32>(),
            any::<u8>(),
            any::<u8>(),
            any::<u32>(),
            any::<u32>()
        )
            .prop_map(|(u, flags, mode, rx, rej)| Message::Heartbeat(Heartbeat {
                uptime_ms: u,
                flags,
                mode,
                frames_received: rx,
                frames_rejected: rej,
            })),
        (0u8..4, -1.0f32..=1.0, 0..=actuator_test::MAX_HOLD_MS).prop_map(
            |(fin, target, hold_ms)| Message::ActuatorTest(ActuatorTest {
                fin,
                target,
                hold_ms
            })
        ),
        (0..=actuator_test::MAX_HOLD_MS).prop_map(|hold_ms| Message::ActuatorTest(ActuatorTest {
            fin: actuator_test::CONTROLLER,
            target: 0.0,
            hold_ms
        })),
        (
            0u8..=actuator_test::CONTROLLER,
            0u8..=actuator_test::result::LAST
        )
            .prop_map(|(fin, result)| Message::ActuatorTestAck(ActuatorTestAck { fin, result })),
    ]
    .boxed()
}

#[derive(Clone, Debug)]
enum Piece {
    /// A whole valid frame.
    Frame(Message),
    /// Random bytes (zeros included).
    Garbage(Vec<u8>),
    /// A frame cut short (no delimiter): `cut` of its bytes, modulo its length.
    Truncated(Message, usize),
    /// A frame with one bit flipped (possibly its delimiter).
    Corrupt(Message, usize, u8),
    /// A lone delimiter.
    Delim,
    /// A long run of non-zero bytes (oversize when longer than the buffer).
    Long(usize, u8),
}

fn piece() -> BoxedStrategy<Piece> {
    prop_oneof![
        6 => message().prop_map(Piece::Frame),
        2 => proptest::collection::vec(any::<u8>(), 0..40).prop_map(Piece::Garbage),
        2 => (message(), any::<usize>()).prop_map(|(m, c)| Piece::Truncated(m, c)),
        2 => (message(), any::<usize>(), 0u8..8).prop_map(|(m, i, b)| Piece::Corrupt(m, i, b)),
        2 => Just(Piece::Delim),
        1 => (1usize..300, 1u8..=255).prop_map(|(n, b)| Piece::Long(n, b)),
    ]
    .boxed()
}

/// Builds the stream; returns it and the valid frames with their start offsets.
fn build(pieces: &[Piece]) -> (Vec<u8>, Vec<(usize, Message)>) {
    let mut stream = Vec::new();
    let mut frames = Vec::new();
    for p in pieces {
        match p {
            Piece::Frame(m) => {
                frames.push((stream.len(), *m));
                stream.extend(frame(m));
            }
            Piece::Garbage(g) => stream.extend(g),
            Piece::Truncated(m, cut) => {
                let f = frame(m);
                stream.extend(&f[..cut % (f.len() - 1)]);
            }
            Piece::Corrupt(m, i, bit) => {
                let mut f = frame(m);
                let i = i % f.len();
                f[i] ^= 1 << bit;
                stream.extend(f);
            }
            Piece::Delim => stream.push(0),
            Piece::Long(n, b) => stream.extend(std::iter::repeat_n(*b, *n)),
        }
    }
    (stream, frames)
}

/// The number of results the contract promises for `stream`.
fn expected_results(stream: &[u8]) -> usize {
    let mut n = 0;
    let chunks: Vec<&[u8]> = stream.split(|&b| b == 0).collect();
    let last = chunks.len() - 1;
    for (i, c) in chunks.iter().enumerate() {
        let terminated = i < last;
        if c.len() > MAX_FRAME_LEN - 1 || (terminated && !c.is_empty()) {
            n += 1;
        }
    }
    n
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 1000,
        // Failures print the minimal input; nothing is written into the source tree.
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn decodes_exactly_the_valid_frames_preceded_by_a_delimiter(
        pieces in proptest::collection::vec(piece(), 0..40),
        split in 1usize..50,
    ) {
        let (stream, frames) = build(&pieces);
        let expected: Vec<Message> = frames
            .iter()
            .filter(|(start, _)| *start == 0 || stream[start - 1] == 0)
            .map(|(_, m)| *m)
            .collect();
        let mut d = Decoder::new();
        let mut results = Vec::new();
        for piece in stream.chunks(split) {
            d.push_slice(piece, |r| results.push(r));
        }
        let decoded: Vec<Message> = results.iter().filter_map(|r| r.ok()).collect();
        prop_assert_eq!(decoded.len(), expected.len(), "decoded {:?}", decoded);
        for (a, b) in decoded.iter().zip(&expected) {
            prop_assert!(same(a, b), "{:?} != {:?}", a, b);
        }
        prop_assert_eq!(results.len(), expected_results(&stream));
        let s = *d.stats();
        prop_assert_eq!(s.bytes as usize, stream.len());
        prop_assert_eq!((s.frames_ok + s.errors()) as usize, results.len());
        prop_assert_eq!(s.frames_ok as usize, expected.len());
    }

    #[test]
    fn one_shot_decode_agrees_with_the_stream_decoder(
        m in message(),
        flip in proptest::option::of((any::<usize>(), 0u8..8)),
    ) {
        let mut f = frame(&m);
        if let Some((i, bit)) = flip {
            let i = i % (f.len() - 1); // keep the delimiter
            f[i] ^= 1 << bit;
        }
        let one = decode(&f);
        let mut stream = Vec::new();
        Decoder::new().push_slice(&f, |r| stream.push(r));
        if f[..f.len() - 1].contains(&0) {
            // The flip made a delimiter: the stream sees two chunks, decode() refuses.
            prop_assert_eq!(one, Err(FrameError::Cobs));
            prop_assert!(stream.iter().all(|r| r.is_err()));
        } else {
            prop_assert_eq!(stream.len(), 1);
            match (one, stream[0]) {
                (Ok(a), Ok(b)) => prop_assert!(same(&a, &b) && same(&a, &m)),
                (Err(a), Err(b)) => prop_assert_eq!(a, b),
                (a, b) => prop_assert!(false, "decode {:?} vs stream {:?}", a, b),
            }
            prop_assert_eq!(one.is_ok(), flip.is_none());
        }
    }

    #[test]
    fn actuator_tests_with_any_values_decode_iff_they_are_valid_and_never_panic(
        fin in any::<u8>(),
        target in f32_bits(),
        hold_ms in any::<u16>(),
        result in any::<u8>(),
    ) {
        let t = ActuatorTest { fin, target, hold_ms };
        let valid = fin <= actuator_test::CONTROLLER
            && (-1.0..=1.0).contains(&target)
            && (fin < actuator_test::CONTROLLER || target == 0.0)
            && hold_ms <= actuator_test::MAX_HOLD_MS;
        let m = Message::ActuatorTest(t);
        let f = frame_unchecked(&m);
        let mut buf = [0u8; MAX_FRAME_LEN];
        match decode(&f) {
            Ok(back) => {
                prop_assert!(valid, "accepted {:?}", t);
                prop_assert!(same(&back, &m));
                prop_assert!(protocol::encode(&m, &mut buf).is_ok());
            }
            Err(e) => {
                prop_assert!(!valid, "refused {:?}: {:?}", t, e);
                prop_assert!(matches!(e, FrameError::Invalid(_)), "{:?}", e);
                prop_assert!(matches!(protocol::encode(&m, &mut buf), Err(FrameError::Invalid(_))));
            }
        }
        // The stream decoder agrees and counts it as invalid.
        let mut d = Decoder::new();
        let mut got = Vec::new();
        d.push_slice(&f, |r| got.push(r));
        prop_assert_eq!(got.len(), 1);
        prop_assert_eq!(d.stats().invalid, u64::from(!valid));
        let a = ActuatorTestAck { fin, result };
        let ok = fin <= actuator_test::CONTROLLER && result <= actuator_test::result::LAST;
        let r = decode(&frame_unchecked(&Message::ActuatorTestAck(a)));
        prop_assert_eq!(r.is_ok(), ok, "{:?}: {:?}", a, r);
    }
}

/// Checks the stats invariants after arbitrary input.
fn check(d: &Decoder, len: usize, results: u64) {
    let s = d.stats();
    assert_eq!(s.bytes as usize, len);
    assert_eq!(s.frames_ok + s.errors(), results);
}

#[test]
fn fuzz_millions_of_random_bytes_without_panic() {
    let mut rng = Rng(0xF00D_FACE);
    let mut total = 0usize;

    // 1. Uniform random bytes (mostly oversize chunks), 2 MiB.
    let mut buf = vec![0u8; 2 << 20];
    rng.fill(&mut buf);
    let mut d = Decoder::new();
    let mut n = 0u64;
    d.push_slice(&buf, |_| n += 1);
    check(&d, buf.len(), n);
    total += buf.len();

    // 2. Random bytes with a delimiter every ~24 bytes (exercises COBS and CRC), 2 MiB.
    for b in buf.iter_mut() {
        if *b < 11 {
            *b = 0;
        }
    }
    let mut d = Decoder::new();
    let mut n = 0u64;
    let mut kinds = [0u64; 5];
    d.push_slice(&buf, |r| {
        n += 1;
        match r {
            Ok(_) => kinds[0] += 1,
            Err(FrameError::Cobs) => kinds[1] += 1,
            Err(FrameError::Crc) => kinds[2] += 1,
            Err(FrameError::Oversize) => kinds[3] += 1,
            Err(_) => kinds[4] += 1,
        }
    });
    check(&d, buf.len(), n);
    assert!(kinds[1] > 1000 && kinds[2] > 100, "{kinds:?}");
    total += buf.len();

    // 3. Valid frames with random mutations (flips, drops, duplications, inserted zeros),
    //    100k frames; every unmutated frame after a delimiter must decode.
    let mut d = Decoder::new();
    let mut stream = Vec::with_capacity(4 << 20);
    let mut must_decode = 0u64;
    for _ in 0..100_000 {
        let m = rng.message();
        let mut f = frame(&m);
        let preceded = stream.last().is_none_or(|&b| b == 0);
        match rng.below(6) {
            0 => {
                let i = rng.below(f.len() as u64) as usize;
                f[i] ^= 1 << rng.below(8);
            }
            1 => {
                let i = rng.below(f.len() as u64) as usize;
                f.remove(i);
            }
            2 => {
                let i = rng.below(f.len() as u64) as usize;
                f.insert(i, f[i]);
            }
            3 => {
                let i = rng.below(f.len() as u64) as usize;
                f.insert(i, 0);
            }
            _ => must_decode += u64::from(preceded),
        }
        stream.extend(f);
    }
    let mut n = 0u64;
    d.push_slice(&stream, |_| n += 1);
    check(&d, stream.len(), n);
    assert!(d.stats().frames_ok >= must_decode);
    total += stream.len();

    // 4. One-shot decode of 200k random short inputs.
    for _ in 0..200_000 {
        let len = rng.below(110) as usize;
        let mut b = vec![0u8; len];
        rng.fill(&mut b);
        let _ = decode(&b);
        total += 1;
    }
    assert!(total >= 1_000_000, "{total}");
}
