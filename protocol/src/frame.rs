//! Framing: `COBS(version | seq | postcard(message) | CRC-32) 0x00`.
//!
//! The raw frame, before COBS, is
//!
//! | bytes | what |
//! |---|---|
//! | 1 | protocol version ([`crate::PROTOCOL_VERSION`]) |
//! | 2 | sequence number, little-endian `u16` |
//! | n | postcard encoding of the message; its first byte is the *kind* (variant index) |
//! | 4 | CRC-32/ISO-HDLC of all the bytes before it, little-endian |
//!
//! That is COBS-encoded and followed by a single `0x00` delimiter. A frame
//! on the wire is at most [`MAX_FRAME_LEN`] bytes, delimiter included. Empty
//! frames (`0x00 0x00`) are ignored, so a sender may start with a `0x00` to
//! flush a receiver that saw line noise.

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::message::Kinds;
use crate::segment::CRC32;
use crate::PROTOCOL_VERSION;

/// Most bytes of one frame on the wire, the `0x00` delimiter included: the
/// COBS encoding of a [`MAX_RAW_LEN`]-byte raw frame (one code byte more)
/// and the delimiter.
pub const MAX_FRAME_LEN: usize = MAX_ENCODED_LEN + 1;

/// Most COBS-encoded bytes between two delimiters. A receiver that collects
/// more drops everything up to the next `0x00`.
pub const MAX_ENCODED_LEN: usize = 253;

/// Most bytes of a raw frame (header + payload + CRC) before COBS.
pub const MAX_RAW_LEN: usize = 252;

/// Bytes of the header: version and sequence number.
pub const HEADER_LEN: usize = 3;

/// Bytes of the CRC trailer.
pub const CRC_LEN: usize = 4;

/// Most bytes of a postcard payload.
pub const MAX_PAYLOAD_LEN: usize = MAX_RAW_LEN - HEADER_LEN - CRC_LEN;

// A raw frame of MAX_RAW_LEN bytes COBS-encodes into at most
// MAX_ENCODED_LEN bytes, and no fewer bytes would hold every such frame.
const _: () = assert!(cobs::max_encoding_length(MAX_RAW_LEN) == MAX_ENCODED_LEN);

/// A decoded frame: the sequence number and the message.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame<M> {
    /// The frame's sequence number.
    pub seq: u16,
    /// The message.
    pub message: M,
}

/// Why a frame could not be encoded or was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameError {
    /// More than [`MAX_ENCODED_LEN`] bytes before a delimiter, or a frame
    /// that decodes to more than [`MAX_RAW_LEN`] bytes (received), or a
    /// message too large for one frame (sent). The receiver drops
    /// everything up to the next `0x00`.
    Oversize,
    /// The bytes between two delimiters are not valid COBS.
    Cobs,
    /// Too short to hold a header, a kind byte and a CRC.
    TooShort,
    /// The CRC does not match: the frame was damaged.
    Crc,
    /// The CRC is right but the frame is of another protocol version. The
    /// header layout is the same in every version, so the sequence number
    /// can still be answered.
    VersionMismatch {
        /// The version the frame carries.
        version: u8,
        /// The frame's sequence number.
        seq: u16,
        /// The payload when it is one byte: the kind of a message without
        /// fields. An emergency stop is that byte in every version
        /// ([`crate::HostMessage::EMERGENCY_STOP_KIND`]), so a device can
        /// execute one from a host of any version.
        lone_byte: Option<u8>,
    },
    /// The CRC is right but the payload's kind is not one this side knows.
    UnknownMessage {
        /// The frame's sequence number.
        seq: u16,
    },
    /// The CRC is right and the kind is known, but the payload is not that
    /// message: truncated, a field that does not decode, or bytes left over.
    MalformedMessage {
        /// The frame's sequence number.
        seq: u16,
    },
    /// The output buffer given to [`encode`] is too small.
    BufferTooSmall,
}

impl FrameError {
    /// The sequence number of an intact frame that was still refused, so the
    /// receiver can answer it; `None` for a damaged frame.
    pub fn seq(&self) -> Option<u16> {
        match *self {
            FrameError::VersionMismatch { seq, .. }
            | FrameError::UnknownMessage { seq }
            | FrameError::MalformedMessage { seq } => Some(seq),
            _ => None,
        }
    }
}

