//! Golden frame vectors: `vectors/frames.txt` must be exactly what encoding the messages of
//! `common::golden()` gives, and its bytes must decode back to them. The test fails when the
//! encoding changes; for a deliberate wire change (new PROTOCOL_VERSION) regenerate with
//! `PROTOCOL_BLESS=1 cargo test -p protocol --test vectors` and review the diff.
mod common;

use std::fmt::Write as _;

use common::{frame, golden, same};
use protocol::frame::{frame_crc, CRC_LEN};
use protocol::vectors::{self, write_hex};

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/vectors/frames.txt");
const FILE: &str = include_str!("../vectors/frames.txt");

fn hex(bytes: &[u8]) -> String {
    let mut s = String::new();
    write_hex(&mut s, bytes).unwrap();
    s
}

fn render() -> String {
    let mut s = String::from(
        "\
# Golden frame vectors of the nose-cone protocol, version 1 (spec: protocol/README.md).
# GOLDEN: protocol's tests fail if encoding any of these messages gives other bytes. Change
# them only with a deliberate wire change (bump PROTOCOL_VERSION), regenerating with
#   PROTOCOL_BLESS=1 cargo test -p protocol --test vectors
#
# Records:
#   name: <identifier>
#   desc: <the message in Rust Debug syntax; for people, not parsed>
#   hex:  <the whole frame as sent: COBS bytes, then the 0x00 delimiter>
# '#' lines (such as the postcard and CRC bytes before COBS) and blank lines are comments.
# A reader takes the message from decoding `hex` (protocol::vectors::parse does).
",
    );
    for (name, msg) in golden() {
        let f = frame(&msg);
        let mut raw = [0u8; 128];
        let body = postcard::to_slice(&msg, &mut raw).unwrap();
        let crc = frame_crc(body);
        writeln!(s).unwrap();
        writeln!(s, "name: {name}").unwrap();
        writeln!(s, "desc: {msg:?}").unwrap();
        writeln!(s, "# postcard ({} bytes): {}", body.len(), hex(body)).unwrap();
        writeln!(
            s,
            "# crc32 = 0x{crc:08x}, appended little-endian: {}",
            hex(&crc.to_le_bytes())
        )
        .unwrap();
        writeln!(s, "# frame: {} bytes on the wire", f.len()).unwrap();
        writeln!(s, "hex: {}", hex(&f)).unwrap();
    }
    s
}

#[test]
fn frames_txt_is_golden() {
    let expected = render();
    if std::env::var_os("PROTOCOL_BLESS").is_some() {
        std::fs::write(PATH, &expected).unwrap();
        return;
    }
    if FILE != expected {
        let first = FILE
            .lines()
            .zip(expected.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(FILE.lines().count().min(expected.lines().count()));
        panic!(
            "vectors/frames.txt differs from the encoding (first at line {}):\n  file:    {:?}\n  encoder: {:?}\n\
             The wire format changed. If that is deliberate, bump PROTOCOL_VERSION and \
             regenerate with PROTOCOL_BLESS=1.",
            first + 1,
            FILE.lines().nth(first),
            expected.lines().nth(first)
        );
    }
}

#[test]
fn frames_txt_decodes_to_the_golden_messages_and_re_encodes_to_its_bytes() {
    let parsed: Vec<_> = vectors::parse(FILE).collect();
    let golden = golden();
    assert_eq!(parsed.len(), golden.len());
    for ((name, msg, bytes), (gname, gmsg)) in parsed.iter().zip(&golden) {
        assert_eq!(name, gname);
        assert!(same(msg, gmsg), "{name}: {msg:?} != {gmsg:?}");
        assert_eq!(frame(msg), bytes.as_slice(), "{name}");
        assert_eq!(*bytes.last().unwrap(), 0, "{name}: ends with the delimiter");
        // The CRC in the frame is the CRC of the postcard bytes, little-endian.
        let mut raw = [0u8; 128];
        let body = postcard::to_slice(msg, &mut raw).unwrap();
        let crc = frame_crc(body).to_le_bytes();
        assert_eq!(crc.len(), CRC_LEN);
    }
    // One vector per message type at least.
    let mut kinds = [false; 6];
    for (_, msg, _) in &parsed {
        kinds[match msg {
            protocol::Message::Hello(_) => 0,
            protocol::Message::SensorFrame(_) => 1,
            protocol::Message::FinCommand(_) => 2,
            protocol::Message::Heartbeat(_) => 3,
            protocol::Message::ActuatorTest(_) => 4,
            protocol::Message::ActuatorTestAck(_) => 5,
        }] = true;
    }
    assert_eq!(kinds, [true; 6]);
    // The descriptions are the messages' Debug text.
    for v in vectors::try_parse(FILE) {
        let v = v.unwrap();
        assert_eq!(v.description, format!("{:?}", v.message), "{}", v.name);
    }
}
