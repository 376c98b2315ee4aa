//! `mdrl sweep --executor slurm` against a real Slurm: a single-node cluster that
//! `bash scripts/slurm_test.sh` installs (Debian's slurm-wlm and munge), starts, points these
//! tests at with SLURM_CONF, and stops. They are ignored by a plain `cargo test`, which has no
//! cluster; the script runs them with `--ignored`.
//!
//! - A 2 config × 2 seed sweep goes through the training array and the dependent evaluation
//!   array, and `mdrl report` gives the same tables as the local executor, byte for byte.
//! - A task requeued mid-run (by `scontrol requeue`, as a preemption does) and one warned of
//!   its time limit (SIGTERM to the batch shell, as `--signal=B:TERM@120` does) resume from
//!   their checkpoints: no window is duplicated or missing.
//! - A failed task shows its log's tail in `mdrl sweep --status`.
//! - A partition that does not exist, and sbatch missing from PATH, get one line, and no sweep
//!   directory is made.
//! - `mdrl serve --executor slurm`: a run started through the API is a Slurm job; its SSE
//!   stream shows progress; stop checkpoints it, resume submits it again, a restarted server
//!   follows the job on, and it finishes with every window once. A run Slurm refuses gets a 422 naming sbatch's reason, and no run.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{ServeProcess, TempDir, follow_events, get_json, mdrl, ok, post_json};
use serde_json::Value;

/// How long a short sweep may take on a loaded 2-core machine.
const SWEEP_DEADLINE: Duration = Duration::from_secs(600);

/// A sweep file: `configs` small DQN configs (n = 1 and n = 4) of `steps` steps, `seeds`,
/// windows of 50 steps, checkpoints every 100; with the baselines when `baselines`.
fn write_sweep(
    dir: &Path,
    name: &str,
    steps: u64,
    configs: usize,
    seeds: &[u64],
    extra_world: Option<&Path>,
) -> PathBuf {
    let config = |n: u32| {
        format!(
            r#"{{"name": "n{n}", "config": {{"preset": "dqn-n8", "steps": {steps}, "learning_starts": 50,
                "metrics_window": 50, "checkpoint_every": 100,
                "memory": {{"stack_frames": {n}, "replay_capacity": 500}}, "dqn": {{"batch_size": 4}}}}}}"#
        )
    };
    let configs: Vec<String> = [1, 4].into_iter().take(configs).map(config).collect();
    let mut worlds = vec!["\"simple\"".to_string(), "\"complex\"".to_string()];
    if let Some(world) = extra_world {
        worlds.push(format!("{:?}", world.display().to_string()));
    }
    let seeds: Vec<String> = seeds.iter().map(u64::to_string).collect();
    let baselines = if configs.len() > 1 {
        r#"["random", "forward", "wander"]"#
    } else {
        "[]"
    };
    let comparisons = if configs.len() > 1 {
        r#"[["n4", "n1"]]"#
    } else {
        "[]"
    };
    let text = format!(
        r#"{{
        "name": "{name}",
        "configs": [{}],
        "seeds": [{}],
        "checkpoint": {{"rule": "best_validation", "seeds": [900], "steps": 60, "epsilon": 0.05,
                        "max_collisions_per_1k": 1000}},
        "evaluation": {{"worlds": [{}], "seeds": [7, 8], "epsilons": [0, 0.05], "steps": 80}},
        "baselines": {baselines},
        "comparisons": {comparisons}
    }}"#,
        configs.join(", "),
        seeds.join(", "),
        worlds.join(", ")
    );
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, text).unwrap();
    path
}

