//! The two wire protocols behind one interface: postcard (COBS + CRC32 frames of
//! `protocol::Message`) and MAVLink (HIL_SENSOR / HIL_ACTUATOR_CONTROLS / HEARTBEAT /
//! HIL_STATE_QUATERNION, via `protocol::mavlink`).
use super::link_io::{Decoded, Decoder, Encoder};
use super::session::Outgoing;
use protocol::frame::{self, FrameError, MAX_FRAME_LEN};
use protocol::{Heartbeat, Hello, Message};

/// Which protocol a link speaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ProtocolKind {
    Postcard,
    Mavlink,
}

impl ProtocolKind {
    /// `postcard` or `mavlink`, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ProtocolKind::Postcard => "postcard",
            ProtocolKind::Mavlink => "mavlink",
        }
    }
}

/// Postcard encoder.
#[derive(Default)]
pub struct PostcardEncoder;

fn push_frame(msg: &Message, out: &mut Vec<u8>) {
    let mut buf = [0u8; MAX_FRAME_LEN];
    if let Ok(n) = frame::encode(msg, &mut buf) {
        out.extend_from_slice(&buf[..n]);
    }
}

impl Encoder for PostcardEncoder {
    fn hello(&mut self, hello: &Hello, out: &mut Vec<u8>) {
        push_frame(&Message::Hello(*hello), out);
    }
    fn heartbeat(&mut self, uptime_ms: u32, out: &mut Vec<u8>) {
        push_frame(
            &Message::Heartbeat(Heartbeat {
                uptime_ms,
                ..Default::default()
            }),
            out,
        );
    }
    fn encode(&mut self, item: &Outgoing, out: &mut Vec<u8>) {
        match item {
            Outgoing::Frame(f) | Outgoing::Corrupt(f) => push_frame(&Message::SensorFrame(*f), out),
            Outgoing::ActuatorTest(t) => push_frame(&Message::ActuatorTest(*t), out),
            // Ground truth has no postcard message; the dashboard gets it from the log side.
            Outgoing::Truth(_) => {}
        }
    }
}

/// Postcard decoder over the resynchronising stream decoder.
#[derive(Default)]
pub struct PostcardDecoder {
    dec: frame::Decoder,
}

impl Decoder for PostcardDecoder {
    fn decode(&mut self, bytes: &[u8], on: &mut dyn FnMut(Decoded)) {
        self.dec.push_slice(bytes, |r| match r {
            Ok(Message::FinCommand(c)) => on(Decoded::Command(c)),
            Ok(Message::Hello(h)) => on(Decoded::Hello(h)),
            Ok(Message::Heartbeat(h)) => on(Decoded::Heartbeat(h)),
            Ok(Message::ActuatorTestAck(a)) => on(Decoded::TestAck(Ok(a))),
            Ok(Message::SensorFrame(_)) | Ok(Message::ActuatorTest(_)) => on(Decoded::Other),
            Err(FrameError::Crc) | Err(_) => {}
        });
    }
    fn errors(&self) -> (u64, u64) {
        let s = self.dec.stats();
        (
            s.crc_errors,
            s.cobs_errors + s.oversize + s.malformed + s.invalid,
        )
    }
}

/// The encoder/decoder pair of a protocol.
pub fn split(kind: ProtocolKind, max_fin_rad: f32) -> (Box<dyn Encoder>, Box<dyn Decoder>) {
    match kind {
        ProtocolKind::Postcard => (
            Box::new(PostcardEncoder),
            Box::new(PostcardDecoder::default()),
        ),
        ProtocolKind::Mavlink => super::mavcodec::split(max_fin_rad),
    }
}
