//! A sweep's units of work, shared by both executors: a run (train it, choose its weights by
//! the checkpoint rule, evaluate them) or a baseline replica (evaluate it). The local executor
//! does a task whole; on Slurm a run's training is one task of the training job array and its
//! evaluation one task of the dependent evaluation array. Either way the same functions write
//! the same files, so `mdrl report` reads both alike.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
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

    /// The tasks with something to train, in the order of [`Task::all`]: the runs.
    pub fn training(spec: &SweepSpec) -> Vec<Task> {
        Task::all(spec)
            .into_iter()
            .filter(|task| matches!(task, Task::Run { .. }))
            .collect()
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

/// The settings run `index` × `seed` trains with: those pinned when the sweep started
/// (`pinned_configs`), with its seed.
fn run_config(configs: &[RunConfig], index: usize, seed: u64) -> RunConfig {
    RunConfig {
        seed,
        ..configs[index].clone()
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
    let trained = match task {
        Task::Run { .. } => Some(train(spec, configs, sweep, task, stop)?),
        Task::Baseline { .. } => None,
    };
    let evaluated = evaluate(spec, configs, sweep, task, stop)?;
    Ok(match trained {
        Some(trained) => format!(
            "{} ({:.0} s): {evaluated}",
            if trained == Trained::AlreadyDone {
                "already trained"
            } else {
                "trained"
            },
            started.elapsed().as_secs_f64(),
        ),
        None => format!("{evaluated} ({:.1} s)", started.elapsed().as_secs_f64()),
    })
}

/// Trains a run task to its step budget (the training half of a run). Stopped, it saves its
/// checkpoint and returns the error [`INTERRUPTED`]. A baseline has nothing to train.
pub fn train(
    spec: &SweepSpec,
    configs: &[RunConfig],
    sweep: &Path,
    task: &Task,
    stop: &AtomicBool,
) -> Result<Trained, String> {
    let Task::Run { index, seed } = *task else {
        return Ok(Trained::AlreadyDone);
    };
    let dir = task.dir(spec, sweep);
    let config = run_config(configs, index, seed);
    let trained = train_task::train(&dir, &spec.configs[index].name, config, stop)?;
    if trained == Trained::Interrupted {
        return Err(INTERRUPTED.into());
    }
    Ok(trained)
}

/// Evaluates a task under the sweep's protocol: a run's weights chosen by the checkpoint rule
/// (the run must be trained), or a baseline replica; what was evaluated, in words.
pub fn evaluate(
    spec: &SweepSpec,
    configs: &[RunConfig],
    sweep: &Path,
    task: &Task,
    stop: &AtomicBool,
) -> Result<String, String> {
    match *task {
        Task::Run { index, seed } => {
            let dir = task.dir(spec, sweep);
            let record: Option<layout::RunRecord> =
                layout::read_json(&dir.join(layout::RUN_RECORD));
            if !record.is_some_and(|r| r.finished) {
                return Err(format!(
                    "{} is not trained yet: nothing to evaluate",
                    dir.display()
                ));
            }
            let config = run_config(configs, index, seed);
            let choice = evaluate_task::choose(spec, &dir, &config, stop)?;
            evaluate_task::evaluate_run(spec, &dir, &choice, stop)?;
            Ok(format!(
                "weights of step {} ({})",
                choice.step, choice.reason
            ))
        }
        Task::Baseline { policy, seed } => {
            evaluate_task::evaluate_baseline_replica(spec, sweep, policy, seed, stop)?;
            Ok("evaluated".to_string())
        }
    }
}
