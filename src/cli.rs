//! The command-line grammar. Bad arguments are reported as one line naming the argument.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::error::ErrorKind;
use clap::{Parser, Subcommand, ValueEnum};
use mdrl_core::{BaselinePolicy, Pose};

/// Memory-based deep reinforcement learning for a robot that explores rooms by itself.
#[derive(Debug, Parser)]
#[command(name = "mdrl", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the shipped worlds with their size, shape count and free floor area.
    Worlds(WorldsArgs),
    /// Show the raw depth, the IR readings and the fused frame at a pose: a world author's
    /// debugging tool.
    Sense(SenseArgs),
    /// Drive a simple policy in a world and report speed, collisions, coverage and reward.
    Sim(SimArgs),
    /// Train an agent (DQN or DDPG) in a world, into a run directory with checkpoints.
    Train(TrainArgs),
    /// Run trained weights in a world, frozen or still learning, and report exploration.
    Eval(EvalArgs),
    /// Draw reward windows, coverage and collisions of one or several runs (SVG and PNG).
    Plot(PlotArgs),
    /// Train and evaluate a grid of configs × seeds under a fixed protocol (resumable).
    Sweep(SweepArgs),
    /// One task of a sweep submitted to Slurm: what the sbatch scripts of `mdrl sweep
    /// --executor slurm` run, one array task each.
    SweepTask(SweepTaskArgs),
    /// Draw a sweep's learning curves and evaluation tables from its run files.
    Report(ReportArgs),
    /// Serve the browser demo and the training API (REST and Server-Sent Events).
    Serve(ServeArgs),
    /// Drive a real Kobuki with trained weights at 5 Hz, optionally learning on board.
    Robot(RobotArgs),
    /// Be a Kobuki and the IR Arduino on pseudo-terminals, backed by the simulator.
    Emulate(EmulateArgs),
}

#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    /// The Kobuki's serial port (e.g. /dev/ttyUSB0, or a path `mdrl emulate` printed).
    #[arg(long, value_name = "PORT")]
    pub kobuki: String,
    /// The IR Arduino's serial port (e.g. /dev/ttyACM0).
    #[arg(long, value_name = "PORT")]
    pub ranges: String,
    /// Depth frames of raw little-endian u16 millimetres: a file or pipe path (read in
    /// order), or tcp:HOST:PORT (a live stream; the newest frame is used).
    #[arg(long, value_name = "SOURCE")]
    pub depth: String,
    /// Size of the depth frames, WIDTHxHEIGHT pixels.
    #[arg(long, default_value = "640x480", value_name = "WxH", allow_hyphen_values = true,
          value_parser = mdrl_robot::control::parse_size)]
    pub depth_size: (usize, usize),
    /// Weights to start from (`weights.mdrl` of a run trained in simulation).
    #[arg(long, required_unless_present = "resume")]
    pub weights: Option<PathBuf>,
    /// Keep learning on board (online adaptation with the replay and the same agent).
    #[arg(long)]
    pub learn: bool,
    /// Data dir: the run goes to DATA/robot/kobuki__{algo}__n{n}__{seed}__{time}/.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Continue a run on the robot from its checkpoint.
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// Stop after this many control steps (default: run until Ctrl-C or SIGTERM).
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: Option<u64>,
    /// Exploration: ε for DQN, noise σ for DDPG (default 0 frozen; 0.1 or 0.2 learning).
    #[arg(long, allow_negative_numbers = true)]
    pub epsilon: Option<f32>,
    /// Seed of the exploration and the replay sampling.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Steps between checkpoints.
    #[arg(long, default_value_t = 1000, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: u64,
    /// Pause for a charge below this battery voltage, volts.
    #[arg(long, default_value_t = 14.0, allow_negative_numbers = true)]
    pub battery_low: f32,
    /// Resume once the battery is back at this voltage (or the charger says charged), volts.
    #[arg(long, default_value_t = 15.5, allow_negative_numbers = true)]
    pub battery_resume: f32,
    /// Seconds the voltage must stay low before pausing (a dip under load is not a flat
    /// battery).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub battery_hold: f32,
    /// Fault injection for tests: after this many steps the policy falls silent (the link
    /// thread goes on, so the watchdog must stop the base) until Ctrl-C or SIGTERM.
    #[arg(long, value_name = "STEPS")]
    pub stall_after: Option<u64>,
}

