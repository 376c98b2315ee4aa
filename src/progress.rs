//! Progress bars for the commands that run long (`mdrl train`, `mdrl sweep`, `mdrl eval`),
//! drawn by indicatif as cargo-style tools draw theirs: the bar redraws in place a few times a
//! second with its rate and ETA, hides itself when standard error is not a terminal (a log file,
//! CI, a test: nothing of it reaches the file), and log lines go through [`log`] so that they
//! print above the bar instead of through it.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Redraws per second: often enough to look live, rarely enough to cost nothing.
const REDRAWS_PER_S: u8 = 4;

/// A bar of `total` units (steps, tasks) at `position`, on standard error; `unit` names them
/// ("steps").
pub fn bar(total: u64, position: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(
        Some(total),
        ProgressDrawTarget::stderr_with_hz(REDRAWS_PER_S),
    );
    let template =
        format!("[{{bar:24}}] {{pos}}/{{len}} {unit}  {{per_sec:1}}  ETA {{eta}}  {{msg}}");
    bar.set_style(
        ProgressStyle::with_template(&template)
            .expect("a valid template")
            .progress_chars("#>-"),
    );
    bar.set_position(position);
    // The rate counts from here, not from step 0 of a resumed run.
    bar.reset_eta();
    bar
}

/// Prints `line` on standard error above `bar` (the bar is redrawn below it); a hidden bar
/// lets it through as it is.
pub fn log(bar: &ProgressBar, line: &str) {
    bar.suspend(|| eprintln!("{line}"));
}
