//! Framing: round trips, split input, garbage, corruption, truncation, oversize.
mod common;

use common::{frame, frame_unchecked, golden, largest, same, Rng};
use protocol::frame::{decode, encode, Decoder, FrameError, LARGEST_V1_FRAME_LEN, MAX_FRAME_LEN};
use protocol::message::{FinCommand, Heartbeat, Message, SensorFrame};

/// Feeds `bytes` and collects every result.
fn feed(d: &mut Decoder, bytes: &[u8]) -> Vec<Result<Message, FrameError>> {
    let mut out = Vec::new();
    d.push_slice(bytes, |r| out.push(r));
    out
}

fn oks(results: &[Result<Message, FrameError>]) -> Vec<Message> {
    results.iter().filter_map(|r| r.ok()).collect()
}

#[test]
fn round_trip_of_every_message_with_edge_values() {
    let mut d = Decoder::new();
    for (name, msg) in golden() {
        let f = frame(&msg);
        let back = decode(&f).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(same(&back, &msg), "{name}: {back:?} != {msg:?}");
        let got = feed(&mut d, &f);
        assert_eq!(got.len(), 1, "{name}");
        assert!(same(got[0].as_ref().unwrap(), &msg), "{name}");
    }
    // NaN payloads and signs survive bit for bit.
    let odd = Message::FinCommand(FinCommand {
        seq: 7,
        fin_rad: [
            f32::from_bits(0x7FC0_0001),
            f32::from_bits(0xFFC0_0000),
            f32::from_bits(0x8000_0001),
            -0.0,
        ],
        flags: 0,
    });
    let Message::FinCommand(back) = decode(&frame(&odd)).unwrap() else {
        panic!("variant changed")
    };
    let bits = back.fin_rad.map(f32::to_bits);
    assert_eq!(bits, [0x7FC0_0001, 0xFFC0_0000, 0x8000_0001, 0x8000_0000]);
    assert_eq!(d.stats().errors(), 0);
}

#[test]
fn every_message_fits_and_the_frame_sizes_are_as_documented() {
    // Worst-case frame bytes on the wire (delimiter included) per message type.
    let sizes: Vec<usize> = largest().iter().map(|m| frame(m).len()).collect();
    assert_eq!(sizes, [26, LARGEST_V1_FRAME_LEN, 29, 24, 14, 9]);
    assert_eq!(LARGEST_V1_FRAME_LEN, 67);
    assert!(sizes.iter().all(|&n| n <= MAX_FRAME_LEN));
    // Typical sizes (small varints) for the README.
    let typical: Vec<(&str, usize)> = golden().iter().map(|(n, m)| (*n, frame(m).len())).collect();
    for (name, n) in &typical {
        assert!(*n <= LARGEST_V1_FRAME_LEN, "{name}: {n}");
    }
    let mut rng = Rng(0x5EED);
    for _ in 0..20_000 {
        let m = rng.message();
        let f = frame(&m);
        assert!(f.len() <= LARGEST_V1_FRAME_LEN, "{m:?}");
        // The only zero is the delimiter.
        assert_eq!(f.iter().position(|&b| b == 0), Some(f.len() - 1));
        assert!(same(&decode(&f).unwrap(), &m));
    }
}

#[test]
fn a_message_split_across_many_pushes() {
    let msgs: Vec<Message> = golden().into_iter().map(|(_, m)| m).collect();
    let stream: Vec<u8> = msgs.iter().flat_map(frame).collect();
    // One byte at a time.
    let mut d = Decoder::new();
    let mut got = Vec::new();
    for &b in &stream {
        if let Some(r) = d.push(b) {
            got.push(r.unwrap());
        }
    }
    assert_eq!(got.len(), msgs.len());
    assert!(got.iter().zip(&msgs).all(|(a, b)| same(a, b)));
    // Random splits, including empty pieces.
    let mut rng = Rng(42);
    for _ in 0..200 {
        let mut d = Decoder::new();
        let mut got = Vec::new();
        let mut rest = &stream[..];
        while !rest.is_empty() {
            let k = (rng.below(7) as usize).min(rest.len());
            let (piece, tail) = rest.split_at(k);
            d.push_slice(piece, |r| got.push(r.unwrap()));
            rest = tail;
        }
        assert_eq!(got.len(), msgs.len());
        assert!(got.iter().zip(&msgs).all(|(a, b)| same(a, b)));
        assert_eq!(d.stats().bytes as usize, stream.len());
    }
}