#[derive(Debug, clap::Args)]
pub struct EmulateArgs {
    /// A shipped world's name, or the path of a world JSON file.
    #[arg(long, default_value = "simple")]
    pub world: String,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Battery voltage at start, volts.
    #[arg(long, default_value_t = 16.5, allow_negative_numbers = true)]
    pub battery: f32,
    /// Battery drain on its own, volts per second (default: full to 13.2 V in 3 hours).
    #[arg(long, default_value_t = (16.5 - 13.2) / (3.0 * 3600.0), allow_negative_numbers = true)]
    pub drain: f32,
    /// Charging rate on the dock, volts per second (default: 13.2 V to full in 90 minutes).
    #[arg(long, default_value_t = (16.5 - 13.2) / (1.5 * 3600.0), allow_negative_numbers = true)]
    pub charge_rate: f32,
    /// Local TCP port serving the depth frames (0: any free port; the log names it).
    #[arg(long, default_value_t = 0)]
    pub depth_port: u16,
    /// How much the encoders overstate each turn, as a real base's scrubbing wheels do (0.05:
    /// a 90° turn counts as 94.5°); the gyro reads the true heading. 0 to 1.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub turn_slip: f64,
}

#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on. The default is reachable from this machine only; use
    /// 0.0.0.0:8080 to open it to the network.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: std::net::SocketAddr,
    /// Data dir: training runs live in DATA/runs/.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// The checkout holding index.html, web/ and worlds/ (default: the one this binary was
    /// built from).
    #[arg(long)]
    pub site: Option<PathBuf>,
    /// Training runs at once; further runs wait as queued (on this machine; on Slurm the
    /// cluster queues them).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=64))]
    pub max_runs: u64,
    /// Where training runs go: threads of this server, or Slurm jobs (`POST /api/runs` submits
    /// one; the run directories must be on a filesystem the nodes share).
    #[arg(long, value_enum, default_value = "local")]
    pub executor: Executor,
    /// Slurm's options, for `--executor slurm`.
    #[command(flatten)]
    pub slurm: SlurmArgs,
    /// Connect a robot at start-up: the Kobuki's serial port (with --robot-ranges,
    /// --robot-depth and --robot-weights).
    #[arg(long, value_name = "PORT", requires_all = ["robot_ranges", "robot_depth", "robot_weights"])]
    pub robot_kobuki: Option<String>,
    /// The robot's IR Arduino serial port.
    #[arg(long, value_name = "PORT", requires = "robot_kobuki")]
    pub robot_ranges: Option<String>,
    /// The robot's depth frames: tcp:HOST:PORT or a file or pipe of raw frames.
    #[arg(long, value_name = "SOURCE", requires = "robot_kobuki")]
    pub robot_depth: Option<String>,
    /// Size of the robot's depth frames, WIDTHxHEIGHT pixels.
    #[arg(long, default_value = "640x480", value_name = "WxH", allow_hyphen_values = true,
          value_parser = mdrl_robot::control::parse_size)]
    pub robot_depth_size: (usize, usize),
    /// What drives the robot: a finished run's id (in DATA/runs/) or a shipped model's name.
    #[arg(long, value_name = "NAME", requires = "robot_kobuki")]
    pub robot_weights: Option<String>,
    /// The robot keeps learning on board.
    #[arg(long, requires = "robot_kobuki")]
    pub robot_learn: bool,
    /// Every route that changes something (runs: create, stop, resume, delete; the robot:
    /// connect, policy, stop) needs `Authorization: Bearer TOKEN` from off the loopback
    /// interface; without a token such requests are refused. Reading needs nothing.
    #[arg(long, value_name = "TOKEN", alias = "robot-token")]
    pub token: Option<String>,
}

