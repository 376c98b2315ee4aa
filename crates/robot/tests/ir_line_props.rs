//! Property tests of the Arduino IR line parser (KOBUKI.md "IR range sensors"): any bytes never
//! make it panic, a good line is found whatever garbage surrounds it, and a line with one
//! flipped bit is always dropped.

use mdrl_robot::ir::protocol::{IrCounts, IrLine, IrLineParser, MAX_COUNT};
use proptest::prelude::*;

fn ir_line() -> impl Strategy<Value = IrLine> {
    (any::<u16>(), 0..=MAX_COUNT, 0..=MAX_COUNT, 0..=MAX_COUNT).prop_map(
        |(seq, right, centre, left)| IrLine {
            seq,
            counts: IrCounts {
                right,
                centre,
                left,
            },
        },
    )
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

/// Bytes that look like the protocol, so the parser's deeper paths get exercised.
fn protocol_like() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(
        prop::sample::select(b"R 0123456789ABCDEF*\r\n\x00".to_vec()),
        0..600,
    )
}

proptest! {
    #[test]
    fn any_bytes_in_any_chunks_never_panic_and_every_reading_was_sent(
        bytes in prop_oneof![prop::collection::vec(any::<u8>(), 0..2000), protocol_like()],
        chunk in 1usize..200,
    ) {
        let mut parser = IrLineParser::new();
        for part in bytes.chunks(chunk) {
            for reading in parser.feed(part).flatten() {
                let line = IrLine { seq: reading.seq, counts: reading.counts }.encode();
                let line = &line[..line.len() - 1];
                prop_assert!(contains(&bytes, line), "returned a line that was not sent");
            }
        }
    }

    #[test]
    fn a_valid_line_surrounded_by_garbage_is_found(
        line in ir_line(),
        prefix in prop::collection::vec(any::<u8>(), 0..300),
        suffix in prop::collection::vec(any::<u8>(), 0..300),
        chunk in 1usize..40,
    ) {
        let mut bytes = prefix;
        bytes.extend(line.encode());
        bytes.extend(suffix);
        let mut parser = IrLineParser::new();
        let mut found = false;
        for part in bytes.chunks(chunk) {
            for reading in parser.feed(part).flatten() {
                found |= reading.seq == line.seq && reading.counts == line.counts;
            }
        }
        prop_assert!(found, "{:?} not found", line);
    }

    #[test]
    fn a_line_with_one_flipped_bit_is_dropped(
        line in ir_line(),
        at in any::<prop::sample::Index>(),
        bit in 0u8..8,
    ) {
        let mut bytes = line.encode();
        let i = at.index(bytes.len());
        bytes[i] ^= 1 << bit;
        // A newline after it, in case the flip hit the line's own.
        bytes.push(b'\n');
        let results: Vec<_> = IrLineParser::new().feed(&bytes).collect();
        prop_assert!(results.iter().all(|r| r.is_err()), "byte {} bit {}: {:?}", i, bit, results);
        prop_assert!(!results.is_empty(), "the damaged line is reported");
    }

    #[test]
    fn consecutive_lines_all_read_back(
        lines in prop::collection::vec(ir_line(), 1..30),
        start in any::<u16>(),
        chunk in 1usize..50,
    ) {
        let mut bytes = Vec::new();
        for (k, line) in lines.iter().enumerate() {
            let seq = start.wrapping_add(k as u16);
            bytes.extend(IrLine { seq, ..*line }.encode());
        }
        let mut parser = IrLineParser::new();
        let mut got = Vec::new();
        for part in bytes.chunks(chunk) {
            got.extend(parser.feed(part));
        }
        prop_assert_eq!(got.len(), lines.len());
        for (k, (r, line)) in got.iter().zip(&lines).enumerate() {
            let r = r.as_ref().expect("every line reads");
            prop_assert_eq!(r.seq, start.wrapping_add(k as u16));
            prop_assert_eq!(r.counts, line.counts);
            prop_assert_eq!(r.missed, 0);
        }
    }
}