#[test]
fn garbage_before_and_between_frames() {
    let a = Message::Heartbeat(Heartbeat {
        uptime_ms: 1,
        ..Heartbeat::default()
    });
    let b = Message::SensorFrame(SensorFrame {
        seq: 2,
        ..SensorFrame::default()
    });
    let mut stream = vec![0x13, 0x37, 0xFF, 0x00]; // garbage, then its delimiter
    stream.extend(frame(&a));
    stream.extend([0xDE, 0xAD, 0xBE, 0xEF, 0x00]); // garbage between, terminated
    stream.extend(frame(&b));
    stream.extend([0x00, 0x00, 0x00]); // idle delimiters: nothing
    let mut d = Decoder::new();
    let got = feed(&mut d, &stream);
    assert_eq!(got.len(), 4);
    assert!(got[0].is_err() && got[2].is_err());
    assert_eq!(got[1], Ok(a));
    assert_eq!(got[3], Ok(b));
    assert_eq!(d.stats().frames_ok, 2);
    assert_eq!(d.stats().errors(), 2);
    // A leading delimiter before every frame costs nothing.
    let mut d = Decoder::new();
    let mut s = vec![0];
    s.extend(frame(&a));
    s.push(0);
    s.extend(frame(&b));
    assert_eq!(feed(&mut d, &s), [Ok(a), Ok(b)]);
}

#[test]
fn resynchronisation_within_one_frame_after_garbage() {
    // Garbage without a delimiter merges with the next frame: that frame is lost (one
    // error), the one after it decodes. At most one frame is lost per burst of garbage.
    let msgs: Vec<Message> = (0..4)
        .map(|i| {
            Message::FinCommand(FinCommand {
                seq: i,
                fin_rad: [0.01 * i as f32; 4],
                flags: 0,
            })
        })
        .collect();
    let mut rng = Rng(7);
    for len in 1..200 {
        let mut garbage = vec![0u8; len];
        rng.fill(&mut garbage);
        for g in garbage.iter_mut() {
            if *g == 0 {
                *g = 0x5A; // no delimiter inside the burst
            }
        }
        let mut stream = garbage;
        for m in &msgs {
            stream.extend(frame(m));
        }
        let mut d = Decoder::new();
        let got = feed(&mut d, &stream);
        assert_eq!(got.len(), msgs.len(), "garbage {len}");
        assert!(got[0].is_err(), "garbage {len}: first frame is merged");
        assert_eq!(
            oks(&got),
            msgs[1..],
            "garbage {len}: back in step after one frame"
        );
    }
}

#[test]
fn every_single_bit_flip_in_a_frame_is_rejected() {
    let sentinel = Message::Heartbeat(Heartbeat {
        uptime_ms: 99,
        ..Heartbeat::default()
    });
    let sentinel_frame = frame(&sentinel);
    let mut flips = 0;
    for (name, msg) in golden() {
        let f = frame(&msg);
        for i in 0..f.len() {
            for bit in 0..8 {
                let mut bad = f.clone();
                bad[i] ^= 1 << bit;
                let mut stream = vec![0];
                stream.extend(&bad);
                stream.extend(&sentinel_frame);
                let mut d = Decoder::new();
                let got = feed(&mut d, &stream);
                let ok = oks(&got);
                // Never decoded as any message; only the sentinel after it may decode.
                assert!(
                    ok.iter().all(|m| *m == sentinel),
                    "{name} byte {i} bit {bit}: decoded {ok:?}"
                );
                assert!(got.iter().any(|r| r.is_err()), "{name} byte {i} bit {bit}");
                // The sentinel decodes iff the flipped frame still ends in a delimiter.
                assert_eq!(ok.len(), usize::from(bad[bad.len() - 1] == 0));
                assert!(decode(&bad).is_err());
                flips += 1;
            }
        }
    }
    assert!(flips > 2000);
}

#[test]
fn truncated_frames_are_rejected_and_the_next_frame_decodes() {
    let next = Message::Heartbeat(Heartbeat {
        uptime_ms: 5,
        ..Heartbeat::default()
    });
    for (name, msg) in golden() {
        let f = frame(&msg);
        for cut in 1..f.len() - 1 {
            // A truncated frame, then a delimiter (e.g. the sender restarted), then a frame.
            let mut stream = f[..cut].to_vec();
            stream.push(0);
            stream.extend(frame(&next));
            let mut d = Decoder::new();
            let got = feed(&mut d, &stream);
            assert_eq!(got.len(), 2, "{name} cut {cut}");
            assert!(got[0].is_err(), "{name} cut {cut}: {:?}", got[0]);
            assert_eq!(got[1], Ok(next), "{name} cut {cut}");
            assert!(decode(&f[..cut]).is_err());
            // Without the delimiter the truncated frame swallows the next one.
            let mut stream = f[..cut].to_vec();
            stream.extend(frame(&next));
            stream.extend(frame(&next));
            let got = feed(&mut Decoder::new(), &stream);
            assert!(got[0].is_err());
            assert_eq!(oks(&got), [next], "{name} cut {cut}");
        }
    }
}

