//! The robot bridge: `mdrl serve` drives a Kobuki (or `mdrl emulate`) with the weights of a
//! finished run or a shipped model, through the same [`ControlLoop`] as `mdrl robot`, and
//! shows its state to the API.
//!
//! The control loop runs on its own OS thread, never on the async workers. Its state (odometry
//! pose, IR ranges, bumpers, battery, the command on the wire, step) is kept here for
//! `GET /api/robot` and sent to `GET /api/robot/events` followers at most once per
//! [`STATE_INTERVAL`], with a `status` event at every change. A policy switch is handed to the
//! loop, which loads it between two steps and answers. A stop (the route, or the server's
//! shutdown) sends speed 0 through the body's stop handle at once, then the loop saves its
//! checkpoint and lets go of the ports.

//!
//! Split by job: [`state`] is what the API shows, [`plan`] what a connect request resolves to,
//! and the drive thread's side is in `drive.rs`.

mod drive;
pub mod plan;
pub mod state;

pub use plan::{ConnectPlan, resolve_weights};
pub use state::{BridgeStatus, BumpersView, PortsView, PoseView, RobotEvent, RobotState};

use drive::drive;
use plan::load_policy;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, RwLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use axum::http::StatusCode;
use mdrl_learn::{Algorithm, Job, Policy, StepReport};
use mdrl_robot::control::{ControlLoop, RobotRunOptions, Supervisor, open_body, start_job};
use mdrl_robot::{BatteryPolicy, KobukiBody, StopHandle};
use tokio::sync::broadcast;

use crate::error::ApiError;

/// State events are spaced at least this much (the loop steps at 5 Hz; a pause polls the
/// battery at 5 Hz too).
pub const STATE_INTERVAL: Duration = Duration::from_millis(100);

/// Events a slow follower may fall behind by before it is told it lagged.
const EVENT_BUFFER: usize = 64;

/// How long a policy switch waits for the loop to take it (a learning step can be slow).
const SWITCH_TIMEOUT: Duration = Duration::from_secs(20);

struct Switch {
    policy: Policy,
    weights: String,
    reply: mpsc::SyncSender<Result<(), String>>,
}

struct Connection {
    stop: StopHandle,
    interrupt: Arc<AtomicBool>,
    switches: mpsc::Sender<Switch>,
    thread: Option<JoinHandle<()>>,
    algorithm: Algorithm,
    stack_frames: usize,
}

enum Slot {
    Idle,
    Connecting,
    Connected(Connection),
}

struct Inner {
    data_dir: PathBuf,
    state: RwLock<RobotState>,
    events: broadcast::Sender<RobotEvent>,
    slot: Mutex<Slot>,
    state_interval: Duration,
    shutting_down: AtomicBool,
}

/// How long shutdown waits for a connect that is still opening its ports (the boards get 5 s
/// to answer).
pub const JOIN_CONNECTING: Duration = Duration::from_secs(10);

/// The server's robot: at most one connection at a time. Cheap to clone; clones share it.
#[derive(Clone)]
pub struct RobotBridge {
    inner: Arc<Inner>,
}

impl RobotBridge {
    /// A bridge with no robot; runs on the robot go to `DATA/robot/`.
    pub fn new(data_dir: PathBuf) -> Self {
        Self::with_interval(data_dir, STATE_INTERVAL)
    }

    /// A bridge that sends state events at most once per `state_interval`.
    pub fn with_interval(data_dir: PathBuf, state_interval: Duration) -> Self {
        let (events, _) = broadcast::channel(EVENT_BUFFER);
        Self {
            inner: Arc::new(Inner {
                data_dir,
                state: RwLock::new(RobotState::disconnected()),
                events,
                slot: Mutex::new(Slot::Idle),
                state_interval,
                shutting_down: AtomicBool::new(false),
            }),
        }
    }

