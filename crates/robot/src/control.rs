//! The robot's control loop as a library (feature `control`): opening the three sensor links,
//! starting or resuming a learning run on the robot, and driving it at 5 Hz with the battery
//! policy. `mdrl robot` and the server's robot bridge both drive the robot through
//! [`ControlLoop`]; what differs between them (a log of JSON lines, an event stream, a policy
//! switched from a request) lives in their [`Supervisor`].
//!
//! Safety does not depend on this loop: [`KobukiBody`]'s link thread stops the motors on a
//! hazard and on a silent policy. This loop adds the paper's battery policy (stop, checkpoint,
//! play the recharge tune, wait for a charge, resume with the same step count, replay and
//! networks) and [`ControlLoop::finish`]: speed 0 first, then save what was learned.

use std::fs::File;
use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};

use mdrl_core::{BodyPart, ConfigError};
use mdrl_learn::run_dir::RunDir;
use mdrl_learn::run_name::run_name;
use mdrl_learn::{Algorithm, Job, JobError, Policy, RunConfig, StepReport, TrainError};

use crate::battery::{BatteryEvent, BatteryGuard, BatteryPolicy};
use crate::body::{KobukiBody, KobukiBodyConfig, StopHandle};
use crate::depth_frame::DetectFraming;
use crate::depth_source::{DepthSource, LatestFrame, RawDepthReader};
use crate::kobuki::command::{Command, SoundSequence};
use crate::serial::open_port;

/// The name runs on the robot carry in place of a world's.
pub const ROBOT_WORLD: &str = "kobuki";

/// How long both boards get to report after their ports are opened.
pub const READY_TIMEOUT: Duration = Duration::from_secs(5);

/// How often a paused robot looks at its battery.
const PAUSE_POLL: Duration = Duration::from_millis(200);

/// Where the robot's three sensors are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotPorts {
    /// The Kobuki's serial port.
    pub kobuki: String,
    /// The IR Arduino's serial port.
    pub ranges: String,
    /// `tcp:HOST:PORT` (a live stream, newest frame used) or a file or pipe path.
    pub depth: String,
    /// The depth frames' size, pixels.
    pub depth_size: (usize, usize),
}

/// Which link could not be opened, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OpenError {
    /// `kobuki`, `ranges` or `depth`: the link at fault.
    pub link: &'static str,
    /// What went wrong.
    pub message: String,
    /// Whether a board was opened but never reported (rather than failing to open).
    pub timed_out: bool,
}

impl core::fmt::Display for OpenError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: {}", self.link, self.message)
    }
}

/// Opens the three links and waits until both boards have reported.
pub fn open_body(ports: &RobotPorts) -> Result<KobukiBody, OpenError> {
    let fail = |link, message: String| OpenError {
        link,
        message,
        timed_out: false,
    };
    let depth = open_depth(&ports.depth, ports.depth_size).map_err(|e| fail("depth", e))?;
    // The Kobuki thread sends when a read returns (`KobukiBody`): a read that gives up within
    // 2 ms keeps each send within 2 ms of its 20 ms deadline while the base is silent. The IR
    // thread only reads.
    let kobuki = open_port(&ports.kobuki, crate::serial::KOBUKI_READ_TIMEOUT)
        .map_err(|e| fail("kobuki", format!("{}: {e}", ports.kobuki)))?;
    let ranges = open_port(&ports.ranges, crate::serial::IR_READ_TIMEOUT)
        .map_err(|e| fail("ranges", format!("{}: {e}", ports.ranges)))?;
    let body = KobukiBody::new(kobuki, ranges, depth, KobukiBodyConfig::default());
    if let Err(e) = body.wait_ready(READY_TIMEOUT) {
        let status = body.status();
        return Err(OpenError {
            link: if status.core.is_none() {
                "kobuki"
            } else {
                "ranges"
            },
            message: e.to_string(),
            timed_out: status.failure.is_none(),
        });
    }
    Ok(body)
}

