//! The server's robot bridge end to end: `mdrl emulate --world simple` is the robot (ptys and
//! a TCP depth stream backed by the simulator), `mdrl serve` drives it.
//!
//! A first server trains a short run to get weights. A second server on the same data dir is
//! started connected to the emulator by its `--robot-*` flags; the test follows
//! `/api/robot/events` until the robot has driven steps and its pose moved, switches the
//! policy to a shipped model, stops it and checks that speed 0 reached the emulator's wire.
//! Then it connects again through `POST /api/robot/connect` and sends the server SIGTERM: the
//! robot gets speed 0 and the server exits cleanly.
//!
//! Every wait is on an observable event (a log line, an SSE event) with a generous deadline
//! that only fails the test; nothing sleeps for a result.

mod common;

use common::{TempDir, agent, get_json, listening_url, post_json, wait_exit};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

const MDRL: &str = env!("CARGO_BIN_EXE_mdrl");
/// Long enough for a loaded 2-core machine; a test that waits this long has failed.
const DEADLINE: Duration = Duration::from_secs(240);

/// `mdrl emulate`, its JSON-lines log collected as it comes.
struct Emulator {
    child: Child,
    log: Arc<(Mutex<Vec<Value>>, Condvar)>,
}

impl Emulator {
    fn start() -> Self {
        let mut child = Command::new(MDRL)
            .args(["emulate", "--world", "simple"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let log = Arc::new((Mutex::new(Vec::new()), Condvar::new()));
        let stdout = child.stdout.take().unwrap();
        {
            let log = log.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    let value: Value = serde_json::from_str(&line).unwrap();
                    log.0.lock().unwrap().push(value);
                    log.1.notify_all();
                }
            });
        }
        Self { child, log }
    }

    /// The first logged event that `want` accepts.
    fn wait(&self, what: &str, want: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + DEADLINE;
        let mut log = self.log.0.lock().unwrap();
        loop {
            if let Some(v) = log.iter().find(|v| want(v)) {
                return v.clone();
            }
            let now = Instant::now();
            assert!(now < deadline, "the emulator never logged {what}");
            log = self.log.1.wait_timeout(log, deadline - now).unwrap().0;
        }
    }

    /// The BaseControl speed in force at the emulator once it has logged a pose (it does every
    /// second) after Unix time `t`: every command it got before then is logged by then.
    fn speed_on_the_wire_after(&self, t: f64) -> i64 {
        self.wait("a pose after the moment", |v| {
            v["event"] == "pose" && v["t"].as_f64().unwrap() > t
        });
        self.commands().last().expect("commands were logged").1
    }

    /// The speeds of the BaseControl commands the emulator received, with their times.
    fn commands(&self) -> Vec<(f64, i64)> {
        let log = self.log.0.lock().unwrap();
        log.iter()
            .filter(|v| v["event"] == "command")
            .map(|v| (v["t"].as_f64().unwrap(), v["speed_mm_s"].as_i64().unwrap()))
            .collect()
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// A running `mdrl serve`.
struct Server {
    child: Child,
    url: String,
    stdout: BufReader<ChildStdout>,
}

impl Server {
    fn start(data: &Path, site: &Path, extra: &[String]) -> Self {
        let mut child = Command::new(MDRL)
            .args(["serve", "--addr", "127.0.0.1:0", "--data"])
            .arg(data)
            .arg("--site")
            .arg(site)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("mdrl serve starts");
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        let url = listening_url(&line);
        Self { child, url, stdout }
    }

    fn next_line(&mut self) -> String {
        let mut line = String::new();
        self.stdout.read_line(&mut line).unwrap();
        line
    }

    fn terminate_and_wait(&mut self) -> std::process::ExitStatus {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        wait_exit(&mut self.child, DEADLINE)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// An SSE stream read on its own thread, so that waiting on it has a deadline.
struct Events(mpsc::Receiver<(String, Value)>);

impl Events {
    fn open(url: &str) -> Self {
        let response = agent().get(url).call().unwrap();
        assert_eq!(response.status().as_u16(), 200);
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let reader = BufReader::new(response.into_body().into_reader());
            let mut name = String::from("message");
            for line in reader.lines().map_while(Result::ok) {
                if let Some(v) = line.strip_prefix("event:") {
                    name = v.trim().to_string();
                } else if let Some(v) = line.strip_prefix("data:") {
                    let value: Value = serde_json::from_str(v.trim()).unwrap();
                    if tx.send((name.clone(), value)).is_err() {
                        return;
                    }
                }
            }
        });
        Self(rx)
    }

    /// Events until `until` holds for one; returns them all.
    fn until(&self, what: &str, until: impl Fn(&str, &Value) -> bool) -> Vec<(String, Value)> {
        let deadline = Instant::now() + DEADLINE;
        let mut events = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let event = self
                .0
                .recv_timeout(left)
                .unwrap_or_else(|e| panic!("never saw {what} ({e}); saw {events:?}"));
            let done = until(&event.0, &event.1);
            events.push(event);
            if done {
                return events;
            }
        }
    }
}

fn follow_run(url: &str, id: &str) {
    Events::open(&format!("{url}/api/runs/{id}/events")).until("the run finished", |n, v| {
        n == "status" && v["status"] == "finished"
    });
}

