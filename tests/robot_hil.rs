//! Hardware in the loop without the hardware: `mdrl robot` against `mdrl emulate` over real
//! pseudo-terminals and a local TCP depth stream, the emulator backed by the simulator.
//!
//! Both processes log JSON lines stamped with Unix time; the tests wait for events in those
//! logs (with generous deadlines that only fail a test) and compare the two processes' times,
//! never sleeping for a result.

mod common;

use common::TempDir;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

use serde_json::Value;

const MDRL: &str = env!("CARGO_BIN_EXE_mdrl");
/// Long enough for a loaded 2-core machine; a test that waits this long has failed.
const DEADLINE: Duration = Duration::from_secs(180);

/// The shipped DQN that the page shows: what a user puts on the robot first.
fn shipped_weights() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("web/models/dqn-simple.mdrl")
}

/// Weights for the learning tests to start from: a short seeded run with n = 1, which learns
/// quickly enough on board for the battery test, made once per test binary. They live under
/// cargo's temporary dir for integration tests, not the system's: a static is never dropped,
/// so a [`TempDir`] there would leave 17 MB behind on every run.
fn weights() -> &'static Path {
    static WEIGHTS: OnceLock<PathBuf> = OnceLock::new();
    WEIGHTS.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hil-weights");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let out = Command::new(MDRL)
            .args([
                "train", "--preset", "dqn-n1", "--world", "simple", "--steps", "300",
            ])
            .args(["--seed", "1", "--quiet", "--out"])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let run = std::fs::read_dir(&dir)
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let weights = run.join("weights.mdrl");
        assert!(weights.is_file());
        weights
    })
}

/// A child process whose standard output is a log of JSON lines, collected as it comes.
struct Process {
    child: Child,
    stdin: Option<ChildStdin>,
    log: Arc<(Mutex<Vec<Value>>, Condvar)>,
    stderr: Arc<Mutex<String>>,
}

