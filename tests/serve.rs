//! `mdrl serve` end to end, as a user runs it: the real binary on port 0 with a temporary data
//! dir, spoken to over HTTP. A short DQN run is posted, followed over SSE to `finished`, its
//! metrics fetched as JSON and CSV, its weights loaded into a policy that acts. Then the crash
//! test: the server is killed hard mid-run, started again on the same data dir, the run is
//! `interrupted`, resumed, and its metrics continue from the last checkpoint with no step
//! duplicated or missing. And SIGTERM: a graceful stop checkpoints the running run.

mod common;

use common::{ServeProcess, TempDir, agent, follow_events, get_json, post_json};
use std::path::Path;
use std::process::Command;

use mdrl_learn::{MetricRecord, Policy, cpu_device};
use serde_json::Value;

fn run_config(steps: u64) -> String {
    format!(
        r#"{{"preset": "dqn-n8", "world": "simple", "steps": {steps}, "seed": 5, "learning_starts": 50,
            "metrics_window": 50, "checkpoint_every": 100, "memory": {{"replay_capacity": 1000}}}}"#
    )
}

fn finished(name: &str, value: &Value) -> bool {
    name == "status" && value["status"] == "finished"
}

#[test]
fn a_posted_run_finishes_and_serves_metrics_and_weights() {
    let data = TempDir::new("serve-e2e");
    let server = ServeProcess::start(&data.0, &[]);
    let url = &server.url;
    let (status, run) = post_json(&format!("{url}/api/runs"), &run_config(200));
    assert_eq!(status, 201, "{run}");
    let id = run["id"].as_str().unwrap();

    let events = follow_events(url, id, finished);
    assert!(events.iter().any(|(n, _)| n == "progress"));
    assert_eq!(events.last().unwrap().1["step"], 200);

    let (status, metrics) = get_json(&format!("{url}/api/runs/{id}/metrics?format=json"));
    assert_eq!(status, 200);
    let records: Vec<MetricRecord> = serde_json::from_value(metrics).unwrap();
    assert_eq!(
        records.iter().map(|r| r.step).collect::<Vec<_>>(),
        [50, 100, 150, 200]
    );
    assert!(records[3].td_loss.is_some(), "it learned");

    let mut response = agent()
        .get(&format!("{url}/api/runs/{id}/metrics?format=csv"))
        .call()
        .unwrap();
    let csv = response.body_mut().read_to_string().unwrap();
    assert_eq!(csv.lines().count(), 5, "a header and four records:\n{csv}");
    assert!(csv.starts_with("step,charts/reward,"));

    let mut response = agent()
        .get(&format!("{url}/api/runs/{id}/weights"))
        .call()
        .unwrap();
    assert_eq!(response.status().as_u16(), 200);
    let bytes = response
        .body_mut()
        .with_config()
        .limit(64 << 20)
        .read_to_vec()
        .unwrap();
    let policy = Policy::from_bytes(&bytes, &cpu_device()).unwrap();
    assert_eq!(policy.header.trained_steps, 200);
    let (action, _) = policy.act(&vec![0.25; 8 * mdrl_core::FRAME_LEN]).unwrap();
    assert!(matches!(action, mdrl_core::Action::Discrete(_)));
}

#[test]
fn a_run_killed_with_its_server_resumes_with_every_step_recorded_once() {
    let data = TempDir::new("serve-crash");
    let id = {
        let server = ServeProcess::start(&data.0, &[]);
        let (status, run) = post_json(&format!("{}/api/runs", server.url), &run_config(400));
        assert_eq!(status, 201, "{run}");
        let id = run["id"].as_str().unwrap().to_string();
        follow_events(&server.url, &id, |n, v| {
            n == "progress" && v["step"].as_u64() >= Some(230)
        });
        id
        // Dropping the server kills it with SIGKILL: no chance to checkpoint.
    };
    let dir = data.0.join("runs").join(&id);
    let before: Vec<MetricRecord> = read_metrics(&dir);
    assert!(before.len() >= 4, "it got past a checkpoint: {before:?}");

    let server = ServeProcess::start(&data.0, &[]);
    let url = &server.url;
    let (_, run) = get_json(&format!("{url}/api/runs/{id}"));
    assert_eq!(run["status"], "interrupted", "{run}");
    let (status, run) = post_json(&format!("{url}/api/runs/{id}/resume"), "");
    assert_eq!(status, 200, "{run}");
    let events = follow_events(url, &id, finished);
    let restarted_at = events
        .iter()
        .find(|(n, v)| n == "status" && v["status"] == "running")
        .map(|(_, v)| v["step"].as_u64().unwrap())
        .unwrap_or_else(|| panic!("it ran again: {events:?}"));
    assert_eq!(restarted_at % 100, 0, "it restarted from a checkpoint");
    assert!(restarted_at >= 200);

    let after = read_metrics(&dir);
    assert_eq!(
        after.iter().map(|r| r.step).collect::<Vec<_>>(),
        (1..=8).map(|k| k * 50).collect::<Vec<_>>(),
        "each window once, none missing"
    );
    for record in before.iter().filter(|r| r.step <= restarted_at) {
        assert_eq!(
            Some(record),
            after.iter().find(|r| r.step == record.step),
            "records up to the checkpoint are kept as they were"
        );
    }
}

#[test]
fn sigterm_checkpoints_the_running_run_before_exiting() {
    let data = TempDir::new("serve-sigterm");
    let mut server = ServeProcess::start(&data.0, &[]);
    let (_, run) = post_json(&format!("{}/api/runs", server.url), &run_config(5_000));
    let id = run["id"].as_str().unwrap().to_string();
    let events = follow_events(&server.url, &id, |n, v| {
        n == "progress" && v["step"].as_u64() >= Some(60)
    });
    let seen = events.last().unwrap().1["step"].as_u64().unwrap();
    let kill = Command::new("kill")
        .args(["-TERM", &server.child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let exit = server.child.wait().unwrap();
    assert!(exit.success(), "a graceful exit: {exit:?}");

    let dir = data.0.join("runs").join(&id);
    let status: Value =
        serde_json::from_slice(&std::fs::read(dir.join("status.json")).unwrap()).unwrap();
    assert_eq!(status["status"], "interrupted");
    let saved = status["step"].as_u64().unwrap();
    assert!(saved >= seen, "checkpointed at {saved}, after step {seen}");
    let weights = Policy::read_header(&std::fs::read(dir.join("weights.mdrl")).unwrap()).unwrap();
    assert_eq!(
        weights.trained_steps, saved,
        "the checkpoint is at the step the status says"
    );
}

fn read_metrics(dir: &Path) -> Vec<MetricRecord> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}
