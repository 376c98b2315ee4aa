//! `mdrl sweep` and `mdrl report` end to end: a tiny sweep (2 configs × 2 seeds × 300 steps)
//! trained, evaluated and reported; a sweep killed mid-run and run again, with no window
//! duplicated or missing and no finished run trained again; and bad sweep files refused by
//! field; and a run whose checkpoint was lost trained again from step 0.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{TempDir, mdrl, ok};
use serde_json::Value;

/// A sweep file of two small DQN configs (n = 1 and n = 4), `steps` each, two seeds, records
/// every 50 steps and checkpoints every 100.
fn write_sweep(dir: &Path, steps: u64) -> PathBuf {
    let config = |n: u32| {
        format!(
            r#"{{"preset": "dqn-n8", "steps": {steps}, "learning_starts": 50, "metrics_window": 50,
                "checkpoint_every": 100, "memory": {{"stack_frames": {n}, "replay_capacity": 500}},
                "dqn": {{"batch_size": 4}}}}"#
        )
    };
    let text = format!(
        r#"{{
        "name": "tiny",
        "configs": [{{"name": "n1", "config": {}}}, {{"name": "n4", "config": {}}}],
        "seeds": [1, 2],
        "checkpoint": {{"rule": "best_validation", "seeds": [900], "steps": 60, "epsilon": 0.05,
                        "max_collisions_per_1k": 1000}},
        "evaluation": {{"worlds": ["simple", "complex"], "seeds": [7, 8], "epsilons": [0, 0.05], "steps": 80}},
        "baselines": ["random", "forward", "wander"],
        "comparisons": [["n4", "n1"]]
    }}"#,
        config(1),
        config(4)
    );
    let path = dir.join(format!("tiny-{steps}.json"));
    std::fs::write(&path, text).unwrap();
    path
}

fn metric_steps(run: &Path) -> Vec<u64> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|line| {
            serde_json::from_str::<Value>(line).unwrap()["step"]
                .as_u64()
                .unwrap()
        })
        .collect()
}

/// The steps of the records written so far, skipping a line caught half-written.
fn steps_so_far(run: &Path) -> Vec<u64> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter_map(|line| serde_json::from_str::<Value>(line).ok()?["step"].as_u64())
        .collect()
}

fn run_record(run: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(run.join("run.json")).unwrap()).unwrap()
}

