//! `mdrl sweep SWEEP.json`: train every config × seed of a sweep file, choose each run's
//! weights by the sweep's checkpoint rule, evaluate them and the baselines under its protocol.
//! Killed at any moment and run again, it skips what is finished and resumes what is not.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::cli::SweepArgs;
use crate::sweep::layout::SPEC_FILE;
use crate::sweep::local;
use crate::sweep::spec::SweepSpec;
use crate::world_arg;

pub fn run(args: SweepArgs) -> Result<(), String> {
    let spec = read_spec(&args.sweep)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&spec.name));
    if args.dry_run {
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        for task in local::Task::all(&spec) {
            // A reader that stops early (`| head`) is not an error.
            if writeln!(
                out,
                "{}: {}",
                task.label(&spec),
                local::progress(&spec, &dir, &task)
            )
            .is_err()
            {
                break;
            }
        }
        return Ok(());
    }
    pin_spec(&args.sweep, &spec, &dir)?;
    let configs = crate::sweep::pinned_configs::pin(&spec, &dir)
        .map_err(|e| format!("SWEEP {}: {e}", args.sweep.display()))?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let flag = stop.clone();
        ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
            .map_err(|e| format!("cannot watch for Ctrl-C: {e}"))?;
    }
    eprintln!(
        "sweep {} in {}: {} configs × {} seeds, {} baselines, {} at a time",
        spec.name,
        dir.display(),
        spec.configs.len(),
        spec.seeds.len(),
        spec.baselines.len(),
        args.jobs
    );
    let failures = local::run_all(&spec, &configs, &dir, args.jobs as usize, stop.clone());
    if stop.load(Ordering::SeqCst) {
        return Err(format!(
            "interrupted: checkpoints saved; continue with the same command (mdrl sweep {})",
            args.sweep.display()
        ));
    }
    if !failures.is_empty() {
        let names: Vec<&str> = failures.iter().map(|(label, _)| label.as_str()).collect();
        return Err(format!(
            "{} tasks failed: {}",
            failures.len(),
            names.join(", ")
        ));
    }
    println!(
        "sweep {} complete; draw it with `mdrl report {}`",
        spec.name,
        dir.display()
    );
    Ok(())
}

/// The sweep file, parsed and checked; errors name the file and the field.
pub fn read_spec(path: &Path) -> Result<SweepSpec, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("SWEEP {}: {e}", path.display()))?;
    SweepSpec::from_json(&text, |world| world_arg::resolve(world).map(drop))
        .map_err(|e| format!("SWEEP {}: {e}", path.display()))
}

/// Keeps the protocol fixed: the first call copies the sweep file into the sweep directory, and
/// later calls must give the same sweep.
fn pin_spec(path: &Path, spec: &SweepSpec, dir: &Path) -> Result<(), String> {
    let pinned = dir.join(SPEC_FILE);
    match std::fs::read_to_string(&pinned) {
        Ok(text) => {
            let same = serde_json::from_str::<SweepSpec>(&text).ok().as_ref() == Some(spec);
            if same {
                Ok(())
            } else {
                Err(format!(
                    "SWEEP {}: differs from {}, which this sweep started with; its protocol is fixed once it has started (give the sweep a new name, or --out a new folder)",
                    path.display(),
                    pinned.display()
                ))
            }
        }
        Err(_) => {
            crate::sweep::layout::write_json(&pinned, spec).map_err(|e| format!("--out: {e}"))
        }
    }
}