#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The sweep file (JSON: configs, seeds, checkpoint rule, evaluation, baselines).
    #[arg(value_name = "SWEEP")]
    pub sweep: PathBuf,
    /// The sweep directory (default: results/NAME, NAME from the sweep file).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Tasks run at once.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: u64,
    /// Check the sweep file and list its tasks with what is done of each; train nothing.
    #[arg(long, conflicts_with = "status")]
    pub dry_run: bool,
    /// Show each task's state: what its files say is done and, for a sweep submitted to Slurm,
    /// its job's state (from squeue, and sacct or scontrol), with the log tail of a failed one.
    #[arg(long)]
    pub status: bool,
    /// Where the tasks run: on this machine, or as Slurm jobs (a job array that trains, one
    /// task per run, and a dependent array that evaluates).
    #[arg(long, value_enum, default_value = "local")]
    pub executor: Executor,
    /// Slurm's options, for `--executor slurm`.
    #[command(flatten)]
    pub slurm: SlurmArgs,
}

/// The sbatch options of `--executor slurm` (`mdrl sweep` and `mdrl serve`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SlurmArgs {
    /// Slurm: the partition (sbatch --partition).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Slurm: the account charged (sbatch --account).
    #[arg(long, value_name = "A")]
    pub account: Option<String>,
    /// Slurm: each job's time limit, in any form sbatch takes (e.g. 2:00:00). A sweep's
    /// task gets SIGTERM 120 s before it, checkpoints, and is requeued.
    #[arg(long, value_name = "T")]
    pub time: Option<String>,
    /// Slurm: CPUs per task (sbatch --cpus-per-task; the task's compute threads).
    #[arg(long, value_name = "C", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub cpus: Option<u32>,
    /// Slurm: generic resources per task (sbatch --gres, e.g. gpu:1).
    #[arg(long, value_name = "G")]
    pub gres: Option<String>,
    /// Slurm: a further sbatch option, written into both scripts as is (repeatable), e.g.
    /// --sbatch-arg=--qos=long.
    #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
}

impl SlurmArgs {
    /// As the Slurm client takes them.
    pub fn options(&self) -> mdrl_slurm::SlurmOptions {
        mdrl_slurm::SlurmOptions {
            partition: self.partition.clone(),
            account: self.account.clone(),
            time: self.time.clone(),
            cpus: self.cpus,
            gres: self.gres.clone(),
            extra: self.sbatch_args.clone(),
        }
    }

    /// The first flag given, for an executor that takes none.
    pub fn first_given(&self) -> Option<&'static str> {
        [
            (self.partition.is_some(), "--partition"),
            (self.account.is_some(), "--account"),
            (self.time.is_some(), "--time"),
            (self.cpus.is_some(), "--cpus"),
            (self.gres.is_some(), "--gres"),
            (!self.sbatch_args.is_empty(), "--sbatch-arg"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag))
    }
}

/// Where a sweep's tasks, or the server's training runs, run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Executor {
    /// On this machine (a sweep's `--jobs` at a time, the server's `--max-runs`).
    Local,
    /// As Slurm jobs (a sweep's `--jobs` array tasks at a time).
    Slurm,
}

#[derive(Debug, clap::Args)]
pub struct SweepTaskArgs {
    /// The sweep directory (with the sweep.json and configs/ its sweep pinned).
    #[arg(value_name = "SWEEP_DIR")]
    pub dir: PathBuf,
    /// Which stage's task: `train` (one per run) or `evaluate` (one per run and baseline
    /// replica; a run must be trained).
    #[arg(long, value_enum)]
    pub stage: SweepStage,
    /// The task's index in its stage (the array task id, SLURM_ARRAY_TASK_ID).
    #[arg(long, allow_negative_numbers = true)]
    pub index: u64,
}

