//! A framed depth stream: each camera frame preceded by a 16-byte header, `MDEP`, the width and
//! height (u16, little-endian), a sequence number (u32) and the FNV-1a hash (u32) of the pixel
//! bytes, then the frame's width × height little-endian u16 millimetres as
//! [`RawDepthReader`] reads them.
//!
//! Why: a raw stream has no frame boundary. One partial write shifts every later frame by the
//! bytes it lost, and the robot then reads halves of two frames as one, undetected; and a
//! `--depth-size` that divides the stream evenly (160×120 on an 80×60 stream) reads garbage
//! without an error. With the header the reader checks the size against the one given, drops a
//! frame whose bytes do not hash to its header's (a cut frame runs into the next one), finds the
//! next frame again after a break (it scans for the magic, also inside the dropped bytes), and
//! counts the frames lost by their sequence numbers. `mdrl emulate` sends this format; `tcp:` sources are read as framed
//! when their first bytes are the magic, and as raw otherwise (a camera tool's own stream).

use std::collections::VecDeque;
use std::io::{self, Read};

use mdrl_core::CameraConfig;

use crate::depth_source::{DepthError, DepthSource, RawDepthReader, pool_millimetres, read_whole};

/// The first bytes of every framed frame.
pub const MAGIC: [u8; 4] = *b"MDEP";

/// Bytes of a frame's header.
pub const HEADER_LEN: usize = 16;

/// FNV-1a, 32 bits: cheap enough for 30 frames a second, and any cut or shift changes it.
fn fnv1a(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0x811c_9dc5, |hash, &b| {
        (hash ^ u32::from(b)).wrapping_mul(0x0100_0193)
    })
}

/// One frame of the framed stream: header, then `millimetres` (width × height of them).
pub fn encode(width: u16, height: u16, sequence: u32, millimetres: &[u16]) -> Vec<u8> {
    let pixels: Vec<u8> = millimetres.iter().flat_map(|mm| mm.to_le_bytes()).collect();
    let mut out = Vec::with_capacity(HEADER_LEN + pixels.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&width.to_le_bytes());
    out.extend_from_slice(&height.to_le_bytes());
    out.extend_from_slice(&sequence.to_le_bytes());
    out.extend_from_slice(&fnv1a(&pixels).to_le_bytes());
    out.extend_from_slice(&pixels);
    out
}

/// A stream with bytes to read again in front of it: the rest of a dropped frame, which may
/// hold the next frame's start.
#[derive(Debug)]
struct Again<R> {
    again: VecDeque<u8>,
    reader: R,
}

impl<R: Read> Read for Again<R> {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        if self.again.is_empty() {
            return self.reader.read(out);
        }
        let n = self.again.len().min(out.len());
        for (slot, byte) in out.iter_mut().zip(self.again.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }
}

/// Reads the framed stream from `R`, expecting frames of the size given.
#[derive(Debug)]
pub struct FramedDepthReader<R> {
    reader: Again<R>,
    given: (usize, usize),
    valid: core::ops::RangeInclusive<f32>,
    /// Bytes of the magic already consumed by the caller (auto-detection), at the start.
    magic_read: bool,
    next_sequence: Option<u32>,
    payload: Vec<u8>,
    /// The break being scanned past is already counted (a dropped frame).
    counted: bool,
    /// Times the reader lost the frame boundary and found it again.
    pub resyncs: u64,
    /// Frames missing between those read, by their sequence numbers.
    pub missed: u64,
}

impl<R: Read> FramedDepthReader<R> {
    /// A reader of `width`×`height` frames; `magic_read` when the stream's first four bytes,
    /// the magic, were already read to recognise it.
    pub fn new(reader: R, (width, height): (usize, usize), magic_read: bool) -> Self {
        let camera = CameraConfig::default();
        Self {
            reader: Again {
                again: VecDeque::new(),
                reader,
            },
            given: (width, height),
            valid: camera.min_range_m..=camera.max_range_m,
            magic_read,
            next_sequence: None,
            payload: Vec::new(),
            counted: false,
            resyncs: 0,
            missed: 0,
        }
    }

