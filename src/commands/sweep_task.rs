//! `mdrl sweep-task SWEEP_DIR --stage train|evaluate --index I`: one array task of a sweep on
//! Slurm (`mdrl sweep --executor slurm` writes the scripts that run it). It reads the protocol
//! and the settings the sweep pinned in its directory and does the same work, with the same
//! functions, as the local executor does for that task. A SIGTERM makes it save its checkpoint
//! and exit with status 75, which the script turns into a requeue where Slurm does not requeue
//! it itself; run again, it resumes.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::cli::{SweepStage, SweepTaskArgs};
use crate::sweep::evaluate_task::INTERRUPTED;
use crate::sweep::layout::SPEC_FILE;
use crate::sweep::task::{self, Task};
use crate::sweep::train_task::Trained;
use mdrl_slurm::EXIT_INTERRUPTED;

pub fn run(args: SweepTaskArgs) -> Result<(), String> {
    let spec = crate::commands::sweep::read_spec(&args.dir.join(SPEC_FILE))?;
    let configs = crate::sweep::pinned_configs::pin(&spec, &args.dir)?;
    let tasks = match args.stage {
        SweepStage::Train => Task::training(&spec),
        SweepStage::Evaluate => Task::all(&spec),
    };
    let task = tasks.get(args.index as usize).ok_or_else(|| {
        format!(
            "--index {}: this stage has {} tasks (0 to {})",
            args.index,
            tasks.len(),
            tasks.len().saturating_sub(1)
        )
    })?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let flag = stop.clone();
        ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
            .map_err(|e| format!("cannot watch for SIGTERM: {e}"))?;
    }
    let label = task.label(&spec);
    println!("{label}: started ({:?})", args.stage);
    let result = match args.stage {
        SweepStage::Train => {
            task::train(&spec, &configs, &args.dir, task, &stop).map(|trained| match trained {
                Trained::AlreadyDone => "already trained".to_string(),
                _ => "trained".to_string(),
            })
        }
        SweepStage::Evaluate => task::evaluate(&spec, &configs, &args.dir, task, &stop),
    };
    match result {
        Ok(line) => {
            println!("{label}: {line}");
            Ok(())
        }
        Err(why) if why == INTERRUPTED => {
            println!("{label}: interrupted; its checkpoint and finished drives are saved");
            std::process::exit(EXIT_INTERRUPTED.into());
        }
        Err(why) => Err(format!("{label}: {why}")),
    }
}