impl Process {
    fn spawn(args: &[String]) -> Self {
        let mut child = Command::new(MDRL)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let log = Arc::new((Mutex::new(Vec::new()), Condvar::new()));
        let stdout = child.stdout.take().unwrap();
        {
            let log = log.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines() {
                    let Ok(line) = line else { break };
                    let value: Value = serde_json::from_str(&line)
                        .unwrap_or_else(|e| panic!("a log line that is not JSON ({e}): {line}"));
                    log.0.lock().unwrap().push(value);
                    log.1.notify_all();
                }
                log.0
                    .lock()
                    .unwrap()
                    .push(serde_json::json!({"event": "eof"}));
                log.1.notify_all();
            });
        }
        let stderr = Arc::new(Mutex::new(String::new()));
        {
            let stderr = stderr.clone();
            let pipe = child.stderr.take().unwrap();
            std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    stderr.lock().unwrap().push_str(&(line + "\n"));
                }
            });
        }
        let stdin = child.stdin.take();
        Process {
            child,
            stdin,
            log,
            stderr,
        }
    }

    /// The first logged event, at index `from` or later, that `want` accepts; with its index.
    fn wait_from(&self, from: usize, what: &str, want: impl Fn(&Value) -> bool) -> (usize, Value) {
        let deadline = Instant::now() + DEADLINE;
        let mut log = self.log.0.lock().unwrap();
        loop {
            if let Some(i) = (from..log.len()).find(|&i| want(&log[i])) {
                return (i, log[i].clone());
            }
            let eof = log.last().is_some_and(|v| v["event"] == "eof");
            let now = Instant::now();
            if eof || now >= deadline {
                let tail: Vec<String> = log.iter().rev().take(8).map(|v| v.to_string()).collect();
                panic!(
                    "never logged {what} ({}); last lines, newest first:\n{}\nstderr:\n{}",
                    if eof {
                        "the process ended"
                    } else {
                        "deadline passed"
                    },
                    tail.join("\n"),
                    self.stderr.lock().unwrap()
                );
            }
            log = self.log.1.wait_timeout(log, deadline - now).unwrap().0;
        }
    }

    fn wait(&self, what: &str, want: impl Fn(&Value) -> bool) -> Value {
        self.wait_from(0, what, want).1
    }

    fn events(&self) -> Vec<Value> {
        self.log.0.lock().unwrap().clone()
    }

    fn send(&mut self, line: &str) {
        let stdin = self.stdin.as_mut().unwrap();
        writeln!(stdin, "{line}").unwrap();
        stdin.flush().unwrap();
    }

    fn terminate(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
    }

    fn wait_exit(&mut self) -> std::process::ExitStatus {
        common::wait_exit(&mut self.child, DEADLINE)
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn event(name: &'static str) -> impl Fn(&Value) -> bool {
    move |v| v["event"] == name
}

fn t(v: &Value) -> f64 {
    v["t"].as_f64().expect("every event has a time")
}

/// `mdrl robot` on the emulator that logged `ready`, reading depth frames as `depth_size`, with
/// `weights` and its runs in `data`.
fn robot_command(ready: &Value, depth_size: &str, weights: &Path, data: &Path) -> Vec<String> {
    let s = |v: &Value| v.as_str().unwrap().to_string();
    vec![
        "robot".to_string(),
        "--kobuki".into(),
        s(&ready["kobuki"]),
        "--ranges".into(),
        s(&ready["ranges"]),
        "--depth".into(),
        s(&ready["depth"]),
        "--depth-size".into(),
        depth_size.to_string(),
        "--weights".into(),
        weights.display().to_string(),
        "--data".into(),
        data.display().to_string(),
    ]
}

/// An emulator of `simple` and a robot on it.
struct Rig {
    emulator: Process,
    robot: Process,
    data: TempDir,
}

impl Rig {
    fn new(name: &str, emulator_args: &[&str], robot_args: &[&str]) -> Self {
        Self::with_weights(name, weights(), emulator_args, robot_args)
    }

    fn with_weights(
        name: &str,
        weights: &Path,
        emulator_args: &[&str],
        robot_args: &[&str],
    ) -> Self {
        let mut args: Vec<String> = ["emulate", "--world", "simple"].map(String::from).to_vec();
        args.extend(emulator_args.iter().map(|s| s.to_string()));
        let emulator = Process::spawn(&args);
        let ready = emulator.wait("ready", event("ready"));
        let data = TempDir::new(&format!("hil-{name}"));
        let depth_size = ready["depth_size"].as_str().unwrap().to_string();
        let mut args = robot_command(&ready, &depth_size, weights, &data.0);
        args.extend(robot_args.iter().map(|s| s.to_string()));
        let robot = Process::spawn(&args);
        Rig {
            emulator,
            robot,
            data,
        }
    }

    /// The emulator's first wire command at or after time `since` that `want` accepts.
    fn wire_command(&self, since: f64, what: &str, want: impl Fn(i64, i64) -> bool) -> Value {
        self.emulator.wait(what, |v| {
            v["event"] == "command"
                && t(v) >= since
                && want(
                    v["speed_mm_s"].as_i64().unwrap(),
                    v["radius_mm"].as_i64().unwrap(),
                )
        })
    }
}

fn step_at_least(n: u64) -> impl Fn(&Value) -> bool {
    move |v| v["event"] == "step" && v["step"].as_u64().unwrap() >= n
}

#[test]
fn the_robot_drives_200_control_steps_in_simple_at_5_hz_and_odometry_tracks_the_simulator() {
    // The shipped weights, greedy: what the page shows, now on the (emulated) robot.
    let mut rig = Rig::with_weights("drive", &shipped_weights(), &[], &["--steps", "200"]);
    let stopped = rig.robot.wait("stopped", event("stopped"));
    assert!(rig.robot.wait_exit().success(), "{stopped}");
    assert_eq!(stopped["steps_driven"], 200, "{stopped}");
    assert_eq!(stopped["reason"], "steps done");
    let steps: Vec<Value> = rig
        .robot
        .events()
        .into_iter()
        .filter(event("step"))
        .collect();
    assert_eq!(steps.len(), 200);
    let rate = 199.0 / (t(&steps[199]) - t(&steps[0]));
    assert!((4.0..=5.2).contains(&rate), "control rate {rate:.2} Hz");
    // Where the simulator has the robot once it stopped, and where odometry put it.
    let quit = t(&stopped);
    let truth = rig.emulator.wait("a pose after the stop", |v| {
        v["event"] == "pose" && t(v) > quit + 0.5
    });
    let last = &steps[199];
    let start = mdrl_sim::shipped::world("simple").unwrap().unwrap().start;
    let (c, s) = (start.yaw.cos(), start.yaw.sin());
    let (ox, oy) = (
        last["x"].as_f64().unwrap() as f32,
        last["y"].as_f64().unwrap() as f32,
    );
    let (x, y) = (start.x + c * ox - s * oy, start.y + s * ox + c * oy);
    let (tx, ty) = (
        truth["x"].as_f64().unwrap() as f32,
        truth["y"].as_f64().unwrap() as f32,
    );
    let moved = ((tx - start.x).powi(2) + (ty - start.y).powi(2)).sqrt();
    assert!(moved > 0.3, "the robot went somewhere: {moved} m");
    let error = ((x - tx).powi(2) + (y - ty).powi(2)).sqrt();
    assert!(error < 0.1, "odometry ({x}, {y}) vs simulator ({tx}, {ty})");
    let yaw = start.yaw + last["yaw"].as_f64().unwrap() as f32;
    let turn_error = mdrl_core::normalize_angle(yaw - truth["yaw"].as_f64().unwrap() as f32);
    assert!(
        turn_error.abs() < 0.1,
        "odometry heading off by {turn_error} rad"
    );
    // The robot's last word on the wire is stop, and the path was logged.
    let commands: Vec<Value> = rig
        .emulator
        .events()
        .into_iter()
        .filter(event("command"))
        .collect();
    assert_eq!(commands.last().unwrap()["speed_mm_s"], 0);
    let run = std::fs::read_dir(rig.data.0.join("robot"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let path = std::fs::read_to_string(run.join("path.csv")).unwrap();
    assert_eq!(path.lines().count(), 201, "a header and one row per step");
    assert!(run.join("checkpoint.bin").is_file() && run.join("weights.mdrl").is_file());
}

#[test]
fn a_bumper_hit_gives_speed_zero_on_the_wire_within_one_control_period() {
    let mut rig = Rig::new("bump", &[], &[]);
    rig.robot.wait("a few steps", step_at_least(5));
    let moving = rig.wire_command(0.0, "a moving command", |speed, _| speed != 0);
    rig.emulator.send("bump 300");
    let bump = rig.emulator.wait("the forced bump", |v| {
        v["event"] == "bump" && v["forced"] == true
    });
    assert!(t(&bump) >= t(&moving));
    let stop = rig.wire_command(t(&bump), "stop after the bump", |speed, _| speed == 0);
    let latency = t(&stop) - t(&bump);
    assert!(
        latency < 0.2,
        "speed 0 came {latency:.3} s after the bumper"
    );
    let hit = rig.robot.wait("a collision", |v| {
        v["event"] == "step" && v["collided"] == true && v["hazard_stops"].as_u64() >= Some(1)
    });
    assert!(t(&hit) >= t(&bump));
    rig.robot.terminate();
    assert!(rig.robot.wait_exit().success());
}

#[test]
fn a_silent_policy_is_stopped_by_the_watchdog() {
    let mut rig = Rig::new("watchdog", &[], &["--stall-after", "10"]);
    let stall = rig.robot.wait("the stall", event("stall"));
    let last_command = stall["last_command_t"].as_f64().unwrap();
    let stop = rig.wire_command(last_command, "the watchdog's stop", |speed, _| speed == 0);
    let silence = t(&stop) - last_command;
    assert!(
        (0.55..1.0).contains(&silence),
        "stopped {silence:.3} s after the policy's last command (the watchdog is 0.6 s)"
    );
    rig.robot.terminate();
    assert!(rig.robot.wait_exit().success());
}

#[test]
fn a_low_battery_pauses_with_a_checkpoint_and_the_charger_resumes_the_same_learning_run() {
    let mut rig = Rig::new(
        "battery",
        &["--charge-rate", "2.0"],
        &["--learn", "--battery-hold", "0.2", "--epsilon", "0.1"],
    );
    let started = rig.robot.wait("start", event("started"));
    let run = PathBuf::from(started["run"].as_str().unwrap());
    rig.robot
        .wait("learning", |v| v["event"] == "step" && v["learned"] == true);
    rig.emulator.send("battery 13.8");
    let (paused_at, paused) = rig.robot.wait_from(0, "the pause", event("paused"));
    let step = paused["step"].as_u64().unwrap();
    assert!(step >= 32, "it learned before the pause: {paused}");
    assert!(
        run.join("checkpoint.bin").is_file(),
        "checkpointed at the pause"
    );
    rig.emulator.wait("the recharge tune", |v| {
        v["event"] == "host_command" && v["command"].as_str().unwrap().contains("Recharge")
    });
    // The robot stops, then writes its checkpoint, then logs the pause: on a loaded machine the
    // checkpoint takes seconds, so the stop is looked for from the last step before the pause.
    let last_step = rig.robot.events()[..paused_at]
        .iter()
        .rev()
        .find(|v| v["event"] == "step")
        .map(t)
        .expect("a step before the pause");
    rig.wire_command(last_step, "stop at the pause", |speed, _| speed == 0);
    rig.emulator.send("charge");
    let (resumed_at, resumed) = rig
        .robot
        .wait_from(paused_at, "the resume", event("resumed"));
    assert_eq!(resumed["step"], step, "{resumed}");
    assert!(resumed["volts"].as_f64().unwrap() >= 15.5);
    let between = &rig.robot.events()[paused_at..resumed_at];
    assert!(
        between.iter().all(|v| v["event"] != "step"),
        "no step while paused"
    );
    let (_, next) = rig
        .robot
        .wait_from(resumed_at, "a step after the resume", event("step"));
    assert_eq!(next["step"].as_u64(), Some(step + 1), "the count goes on");
    rig.robot
        .wait_from(resumed_at, "learning after the resume", |v| {
            v["event"] == "step" && v["learned"] == true
        });
    let moving = rig.wire_command(t(&resumed), "moving again", |speed, _| speed != 0);
    assert!(t(&moving) > t(&resumed));
    rig.robot.terminate();
    assert!(rig.robot.wait_exit().success());
    // The frames before the pause and after it are two streams: the replay marks one break
    // (the robot stood while it charged), so no transition pairs the two.
    let bytes = std::fs::read(run.join("checkpoint.bin")).unwrap();
    let container =
        mdrl_learn::container::Container::from_bytes(&bytes, &mdrl_learn::checkpoint::CHECKPOINT)
            .unwrap();
    let replay = mdrl_learn::Replay::from_bytes(container.get("replay").unwrap()).unwrap();
    let breaks = (0..replay.len())
        .filter(|&i| {
            let (action, _) = replay.action_reward(replay.absolute_index(i));
            action[0].is_nan()
        })
        .count();
    assert_eq!(breaks, 1, "one break, at the resume");
}

#[test]
fn garbage_on_both_lines_is_survived() {
    let mut rig = Rig::new("garbage", &[], &["--steps", "40"]);
    rig.robot.wait("a few steps", step_at_least(5));
    for _ in 0..3 {
        rig.emulator.send("garbage kobuki 3000");
        rig.emulator.send("garbage ranges 3000");
    }
    let stopped = rig.robot.wait("stopped", event("stopped"));
    assert!(rig.robot.wait_exit().success(), "{stopped}");
    assert_eq!(stopped["steps_driven"], 40, "{stopped}");
    let last = rig
        .robot
        .wait("the last step", |v| v["event"] == "step" && v["step"] == 40);
    assert!(
        last["kobuki_garbage_bytes"].as_u64().unwrap() >= 1000,
        "{last}"
    );
    assert!(last["ir_dropped"].as_u64().unwrap() > 0, "{last}");
    let garbage = rig
        .emulator
        .events()
        .into_iter()
        .filter(event("garbage"))
        .count();
    assert_eq!(garbage, 6);
}

#[test]
fn sigterm_stops_the_base_and_saves_before_letting_go_of_the_port() {
    let mut rig = Rig::new("sigterm", &[], &[]);
    rig.robot.wait("a few steps", step_at_least(3));
    rig.wire_command(0.0, "a moving command", |speed, _| speed != 0);
    rig.robot.terminate();
    let stopped = rig.robot.wait("stopped", event("stopped"));
    assert_eq!(stopped["reason"], "interrupted", "{stopped}");
    assert!(rig.robot.wait_exit().success(), "{stopped}");
    assert_eq!(stopped["checkpoint"], true);
    let commands: Vec<Value> = rig
        .emulator
        .events()
        .into_iter()
        .filter(event("command"))
        .collect();
    let last = commands.last().unwrap();
    assert_eq!(
        last["speed_mm_s"], 0,
        "stop is the last command on the wire"
    );
    assert!(t(last) <= t(&stopped) + 0.5);
}

#[test]
fn a_depth_stream_of_another_size_is_blamed_on_the_depth_flag() {
    // The emulator streams 80 × 60 frames, and the robot is told 640 × 480.
    let args: Vec<String> = ["emulate", "--world", "simple"].map(String::from).to_vec();
    let emulator = Process::spawn(&args);
    let ready = emulator.wait("ready", event("ready"));
    let data = TempDir::new("hil-depth-size");
    let mut args = robot_command(&ready, "640x480", weights(), &data.0);
    args.extend(["--steps".to_string(), "5".to_string()]);
    let mut robot = Process::spawn(&args);
    let status = robot.wait_exit();
    assert_eq!(status.code(), Some(2));
    // The pipe's reader thread may still be taking the last line in.
    let deadline = Instant::now() + DEADLINE;
    let stderr = loop {
        let stderr = robot.stderr.lock().unwrap().clone();
        if stderr.contains("error:") || Instant::now() >= deadline {
            break stderr;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    let line = stderr.lines().last().unwrap_or_default();
    // The emulator's stream is framed: the header's size is compared with the one given.
    assert!(
        line.starts_with("error: --depth:")
            && line.contains("80×60")
            && line.contains("--depth-size"),
        "{stderr}"
    );
}
