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
use std::net::TcpStream;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mdrl_core::ConfigError;
use mdrl_learn::run_dir::{RunDir, files};
use mdrl_learn::run_name::run_name;
use mdrl_learn::{Algorithm, Job, JobError, Policy, RunConfig, StepReport, cpu_device};
use mdrl_robot::kobuki::command::{Command, SoundSequence};
use mdrl_robot::serial::open_port;
use mdrl_robot::{
    BatteryEvent, BatteryGuard, BatteryPolicy, DepthSource, KobukiBody, KobukiBodyConfig,
    LatestFrame, RawDepthReader,
};
use serde_json::json;

use crate::cli::RobotArgs;
use crate::commands::emulate::unix_s;

/// The name runs on the robot carry in place of a world's.
const ROBOT_WORLD: &str = "kobuki";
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
    let depth = open_depth(&args.depth, args.depth_size)?;
    let link_timeout = Duration::from_millis(10);
    let kobuki = open_port(&args.kobuki, link_timeout)
        .map_err(|e| format!("--kobuki {}: {e}", args.kobuki))?;
    let ranges = open_port(&args.ranges, link_timeout)
        .map_err(|e| format!("--ranges {}: {e}", args.ranges))?;
    let body = KobukiBody::new(kobuki, ranges, depth, KobukiBodyConfig::default());
    let stop = body.stop_handle();
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let (flag, stop) = (interrupted.clone(), stop.clone());
        ctrlc::set_handler(move || {
            stop.stop(); // speed 0 on the wire within a tick, whatever the loop is doing
            flag.store(true, Ordering::SeqCst);
        })
        .map_err(|e| format!("cannot watch for Ctrl-C: {e}"))?;
    }
    body.wait_ready(Duration::from_secs(5))
        .map_err(|e| format!("--kobuki/--ranges: {e}"))?;

    let mut job = match &args.resume {
        Some(path) => resume(path, body, &device)?,
        None => start(
            &args,
            policy.as_ref().expect("clap requires --weights"),
            body,
            &device,
        )?,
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

    let started = Instant::now();
    let first_step = job.steps();
    let mut guard = BatteryGuard::new(battery);
    let outcome = drive_loop(
        &args,
        &mut job,
        &mut guard,
        &interrupted,
        started,
        first_step,
        &mut path_log,
    );

    // Speed 0 first, then save what was learned, then let go of the ports.
    stop.stop();
    let _ = path_log.flush();
    let saved = job.save().map_err(|e| e.to_string());
    let (steps, collisions) = job.trainer().body().counts();
    log(json!({
        "event": "stopped",
        "step": job.steps(),
        "steps_driven": steps,
        "collisions": collisions,
        "reason": match &outcome { Ok(reason) => reason.clone(), Err(e) => e.clone() },
        "checkpoint": saved.is_ok(),
    }));
    drop(job);
    saved?;
    outcome.map(|_| ())
}

/// Steps until a limit, a signal or a failure; returns why it ended.
fn drive_loop(
    args: &RobotArgs,
    job: &mut Job<KobukiBody>,
    guard: &mut BatteryGuard,
    interrupted: &AtomicBool,
    started: Instant,
    first_step: u64,
    path_log: &mut impl Write,
) -> Result<String, String> {
    loop {
        if interrupted.load(Ordering::SeqCst) {
            return Ok("interrupted".into());
        }
        let taken = job.steps() - first_step;
        if args.steps.is_some_and(|n| taken >= n) {
            return Ok("steps done".into());
        }
        let status = job.trainer().body().status();
        if let Some(failure) = status.failure {
            return Err(failure);
        }
        if let Some(core) = status.core
            && let BatteryEvent::Pause { volts } = guard.update(started.elapsed(), &core)
        {
            let body = job.trainer().body();
            body.stop_now();
            body.send(Command::SoundSequence(SoundSequence::Recharge));
            job.save().map_err(|e| e.to_string())?;
            log(
                json!({"event": "paused", "step": job.steps(), "volts": volts, "checkpoint": true}),
            );
            if !wait_for_charge(job, guard, interrupted, started)? {
                return Ok("interrupted".into());
            }
        }
        let report = match job.step(started.elapsed().as_secs_f64()) {
            Ok(report) => report,
            Err(_) if interrupted.load(Ordering::SeqCst) => return Ok("interrupted".into()),
            Err(e) => return Err(e.to_string()),
        };
        log_step(job, &report, started, path_log);
        if args.stall_after == Some(taken + 1) {
            let since = job.trainer().body().status().since_command;
            log(json!({
                "event": "stall",
                "step": job.steps(),
                "last_command_t": unix_s() - since.map_or(0.0, |d| d.as_secs_f64()),
            }));
            while !interrupted.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(50));
            }
            return Ok("interrupted".into());
        }
    }
}

