//! Framing: postcard serialisation of a [`Message`], a CRC-32 appended, COBS, a `0x00` delimiter.
//!
//! ```text
//! raw   = postcard(Message) ++ crc32_iso_hdlc(postcard(Message)).to_le_bytes()
//! frame = cobs(raw) ++ [0x00]
//! ```
//!
//! `no_std`, no allocation: [`encode`] writes into the caller's slice and [`Decoder`] keeps a
//! fixed buffer of [`MAX_FRAME_LEN`] bytes. Nothing here panics on any input.
//!
//! # Resynchronisation contract
//!
//! The receiver splits the byte stream at every `0x00`. Each *chunk* (the bytes between two
//! delimiters, or between the start of the stream and the first delimiter) is handled on its
//! own:
//!
//! - an empty chunk (two delimiters in a row, or a delimiter first in the stream) yields
//!   nothing, so a sender may put a `0x00` before a frame to flush a half-received one;
//! - a chunk that is exactly `cobs(raw)` of a valid frame yields `Ok(message)`;
//! - every other non-empty chunk yields exactly one `Err` ([`FrameError::Oversize`] as soon as
//!   it outgrows the buffer, the other errors at its delimiter);
//! - an unterminated chunk at the end of the input yields nothing yet.
//!
//! So a valid frame is decoded if and only if it is the first thing in the stream or the byte
//! before it is a `0x00`. Garbage without a delimiter merges with the frame after it (one
//! error, that frame lost); the frame after that decodes: the decoder is back in step within
//! one frame.
use core::fmt;

use crc::{Crc, CRC_32_ISO_HDLC};

use crate::message::{InvalidValue, Message};

/// Largest frame on the wire, delimiter included (both sides size their buffers by it).
///
/// The largest frame of protocol version 1 is 67 bytes (a `SensorFrame` with `u32::MAX`
/// sequence and `u64::MAX` time, see [`LARGEST_V1_FRAME_LEN`]); 96 leaves room for fields a
/// later version may add without changing receive buffers. A chunk longer than
/// `MAX_FRAME_LEN - 1` bytes is rejected as [`FrameError::Oversize`].
pub const MAX_FRAME_LEN: usize = 96;

/// Largest raw frame (postcard bytes + CRC) that fits in [`MAX_FRAME_LEN`] after COBS (one
/// overhead byte below 254 bytes) and the delimiter.
pub const MAX_RAW_LEN: usize = MAX_FRAME_LEN - 2;

/// Bytes of CRC appended to the postcard bytes (little-endian CRC-32/ISO-HDLC).
pub const CRC_LEN: usize = 4;

/// The largest frame any message of this protocol version encodes to, delimiter included.
///
/// postcard worst cases (varint u16 = 3, u32 = 5, u64 = 10 bytes, variant index 1 byte):
/// `SensorFrame` 1 + 5 + 10 + 1 + 11 * 4 = 61 bytes, + 4 CRC = 65, + 1 COBS, + 1 delimiter.
pub const LARGEST_V1_FRAME_LEN: usize = 67;

// The frame CRC, its table built at compile time.
static CRC: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// The frame CRC: CRC-32/ISO-HDLC (zlib's `crc32()`, Ethernet's FCS): poly 0x04C11DB7,
/// init 0xFFFFFFFF, reflected in and out, xorout 0xFFFFFFFF, check("123456789") = 0xCBF43926.
/// A frame appends `frame_crc(postcard_bytes).to_le_bytes()`.
pub fn frame_crc(bytes: &[u8]) -> u32 {
    CRC.checksum(bytes)
}

const _: () = assert!(LARGEST_V1_FRAME_LEN <= MAX_FRAME_LEN);
// COBS adds one byte per 254 input bytes; the arithmetic below relies on a single block.
const _: () = assert!(MAX_RAW_LEN < 254);

