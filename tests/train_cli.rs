//! `mdrl train` and `mdrl eval` end to end: a run directory with its files, a resumed run whose
//! metrics equal an uninterrupted one's, evaluation of the weights, and clear errors.

mod common;

use common::{TempDir, mdrl, ok};
use std::path::{Path, PathBuf};

fn refused(args: &[&str]) -> String {
    let output = mdrl(args);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    stderr.lines().last().unwrap_or_default().to_string()
}

/// `mdrl robot` with ports that do not exist and `args`: the one line it is refused with, which
/// must come before it opens anything.
fn refused_robot(args: &[&str]) -> String {
    let mut all = vec![
        "robot",
        "--kobuki",
        "/nonexistent-kobuki",
        "--ranges",
        "/nonexistent-ranges",
        "--depth",
        "tcp:127.0.0.1:9",
    ];
    all.extend_from_slice(args);
    refused(&all)
}

/// A small DQN config: learning after 40 steps, batches of 4, records every 40 steps.
/// `mdrl eval --weights WEIGHTS --world WORLD --steps STEPS` and `extra`: what it prints.
fn eval(weights: &Path, world: &str, steps: &str, extra: &[&str]) -> String {
    let mut args = vec![
        "eval",
        "--weights",
        weights.to_str().unwrap(),
        "--world",
        world,
        "--steps",
        steps,
    ];
    args.extend_from_slice(extra);
    ok(&args)
}

fn write_config(dir: &Path, steps: u64) -> PathBuf {
    let path = dir.join(format!("run-{steps}.json"));
    let config = format!(
        r#"{{"preset": "dqn-n8", "steps": {steps}, "learning_starts": 40, "metrics_window": 40, "checkpoint_every": 60,
            "memory": {{"stack_frames": 4, "replay_capacity": 500}}, "dqn": {{"batch_size": 4}}}}"#
    );
    std::fs::write(&path, config).unwrap();
    path
}

