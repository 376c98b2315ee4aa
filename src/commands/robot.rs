//! `mdrl robot`: weights trained in simulation drive the real Kobuki at 5 Hz and, with
//! `--learn`, keep learning on board (paper section 4.3), through the same [`Job`] as `mdrl
//! train`: the run directory gets the metrics, checkpoints, weights and the odometry path.
//!
//! Safety lives below this loop, in [`KobukiBody`]'s link thread (hazard stops, the watchdog,
//! speed 0 when a link is let go); this loop adds the battery policy (paper section 4: stop,
//! checkpoint, signal, wait for a charge, resume) and stops the motors before anything else on
//! Ctrl-C or SIGTERM. Standard output is a log of JSON lines stamped with Unix time.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mdrl_learn::{Job, Policy, StepReport, cpu_device};
use mdrl_robot::control::{
    ControlLoop, RobotPorts, RobotRunOptions, Supervisor, open_body, resume_job, start_job,
};
use mdrl_robot::{BatteryPolicy, KobukiBody};
use serde_json::json;

use crate::cli::RobotArgs;
use crate::log_clock::unix_s;

/// The odometry path, one row per control step, in the run directory.
const PATH_FILE: &str = "path.csv";

fn log(mut event: serde_json::Value) {
    event["t"] = json!(unix_s());
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{event}");
    let _ = out.flush();
}

pub fn run(args: RobotArgs) -> Result<(), String> {
    let battery = BatteryPolicy {
        low_v: args.battery_low,
        resume_v: args.battery_resume,
        hold: Duration::from_secs_f32(args.battery_hold.max(0.0)),
    };
    battery
        .validate()
        .map_err(|e| format!("--battery-resume: {e}"))?;
    let device = cpu_device();
    let policy = match &args.weights {
        Some(path) => {
            let bytes =
                std::fs::read(path).map_err(|e| format!("--weights {}: {e}", path.display()))?;
            Some(
                Policy::from_bytes(&bytes, &device)
                    .map_err(|e| format!("--weights {}: {e}", path.display()))?,
            )
        }
        None => None,
    };
    let ports = RobotPorts {
        kobuki: args.kobuki.clone(),
        ranges: args.ranges.clone(),
        depth: args.depth.clone(),
        depth_size: args.depth_size,
    };
    let body = open_body(&ports).map_err(|e| format!("--{}: {}", e.link, e.message))?;
    let stop = body.stop_handle();
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let (flag, stop) = (interrupted.clone(), stop.clone());
        ctrlc::set_handler(move || {
            // The stop fails the loop's current step; the loop reads that as an interruption
            // (`StopHandle::is_stopped`), and the flag ends it between steps.
            flag.store(true, Ordering::SeqCst);
            stop.stop(); // speed 0 on the wire within a tick, whatever the loop is doing
        })
        .map_err(|e| format!("cannot watch for Ctrl-C: {e}"))?;
    }

    let mut job = match &args.resume {
        Some(path) => resume_job(path, body).map_err(|e| format!("--{e}"))?,
        None => {
            let options = RobotRunOptions {
                learn: args.learn,
                epsilon: args.epsilon,
                seed: args.seed,
                checkpoint_every: args.checkpoint_every,
            };
            let policy = policy.as_ref().expect("clap requires --weights");
            start_job(&args.data, policy, body, &options).map_err(|e| format!("--{e}"))?
        }
    };
    if let Some(policy) = &policy
        && args.resume.is_some()
    {
        // --weights with --resume: start from new weights but keep the run's replay and path.
        job.trainer_mut()
            .agent_mut()
            .load_policy(policy)
            .map_err(|e| format!("--weights: {e}"))?;
    }
    job.trainer_mut().set_learning(args.learn);
    let path_file = job.dir().file(PATH_FILE);
    let new_path_file = !path_file.is_file();
    let mut path_log = BufWriter::new(
        File::options()
            .create(true)
            .append(true)
            .open(&path_file)
            .map_err(|e| format!("--data: opening {}: {e}", path_file.display()))?,
    );
    if new_path_file {
        let _ = writeln!(
            path_log,
            "step,t_s,x,y,yaw,collided,reward,left_m,centre_m,right_m,battery_v"
        );
    }
    log(json!({
        "event": "started",
        "run": job.dir().path().display().to_string(),
        "step": job.steps(),
        "learning": args.learn,
    }));

    let mut control = ControlLoop::new(job, battery);
    let mut logger = Logger {
        interrupted: &interrupted,
        started: control.started(),
        first_step: control.first_step(),
        stall_after: args.stall_after,
        path_log: &mut path_log,
    };
    let outcome = control
        .run(args.steps, &mut logger)
        .map(|ended| ended.as_str().to_string());

    let _ = path_log.flush();
    // Speed 0 first, then save what was learned, then let go of the ports.
    let finished = control.finish();
    log(json!({
        "event": "stopped",
        "step": finished.step,
        "steps_driven": finished.steps_driven,
        "collisions": finished.collisions,
        "reason": match &outcome { Ok(reason) => reason.clone(), Err(e) => e.clone() },
        "checkpoint": finished.saved.is_ok(),
    }));
    finished.saved?;
    outcome.map(|_| ())
}