/// Why a frame could not be encoded or decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrameError {
    /// [`encode`]: the output slice is too small (it needs at most [`MAX_FRAME_LEN`] bytes).
    BufferTooSmall,
    /// A chunk grew past `MAX_FRAME_LEN - 1` bytes without a delimiter; the rest of it up to
    /// the next `0x00` is discarded.
    Oversize,
    /// Not valid COBS (a code byte points past the end of the chunk, or a `0x00` inside a
    /// frame given to [`decode`]).
    Cobs,
    /// The CRC does not match, or the frame is too short to hold one.
    Crc,
    /// The CRC matches but the bytes are not one `Message` in its canonical encoding: unknown
    /// variant, truncated message, trailing bytes, a varint that is too long for its type or
    /// not in its shortest form. Points at an encoder bug or a version mismatch.
    Malformed,
    /// A canonical message with a field value it may not carry (an actuator test's fin index
    /// out of range, a NaN target, ...: [`Message::check`]). [`encode`] refuses such a
    /// message too.
    Invalid(InvalidValue),
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FrameError::BufferTooSmall => "output buffer too small for the frame",
            FrameError::Oversize => "frame longer than MAX_FRAME_LEN without a delimiter",
            FrameError::Cobs => "invalid COBS encoding",
            FrameError::Crc => "CRC mismatch (or frame too short for a CRC)",
            FrameError::Malformed => "CRC valid but not a protocol message (unknown variant, bad varint or trailing bytes)",
            FrameError::Invalid(v) => return write!(f, "invalid value: {v}"),
        })
    }
}

#[cfg(feature = "std")]
impl std::error::Error for FrameError {}

/// Encodes `msg` as one complete frame (delimiter included) at the start of `out` and returns
/// the number of bytes written. Never allocates; `out` of [`MAX_FRAME_LEN`] bytes always fits.
pub fn encode(msg: &Message, out: &mut [u8]) -> Result<usize, FrameError> {
    msg.check().map_err(FrameError::Invalid)?;
    let mut raw = [0u8; MAX_RAW_LEN];
    let raw_len = postcard::to_slice_crc32(msg, &mut raw, CRC.digest())
        .map_err(|_| FrameError::BufferTooSmall)?
        .len();
    let raw = raw.get(..raw_len).ok_or(FrameError::BufferTooSmall)?;
    let n = cobs_encode(raw, out).ok_or(FrameError::BufferTooSmall)?;
    *out.get_mut(n).ok_or(FrameError::BufferTooSmall)? = 0;
    Ok(n + 1)
}

/// Decodes exactly one frame: its COBS bytes, with or without the final `0x00`.
///
/// Any other `0x00` in `frame` is [`FrameError::Cobs`]; more than `MAX_FRAME_LEN` bytes is
/// [`FrameError::Oversize`]. An empty input (or a lone `0x00`) is [`FrameError::Crc`] (no
/// CRC), unlike the stream [`Decoder`], which skips empty chunks.
pub fn decode(frame: &[u8]) -> Result<Message, FrameError> {
    let body = match frame.split_last() {
        Some((0, body)) => body,
        _ => frame,
    };
    if body.len() > MAX_FRAME_LEN - 1 {
        return Err(FrameError::Oversize);
    }
    if body.contains(&0) {
        return Err(FrameError::Cobs);
    }
    let mut buf = [0u8; MAX_FRAME_LEN - 1];
    let buf = buf.get_mut(..body.len()).ok_or(FrameError::Oversize)?;
    buf.copy_from_slice(body);
    decode_chunk(buf)
}

/// COBS-encodes `src` into `dst` (no delimiter); `None` if `dst` is too short.
///
/// Standard COBS (Cheshire & Baker): each block is a code byte `n` (1..=255) followed by
/// `n - 1` non-zero bytes; a code below 255 stands for a zero after its block, except after
/// the last block.
fn cobs_encode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    let mut code_at = 0;
    let mut out = 1;
    let mut code: u8 = 1;
    for (i, &b) in src.iter().enumerate() {
        if b == 0 {
            *dst.get_mut(code_at)? = code;
            code_at = out;
            out += 1;
            code = 1;
        } else {
            *dst.get_mut(out)? = b;
            out += 1;
            code += 1;
            if code == 0xFF && i + 1 < src.len() {
                *dst.get_mut(code_at)? = code;
                code_at = out;
                out += 1;
                code = 1;
            }
        }
    }
    *dst.get_mut(code_at)? = code;
    Some(out)
}

