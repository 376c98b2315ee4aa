//! The line protocol between the Arduino and the host for the three IR range sensors
//! (KOBUKI.md "IR range sensors on an Arduino"; the paper's Arduino Mega of section 4.1,
//! Figure 12a). The project defines it; the sketch in `firmware/ir_sensors` writes it.
//!
//! One line per reading cycle (50 Hz), ASCII:
//!
//! ```text
//! R <seq> <right> <centre> <left> *<XX>\n
//! ```
//!
//! - `seq`: u16 in decimal, one more than the previous line's, wrapping after 65 535; it tells
//!   the host how many lines the link lost.
//! - `right`, `centre`, `left`: raw 10-bit ADC counts (0 to 1023) of A0, A1, A2 in decimal.
//! - `XX`: the XOR of every byte before the `*` (from the `R` through the space), as two
//!   upper-case hex digits.
//! - Numbers are written without leading zeros or signs; a `\r` before the `\n` is accepted.
//!
//! The format is strict on purpose: every line the parser accepts is exactly the encoding of
//! the reading it returns, so one flipped bit anywhere in a line is either a different byte
//! the checksum catches or a syntax error (lower-case hex would let `A`→`a` through).

use core::fmt;

/// Largest ADC count of the Arduino's 10-bit converter.
pub const MAX_COUNT: u16 = 1023;

/// Longest line the parser holds; a valid line has at most 26 bytes plus `\r\n`.
pub const MAX_LINE_LEN: usize = 64;

/// Largest forward jump of `seq` taken as lost lines rather than a restart: one second of
/// lines at 50 Hz.
pub const MAX_SEQ_GAP: u16 = 50;

/// Raw ADC counts of the three sensors, in the order of the wire and of A0..A2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct IrCounts {
    /// A0: the right sensor, −30°.
    pub right: u16,
    /// A1: the centre sensor, 0°.
    pub centre: u16,
    /// A2: the left sensor, +30°.
    pub left: u16,
}

impl IrCounts {
    /// The counts as `[left, centre, right]`, the order of
    /// [`RawSensors::ranges`](mdrl_core::RawSensors::ranges).
    pub fn left_centre_right(&self) -> [u16; 3] {
        [self.left, self.centre, self.right]
    }

    /// Counts from `[left, centre, right]`.
    pub fn from_left_centre_right([left, centre, right]: [u16; 3]) -> Self {
        Self {
            right,
            centre,
            left,
        }
    }
}

/// One line of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct IrLine {
    /// The line's sequence number.
    pub seq: u16,
    /// The readings.
    pub counts: IrCounts,
}

impl IrLine {
    /// The line's bytes, `\n` included. Counts above [`MAX_COUNT`] are written as they are
    /// (and refused by the parser), so tests can build bad lines.
    pub fn encode(&self) -> Vec<u8> {
        let body = format!(
            "R {} {} {} {} ",
            self.seq, self.counts.right, self.counts.centre, self.counts.left
        );
        let sum = xor(body.as_bytes());
        format!("{body}*{sum:02X}\n").into_bytes()
    }

    /// Reads one line, without its `\n` (a trailing `\r` is allowed). The line must start
    /// at its `R`; [`IrLineParser`] finds that start in a byte stream.
    pub fn parse(line: &[u8]) -> Result<Self, IrError> {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.first() != Some(&b'R') {
            return Err(IrError::NoStart);
        }
        let star = line
            .iter()
            .position(|&b| b == b'*')
            .ok_or(IrError::Malformed(Field::Checksum))?;
        let (body, tail) = line.split_at(star);
        let received = match tail {
            [b'*', hi, lo] => match (hex_digit(*hi), hex_digit(*lo)) {
                (Some(hi), Some(lo)) => hi << 4 | lo,
                _ => return Err(IrError::Malformed(Field::Checksum)),
            },
            _ => return Err(IrError::Malformed(Field::Checksum)),
        };
        let computed = xor(body);
        if computed != received {
            return Err(IrError::BadChecksum { computed, received });
        }
        // body is "R <seq> <right> <centre> <left> ".
        let rest = body
            .strip_prefix(b"R ")
            .ok_or(IrError::Malformed(Field::Start))?;
        let rest = rest
            .strip_suffix(b" ")
            .ok_or(IrError::Malformed(Field::Checksum))?;
        let mut fields = rest.split(|&b| b == b' ');
        let mut next = |field| {
            fields
                .next()
                .and_then(decimal)
                .ok_or(IrError::Malformed(field))
        };
        let seq = next(Field::Seq)?;
        let right = next(Field::Right)?;
        let centre = next(Field::Centre)?;
        let left = next(Field::Left)?;
        if fields.next().is_some() {
            return Err(IrError::Malformed(Field::Trailing));
        }
        let seq = u16::try_from(seq).map_err(|_| IrError::Malformed(Field::Seq))?;
        for value in [right, centre, left] {
            if value > MAX_COUNT as u32 {
                return Err(IrError::CountTooLarge { value });
            }
        }
        Ok(Self {
            seq,
            counts: IrCounts {
                right: right as u16,
                centre: centre as u16,
                left: left as u16,
            },
        })
    }
}