/// The command line's view of the loop: a JSON line per event, a row of the path per step, and
/// the `--stall-after` fault injection.
struct Logger<'a, W: Write> {
    interrupted: &'a AtomicBool,
    started: Instant,
    first_step: u64,
    stall_after: Option<u64>,
    path_log: &'a mut W,
}

impl<W: Write> Supervisor for Logger<'_, W> {
    fn interrupted(&self) -> bool {
        self.interrupted.load(Ordering::SeqCst)
    }

    fn stepped(&mut self, job: &Job<KobukiBody>, report: &StepReport) {
        log_step(job, report, self.started, self.path_log);
        if self.stall_after == Some(report.step - self.first_step) {
            let since = job.trainer().body().status().since_command;
            log(json!({
                "event": "stall",
                "step": job.steps(),
                "last_command_t": unix_s() - since.map_or(0.0, |d| d.as_secs_f64()),
            }));
            while !self.interrupted() {
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }

    fn paused(&mut self, job: &Job<KobukiBody>, volts: f32) {
        log(json!({"event": "paused", "step": job.steps(), "volts": volts, "checkpoint": true}));
    }

    fn resumed(&mut self, job: &Job<KobukiBody>, volts: f32, charged: bool) {
        log(json!({"event": "resumed", "step": job.steps(), "volts": volts, "charged": charged}));
    }
}
fn log_step(job: &Job<KobukiBody>, report: &StepReport, started: Instant, out: &mut impl Write) {
    let status = job.trainer().body().status();
    let volts = status.core.map(|c| c.battery_volts());
    let [left, centre, right] = report.ranges;
    let pose = report.pose;
    let _ = writeln!(
        out,
        "{},{:.3},{:.4},{:.4},{:.4},{},{:.4},{left:.3},{centre:.3},{right:.3},{}",
        report.step,
        started.elapsed().as_secs_f64(),
        pose.x,
        pose.y,
        pose.yaw,
        u8::from(report.collided),
        report.reward,
        volts.map_or(String::new(), |v| format!("{v:.1}")),
    );
    log(json!({
        "event": "step",
        "step": report.step,
        "action": format!("{:?}", report.action),
        "x": pose.x, "y": pose.y, "yaw": pose.yaw,
        "collided": report.collided,
        "reward": report.reward,
        "ranges": report.ranges,
        "learned": report.td_loss.is_some(),
        "battery_v": volts,
        "hazard_stops": status.hazard_stops,
        "kobuki_frames": status.kobuki.frames,
        "kobuki_dropped": status.kobuki.bad_checksums + status.kobuki.malformed,
        "kobuki_garbage_bytes": status.kobuki.garbage_bytes,
        "ir_lines": status.ir.lines,
        "ir_dropped": status.ir.errors,
    }));
    if let Some(record) = &report.record {
        log(json!({"event": "metrics", "step": report.step, "record": record}));
    }
}
