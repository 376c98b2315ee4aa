//! The Kobuki serial framing (KOBUKI.md "Framing"): `AA 55 | length | payload | checksum`,
//! where the payload is a run of sub-payloads `id | len | data` and the checksum is the XOR of
//! the length byte and every payload byte.
//!
//! Both directions use the same framing: the host sends commands in it and the base answers
//! with feedback every 20 ms. The parser here is incremental because a serial port hands over
//! whatever bytes have arrived, cut anywhere, and because the line carries garbage (a port
//! opened mid-frame, a glitch on the cable): it must find the next good frame whatever came
//! before and never panic, so that the robot's control loop (paper section 4) keeps its feedback.

use core::fmt;

/// The two bytes that open every frame.
pub const HEADER: [u8; 2] = [0xAA, 0x55];

/// The longest payload a frame can carry: its length is one byte.
pub const MAX_PAYLOAD_LEN: usize = u8::MAX as usize;

/// Bytes a frame adds around its payload: two header bytes, the length and the checksum.
pub const FRAME_OVERHEAD: usize = 4;

/// The checksum of a frame with `payload`: the XOR of the length byte and every payload byte.
/// For a payload longer than [`MAX_PAYLOAD_LEN`] the length byte is the low byte of its length
/// ([`encode_frame`] refuses such payloads).
pub fn checksum(payload: &[u8]) -> u8 {
    payload.iter().fold(payload.len() as u8, |acc, b| acc ^ b)
}

/// A payload too long for one frame (more than [`MAX_PAYLOAD_LEN`] bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PayloadTooLong {
    /// How long the payload was.
    pub len: usize,
}

impl fmt::Display for PayloadTooLong {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "a Kobuki frame carries at most {MAX_PAYLOAD_LEN} payload bytes, got {}",
            self.len
        )
    }
}

impl std::error::Error for PayloadTooLong {}

/// Frames `payload`: header, length, payload, checksum.
pub fn encode_frame(payload: &[u8]) -> Result<Vec<u8>, PayloadTooLong> {
    let mut out = Vec::with_capacity(payload.len() + FRAME_OVERHEAD);
    encode_frame_into(payload, &mut out)?;
    Ok(out)
}

/// Appends the frame of `payload` to `out` (nothing is appended on error).
pub fn encode_frame_into(payload: &[u8], out: &mut Vec<u8>) -> Result<(), PayloadTooLong> {
    if payload.len() > MAX_PAYLOAD_LEN {
        return Err(PayloadTooLong { len: payload.len() });
    }
    out.extend_from_slice(&HEADER);
    out.push(payload.len() as u8);
    out.extend_from_slice(payload);
    out.push(checksum(payload));
    Ok(())
}

/// Builds one payload out of sub-payloads (`id | len | data`), so that several commands, or an
/// emulator's several feedback packets, travel in one frame as the base expects.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PayloadBuilder {
    payload: Vec<u8>,
}

impl PayloadBuilder {
    /// An empty payload.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends the sub-payload `id` with `data`; refuses one that would not fit in a frame.
    pub fn push(&mut self, id: u8, data: &[u8]) -> Result<&mut Self, PayloadTooLong> {
        let len = self.payload.len() + 2 + data.len();
        if data.len() > u8::MAX as usize || len > MAX_PAYLOAD_LEN {
            return Err(PayloadTooLong { len });
        }
        self.payload.push(id);
        self.payload.push(data.len() as u8);
        self.payload.extend_from_slice(data);
        Ok(self)
    }

    /// The payload so far, without framing.
    pub fn payload(&self) -> &[u8] {
        &self.payload
    }

    /// The framed bytes to write to the port. Cannot fail: [`PayloadBuilder::push`] keeps the
    /// payload within a frame.
    pub fn frame(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.payload.len() + FRAME_OVERHEAD);
        out.extend_from_slice(&HEADER);
        out.push(self.payload.len() as u8);
        out.extend_from_slice(&self.payload);
        out.push(checksum(&self.payload));
        out
    }
}

