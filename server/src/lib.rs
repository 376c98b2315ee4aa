//! The mdrl server (`mdrl serve`): training runs through a REST API on dedicated threads, live
//! progress over Server-Sent Events, a crash-safe run store in the data dir, the runs' weights,
//! and the browser page from the same origin.
//!
//! [`app()`] builds the router from an [`AppState`]; [`serve()`] binds it, recovers the run
//! store, connects the robot when asked to ([`robot_bridge`]), and shuts down gracefully on
//! Ctrl-C or SIGTERM: the robot gets speed 0 first, then every running run checkpoints.
#![warn(missing_docs)]
#![forbid(unsafe_code)]
#![recursion_limit = "256"]

pub mod app;
pub mod auth;
pub mod error;
pub mod events;
pub mod json_body;
pub mod listen;
pub mod names;
pub mod robot_bridge;
pub mod routes;
pub mod run_status;
pub mod run_store;
pub mod runner;
pub mod state;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

pub use app::app;
pub use error::ApiError;
pub use robot_bridge::{RobotBridge, RobotState};
pub use run_status::RunStatus;
pub use run_store::RunStore;
pub use runner::{RunSummary, Runner, SlurmExecutor};
pub use state::{AppState, SiteDirs};

/// How progress events are spaced at most: four a second is smooth for a chart and light for
/// the server.
pub const PROGRESS_INTERVAL: Duration = Duration::from_millis(250);

/// What `mdrl serve` was asked for.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Where to listen (`127.0.0.1:8080` by default: only this machine can reach it).
    pub addr: SocketAddr,
    /// The data dir (runs live in `DATA/runs/`).
    pub data_dir: PathBuf,
    /// The checkout holding `index.html`, `web/` and `worlds/`.
    pub site_root: PathBuf,
    /// Runs that train at once; more wait as `queued`.
    pub max_concurrent_runs: usize,
    /// A robot to connect at start-up (`--robot-kobuki` and the rest).
    pub robot: Option<RobotStartup>,
    /// The token every route that changes something needs from off the loopback interface
    /// (`--token`); with none they are refused from anywhere but this machine.
    pub token: Option<String>,
    /// Runs go to Slurm as jobs instead of threads here (`--executor slurm`).
    pub slurm: Option<SlurmExecutor>,
}

/// A robot to connect at start-up, as `POST /api/robot/connect` would.
#[derive(Debug, Clone)]
pub struct RobotStartup {
    /// The three links.
    pub ports: mdrl_robot::control::RobotPorts,
    /// A finished run's id or a shipped model's name.
    pub weights: String,
    /// Keep learning on board.
    pub learn: bool,
}

/// The state for `options`: the run store read back (runs cut off by a crash become
/// interrupted) and a shutdown signal that turns true when [`ShutdownTrigger::fire`] is called.
pub fn state(options: &ServeOptions) -> std::io::Result<(AppState, ShutdownTrigger)> {
    let store = RunStore::open(&options.data_dir)?;
    let runner = Runner::with_executor(
        store,
        options.max_concurrent_runs,
        PROGRESS_INTERVAL,
        options.slurm.clone(),
    )?;
    let (sender, receiver) = tokio::sync::watch::channel(false);
    let robot = RobotBridge::new(options.data_dir.clone());
    let state = AppState {
        runner: runner.clone(),
        site: SiteDirs::at(options.site_root.clone()),
        shutdown: receiver,
        robot: robot.clone(),
        token: options.token.clone().filter(|t| !t.is_empty()),
    };
    Ok((
        state,
        ShutdownTrigger {
            sender,
            runner,
            robot,
        },
    ))
}

/// Starts the shutdown: the robot gets speed 0, event streams end, queued runs become
/// interrupted, running runs checkpoint and end as interrupted.
pub struct ShutdownTrigger {
    sender: tokio::sync::watch::Sender<bool>,
    runner: Runner,
    robot: RobotBridge,
}

impl ShutdownTrigger {
    /// Fires the shutdown.
    pub fn fire(&self) {
        self.robot.begin_shutdown();
        let _ = self.sender.send(true);
        self.runner.begin_shutdown();
    }
}

/// Connects the robot of `--robot-*` before the server listens; an error names the flag.
async fn connect_at_startup(state: &AppState, startup: &RobotStartup) -> std::io::Result<()> {
    let flag = |e: ApiError| {
        let field = e.field.as_deref().unwrap_or("weights");
        std::io::Error::other(format!("--robot-{field}: {}", e.error))
    };
    let weights = names::checked("weights", &startup.weights).map_err(flag)?;
    let weights_path =
        robot_bridge::resolve_weights(&state.runner, &state.site.models, "weights", weights)
            .map_err(flag)?;
    let plan = robot_bridge::ConnectPlan {
        ports: startup.ports.clone(),
        weights: weights.to_string(),
        weights_path,
        learn: startup.learn,
        epsilon: None,
    };
    let robot = state.robot.clone();
    tokio::task::spawn_blocking(move || robot.connect(plan))
        .await
        .map_err(std::io::Error::other)?
        .map_err(flag)?;
    Ok(())
}

/// Serves until Ctrl-C or SIGTERM, then checkpoints every running run and returns. Prints the
/// URL to open once listening.
pub async fn serve(options: ServeOptions) -> std::io::Result<()> {
    let (state, trigger) = state(&options)?;
    let runner = state.runner.clone();
    let robot = state.robot.clone();
    let listener = tokio::net::TcpListener::bind(options.addr).await?;
    if let Some(startup) = &options.robot {
        connect_at_startup(&state, startup).await?;
    }
    let addr = listener.local_addr()?;
    println!(
        "mdrl serve: listening on http://{addr}/ (data in {})",
        options.data_dir.display()
    );
    if options.robot.is_some() {
        let connected = robot.state();
        println!(
            "mdrl serve: robot connected, driven by {} (run {})",
            connected.weights.as_deref().unwrap_or("?"),
            connected.run.as_deref().unwrap_or("?")
        );
    }
    // Bounded connections and header deadlines; the peer's address reaches the handlers,
    // which the guard of the changing routes reads (`listen`).
    listen::serve(listener, app(state), async move {
        shutdown_signal().await;
        tracing::info!("shutting down: stopping the robot, checkpointing running runs");
        trigger.fire();
    })
    .await?;
    tokio::task::spawn_blocking(move || {
        robot.join();
        runner.join();
    })
    .await
    .map_err(std::io::Error::other)?;
    tracing::info!("every run is saved; bye");
    Ok(())
}

/// Ctrl-C or SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = terminate => {},
    }
}
