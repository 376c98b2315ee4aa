//! Handler tests of the robot bridge through `oneshot`: the state and event stream with no
//! robot, every kind of bad connect request (each a 4xx naming its field), the loopback and
//! token guard on the driving routes, and a whole connection (connect, 409 on a second
//! connect, a policy switch, weights that do not fit, stop) against a Kobuki and an Arduino
//! emulated in this process on real pseudo-terminals, with depth frames over local TCP.

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use axum::body::Body;
use axum::extract::connect_info::ConnectInfo;
use axum::http::{Request, StatusCode, header};
use common::{TempDir, TestApp};
use mdrl_robot::emulator::{ArduinoEmulator, KobukiEmulator, wheel_travel};
use mdrl_robot::serial::{Pty, is_quiet};
use serde_json::{Value, json};

const LOCAL: &str = "127.0.0.1:50000";
const REMOTE: &str = "192.0.2.7:50000";

/// An app whose shipped models live in `models` and whose robot needs `token` off-loopback.
fn app_with(data: &Path, models: &Path, token: Option<&str>) -> TestApp {
    let runner = mdrl_server::Runner::new(
        mdrl_server::RunStore::open(data).unwrap(),
        1,
        Duration::from_millis(250),
    )
    .unwrap();
    let (_keep, shutdown) = tokio::sync::watch::channel(false);
    std::mem::forget(_keep); // the stream ends only when the test does
    let mut site = mdrl_server::SiteDirs::at(common::site_root());
    site.models = models.to_path_buf();
    let state = mdrl_server::AppState {
        runner,
        site,
        shutdown,
        robot: mdrl_server::RobotBridge::new(data.to_path_buf()),
        token: token.map(String::from),
    };
    TestApp::from_state(state, data)
}

/// A request from `peer` (None: no peer address known) with `auth` as bearer token.
async fn drive(
    app: &TestApp,
    uri: &str,
    body: Option<&str>,
    peer: Option<&str>,
    auth: Option<&str>,
) -> (StatusCode, Value) {
    let authorization = auth.map(|token| format!("Bearer {token}"));
    common::send_from(app, "POST", uri, body, peer, authorization.as_deref()).await
}

fn connect_body(change: impl FnOnce(&mut Value)) -> String {
    let mut body = json!({
        "kobuki": "/dev/null-kobuki", "ranges": "/dev/null-ranges",
        "depth": "tcp:127.0.0.1:9", "depth_size": "80x60", "weights": "model-n8",
    });
    change(&mut body);
    body.to_string()
}

