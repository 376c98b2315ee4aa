//! Property tests of the Kobuki frame parser (KOBUKI.md "Framing"): garbage on the line must
//! never stop it or make it panic, a good frame is found whatever surrounds it, and a damaged
//! frame never passes as the frame it was.

use mdrl_robot::kobuki::frame::{FrameParser, PayloadBuilder};
use proptest::prelude::*;

/// A payload of one to four sub-payloads with random ids and data.
fn payload() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(
        (any::<u8>(), prop::collection::vec(any::<u8>(), 0..40)),
        1..5,
    )
    .prop_map(|subs| {
        let mut b = PayloadBuilder::new();
        for (id, data) in subs {
            b.push(id, &data).expect("at most 4 · 41 bytes");
        }
        b.payload().to_vec()
    })
}

fn framed(payload: &[u8]) -> Vec<u8> {
    mdrl_robot::kobuki::frame::encode_frame(payload).unwrap()
}

/// Runs `bytes` through a fresh parser, cut into pushes of `chunk` bytes.
fn parse(bytes: &[u8], chunk: usize) -> (Vec<Vec<u8>>, usize, FrameParser) {
    let mut parser = FrameParser::new();
    let mut good = Vec::new();
    let mut bad = 0;
    for part in bytes.chunks(chunk.max(1)) {
        for result in parser.feed(part) {
            match result {
                Ok(p) => good.push(p),
                Err(_) => bad += 1,
            }
        }
    }
    (good, bad, parser)
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

proptest! {
    #[test]
    fn any_bytes_in_any_chunks_never_panic_and_every_frame_returned_was_sent(
        bytes in prop::collection::vec(any::<u8>(), 0..2000),
        chunk in 1usize..300,
    ) {
        let (good, _, parser) = parse(&bytes, chunk);
        for p in &good {
            prop_assert!(contains(&bytes, &framed(p)), "returned a frame that was not on the line");
        }
        prop_assert!(parser.pending() <= 259, "holds at most one partial frame");
    }

    #[test]
    fn frames_made_of_header_bytes_never_panic(
        bytes in prop::collection::vec(prop::sample::select(vec![0xAAu8, 0x55, 0x00, 0x01, 0x02, 0xFF]), 0..1000),
        chunk in 1usize..50,
    ) {
        parse(&bytes, chunk);
    }

    #[test]
    fn a_valid_frame_surrounded_by_garbage_is_found(
        payload in payload(),
        // No 0xAA before the frame: a garbage header whose checksum happens to pass (1 in 256)
        // could swallow the real header, which no Kobuki receiver can tell from a real frame.
        prefix in prop::collection::vec(any::<u8>().prop_filter("no header byte", |b| *b != 0xAA), 0..300),
        suffix in prop::collection::vec(any::<u8>(), 0..300),
        chunk in 1usize..64,
    ) {
        let mut bytes = prefix;
        bytes.extend(framed(&payload));
        bytes.extend(suffix);
        let (good, _, _) = parse(&bytes, chunk);
        prop_assert_eq!(good.first(), Some(&payload));
    }

    #[test]
    fn a_valid_frame_after_false_headers_is_found(
        payload in payload(),
        false_lengths in prop::collection::vec(any::<u8>(), 1..4),
        filler in prop::collection::vec(any::<u8>().prop_filter("no header byte", |b| *b != 0xAA), 0..20),
    ) {
        // False headers whose lengths reach into the real frame must not hide it (the search
        // restarts after each rejected header). A false frame that passes the checksum and
        // tiling by chance would, so those cases are skipped.
        let mut bytes = Vec::new();
        for len in false_lengths {
            bytes.extend([0xAA, 0x55, len]);
            bytes.extend(&filler);
        }
        let start = bytes.len();
        bytes.extend(framed(&payload));
        bytes.extend([0u8; 260]);
        let (good, _, _) = parse(&bytes, 7);
        let lucky = good.iter().any(|p| {
            let f = framed(p);
            bytes.windows(f.len()).position(|w| w == f).is_some_and(|at| at < start)
        });
        prop_assume!(!lucky);
        prop_assert!(good.contains(&payload));
    }

    #[test]
    fn one_flipped_bit_is_never_returned_as_the_frame(
        payload in payload(),
        at in any::<prop::sample::Index>(),
        bit in 0u8..8,
    ) {
        let mut bytes = framed(&payload);
        let i = at.index(bytes.len());
        bytes[i] ^= 1 << bit;
        bytes.extend([0u8; 260]);
        let (good, bad, _) = parse(&bytes, 16);
        prop_assert!(!good.contains(&payload), "flipped byte {} bit {}", i, bit);
        if i >= 3 {
            prop_assert!(bad >= 1, "a damaged payload or checksum is reported");
        }
    }
}