#[test]
fn serve_drives_the_emulated_robot_switches_its_policy_and_stops_it() {
    let data = TempDir::new("bridge-data");
    let site = TempDir::new("bridge-site");
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(checkout.join("index.html"), site.0.join("index.html")).unwrap();
    let models = site.0.join("web").join("models");
    std::fs::create_dir_all(&models).unwrap();

    // Weights: a short run trained by the server.
    let id = {
        let mut server = Server::start(&data.0, &site.0, &[]);
        let config = r#"{"preset": "dqn-n1", "world": "simple", "steps": 120, "seed": 1,
            "learning_starts": 30, "metrics_window": 40, "checkpoint_every": 40,
            "memory": {"replay_capacity": 500}}"#;
        let (status, run) = post_json(&format!("{}/api/runs", server.url), config);
        assert_eq!(status, 201, "{run}");
        let id = run["id"].as_str().unwrap().to_string();
        follow_run(&server.url, &id);
        assert!(server.terminate_and_wait().success());
        id
    };
    // The same weights as a "shipped" model, to switch to.
    std::fs::copy(
        data.0.join("runs").join(&id).join("weights.mdrl"),
        models.join("alt.mdrl"),
    )
    .unwrap();

    let emulator = Emulator::start();
    let ready = emulator.wait("ready", |v| v["event"] == "ready");
    let s = |key: &str| ready[key].as_str().unwrap().to_string();
    let flags = [
        "--robot-kobuki".to_string(),
        s("kobuki"),
        "--robot-ranges".into(),
        s("ranges"),
        "--robot-depth".into(),
        s("depth"),
        "--robot-depth-size".into(),
        s("depth_size"),
        "--robot-weights".into(),
        id.clone(),
        "--token".into(),
        "tok".into(),
    ];
    let mut server = Server::start(&data.0, &site.0, &flags);
    let url = server.url.clone();
    let line = server.next_line();
    assert!(line.contains("robot connected"), "{line}");

    let events = Events::open(&format!("{url}/api/robot/events"));
    let seen = events.until("the robot driving with a pose that moved", |n, v| {
        let pose = &v["pose"];
        let moved = |k: &str| pose[k].as_f64().is_some_and(|x| x.abs() > 0.02);
        n == "state" && v["step"].as_u64() >= Some(10) && (moved("x") || moved("y") || moved("yaw"))
    });
    let (_, state) = seen.last().unwrap();
    assert_eq!(state["connected"], true);
    assert_eq!(state["status"], "driving");
    assert_eq!(state["weights"], id.as_str());
    assert!(state["battery_v"].as_f64().unwrap() > 14.0, "{state}");
    assert_eq!(state["ranges"].as_array().unwrap().len(), 3);
    assert!(state["bumpers"].is_object());
    let steps: Vec<u64> = seen
        .iter()
        .filter(|(n, _)| n == "state")
        .filter_map(|(_, v)| v["step"].as_u64())
        .collect();
    assert!(
        steps.windows(2).all(|w| w[0] <= w[1]),
        "steps count up: {steps:?}"
    );
    assert!(
        emulator.commands().iter().any(|&(_, speed)| speed != 0),
        "the policy drove the base"
    );

    // Connected already.
    let body = json!({
        "kobuki": s("kobuki"), "ranges": s("ranges"), "depth": s("depth"),
        "depth_size": s("depth_size"), "weights": "alt",
    })
    .to_string();
    let (status, answer) = post_json(&format!("{url}/api/robot/connect"), &body);
    assert_eq!(status, 409, "{answer}");

    let (status, switched) = post_json(&format!("{url}/api/robot/policy"), r#"{"weights": "alt"}"#);
    assert_eq!(status, 200, "{switched}");
    assert_eq!(switched["weights"], "alt");
    let at = events.until("the policy event", |n, _| n == "policy");
    let switch_step = at.last().unwrap().1["step"].as_u64().unwrap();
    events.until("a step under the new policy", |n, v| {
        n == "state" && v["step"].as_u64() > Some(switch_step) && v["weights"] == "alt"
    });

    let (status, stopped) = post_json(&format!("{url}/api/robot/stop"), "");
    let stopped_at = unix_s();
    assert_eq!(status, 200, "{stopped}");
    assert_eq!(stopped["connected"], false);
    assert_eq!(stopped["status"], "stopped");
    assert_eq!(
        emulator.speed_on_the_wire_after(stopped_at),
        0,
        "speed 0 reached the base"
    );
    let (_, state) = get_json(&format!("{url}/api/robot"));
    assert_eq!(state["status"], "stopped");
    let robot_runs = data.0.join("robot");
    let run = robot_runs.join(state["run"].as_str().unwrap());
    assert!(
        run.join("checkpoint.bin").is_file(),
        "checkpointed at the stop"
    );
    // Connect again through the API, then SIGTERM: speed 0 before the server exits.
    let (status, connected) = post_json(&format!("{url}/api/robot/connect"), &body);
    assert_eq!(status, 200, "{connected}");
    assert_eq!(connected["weights"], "alt");
    events.until("driving again", |n, v| {
        n == "state" && v["connected"] == true && v["step"].as_u64() >= Some(3)
    });
    assert!(server.terminate_and_wait().success());
    let exited_at = unix_s();
    assert_eq!(
        emulator.speed_on_the_wire_after(exited_at),
        0,
        "the shutdown stopped the base"
    );
    assert_eq!(
        std::fs::read_dir(&robot_runs).unwrap().count(),
        2,
        "two runs on the robot"
    );
}