/// `mdrl train --config CONFIG --out OUT --quiet`, which must succeed.
fn train(config: &Path, out: &Path) {
    ok(&[
        "train",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
}

fn only_run(out: &Path) -> PathBuf {
    let runs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(runs.len(), 1, "{runs:?}");
    runs.into_iter().next().unwrap()
}

fn metrics(run: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_run_resumed_from_its_checkpoint_records_what_an_uninterrupted_run_records() {
    let tmp = TempDir::new("train");
    let (straight_out, split_out) = (tmp.0.join("straight"), tmp.0.join("split"));
    let long = write_config(&tmp.0, 120);
    train(&long, &straight_out);
    let straight = only_run(&straight_out);
    for file in [
        "config.json",
        "metrics.jsonl",
        "checkpoint.bin",
        "weights.mdrl",
        "weights.safetensors",
    ] {
        assert!(straight.join(file).is_file(), "{file} missing");
    }
    let name = straight.file_name().unwrap().to_str().unwrap();
    assert!(name.starts_with("simple__dqn__n4__1__"), "{name}");

    let short = write_config(&tmp.0, 60);
    train(&short, &split_out);
    let split = only_run(&split_out);
    assert_eq!(metrics(&split).len(), 1, "one window by step 60");
    ok(&[
        "train",
        "--resume",
        split.to_str().unwrap(),
        "--steps",
        "120",
        "--quiet",
    ]);

    let (a, b) = (metrics(&straight), metrics(&split));
    let steps: Vec<u64> = b.iter().map(|r| r["step"].as_u64().unwrap()).collect();
    assert_eq!(steps, [40, 80, 120], "each window once");
    for (x, y) in a.iter().zip(&b) {
        for name in [
            "charts/reward_window",
            "charts/coverage",
            "charts/collisions_per_1k",
            "charts/epsilon",
        ] {
            assert_eq!(x[name], y[name], "{name} at step {}", x["step"]);
        }
        let (lx, ly) = (
            x["losses/td_loss"].as_f64().unwrap_or(0.0),
            y["losses/td_loss"].as_f64().unwrap_or(0.0),
        );
        assert!((lx - ly).abs() < 1e-4, "td loss {lx} vs {ly}");
    }

    let weights = split.join("weights.mdrl");
    let report = eval(&weights, "complex", "50", &[]);
    assert!(
        report.contains("coverage") && report.contains("frozen"),
        "{report}"
    );
    let report = eval(&weights, "lab", "20", &["--learn"]);
    assert!(report.contains("still learning"), "{report}");
    // --trace: one line per step with what the policy saw and did.
    let trace = split.join("trace.jsonl");
    eval(
        &weights,
        "simple",
        "25",
        &["--trace", trace.to_str().unwrap()],
    );
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 25);
    for (i, line) in lines.iter().enumerate() {
        assert_eq!(line["step"], i as u64 + 1);
        assert_eq!(
            line["outputs"].as_array().unwrap().len(),
            3,
            "three Q values: {line}"
        );
        let action = line["action"].as_str().unwrap();
        assert!(["left", "right", "forward"].contains(&action), "{line}");
        // Frozen and greedy: the action is the one with the highest Q.
        let q: Vec<f64> = line["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let best = (0..3).max_by(|&a, &b| q[a].total_cmp(&q[b])).unwrap();
        assert_eq!(action, ["left", "right", "forward"][best], "{line}");
        // The paper's preset chooses every step; greedy, each choice is the best open action.
        assert_eq!(line["decision"], "greedy", "{line}");
        assert_eq!(line["greedy"], action, "{line}");
        assert!(line.get("planner_bearing").is_none(), "no planner: {line}");
    }

    assert!(
        refused(&[
            "train",
            "--resume",
            split.to_str().unwrap(),
            "--steps",
            "100"
        ])
        .contains("--steps")
    );
}

#[test]
fn a_run_that_keeps_its_weights_has_one_file_per_checkpoint_and_eval_reads_each_as_json() {
    let tmp = TempDir::new("train-keep");
    let config = tmp.0.join("keep.json");
    std::fs::write(
        &config,
        r#"{"preset": "dqn-n8", "steps": 130, "learning_starts": 40, "metrics_window": 40,
            "checkpoint_every": 60, "keep_weights": true,
            "memory": {"stack_frames": 2, "replay_capacity": 300}, "dqn": {"batch_size": 4}}"#,
    )
    .unwrap();
    let out = tmp.0.join("runs");
    train(&config, &out);
    let run = only_run(&out);
    let mut kept: Vec<String> = std::fs::read_dir(run.join("weights"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    kept.sort();
    // Checkpoints at 60 and 120, and the save at the end of the budget.
    assert_eq!(
        kept,
        [
            "step-0000060.mdrl",
            "step-0000120.mdrl",
            "step-0000130.mdrl"
        ]
    );
    for (file, steps) in [("step-0000060.mdrl", 60), ("step-0000130.mdrl", 130)] {
        let weights = run.join("weights").join(file);
        let line = eval(&weights, "simple", "30", &["--seed", "5", "--json"]);
        let result: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
        assert_eq!(result["trained_steps"], steps, "{line}");
        assert_eq!(result["steps"], 30);
        let coverage = result["coverage"].as_f64().unwrap();
        assert!(coverage > 0.0 && coverage <= 100.0, "{line}");
        assert!(result["collisions_per_1k"].as_f64().unwrap() >= 0.0);
    }
    assert_eq!(
        std::fs::read(run.join("weights/step-0000130.mdrl")).unwrap(),
        std::fs::read(run.join("weights.mdrl")).unwrap(),
        "the last kept file is the run's weights"
    );
}

#[test]
fn bad_training_input_gets_one_line_naming_it() {
    let tmp = TempDir::new("train-bad");
    assert!(refused(&["train", "--preset", "ppo"]).contains("--preset"));
    let unknown = tmp.0.join("unknown.json");
    std::fs::write(&unknown, r#"{"memory": {"stack_frame": 4}}"#).unwrap();
    let line = refused(&["train", "--config", unknown.to_str().unwrap()]);
    assert!(
        line.contains("--config") && line.contains("memory") && line.contains("stack_frame"),
        "{line}"
    );
    let out_of_range = tmp.0.join("range.json");
    std::fs::write(&out_of_range, r#"{"memory": {"stack_frames": 17}}"#).unwrap();
    assert!(
        refused(&["train", "--config", out_of_range.to_str().unwrap()])
            .contains("memory.stack_frames")
    );
    assert!(refused(&["train", "--config", "/nonexistent.json"]).contains("--config"));
    assert!(refused(&["train", "--resume", tmp.0.to_str().unwrap()]).contains("--resume"));
    assert!(refused(&["train", "--steps", "0"]).contains("--steps"));
    assert!(
        refused(&[
            "train",
            "--world",
            "atlantis",
            "--out",
            tmp.0.to_str().unwrap()
        ])
        .contains("--world")
    );
    let garbage = tmp.0.join("garbage.mdrl");
    std::fs::write(&garbage, b"garbage").unwrap();
    assert!(refused(&["eval", "--weights", garbage.to_str().unwrap()]).contains("--weights"));
}

#[test]
fn a_weights_file_with_any_byte_changed_is_refused_naming_it() {
    // The shipped DQN with one byte changed at positions across the file (the magic, the
    // header, the tensors, the checksum itself): `mdrl eval` and `mdrl robot` refuse it before
    // anything drives, naming the flag and the file.
    let tmp = TempDir::new("weights-damaged");
    let shipped = std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("web/models/dqn-simple.mdrl"),
    )
    .unwrap();
    let damaged = tmp.0.join("damaged.mdrl");
    let damaged_arg = damaged.to_str().unwrap();
    for at in [
        3,
        9,
        40,
        200,
        shipped.len() / 3,
        shipped.len() / 2,
        shipped.len() - 5,
        shipped.len() - 1,
    ] {
        let mut bytes = shipped.clone();
        bytes[at] ^= 0x04;
        std::fs::write(&damaged, &bytes).unwrap();
        let line = refused(&["eval", "--weights", damaged_arg, "--steps", "10"]);
        assert!(
            line.contains("--weights") && line.contains(damaged_arg),
            "byte {at}: {line}"
        );
        if at >= 8 {
            assert!(line.contains("damaged"), "byte {at}: {line}");
        }
    }
    let line = refused_robot(&["--weights", damaged_arg]);
    assert!(
        line.contains("--weights") && line.contains("damaged"),
        "{line}"
    );
}

#[test]
fn eval_can_drive_weights_with_another_action_choice_and_says_so() {
    // The shipped DQN with its turns held 5 steps: every run of one turn is whole holds.
    let tmp = TempDir::new("eval-choice");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("web/models/dqn-simple.mdrl");
    let weights = shipped.to_str().unwrap();
    let trace = tmp.0.join("trace.jsonl");
    let line = eval(
        &shipped,
        "simple",
        "400",
        &[
            "--seed",
            "3",
            "--turn-hold-steps",
            "5",
            "--json",
            "--trace",
            trace.to_str().unwrap(),
        ],
    );
    let summary: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    assert_eq!(
        summary["choice_override"]["turn_hold_steps"], 5,
        "{summary}"
    );
    let actions: Vec<String> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["action"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    let mut runs: Vec<usize> = Vec::new();
    for (i, action) in actions.iter().enumerate() {
        if action == "forward" {
            continue;
        }
        if i > 0 && actions[i - 1] == *action {
            *runs.last_mut().unwrap() += 1;
        } else {
            runs.push(1);
        }
    }
    if actions.last().is_some_and(|a| a != "forward") {
        runs.pop();
    }
    assert!(runs.len() > 3, "the policy turns: {runs:?}");
    assert!(runs.iter().all(|n| n % 5 == 0), "{runs:?}");
    // Bad values name their flag; the shield needs fusion options that weights of the paper's
    // preset lack.
    let config = write_config(&tmp.0, 60);
    train(&config, &tmp.0.join("paper"));
    let paper_weights = only_run(&tmp.0.join("paper")).join("weights.mdrl");
    assert!(
        refused(&[
            "eval",
            "--weights",
            paper_weights.to_str().unwrap(),
            "--bumper-shield",
            "on"
        ])
        .contains("--bumper-shield")
    );
    assert!(
        refused(&["eval", "--weights", weights, "--turn-commit-steps", "0"])
            .contains("--turn-commit-steps")
    );
    assert!(
        refused(&["eval", "--weights", weights, "--turn-hold-steps", "-1"])
            .contains("--turn-hold-steps")
    );
    assert!(
        refused(&["eval", "--weights", weights, "--bumper-shield", "yes"])
            .contains("--bumper-shield")
    );
}

#[test]
fn the_visit_window_of_a_drive_can_be_set_and_changes_what_the_band_shows() {
    // The shipped DQN draws the visit band, trained with a window of 1,000 steps. Held for one
    // step, nearly every cell is new again by the time the body looks at it; held for the whole
    // drive (0), only floor never entered is. The band the policy sees differs, so its Q values
    // do (its actions may not: the shipped weights barely act on the band, sweeps/FINDINGS.md):
    // if the flag were ignored, the two would be the same drive, value for value.
    let tmp = TempDir::new("eval-visit-window");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("web/models/dqn-simple.mdrl");
    let drive = |window: &str| {
        let trace = tmp.0.join(format!("trace-{window}.jsonl"));
        let line = eval(
            &shipped,
            "simple",
            "600",
            &[
                "--seed",
                "3",
                "--visit-window-steps",
                window,
                "--json",
                "--trace",
                trace.to_str().unwrap(),
            ],
        );
        let summary: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
        assert_eq!(
            summary["choice_override"]["visit_window_steps"].to_string(),
            window,
            "{summary}"
        );
        std::fs::read_to_string(&trace)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["outputs"].clone())
            .collect::<Vec<_>>()
    };
    let whole_drive = drive("0");
    let one_step = drive("1");
    assert_eq!(whole_drive.len(), 600);
    let differ = whole_drive
        .iter()
        .zip(&one_step)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differ > 100,
        "the Q values see another band on {differ} of 600 steps"
    );
    // The table says so, with no action-choice flag beside it.
    let table = eval(&shipped, "simple", "50", &["--visit-window-steps", "0"]);
    assert!(
        table.contains("visit window    0 steps") && !table.contains("action choice"),
        "{table}"
    );
    assert!(
        refused(&[
            "eval",
            "--weights",
            shipped.to_str().unwrap(),
            "--visit-window-steps",
            "-5"
        ])
        .contains("--visit-window-steps")
    );
}

#[test]
fn a_negative_depth_size_is_refused_naming_the_flag_not_taken_for_another_flag() {
    let weights =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("web/models/dqn-simple.mdrl");
    let line = refused_robot(&[
        "--depth-size",
        "-80x60",
        "--weights",
        weights.to_str().unwrap(),
    ]);
    assert!(
        line.contains("--depth-size") && line.contains("WIDTHxHEIGHT"),
        "{line}"
    );
    let line = refused(&["serve", "--robot-depth-size", "-80x60"]);
    assert!(line.contains("--robot-depth-size"), "{line}");
}

#[test]
fn off_a_terminal_the_progress_bar_stays_out_of_the_log() {
    // Standard error is a pipe here, as in a log file or CI: the run's lines are there, and no
    // bar, carriage return or cursor movement is.
    let tmp = TempDir::new("train-bar");
    let config = write_config(&tmp.0, 120);
    let output = mdrl(&[
        "train",
        "--config",
        config.to_str().unwrap(),
        "--out",
        tmp.0.join("out").to_str().unwrap(),
    ]);
    assert!(output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.starts_with("run directory "), "{stderr}");
    assert!(
        !stderr.contains('\r') && !stderr.contains('\u{1b}') && !stderr.contains("[#"),
        "{stderr:?}"
    );
    assert!(String::from_utf8_lossy(&output.stdout).contains("finished 120 steps"));
}
