//! The Kobuki link's send rate over a real pseudo-terminal, with the base's feedback arriving
//! every 20 ms as it does on the wire: the command goes out every 20 ms (KOBUKI.md), not every
//! 20 or 30 ms as when sends waited on reads. A timing test, so it measures many intervals and
//! bounds the median tightly and the tail loosely.
#![cfg(unix)]

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use mdrl_core::FRAME_LEN;
use mdrl_robot::emulator::KobukiEmulator;
use mdrl_robot::kobuki::command::{Command, decode_commands};
use mdrl_robot::kobuki::frame::FrameParser;
use mdrl_robot::serial::{IR_READ_TIMEOUT, KOBUKI_READ_TIMEOUT, Pty, open_port};
use mdrl_robot::{DepthError, DepthSource, KobukiBody, KobukiBodyConfig};

struct FlatDepth;

impl DepthSource for FlatDepth {
    fn next_frame(&mut self) -> Result<Vec<f32>, DepthError> {
        Ok(vec![2.0; FRAME_LEN])
    }
}

#[test]
fn the_kobuki_link_sends_every_20_ms_over_a_pseudo_terminal() {
    let mut kobuki = Pty::open(Duration::from_millis(2)).unwrap();
    let ir = Pty::open(Duration::from_millis(2)).unwrap();
    let body = KobukiBody::new(
        open_port(kobuki.path(), KOBUKI_READ_TIMEOUT).unwrap(),
        open_port(ir.path(), IR_READ_TIMEOUT).unwrap(),
        Box::new(FlatDepth),
        KobukiBodyConfig::default(),
    );
    let base = KobukiEmulator::default();
    let mut parser = FrameParser::new();
    let mut arrivals = Vec::new();
    let started = Instant::now();
    let mut next_feedback = started;
    let mut buf = [0u8; 512];
    while started.elapsed() < Duration::from_secs(5) {
        if Instant::now() >= next_feedback {
            let _ = kobuki.device().write_all(&base.feedback_frame());
            next_feedback += Duration::from_millis(20);
        }
        if let Ok(n) = kobuki.device().read(&mut buf) {
            let now = Instant::now();
            for payload in parser.feed(&buf[..n]).flatten() {
                if decode_commands(&payload)
                    .iter()
                    .any(|c| matches!(c, Ok(Command::BaseControl(_))))
                {
                    arrivals.push(now);
                }
            }
        }
    }
    drop(body);
    // The first second settles (the threads start, the pty fills); the rest is measured.
    let mut intervals: Vec<f64> = arrivals
        .windows(2)
        .filter(|w| w[0] >= started + Duration::from_secs(1))
        .map(|w| (w[1] - w[0]).as_secs_f64() * 1000.0)
        .collect();
    assert!(intervals.len() > 150, "{} commands in 4 s", intervals.len());
    intervals.sort_by(f64::total_cmp);
    let median = intervals[intervals.len() / 2];
    let p90 = intervals[intervals.len() * 9 / 10];
    let p99 = intervals[intervals.len() * 99 / 100];
    eprintln!(
        "command intervals: median {median:.2} ms, p90 {p90:.2} ms, p99 {p99:.2} ms, max {:.2} ms",
        intervals[intervals.len() - 1]
    );
    assert!((median - 20.0).abs() <= 2.0, "median {median:.2} ms");
    // Sends that waited on reads went out every 20 or 30 ms; where more than a tenth of the
    // intervals are 30 ms, the 90th percentile is 30 ms. The last percent is left to the scheduler: with the browser build beside this test
    // (scripts/test.sh) one run saw p99 at 96 ms and a 592 ms gap, a thread descheduled, not a
    // link that waits.
    assert!(p90 <= 25.0, "p90 {p90:.2} ms (median {median:.2})");
}
