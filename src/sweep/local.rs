//! The local executor: the sweep's tasks on this machine, `jobs` at a time. A task is one run
//! (train, choose its weights, evaluate them) or one baseline replica. Run again after a kill,
//! the same tasks skip what their files say is done and resume what is not.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use mdrl_core::BaselinePolicy;
use mdrl_learn::RunConfig;

use super::evaluate_task::{self, INTERRUPTED};
use super::layout;
use super::spec::SweepSpec;
use super::train_task::{self, Trained};

/// One unit of work.
#[derive(Debug, Clone)]
pub enum Task {
    /// Train `configs[index]` with `seed`, choose its weights and evaluate them.
    Run {
        /// Index into the spec's configs.
        index: usize,
        /// Training seed.
        seed: u64,
    },
    /// Evaluate a baseline's replica of one training seed.
    Baseline {
        /// The policy.
        policy: BaselinePolicy,
        /// The training seed it stands beside.
        seed: u64,
    },
}

impl Task {
    /// Every task of a sweep: the baselines first (minutes of simulation in all, and every
    /// table compares against them, so a sweep stopped after its first runs already has them),
    /// then the runs seed by seed (every config's first seed, then every config's second, so
    /// that a sweep stopped part way compares its configs on equal footing).
    pub fn all(spec: &SweepSpec) -> Vec<Task> {
        let configs = spec.configs.len();
        let runs = spec
            .seeds
            .iter()
            .flat_map(move |&seed| (0..configs).map(move |index| Task::Run { index, seed }));
        let baselines = spec.baseline_policies().into_iter().flat_map(|policy| {
            spec.seeds
                .iter()
                .map(move |&seed| Task::Baseline { policy, seed })
        });
        baselines.chain(runs).collect()
    }

    /// What the task is, for the log.
    pub fn label(&self, spec: &SweepSpec) -> String {
        match self {
            Task::Run { index, seed } => format!("{} seed {seed}", spec.configs[*index].name),
            Task::Baseline { policy, seed } => format!("baseline {} seed {seed}", policy.name()),
        }
    }

    /// Its folder in the sweep directory.
    pub fn dir(&self, spec: &SweepSpec, sweep: &Path) -> PathBuf {
        match self {
            Task::Run { index, seed } => layout::run_dir(sweep, &spec.configs[*index].name, *seed),
            Task::Baseline { policy, seed } => layout::baseline_dir(sweep, policy.name(), *seed),
        }
    }
}

/// What is done of `task`, in words, from its files.
pub fn progress(spec: &SweepSpec, sweep: &Path, task: &Task) -> String {
    let dir = task.dir(spec, sweep);
    let drives = std::fs::read_dir(dir.join(layout::EVAL_DIR)).map_or(0, |d| d.count());
    let protocol = &spec.evaluation;
    let per_world = protocol.seeds.len() * protocol.worlds.len();
    match task {
        Task::Run { .. } => {
            let record: Option<layout::RunRecord> =
                layout::read_json(&dir.join(layout::RUN_RECORD));
            let training = match record {
                Some(r) if r.finished => format!("trained {} steps", r.steps),
                Some(r) => format!("training, checkpoint at step {}", r.steps),
                None => "not started".to_string(),
            };
            format!(
                "{training}; {drives} of {} evaluation drives",
                per_world * protocol.epsilons.len()
            )
        }
        Task::Baseline { .. } => format!("{drives} of {per_world} evaluation drives"),
    }
}

/// Does one task to the end, or until `stop`; the line to log.
pub fn run_task(
    spec: &SweepSpec,
    configs: &[RunConfig],
    sweep: &Path,
    task: &Task,
    stop: &AtomicBool,
) -> Result<String, String> {
    let started = Instant::now();
    match task {
        Task::Run { index, seed } => {
            let dir = task.dir(spec, sweep);
            // The settings pinned when the sweep started (`pinned_configs`), with this seed.
            let config = RunConfig {
                seed: *seed,
                ..configs[*index].clone()
            };
            let trained =
                train_task::train(&dir, &spec.configs[*index].name, config.clone(), stop)?;
            if trained == Trained::Interrupted {
                return Err(INTERRUPTED.into());
            }
            let choice = evaluate_task::choose(spec, &dir, &config, stop)?;
            evaluate_task::evaluate_run(spec, &dir, &choice, stop)?;
            Ok(format!(
                "{} ({:.0} s): weights of step {} ({})",
                if trained == Trained::AlreadyDone {
                    "already trained"
                } else {
                    "trained"
                },
                started.elapsed().as_secs_f64(),
                choice.step,
                choice.reason
            ))
        }
        Task::Baseline { policy, seed } => {
            evaluate_task::evaluate_baseline_replica(spec, sweep, *policy, *seed, stop)?;
            Ok(format!(
                "evaluated ({:.1} s)",
                started.elapsed().as_secs_f64()
            ))
        }
    }
}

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
