//! `mdrl sweep SWEEP.json`: train every config × seed of a sweep file, choose each run's
//! weights by the sweep's checkpoint rule, evaluate them and the baselines under its protocol.
//! Killed at any moment and run again, it skips what is finished and resumes what is not.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::cli::{Executor, SweepArgs};
use crate::sweep::layout::SPEC_FILE;
use crate::sweep::local;
use crate::sweep::slurm;
use crate::sweep::spec::SweepSpec;
use crate::world_arg;
use mdrl_slurm::SlurmOptions;

pub fn run(args: SweepArgs) -> Result<(), String> {
    let options = slurm_options(&args)?;
    if args.status {
        // What is done is read from the files; a world file gone since is no reason not to say.
        let spec = parse_spec(&args.sweep, |_| Ok(()))?;
        let dir = sweep_dir(&args, &spec);
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        for line in crate::sweep::status::lines(&spec, &dir) {
            if writeln!(out, "{line}").is_err() {
                break;
            }
        }
        return Ok(());
    }
    let spec = read_spec(&args.sweep)?;
    let dir = sweep_dir(&args, &spec);
    for (short, long) in spec.lengthened_configs() {
        eprintln!(
            "note: {long} is {short} with more steps; every schedule runs on absolute steps, so \
             {long}'s first steps repeat {short}'s for each seed"
        );
    }
    if args.dry_run {
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        for task in crate::sweep::task::Task::all(&spec) {
            // A reader that stops early (`| head`) is not an error.
            if writeln!(
                out,
                "{}: {}",
                task.label(&spec),
                crate::sweep::task::progress(&spec, &dir, &task)
            )
            .is_err()
            {
                break;
            }
        }
        return Ok(());
    }
    if args.executor == Executor::Slurm {
        return submit_to_slurm(&args, &spec, &dir, &options);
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

/// The Slurm flags; refused with the local executor, which has no use for them.
fn slurm_options(args: &SweepArgs) -> Result<SlurmOptions, String> {
    if args.executor == Executor::Local
        && let Some(flag) = args.slurm.first_given()
    {
        return Err(format!("{flag} is for --executor slurm"));
    }
    Ok(args.slurm.options())
}

/// Pins the sweep as the local executor does, writes its two sbatch scripts and submits them.
/// Whether sbatch takes them is asked first, so a refusal leaves the sweep directory as it was
/// (a new one is not even made).
fn submit_to_slurm(
    args: &SweepArgs,
    spec: &SweepSpec,
    dir: &Path,
    options: &SlurmOptions,
) -> Result<(), String> {
    slurm::check_submittable(spec, dir, options, args.jobs as usize)?;
    pin_spec(&args.sweep, spec, dir)?;
    crate::sweep::pinned_configs::pin(spec, dir)
        .map_err(|e| format!("SWEEP {}: {e}", args.sweep.display()))?;
    let submitted = slurm::submit(spec, dir, options, args.jobs as usize)?;
    println!(
        "sweep {} submitted to Slurm: training job {} ({} tasks, {} at a time), evaluation job {} ({} tasks, after it)",
        spec.name,
        submitted.train_job,
        submitted.train_tasks,
        args.jobs,
        submitted.evaluate_job,
        submitted.evaluate_tasks
    );
    println!(
        "scripts and logs in {}; follow it with `mdrl sweep {} --out {} --status`",
        dir.join(slurm::SLURM_DIR).display(),
        args.sweep.display(),
        dir.display()
    );
    Ok(())
}

/// `--out`, or `results/NAME`.
fn sweep_dir(args: &SweepArgs, spec: &SweepSpec) -> PathBuf {
    args.out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&spec.name))
}

/// The sweep file, parsed and checked, its worlds too; errors name the file and the field.
pub fn read_spec(path: &Path) -> Result<SweepSpec, String> {
    parse_spec(path, |world| world_arg::resolve(world).map(drop))
}

fn parse_spec(
    path: &Path,
    resolve_world: impl Fn(&str) -> Result<(), String>,
) -> Result<SweepSpec, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("SWEEP {}: {e}", path.display()))?;
    SweepSpec::from_json(&text, resolve_world).map_err(|e| format!("SWEEP {}: {e}", path.display()))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sweep file the repository ships parses and passes the checks `mdrl sweep` makes
    /// before it trains (its worlds load too), is named after its file, and is listed in
    /// `sweeps/ORDER`, the order of docs/RESULTS.md. A sweep file broken by a change to a
    /// preset or a config field would otherwise be found only when someone runs it.
    #[test]
    fn every_shipped_sweep_file_is_valid_named_and_ordered() {
        let dir = Path::new("sweeps");
        let order = std::fs::read_to_string(dir.join("ORDER")).expect("sweeps/ORDER");
        let ordered: Vec<&str> = order.lines().map(str::trim).collect();
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .expect("sweeps/")
            .map(|entry| entry.expect("a directory entry").path())
            .filter(|path| path.extension().is_some_and(|e| e == "json"))
            .collect();
        files.sort();
        assert!(files.len() >= 5, "the sweep files: {files:?}");
        // `read_spec` is what `mdrl sweep` calls; cargo runs this test in the package root, the
        // directory the files' relative world paths (worlds/dev/office.json) are written from.
        for path in files {
            let spec = read_spec(&path).unwrap_or_else(|e| panic!("{e}"));
            let stem = path.file_stem().unwrap().to_string_lossy();
            assert_eq!(
                spec.name,
                stem,
                "{}: the name is the file's",
                path.display()
            );
            assert!(
                ordered.contains(&spec.name.as_str()),
                "{} is not in sweeps/ORDER",
                spec.name
            );
        }
    }
}
