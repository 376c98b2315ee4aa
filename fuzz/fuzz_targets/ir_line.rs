//! Any bytes, cut into pushes of any size, through the Arduino IR line parser: nothing may
//! panic, and every reading it accepts must be the encoding of a line that was in the input.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mdrl_robot::ir::protocol::{IrLine, IrLineParser};

fuzz_target!(|data: &[u8]| {
    let Some((&chunk, bytes)) = data.split_first() else {
        return;
    };
    let _ = IrLine::parse(bytes);
    let mut parser = IrLineParser::new();
    for part in bytes.chunks(chunk.max(1) as usize) {
        for reading in parser.feed(part).flatten() {
            let line = IrLine {
                seq: reading.seq,
                counts: reading.counts,
            }
            .encode();
            let line = &line[..line.len() - 1];
            assert!(
                bytes.windows(line.len()).any(|w| w == line),
                "the parser accepted a line that was not in its input"
            );
        }
    }
});