    /// Reads up to and through the next magic, scanning past anything else (counted as a
    /// resync when anything was skipped).
    fn find_magic(&mut self) -> Result<(), DepthError> {
        if std::mem::take(&mut self.magic_read) {
            return Ok(());
        }
        let mut window = [0u8; 4];
        read_whole(&mut self.reader, &mut window)?;
        let mut skipped = false;
        while window != MAGIC {
            let mut byte = [0u8; 1];
            read_whole(&mut self.reader, &mut byte)?;
            window.rotate_left(1);
            window[3] = byte[0];
            skipped = true;
        }
        let counted = std::mem::take(&mut self.counted);
        self.resyncs += u64::from(skipped && !counted);
        Ok(())
    }
}

impl<R: Read> DepthSource for FramedDepthReader<R> {
    fn next_frame(&mut self) -> Result<Vec<f32>, DepthError> {
        loop {
            self.find_magic()?;
            let mut rest = [0u8; HEADER_LEN - 4];
            read_whole(&mut self.reader, &mut rest)?;
            let width = usize::from(u16::from_le_bytes([rest[0], rest[1]]));
            let height = usize::from(u16::from_le_bytes([rest[2], rest[3]]));
            let sequence = u32::from_le_bytes([rest[4], rest[5], rest[6], rest[7]]);
            let hash = u32::from_le_bytes([rest[8], rest[9], rest[10], rest[11]]);
            if (width, height) != self.given {
                if width == 0 || height == 0 {
                    // Not a header: a magic inside pixel data after a break. Scan on.
                    self.resyncs += 1;
                    continue;
                }
                return Err(DepthError::SizeMismatch {
                    stream: (width, height),
                    given: self.given,
                });
            }
            self.payload.resize(2 * width * height, 0);
            read_whole(&mut self.reader, &mut self.payload)?;
            if fnv1a(&self.payload) != hash {
                // A cut frame that ran into the next: drop it, and look for the next frame's
                // magic from its second byte on.
                self.resyncs += 1;
                self.counted = true;
                let again = &mut self.reader.again;
                for &byte in self.payload[1..].iter().rev() {
                    again.push_front(byte);
                }
                continue;
            }
            if let Some(expected) = self.next_sequence {
                self.missed += u64::from(sequence.wrapping_sub(expected));
            }
            self.next_sequence = Some(sequence.wrapping_add(1));
            return Ok(pool_millimetres(
                &self.payload,
                width,
                height,
                self.valid.clone(),
            ));
        }
    }
}

/// Reads a stream's first four bytes and says whether they are the framed stream's magic; the
/// bytes are given back either way, for a raw reader to start with.
pub fn starts_framed(reader: &mut impl Read) -> io::Result<(bool, [u8; 4])> {
    let mut first = [0u8; 4];
    reader.read_exact(&mut first)?;
    Ok((first == MAGIC, first))
}

/// A stream read as framed or raw, as its first bytes say ([`starts_framed`]), decided at the
/// first frame: on the reading thread of a [`LatestFrame`](crate::LatestFrame), so opening the
/// source never waits for a camera that is slow to start.
pub enum DetectFraming<R: Read> {
    /// Nothing read yet.
    Undecided(Option<R>, (usize, usize)),
    /// The framed format.
    Framed(FramedDepthReader<R>),
    /// Raw frames, starting with the bytes read to decide.
    Raw(RawDepthReader<io::Chain<io::Cursor<[u8; 4]>, R>>),
}

impl<R: Read> DetectFraming<R> {
    /// A stream of frames of `size` (width, height), checked to be readable as raw frames.
    pub fn new(reader: R, size: (usize, usize)) -> Result<Self, DepthError> {
        RawDepthReader::new(io::empty(), size.0, size.1)?;
        Ok(Self::Undecided(Some(reader), size))
    }
}