/// A depth source: `tcp:HOST:PORT` (a live stream, read on its own thread, the newest frame
/// used), or the path of a file or pipe of raw frames (read in order).
pub fn open_depth(
    arg: &str,
    (width, height): (usize, usize),
) -> Result<Box<dyn DepthSource + Send>, String> {
    let bad = |e: &dyn core::fmt::Display| format!("{arg}: {e}");
    if let Some(addr) = arg.strip_prefix("tcp:") {
        // Bounded: a plain connect to an address that never answers waits for minutes, and the
        // server's connect would hold its robot slot all that time.
        let socket = std::net::ToSocketAddrs::to_socket_addrs(addr)
            .map_err(|e| bad(&e))?
            .next()
            .ok_or_else(|| bad(&"the address resolves to nothing"))?;
        let stream =
            TcpStream::connect_timeout(&socket, Duration::from_secs(2)).map_err(|e| bad(&e))?;
        // Framed (`mdrl emulate`'s, with sizes, sequence numbers and hashes:
        // crate::depth_frame) or raw (a camera tool's), as its first bytes say.
        let reader = DetectFraming::new(stream, (width, height)).map_err(|e| bad(&e))?;
        return Ok(Box::new(LatestFrame::spawn(reader, Duration::from_secs(2))));
    }
    let file = open_waiting_for_writer(Path::new(arg), DEPTH_OPEN_TIMEOUT).map_err(|e| bad(&e))?;
    let reader =
        RawDepthReader::new(std::io::BufReader::new(file), width, height).map_err(|e| bad(&e))?;
    Ok(Box::new(reader))
}

/// How long `--depth PIPE` waits for the camera's tool to open the pipe for writing.
pub const DEPTH_OPEN_TIMEOUT: Duration = Duration::from_secs(2);

/// Opens `path` for reading. A named pipe's open blocks until a writer opens it, for ever if
/// none does (a camera tool not started). So the open runs on a thread of its own, and a pipe
/// with no writer within `timeout` is an error. That thread ends when a writer comes, or with
/// the process.
fn open_waiting_for_writer(path: &Path, timeout: Duration) -> std::io::Result<File> {
    use std::os::unix::fs::FileTypeExt as _;
    let is_pipe = std::fs::metadata(path)?.file_type().is_fifo();
    if !is_pipe {
        return File::open(path);
    }
    let (sender, receiver) = std::sync::mpsc::channel();
    let owned = path.to_path_buf();
    std::thread::Builder::new()
        .name("depth pipe open".into())
        .spawn(move || {
            let _ = sender.send(File::open(owned));
        })?;
    match receiver.recv_timeout(timeout) {
        Ok(opened) => opened,
        Err(_) => Err(std::io::Error::new(
            std::io::ErrorKind::TimedOut,
            format!(
                "a named pipe that no program opened for writing within {} s (start the depth camera's tool first)",
                timeout.as_secs()
            ),
        )),
    }
}

/// A depth frame size `WIDTHxHEIGHT`, each 1 to 8192 pixels.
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

/// How a new run on the robot learns.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotRunOptions {
    /// Keep learning on board.
    pub learn: bool,
    /// ε for DQN, noise σ for DDPG (default: 0 when frozen, the preset's final value when
    /// learning).
    pub epsilon: Option<f32>,
    /// Seed of the exploration and the replay sampling.
    pub seed: u64,
    /// Steps between checkpoints.
    pub checkpoint_every: u64,
}

impl Default for RobotRunOptions {
    fn default() -> Self {
        Self {
            learn: false,
            epsilon: None,
            seed: 0,
            checkpoint_every: 1000,
        }
    }
}

/// Where a run error belongs: `field` is the option at fault (`epsilon`, `data`, `weights`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunError {
    /// The option at fault.
    pub field: &'static str,
    /// What went wrong.
    pub message: String,
}

impl core::fmt::Display for RunError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