#[test]
fn a_tiny_sweep_trains_evaluates_and_reports() {
    let tmp = TempDir::new("sweep-tiny");
    let sweep = write_sweep(&tmp.0, 300);
    let out = tmp.0.join("tiny");
    ok(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    for config in ["n1", "n4"] {
        for seed in [1, 2] {
            let run = out.join(format!("runs/{config}/seed-{seed}"));
            assert_eq!(
                metric_steps(&run),
                (1..=6).map(|i| i * 50).collect::<Vec<_>>()
            );
            let record = run_record(&run);
            assert_eq!(record["finished"], true);
            assert!(record["segments"][0]["machine"]["cores"].as_u64().unwrap() >= 1);
            assert!(!record["segments"][0]["commit"].as_str().unwrap().is_empty());
            let choice: Value =
                serde_json::from_slice(&std::fs::read(run.join("choice.json")).unwrap()).unwrap();
            assert_eq!(
                choice["candidates"].as_array().unwrap().len(),
                3,
                "checkpoints 100, 200, 300"
            );
            // 2 worlds × 2 ε × 2 seeds.
            assert_eq!(std::fs::read_dir(run.join("eval")).unwrap().count(), 8);
        }
    }
    // The same sweep again does nothing: every file says it is done.
    let before = std::fs::read(out.join("runs/n1/seed-1/run.json")).unwrap();
    ok(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        std::fs::read(out.join("runs/n1/seed-1/run.json")).unwrap(),
        before
    );

    let printed = ok(&["report", out.to_str().unwrap()]);
    let report = out.join("report");
    for name in [
        "summary.md",
        "curves.csv",
        "evaluation.csv",
        "evaluations.csv",
        "improvement.csv",
        "pooled.csv",
        "curves-reward_window.svg",
        "curves-reward_window.png",
        "curves-coverage.svg",
    ] {
        assert!(
            report.join(name).is_file(),
            "{name} missing; printed {printed}"
        );
    }
    let table = std::fs::read_to_string(report.join("evaluation.csv")).unwrap();
    assert!(
        table.lines().next().unwrap().ends_with(
            ",distance_iqm,distance_low,distance_high,per_metre_iqm,per_metre_low,per_metre_high"
        ),
        "{table}"
    );
    // 2 worlds × 2 ε × (2 configs + 3 baselines), each over 2 runs × 2 seeds.
    let rows: Vec<&str> = table.lines().skip(1).collect();
    assert_eq!(rows.len(), 20, "{table}");
    assert!(
        rows.iter()
            .all(|r| r.split(',').nth(4) == Some("2") && r.split(',').nth(5) == Some("2")),
        "{table}"
    );
    // Constant forward has no random choices: every replica scores the same, so its interval
    // is a point.
    let forward = rows.iter().find(|r| r.contains(",forward,")).unwrap();
    let cells: Vec<&str> = forward.split(',').collect();
    assert_eq!((cells[6], cells[7]), (cells[7], cells[8]), "{forward}");
    let drives = std::fs::read_to_string(report.join("evaluations.csv")).unwrap();
    assert_eq!(
        drives.lines().count(),
        1 + 4 * 8 + 3 * 2 * 4,
        "a line per drive"
    );
    let improvement = std::fs::read_to_string(report.join("improvement.csv")).unwrap();
    assert_eq!(
        improvement.lines().count(),
        1 + 4 + 2,
        "n4 against n1 per world and ε, and per ε across the world not trained in"
    );
    // `complex` is the one world not trained in: 2 ε × (2 configs + 3 baselines), each a
    // multiple of wander's coverage there, wander's own 1 (every replica is divided by the
    // replicas' mean, so their IQM sits at it to rounding, and forward covers less).
    let pooled = std::fs::read_to_string(report.join("pooled.csv")).unwrap();
    let rows: Vec<Vec<&str>> = pooled
        .lines()
        .skip(1)
        .map(|r| r.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 10, "{pooled}");
    assert!(
        rows.iter().all(|r| r[0] == "complex" && r[5] == "2"),
        "{pooled}"
    );
    let relative = |policy: &str| -> f64 {
        let row = rows.iter().find(|r| r[2] == policy).unwrap();
        row[6].parse().unwrap()
    };
    assert!((relative("wander") - 1.0).abs() < 0.2, "{pooled}");
    assert!(relative("forward") < relative("wander"), "{pooled}");
    let summary = std::fs::read_to_string(report.join("summary.md")).unwrap();
    for needle in [
        "## Protocol",
        "### `complex`, learnt policies at ε = 0.05",
        "wander (baseline)",
        "## Probability of improvement",
        "### Across the worlds not trained in (`complex`): coverage as a multiple of `wander`'s",
        "2 of 2",
        "(curves-coverage.svg)",
    ] {
        assert!(
            summary.contains(needle),
            "summary lacks {needle:?}:\n{summary}"
        );
    }
    let curves = std::fs::read_to_string(report.join("curves.csv")).unwrap();
    assert_eq!(
        curves.lines().count(),
        1 + 2 * 5 * 6,
        "2 configs × 5 metrics × 6 windows"
    );

    // Each interval resamples with a stream of its own: a window more in one run's curves (as
    // while a run trains) moves no interval of the evaluation tables, and a redraw of the same
    // files is the same report.
    let improvement_before = improvement.clone();
    let metrics = out.join("runs/n1/seed-1/metrics.jsonl");
    let text = std::fs::read_to_string(&metrics).unwrap();
    let mut last: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    last["step"] = (last["step"].as_u64().unwrap() + 50).into();
    std::fs::write(&metrics, format!("{text}{last}\n")).unwrap();
    ok(&["report", out.to_str().unwrap()]);
    assert_eq!(
        std::fs::read_to_string(report.join("evaluation.csv")).unwrap(),
        table
    );
    assert_eq!(
        std::fs::read_to_string(report.join("improvement.csv")).unwrap(),
        improvement_before
    );
    assert_ne!(
        std::fs::read_to_string(report.join("curves.csv")).unwrap(),
        curves
    );
}

#[test]
fn a_killed_sweep_resumes_without_duplicating_or_losing_a_window() {
    let tmp = TempDir::new("sweep-kill");
    let sweep = write_sweep(&tmp.0, 600);
    let out = tmp.0.join("tiny");
    let mut child = Command::new(env!("CARGO_BIN_EXE_mdrl"))
        .args([
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it once the first run is finished and the second has a checkpoint and metrics
    // beyond it: mid-run, with work since its checkpoint that must be dropped and redone.
    let first = out.join("runs/n1/seed-1");
    let second = out.join("runs/n4/seed-1");
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let first_done = std::fs::read(first.join("run.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<Value>(&b).ok())
            .is_some_and(|r| r["finished"] == true);
        let second_mid = second.join("checkpoint.bin").is_file()
            && steps_so_far(&second)
                .last()
                .is_some_and(|&s| !s.is_multiple_of(100) && s < 600);
        if first_done && second_mid {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the sweep never reached the middle of its second run"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before it could be killed"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let first_metrics = std::fs::read(first.join("metrics.jsonl")).unwrap();

    ok(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let windows: Vec<u64> = (1..=12).map(|i| i * 50).collect();
    for config in ["n1", "n4"] {
        for seed in [1, 2] {
            let run = out.join(format!("runs/{config}/seed-{seed}"));
            assert_eq!(metric_steps(&run), windows, "{config} seed {seed}");
            assert_eq!(run_record(&run)["finished"], true);
        }
    }
    assert_eq!(
        std::fs::read(first.join("metrics.jsonl")).unwrap(),
        first_metrics,
        "not retrained"
    );
    assert_eq!(run_record(&first)["segments"].as_array().unwrap().len(), 1);
    let resumed = run_record(&second);
    let segments = resumed["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 2, "trained, killed, resumed: {resumed}");
    let resumed_from = segments[1]["from_step"].as_u64().unwrap();
    assert!(
        resumed_from > 0 && resumed_from.is_multiple_of(100),
        "resumed from its checkpoint: {resumed}"
    );
}

#[test]
fn bad_sweep_files_are_refused_naming_the_field() {
    let tmp = TempDir::new("sweep-bad");
    let good = std::fs::read_to_string(write_sweep(&tmp.0, 300)).unwrap();
    let refused = |text: &str| {
        let path = tmp.0.join("bad.json");
        std::fs::write(&path, text).unwrap();
        let output = mdrl(&[
            "sweep",
            path.to_str().unwrap(),
            "--out",
            tmp.0.join("out").to_str().unwrap(),
        ]);
        assert_eq!(output.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(!stderr.contains("panicked"), "{stderr}");
        stderr
    };
    let e = refused(&good.replace("\"batch_size\": 4", "\"batch_size\": 0"));
    assert!(e.contains("configs[0].config.dqn.batch_size"), "{e}");
    let e = refused(&good.replace("\"seeds\": [900]", "\"seeds\": [7]"));
    assert!(e.contains("checkpoint.seeds[0]"), "{e}");
    let e = refused(&good.replace("\"complex\"]", "\"atlantis\"]"));
    assert!(e.contains("evaluation.worlds[1]"), "{e}");
    let e = refused("{\"name\": \"x\"}");
    assert!(e.contains("configs"), "{e}");
    // Slurm's options without the Slurm executor, and a Slurm value that would break its
    // script line, are refused naming the flag.
    let good_path = tmp.0.join("good-flags.json");
    std::fs::write(&good_path, &good).unwrap();
    let out_dir = tmp.0.join("out");
    let with_flags = |flags: &[&str]| {
        let mut args = vec![
            "sweep",
            good_path.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ];
        args.extend_from_slice(flags);
        let output = mdrl(&args);
        assert_eq!(output.status.code(), Some(2));
        String::from_utf8_lossy(&output.stderr).into_owned()
    };
    let e = with_flags(&["--partition", "gpu"]);
    assert!(e.contains("--partition is for --executor slurm"), "{e}");
    let e = with_flags(&["--executor", "slurm", "--time", "2 hours"]);
    assert!(e.contains("--time"), "{e}");
    assert!(
        !tmp.0.join("out").exists(),
        "nothing written for a refused sweep"
    );

    // Once a sweep has started, its protocol is fixed: the same name with other seeds is refused.
    let out = tmp.0.join("started");
    let path = tmp.0.join("good.json");
    std::fs::write(&path, good.replace("\"steps\": 300", "\"steps\": 60")).unwrap();
    ok(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    std::fs::write(
        &path,
        good.replace("\"steps\": 300", "\"steps\": 60")
            .replace("[7, 8]", "[7, 9]"),
    )
    .unwrap();
    let output = mdrl(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("differs from") && stderr.contains("sweep.json"),
        "{stderr}"
    );
    let e = mdrl(&["report", tmp.0.join("nothing").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&e.stderr).contains("SWEEP_DIR"));
}

/// A one-run sweep (one config, one seed, 60 steps, the final weights, one 20-step drive).
fn write_small_sweep(dir: &Path) -> PathBuf {
    let text = r#"{
        "name": "pinned",
        "configs": [{"name": "n1", "config": {"preset": "dqn-n1", "steps": 60, "learning_starts": 20,
            "metrics_window": 20, "checkpoint_every": 60, "memory": {"replay_capacity": 100},
            "dqn": {"batch_size": 4}}}],
        "seeds": [3],
        "checkpoint": {"rule": "final"},
        "evaluation": {"worlds": ["simple"], "seeds": [7], "epsilons": [0], "steps": 20},
        "baselines": ["forward"]
    }"#;
    let path = dir.join("pinned.json");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_sweep_trains_with_the_settings_pinned_when_it_started_not_todays_preset() {
    let tmp = TempDir::new("sweep-pinned");
    let sweep = write_small_sweep(&tmp.0);
    let fresh = tmp.0.join("fresh");
    ok(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        fresh.to_str().unwrap(),
    ]);
    let pinned: Value =
        serde_json::from_slice(&std::fs::read(fresh.join("configs/n1.json")).unwrap()).unwrap();
    let mut trained: Value =
        serde_json::from_slice(&std::fs::read(fresh.join("runs/n1/seed-3/config.json")).unwrap())
            .unwrap();
    assert_eq!(trained["seed"], 3);
    trained["seed"] = 0.into();
    assert_eq!(
        pinned, trained,
        "the pinned config is the one trained, seed aside"
    );

    // A sweep whose config was pinned with other settings (as when a preset has changed since
    // it started) trains with the pinned ones, and says so.
    let old = tmp.0.join("old");
    let mut older = pinned.clone();
    older["dqn"]["learning_rate"] = 0.000123.into();
    std::fs::create_dir_all(old.join("configs")).unwrap();
    std::fs::write(old.join("configs/n1.json"), older.to_string()).unwrap();
    let output = mdrl(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        old.to_str().unwrap(),
    ]);
    assert!(output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("changed since this sweep started"),
        "{stderr}"
    );
    let trained: Value =
        serde_json::from_slice(&std::fs::read(old.join("runs/n1/seed-3/config.json")).unwrap())
            .unwrap();
    assert_eq!(trained["dqn"]["learning_rate"], 0.000123);

    // A damaged pinned config is refused, naming its file.
    let damaged = tmp.0.join("damaged");
    std::fs::create_dir_all(damaged.join("configs")).unwrap();
    std::fs::write(damaged.join("configs/n1.json"), "{\"steps\": ").unwrap();
    let output = mdrl(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        damaged.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("configs/n1.json"));
    assert!(!damaged.join("runs").exists(), "nothing trained");
}

#[test]
fn a_run_whose_checkpoint_was_lost_trains_again_from_the_start_and_drops_its_old_drives() {
    let tmp = TempDir::new("sweep-lost");
    let sweep = write_small_sweep(&tmp.0);
    let out = tmp.0.join("out");
    let args = [
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    ok(&args);
    let run = out.join("runs/n1/seed-3");
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let drive = run.join("eval/simple__eps-0__seed-7.json");
    let evaluated = std::fs::read(&drive).unwrap();

    // What a machine that kept only the committed text files leaves: a record of an unfinished
    // run, its first window, and drives of weights that are gone.
    let mut record = run_record(&run);
    record["finished"] = false.into();
    record["steps"] = 20.into();
    std::fs::write(run.join("run.json"), record.to_string()).unwrap();
    std::fs::write(
        run.join("metrics.jsonl"),
        format!("{}\n", metrics.lines().next().unwrap()),
    )
    .unwrap();
    let _ = std::fs::remove_file(run.join("checkpoint.bin"));
    let _ = std::fs::remove_dir_all(run.join("weights"));
    std::fs::write(&drive, "{\"stale\": true}").unwrap();

    ok(&args);
    // The same seeded run again, window for window (steps per second aside: a clock's).
    let without_clock = |text: &str| -> Vec<Value> {
        text.lines()
            .map(|line| {
                let mut record: Value = serde_json::from_str(line).unwrap();
                record.as_object_mut().unwrap().remove("charts/SPS");
                record
            })
            .collect()
    };
    assert_eq!(
        without_clock(&std::fs::read_to_string(run.join("metrics.jsonl")).unwrap()),
        without_clock(&metrics),
        "trained again from step 0, every window once"
    );
    let record = run_record(&run);
    assert_eq!(record["finished"], true);
    let segments = record["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 1, "the lost segment is dropped: {record}");
    assert_eq!(segments[0]["from_step"], 0);
    assert_eq!(
        std::fs::read(&drive).unwrap(),
        evaluated,
        "the drive of the lost weights is made again"
    );
}

#[test]
fn a_finished_run_copied_into_a_sweep_that_asks_for_more_steps_trains_on_to_them() {
    // The small sweep's run of 60 steps, copied into a sweep whose config asks for 120: it goes
    // on from its checkpoint, and its windows are those of a run of 120 steps from the start.
    let tmp = TempDir::new("sweep-longer");
    let short = write_small_sweep(&tmp.0);
    let long = tmp.0.join("longer.json");
    std::fs::write(
        &long,
        std::fs::read_to_string(&short)
            .unwrap()
            .replace("\"steps\": 60", "\"steps\": 120"),
    )
    .unwrap();
    let sweep = |file: &Path, out: &Path| {
        ok(&[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let (first, extended, straight) = (
        tmp.0.join("first"),
        tmp.0.join("extended"),
        tmp.0.join("straight"),
    );
    sweep(&short, &first);
    sweep(&long, &straight);
    let run = "runs/n1/seed-3";
    // The longer sweep's config is pinned before the shorter run is copied in (a sweep pins
    // what its first trained run was trained with where it finds no pinned config).
    std::fs::create_dir_all(extended.join("configs")).unwrap();
    std::fs::copy(
        straight.join("configs/n1.json"),
        extended.join("configs/n1.json"),
    )
    .unwrap();
    std::fs::create_dir_all(extended.join("runs/n1")).unwrap();
    let copied = copy_dir(&first.join(run), &extended.join(run));
    assert!(copied.join("checkpoint.bin").is_file());
    assert_eq!(run_record(&copied)["steps"], 60);
    sweep(&long, &extended);

    let without_clock = |run: &Path| -> Vec<Value> {
        std::fs::read_to_string(run.join("metrics.jsonl"))
            .unwrap()
            .lines()
            .map(|line| {
                let mut record: Value = serde_json::from_str(line).unwrap();
                record.as_object_mut().unwrap().remove("charts/SPS");
                record
            })
            .collect()
    };
    assert_eq!(metric_steps(&copied), [20, 40, 60, 80, 100, 120]);
    assert_eq!(
        without_clock(&copied),
        without_clock(&straight.join(run)),
        "the windows of a 120-step run"
    );
    let record = run_record(&copied);
    assert_eq!(
        (record["finished"].clone(), record["steps"].clone()),
        (true.into(), 120.into())
    );
    let segments = record["segments"].as_array().unwrap();
    assert_eq!(
        (
            segments[1]["from_step"].clone(),
            segments[1]["to_step"].clone()
        ),
        (60.into(), 120.into()),
        "{record}"
    );
    // The final weights are now step 120's, and its drive was made again from them.
    let choice: Value =
        serde_json::from_slice(&std::fs::read(copied.join("choice.json")).unwrap()).unwrap();
    let straight_choice: Value =
        serde_json::from_slice(&std::fs::read(straight.join(run).join("choice.json")).unwrap())
            .unwrap();
    assert_eq!(choice, straight_choice);
    let drive = "eval/simple__eps-0__seed-7.json";
    assert_eq!(
        std::fs::read(copied.join(drive)).unwrap(),
        std::fs::read(straight.join(run).join(drive)).unwrap()
    );
}

/// Copies the run directory `from` to `to` (files and the folders in it), returning `to`.
fn copy_dir(from: &Path, to: &Path) -> PathBuf {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
    to.to_path_buf()
}