/// Waits, motors stopped, until the battery policy says resume (true) or a signal comes
/// (false).
fn wait_for_charge(
    job: &Job<KobukiBody>,
    guard: &mut BatteryGuard,
    interrupted: &AtomicBool,
    started: Instant,
) -> Result<bool, String> {
    let body = job.trainer().body();
    loop {
        std::thread::sleep(Duration::from_millis(200));
        if interrupted.load(Ordering::SeqCst) {
            return Ok(false);
        }
        let status = body.status();
        if let Some(failure) = status.failure {
            return Err(failure);
        }
        let Some(core) = status.core else { continue };
        if let BatteryEvent::Resume { volts, charged } = guard.update(started.elapsed(), &core) {
            log(
                json!({"event": "resumed", "step": job.steps(), "volts": volts, "charged": charged}),
            );
            return Ok(true);
        }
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

/// A new run on the robot from simulation-trained weights, under DATA/robot/.
fn start(
    args: &RobotArgs,
    policy: &Policy,
    body: KobukiBody,
    device: &mdrl_learn::Device,
) -> Result<Job<KobukiBody>, String> {
    let preset = match policy.header.algorithm {
        Algorithm::Dqn => "dqn-n8",
        Algorithm::Ddpg => "ddpg",
    };
    let mut config = RunConfig::preset(preset).expect("a preset");
    config.world = ROBOT_WORLD.to_string();
    config.seed = args.seed;
    config.memory.stack_frames = policy.stack_frames();
    // The paper's robot learns for ever; --steps only bounds this process.
    config.steps = u64::MAX / 2;
    config.checkpoint_every = args.checkpoint_every;
    config.learning_starts = config.batch_size() as u64;
    let exploration = args
        .epsilon
        .unwrap_or(match (config.algorithm, args.learn) {
            (_, false) => 0.0,
            (Algorithm::Dqn, true) => config.dqn.epsilon_end,
            (Algorithm::Ddpg, true) => config.ddpg.noise_sigma,
        });
    config.dqn.epsilon_start = exploration;
    config.dqn.epsilon_end = exploration;
    config.ddpg.noise_sigma = exploration;
    config.validate().map_err(|e| format!("--epsilon: {e}"))?;
    let path = args.data.join("robot").join(run_name(&config, ROBOT_WORLD));
    let mut job = Job::create(&path, config, body, device).map_err(|e| format!("--data: {e}"))?;
    job.trainer_mut()
        .agent_mut()
        .load_policy(policy)
        .map_err(|e| format!("--weights: {e}"))?;
    Ok(job)
}

/// A run on the robot continued from its checkpoint (after a stop or a crash).
fn resume(
    path: &Path,
    body: KobukiBody,
    device: &mdrl_learn::Device,
) -> Result<Job<KobukiBody>, String> {
    RunDir::open(path).map_err(|e| format!("--resume: {e}"))?;
    if !path.join(files::CHECKPOINT).is_file() {
        return Err(format!(
            "--resume {}: the run has no checkpoint",
            path.display()
        ));
    }
    let config = Job::<KobukiBody>::read_config(path).map_err(|e| format!("--resume: {e}"))?;
    if config.world != ROBOT_WORLD {
        return Err(format!(
            "--resume {}: a run in world \"{}\", not on the robot",
            path.display(),
            config.world
        ));
    }
    let mut body = Some(body);
    Job::resume(
        path,
        |_| {
            body.take()
                .ok_or_else(|| JobError::Config(ConfigError::new("body", "made once")))
        },
        device,
    )
    .map_err(|e| format!("--resume: {e}"))
}

/// `--depth`: `tcp:HOST:PORT` (a live stream: the newest frame is used), or the path of a file
/// or pipe of raw frames (read in order).
fn open_depth(
    arg: &str,
    (width, height): (usize, usize),
) -> Result<Box<dyn DepthSource + Send>, String> {
    let bad = |e: &dyn std::fmt::Display| format!("--depth {arg}: {e}");
    if let Some(addr) = arg.strip_prefix("tcp:") {
        let stream = TcpStream::connect(addr).map_err(|e| bad(&e))?;
        let reader = RawDepthReader::new(stream, width, height).map_err(|e| bad(&e))?;
        return Ok(Box::new(LatestFrame::spawn(reader, Duration::from_secs(2))));
    }
    let file = File::open(arg).map_err(|e| bad(&e))?;
    let reader =
        RawDepthReader::new(std::io::BufReader::new(file), width, height).map_err(|e| bad(&e))?;
    Ok(Box::new(reader))
}

/// `--depth-size WxH`.
pub fn parse_size(text: &str) -> Result<(usize, usize), String> {
    let parts: Vec<&str> = text.split('x').collect();
    match parts.as_slice() {
        [w, h] => match (w.parse::<usize>(), h.parse::<usize>()) {
            (Ok(w), Ok(h)) if w > 0 && h > 0 && w <= 8192 && h <= 8192 => Ok((w, h)),
            _ => Err("expected WIDTHxHEIGHT in pixels, each 1 to 8192, e.g. 640x480".into()),
        },
        _ => Err("expected WIDTHxHEIGHT in pixels, e.g. 640x480".into()),
    }
}