/// COBS-decodes `buf` (which holds no `0x00`) in place; returns the decoded length.
fn cobs_decode_in_place(buf: &mut [u8]) -> Result<usize, FrameError> {
    let n = buf.len();
    let mut read = 0;
    let mut write = 0;
    while read < n {
        let code = usize::from(buf[read]);
        // A zero code cannot occur in a chunk (the chunk was split at zeros), but a caller of
        // this function might not know that.
        if code == 0 || read + code > n {
            return Err(FrameError::Cobs);
        }
        read += 1;
        // The decoded data never overtakes the encoded data: write < read holds throughout.
        buf.copy_within(read..read + code - 1, write);
        write += code - 1;
        read += code - 1;
        if code < 0xFF && read < n {
            buf[write] = 0;
            write += 1;
        }
    }
    Ok(write)
}

/// Decodes one chunk (COBS bytes, no delimiter) in place.
fn decode_chunk(buf: &mut [u8]) -> Result<Message, FrameError> {
    let n = cobs_decode_in_place(buf)?;
    let raw = &buf[..n];
    if raw.len() < CRC_LEN + 1 {
        return Err(FrameError::Crc);
    }
    let (body, crc) = raw.split_at(raw.len() - CRC_LEN);
    // Check the CRC over everything before it first, so that a corrupted variant index or
    // varint counts as a CRC error, not as a malformed message. The frames accepted are the
    // same as with postcard's `from_bytes_crc32` plus a no-trailing-bytes check.
    let sent = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    if CRC.checksum(body) != sent {
        return Err(FrameError::Crc);
    }
    let msg = match postcard::take_from_bytes::<Message>(body) {
        Ok((msg, [])) => msg,
        _ => return Err(FrameError::Malformed),
    };
    // Only the canonical encoding is accepted (postcard itself would also take overlong
    // varints such as `81 00` for 1): then bytes and messages map one to one, and a peer's
    // encoder bug shows up as `Malformed` instead of passing silently.
    let mut again = [0u8; MAX_RAW_LEN];
    match postcard::to_slice(&msg, &mut again) {
        Ok(canonical) if *canonical == *body => {}
        _ => return Err(FrameError::Malformed),
    }
    msg.check().map_err(FrameError::Invalid)?;
    Ok(msg)
}

/// Counters of a [`Decoder`]: every chunk lands in exactly one of the first six.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Frames decoded.
    pub frames_ok: u64,
    /// Chunks whose CRC did not match (or too short to hold one).
    pub crc_errors: u64,
    /// Chunks that were not valid COBS.
    pub cobs_errors: u64,
    /// Chunks longer than `MAX_FRAME_LEN - 1` (counted once each).
    pub oversize: u64,
    /// Chunks with a valid CRC that were not a `Message`.
    pub malformed: u64,
    /// Canonical messages with a value out of range ([`FrameError::Invalid`]).
    pub invalid: u64,
    /// Every byte pushed, delimiters included.
    pub bytes: u64,
}

impl DecoderStats {
    /// All rejected chunks (what the board reports as `Heartbeat::frames_rejected`).
    pub fn errors(&self) -> u64 {
        self.crc_errors + self.cobs_errors + self.oversize + self.malformed + self.invalid
    }
}

