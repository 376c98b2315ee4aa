//! Helpers for the handler tests: an app over a temporary data dir, requests through
//! `tower::ServiceExt::oneshot`, and an SSE reader.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use mdrl_server::{AppState, ServeOptions, ShutdownTrigger};
use serde_json::Value;
use tower::ServiceExt;

/// A temporary folder, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(name: &str) -> Self {
        let path = std::env::temp_dir().join(format!("mdrl-server-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        Self(path)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The checkout (for the static site).
pub fn site_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// An app over a data folder. Dropped, it shuts its runner down as the server does on a
/// signal and waits for every training thread to end, so no run of a finished test still
/// writes into a folder the test is about to remove or to open again.
pub struct TestApp {
    pub state: AppState,
    pub trigger: ShutdownTrigger,
    pub router: Router,
    pub data: PathBuf,
}

impl TestApp {
    pub fn new(data: &Path, max_runs: usize) -> Self {
        Self::with_token(data, max_runs, None)
    }

    /// An app whose changing routes take `token` from off the loopback interface.
    pub fn with_token(data: &Path, max_runs: usize, token: Option<&str>) -> Self {
        let options = ServeOptions {
            addr: "127.0.0.1:0".parse().unwrap(),
            data_dir: data.to_path_buf(),
            site_root: site_root(),
            max_concurrent_runs: max_runs,
            robot: None,
            token: token.map(String::from),
            slurm: None,
        };
        let (state, trigger) = mdrl_server::state(&options).unwrap();
        let router = mdrl_server::app(state.clone());
        Self {
            state,
            trigger,
            router,
            data: data.to_path_buf(),
        }
    }

    /// The app over a state built by the test.
    pub fn from_state(state: AppState, data: &Path) -> Self {
        let options = ServeOptions {
            addr: "127.0.0.1:0".parse().unwrap(),
            data_dir: data.join("unused"),
            site_root: site_root(),
            max_concurrent_runs: 1,
            robot: None,
            token: None,
            slurm: None,
        };
        let (_, trigger) = mdrl_server::state(&options).unwrap();
        Self {
            router: mdrl_server::app(state.clone()),
            state,
            trigger,
            data: data.to_path_buf(),
        }
    }

    /// Opens a run's event stream without reading it.
    pub async fn open_events(&self, id: &str) -> Body {
        let request = Request::get(format!("/api/runs/{id}/events"))
            .body(Body::empty())
            .unwrap();
        let response = self.router.clone().oneshot(request).await.unwrap();
        assert_eq!(response.status(), StatusCode::OK);
        assert_eq!(
            response.headers()[header::CONTENT_TYPE],
            "text/event-stream"
        );
        response.into_body()
    }

    /// Sends `request` as from this machine (a loopback peer address) unless it names its own
    /// peer, as the real server's connections always do.
    pub async fn send(
        &self,
        mut request: Request<Body>,
    ) -> (StatusCode, Vec<u8>, axum::http::HeaderMap) {
        use axum::extract::connect_info::ConnectInfo;
        if request
            .extensions()
            .get::<ConnectInfo<std::net::SocketAddr>>()
            .is_none()
        {
            let local: std::net::SocketAddr = "127.0.0.1:50000".parse().unwrap();
            request.extensions_mut().insert(ConnectInfo(local));
        }
        self.send_raw(request).await
    }

    /// Sends `request` as it is: with no peer address, the guard counts it as off the loopback.
    pub async fn send_raw(
        &self,
        request: Request<Body>,
    ) -> (StatusCode, Vec<u8>, axum::http::HeaderMap) {
        let response = self.router.clone().oneshot(request).await.unwrap();
        let status = response.status();
        let headers = response.headers().clone();
        let bytes = response
            .into_body()
            .collect()
            .await
            .unwrap()
            .to_bytes()
            .to_vec();
        (status, bytes, headers)
    }

    pub async fn get(&self, uri: &str) -> (StatusCode, Value) {
        let (status, bytes, _) = self
            .send(Request::get(uri).body(Body::empty()).unwrap())
            .await;
        (
            status,
            serde_json::from_slice(&bytes).unwrap_or(Value::Null),
        )
    }

    pub async fn post_json(&self, uri: &str, body: &str) -> (StatusCode, Value) {
        let request = Request::post(uri)
            .header(header::CONTENT_TYPE, "application/json")
            .body(Body::from(body.to_string()))
            .unwrap();
        let (status, bytes, _) = self.send(request).await;
        (
            status,
            serde_json::from_slice(&bytes).unwrap_or(Value::Null),
        )
    }

    pub async fn post(&self, uri: &str) -> (StatusCode, Value) {
        let (status, bytes, _) = self
            .send(Request::post(uri).body(Body::empty()).unwrap())
            .await;
        (
            status,
            serde_json::from_slice(&bytes).unwrap_or(Value::Null),
        )
    }

    pub async fn delete(&self, uri: &str) -> (StatusCode, Value) {
        let (status, bytes, _) = self
            .send(Request::delete(uri).body(Body::empty()).unwrap())
            .await;
        (
            status,
            serde_json::from_slice(&bytes).unwrap_or(Value::Null),
        )
    }

    /// Follows a run's event stream until `until` says stop (or the stream ends); returns
    /// every event as (name, data).
    pub async fn follow(
        &self,
        id: &str,
        until: impl Fn(&str, &Value) -> bool,
    ) -> Vec<(String, Value)> {
        let body = self.open_events(id).await;
        read_events(body, until).await
    }
}

impl Drop for TestApp {
    fn drop(&mut self) {
        self.trigger.fire();
        // `from_state`'s trigger belongs to a state of its own: shut this one down as well.
        self.state.runner.begin_shutdown();
        self.state.runner.join();
    }
}

/// Reads SSE events from `body` until `until` says stop (or the stream ends).
pub async fn read_events(
    mut body: Body,
    until: impl Fn(&str, &Value) -> bool,
) -> Vec<(String, Value)> {
    let mut text = String::new();
    let mut events = Vec::new();
    let deadline = std::time::Duration::from_secs(600);
    loop {
        let frame = tokio::time::timeout(deadline, body.frame())
            .await
            .expect("events keep coming");
        let Some(frame) = frame else { return events };
        let Ok(data) = frame.unwrap().into_data() else {
            continue;
        };
        text.push_str(std::str::from_utf8(&data).unwrap());
        while let Some(end) = text.find("\n\n") {
            let block: String = text.drain(..end + 2).collect();
            let mut name = String::from("message");
            let mut data = String::new();
            for line in block.lines() {
                if let Some(v) = line.strip_prefix("event:") {
                    name = v.trim().to_string();
                } else if let Some(v) = line.strip_prefix("data:") {
                    data.push_str(v.trim());
                }
            }
            if data.is_empty() {
                continue; // a keep-alive comment
            }
            let value: Value = serde_json::from_str(&data).unwrap();
            let stop = until(&name, &value);
            events.push((name, value));
            if stop {
                return events;
            }
        }
    }
}

/// A short DQN run config: `steps` steps, learning after 30, windows of 40, checkpoints every
/// 40, a small replay.
pub fn short_run(steps: u64) -> String {
    format!(
        r#"{{"preset": "dqn-n8", "world": "simple", "steps": {steps}, "seed": 3, "learning_starts": 30,
            "metrics_window": 40, "checkpoint_every": 40, "memory": {{"stack_frames": 8, "replay_capacity": 500}}}}"#
    )
}

/// Every file under `dir` with its bytes, to check that nothing stored changed.
pub fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                files.push((path.clone(), std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

/// `method uri` with a JSON `body` if any, from `peer` if known (none: the guard counts it as
/// off the loopback), with `authorization` as the header's whole value; answered as JSON.
pub async fn send_from(
    app: &TestApp,
    method: &str,
    uri: &str,
    body: Option<&str>,
    peer: Option<&str>,
    authorization: Option<&str>,
) -> (StatusCode, Value) {
    let mut request = Request::builder().method(method).uri(uri);
    if body.is_some() {
        request = request.header(header::CONTENT_TYPE, "application/json");
    }
    if let Some(value) = authorization {
        request = request.header(header::AUTHORIZATION, value);
    }
    let mut request = request
        .body(Body::from(body.unwrap_or("").to_string()))
        .unwrap();
    if let Some(peer) = peer {
        let addr: std::net::SocketAddr = peer.parse().unwrap();
        request
            .extensions_mut()
            .insert(axum::extract::connect_info::ConnectInfo(addr));
    }
    let (status, bytes, _) = app.send_raw(request).await;
    (
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    )
}