/// Encodes `message` with sequence number `seq` into `out` (which should be
/// [`MAX_FRAME_LEN`] bytes) and returns the number of bytes written,
/// delimiter included.
pub fn encode<M: Serialize>(seq: u16, message: &M, out: &mut [u8]) -> Result<usize, FrameError> {
    encode_versioned(PROTOCOL_VERSION, seq, message, out)
}

/// Like [`encode`] with an explicit protocol version in the header; for
/// tests of peers that speak another version.
pub fn encode_versioned<M: Serialize>(
    version: u8,
    seq: u16,
    message: &M,
    out: &mut [u8],
) -> Result<usize, FrameError> {
    let mut raw = [0u8; MAX_RAW_LEN];
    raw[0] = version;
    raw[1..HEADER_LEN].copy_from_slice(&seq.to_le_bytes());
    let payload_len = postcard::to_slice(message, &mut raw[HEADER_LEN..MAX_RAW_LEN - CRC_LEN])
        .map_err(|_| FrameError::Oversize)?
        .len();
    // The payload ends at least CRC_LEN bytes before the buffer does, so
    // neither range can fail; `Oversize` stands for that impossible case.
    let body_len = HEADER_LEN + payload_len;
    let body = raw.get(..body_len).ok_or(FrameError::Oversize)?;
    let crc = CRC32.checksum(body).to_le_bytes();
    let trailer = raw
        .get_mut(body_len..body_len + CRC_LEN)
        .ok_or(FrameError::Oversize)?;
    trailer.copy_from_slice(&crc);
    encode_raw(
        raw.get(..body_len + CRC_LEN).ok_or(FrameError::Oversize)?,
        out,
    )
}

/// COBS-encodes an already built raw frame and appends the delimiter.
fn encode_raw(raw: &[u8], out: &mut [u8]) -> Result<usize, FrameError> {
    let n = cobs::try_encode(raw, out).map_err(|_| FrameError::BufferTooSmall)?;
    let slot = out.get_mut(n).ok_or(FrameError::BufferTooSmall)?;
    *slot = 0;
    Ok(n + 1)
}

/// Decodes one raw frame (the bytes between two delimiters, COBS-decoded).
pub fn decode_raw<M: DeserializeOwned + Kinds>(raw: &[u8]) -> Result<Frame<M>, FrameError> {
    if raw.len() < HEADER_LEN + 1 + CRC_LEN {
        return Err(FrameError::TooShort);
    }
    let Some((body, crc_bytes)) = raw.split_last_chunk::<CRC_LEN>() else {
        return Err(FrameError::TooShort);
    };
    if CRC32.checksum(body) != u32::from_le_bytes(*crc_bytes) {
        return Err(FrameError::Crc);
    }
    let Some((&[version, seq_lo, seq_hi], payload)) = body.split_first_chunk::<HEADER_LEN>() else {
        return Err(FrameError::TooShort);
    };
    let seq = u16::from_le_bytes([seq_lo, seq_hi]);
    if version != PROTOCOL_VERSION {
        let lone_byte = match payload {
            &[byte] => Some(byte),
            _ => None,
        };
        return Err(FrameError::VersionMismatch {
            version,
            seq,
            lone_byte,
        });
    }
    match postcard::take_from_bytes::<M>(payload) {
        Ok((message, [])) => Ok(Frame { seq, message }),
        Ok(_) => Err(FrameError::MalformedMessage { seq }),
        Err(_) => Err(not_decoded::<M>(payload, seq)),
    }
}

/// Why an intact payload did not decode: its kind (the leading varint) is
/// not one of `M`'s, or it is and the fields after it are wrong.
fn not_decoded<M: Kinds>(payload: &[u8], seq: u16) -> FrameError {
    match postcard::take_from_bytes::<u32>(payload) {
        Ok((kind, _)) if kind < M::KINDS => FrameError::MalformedMessage { seq },
        _ => FrameError::UnknownMessage { seq },
    }
}

/// A byte-at-a-time frame decoder with a fixed buffer.
///
/// Bytes are collected up to the next `0x00`; only then is the frame
/// COBS-decoded, CRC-checked and parsed, so a message is never returned from
/// part of a frame. After any error, including an overflow, everything up to
/// the next `0x00` is discarded and decoding starts afresh there.
#[derive(Clone)]
pub struct Decoder {
    buf: [u8; MAX_ENCODED_LEN],
    len: usize,
    overflowed: bool,
}