fn xor(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |a, b| a ^ b)
}

fn hex_digit(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

/// A canonical decimal of at most five digits: no sign, no leading zero.
fn decimal(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 5 || (s.len() > 1 && s[0] == b'0') {
        return None;
    }
    s.iter().try_fold(0u32, |acc, &b| {
        b.is_ascii_digit().then(|| acc * 10 + (b - b'0') as u32)
    })
}

/// Which part of a line did not parse.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Field {
    /// The `R ` that opens a line.
    Start,
    /// The sequence number.
    Seq,
    /// The right sensor's count.
    Right,
    /// The centre sensor's count.
    Centre,
    /// The left sensor's count.
    Left,
    /// The `*XX` checksum and the space before it.
    Checksum,
    /// Something after the last count.
    Trailing,
}

/// Why a line was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IrError {
    /// A non-empty line with no `R` in it.
    NoStart,
    /// The line does not follow the format; the field says where.
    Malformed(Field),
    /// The checksum does not match the line.
    BadChecksum {
        /// The XOR of the line as received.
        computed: u8,
        /// The checksum as received.
        received: u8,
    },
    /// A count above the ADC's 1023.
    CountTooLarge {
        /// The count.
        value: u32,
    },
    /// The same sequence number twice in a row: a repeated line.
    Duplicate {
        /// The number.
        seq: u16,
    },
    /// The sequence number went backwards or jumped by more than [`MAX_SEQ_GAP`] (the Arduino
    /// restarted, or the link lost a burst). The parser takes `got` as the new reference, so
    /// the next line is accepted again.
    SequenceJump {
        /// The number the parser waited for.
        expected: u16,
        /// The number received.
        got: u16,
    },
}

impl fmt::Display for IrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IrError::NoStart => write!(f, "IR line without its 'R' start"),
            IrError::Malformed(field) => write!(f, "IR line malformed at {field:?}"),
            IrError::BadChecksum { computed, received } => write!(
                f,
                "IR line checksum mismatch: computed {computed:02X}, received {received:02X}"
            ),
            IrError::CountTooLarge { value } => {
                write!(f, "IR count {value} is above the ADC's {MAX_COUNT}")
            }
            IrError::Duplicate { seq } => write!(f, "IR line {seq} repeated"),
            IrError::SequenceJump { expected, got } => {
                write!(f, "IR line sequence jumped: expected {expected}, got {got}")
            }
        }
    }
}

impl std::error::Error for IrError {}

/// A reading the parser accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct IrReading {
    /// Its sequence number.
    pub seq: u16,
    /// The counts.
    pub counts: IrCounts,
    /// Lines lost between the previous accepted line and this one (0 for the first).
    pub missed: u16,
}

/// Counts of what the parser has seen, for a driver's health report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IrStats {
    /// Lines accepted.
    pub lines: u64,
    /// Lines dropped (any [`IrError`]).
    pub errors: u64,
    /// Lines lost according to the sequence numbers.
    pub missed: u64,
}

/// Turns the byte stream from the Arduino into readings: [`IrLineParser::push`] bytes as they
/// arrive, take results with [`IrLineParser::next_reading`] (or [`IrLineParser::feed`]).
///
/// A line is the bytes up to a `\n`, starting at its last `R`: garbage before a line (a port
/// opened mid-line, the Arduino's boot noise) is cut off, since no valid line holds an `R`
/// after its first byte. Only the last [`MAX_LINE_LEN`] bytes of an overlong line are kept.
#[derive(Debug, Clone, Default)]
pub struct IrLineParser {
    pending: Vec<u8>,
    line: Vec<u8>,
    last_seq: Option<u16>,
    stats: IrStats,
}

impl IrLineParser {
    /// A parser that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends bytes read from the line.
    pub fn push(&mut self, bytes: &[u8]) {
        self.pending.extend_from_slice(bytes);
    }