#[test]
fn oversize_chunks_are_discarded_until_the_next_delimiter_and_counted_once() {
    let msg = Message::FinCommand(FinCommand::default());
    for len in [
        MAX_FRAME_LEN - 1,
        MAX_FRAME_LEN,
        MAX_FRAME_LEN + 1,
        1000,
        100_000,
    ] {
        let mut stream = vec![0x42u8; len];
        stream.push(0);
        stream.extend(frame(&msg));
        let mut d = Decoder::new();
        let got = feed(&mut d, &stream);
        assert_eq!(got.len(), 2, "len {len}");
        if len < MAX_FRAME_LEN {
            // Fits the buffer: decoded and rejected for what it is (COBS here).
            assert_eq!(got[0], Err(FrameError::Cobs), "len {len}");
            assert_eq!(d.stats().oversize, 0);
        } else {
            assert_eq!(got[0], Err(FrameError::Oversize), "len {len}");
            assert_eq!(d.stats().oversize, 1);
        }
        assert_eq!(got[1], Ok(msg));
    }
    // The oversize error comes as soon as the buffer overflows, not at the delimiter.
    let mut d = Decoder::new();
    let mut seen = None;
    for i in 0..MAX_FRAME_LEN {
        if let Some(r) = d.push(0x42) {
            seen = Some((i, r));
        }
    }
    assert_eq!(seen, Some((MAX_FRAME_LEN - 1, Err(FrameError::Oversize))));
}

#[test]
fn the_largest_valid_chunk_fits_the_decoder() {
    // A chunk of exactly MAX_FRAME_LEN - 1 bytes (the buffer size) is still decoded.
    let msg = largest()[1];
    let f = frame(&msg);
    let mut stream = vec![0x42u8; MAX_FRAME_LEN - 1 - (f.len() - 1)];
    stream.push(0);
    stream.extend(&f);
    let got = feed(&mut Decoder::new(), &stream);
    assert_eq!(got.len(), 2);
    assert_eq!(got[1], Ok(msg));
    let mut out = [0u8; MAX_FRAME_LEN];
    assert_eq!(encode(&msg, &mut out), Ok(LARGEST_V1_FRAME_LEN));
}

#[test]
fn actuator_tests_out_of_range_are_refused_by_both_decoders_and_the_encoder() {
    use protocol::message::{actuator_test, ActuatorTest, InvalidValue};
    let ok = ActuatorTest {
        fin: 0,
        target: 1.0,
        hold_ms: 10,
    };
    let bad = [
        (ActuatorTest { fin: 5, ..ok }, InvalidValue::Fin(5)),
        (ActuatorTest { fin: 255, ..ok }, InvalidValue::Fin(255)),
        (
            ActuatorTest {
                target: f32::NAN,
                ..ok
            },
            InvalidValue::Target,
        ),
        (
            ActuatorTest {
                target: -1.0001,
                ..ok
            },
            InvalidValue::Target,
        ),
        (
            ActuatorTest {
                target: f32::INFINITY,
                ..ok
            },
            InvalidValue::Target,
        ),
        (
            ActuatorTest {
                fin: actuator_test::CONTROLLER,
                ..ok
            },
            InvalidValue::Target,
        ),
        (
            ActuatorTest {
                hold_ms: actuator_test::MAX_HOLD_MS + 1,
                ..ok
            },
            InvalidValue::HoldMs(actuator_test::MAX_HOLD_MS + 1),
        ),
    ];
    let mut out = [0u8; MAX_FRAME_LEN];
    for (t, why) in bad {
        let m = Message::ActuatorTest(t);
        assert_eq!(encode(&m, &mut out), Err(FrameError::Invalid(why)), "{t:?}");
        // The same bytes with a valid CRC, as a buggy or hostile peer would send them.
        let f = frame_unchecked(&m);
        assert_eq!(decode(&f), Err(FrameError::Invalid(why)), "{t:?}");
        let mut d = Decoder::new();
        assert_eq!(feed(&mut d, &f), vec![Err(FrameError::Invalid(why))]);
        assert_eq!((d.stats().invalid, d.stats().errors()), (1, 1));
        assert!(FrameError::Invalid(why)
            .to_string()
            .starts_with("invalid value: "));
    }
    assert!(encode(&Message::ActuatorTest(ok), &mut out).is_ok());
}