    /// The state now.
    pub fn state(&self) -> RobotState {
        self.inner
            .state
            .read()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    /// The state now and a receiver of later events, taken together so that none falls
    /// between them.
    pub fn subscribe(&self) -> (RobotState, broadcast::Receiver<RobotEvent>) {
        let state = self
            .inner
            .state
            .read()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        (state.clone(), self.inner.events.subscribe())
    }

    fn slot(&self) -> std::sync::MutexGuard<'_, Slot> {
        self.inner.slot.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Connects and starts driving (blocking: opens the ports and waits up to 5 s for both
    /// boards). 409 when a robot is connected already.
    pub fn connect(&self, plan: ConnectPlan) -> Result<RobotState, ApiError> {
        {
            let mut slot = self.slot();
            if self.inner.shutting_down.load(Ordering::SeqCst) {
                return Err(ApiError::shutting_down());
            }
            match &mut *slot {
                Slot::Idle => {}
                Slot::Connecting => {
                    return Err(ApiError::conflict("a robot is being connected already"));
                }
                Slot::Connected(connection) => {
                    if !connection.thread.as_ref().is_some_and(|t| t.is_finished()) {
                        return Err(ApiError::conflict(
                            "a robot is connected already; POST /api/robot/stop first",
                        ));
                    }
                    // Its loop ended by itself (a failed link): reap it.
                    if let Some(thread) = connection.thread.take() {
                        let _ = thread.join();
                    }
                }
            }
            *slot = Slot::Connecting;
        }
        // A panic while opening (a device library's) must not leave the slot Connecting for
        // ever, where every later connect would get 409.
        let opened = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.open(&plan)))
            .unwrap_or_else(|_| Err(ApiError::internal("connecting the robot panicked")));
        match opened {
            Ok(connection) => {
                let mut slot = self.slot();
                // The server may have begun to shut down while the ports opened: then this
                // robot must not drive. Checked under the slot's lock, which shutdown takes too.
                if self.inner.shutting_down.load(Ordering::SeqCst) {
                    *slot = Slot::Idle;
                    drop(slot);
                    Self::end(connection);
                    self.inner.update(|s| s.connected = false);
                    self.inner.set_status(BridgeStatus::Disconnected, None);
                    return Err(ApiError::shutting_down());
                }
                *slot = Slot::Connected(connection);
                drop(slot);
                Ok(self.state())
            }
            Err(e) => {
                *self.slot() = Slot::Idle;
                self.inner
                    .set_status(BridgeStatus::Disconnected, Some(e.error.clone()));
                Err(e)
            }
        }
    }

    fn open(&self, plan: &ConnectPlan) -> Result<Connection, ApiError> {
        let policy = load_policy("weights", &plan.weights_path)?;
        self.inner.update(|s| {
            *s = RobotState::disconnected();
            s.status = BridgeStatus::Connecting;
            s.ports = Some(PortsView {
                kobuki: plan.ports.kobuki.clone(),
                ranges: plan.ports.ranges.clone(),
                depth: plan.ports.depth.clone(),
            });
        });
        self.inner.set_status(BridgeStatus::Connecting, None);
        let body = open_body(&plan.ports).map_err(|e| {
            let status = if e.timed_out {
                StatusCode::GATEWAY_TIMEOUT
            } else {
                StatusCode::BAD_REQUEST
            };
            ApiError {
                status,
                error: format!("cannot connect: {}", e.message),
                field: Some(e.link.to_string()),
            }
        })?;
        let options = RobotRunOptions {
            learn: plan.learn,
            epsilon: plan.epsilon,
            ..RobotRunOptions::default()
        };
        let job = start_job(&self.inner.data_dir, &policy, body, &options).map_err(|e| match e
            .field
        {
            "data" => ApiError::internal(format!("a run on the robot: {e}")),
            field => ApiError::bad_field(field, e.message),
        })?;
        let run = job
            .dir()
            .path()
            .file_name()
            .map(|n| n.to_string_lossy().into_owned());
        let control = ControlLoop::new(job, BatteryPolicy::default());
        let stop = control.stop_handle();
        let interrupt = Arc::new(AtomicBool::new(false));
        let (switches, switch_rx) = mpsc::channel();
        if self.inner.shutting_down.load(Ordering::SeqCst) {
            // The server began to shut down while the ports opened: no driving now.
            return Err(ApiError::shutting_down());
        }
        self.inner.update(|s| {
            s.connected = true;
            s.status = BridgeStatus::Driving;
            s.step = control.job().steps();
            s.weights = Some(plan.weights.clone());
            s.learning = plan.learn;
            s.run = run.clone();
        });
        let thread = {
            let (inner, interrupt) = (self.inner.clone(), interrupt.clone());
            std::thread::Builder::new()
                .name("robot".into())
                .spawn(move || drive(inner, control, interrupt, switch_rx))
                .map_err(|e| ApiError::internal(format!("no thread for the robot: {e}")))?
        };
        tracing::info!(
            "robot connected on {} and {}, driven by {}",
            plan.ports.kobuki,
            plan.ports.ranges,
            plan.weights
        );
        self.inner.set_status(BridgeStatus::Driving, None);
        Ok(Connection {
            stop,
            interrupt,
            switches,
            thread: Some(thread),
            algorithm: policy.header.algorithm,
            stack_frames: policy.stack_frames(),
        })
    }