fn run_error(field: &'static str) -> impl Fn(&dyn core::fmt::Display) -> RunError {
    move |e| RunError {
        field,
        message: e.to_string(),
    }
}

/// A job's error, about the link a body error came from (the first sensing happens when a job
/// starts), else about `field`.
fn job_error(field: &'static str) -> impl Fn(&JobError) -> RunError {
    move |e| {
        let body = match e {
            JobError::Body(b) | JobError::Train(TrainError::Body(b)) => Some(b),
            JobError::Checkpoint(mdrl_learn::CheckpointError::Train(TrainError::Body(b))) => {
                Some(b)
            }
            _ => None,
        };
        RunError {
            field: body.and_then(|b| b.part).map_or(field, part_field),
            message: e.to_string(),
        }
    }
}

/// The flag (and connect request field) that names `part`'s link.
fn part_field(part: BodyPart) -> &'static str {
    match part {
        BodyPart::Depth => "depth",
        BodyPart::Base => "kobuki",
        BodyPart::Ranges => "ranges",
    }
}

/// The run config of a new run on the robot from `policy` (the paper's robot learns for ever;
/// a caller bounds its own process).
pub fn robot_run_config(policy: &Policy, options: &RobotRunOptions) -> Result<RunConfig, RunError> {
    let mut config = policy.run_config();
    config.world = ROBOT_WORLD.to_string();
    config.seed = options.seed;
    config.steps = u64::MAX / 2;
    config.checkpoint_every = options.checkpoint_every;
    config.learning_starts = config.batch_size() as u64;
    let exploration = options
        .epsilon
        .unwrap_or(match (config.algorithm, options.learn) {
            (_, false) => 0.0,
            (Algorithm::Dqn, true) => config.dqn.epsilon_end,
            (Algorithm::Ddpg, true) => config.ddpg.noise_sigma,
        });
    config.dqn.epsilon_start = exploration;
    config.dqn.epsilon_end = exploration;
    config.ddpg.noise_sigma = exploration;
    config.validate().map_err(|e| run_error("epsilon")(&e))?;
    Ok(config)
}

/// A new run on the robot from simulation-trained weights, in
/// `DATA/robot/kobuki__{algo}__n{n}__{seed}__{time}/`.
pub fn start_job(
    data_dir: &Path,
    policy: &Policy,
    body: KobukiBody,
    options: &RobotRunOptions,
) -> Result<Job<KobukiBody>, RunError> {
    let config = robot_run_config(policy, options)?;
    let path = data_dir.join("robot").join(run_name(&config, ROBOT_WORLD));
    let mut job = Job::create(&path, config, body).map_err(|e| job_error("data")(&e))?;
    job.trainer_mut()
        .agent_mut()
        .load_policy(policy)
        .map_err(|e| run_error("weights")(&e))?;
    job.trainer_mut().set_learning(options.learn);
    Ok(job)
}

/// A run on the robot continued from its checkpoint (after a stop or a crash).
pub fn resume_job(path: &Path, body: KobukiBody) -> Result<Job<KobukiBody>, RunError> {
    let bad = run_error("resume");
    // Fails when the directory has no checkpoint, naming it.
    RunDir::open(path).map_err(|e| bad(&e))?;
    let config = Job::<KobukiBody>::read_config(path).map_err(|e| bad(&e))?;
    if config.world != ROBOT_WORLD {
        return Err(bad(&format!(
            "{}: a run in world \"{}\", not on the robot",
            path.display(),
            config.world
        )));
    }
    let mut body = Some(body);
    let mut job = Job::resume(path, |_| {
        body.take()
            .ok_or_else(|| JobError::Config(ConfigError::new("body", "made once")))
    })
    .map_err(|e| job_error("resume")(&e))?;
    // The checkpoint's frames are of a world the robot may since have left (it was carried,
    // or charged elsewhere): the stream starts again from what it senses now.
    job.trainer_mut()
        .restart_stream()
        .map_err(|e| bad(&format!("sensing after the resume: {e}")))?;
    Ok(job)
}