/// One sub-payload of a payload: its id and its data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SubPayload<'a> {
    /// Which packet this is (KOBUKI.md tables: 1 is BaseControl from the host, core sensors
    /// from the base).
    pub id: u8,
    /// The packet's bytes, without id and length.
    pub data: &'a [u8],
}

/// A sub-payload's length runs past the end of its payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TruncatedSubPayload {
    /// Where in the payload the sub-payload starts.
    pub offset: usize,
    /// Its id, when that byte is there.
    pub id: u8,
}

impl fmt::Display for TruncatedSubPayload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "sub-payload id {} at offset {} runs past the end of its payload",
            self.id, self.offset
        )
    }
}

impl std::error::Error for TruncatedSubPayload {}

/// The sub-payloads of `payload`, in order; stops after the first that does not fit.
pub fn sub_payloads(payload: &[u8]) -> SubPayloads<'_> {
    SubPayloads {
        payload,
        offset: 0,
        failed: false,
    }
}

/// Iterator returned by [`sub_payloads`].
#[derive(Debug, Clone)]
pub struct SubPayloads<'a> {
    payload: &'a [u8],
    offset: usize,
    failed: bool,
}

impl<'a> Iterator for SubPayloads<'a> {
    type Item = Result<SubPayload<'a>, TruncatedSubPayload>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed || self.offset >= self.payload.len() {
            return None;
        }
        let rest = &self.payload[self.offset..];
        let id = rest[0];
        let error = TruncatedSubPayload {
            offset: self.offset,
            id,
        };
        let Some(&len) = rest.get(1) else {
            self.failed = true;
            return Some(Err(error));
        };
        let Some(data) = rest.get(2..2 + len as usize) else {
            self.failed = true;
            return Some(Err(error));
        };
        self.offset += 2 + len as usize;
        Some(Ok(SubPayload { id, data }))
    }
}

/// Whether `payload` is one or more sub-payloads that fill it exactly.
fn tiles(payload: &[u8]) -> bool {
    !payload.is_empty() && sub_payloads(payload).all(|s| s.is_ok())
}

/// Why the parser dropped a frame it had found a header for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// The checksum byte does not match the length and payload: the frame was damaged, or the
    /// "header" was garbage.
    BadChecksum {
        /// The XOR of the length byte and the payload as received.
        computed: u8,
        /// The checksum byte as received.
        received: u8,
    },
    /// The checksum matches but the payload is not a run of whole sub-payloads (KOBUKI.md:
    /// "payload = one or more sub-payloads"). One garbage header in 256 passes the checksum by
    /// chance; this check catches most of those.
    Malformed {
        /// The payload length the frame claimed.
        length: u8,
    },
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::BadChecksum { computed, received } => write!(
                f,
                "bad Kobuki frame checksum: computed {computed:#04x}, received {received:#04x}"
            ),
            FrameError::Malformed { length } => write!(
                f,
                "Kobuki frame of {length} payload bytes is not a run of whole sub-payloads"
            ),
        }
    }
}

impl std::error::Error for FrameError {}

/// Counts of what the parser has seen, for a driver's health report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ParserStats {
    /// Good frames returned.
    pub frames: u64,
    /// Frames dropped for a bad checksum.
    pub bad_checksums: u64,
    /// Frames dropped as malformed.
    pub malformed: u64,
    /// Bytes skipped while looking for a header.
    pub garbage_bytes: u64,
}

/// An incremental frame parser: [`FrameParser::push`] bytes as they arrive, then take complete
/// payloads with [`FrameParser::next_frame`] (or both at once with [`FrameParser::feed`]).
///
/// It looks for `AA 55`, reads the length, waits for the payload and checksum, and on a bad
/// checksum (or a malformed payload) drops the frame and searches again from the byte after the
/// header (KOBUKI.md "Framing"), so a real frame hidden behind a garbage header is still found.
/// It holds at most one partial frame (259 bytes) plus what was pushed and not yet taken.
#[derive(Debug, Clone, Default)]
pub struct FrameParser {
    buf: Vec<u8>,
    start: usize,
    stats: ParserStats,
}

