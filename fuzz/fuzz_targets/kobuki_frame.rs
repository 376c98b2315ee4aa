//! Any bytes, cut into pushes of any size, through the Kobuki frame parser and on into the
//! feedback and command decoders: nothing may panic, and every frame the parser returns must
//! be one that was on the line.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mdrl_robot::kobuki::command::decode_commands;
use mdrl_robot::kobuki::feedback::Feedback;
use mdrl_robot::kobuki::frame::{FrameParser, encode_frame};

fuzz_target!(|data: &[u8]| {
    let Some((&chunk, bytes)) = data.split_first() else {
        return;
    };
    let mut parser = FrameParser::new();
    for part in bytes.chunks(chunk.max(1) as usize) {
        for payload in parser.feed(part).flatten() {
            let frame = encode_frame(&payload).expect("a parsed payload fits a frame");
            assert!(
                bytes.windows(frame.len()).any(|w| w == frame),
                "the parser returned a frame that was not in its input"
            );
            let _ = Feedback::decode(&payload);
            let _ = decode_commands(&payload);
        }
    }
    assert!(parser.pending() <= 259);
});
