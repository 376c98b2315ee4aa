//! What the end-to-end tests share: a temporary folder removed when dropped, a small
//! blocking HTTP client for talking to `mdrl serve` (status codes are answers, not errors), and
//! the handling of child processes (the address `mdrl serve` prints, waiting for an exit).
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Runs the `mdrl` binary under test with `args`, to the end.
pub fn mdrl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mdrl"))
        .args(args)
        .output()
        .expect("the mdrl binary runs")
}

/// Runs `mdrl` with `args`, which must succeed; its standard output.
pub fn ok(args: &[&str]) -> String {
    let output = mdrl(args);
    assert!(
        output.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A fresh folder `mdrl-{name}-{pid}` under the system's temporary dir, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(name: &str) -> Self {
        let path = std::env::temp_dir().join(format!("mdrl-{name}-{}", std::process::id()));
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

/// An HTTP agent that hands back 4xx and 5xx answers instead of failing on them.
pub fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into()
}

/// GET `url`: the status and the JSON body (`null` if the body is not JSON).
pub fn get_json(url: &str) -> (u16, Value) {
    let mut response = agent().get(url).call().unwrap();
    let status = response.status().as_u16();
    let text = response.body_mut().read_to_string().unwrap();
    (status, serde_json::from_str(&text).unwrap_or(Value::Null))
}

/// POST `body` as JSON to `url`: the status and the JSON answer.
pub fn post_json(url: &str, body: &str) -> (u16, Value) {
    let mut response = agent()
        .post(url)
        .header("content-type", "application/json")
        .send(body)
        .unwrap();
    let status = response.status().as_u16();
    let text = response.body_mut().read_to_string().unwrap();
    (status, serde_json::from_str(&text).unwrap_or(Value::Null))
}

/// The base URL in the first line `mdrl serve` prints (`... listening on http://127.0.0.1:PORT/`).
pub fn listening_url(line: &str) -> String {
    line.split("listening on ")
        .nth(1)
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .split_whitespace()
        .next()
        .unwrap()
        .trim_end_matches('/')
        .to_string()
}

/// Waits for `child` to exit; a child that is still running after `deadline` fails the test.
pub fn wait_exit(child: &mut Child, deadline: Duration) -> ExitStatus {
    let end = Instant::now() + deadline;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        assert!(Instant::now() < end, "the process never exited");
        // Polling a child's exit has no event to wait on; this only paces the poll.
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A running `mdrl serve` on a free port and its base URL; killed when dropped.
pub struct ServeProcess {
    pub child: Child,
    pub url: String,
}

impl ServeProcess {
    /// Starts `mdrl serve --addr 127.0.0.1:0 --data DATA` with `extra` flags and waits for the
    /// line that says where it listens.
    pub fn start(data: &Path, extra: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_mdrl"))
            .args(["serve", "--addr", "127.0.0.1:0", "--data"])
            .arg(data)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("mdrl serve starts");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let url = listening_url(&line);
        Self { child, url }
    }
}

impl Drop for ServeProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Reads run `id`'s SSE stream until `until` holds for an event; the events so far.
pub fn follow_events(
    url: &str,
    id: &str,
    until: impl Fn(&str, &Value) -> bool,
) -> Vec<(String, Value)> {
    let response = agent()
        .get(&format!("{url}/api/runs/{id}/events"))
        .call()
        .unwrap();
    assert_eq!(response.status().as_u16(), 200);
    let reader = BufReader::new(response.into_body().into_reader());
    let mut events = Vec::new();
    let mut name = String::from("message");
    for line in reader.lines() {
        let line = line.unwrap();
        if let Some(v) = line.strip_prefix("event:") {
            name = v.trim().to_string();
        } else if let Some(v) = line.strip_prefix("data:") {
            let value: Value = serde_json::from_str(v.trim()).unwrap();
            let stop = until(&name, &value);
            events.push((name.clone(), value));
            if stop {
                return events;
            }
        }
    }
    panic!("the stream ended before the awaited event: {events:?}")
}