impl<R: Read> DepthSource for DetectFraming<R> {
    fn next_frame(&mut self) -> Result<Vec<f32>, DepthError> {
        if let Self::Undecided(reader, size) = self {
            let mut reader = reader.take().expect("decided once");
            let size = *size;
            let (framed, first) = match starts_framed(&mut reader) {
                Ok(found) => found,
                Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => {
                    return Err(DepthError::EndOfStream);
                }
                Err(e) => return Err(DepthError::Io(e)),
            };
            *self = if framed {
                Self::Framed(FramedDepthReader::new(reader, size, true))
            } else {
                Self::Raw(RawDepthReader::new(
                    io::Cursor::new(first).chain(reader),
                    size.0,
                    size.1,
                )?)
            };
        }
        match self {
            Self::Framed(reader) => reader.next_frame(),
            Self::Raw(reader) => reader.next_frame(),
            Self::Undecided(..) => unreachable!("decided above"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdrl_core::FRAME_LEN;

    fn frame(sequence: u32, mm: u16) -> Vec<u8> {
        encode(80, 60, sequence, &vec![mm; FRAME_LEN])
    }

    #[test]
    fn frames_read_back_in_metres_and_lost_ones_are_counted() {
        let mut stream = frame(7, 1500);
        stream.extend(frame(8, 2000));
        stream.extend(frame(11, 2500));
        let mut reader = FramedDepthReader::new(stream.as_slice(), (80, 60), false);
        for want in [1.5, 2.0, 2.5] {
            let got = reader.next_frame().unwrap();
            assert!(got.iter().all(|&m| (m - want).abs() < 1e-6), "{want}");
        }
        assert_eq!(reader.missed, 2, "9 and 10");
        assert_eq!(reader.resyncs, 0);
        assert!(matches!(reader.next_frame(), Err(DepthError::EndOfStream)));
    }

    #[test]
    fn a_partial_write_is_dropped_and_the_next_whole_frame_read() {
        // Frame 1 lost its last 1,000 bytes on the wire; frame 2 follows whole. Read as 9,600
        // bytes, frame 1's pixels run into frame 2's header: the hash tells, the frame is
        // dropped, and frame 2 is found inside the dropped bytes.
        let mut stream = frame(1, 1500);
        stream.truncate(stream.len() - 1000);
        stream.extend(frame(2, 3000));
        let mut reader = FramedDepthReader::new(stream.as_slice(), (80, 60), false);
        let got = reader.next_frame().unwrap();
        assert!(
            got.iter().all(|&m| (m - 3.0).abs() < 1e-6),
            "frame 2, whole"
        );
        assert_eq!(reader.resyncs, 1);
        assert!(matches!(reader.next_frame(), Err(DepthError::EndOfStream)));
    }

    #[test]
    fn garbage_before_a_frame_is_skipped_and_counted() {
        let mut stream = vec![1, 2, 3, b'M', b'D', 9];
        stream.extend(frame(4, 1000));
        let mut reader = FramedDepthReader::new(stream.as_slice(), (80, 60), false);
        let got = reader.next_frame().unwrap();
        assert!(got.iter().all(|&m| (m - 1.0).abs() < 1e-6));
        assert_eq!(reader.resyncs, 1);
    }

    #[test]
    fn another_size_than_the_given_one_is_named() {
        let stream = frame(0, 1000);
        let mut reader = FramedDepthReader::new(stream.as_slice(), (160, 120), false);
        let error = reader.next_frame().unwrap_err();
        assert!(
            matches!(
                error,
                DepthError::SizeMismatch {
                    stream: (80, 60),
                    given: (160, 120)
                }
            ),
            "{error:?}"
        );
        assert!(error.to_string().contains("--depth-size"), "{error}");
    }

    #[test]
    fn a_stream_is_read_as_framed_or_raw_as_its_first_bytes_say() {
        let framed = frame(0, 1000);
        let mut reader = DetectFraming::new(framed.as_slice(), (80, 60)).unwrap();
        assert!((reader.next_frame().unwrap()[0] - 1.0).abs() < 1e-6);
        assert!(matches!(reader, DetectFraming::Framed(_)));
        let raw: Vec<u8> = std::iter::repeat_n(2000u16.to_le_bytes(), FRAME_LEN)
            .flatten()
            .collect();
        let mut reader = DetectFraming::new(raw.as_slice(), (80, 60)).unwrap();
        assert!(
            (reader.next_frame().unwrap()[0] - 2.0).abs() < 1e-6,
            "the first bytes kept"
        );
        assert!(matches!(reader, DetectFraming::Raw(_)));
        assert!(matches!(
            DetectFraming::new(raw.as_slice(), (0, 60)),
            Err(DepthError::BadSize { .. })
        ));
    }

    #[test]
    fn the_magic_is_recognised_and_given_back() {
        let stream = frame(0, 1000);
        let mut reader = stream.as_slice();
        let (framed, first) = starts_framed(&mut reader).unwrap();
        assert!(framed);
        assert_eq!(first, MAGIC);
        let mut reader = FramedDepthReader::new(reader, (80, 60), true);
        assert!(reader.next_frame().is_ok());
        let raw = vec![0u8; 9600];
        let (framed, _) = starts_framed(&mut raw.as_slice()).unwrap();
        assert!(!framed);
    }
}