    /// Lets other weights drive (blocking until the loop took them, between two steps).
    pub fn switch_policy(&self, weights: &str, path: &Path) -> Result<RobotState, ApiError> {
        let policy = load_policy("weights", path)?;
        let switches = {
            let slot = self.slot();
            let Slot::Connected(connection) = &*slot else {
                return Err(ApiError::conflict("no robot is connected"));
            };
            if connection.thread.as_ref().is_none_or(|t| t.is_finished()) {
                return Err(ApiError::conflict(
                    "the robot's loop has ended; connect again",
                ));
            }
            if (policy.header.algorithm, policy.stack_frames())
                != (connection.algorithm, connection.stack_frames)
            {
                return Err(ApiError::bad_field(
                    "weights",
                    format!(
                        "{weights} is {:?} with n = {}, but the robot runs {:?} with n = {}; connect again to change either",
                        policy.header.algorithm,
                        policy.stack_frames(),
                        connection.algorithm,
                        connection.stack_frames
                    ),
                ));
            }
            connection.switches.clone()
        };
        let (reply, answer) = mpsc::sync_channel(1);
        switches
            .send(Switch {
                policy,
                weights: weights.to_string(),
                reply,
            })
            .map_err(|_| ApiError::conflict("the robot's loop has ended; connect again"))?;
        match answer.recv_timeout(SWITCH_TIMEOUT) {
            Ok(Ok(())) => Ok(self.state()),
            Ok(Err(e)) => Err(ApiError::bad_field("weights", e)),
            Err(mpsc::RecvTimeoutError::Timeout) => Err(ApiError::with_status(
                StatusCode::GATEWAY_TIMEOUT,
                "the robot's loop did not take the weights in time",
            )),
            Err(mpsc::RecvTimeoutError::Disconnected) => Err(ApiError::conflict(
                "the robot's loop ended before taking the weights",
            )),
        }
    }

    /// Speed 0 at once, then the loop saves its checkpoint and lets go of the ports (blocking
    /// until it has). 409 when no robot is connected.
    pub fn stop(&self) -> Result<RobotState, ApiError> {
        let connection = {
            let mut slot = self.slot();
            match std::mem::replace(&mut *slot, Slot::Idle) {
                Slot::Connected(connection) => connection,
                other => {
                    *slot = other;
                    return Err(ApiError::conflict("no robot is connected"));
                }
            }
        };
        Self::end(connection);
        Ok(self.state())
    }

    fn end(mut connection: Connection) {
        // The stop fails the loop's current step, which the loop reads as an interruption;
        // the flag ends it between steps.
        connection.interrupt.store(true, Ordering::SeqCst);
        connection.stop.stop();
        if let Some(thread) = connection.thread.take() {
            let _ = thread.join();
        }
    }

    /// The server is shutting down: speed 0 at once, and no new connection.
    pub fn begin_shutdown(&self) {
        let slot = self.slot();
        self.inner.shutting_down.store(true, Ordering::SeqCst);
        if let Slot::Connected(connection) = &*slot {
            connection.interrupt.store(true, Ordering::SeqCst);
            connection.stop.stop();
        }
    }

    /// Waits for the loop to save and let go of the ports (after [`Self::begin_shutdown`]). A
    /// connect still opening its ports is waited for too (at most [`JOIN_CONNECTING`]); it sees
    /// the shutdown and lets go of the robot itself.
    pub fn join(&self) {
        let deadline = std::time::Instant::now() + JOIN_CONNECTING;
        loop {
            let mut slot = self.slot();
            match &*slot {
                Slot::Connecting if std::time::Instant::now() < deadline => {
                    drop(slot);
                    std::thread::sleep(Duration::from_millis(20));
                }
                Slot::Connected(_) => {
                    let Slot::Connected(connection) = std::mem::replace(&mut *slot, Slot::Idle)
                    else {
                        unreachable!("matched just above")
                    };
                    drop(slot);
                    Self::end(connection);
                    return;
                }
                _ => return,
            }
        }
    }
}

impl Inner {
    fn update(&self, change: impl FnOnce(&mut RobotState)) {
        change(
            &mut self
                .state
                .write()
                .unwrap_or_else(std::sync::PoisonError::into_inner),
        );
    }

    fn publish_state(&self) {
        let state = self
            .state
            .read()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone();
        let _ = self.events.send(RobotEvent::State(Box::new(state)));
    }

    fn set_status(&self, status: BridgeStatus, error: Option<String>) {
        let step = {
            let mut state = self
                .state
                .write()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            state.status = status;
            state.error = error.clone();
            state.step
        };
        let _ = self.events.send(RobotEvent::Status {
            status,
            step,
            error,
        });
        self.publish_state();
    }
}