/// A stage of a sweep on Slurm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SweepStage {
    /// Training: the job array, one task per run.
    Train,
    /// Evaluation: the dependent job array, one task per run and per baseline replica.
    Evaluate,
}

#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// A sweep directory (`results/NAME`).
    #[arg(value_name = "SWEEP_DIR")]
    pub dir: PathBuf,
    /// Where the figures, CSV and Markdown go (default: SWEEP_DIR/report).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// Run directories to draw, one line each.
    #[arg(required = true, value_name = "RUN")]
    pub runs: Vec<PathBuf>,
    /// Output path without extension: writes OUT.svg and OUT.png.
    #[arg(long, default_value = "runs/plot")]
    pub out: PathBuf,
}

#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// One of the paper's presets: dqn-n1, dqn-n5, dqn-n8 (the default), ddpg.
    #[arg(long, conflicts_with = "config", value_parser = parse_preset)]
    pub preset: Option<String>,
    /// A run config file (JSON; every field optional, unknown fields refused).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override the config's world: a shipped world's name or a world file.
    #[arg(long)]
    pub world: Option<String>,
    /// Override the config's step budget (with --resume: extend a run to this many steps).
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: Option<u64>,
    /// Override the config's seed.
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Override the steps between checkpoints.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
    /// Override the config's backend: flex (the default), tch_cpu or tch_cuda (a build with
    /// `--features tch`), wgpu (`--features wgpu`).
    #[arg(long, value_parser = parse_backend)]
    pub backend: Option<mdrl_learn::BackendKind>,
    /// Folder in which the run's directory is made.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    /// Continue the run in this directory from its last checkpoint (a directory with only its
    /// config.json, as the server makes for a Slurm job, starts at step 0).
    #[arg(long, conflicts_with_all = ["preset", "config", "world", "seed", "checkpoint_every", "backend"])]
    pub resume: Option<PathBuf>,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// A weights file (`weights.mdrl` of a run, or a shipped model).
    #[arg(long)]
    pub weights: PathBuf,
    /// A shipped world's name, or the path of a world file.
    #[arg(long, default_value = "complex")]
    pub world: String,
    /// Control steps to run.
    #[arg(long, default_value_t = 5000, allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: u64,
    /// Keep learning while running (online adaptation to the new world).
    #[arg(long)]
    pub learn: bool,
    /// Exploration: ε for DQN, noise σ for DDPG (default 0 frozen; 0.1 or 0.2 learning).
    #[arg(long, allow_negative_numbers = true)]
    pub epsilon: Option<f32>,
    /// Seed of the sensor noise and the exploration.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Print the result as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write every step (pose, action, Q values or actor output, ranges, bumpers,
    /// collision, reward) to this file, one JSON object per line.
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Drive with turns held this many steps instead of the weights' own setting
    /// (`actions.turn_hold_steps`; 1 chooses every step; DQN only).
    #[arg(long, value_name = "STEPS", allow_negative_numbers = true)]
    pub turn_hold_steps: Option<u32>,
    /// Drive with the opposite turn closed this many steps after a turn instead of the
    /// weights' own setting (`actions.turn_commit_steps`; 1 leaves every action open). For
    /// DDPG an opposite turn in place is driven towards the committed side.
    #[arg(long, value_name = "STEPS", allow_negative_numbers = true)]
    pub turn_commit_steps: Option<u32>,
    /// Drive with Forward (DQN) or the gas (DDPG) closed while a bumper is pressed
    /// (`actions.bumper_shield`), `on` or `off`, instead of the weights' own setting.
    #[arg(long, value_name = "on|off", value_parser = parse_on_off)]
    pub bumper_shield: Option<bool>,
    /// Drive with the visit band and the novelty bonus counting a cell as visited for this
    /// many steps after the body left it, instead of the weights' own window
    /// (`reward.novelty_window_steps`); 0: for the whole drive.
    #[arg(long, value_name = "STEPS", allow_negative_numbers = true)]
    pub visit_window_steps: Option<u64>,
}

fn parse_on_off(text: &str) -> Result<bool, String> {
    match text {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err("expected on or off".into()),
    }
}

