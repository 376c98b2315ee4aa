//! Handler tests of every route through `oneshot`, with every kind of bad input the issue
//! names: each answers 4xx with `{"error", "field"}`, the server stays usable, and nothing
//! stored changes.

mod common;

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use common::{TempDir, TestApp, short_run, snapshot};
use serde_json::Value;

#[tokio::test]
async fn health_worlds_and_presets_answer() {
    let data = TempDir::new("basics");
    let app = TestApp::new(&data.0, 1);
    let (status, health) = app.get("/api/health").await;
    assert_eq!(
        (status, health["status"].as_str()),
        (StatusCode::OK, Some("ok"))
    );
    assert_eq!(health["version"], env!("CARGO_PKG_VERSION"));

    let (status, worlds) = app.get("/api/worlds").await;
    assert_eq!(status, StatusCode::OK);
    let names: Vec<&str> = worlds
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["simple", "complex", "lab"]);

    let (status, complex) = app.get("/api/worlds/complex").await;
    assert_eq!(status, StatusCode::OK);
    let world: mdrl_sim::World = serde_json::from_value(complex).unwrap();
    assert_eq!(world, mdrl_sim::shipped::world("complex").unwrap().unwrap());

    let (status, presets) = app.get("/api/presets").await;
    assert_eq!(status, StatusCode::OK);
    for preset in presets.as_array().unwrap() {
        let config: mdrl_learn::RunConfig =
            serde_json::from_value(preset["config"].clone()).unwrap();
        assert_eq!(
            config,
            mdrl_learn::RunConfig::preset(preset["name"].as_str().unwrap()).unwrap()
        );
    }
    assert_eq!(presets.as_array().unwrap().len(), mdrl_learn::PRESETS.len());
}

#[tokio::test]
async fn bad_world_names_are_refused_by_name() {
    let data = TempDir::new("worlds");
    let app = TestApp::new(&data.0, 1);
    let (status, body) = app.get("/api/worlds/atlantis").await;
    assert_eq!(
        (status, body["field"].as_str()),
        (StatusCode::NOT_FOUND, Some("world"))
    );
    let (status, body) = app.get("/api/worlds/..%2Fsecret").await;
    assert_eq!(
        (status, body["field"].as_str()),
        (StatusCode::BAD_REQUEST, Some("world"))
    );
}

/// Posts `body` and expects a 400 naming `field` (or no field), with nothing stored.
async fn refused(app: &TestApp, body: &str, field: Option<&str>) {
    let before = snapshot(&app.data);
    let (status, answer) = app.post_json("/api/runs", body).await;
    assert_eq!(status, StatusCode::BAD_REQUEST, "{body} → {answer}");
    assert_eq!(answer["field"].as_str(), field, "{body} → {answer}");
    assert!(
        answer["error"].as_str().is_some_and(|e| !e.is_empty()),
        "{answer}"
    );
    assert_eq!(snapshot(&app.data), before, "{body} changed the data dir");
}