/// Weights of a fresh (untrained) agent with `n` stacked frames, as a shipped model.
fn write_model(models: &Path, name: &str, preset: &str) {
    let dir = models.join(format!("{name}-run"));
    let mut config = mdrl_learn::RunConfig::preset(preset).unwrap();
    config.memory.replay_capacity = 100;
    let world = mdrl_sim::shipped::world("simple").unwrap().unwrap();
    let body = mdrl_sim::SimBody::new(world, mdrl_sim::SimConfig::default(), 1).unwrap();
    let job = mdrl_learn::Job::create(&dir, config, body).unwrap();
    std::fs::create_dir_all(models).unwrap();
    std::fs::write(models.join(format!("{name}.mdrl")), job.policy().to_bytes()).unwrap();
    drop(job);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[tokio::test]
async fn with_no_robot_the_state_says_disconnected_and_the_stream_starts_with_it() {
    let data = TempDir::new("robot-idle");
    let app = app_with(&data.0, &data.0.join("models"), None);
    let (status, state) = app.get("/api/robot").await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(state["connected"], false);
    assert_eq!(state["status"], "disconnected");
    assert_eq!(state["step"], 0);
    assert!(
        state["pose"].is_null() && state["battery_v"].is_null(),
        "{state}"
    );

    let request = Request::get("/api/robot/events")
        .body(Body::empty())
        .unwrap();
    let response = tower::ServiceExt::oneshot(app.router.clone(), request)
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(
        response.headers()[header::CONTENT_TYPE],
        "text/event-stream"
    );
    let events = common::read_events(response.into_body(), |_, _| true).await;
    assert_eq!(events[0].0, "state");
    assert_eq!(events[0].1["status"], "disconnected");

    // Nothing to stop or switch.
    let (status, body) = drive(&app, "/api/robot/stop", None, Some(LOCAL), None).await;
    assert_eq!(status, StatusCode::CONFLICT, "{body}");
    let (status, body) = drive(
        &app,
        "/api/robot/policy",
        Some(r#"{"weights": "model-n8"}"#),
        Some(LOCAL),
        None,
    )
    .await;
    assert_eq!(status, StatusCode::NOT_FOUND, "no such model yet: {body}");
}

#[tokio::test]
async fn bad_connect_requests_name_their_field_and_change_nothing() {
    let data = TempDir::new("robot-bad");
    let models = data.0.join("models");
    write_model(&models, "model-n8", "dqn-n8");
    // One byte changed in the middle of a model: refused by its checksum before anything moves.
    let mut damaged = std::fs::read(models.join("model-n8.mdrl")).unwrap();
    let middle = damaged.len() / 2;
    damaged[middle] ^= 0x20;
    std::fs::write(models.join("damaged.mdrl"), damaged).unwrap();
    let app = app_with(&data.0, &models, None);
    let (status, answer) = drive(
        &app,
        "/api/robot/connect",
        Some(&connect_body(|b| b["weights"] = json!("damaged"))),
        Some(LOCAL),
        None,
    )
    .await;
    assert_eq!(
        (status, answer["field"].as_str()),
        (StatusCode::BAD_REQUEST, Some("weights")),
        "{answer}"
    );
    assert!(
        answer["error"].as_str().unwrap().contains("damaged"),
        "{answer}"
    );
    let cases: Vec<(String, StatusCode, Option<&str>)> = vec![
        (
            connect_body(|b| {
                b.as_object_mut().unwrap().remove("kobuki");
            }),
            StatusCode::BAD_REQUEST,
            Some("kobuki"),
        ),
        (
            connect_body(|b| b["ranges"] = json!("  ")),
            StatusCode::BAD_REQUEST,
            Some("ranges"),
        ),
        (
            connect_body(|b| b["kobuki"] = json!("/dev/tty\nUSB0")),
            StatusCode::BAD_REQUEST,
            Some("kobuki"),
        ),
        (
            connect_body(|b| b["depth"] = json!("tcp:localhost")),
            StatusCode::BAD_REQUEST,
            Some("depth"),
        ),
        (
            connect_body(|b| b["depth_size"] = json!("80by60")),
            StatusCode::BAD_REQUEST,
            Some("depth_size"),
        ),
        (
            connect_body(|b| b["epsilon"] = json!(1.5)),
            StatusCode::BAD_REQUEST,
            Some("epsilon"),
        ),
        (
            connect_body(|b| b["learn"] = json!("yes")),
            StatusCode::BAD_REQUEST,
            Some("learn"),
        ),
        (
            connect_body(|b| b["weights"] = json!("../secret")),
            StatusCode::BAD_REQUEST,
            Some("weights"),
        ),
        (
            connect_body(|b| b["weights"] = json!("no-such-model")),
            StatusCode::NOT_FOUND,
            Some("weights"),
        ),
        (
            connect_body(|b| {
                b.as_object_mut().unwrap().remove("weights");
            }),
            StatusCode::BAD_REQUEST,
            Some("weights"),
        ),
        (
            connect_body(|b| b["speed"] = json!(3)),
            StatusCode::BAD_REQUEST,
            Some("speed"),
        ),
        // Malformed JSON: the field is whatever json_body reports for it (not checked).
        ("{not json".into(), StatusCode::BAD_REQUEST, Some("*")),
        // Checks pass, but the Kobuki's port does not exist.
        (connect_body(|_| {}), StatusCode::BAD_REQUEST, Some("depth")),
    ];
    for (body, want, field) in cases {
        let (status, answer) =
            drive(&app, "/api/robot/connect", Some(&body), Some(LOCAL), None).await;
        assert_eq!(status, want, "{body} → {answer}");
        if field != Some("*") {
            assert_eq!(answer["field"].as_str(), field, "{body} → {answer}");
        }
        assert!(answer["error"].as_str().is_some_and(|e| !e.is_empty()));
        let (_, state) = app.get("/api/robot").await;
        assert_eq!(state["connected"], false, "{body}");
    }
    // A depth source that answers, but a Kobuki port that does not exist.
    let depth = TcpListener::bind("127.0.0.1:0").unwrap();
    let body = connect_body(|b| {
        b["depth"] = json!(format!("tcp:{}", depth.local_addr().unwrap()));
        b["kobuki"] = json!(data.0.join("no-such-port").display().to_string());
    });
    let (status, answer) = drive(&app, "/api/robot/connect", Some(&body), Some(LOCAL), None).await;
    assert_eq!(
        (status, answer["field"].as_str()),
        (StatusCode::BAD_REQUEST, Some("kobuki")),
        "{answer}"
    );
    // Not JSON at all.
    let request = Request::post("/api/robot/connect")
        .header(header::CONTENT_TYPE, "text/plain")
        .body(Body::from("kobuki=/dev/ttyUSB0"))
        .unwrap();
    let mut request = request;
    request
        .extensions_mut()
        .insert(ConnectInfo(LOCAL.parse::<SocketAddr>().unwrap()));
    let (status, _, _) = app.send(request).await;
    assert_eq!(status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
}

#[tokio::test]
async fn driving_routes_refuse_off_loopback_requests_without_the_token() {
    let data = TempDir::new("robot-guard");
    let no_token = app_with(&data.0, &data.0.join("models"), None);
    let routes = [
        ("/api/robot/connect", Some(connect_body(|_| {}))),
        ("/api/robot/policy", Some(r#"{"weights": "x"}"#.to_string())),
        ("/api/robot/stop", None),
    ];
    for (uri, body) in &routes {
        for (peer, auth) in [
            (Some(REMOTE), None),
            (Some(REMOTE), Some("anything")),
            (Some("[2001:db8::1]:4000"), None),
            (None, None), // no peer address known: not trusted
        ] {
            let (status, answer) = drive(&no_token, uri, body.as_deref(), peer, auth).await;
            assert_eq!(
                status,
                StatusCode::FORBIDDEN,
                "{uri} from {peer:?}: {answer}"
            );
            assert!(
                answer["error"].as_str().unwrap().contains("this machine"),
                "{answer}"
            );
        }
        // The same request from this machine passes the guard (and fails later, or not).
        for local in [LOCAL, "[::1]:4000"] {
            let (status, _) = drive(&no_token, uri, body.as_deref(), Some(local), None).await;
            assert_ne!(status, StatusCode::FORBIDDEN, "{uri} from {local}");
        }
    }
    // Reading the state needs nothing.
    let request = Request::get("/api/robot").body(Body::empty()).unwrap();
    let (status, _, _) = no_token.send(request).await;
    assert_eq!(status, StatusCode::OK);

    let with_token = app_with(&data.0, &data.0.join("models"), Some("s3cret-token"));
    for (uri, body) in &routes {
        for auth in [None, Some("s3cret-toke"), Some("S3CRET-TOKEN"), Some("")] {
            let (status, answer) =
                drive(&with_token, uri, body.as_deref(), Some(REMOTE), auth).await;
            assert_eq!(
                status,
                StatusCode::FORBIDDEN,
                "{uri} with {auth:?}: {answer}"
            );
        }
        let (status, answer) = drive(
            &with_token,
            uri,
            body.as_deref(),
            Some(REMOTE),
            Some("s3cret-token"),
        )
        .await;
        assert_ne!(
            status,
            StatusCode::FORBIDDEN,
            "{uri} with the token: {answer}"
        );
    }
    // With the token, stop reaches the bridge: nothing is connected.
    let (status, answer) = drive(
        &with_token,
        "/api/robot/stop",
        None,
        Some(REMOTE),
        Some("s3cret-token"),
    )
    .await;
    assert_eq!(status, StatusCode::CONFLICT, "{answer}");
    // And a bad body is judged on its merits.
    let body = connect_body(|b| b["epsilon"] = json!(-1));
    let (status, answer) = drive(
        &with_token,
        "/api/robot/connect",
        Some(&body),
        Some(REMOTE),
        Some("s3cret-token"),
    )
    .await;
    assert_eq!(
        (status, answer["field"].as_str()),
        (StatusCode::BAD_REQUEST, Some("epsilon"))
    );
}

/// A Kobuki and an IR Arduino on ptys and a depth stream on TCP, all in threads of this
/// process, paced at the boards' 20 ms.
struct Devices {
    kobuki: String,
    ranges: String,
    depth: String,
    quit: Arc<AtomicBool>,
    /// Every BaseControl speed the base received, in order of change.
    speeds: Arc<(Mutex<Vec<i16>>, Condvar)>,
    /// While false the IR board stays silent (a board that is slow to start).
    ir_speaks: Arc<AtomicBool>,
}

impl Devices {
    fn start() -> Self {
        let devices = Self::start_silent_ir();
        devices.ir_speaks.store(true, Ordering::SeqCst);
        devices
    }

    /// The devices with the IR board silent until `ir_speaks` is set.
    fn start_silent_ir() -> Self {
        let mut kobuki_pty = Pty::open(Duration::ZERO).unwrap();
        let mut ir_pty = Pty::open(Duration::ZERO).unwrap();
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let depth = format!("tcp:{}", listener.local_addr().unwrap());
        let quit = Arc::new(AtomicBool::new(false));
        let ir_speaks = Arc::new(AtomicBool::new(false));
        let speeds = Arc::new((Mutex::new(Vec::new()), Condvar::new()));
        let (kobuki, ranges) = (kobuki_pty.path().to_string(), ir_pty.path().to_string());
        {
            let (quit, speeds, ir_speaks) = (quit.clone(), speeds.clone(), ir_speaks.clone());
            std::thread::spawn(move || {
                let mut base = KobukiEmulator::default();
                let mut arduino = ArduinoEmulator::default();
                let tick = Duration::from_millis(20);
                let mut buf = [0u8; 512];
                let mut last = None;
                while !quit.load(Ordering::SeqCst) {
                    loop {
                        match kobuki_pty.device().read(&mut buf) {
                            Ok(n) if n > 0 => base.receive(&buf[..n]),
                            Err(e) if !is_quiet(&e) => break,
                            _ => break,
                        }
                    }
                    let speed = base.command().speed_mm_s;
                    if last != Some(speed) {
                        last = Some(speed);
                        speeds.0.lock().unwrap().push(speed);
                        speeds.1.notify_all();
                    }
                    base.advance(tick, wheel_travel(base.commanded_twist(), tick));
                    let _ = kobuki_pty.device().write_all(&base.feedback_frame());
                    if ir_speaks.load(Ordering::SeqCst) {
                        let _ = ir_pty.device().write_all(&arduino.line([1.2, 1.5, 1.2]));
                    }
                    // Pacing the emulated boards, not waiting for a result.
                    std::thread::sleep(tick);
                }
            });
        }
        std::thread::spawn(move || {
            let frame: Vec<u8> = (0..80 * 60).flat_map(|_| 2000u16.to_le_bytes()).collect();
            for stream in listener.incoming() {
                let Ok(mut stream) = stream else { return };
                std::thread::spawn({
                    let frame = frame.clone();
                    move || {
                        while stream.write_all(&frame).is_ok() {
                            std::thread::sleep(Duration::from_millis(100));
                        }
                    }
                });
            }
        });
        Self {
            kobuki,
            ranges,
            depth,
            quit,
            speeds,
            ir_speaks,
        }
    }
}

impl Drop for Devices {
    fn drop(&mut self) {
        self.quit.store(true, Ordering::SeqCst);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_connection_drives_refuses_a_second_switches_policy_and_stops_with_speed_zero() {
    let data = TempDir::new("robot-drive");
    let models = data.0.join("models");
    write_model(&models, "model-n8", "dqn-n8");
    write_model(&models, "other-n8", "dqn-n8");
    write_model(&models, "model-n1", "dqn-n1");
    let app = app_with(&data.0, &models, None);
    let devices = Devices::start();
    let body = json!({
        "kobuki": devices.kobuki, "ranges": devices.ranges, "depth": devices.depth,
        "depth_size": "80x60", "weights": "model-n8", "epsilon": 0.5,
    })
    .to_string();
    let events = {
        let request = Request::get("/api/robot/events")
            .body(Body::empty())
            .unwrap();
        tower::ServiceExt::oneshot(app.router.clone(), request)
            .await
            .unwrap()
            .into_body()
    };
    let (status, state) = drive(&app, "/api/robot/connect", Some(&body), Some(LOCAL), None).await;
    assert_eq!(status, StatusCode::OK, "{state}");
    assert_eq!(state["connected"], true);
    assert_eq!(state["status"], "driving");
    assert_eq!(state["weights"], "model-n8");
    let run = state["run"].as_str().unwrap();
    assert!(data.0.join("robot").join(run).join("config.json").is_file());

    let (status, again) = drive(&app, "/api/robot/connect", Some(&body), Some(LOCAL), None).await;
    assert_eq!(status, StatusCode::CONFLICT, "{again}");

    // The stream shows it driving: steps counting up, a pose, ranges and a battery.
    let seen = common::read_events(events, |name, v| {
        name == "state" && v["step"].as_u64().unwrap_or(0) >= 5
    })
    .await;
    let (_, last) = seen.last().unwrap();
    assert_eq!(last["connected"], true);
    assert!(last["battery_v"].as_f64().unwrap() > 10.0, "{last}");
    assert_eq!(last["ranges"].as_array().unwrap().len(), 3);
    assert!(last["pose"]["x"].is_number() && last["bumpers"]["centre"] == false);
    assert!(
        seen.iter()
            .any(|(n, v)| n == "status" && v["status"] == "connecting")
    );

    // Weights with another n do not fit the running agent.
    let (status, answer) = drive(
        &app,
        "/api/robot/policy",
        Some(r#"{"weights": "model-n1"}"#),
        Some(LOCAL),
        None,
    )
    .await;
    assert_eq!(
        (status, answer["field"].as_str()),
        (StatusCode::BAD_REQUEST, Some("weights")),
        "{answer}"
    );
    let (status, state) = drive(
        &app,
        "/api/robot/policy",
        Some(r#"{"weights": "other-n8"}"#),
        Some(LOCAL),
        None,
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{state}");
    assert_eq!(state["weights"], "other-n8");

    assert!(
        devices.speeds.0.lock().unwrap().iter().any(|&s| s != 0),
        "the base was driven"
    );
    let (status, state) = drive(&app, "/api/robot/stop", None, Some(LOCAL), None).await;
    assert_eq!(status, StatusCode::OK, "{state}");
    assert_eq!(state["connected"], false);
    assert_eq!(state["status"], "stopped");
    assert_eq!(state["speed_mm_s"], 0);
    assert!(state["step"].as_u64().unwrap() >= 5);
    // The port is let go after speed 0 was written; the base's last command is stop.
    let checkpoint = data.0.join("robot").join(run).join("checkpoint.bin");
    assert!(checkpoint.is_file(), "the run checkpointed at the stop");
    let speeds = devices.speeds.clone();
    let last = tokio::task::spawn_blocking(move || {
        let (lock, changed) = &*speeds;
        let speeds = changed
            .wait_timeout_while(lock.lock().unwrap(), Duration::from_secs(60), |s| {
                s.last() != Some(&0)
            })
            .unwrap()
            .0;
        *speeds.last().unwrap()
    })
    .await
    .unwrap();
    assert_eq!(last, 0, "speed 0 reached the base");

    let (status, again) = drive(&app, "/api/robot/stop", None, Some(LOCAL), None).await;
    assert_eq!(status, StatusCode::CONFLICT, "{again}");
    // And it can connect again.
    let (status, state) = drive(&app, "/api/robot/connect", Some(&body), Some(LOCAL), None).await;
    assert_eq!(status, StatusCode::OK, "{state}");
    let (status, _) = drive(&app, "/api/robot/stop", None, Some(LOCAL), None).await;
    assert_eq!(status, StatusCode::OK);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_connect_still_opening_when_the_server_shuts_down_never_drives() {
    let data = TempDir::new("robot-shutdown-race");
    let models = data.0.join("models");
    write_model(&models, "model-n8", "dqn-n8");
    let app = app_with(&data.0, &models, None);
    let devices = Devices::start_silent_ir();
    let body = json!({
        "kobuki": devices.kobuki, "ranges": devices.ranges, "depth": devices.depth,
        "depth_size": "80x60", "weights": "model-n8",
    })
    .to_string();
    // The connect waits for the IR board, which is silent for now.
    let connect = {
        let app_router = app.router.clone();
        tokio::spawn(async move {
            let mut request = Request::post("/api/robot/connect")
                .header(header::CONTENT_TYPE, "application/json")
                .body(Body::from(body))
                .unwrap();
            request
                .extensions_mut()
                .insert(ConnectInfo(LOCAL.parse::<SocketAddr>().unwrap()));
            let response = tower::ServiceExt::oneshot(app_router, request)
                .await
                .unwrap();
            response.status()
        })
    };
    let bridge = app.state.robot.clone();
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while bridge.state().status != mdrl_server::robot_bridge::BridgeStatus::Connecting {
        assert!(
            std::time::Instant::now() < deadline,
            "never began to connect"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    // The server begins to shut down meanwhile and waits for the bridge; then the IR board
    // speaks and the connect can finish opening.
    bridge.begin_shutdown();
    let shutdown = {
        let bridge = bridge.clone();
        std::thread::spawn(move || bridge.join())
    };
    devices.ir_speaks.store(true, Ordering::SeqCst);
    let status = connect.await.unwrap();
    shutdown.join().unwrap();
    assert_eq!(
        status,
        StatusCode::SERVICE_UNAVAILABLE,
        "the connect saw the shutdown"
    );
    let state = bridge.state();
    assert!(!state.connected, "{state:?}");
    let speeds = devices.speeds.0.lock().unwrap().clone();
    assert!(
        speeds.iter().all(|&s| s == 0),
        "the base never got a speed but 0: {speeds:?}"
    );
}