/// Streaming, resynchronising frame decoder with a fixed buffer (see the module docs for the
/// contract). `push` is O(1) per byte except at a delimiter, where the chunk is decoded.
#[derive(Clone, Debug)]
pub struct Decoder {
    buf: [u8; MAX_FRAME_LEN - 1],
    len: usize,
    /// The current chunk overflowed and was reported; drop bytes until the next `0x00`.
    discarding: bool,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    pub const fn new() -> Self {
        Decoder {
            buf: [0; MAX_FRAME_LEN - 1],
            len: 0,
            discarding: false,
            stats: DecoderStats {
                frames_ok: 0,
                crc_errors: 0,
                cobs_errors: 0,
                oversize: 0,
                malformed: 0,
                invalid: 0,
                bytes: 0,
            },
        }
    }

    /// Feeds one byte; returns a result when it completes (or overflows) a chunk.
    pub fn push(&mut self, byte: u8) -> Option<Result<Message, FrameError>> {
        self.stats.bytes += 1;
        if byte == 0 {
            let len = core::mem::replace(&mut self.len, 0);
            if core::mem::replace(&mut self.discarding, false) || len == 0 {
                return None;
            }
            let result = decode_chunk(&mut self.buf[..len]);
            match result {
                Ok(_) => self.stats.frames_ok += 1,
                Err(FrameError::Cobs) => self.stats.cobs_errors += 1,
                Err(FrameError::Crc) => self.stats.crc_errors += 1,
                Err(FrameError::Invalid(_)) => self.stats.invalid += 1,
                Err(_) => self.stats.malformed += 1,
            }
            return Some(result);
        }
        if self.discarding {
            return None;
        }
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = byte;
                self.len += 1;
                None
            }
            None => {
                self.len = 0;
                self.discarding = true;
                self.stats.oversize += 1;
                Some(Err(FrameError::Oversize))
            }
        }
    }

    /// Feeds a slice, calling `on_msg` for every result in stream order.
    pub fn push_slice(
        &mut self,
        bytes: &[u8],
        mut on_msg: impl FnMut(Result<Message, FrameError>),
    ) {
        for &b in bytes {
            if let Some(r) = self.push(b) {
                on_msg(r);
            }
        }
    }

    /// Drops a partly received chunk (for example after reopening the link); keeps the stats.
    pub fn reset(&mut self) {
        self.len = 0;
        self.discarding = false;
    }

    /// Bytes of the current, unterminated chunk held (0 while discarding an oversize one).
    pub fn pending(&self) -> usize {
        self.len
    }

    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::*;

    fn frame(msg: &Message) -> ([u8; MAX_FRAME_LEN], usize) {
        let mut out = [0u8; MAX_FRAME_LEN];
        let n = encode(msg, &mut out).unwrap();
        (out, n)
    }

    #[test]
    fn crc_is_iso_hdlc() {
        assert_eq!(CRC.checksum(b"123456789"), 0xCBF4_3926);
        assert_eq!(frame_crc(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn cobs_matches_the_published_examples() {
        // Wikipedia's COBS examples (without the delimiter).
        let cases: &[(&[u8], &[u8])] = &[
            (&[0x00], &[0x01, 0x01]),
            (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
            (&[0x00, 0x11, 0x00], &[0x01, 0x02, 0x11, 0x01]),
            (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
            (&[0x11, 0x22, 0x33, 0x44], &[0x05, 0x11, 0x22, 0x33, 0x44]),
            (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
            (&[], &[0x01]),
        ];
        for (raw, enc) in cases {
            let mut out = [0u8; 16];
            let n = cobs_encode(raw, &mut out).unwrap();
            assert_eq!(&out[..n], *enc, "encode {raw:02x?}");
            let mut buf = [0u8; 16];
            buf[..enc.len()].copy_from_slice(enc);
            let m = cobs_decode_in_place(&mut buf[..enc.len()]).unwrap();
            assert_eq!(&buf[..m], *raw, "decode {enc:02x?}");
        }
    }

    #[test]
    fn cobs_handles_254_byte_runs() {
        // Not reachable by protocol frames (< 254 bytes) but the codec is complete COBS.
        let mut raw = [0u8; 300];
        for (i, b) in raw.iter_mut().enumerate() {
            *b = (i % 255) as u8 + 1;
        }
        for len in [253usize, 254, 255, 300] {
            let mut enc = [0u8; 310];
            let n = cobs_encode(&raw[..len], &mut enc).unwrap();
            assert!(!enc[..n].contains(&0));
            let m = cobs_decode_in_place(&mut enc[..n]).unwrap();
            assert_eq!(&enc[..m], &raw[..len]);
        }
        // 254 non-zero bytes: FF + data, no trailing code byte.
        let mut enc = [0u8; 310];
        assert_eq!(cobs_encode(&raw[..254], &mut enc), Some(255));
        assert_eq!(enc[0], 0xFF);
    }

    #[test]
    fn encode_reports_a_short_buffer_and_never_writes_past_it() {
        let msg = Message::FinCommand(FinCommand::default());
        let (_, n) = frame(&msg);
        for len in 0..n {
            let mut out = [0xAAu8; MAX_FRAME_LEN];
            assert_eq!(
                encode(&msg, &mut out[..len]),
                Err(FrameError::BufferTooSmall)
            );
            assert!(out[len..].iter().all(|&b| b == 0xAA));
        }
        let mut out = [0u8; MAX_FRAME_LEN];
        assert_eq!(encode(&msg, &mut out[..n]), Ok(n));
    }

    #[test]
    fn decode_one_frame_with_or_without_delimiter() {
        let msg = Message::Heartbeat(Heartbeat {
            uptime_ms: 1234,
            flags: 3,
            mode: 2,
            frames_received: 10,
            frames_rejected: 1,
        });
        let (f, n) = frame(&msg);
        assert_eq!(decode(&f[..n]), Ok(msg));
        assert_eq!(decode(&f[..n - 1]), Ok(msg));
        let mut two = [0u8; 2 * MAX_FRAME_LEN];
        two[..n].copy_from_slice(&f[..n]);
        two[n..2 * n].copy_from_slice(&f[..n]);
        assert_eq!(decode(&two[..2 * n]), Err(FrameError::Cobs));
        assert_eq!(decode(&[]), Err(FrameError::Crc));
        assert_eq!(decode(&[0]), Err(FrameError::Crc));
        assert_eq!(decode(&[1u8; 200]), Err(FrameError::Oversize));
    }

    #[test]
    fn decoder_counts_every_class() {
        let mut d = Decoder::new();
        // No zero in its postcard bytes: COBS has a single code byte, at index 0.
        let msg = Message::Heartbeat(Heartbeat {
            uptime_ms: 1234,
            flags: 1,
            mode: 2,
            frames_received: 3,
            frames_rejected: 4,
        });
        let (f, n) = frame(&msg);
        let mut results = [None; 8];
        let mut k = 0;
        let mut record = |r: Result<Message, FrameError>| {
            results[k] = Some(r);
            k += 1;
        };
        d.push_slice(&f[..n], &mut record); // ok
        d.push_slice(&[0x05, 0x01, 0x00], &mut record); // code 5 points past the end: COBS
        d.push_slice(&[0x03, 0x11, 0x22, 0x00], &mut record); // too short: CRC
        let mut bad = f;
        bad[2] ^= 0x40; // a data byte (not a code byte, not turned into 0)
        assert_ne!(bad[2], 0);
        d.push_slice(&bad[..n], &mut record); // CRC
        d.push_slice(&[0x07; 150], &mut record); // oversize, reported once
        d.push_slice(&[0x00, 0x00], &mut record); // end of the oversize chunk, then empty
                                                  // A valid CRC over an unknown variant index (7) is malformed.
        let body = [7u8, 1, 2, 3];
        let crc = CRC.checksum(&body).to_le_bytes();
        let raw = [
            body[0], body[1], body[2], body[3], crc[0], crc[1], crc[2], crc[3],
        ];
        let mut enc = [0u8; 16];
        let m = cobs_encode(&raw, &mut enc).unwrap();
        d.push_slice(&enc[..m], &mut record);
        d.push_slice(&[0], &mut record);
        assert_eq!(k, 6);
        assert_eq!(results[0], Some(Ok(msg)));
        assert_eq!(results[1], Some(Err(FrameError::Cobs)));
        assert_eq!(results[2], Some(Err(FrameError::Crc)));
        assert_eq!(results[3], Some(Err(FrameError::Crc)));
        assert_eq!(results[4], Some(Err(FrameError::Oversize)));
        assert_eq!(results[5], Some(Err(FrameError::Malformed)));
        let s = *d.stats();
        assert_eq!(
            (
                s.frames_ok,
                s.cobs_errors,
                s.crc_errors,
                s.oversize,
                s.malformed
            ),
            (1, 1, 2, 1, 1)
        );
        assert_eq!(s.errors(), 5);
        assert_eq!(s.bytes as usize, n + 3 + 4 + n + 150 + 2 + m + 1);
    }

    #[test]
    fn trailing_bytes_after_a_message_are_malformed() {
        let msg = Message::FinCommand(FinCommand::default());
        let mut raw = [0u8; MAX_RAW_LEN];
        let len = postcard::to_slice(&msg, &mut raw).unwrap().len();
        raw[len] = 0x55; // one byte more than the message, covered by the CRC
        let crc = CRC.checksum(&raw[..len + 1]).to_le_bytes();
        raw[len + 1..len + 5].copy_from_slice(&crc);
        let mut enc = [0u8; MAX_FRAME_LEN];
        let m = cobs_encode(&raw[..len + 5], &mut enc).unwrap();
        assert_eq!(decode(&enc[..m]), Err(FrameError::Malformed));
    }

    /// COBS-encodes `body ++ crc(body)`: a frame with a valid CRC around arbitrary bytes.
    fn with_crc(body: &[u8]) -> ([u8; MAX_FRAME_LEN], usize) {
        let mut raw = [0u8; MAX_RAW_LEN];
        raw[..body.len()].copy_from_slice(body);
        let crc = CRC.checksum(body).to_le_bytes();
        raw[body.len()..body.len() + 4].copy_from_slice(&crc);
        let mut enc = [0u8; MAX_FRAME_LEN];
        let m = cobs_encode(&raw[..body.len() + 4], &mut enc).unwrap();
        (enc, m)
    }

    #[test]
    fn only_canonical_varints_are_accepted() {
        // Heartbeat { uptime_ms: 1, .. } is 03 01 00 00 00 00.
        let (f, n) = with_crc(&[3, 1, 0, 0, 0, 0]);
        assert!(decode(&f[..n]).is_ok());
        // The same value as an overlong varint (81 00): postcard reads 1, we refuse it.
        let (f, n) = with_crc(&[3, 0x81, 0x00, 0, 0, 0, 0]);
        assert_eq!(decode(&f[..n]), Err(FrameError::Malformed));
        // A u32 varint longer than 5 bytes, and a fifth byte above 0x0F.
        let (f, n) = with_crc(&[3, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x01, 0, 0, 0, 0]);
        assert_eq!(decode(&f[..n]), Err(FrameError::Malformed));
        let (f, n) = with_crc(&[3, 0xFF, 0xFF, 0xFF, 0xFF, 0x1F, 0, 0, 0, 0]);
        assert_eq!(decode(&f[..n]), Err(FrameError::Malformed));
        // Truncated: a valid CRC around a message that stops early.
        let (f, n) = with_crc(&[3, 1, 0]);
        assert_eq!(decode(&f[..n]), Err(FrameError::Malformed));
    }

    #[test]
    fn reset_drops_a_partial_chunk() {
        let msg = Message::Heartbeat(Heartbeat::default());
        let (f, n) = frame(&msg);
        let mut d = Decoder::new();
        d.push_slice(&[9, 9, 9], |_| panic!("no result yet"));
        assert_eq!(d.pending(), 3);
        d.reset();
        let mut got = None;
        d.push_slice(&f[..n], |r| got = Some(r));
        assert_eq!(got, Some(Ok(msg)));
    }
}
