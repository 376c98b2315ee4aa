//! The local executor: the sweep's tasks on this machine, `jobs` at a time. A task is one run
//! (train, choose its weights, evaluate them) or one baseline replica. Run again after a kill,
//! the same tasks skip what their files say is done and resume what is not.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use mdrl_learn::RunConfig;

use super::spec::SweepSpec;
use super::task::{Task, run_task};

/// Runs every task, `jobs` at a time; the tasks that failed, with why. An interruption lets
/// every task save and return, and is reported as their failure.
pub fn run_all(
    spec: &SweepSpec,
    configs: &[RunConfig],
    sweep: &Path,
    jobs: usize,
    stop: Arc<AtomicBool>,
) -> Vec<(String, String)> {
    let tasks = Task::all(spec);
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let total = tasks.len();
    let bar = crate::progress::bar(total as u64, 0, "tasks");
    let log = |line: String| crate::progress::log(&bar, &line);
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(total).max(1) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= total || stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let task = &tasks[i];
                    let label = task.label(spec);
                    log(format!("[{}/{total}] {label}: started", i + 1));
                    match run_task(spec, configs, sweep, task, &stop) {
                        Ok(line) => log(format!("[{}/{total}] {label}: {line}", i + 1)),
                        Err(why) => {
                            log(format!("[{}/{total}] {label}: {why}", i + 1));
                            failures.lock().expect("failures lock").push((label, why));
                        }
                    }
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    failures.into_inner().expect("failures lock")
}
