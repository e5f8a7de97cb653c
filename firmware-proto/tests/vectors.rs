//! The board side against the protocol's golden vectors: what the board decodes from the
//! vector bytes is the vector's message, and what it answers encodes to the golden bytes
//! where a vector pins them.
use firmware_proto::{Board, BoardConfig, Mode};
use protocol::{encode, fresh, status, Decoder, Message, SensorFrame, MAX_FRAME_LEN};

const FRAMES: &str = include_str!("../../protocol/vectors/frames.txt");

fn vector(name: &str) -> (Message, Vec<u8>) {
    protocol::vectors::parse(FRAMES)
        .find(|(n, _, _)| *n == name)
        .map(|(_, m, b)| (m, b.to_vec()))
        .unwrap_or_else(|| panic!("no vector {name}"))
}

/// `n` frames at 500 Hz of a 4 g boost (the launch is detected after 20 ms).
fn fly(b: &mut Board, n: u32) {
    for k in 0..n {
        let f = SensorFrame {
            seq: k,
            time_us: u64::from(k) * 2000,
            fresh: fresh::ALL,
            accel_mps2: [40.0, 0.0, 0.0],
            ..Default::default()
        };
        b.on_sensor_frame(&f, u64::from(k) * 2000);
    }
}

fn encoded(m: &Message) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = encode(m, &mut out).unwrap();
    out[..n].to_vec()
}

#[test]
fn the_stream_decoder_reads_every_vector_back_to_back() {
    let vectors: Vec<_> = protocol::vectors::parse(FRAMES).collect();
    assert!(vectors.len() >= 10, "only {} vectors", vectors.len());
    let mut stream = Vec::new();
    for (_, _, bytes) in &vectors {
        stream.extend_from_slice(bytes);
    }
    let mut d = Decoder::new();
    let mut got = Vec::new();
    d.push_slice(&stream, |r| got.push(r.expect("a golden frame decodes")));
    assert_eq!(got.len(), vectors.len());
    for ((name, want, bytes), got) in vectors.iter().zip(&got) {
        // Compare through the bytes: NaN fields make the messages unequal to themselves.
        assert_eq!(encoded(got), bytes.to_vec(), "{name}");
        assert_eq!(encoded(want), bytes.to_vec(), "{name}");
    }
}

#[test]
fn the_default_board_answers_the_host_hello_with_the_golden_board_hello() {
    let (host, _) = vector("hello_host");
    let (_, board_bytes) = vector("hello_board");
    let mut b = Board::new(BoardConfig::default());
    let reply = b.on_message(&host, 0).expect("a Hello is answered");
    assert_eq!(encoded(&reply), board_bytes);
}

#[test]
fn a_hello_of_another_version_is_refused_but_answered_with_ours() {
    let (extreme, _) = vector("hello_extremes");
    let mut b = Board::new(BoardConfig::default());
    let Message::Hello(h) = extreme else {
        panic!("not a Hello")
    };
    assert!(b.on_hello(&h).is_err());
    match b.on_message(&extreme, 0) {
        Some(Message::Hello(r)) => {
            assert_eq!(r.protocol_version, protocol::PROTOCOL_VERSION);
            assert_eq!(r.role, 1);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn every_sensor_vector_is_answered_with_its_seq_within_the_limit() {
    for mode in [Mode::Neutral, Mode::Sequence, Mode::RateDamping] {
        for (name, m, _) in protocol::vectors::parse(FRAMES) {
            let Message::SensorFrame(f) = m else { continue };
            let mut b = Board::new(BoardConfig {
                mode,
                ..Default::default()
            });
            let Some(Message::FinCommand(c)) = b.on_message(&m, 0) else {
                panic!("{name}: no FinCommand")
            };
            assert_eq!(c.seq, f.seq, "{name}");
            assert!(
                c.fin_rad
                    .iter()
                    .all(|x| x.is_finite() && x.abs() <= b.max_fin_rad()),
                "{name}: {c:?}"
            );
            // The answer survives its own framing.
            let bytes = encoded(&Message::FinCommand(c));
            assert_eq!(protocol::decode(&bytes), Ok(Message::FinCommand(c)));
        }
    }
}

#[test]
fn the_golden_board_heartbeat_is_what_a_damping_board_sends() {
    let (_, want) = vector("heartbeat_board");
    let mut b = Board::new(BoardConfig {
        mode: Mode::RateDamping,
        ..Default::default()
    });
    fly(&mut b, 6000);
    for _ in 0..3 {
        b.note_rejected();
    }
    let hb = b.heartbeat(12_345_000);
    assert_eq!(hb.flags, status::LAUNCHED | status::CLOSED_LOOP);
    assert_eq!(encoded(&Message::Heartbeat(hb)), want);
}

#[test]
fn the_golden_actuator_test_is_answered_with_the_golden_ack_on_the_pad_only() {
    let (test, _) = vector("actuator_test_fin_b_full_travel");
    let (_, accepted) = vector("actuator_test_ack_accepted");
    let mut b = Board::new(BoardConfig::default());
    let Some(ack) = b.on_message(&test, 0) else {
        panic!("no answer")
    };
    assert_eq!(encoded(&ack), accepted);
    // After a launch the board refuses, as the other golden ack says (for fin A).
    let (_, refused) = vector("actuator_test_ack_refused_launched");
    fly(&mut b, 40);
    let Message::ActuatorTest(mut t) = test else {
        unreachable!()
    };
    t.fin = 0;
    let ack = b.on_message(&Message::ActuatorTest(t), 100_000).unwrap();
    assert_eq!(encoded(&ack), refused);
}