    /// Pushes `bytes` and returns an iterator over every reading (or dropped line) now complete.
    pub fn feed(&mut self, bytes: &[u8]) -> IrReadings<'_> {
        self.push(bytes);
        IrReadings { parser: self }
    }

    /// The next complete line's reading, `Some(Err(_))` for a dropped line, `None` when no
    /// complete line is held. Empty lines are skipped silently.
    pub fn next_reading(&mut self) -> Option<Result<IrReading, IrError>> {
        loop {
            let newline = self.pending.iter().position(|&b| b == b'\n');
            let Some(end) = newline else {
                let all = core::mem::take(&mut self.pending);
                self.take_into_line(&all);
                return None;
            };
            let chunk: Vec<u8> = self.pending.drain(..=end).collect();
            self.take_into_line(&chunk[..end]);
            let line = core::mem::take(&mut self.line);
            let line = line.strip_suffix(b"\r").unwrap_or(&line);
            if line.is_empty() {
                continue;
            }
            let result = match line.iter().rposition(|&b| b == b'R') {
                None => Err(IrError::NoStart),
                Some(start) => IrLine::parse(&line[start..]).and_then(|l| self.sequence(l)),
            };
            match &result {
                Ok(reading) => {
                    self.stats.lines += 1;
                    self.stats.missed += reading.missed as u64;
                }
                Err(_) => self.stats.errors += 1,
            }
            return Some(result);
        }
    }

    /// What the parser has seen so far.
    pub fn stats(&self) -> IrStats {
        self.stats
    }

    fn take_into_line(&mut self, bytes: &[u8]) {
        if bytes.len() >= MAX_LINE_LEN {
            self.line.clear();
            self.line
                .extend_from_slice(&bytes[bytes.len() - MAX_LINE_LEN..]);
            return;
        }
        self.line.extend_from_slice(bytes);
        if self.line.len() > MAX_LINE_LEN {
            let cut = self.line.len() - MAX_LINE_LEN;
            self.line.drain(..cut);
        }
    }

    fn sequence(&mut self, line: IrLine) -> Result<IrReading, IrError> {
        let reading = |missed| IrReading {
            seq: line.seq,
            counts: line.counts,
            missed,
        };
        let Some(last) = self.last_seq else {
            self.last_seq = Some(line.seq);
            return Ok(reading(0));
        };
        if line.seq == last {
            return Err(IrError::Duplicate { seq: line.seq });
        }
        self.last_seq = Some(line.seq);
        let expected = last.wrapping_add(1);
        let gap = line.seq.wrapping_sub(expected);
        if gap <= MAX_SEQ_GAP {
            Ok(reading(gap))
        } else {
            Err(IrError::SequenceJump {
                expected,
                got: line.seq,
            })
        }
    }
}

/// Iterator returned by [`IrLineParser::feed`].
#[derive(Debug)]
pub struct IrReadings<'a> {
    parser: &'a mut IrLineParser,
}