/// What the owner of a [`ControlLoop`] sees and decides. Every method but
/// [`Supervisor::interrupted`] has a default that does nothing.
pub trait Supervisor {
    /// Whether to end the loop now (a signal, a stop request).
    fn interrupted(&self) -> bool;

    /// Called before every step and at every look at the battery while paused: the place to
    /// change the job (load other weights, switch learning on or off).
    fn between_steps(&mut self, _job: &mut Job<KobukiBody>) {}

    /// A control step was taken.
    fn stepped(&mut self, _job: &Job<KobukiBody>, _report: &StepReport) {}

    /// The battery is low: the motors are stopped, a checkpoint is saved, the tune played.
    fn paused(&mut self, _job: &Job<KobukiBody>, _volts: f32) {}

    /// Still paused (about five times a second).
    fn waiting(&mut self, _job: &Job<KobukiBody>) {}

    /// The battery is charged again; driving goes on.
    fn resumed(&mut self, _job: &Job<KobukiBody>, _volts: f32, _charged: bool) {}
}

/// Why [`ControlLoop::run`] ended without a failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// The supervisor said stop.
    Interrupted,
    /// The step limit was reached.
    StepsDone,
}

impl Ended {
    /// `interrupted` or `steps done`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Interrupted => "interrupted",
            Self::StepsDone => "steps done",
        }
    }
}

/// What [`ControlLoop::finish`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Finished {
    /// The run's step count.
    pub step: u64,
    /// Control periods this body drove.
    pub steps_driven: u64,
    /// How many of them collided.
    pub collisions: u64,
    /// Whether the last checkpoint was saved.
    pub saved: Result<(), String>,
}

/// The paper's loop on the robot: a [`Job`] over a [`KobukiBody`] with the battery policy.
pub struct ControlLoop {
    job: Job<KobukiBody>,
    guard: BatteryGuard,
    stop: StopHandle,
    started: Instant,
    first_step: u64,
}

impl ControlLoop {
    /// A loop over `job` with `battery` as its battery policy (checked by the caller with
    /// [`BatteryPolicy::validate`]).
    pub fn new(job: Job<KobukiBody>, battery: BatteryPolicy) -> Self {
        let stop = job.trainer().body().stop_handle();
        Self {
            first_step: job.steps(),
            job,
            guard: BatteryGuard::new(battery),
            stop,
            started: Instant::now(),
        }
    }

    /// The job.
    pub fn job(&self) -> &Job<KobukiBody> {
        &self.job
    }

    /// The job, to change.
    pub fn job_mut(&mut self) -> &mut Job<KobukiBody> {
        &mut self.job
    }

    /// When the loop was made; step times count from it.
    pub fn started(&self) -> Instant {
        self.started
    }

    /// The run's step count when the loop was made.
    pub fn first_step(&self) -> u64 {
        self.first_step
    }

    /// A handle that stops the motors from any thread.
    pub fn stop_handle(&self) -> StopHandle {
        self.stop.clone()
    }

    /// Steps until `steps` more were taken (`None`: for ever), the supervisor interrupts, or
    /// something fails (a link, the battery checkpoint, a learning step).
    pub fn run(
        &mut self,
        steps: Option<u64>,
        supervisor: &mut impl Supervisor,
    ) -> Result<Ended, String> {
        loop {
            supervisor.between_steps(&mut self.job);
            if supervisor.interrupted() {
                return Ok(Ended::Interrupted);
            }
            let taken = self.job.steps() - self.first_step;
            if steps.is_some_and(|n| taken >= n) {
                return Ok(Ended::StepsDone);
            }
            let status = self.job.trainer().body().status();
            if let Some(failure) = status.failure {
                return Err(failure);
            }
            if let Some(core) = status.core
                && let BatteryEvent::Pause { volts } =
                    self.guard.update(self.started.elapsed(), &core)
            {
                let body = self.job.trainer().body();
                body.stop_now();
                body.send(Command::SoundSequence(SoundSequence::Recharge));
                self.job.save().map_err(|e| e.to_string())?;
                supervisor.paused(&self.job, volts);
                if !self.wait_for_charge(supervisor)? {
                    return Ok(Ended::Interrupted);
                }
            }
            let report = match self.job.step(self.started.elapsed().as_secs_f64()) {
                Ok(report) => report,
                // A stop from another thread (a signal, the server) fails the step it lands
                // in; that is an interruption, whichever of flag and stop was set first.
                Err(_) if supervisor.interrupted() || self.stop.is_stopped() => {
                    return Ok(Ended::Interrupted);
                }
                Err(e) => return Err(e.to_string()),
            };
            supervisor.stepped(&self.job, &report);
        }
    }