impl FrameParser {
    /// A parser that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends bytes read from the line.
    pub fn push(&mut self, bytes: &[u8]) {
        self.compact();
        self.buf.extend_from_slice(bytes);
    }

    /// Pushes `bytes` and returns an iterator over every frame (or dropped frame) now complete.
    pub fn feed(&mut self, bytes: &[u8]) -> Frames<'_> {
        self.push(bytes);
        Frames { parser: self }
    }

    /// The next complete frame's payload, `Some(Err(_))` for a frame that was found and
    /// dropped, or `None` when the bytes so far hold no complete frame.
    pub fn next_frame(&mut self) -> Option<Result<Vec<u8>, FrameError>> {
        let rest = &self.buf[self.start..];
        let Some(at) = find_header(rest) else {
            // Keep a trailing 0xAA: it may be the first half of a header.
            let keep = usize::from(rest.last() == Some(&HEADER[0]));
            self.skip(rest.len() - keep);
            return None;
        };
        self.skip(at);
        let rest = &self.buf[self.start..];
        let &length = rest.get(2)?;
        let total = FRAME_OVERHEAD + length as usize;
        if rest.len() < total {
            return None;
        }
        let payload = &rest[3..3 + length as usize];
        let received = rest[total - 1];
        let computed = checksum(payload);
        if computed != received {
            self.start += HEADER.len();
            self.stats.bad_checksums += 1;
            return Some(Err(FrameError::BadChecksum { computed, received }));
        }
        if !tiles(payload) {
            self.start += HEADER.len();
            self.stats.malformed += 1;
            return Some(Err(FrameError::Malformed { length }));
        }
        let payload = payload.to_vec();
        self.start += total;
        self.stats.frames += 1;
        Some(Ok(payload))
    }

    /// What the parser has seen so far.
    pub fn stats(&self) -> ParserStats {
        self.stats
    }

    /// Bytes held that are not yet part of a returned or dropped frame.
    pub fn pending(&self) -> usize {
        self.buf.len() - self.start
    }

    fn skip(&mut self, n: usize) {
        self.start += n;
        self.stats.garbage_bytes += n as u64;
    }

    fn compact(&mut self) {
        if self.start > 0 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
    }
}

/// Where the first `AA 55` starts in `bytes`.
fn find_header(bytes: &[u8]) -> Option<usize> {
    bytes.windows(2).position(|w| w == HEADER)
}

/// Iterator over the frames a [`FrameParser`] holds; see [`FrameParser::feed`].
#[derive(Debug)]
pub struct Frames<'a> {
    parser: &'a mut FrameParser,
}