#[tokio::test]
async fn bad_run_configs_are_refused_naming_the_field() {
    let data = TempDir::new("bad-configs");
    let app = TestApp::new(&data.0, 1);
    refused(&app, "{\"steps\": ", None).await;
    refused(&app, "[1, 2, 3]", None).await;
    refused(&app, r#"{"steps": "many"}"#, Some("steps")).await;
    refused(&app, r#"{"steps": -5}"#, Some("steps")).await;
    refused(&app, r#"{"steps": 0}"#, Some("steps")).await;
    refused(&app, r#"{"stepz": 100}"#, Some("stepz")).await;
    refused(
        &app,
        r#"{"memory": {"stack_frames": 0}}"#,
        Some("memory.stack_frames"),
    )
    .await;
    refused(
        &app,
        r#"{"memory": {"stack_frames": 17}}"#,
        Some("memory.stack_frames"),
    )
    .await;
    // Sizes that would abort the process (a replay of petabytes) or overflow on the training
    // thread (band widths near usize::MAX) are bad fields, refused before anything starts.
    refused(
        &app,
        r#"{"steps": 50, "memory": {"replay_capacity": 1000000000000}}"#,
        Some("memory.replay_capacity"),
    )
    .await;
    refused(
        &app,
        r#"{"fusion": {"band_columns": [18446744073709551615, 1, 80]}}"#,
        Some("fusion.band_columns"),
    )
    .await;
    refused(&app, r#"{"world": "atlantis"}"#, Some("world")).await;
    refused(&app, r#"{"world": "../../etc/passwd"}"#, Some("world")).await;
    refused(&app, r#"{"algorithm": "ppo"}"#, Some("algorithm")).await;
    refused(&app, r#"{"backend": "cuda"}"#, Some("backend")).await;
    if !mdrl_learn::BackendKind::Wgpu.is_built() {
        // A backend this build lacks is a bad field, not a run that fails on its thread.
        refused(&app, r#"{"backend": "wgpu"}"#, Some("backend")).await;
    }
    refused(&app, r#"{"preset": "dqn-n9"}"#, Some("preset")).await;
    refused(&app, r#"{"dqn": {"gamma": 1.5}}"#, Some("dqn.gamma")).await;

    let before = snapshot(&app.data);
    let big = format!(
        r#"{{"world": "{}"}}"#,
        "x".repeat(mdrl_server::app::BODY_LIMIT_BYTES)
    );
    let (status, answer) = app.post_json("/api/runs", &big).await;
    assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE, "{answer}");
    assert!(answer["error"].is_string());

    let request = Request::post("/api/runs")
        .header(header::CONTENT_TYPE, "text/plain")
        .body(Body::from(short_run(10)))
        .unwrap();
    let (status, bytes, _) = app.send(request).await;
    assert_eq!(status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert!(serde_json::from_slice::<Value>(&bytes).unwrap()["error"].is_string());
    assert_eq!(snapshot(&app.data), before);

    let (status, runs) = app.get("/api/runs").await;
    assert_eq!((status, runs), (StatusCode::OK, Value::Array(vec![])));
}

#[tokio::test]
async fn bad_and_unknown_ids_are_refused_on_every_run_route() {
    let data = TempDir::new("ids");
    let app = TestApp::new(&data.0, 1);
    for (method, route) in [
        ("GET", ""),
        ("DELETE", ""),
        ("GET", "/metrics"),
        ("GET", "/events"),
        ("POST", "/stop"),
        ("POST", "/resume"),
        ("GET", "/weights"),
    ] {
        for (id, code) in [
            ("..%2Fx", StatusCode::BAD_REQUEST),
            ("%2E%2E", StatusCode::BAD_REQUEST),
            (".hidden", StatusCode::BAD_REQUEST),
            ("no-such-run", StatusCode::NOT_FOUND),
        ] {
            let uri = format!("/api/runs/{id}{route}");
            let request = Request::builder()
                .method(method)
                .uri(&uri)
                .body(Body::empty())
                .unwrap();
            let (status, bytes, _) = app.send(request).await;
            let body: Value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
            assert_eq!(
                (status, body["field"].as_str()),
                (code, Some("id")),
                "{method} {uri}: {body}"
            );
        }
    }
    let (status, body) = app.get("/api/no-such-route").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert!(body["error"].is_string());
    let (status, _) = app.post("/api/health").await;
    assert_eq!(status, StatusCode::METHOD_NOT_ALLOWED);
}

#[tokio::test]
async fn the_page_and_the_worlds_are_served_from_the_same_origin() {
    let data = TempDir::new("site");
    let app = TestApp::new(&data.0, 1);
    let (status, page, _) = app
        .send(Request::get("/").body(Body::empty()).unwrap())
        .await;
    assert_eq!(status, StatusCode::OK);
    assert!(
        String::from_utf8_lossy(&page).contains("<html"),
        "index.html is served at /"
    );
    let (status, world, _) = app
        .send(
            Request::get("/worlds/simple.json")
                .body(Body::empty())
                .unwrap(),
        )
        .await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(
        world,
        std::fs::read(common::site_root().join("worlds/simple.json")).unwrap()
    );
    for outside in [
        "/worlds/../Cargo.toml",
        "/worlds/%2E%2E/Cargo.toml",
        "/web/../Cargo.toml",
    ] {
        let (status, body, _) = app
            .send(Request::get(outside).body(Body::empty()).unwrap())
            .await;
        assert!(
            status.is_client_error() && !String::from_utf8_lossy(&body).contains("[workspace]"),
            "{outside} → {status}"
        );
    }
}

#[tokio::test]
async fn runs_cut_off_by_a_crash_come_back_interrupted() {
    let data = TempDir::new("recover");
    let store = mdrl_server::RunStore::open(&data.0).unwrap();
    let config = mdrl_learn::RunConfig::preset("dqn-n5").unwrap();
    let mut running = store.create("was-running", &config).unwrap();
    running.status = mdrl_server::RunStatus::Running;
    store.write_status("was-running", &running).unwrap();
    // Its last checkpoint was at step 250: the weights written beside it say so, while the
    // status file still holds the step it started at.
    {
        let scratch = data.0.join("scratch");
        let mut small = config.clone();
        small.memory.replay_capacity = 100;
        let world = mdrl_sim::shipped::world("simple").unwrap().unwrap();
        let body = mdrl_sim::SimBody::new(world, mdrl_sim::SimConfig::default(), 1).unwrap();
        let job = mdrl_learn::Job::create(&scratch, small, body).unwrap();
        let mut policy = job.policy();
        policy.header.trained_steps = 250;
        std::fs::write(store.weights("was-running"), policy.to_bytes()).unwrap();
        drop(job);
        std::fs::remove_dir_all(scratch).unwrap();
    }
    let mut finished = store.create("was-finished", &config).unwrap();
    finished.status = mdrl_server::RunStatus::Finished;
    store.write_status("was-finished", &finished).unwrap();
    std::fs::create_dir(data.0.join("runs/half-made")).unwrap();

    let app = TestApp::new(&data.0, 1);
    let (_, runs) = app.get("/api/runs").await;
    let statuses: Vec<(&str, &str)> = runs
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["id"].as_str().unwrap(), r["status"].as_str().unwrap()))
        .collect();
    assert_eq!(
        statuses,
        [("was-finished", "finished"), ("was-running", "interrupted")]
    );
    assert_eq!(runs[1]["config"]["memory"]["stack_frames"], 5);
    assert_eq!(runs[1]["step"], 250, "the step its checkpoint holds");
    assert_eq!(runs[0]["step"], 0, "no weights: the status file's step");
    assert!(
        data.0.join("runs/half-made").is_dir(),
        "a stray folder is left alone"
    );
}

#[tokio::test]
async fn every_api_error_is_json_even_the_ones_axum_answers_itself() {
    let data = TempDir::new("json-errors");
    let app = TestApp::new(&data.0, 1);
    let before = snapshot(&data.0);
    let cases = [
        // A path segment that is not UTF-8: the path extractor's rejection.
        (
            Request::get("/api/runs/%FF").body(Body::empty()).unwrap(),
            StatusCode::BAD_REQUEST,
        ),
        // A method the route lacks: axum's empty 405.
        (
            Request::put("/api/runs").body(Body::empty()).unwrap(),
            StatusCode::METHOD_NOT_ALLOWED,
        ),
        (
            Request::delete("/api/worlds/simple")
                .body(Body::empty())
                .unwrap(),
            StatusCode::METHOD_NOT_ALLOWED,
        ),
        // A body over the limit: the body limit's plain-text 413.
        (
            Request::post("/api/runs")
                .header(header::CONTENT_TYPE, "application/json")
                .body(Body::from(format!(
                    r#"{{"world": "{}"}}"#,
                    "x".repeat(100 * 1024)
                )))
                .unwrap(),
            StatusCode::PAYLOAD_TOO_LARGE,
        ),
        // A 20 KB query string: 414, before any route reads it (a real socket's 100 KB one is
        // in listen.rs: `http` cannot hold a URI that long in-process).
        (
            Request::get(format!("/api/runs?q={}", "x".repeat(20 * 1024)))
                .body(Body::empty())
                .unwrap(),
            StatusCode::URI_TOO_LONG,
        ),
    ];
    for (request, want) in cases {
        let what = format!("{} {}", request.method(), request.uri());
        let (status, bytes, headers) = app.send(request).await;
        assert_eq!(status, want, "{what}");
        assert_eq!(headers[header::CONTENT_TYPE], "application/json", "{what}");
        let body: Value = serde_json::from_slice(&bytes).unwrap_or_else(|e| {
            panic!(
                "{what}: not JSON ({e}): {}",
                String::from_utf8_lossy(&bytes)
            )
        });
        assert!(
            body["error"].as_str().is_some_and(|e| !e.is_empty()),
            "{what}: {body}"
        );
        if want == StatusCode::METHOD_NOT_ALLOWED {
            assert!(
                headers.contains_key(header::ALLOW),
                "{what} keeps its Allow header"
            );
        }
    }
    // Outside the API, files keep their plain answers.
    let (status, _, headers) = app
        .send(Request::get("/no-such-page").body(Body::empty()).unwrap())
        .await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_ne!(headers[header::CONTENT_TYPE], "application/json");
    assert_eq!(snapshot(&data.0), before, "nothing stored changed");
}

#[tokio::test]
async fn the_queue_refuses_runs_past_its_limit_and_writes_nothing_for_them() {
    let data = TempDir::new("queue-cap");
    let app = TestApp::new(&data.0, 1);
    // One run trains (a long one, stopped at the end); the rest wait.
    let long = short_run(10_000_000);
    let mut ids = Vec::new();
    for _ in 0..=mdrl_server::runner::MAX_QUEUED_RUNS {
        let (status, run) = app.post_json("/api/runs", &long).await;
        assert_eq!(status, StatusCode::CREATED, "{run}");
        ids.push(run["id"].as_str().unwrap().to_string());
    }
    let runs_before = std::fs::read_dir(data.0.join("runs")).unwrap().count();
    let (status, body) = app.post_json("/api/runs", &long).await;
    assert_eq!(status, StatusCode::TOO_MANY_REQUESTS, "{body}");
    assert!(
        body["error"]
            .as_str()
            .unwrap()
            .contains(&mdrl_server::runner::MAX_QUEUED_RUNS.to_string()),
        "{body}"
    );
    assert_eq!(
        std::fs::read_dir(data.0.join("runs")).unwrap().count(),
        runs_before,
        "no directory for the refused run"
    );
    // A queued run stopped leaves room; another takes it; then resuming the stopped one is
    // refused the same way.
    let last = ids.last().unwrap().clone();
    let (status, _) = app.post(&format!("/api/runs/{last}/stop")).await;
    assert_eq!(status, StatusCode::OK);
    let (status, _) = app.post_json("/api/runs", &long).await;
    assert_eq!(status, StatusCode::CREATED);
    let (status, body) = app.post(&format!("/api/runs/{last}/resume")).await;
    assert_eq!(status, StatusCode::TOO_MANY_REQUESTS, "{body}");
    let (_, run) = app.get(&format!("/api/runs/{last}")).await;
    assert_eq!(run["status"], "stopped", "a refused resume changes nothing");
    let (status, _) = app.post(&format!("/api/runs/{}/stop", ids[0])).await;
    assert!(status.is_success());
}

#[tokio::test]
async fn changing_runs_from_another_machine_needs_the_token_and_reading_does_not() {
    const REMOTE: &str = "192.0.2.7:40000";
    let data = TempDir::new("run-guard");
    let open = TestApp::new(&data.0, 1);
    let run = short_run(40);
    let (status, created) = open.post_json("/api/runs", &run).await;
    assert_eq!(status, StatusCode::CREATED, "from this machine: {created}");
    let id = created["id"].as_str().unwrap().to_string();
    let run_dirs = || std::fs::read_dir(data.0.join("runs")).unwrap().count();
    let changing = [
        ("POST", "/api/runs".to_string(), Some(run.as_str())),
        ("POST", format!("/api/runs/{id}/stop"), None),
        ("POST", format!("/api/runs/{id}/resume"), None),
        ("DELETE", format!("/api/runs/{id}"), None),
    ];
    for (method, uri, body) in &changing {
        for auth in [None, Some("Bearer guess")] {
            let (status, answer) =
                common::send_from(&open, method, uri, *body, Some(REMOTE), auth).await;
            assert_eq!(
                status,
                StatusCode::FORBIDDEN,
                "{method} {uri} {auth:?}: {answer}"
            );
            assert!(
                answer["error"].as_str().unwrap().contains("this machine"),
                "{answer}"
            );
        }
    }
    // A page of another site in the user's browser, on this machine: refused by its Origin.
    for (method, uri, body) in &changing {
        let mut request = Request::builder()
            .method(*method)
            .uri(uri.as_str())
            .header(header::HOST, "127.0.0.1:8080")
            .header(header::ORIGIN, "http://evil.example");
        if body.is_some() {
            request = request.header(header::CONTENT_TYPE, "application/json");
        }
        let request = request
            .body(Body::from(body.unwrap_or("").to_string()))
            .unwrap();
        let (status, bytes, _) = open.send(request).await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{method} {uri} cross-site");
        assert!(String::from_utf8_lossy(&bytes).contains("cross-site"));
    }
    let (_, still) = open.get(&format!("/api/runs/{id}")).await;
    assert_ne!(
        still["status"], "stopped",
        "the cross-site stop did nothing"
    );
    // Reading is open.
    for uri in [
        "/api/runs".to_string(),
        format!("/api/runs/{id}"),
        format!("/api/runs/{id}/metrics"),
    ] {
        let (status, _) = common::send_from(&open, "GET", &uri, None, Some(REMOTE), None).await;
        assert_eq!(status, StatusCode::OK, "GET {uri}");
    }
    assert_eq!(run_dirs(), 1, "no refused request made a run");
    // Dropping the app waits for its run to end, so the files are still from here on.
    drop(open);
    let before = snapshot(&data.0.join("runs"));

    // With a token: refused without it or with a wrong one, accepted with it, the scheme's
    // name in any case.
    let guarded = TestApp::with_token(&data.0, 1, Some("s3cret"));
    for auth in [
        None,
        Some("Bearer s3cre"),
        Some("Basic s3cret"),
        Some("Bearer S3CRET"),
    ] {
        let (status, answer) = common::send_from(
            &guarded,
            "POST",
            "/api/runs",
            Some(&run),
            Some(REMOTE),
            auth,
        )
        .await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{auth:?}: {answer}");
    }
    assert_eq!(
        snapshot(&data.0.join("runs")).len(),
        before.len(),
        "nothing refused was written"
    );
    for scheme in ["Bearer", "bearer", "BEARER"] {
        let (status, answer) = common::send_from(
            &guarded,
            "POST",
            "/api/runs",
            Some(&run),
            Some(REMOTE),
            Some(&format!("{scheme} s3cret")),
        )
        .await;
        assert_eq!(status, StatusCode::CREATED, "{scheme}: {answer}");
    }
}