    /// Waits, motors stopped, until the battery policy says resume (true) or the supervisor
    /// interrupts (false).
    fn wait_for_charge(&mut self, supervisor: &mut impl Supervisor) -> Result<bool, String> {
        loop {
            std::thread::sleep(PAUSE_POLL);
            supervisor.between_steps(&mut self.job);
            if supervisor.interrupted() {
                return Ok(false);
            }
            let status = self.job.trainer().body().status();
            if let Some(failure) = status.failure {
                return Err(failure);
            }
            supervisor.waiting(&self.job);
            let Some(core) = status.core else { continue };
            if let BatteryEvent::Resume { volts, charged } =
                self.guard.update(self.started.elapsed(), &core)
            {
                // The robot stood while it charged (or was moved to the dock and back): what
                // it sees now does not follow from its last move.
                self.job
                    .trainer_mut()
                    .restart_stream()
                    .map_err(|e| e.to_string())?;
                supervisor.resumed(&self.job, volts, charged);
                return Ok(true);
            }
        }
    }

    /// Speed 0 first, then the checkpoint, then the ports are let go (speed 0 is written once
    /// more as each link closes).
    pub fn finish(self) -> Finished {
        self.stop.stop();
        let saved = self.job.save().map_err(|e| e.to_string());
        let (steps_driven, collisions) = self.job.trainer().body().counts();
        let step = self.job.steps();
        drop(self.job);
        Finished {
            step,
            steps_driven,
            collisions,
            saved,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pipe of `name` in the temporary folder, made by `mkfifo`.
    fn named_pipe(name: &str) -> std::path::PathBuf {
        let path = std::env::temp_dir().join(format!("mdrl-{name}-{}", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let made = std::process::Command::new("mkfifo")
            .arg(&path)
            .status()
            .unwrap();
        assert!(made.success());
        path
    }

    #[test]
    fn a_depth_pipe_with_no_writer_is_an_error_naming_it_not_a_hang() {
        let pipe = named_pipe("depth-no-writer");
        let arg = pipe.display().to_string();
        let error = open_depth(&arg, (80, 60))
            .err()
            .expect("no writer: refused");
        assert!(error.starts_with(&arg), "{error}");
        assert!(error.contains("no program opened for writing"), "{error}");
        let _ = std::fs::remove_file(&pipe);
    }

    #[test]
    fn a_depth_pipe_with_a_writer_gives_its_frames() {
        let pipe = named_pipe("depth-writer");
        let writer = {
            let pipe = pipe.clone();
            std::thread::spawn(move || {
                let frame: Vec<u8> = (0..80 * 60).flat_map(|_| 1500u16.to_le_bytes()).collect();
                std::fs::write(pipe, frame).unwrap();
            })
        };
        let mut source = open_depth(&pipe.display().to_string(), (80, 60)).unwrap();
        let frame = source.next_frame().unwrap();
        assert_eq!(frame.len(), 80 * 60);
        assert!((frame[0] - 1.5).abs() < 1e-6, "{}", frame[0]);
        writer.join().unwrap();
        let _ = std::fs::remove_file(&pipe);
    }
}