impl Decoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        Decoder {
            buf: [0; MAX_ENCODED_LEN],
            len: 0,
            overflowed: false,
        }
    }

    /// Drops any partial frame; the next byte starts a new one.
    pub fn reset(&mut self) {
        self.len = 0;
        self.overflowed = false;
    }

    /// Feeds one byte. Returns `Some` when a delimiter ends a non-empty frame:
    /// the message, or why the frame was rejected.
    pub fn push<M: DeserializeOwned + Kinds>(
        &mut self,
        byte: u8,
    ) -> Option<Result<Frame<M>, FrameError>> {
        if byte != 0 {
            if self.overflowed {
                return None;
            }
            match self.buf.get_mut(self.len) {
                Some(slot) => {
                    *slot = byte;
                    self.len += 1;
                }
                None => self.overflowed = true,
            }
            return None;
        }
        let (len, overflowed) = (self.len, self.overflowed);
        self.reset();
        if overflowed {
            return Some(Err(FrameError::Oversize));
        }
        if len == 0 {
            return None;
        }
        let mut raw = [0u8; MAX_FRAME_LEN];
        // `len` never passes the buffer (`push` stops at its end), and COBS
        // never decodes to more bytes than it was given.
        let Some(encoded) = self.buf.get(..len) else {
            return Some(Err(FrameError::Oversize));
        };
        let result = match cobs::decode(encoded, &mut raw) {
            Ok(n) if n <= MAX_RAW_LEN => match raw.get(..n) {
                Some(decoded) => decode_raw(decoded),
                None => Err(FrameError::Oversize),
            },
            Ok(_) => Err(FrameError::Oversize),
            Err(_) => Err(FrameError::Cobs),
        };
        Some(result)
    }
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::HostMessage;

    type Decoded = Option<Result<Frame<HostMessage>, FrameError>>;

    fn decode_all(bytes: &[u8]) -> ([Decoded; 4], usize) {
        let mut d = Decoder::new();
        let mut out: [Decoded; 4] = Default::default();
        let mut n = 0;
        for &b in bytes {
            if let Some(r) = d.push(b) {
                if n < out.len() {
                    out[n] = Some(r);
                }
                n += 1;
            }
        }
        (out, n)
    }

    #[test]
    fn round_trip_and_empty_frames_ignored() {
        let mut wire = [0u8; MAX_FRAME_LEN + 1];
        wire[0] = 0;
        let n = encode(513, &HostMessage::Heartbeat, &mut wire[1..]).unwrap();
        let (out, count) = decode_all(&wire[..n + 1]);
        assert_eq!(count, 1);
        assert_eq!(
            out[0],
            Some(Ok(Frame {
                seq: 513,
                message: HostMessage::Heartbeat
            }))
        );
    }

    #[test]
    fn a_whole_frame_without_its_delimiter_is_decoded_by_a_flushing_zero() {
        // Found by cargo-fuzz (frame_decoder): junk, a delimiter, then the
        // protocol document's GetStatus example (of the current version)
        // without its delimiter. The lone
        // 0x00 a host sends to flush a partial frame completes that one: it
        // is intact, so it is decoded, and the next frame after it too.
        let input = [
            0x0b, 0x60, 0x3e, 0xc2, 0x0b, 0x00, 0x03, 0x05, 0x0c, 0x06, 0x0a, 0x54, 0x3f, 0x55,
            0xff,
        ];
        let mut wire = [0u8; MAX_FRAME_LEN + 1];
        let n = encode(7, &HostMessage::Ping, &mut wire[1..]).unwrap();
        let mut all = [0u8; 64];
        all[..input.len()].copy_from_slice(&input);
        all[input.len()..input.len() + n + 1].copy_from_slice(&wire[..n + 1]);
        let (out, count) = decode_all(&all[..input.len() + n + 1]);
        assert_eq!(count, 3);
        assert!(matches!(out[0], Some(Err(_))));
        assert_eq!(
            out[1],
            Some(Ok(Frame {
                seq: 12,
                message: HostMessage::GetStatus
            }))
        );
        assert_eq!(
            out[2],
            Some(Ok(Frame {
                seq: 7,
                message: HostMessage::Ping
            }))
        );
    }

    #[test]
    fn overflow_discards_to_the_next_delimiter_then_recovers() {
        let mut bytes = [0x55u8; MAX_FRAME_LEN + 40];
        let mut frame = [0u8; MAX_FRAME_LEN];
        let n = encode(9, &HostMessage::Ping, &mut frame).unwrap();
        // A valid frame's tail inside the overflowing junk must not be accepted.
        bytes[MAX_FRAME_LEN + 10..MAX_FRAME_LEN + 10 + n - 1].copy_from_slice(&frame[..n - 1]);
        let junk_end = bytes.len() - 1;
        bytes[junk_end] = 0;
        let mut all = [0u8; MAX_FRAME_LEN * 2 + 40];
        all[..bytes.len()].copy_from_slice(&bytes);
        all[bytes.len()..bytes.len() + n].copy_from_slice(&frame[..n]);
        let (out, count) = decode_all(&all[..bytes.len() + n]);
        assert_eq!(count, 2);
        assert_eq!(out[0], Some(Err(FrameError::Oversize)));
        assert_eq!(
            out[1],
            Some(Ok(Frame {
                seq: 9,
                message: HostMessage::Ping
            }))
        );
    }

    #[test]
    fn other_version_is_reported_with_its_seq() {
        let mut wire = [0u8; MAX_FRAME_LEN];
        let other = PROTOCOL_VERSION.wrapping_add(1);
        let n = encode_versioned(other, 77, &HostMessage::Ping, &mut wire).unwrap();
        let (out, _) = decode_all(&wire[..n]);
        assert_eq!(
            out[0],
            Some(Err(FrameError::VersionMismatch {
                version: other,
                seq: 77,
                lone_byte: Some(1),
            }))
        );
        let n = encode_versioned(other, 78, &HostMessage::Hello { version: 3 }, &mut wire).unwrap();
        let (out, _) = decode_all(&wire[..n]);
        assert_eq!(
            out[0],
            Some(Err(FrameError::VersionMismatch {
                version: other,
                seq: 78,
                lone_byte: None,
            }))
        );
    }

    #[test]
    fn an_emergency_stop_is_the_same_lone_byte_in_every_version() {
        let mut wire = [0u8; MAX_FRAME_LEN];
        for version in [1, 2, 3, PROTOCOL_VERSION.wrapping_add(1), 0xFF] {
            let n = encode_versioned(version, 9, &HostMessage::EmergencyStop, &mut wire).unwrap();
            let (out, _) = decode_all(&wire[..n]);
            assert_eq!(
                out[0],
                Some(Err(FrameError::VersionMismatch {
                    version,
                    seq: 9,
                    lone_byte: Some(HostMessage::EMERGENCY_STOP_KIND),
                }))
            );
        }
    }

    #[test]
    fn trailing_bytes_are_rejected() {
        // Build a raw frame whose payload has one byte too many.
        let mut raw = [0u8; 16];
        raw[0] = PROTOCOL_VERSION;
        raw[1] = 5;
        raw[3] = 1; // Ping
        raw[4] = 0xAA; // junk after the message
        let crc = CRC32.checksum(&raw[..5]);
        raw[5..9].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            decode_raw::<HostMessage>(&raw[..9]),
            Err(FrameError::MalformedMessage { seq: 5 })
        );
    }

    /// A raw frame: `version | seq | payload | CRC`, the CRC right.
    fn raw_frame(payload: &[u8], out: &mut [u8]) -> usize {
        let n = HEADER_LEN + payload.len();
        out[0] = PROTOCOL_VERSION;
        out[1..3].copy_from_slice(&9u16.to_le_bytes());
        out[HEADER_LEN..n].copy_from_slice(payload);
        let crc = CRC32.checksum(&out[..n]);
        out[n..n + CRC_LEN].copy_from_slice(&crc.to_le_bytes());
        n + CRC_LEN
    }

    #[test]
    fn frames_shorter_than_eight_bytes_are_too_short_even_with_a_right_crc() {
        let mut raw = [0u8; 16];
        // 8 bytes: the shortest frame, a one-byte message.
        let n = raw_frame(&[1], &mut raw);
        assert_eq!(n, 8);
        assert_eq!(
            decode_raw::<HostMessage>(&raw[..n]),
            Ok(Frame {
                seq: 9,
                message: HostMessage::Ping
            })
        );
        // 7 bytes: a header and a CRC, no message.
        let n = raw_frame(&[], &mut raw);
        assert_eq!(
            decode_raw::<HostMessage>(&raw[..n]),
            Err(FrameError::TooShort)
        );
        // 6 and fewer: not even a header. The last four bytes are made the
        // CRC of those before them, so only the length can refuse them.
        for len in 0..=6usize {
            let mut short = [PROTOCOL_VERSION, 9, 0, 0, 0, 0];
            let body = len.saturating_sub(CRC_LEN);
            if len >= CRC_LEN {
                let crc = CRC32.checksum(&short[..body]).to_le_bytes();
                short[body..len].copy_from_slice(&crc);
            }
            assert_eq!(
                decode_raw::<HostMessage>(&short[..len]),
                Err(FrameError::TooShort),
                "{len} bytes"
            );
        }
    }

    #[test]
    fn decoded_frames_past_the_raw_limit_are_oversize() {
        // A Ping with junk after it, the CRC right: at the limit (252 raw
        // bytes, 253 encoded) it is an intact frame with bytes left over;
        // past it (254 encoded bytes and more) it is refused whole as
        // oversize.
        for len in [MAX_RAW_LEN - 1, MAX_RAW_LEN, 253, 254, 255] {
            let mut payload = [0xAAu8; 255];
            payload[0] = 1;
            let mut raw = [0u8; 300];
            let n = raw_frame(&payload[..len - HEADER_LEN - CRC_LEN], &mut raw);
            assert_eq!(n, len);
            let mut wire = [0u8; 300];
            let m = cobs::encode(&raw[..n], &mut wire);
            assert_eq!(m <= MAX_ENCODED_LEN, len <= MAX_RAW_LEN, "{len}: {m}");
            wire[m] = 0;
            let (out, count) = decode_all(&wire[..m + 1]);
            assert_eq!(count, 1);
            let expect = if len <= MAX_RAW_LEN {
                Err(FrameError::MalformedMessage { seq: 9 })
            } else {
                Err(FrameError::Oversize)
            };
            assert_eq!(out[0], Some(expect), "{len} bytes");
        }
    }

    #[test]
    fn a_known_kind_that_does_not_decode_is_malformed_an_unknown_kind_unknown() {
        let mut raw = [0u8; 32];
        let cases: [(&[u8], FrameError); 6] = [
            // Hello without its version byte: truncated.
            (&[0], FrameError::MalformedMessage { seq: 9 }),
            // Subscribe whose varint rate never ends.
            (&[11, 0x80], FrameError::MalformedMessage { seq: 9 }),
            // Run with a start kind that does not exist.
            (&[6, 7, 9], FrameError::MalformedMessage { seq: 9 }),
            // Ping with a byte left over.
            (&[1, 0], FrameError::MalformedMessage { seq: 9 }),
            // Kinds past the last message, one byte and as a long varint.
            (&[13], FrameError::UnknownMessage { seq: 9 }),
            (&[0xC8, 0x01], FrameError::UnknownMessage { seq: 9 }),
        ];
        for (payload, expect) in cases {
            let n = raw_frame(payload, &mut raw);
            assert_eq!(
                decode_raw::<HostMessage>(&raw[..n]),
                Err(expect),
                "{payload:02x?}"
            );
        }
        // A kind whose varint does not end is no kind at all.
        let n = raw_frame(&[0x80], &mut raw);
        assert_eq!(
            decode_raw::<HostMessage>(&raw[..n]),
            Err(FrameError::UnknownMessage { seq: 9 })
        );
    }

    /// Bytes that postcard writes as a varint length and the bytes.
    struct Bytes<'a>(&'a [u8]);

    impl serde::Serialize for Bytes<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_bytes(self.0)
        }
    }

    #[test]
    fn the_largest_payload_fits_one_frame_and_one_byte_more_does_not() {
        let data = [0x11u8; 300];
        // 243 bytes and their two-byte length: MAX_PAYLOAD_LEN, 245.
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = encode(3, &Bytes(&data[..243]), &mut wire).unwrap();
        let mut raw = [0u8; MAX_FRAME_LEN];
        let m = cobs::decode(&wire[..n - 1], &mut raw).unwrap();
        assert_eq!(m, MAX_RAW_LEN);
        assert_eq!(m - HEADER_LEN - CRC_LEN, MAX_PAYLOAD_LEN);
        assert_eq!(
            CRC32.checksum(&raw[..m - CRC_LEN]).to_le_bytes(),
            raw[m - CRC_LEN..m]
        );
        assert_eq!(wire[n - 1], 0);
        assert_eq!(
            encode(3, &Bytes(&data[..244]), &mut wire),
            Err(FrameError::Oversize)
        );
        // An output buffer too small for the encoded frame is refused.
        let mut small = [0u8; 8];
        assert_eq!(
            encode(3, &HostMessage::Ping, &mut small),
            Err(FrameError::BufferTooSmall)
        );
        let mut exact = [0u8; 10];
        assert_eq!(encode(3, &HostMessage::Ping, &mut exact), Ok(10));
    }
}