/// `mdrl sweep SWEEP --out OUT` with `extra`, which must succeed; its standard output.
fn sweep_ok(sweep: &Path, out: &Path, extra: &[&str]) -> String {
    let mut all = vec![
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(extra);
    ok(&all)
}

/// Submits `sweep` into `out` with `args`; the training and evaluation job ids.
fn submit(sweep: &Path, out: &Path, args: &[&str]) -> (String, String) {
    let mut all = vec!["--executor", "slurm"];
    all.extend_from_slice(args);
    let printed = sweep_ok(sweep, out, &all);
    let record: Value =
        serde_json::from_slice(&std::fs::read(out.join("slurm/jobs.json")).unwrap()).unwrap();
    let last = record["submissions"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    let (train, evaluate) = (
        last["train_job"].as_str().unwrap().to_string(),
        last["evaluate_job"].as_str().unwrap().to_string(),
    );
    assert!(
        printed.contains(&train) && printed.contains(&evaluate),
        "{printed}"
    );
    (train, evaluate)
}

/// Runs a Slurm client command; its standard output.
fn slurm(tool: &str, args: &[&str]) -> String {
    let output = Command::new(tool)
        .args(args)
        .output()
        .expect("a Slurm client runs");
    assert!(
        output.status.success(),
        "{tool} {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// squeue's state of a job or array task, or None once Slurm no longer holds it.
fn queue_state(job: &str) -> Option<String> {
    let printed = slurm("squeue", &["-h", "-r", "-j", job, "-o", "%T"]);
    printed.lines().next().map(|s| s.trim().to_string())
}

/// Polls `condition` until it holds, failing with `what` at `deadline`.
fn wait_for(what: &str, deadline: Duration, mut condition: impl FnMut() -> bool) {
    let start = Instant::now();
    while !condition() {
        assert!(start.elapsed() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Waits until Slurm holds none of `jobs`.
fn wait_gone(jobs: &[&str]) {
    for job in jobs {
        wait_for(&format!("job {job} to end"), SWEEP_DEADLINE, || {
            queue_state(job).is_none()
        });
    }
}

fn metric_steps(run: &Path) -> Vec<u64> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter_map(|line| serde_json::from_str::<Value>(line).ok()?["step"].as_u64())
        .collect()
}

fn report_tables(dir: &Path) -> Vec<(String, Vec<u8>)> {
    ok(&["report", dir.to_str().unwrap()]);
    [
        "evaluation.csv",
        "evaluations.csv",
        "improvement.csv",
        "curves.csv",
    ]
    .into_iter()
    .map(|name| {
        (
            name.to_string(),
            std::fs::read(dir.join("report").join(name)).unwrap(),
        )
    })
    .collect()
}

#[test]
#[ignore = "needs a running Slurm: bash scripts/slurm_test.sh"]
fn a_sweep_runs_as_a_job_array_then_a_dependent_evaluation_and_reports_as_the_local_executor() {
    let tmp = TempDir::new("slurm-sweep");
    let sweep = write_sweep(&tmp.0, "tiny", 300, 2, &[1, 2], None);
    let on_slurm = tmp.0.join("on-slurm");
    let (train, evaluate) = submit(&sweep, &on_slurm, &["--jobs", "2"]);
    let script = std::fs::read_to_string(on_slurm.join("slurm/train.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-3%2"), "{script}");
    let script = std::fs::read_to_string(on_slurm.join("slurm/evaluate.sbatch")).unwrap();
    // 6 baseline replicas and 4 runs.
    assert!(script.contains("#SBATCH --array=0-9%2"), "{script}");
    // The evaluation waits for the whole training array.
    let dependency = slurm("squeue", &["-h", "-j", &evaluate, "-o", "%E"]);
    assert!(
        dependency.is_empty() || dependency.contains(&train),
        "evaluation's dependency: {dependency}"
    );
    wait_gone(&[&train, &evaluate]);

    let status = sweep_ok(&sweep, &on_slurm, &["--status"]);
    for config in ["n1", "n4"] {
        for seed in [1, 2] {
            let line = status
                .lines()
                .find(|l| l.starts_with(&format!("{config} seed {seed}:")))
                .unwrap_or_else(|| panic!("no line for {config} seed {seed}:\n{status}"));
            assert!(
                line.contains("trained 300 steps; 8 of 8 evaluation drives"),
                "{line}"
            );
            assert!(line.contains(&format!("train {train}_")), "{line}");
            assert!(!line.contains("FAILED"), "{line}");
        }
    }

    let local = tmp.0.join("local");
    sweep_ok(&sweep, &local, &["--jobs", "2"]);
    for ((name, slurm_table), (_, local_table)) in report_tables(&on_slurm)
        .into_iter()
        .zip(report_tables(&local))
    {
        assert!(
            slurm_table == local_table,
            "{name} differs between the executors:\n{}\n---\n{}",
            String::from_utf8_lossy(&slurm_table),
            String::from_utf8_lossy(&local_table)
        );
    }
}

#[test]
#[ignore = "needs a running Slurm: bash scripts/slurm_test.sh"]
fn requeued_and_time_warned_tasks_resume_from_their_checkpoints_with_every_window_once() {
    let tmp = TempDir::new("slurm-requeue");
    let sweep = write_sweep(&tmp.0, "long", 2500, 1, &[1], None);
    let out = tmp.0.join("long");
    let (train, evaluate) = submit(&sweep, &out, &[]);
    let task = format!("{train}_0");
    let run = out.join("runs/n1/seed-1");
    // Once the requeued task waits (its processes have ended, so its checkpoint is written),
    // the step it saved; then it starts again and trains on past it. Slurm holds a requeued
    // job back (BeginTime, two minutes); the test lets it start in 3 s instead. Not at once:
    // slurmd refuses a job's credential issued in the same second as its revocation at the
    // requeue, and the task would fail.
    let stopped_then_started_again = || {
        wait_for("the requeued task to wait", SWEEP_DEADLINE, || {
            queue_state(&task).as_deref() == Some("PENDING")
        });
        let saved = run_record(&run)["steps"].as_u64().unwrap();
        slurm(
            "scontrol",
            &["update", &format!("JobId={task}"), "StartTime=now+3"],
        );
        wait_for(
            "the task to train past its checkpoint",
            SWEEP_DEADLINE,
            || {
                let trained_on = metric_steps(&run).last().is_some_and(|&s| s > saved + 150);
                // A task that ended without training on failed: say why, now.
                assert!(
                    trained_on || queue_state(&task).is_some(),
                    "the requeued task ended:\n{}",
                    std::fs::read_to_string(out.join(format!("slurm/logs/train-{task}.log")))
                        .unwrap_or_default()
                );
                trained_on
            },
        );
        saved
    };

    // A preemption's requeue: Slurm sends SIGTERM to the task and queues it again.
    wait_for("a few windows", SWEEP_DEADLINE, || {
        metric_steps(&run).len() >= 4
    });
    slurm("scontrol", &["requeue", &task]);
    let first_stop = stopped_then_started_again();
    // The time limit's warning: SIGTERM to the batch shell only; the script requeues itself.
    slurm("scancel", &["--signal=TERM", "--batch", &task]);
    let second_stop = stopped_then_started_again();
    assert!(first_stop > 0 && second_stop > first_stop);
    wait_gone(&[&train, &evaluate]);

    assert_eq!(
        metric_steps(&run),
        (1..=50).map(|i| i * 50).collect::<Vec<_>>(),
        "every window once"
    );
    let record = run_record(&run);
    assert_eq!(record["finished"], true);
    let segments: Vec<(u64, u64)> = record["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s["from_step"].as_u64().unwrap(),
                s["to_step"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        segments,
        vec![
            (0, first_stop),
            (first_stop, second_stop),
            (second_stop, 2500)
        ]
    );
    let log = std::fs::read_to_string(out.join(format!("slurm/logs/train-{task}.log"))).unwrap();
    assert!(log.contains("restart 2"), "{log}");
    assert!(
        log.contains("requeued to resume from the checkpoint"),
        "{log}"
    );
    // The evaluation ran on the finished run.
    assert_eq!(std::fs::read_dir(run.join("eval")).unwrap().count(), 8);
}

fn run_record(run: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(run.join("run.json")).unwrap()).unwrap()
}

#[test]
#[ignore = "needs a running Slurm: bash scripts/slurm_test.sh"]
fn a_failed_task_shows_the_tail_of_its_log_in_the_status() {
    let tmp = TempDir::new("slurm-failed");
    // An evaluation world that is there when the sweep is submitted and gone when it runs.
    let world = tmp.0.join("vanishing-world.json");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds/simple.json"),
        &world,
    )
    .unwrap();
    let sweep = write_sweep(&tmp.0, "vanishing", 300, 1, &[1], Some(&world));
    let out = tmp.0.join("vanishing");
    // Held at submission, so the world is gone before any task starts.
    let (train, evaluate) = submit(&sweep, &out, &["--sbatch-arg=--hold"]);
    std::fs::remove_file(&world).unwrap();
    slurm("scontrol", &["release", &train]);
    wait_for("the training task to fail", SWEEP_DEADLINE, || {
        queue_state(&format!("{train}_0")).is_none()
    });
    let status = sweep_ok(&sweep, &out, &["--status"]);
    let lines: Vec<&str> = status.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.starts_with("n1 seed 1:"))
        .unwrap_or_else(|| panic!("{status}"));
    assert!(
        lines[at].contains(&format!("train {train}_0 FAILED")),
        "{status}"
    );
    assert!(
        lines[at + 1..]
            .iter()
            .take_while(|l| l.starts_with("    "))
            .any(|l| l.starts_with("    | ") && l.contains("vanishing-world.json")),
        "the log's tail names the missing world:\n{status}"
    );
    slurm("scancel", &[&train, &evaluate]);
}

#[test]
#[ignore = "needs a running Slurm: bash scripts/slurm_test.sh"]
fn a_partition_that_does_not_exist_or_no_sbatch_gets_one_line_and_writes_nothing() {
    let tmp = TempDir::new("slurm-refused");
    let sweep = write_sweep(&tmp.0, "refused", 300, 1, &[1], None);
    let out = tmp.0.join("refused");
    let refused = mdrl(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--executor",
        "slurm",
        "--partition",
        "no-such-partition",
    ]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("no-such-partition") || stderr.contains("partition"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing written for a refused sweep");

    let no_sbatch = Command::new(env!("CARGO_BIN_EXE_mdrl"))
        .args([
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--executor",
            "slurm",
        ])
        .env("PATH", tmp.0.join("empty-bin"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&no_sbatch.stderr);
    assert!(!no_sbatch.status.success());
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("sbatch is not on PATH"), "{stderr}");
    assert!(!out.exists(), "nothing written without sbatch");
}

/// `mdrl serve --executor slurm` on a free port with `data` and `extra` flags.
struct Server;

impl Server {
    fn start(data: &Path, extra: &[&str]) -> ServeProcess {
        let mut args = vec!["--executor", "slurm"];
        args.extend_from_slice(extra);
        ServeProcess::start(data, &args)
    }
}

const SERVER_RUN: &str = r#"{"preset": "dqn-n8", "world": "simple", "steps": 2000, "seed": 3,
    "learning_starts": 50, "metrics_window": 50, "checkpoint_every": 100,
    "memory": {"stack_frames": 1, "replay_capacity": 500}, "dqn": {"batch_size": 4}}"#;

#[test]
#[ignore = "needs a running Slurm: bash scripts/slurm_test.sh"]
fn the_server_runs_a_run_as_a_slurm_job_follows_it_live_and_stops_and_resumes_it() {
    let tmp = TempDir::new("slurm-serve");
    let data = tmp.0.join("data");
    let server = Server::start(&data, &[]);
    let (code, run) = post_json(&format!("{}/api/runs", server.url), SERVER_RUN);
    assert_eq!(code, 201, "{run}");
    let id = run["id"].as_str().unwrap().to_string();
    let dir = data.join("runs").join(&id);
    let job: Value =
        serde_json::from_slice(&std::fs::read(dir.join("slurm-job.json")).unwrap()).unwrap();
    let job = job["job"].as_str().unwrap().to_string();
    // It is Slurm's job, not a thread of the server.
    wait_for("the job to be queued or running", SWEEP_DEADLINE, || {
        queue_state(&job).is_some() || dir.join("metrics.jsonl").exists()
    });

    // The SSE stream follows it: running, then progress with metrics.
    let events = follow_events(&server.url, &id, |name, v| {
        name == "progress" && v["step"].as_u64().is_some_and(|s| s >= 300)
    });
    assert!(
        events
            .iter()
            .any(|(n, v)| n == "status" && v["status"] == "running"),
        "{events:?}"
    );
    let progress = &events.last().unwrap().1;
    assert_eq!(progress["steps"], 2000);
    assert!(
        progress["metrics"]["charts/coverage"].is_number(),
        "{progress}"
    );

    // Stop: scancel --signal=TERM; the run checkpoints and ends stopped.
    let (code, _) = post_json(&format!("{}/api/runs/{id}/stop", server.url), "");
    assert_eq!(code, 202, "accepted: the job checkpoints first");
    wait_for("the run to stop", SWEEP_DEADLINE, || {
        get_json(&format!("{}/api/runs/{id}", server.url)).1["status"] == "stopped"
    });
    let (_, stopped) = get_json(&format!("{}/api/runs/{id}", server.url));
    let at = stopped["step"].as_u64().unwrap();
    assert!(at > 0 && at < 2000, "{stopped}");
    assert!(queue_state(&job).is_none(), "the job is gone");

    // Resume: a new job, from the checkpoint.
    let (code, resumed) = post_json(&format!("{}/api/runs/{id}/resume", server.url), "");
    assert_eq!(code, 200, "{resumed}");
    follow_events(&server.url, &id, |name, v| {
        name == "progress" && v["step"].as_u64().is_some_and(|s| s > at + 100)
    });
    // The server dies; the job goes on, and the next server follows it to the end.
    drop(server);
    let server = Server::start(&data, &[]);
    let (_, found) = get_json(&format!("{}/api/runs/{id}", server.url));
    assert!(
        found["status"] == "running" || found["status"] == "finished",
        "a restarted server follows the job: {found}"
    );
    let events = follow_events(&server.url, &id, |name, v| {
        name == "status" && v["status"] != "queued" && v["status"] != "running"
    });
    let end = &events.last().unwrap().1;
    assert_eq!(end["status"], "finished", "{events:?}");
    assert_eq!(end["step"], 2000);
    let second: Value =
        serde_json::from_slice(&std::fs::read(dir.join("slurm-job.json")).unwrap()).unwrap();
    assert_ne!(
        second["job"].as_str().unwrap(),
        job,
        "resume submits a new job"
    );
    assert_eq!(
        metric_steps(&dir),
        (1..=40).map(|i| i * 50).collect::<Vec<_>>(),
        "every window once across the stop"
    );
}

#[test]
#[ignore = "needs a running Slurm: bash scripts/slurm_test.sh"]
fn a_run_slurm_refuses_gets_a_422_naming_sbatch_s_reason_and_is_not_kept() {
    let tmp = TempDir::new("slurm-serve-refused");
    let data = tmp.0.join("data");
    let server = Server::start(&data, &["--partition", "no-such-partition"]);
    let (code, body) = post_json(&format!("{}/api/runs", server.url), SERVER_RUN);
    assert_eq!(code, 422, "{body}");
    assert_eq!(body["field"], "executor");
    assert!(
        body["error"].as_str().unwrap().contains("partition"),
        "{body}"
    );
    let (_, runs) = get_json(&format!("{}/api/runs", server.url));
    assert_eq!(runs, Value::Array(Vec::new()), "no run is kept");
    assert_eq!(std::fs::read_dir(data.join("runs")).unwrap().count(), 0);
}