impl Iterator for IrReadings<'_> {
    type Item = Result<IrReading, IrError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.parser.next_reading()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(seq: u16, right: u16, centre: u16, left: u16) -> IrLine {
        IrLine {
            seq,
            counts: IrCounts {
                right,
                centre,
                left,
            },
        }
    }

    #[test]
    fn encodes_the_documented_format() {
        let bytes = line(7, 512, 300, 0).encode();
        let body = b"R 7 512 300 0 ";
        let sum = body.iter().fold(0u8, |a, b| a ^ b);
        let want = format!("R 7 512 300 0 *{sum:02X}\n");
        assert_eq!(bytes, want.as_bytes());
        assert_eq!(
            IrLine::parse(&bytes[..bytes.len() - 1]),
            Ok(line(7, 512, 300, 0))
        );
    }

    #[test]
    fn strict_parse_refuses_what_the_encoder_never_writes() {
        let good = line(65_535, 1023, 1, 0).encode();
        assert_eq!(
            IrLine::parse(&good[..good.len() - 1]),
            Ok(line(65_535, 1023, 1, 0)),
            "the largest values read back"
        );
        let (body, sum) = (1..)
            .map(|seq| {
                let body = format!("R {seq} 2 3 4 ");
                let sum = body.bytes().fold(0u8, |a, b| a ^ b);
                (body, sum)
            })
            .find(|(_, sum)| sum & 0x0F >= 10)
            .unwrap();
        assert!(IrLine::parse(format!("{body}*{sum:02X}").as_bytes()).is_ok());
        assert_eq!(
            IrLine::parse(format!("{body}*{sum:02x}").as_bytes()),
            Err(IrError::Malformed(Field::Checksum)),
            "lower-case hex refused"
        );
        assert_eq!(
            IrLine::parse(line(1, 1024, 0, 0).encode().strip_suffix(b"\n").unwrap()),
            Err(IrError::CountTooLarge { value: 1024 })
        );
        let with_zero = "R 01 2 3 4 ";
        let sum = with_zero.bytes().fold(0u8, |a, b| a ^ b);
        assert_eq!(
            IrLine::parse(format!("{with_zero}*{sum:02X}").as_bytes()),
            Err(IrError::Malformed(Field::Seq))
        );
        let five = "R 1 2 3 4 5 ";
        let sum = five.bytes().fold(0u8, |a, b| a ^ b);
        assert_eq!(
            IrLine::parse(format!("{five}*{sum:02X}").as_bytes()),
            Err(IrError::Malformed(Field::Trailing))
        );
        assert_eq!(IrLine::parse(b"X 1"), Err(IrError::NoStart));
        assert_eq!(
            IrLine::parse(b"R 1 2 3 4 *0"),
            Err(IrError::Malformed(Field::Checksum))
        );
    }

    #[test]
    fn parser_finds_lines_among_garbage_and_split_reads() {
        let mut stream = b"\x00\xff boot noise R 9 9".to_vec();
        stream.extend_from_slice(&line(1, 100, 200, 300).encode());
        stream.extend_from_slice(b"\r\n\n");
        stream.extend_from_slice(&line(2, 101, 201, 301).encode());
        let mut parser = IrLineParser::new();
        let mut got = Vec::new();
        for chunk in stream.chunks(5) {
            got.extend(parser.feed(chunk));
        }
        assert_eq!(
            got,
            vec![
                Ok(IrReading {
                    seq: 1,
                    counts: line(1, 100, 200, 300).counts,
                    missed: 0
                }),
                Ok(IrReading {
                    seq: 2,
                    counts: line(2, 101, 201, 301).counts,
                    missed: 0
                }),
            ]
        );
        assert_eq!(parser.stats().lines, 2);
    }

    #[test]
    fn bad_checksum_is_reported_and_the_next_line_still_reads() {
        let mut bad = line(5, 1, 2, 3).encode();
        bad[4] = b'9';
        let mut stream = bad;
        stream.extend_from_slice(&line(6, 1, 2, 3).encode());
        let got: Vec<_> = IrLineParser::new().feed(&stream).collect();
        assert!(
            matches!(got[0], Err(IrError::BadChecksum { .. })),
            "{got:?}"
        );
        assert_eq!(got[1].map(|r| r.seq), Ok(6));
        let no_start: Vec<_> = IrLineParser::new().feed(b"hello\n").collect();
        assert_eq!(no_start, vec![Err(IrError::NoStart)]);
    }

    #[test]
    fn sequence_gaps_duplicates_and_restarts() {
        let mut parser = IrLineParser::new();
        let mut send = |seq| parser.feed(&line(seq, 0, 0, 0).encode()).next().unwrap();
        assert_eq!(send(65_534).map(|r| r.missed), Ok(0));
        assert_eq!(send(65_535).map(|r| r.missed), Ok(0));
        assert_eq!(
            send(2).map(|r| r.missed),
            Ok(2),
            "0 and 1 lost across the wrap"
        );
        assert_eq!(send(2), Err(IrError::Duplicate { seq: 2 }));
        assert_eq!(send(3).map(|r| r.missed), Ok(0));
        assert_eq!(
            send(0),
            Err(IrError::SequenceJump {
                expected: 4,
                got: 0
            }),
            "an Arduino restart"
        );
        assert_eq!(
            send(1).map(|r| r.missed),
            Ok(0),
            "recovered after the restart"
        );
        assert_eq!(
            send(1 + MAX_SEQ_GAP + 2),
            Err(IrError::SequenceJump {
                expected: 2,
                got: 53
            })
        );
        assert_eq!(parser.stats().missed, 2);
        assert_eq!(parser.stats().errors, 3);
    }

    #[test]
    fn overlong_garbage_is_bounded_and_does_not_hide_the_next_line() {
        let mut stream = vec![b'x'; 10_000];
        stream.extend_from_slice(&line(1, 2, 3, 4).encode());
        let mut parser = IrLineParser::new();
        let got: Vec<_> = parser.feed(&stream).collect();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].map(|r| r.counts), Ok(line(1, 2, 3, 4).counts));
        assert!(parser.line.capacity() <= 4 * MAX_LINE_LEN);
    }

    #[test]
    fn counts_reorder_to_left_centre_right() {
        let c = IrCounts {
            right: 1,
            centre: 2,
            left: 3,
        };
        assert_eq!(c.left_centre_right(), [3, 2, 1]);
        assert_eq!(IrCounts::from_left_centre_right([3, 2, 1]), c);
    }
}
