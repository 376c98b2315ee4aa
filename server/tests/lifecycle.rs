//! A run's whole life through the API: created, followed over SSE to `finished`, its metrics
//! as JSON and CSV, its weights loaded into a policy that acts, listed as a model, deleted;
//! and stop, resume, queueing and the refusals that a run's status calls for.

mod common;

use axum::body::Body;
use axum::http::Request;
use axum::http::StatusCode;
use common::{TempDir, TestApp, short_run};
use mdrl_learn::{MetricRecord, Policy, cpu_device};
use serde_json::Value;

fn status_is(name: &str, value: &Value, wanted: &str) -> bool {
    name == "status" && value["status"] == wanted
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_trains_to_finished_and_serves_its_metrics_and_weights() {
    let data = TempDir::new("finish");
    let app = TestApp::new(&data.0, 1);
    let request = Request::post("/api/runs")
        .header("content-type", "application/json")
        .body(Body::from(short_run(120)))
        .unwrap();
    let (status, bytes, headers) = app.send(request).await;
    assert_eq!(status, StatusCode::CREATED);
    let run: Value = serde_json::from_slice(&bytes).unwrap();
    let id = run["id"].as_str().unwrap().to_string();
    assert_eq!(headers["location"], format!("/api/runs/{id}"));
    assert!(matches!(run["status"].as_str(), Some("queued" | "running")));

    let events = app.follow(&id, |n, v| status_is(n, v, "finished")).await;
    let (last_name, last) = events.last().unwrap();
    assert_eq!(
        (last_name.as_str(), last["step"].as_u64()),
        ("status", Some(120))
    );
    let progress: Vec<&Value> = events
        .iter()
        .filter(|(n, _)| n == "progress")
        .map(|(_, v)| v)
        .collect();
    assert!(
        !progress.is_empty(),
        "progress events were sent: {events:?}"
    );
    assert!(
        progress
            .windows(2)
            .all(|w| w[0]["step"].as_u64() <= w[1]["step"].as_u64())
    );
    for key in ["step", "steps", "sps", "eta_s", "exploration", "metrics"] {
        assert!(
            progress.last().unwrap().get(key).is_some(),
            "progress has {key}"
        );
    }

    let (status, run) = app.get(&format!("/api/runs/{id}")).await;
    assert_eq!(
        (status, run["status"].as_str(), run["step"].as_u64()),
        (StatusCode::OK, Some("finished"), Some(120))
    );
    assert_eq!(run["last_metrics"]["step"], 120);

    let (status, metrics) = app.get(&format!("/api/runs/{id}/metrics")).await;
    assert_eq!(status, StatusCode::OK);
    let records: Vec<MetricRecord> = serde_json::from_value(metrics).unwrap();
    assert_eq!(
        records.iter().map(|r| r.step).collect::<Vec<_>>(),
        [40, 80, 120]
    );
    let (_, later) = app.get(&format!("/api/runs/{id}/metrics?from=80")).await;
    assert_eq!(later.as_array().unwrap().len(), 2);

    let request = Request::get(format!("/api/runs/{id}/metrics?format=csv"))
        .body(Body::empty())
        .unwrap();
    let (status, csv, headers) = app.send(request).await;
    assert_eq!(status, StatusCode::OK);
    assert!(
        headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let csv = String::from_utf8(csv).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        mdrl_learn::metric_names::ALL.join(",")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[2][0], "120");
    assert_eq!(rows[0][11], "", "DQN has no actor loss: an empty cell");

    let request = Request::get(format!("/api/runs/{id}/weights"))
        .body(Body::empty())
        .unwrap();
    let (status, weights, _) = app.send(request).await;
    assert_eq!(status, StatusCode::OK);
    let policy = Policy::from_bytes(&weights, &cpu_device()).unwrap();
    assert_eq!(
        (policy.header.trained_steps, policy.stack_frames()),
        (120, 8)
    );
    let (action, _) = policy.act(&vec![0.5; 8 * mdrl_core::FRAME_LEN]).unwrap();
    assert!(matches!(action, mdrl_core::Action::Discrete(_)));

    let (_, models) = app.get("/api/models").await;
    let model = models
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == id.as_str())
        .expect("the finished run is a model");
    assert_eq!(model["url"], format!("/api/runs/{id}/weights"));
    assert_eq!(model["source"], "run");

    let (status, _) = app.post(&format!("/api/runs/{id}/resume")).await;
    assert_eq!(
        status,
        StatusCode::CONFLICT,
        "a finished run does not resume"
    );
    let (status, _) = app.post(&format!("/api/runs/{id}/stop")).await;
    assert_eq!(status, StatusCode::CONFLICT, "a finished run does not stop");
    let (status, _) = app.delete(&format!("/api/runs/{id}")).await;
    assert_eq!(status, StatusCode::NO_CONTENT);
    assert!(!data.0.join("runs").join(&id).exists());
    let (status, body) = app.get(&format!("/api/runs/{id}")).await;
    assert_eq!(
        (status, body["field"].as_str()),
        (StatusCode::NOT_FOUND, Some("id"))
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn runs_stop_resume_and_queue() {
    let data = TempDir::new("stop");
    let app = TestApp::new(&data.0, 1);
    let (status, first) = app.post_json("/api/runs", &short_run(5_000)).await;
    assert_eq!(status, StatusCode::CREATED);
    let first = first["id"].as_str().unwrap().to_string();
    let (_, second) = app.post_json("/api/runs", &short_run(5_000)).await;
    let second = second["id"].as_str().unwrap().to_string();
    assert_ne!(
        first, second,
        "two runs of one config in one second get distinct ids"
    );
    let (_, queued) = app.get(&format!("/api/runs/{second}")).await;
    assert_eq!(
        queued["status"], "queued",
        "one run at a time: the second waits"
    );

    // A queued run leaves the queue at once.
    let (status, stopped) = app.post(&format!("/api/runs/{second}/stop")).await;
    assert_eq!(
        (status, stopped["status"].as_str()),
        (StatusCode::OK, Some("stopped"))
    );

    // The running one is past its first checkpoint, then asked to stop.
    app.follow(&first, |n, v| {
        n == "progress" && v["step"].as_u64() > Some(45)
    })
    .await;
    let (status, _) = app.delete(&format!("/api/runs/{first}")).await;
    assert_eq!(status, StatusCode::CONFLICT, "a running run is not deleted");
    let (status, _) = app.post(&format!("/api/runs/{first}/stop")).await;
    assert_eq!(status, StatusCode::ACCEPTED);
    let events = app.follow(&first, |n, v| status_is(n, v, "stopped")).await;
    let stopped_at = events.last().unwrap().1["step"].as_u64().unwrap();
    assert!(stopped_at > 45);
    let (_, run) = app.get(&format!("/api/runs/{first}")).await;
    assert_eq!(run["status"], "stopped");

    // Resumed, it continues from the checkpoint taken when it stopped.
    let (status, resumed) = app.post(&format!("/api/runs/{first}/resume")).await;
    assert_eq!(status, StatusCode::OK);
    assert!(matches!(
        resumed["status"].as_str(),
        Some("queued" | "running")
    ));
    let (status, _) = app.post(&format!("/api/runs/{first}/resume")).await;
    assert_eq!(status, StatusCode::CONFLICT, "already queued or running");
    let events = app
        .follow(&first, |n, v| {
            n == "progress" && v["step"].as_u64() > Some(stopped_at)
        })
        .await;
    let running: Vec<u64> = events
        .iter()
        .filter(|(n, _)| n == "status")
        .filter_map(|(_, v)| v["step"].as_u64())
        .collect();
    assert!(
        running.iter().all(|&s| s == stopped_at),
        "it started again at step {stopped_at}: {events:?}"
    );

    // Shutdown checkpoints it and leaves it interrupted.
    app.trigger.fire();
    let runner = app.state.runner.clone();
    tokio::task::spawn_blocking(move || runner.join())
        .await
        .unwrap();
    let (_, run) = app.get(&format!("/api/runs/{first}")).await;
    assert_eq!(run["status"], "interrupted");
    let (status, _) = app.post_json("/api/runs", &short_run(10)).await;
    assert_eq!(
        status,
        StatusCode::SERVICE_UNAVAILABLE,
        "no new runs while shutting down"
    );
    let saved: Value = serde_json::from_slice(
        &std::fs::read(data.0.join("runs").join(&first).join("status.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(saved["status"], "interrupted");
    let (status, _) = app.delete(&format!("/api/runs/{second}")).await;
    assert_eq!(status, StatusCode::NO_CONTENT, "a stopped run is deleted");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_follower_is_told_it_lagged_and_the_stream_goes_on() {
    let data = TempDir::new("lagged");
    // Progress after every step, so a follower that does not read falls behind.
    let runner = mdrl_server::Runner::new(
        mdrl_server::RunStore::open(&data.0).unwrap(),
        1,
        std::time::Duration::ZERO,
    )
    .unwrap();
    let (_keep, shutdown) = tokio::sync::watch::channel(false);
    let state = mdrl_server::AppState {
        runner,
        site: mdrl_server::SiteDirs::at(common::site_root()),
        shutdown,
        robot: mdrl_server::RobotBridge::new(data.0.clone()),
        token: None,
    };
    let app = TestApp::from_state(state, &data.0);
    let (_, run) = app.post_json("/api/runs", &short_run(150)).await;
    let id = run["id"].as_str().unwrap().to_string();
    // The slow follower subscribes now and reads only after the run has finished.
    let slow = app.open_events(&id).await;
    app.follow(&id, |n, v| status_is(n, v, "finished")).await;
    let events = common::read_events(slow, |n, v| status_is(n, v, "finished")).await;
    let lagged: Vec<&Value> = events
        .iter()
        .filter(|(n, _)| n == "lagged")
        .map(|(_, v)| v)
        .collect();
    assert!(!lagged.is_empty(), "{events:?}");
    assert!(lagged[0]["missed"].as_u64().unwrap() > 0);
    assert_eq!(
        events.last().unwrap().0,
        "status",
        "the stream went on to the end"
    );
}

#[tokio::test]
async fn a_run_whose_checkpoint_cannot_be_written_pauses_and_goes_on_when_it_can() {
    let data = TempDir::new("write-fails");
    let app = TestApp::new(&data.0, 1);
    // A long run holds the only slot, so the next one waits in the queue.
    let (_, first) = app.post_json("/api/runs", &short_run(10_000_000)).await;
    let first = first["id"].as_str().unwrap().to_string();
    let (status, second) = app.post_json("/api/runs", &short_run(120)).await;
    assert_eq!(status, StatusCode::CREATED);
    let second = second["id"].as_str().unwrap().to_string();
    assert_eq!(second_status(&app, &second).await, "queued");
    // Its checkpoint cannot be written: a directory stands where the file goes.
    let run_dir = data.0.join("runs").join(&second);
    let blocked = run_dir.join("checkpoint.bin");
    std::fs::create_dir(&blocked).unwrap();
    let (status, _) = app.post(&format!("/api/runs/{first}/stop")).await;
    assert!(status.is_success());

    // It trains to its first checkpoint (step 40), writes that window's metrics, fails to save,
    // and waits there: running, not failed, and no further window written.
    let metric_steps = || {
        std::fs::read_to_string(run_dir.join("metrics.jsonl"))
            .unwrap_or_default()
            .lines()
            .filter_map(|l| serde_json::from_str::<Value>(l).ok()?["step"].as_u64())
            .collect::<Vec<u64>>()
    };
    poll(|| async { (metric_steps() == [40]).then_some(()) }).await;
    assert_eq!(second_status(&app, &second).await, "running");
    let (_, run) = app.get(&format!("/api/runs/{second}")).await;
    assert!(run["error"].is_null(), "{run}");
    // 80 more steps take a fraction of a second when nothing holds the run.
    tokio::time::sleep(std::time::Duration::from_millis(1500)).await;
    assert_eq!(metric_steps(), [40], "paused at the failed save");

    // Then the file can be written again: it saves, goes on and finishes, each window once.
    std::fs::remove_dir(&blocked).unwrap();
    let events = app
        .follow(&second, |n, v| status_is(n, v, "finished"))
        .await;
    assert_eq!(events.last().unwrap().1["step"], 120);
    assert_eq!(metric_steps(), [40, 80, 120]);
    assert!(blocked.is_file(), "the checkpoint was written");
}

async fn second_status(app: &TestApp, id: &str) -> String {
    let (_, run) = app.get(&format!("/api/runs/{id}")).await;
    run["status"].as_str().unwrap().to_string()
}

/// Asks `check` until it gives something, for at most 60 s.
async fn poll<T, F, Fut>(check: F) -> T
where
    F: Fn() -> Fut,
    Fut: std::future::Future<Output = Option<T>>,
{
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    loop {
        if let Some(found) = check().await {
            return found;
        }
        assert!(std::time::Instant::now() < deadline, "gave up waiting");
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    }
}