fn parse_preset(text: &str) -> Result<String, String> {
    if mdrl_learn::PRESETS.contains(&text) {
        Ok(text.to_string())
    } else {
        Err(format!(
            "expected one of {}",
            mdrl_learn::PRESETS.join(", ")
        ))
    }
}

fn parse_backend(text: &str) -> Result<mdrl_learn::BackendKind, String> {
    let kind = mdrl_learn::BackendKind::from_name(text)
        .ok_or_else(|| "expected one of flex, tch_cpu, tch_cuda, wgpu".to_string())?;
    kind.device().map_err(|e| e.message)?;
    Ok(kind)
}

#[derive(Debug, clap::Args)]
pub struct WorldsArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SenseFormat {
    /// Everything as JSON: depth in metres, ranges, the fused frame's bytes.
    Json,
    /// A binary PGM image, raw depth (left) beside the fused frame (right), the IR readings in
    /// a comment.
    Pgm,
}

#[derive(Debug, clap::Args)]
pub struct SenseArgs {
    /// A shipped world's name, or the path of a world JSON file.
    #[arg(long)]
    pub world: String,
    /// The robot's pose: x and y in metres, yaw in radians.
    #[arg(long, value_name = "X,Y,YAW", value_parser = parse_pose, allow_hyphen_values = true)]
    pub pose: Pose,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Exact readings, without noise or dropout.
    #[arg(long)]
    pub no_noise: bool,
    /// Fuse with the clearance view for a disc of this radius in metres (`fusion.clearance_radius_m`;
    /// 0, the paper's fusion, leaves it off): each column shows how far the body could drive along it
    /// where that is nearer than the depth.
    #[arg(
        long,
        value_name = "METRES",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub clearance_radius_m: f32,
    /// Output format.
    #[arg(long, value_enum, default_value_t = SenseFormat::Json)]
    pub format: SenseFormat,
}

#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// A shipped world's name, or the path of a world JSON file.
    #[arg(long, default_value = "simple")]
    pub world: String,
    /// Control steps (0.2 s each) to drive.
    #[arg(long, default_value_t = 1000, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    pub steps: u64,
    /// The policy: random, forward, wander, or frontier (a frontier explorer with a memory and
    /// a search, `mdrl_core::frontier_explorer`).
    #[arg(long, default_value = "wander", value_parser = parse_policy)]
    pub policy: BaselinePolicy,
    /// Seed of the sensor noise and of the policy's random choices.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Print one JSON line instead: the evaluation record a sweep stores for a baseline.
    #[arg(long)]
    pub json: bool,
}

fn parse_pose(text: &str) -> Result<Pose, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let numbers: Result<Vec<f32>, _> = parts.iter().map(|p| p.parse::<f32>()).collect();
    match numbers {
        Ok(n) if n.len() == 3 && n.iter().all(|v| v.is_finite()) => Ok(Pose::new(n[0], n[1], n[2])),
        _ => Err(
            "expected three finite numbers x,y,yaw (metres, metres, radians), e.g. 0.5,-1,1.57"
                .into(),
        ),
    }
}

fn parse_policy(text: &str) -> Result<BaselinePolicy, String> {
    BaselinePolicy::from_name(text)
        .ok_or_else(|| format!("expected one of {}", BaselinePolicy::names()))
}

/// Prints help and version as clap does; any other error as its first line only, which names
/// the argument, and exits with 2.
pub fn report_usage_error(error: clap::Error) -> ExitCode {
    match error.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = error.print();
            if error.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            }
        }
        _ => {
            // clap's message is the first paragraph (a list of missing arguments continues it on
            // indented lines); usage and tips follow a blank line.
            let rendered = error.render().to_string();
            let paragraph: Vec<&str> = rendered
                .lines()
                .map(str::trim)
                .take_while(|l| !l.is_empty())
                .collect();
            eprintln!("{}", paragraph.join(" "));
            ExitCode::from(2)
        }
    }
}
