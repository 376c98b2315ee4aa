//! The Slurm executor: a sweep's tasks as Slurm jobs, through Slurm's own mechanisms. Training
//! is a job array with one task per run, `--jobs` at a time (`%K`); evaluation a second array,
//! one task per run and baseline replica, that starts once every training task succeeded
//! (`afterok`). Both write the sweep directory exactly as the local executor does, so it must be
//! on a filesystem every node sees, and `mdrl report` reads it unchanged.
//!
//! ```text
//! DIR/slurm/train.sbatch       the scripts (script.rs), to read and to submit again by hand
//! DIR/slurm/evaluate.sbatch
//! DIR/slurm/jobs.json          every submission's job ids, newest last (`mdrl sweep --status`)
//! DIR/slurm/logs/STAGE-JOB_TASK.log
//! ```

pub mod jobs;
pub mod script;

use std::path::{Path, PathBuf};

use self::jobs::{JobsFile, Submission};
use mdrl_slurm::{SlurmOptions, client as tools};

use self::script::{ScriptInput, Stage};
use super::spec::SweepSpec;
use super::task::Task;

/// The folder of the scripts, job ids and logs inside a sweep directory.
pub const SLURM_DIR: &str = "slurm";

/// What was submitted.
#[derive(Debug, Clone)]
pub struct Submitted {
    /// The training array's job id.
    pub train_job: String,
    /// The evaluation array's job id.
    pub evaluate_job: String,
    /// Training tasks.
    pub train_tasks: usize,
    /// Evaluation tasks.
    pub evaluate_tasks: usize,
}

/// Checks, before anything is written, that sbatch is there and takes the sweep's jobs with
/// these options: a refusal (a partition that does not exist, an account, a limit) is one line,
/// and the sweep directory stays as it was.
pub fn check_submittable(
    spec: &SweepSpec,
    dir: &Path,
    options: &SlurmOptions,
    jobs: usize,
) -> Result<(), String> {
    options.check()?;
    if tools::find_on_path("sbatch").is_none() {
        return Err(
            "--executor slurm: sbatch is not on PATH (run this on a Slurm login node, or add Slurm's bin folder to PATH)"
                .to_string(),
        );
    }
    let dir = absolute(dir)?;
    if dir.display().to_string().chars().any(char::is_whitespace) {
        return Err(format!(
            "--out {}: a sweep directory for Slurm may not contain spaces (sbatch splits its #SBATCH lines on them)",
            dir.display()
        ));
    }
    // sbatch --test-only reads the script's #SBATCH lines; the script goes to the system's
    // temporary folder, not the sweep directory.
    let probe =
        std::env::temp_dir().join(format!("mdrl-sbatch-probe-{}.sbatch", std::process::id()));
    let text = script::render(
        Stage::Train,
        &script_input(spec, &dir, options, jobs, Stage::Train)?,
    );
    std::fs::write(&probe, text).map_err(|e| format!("writing {}: {e}", probe.display()))?;
    let answer = tools::sbatch_would_take(&probe);
    let _ = std::fs::remove_file(&probe);
    answer.map_err(|e| format!("--executor slurm: {e}"))?;
    // A sweep submitted before whose jobs still run would be trained twice at once.
    if let Some(last) = JobsFile::read(&dir).submissions.last()
        && tools::any_active(&[&last.train_job, &last.evaluate_job])
    {
        return Err(format!(
            "--executor slurm: this sweep's jobs {} and {} are still queued or running (mdrl sweep --status shows them; scancel them to submit again)",
            last.train_job, last.evaluate_job
        ));
    }
    Ok(())
}

/// Writes the two scripts into `DIR/slurm/` and submits them: training, then evaluation after
/// it. Call [`check_submittable`] first. If the second submission fails, the first is cancelled.
pub fn submit(
    spec: &SweepSpec,
    dir: &Path,
    options: &SlurmOptions,
    jobs: usize,
) -> Result<Submitted, String> {
    let dir = absolute(dir)?;
    let slurm = dir.join(SLURM_DIR);
    let logs = slurm.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| format!("creating {}: {e}", logs.display()))?;
    let mut scripts = Vec::new();
    for stage in [Stage::Train, Stage::Evaluate] {
        let path = slurm.join(stage.script_file());
        let text = script::render(stage, &script_input(spec, &dir, options, jobs, stage)?);
        mdrl_learn::run_dir::write_atomic(&path, text.as_bytes())
            .map_err(|e| format!("writing {}: {e}", path.display()))?;
        scripts.push(path);
    }
    let train_job = tools::sbatch(&scripts[0], &[])?;
    let evaluate_job =
        match tools::sbatch(&scripts[1], &[format!("--dependency=afterok:{train_job}")]) {
            Ok(id) => id,
            Err(e) => {
                tools::scancel(&train_job);
                return Err(format!("{e} (the training job {train_job} was cancelled)"));
            }
        };
    let submitted = Submitted {
        train_job,
        evaluate_job,
        train_tasks: Task::training(spec).len(),
        evaluate_tasks: Task::all(spec).len(),
    };
    let mut record = JobsFile::read(&dir);
    record.submissions.push(Submission::now(&submitted));
    record.write(&dir)?;
    Ok(submitted)
}

fn script_input<'a>(
    spec: &'a SweepSpec,
    dir: &'a Path,
    options: &'a SlurmOptions,
    jobs: usize,
    stage: Stage,
) -> Result<ScriptInput<'a>, String> {
    let tasks = match stage {
        Stage::Train => Task::training(spec).len(),
        Stage::Evaluate => Task::all(spec).len(),
    };
    Ok(ScriptInput {
        sweep_name: &spec.name,
        dir,
        workdir: std::env::current_dir().map_err(|e| format!("the working folder: {e}"))?,
        mdrl: std::env::current_exe().map_err(|e| format!("this binary's path: {e}"))?,
        tasks,
        at_once: jobs,
        options,
    })
}

/// `dir` from the root: the scripts run on other machines, in another folder.
fn absolute(dir: &Path) -> Result<PathBuf, String> {
    std::path::absolute(dir).map_err(|e| format!("--out {}: {e}", dir.display()))
}