impl Iterator for Frames<'_> {
    type Item = Result<Vec<u8>, FrameError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.parser.next_frame()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOLDEN: [u8; 10] = [0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x9C, 0xFF, 0x04];

    #[test]
    fn golden_frame_checksum_is_xor_of_length_and_payload() {
        assert_eq!(checksum(&GOLDEN[3..9]), 0x04);
        assert_eq!(encode_frame(&GOLDEN[3..9]).unwrap(), GOLDEN);
        let whole = GOLDEN[2..].iter().fold(0u8, |a, b| a ^ b);
        assert_eq!(whole, 0, "length through checksum XORs to zero on receipt");
    }

    #[test]
    fn parser_returns_a_frame_split_across_pushes() {
        let mut parser = FrameParser::new();
        for (i, byte) in GOLDEN.iter().enumerate() {
            let got: Vec<_> = parser.feed(&[*byte]).collect();
            if i + 1 < GOLDEN.len() {
                assert!(got.is_empty(), "no frame before byte {i} completes it");
            } else {
                assert_eq!(got, vec![Ok(GOLDEN[3..9].to_vec())]);
            }
        }
        assert_eq!(parser.pending(), 0);
    }

    #[test]
    fn parser_skips_garbage_and_reports_a_bad_checksum_then_resynchronises() {
        let mut bytes = vec![0x00, 0xAA, 0x13, 0x55];
        let mut broken = GOLDEN;
        broken[9] ^= 0xFF;
        bytes.extend_from_slice(&broken);
        bytes.extend_from_slice(&GOLDEN);
        let mut parser = FrameParser::new();
        let got: Vec<_> = parser.feed(&bytes).collect();
        assert_eq!(
            got,
            vec![
                Err(FrameError::BadChecksum {
                    computed: 0x04,
                    received: 0xFB
                }),
                Ok(GOLDEN[3..9].to_vec())
            ]
        );
        let stats = parser.stats();
        assert_eq!(stats.frames, 1);
        assert_eq!(stats.bad_checksums, 1);
        assert!(stats.garbage_bytes >= 4, "the leading noise was skipped");
    }

    #[test]
    fn frame_hidden_behind_a_garbage_header_is_found() {
        // A false header claiming 10 payload bytes swallows the real frame's header; its
        // checksum fails and the search restarts right after the false header.
        let mut bytes = vec![0xAA, 0x55, 0x0A];
        bytes.extend_from_slice(&GOLDEN);
        bytes.extend_from_slice(&[0u8; 4]);
        let got: Vec<_> = FrameParser::new().feed(&bytes).collect();
        assert!(matches!(got[0], Err(FrameError::BadChecksum { .. })));
        assert_eq!(got[1], Ok(GOLDEN[3..9].to_vec()));
    }

    #[test]
    fn checksum_valid_frame_that_is_not_sub_payloads_is_malformed() {
        // Payload [0x01, 0x05, 0x00]: sub-payload 1 claims five bytes but has one.
        let frame = encode_frame(&[0x01, 0x05, 0x00]).unwrap();
        let got: Vec<_> = FrameParser::new().feed(&frame).collect();
        assert_eq!(got, vec![Err(FrameError::Malformed { length: 3 })]);
        let empty = encode_frame(&[]).unwrap();
        let got: Vec<_> = FrameParser::new().feed(&empty).collect();
        assert_eq!(got, vec![Err(FrameError::Malformed { length: 0 })]);
    }

    #[test]
    fn trailing_header_byte_is_kept_for_the_next_push() {
        let mut parser = FrameParser::new();
        assert!(parser.feed(&[0x11, 0x22, 0xAA]).next().is_none());
        assert_eq!(parser.pending(), 1);
        let got: Vec<_> = parser.feed(&GOLDEN[1..]).collect();
        assert_eq!(got, vec![Ok(GOLDEN[3..9].to_vec())]);
    }

    #[test]
    fn payload_builder_frames_several_sub_payloads_and_refuses_overflow() {
        let mut builder = PayloadBuilder::new();
        builder.push(1, &[0x64, 0x00, 0x9C, 0xFF]).unwrap();
        assert_eq!(builder.frame(), GOLDEN);
        builder.push(4, &[1]).unwrap();
        let subs: Vec<_> = sub_payloads(builder.payload())
            .map(|s| s.unwrap().id)
            .collect();
        assert_eq!(subs, vec![1, 4]);
        let big = [0u8; 250];
        assert!(builder.push(9, &big).is_err(), "255-byte limit enforced");
        assert_eq!(builder.payload().len(), 9, "a refused push changes nothing");
        assert_eq!(encode_frame(&[0u8; 256]), Err(PayloadTooLong { len: 256 }));
    }

    #[test]
    fn truncated_sub_payload_is_reported_once() {
        let items: Vec<_> = sub_payloads(&[1, 1, 7, 5, 3, 0]).collect();
        assert_eq!(items.len(), 2);
        assert_eq!(items[0], Ok(SubPayload { id: 1, data: &[7] }));
        assert_eq!(items[1], Err(TruncatedSubPayload { offset: 3, id: 5 }));
    }
}
