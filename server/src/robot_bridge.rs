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

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, RwLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use axum::http::StatusCode;
use mdrl_learn::{Algorithm, Job, Policy, StepReport, cpu_device};
use mdrl_robot::control::{
    ControlLoop, RobotPorts, RobotRunOptions, Supervisor, open_body, start_job,
};
use mdrl_robot::{BatteryPolicy, KobukiBody, StopHandle};
use serde::Serialize;
use tokio::sync::broadcast;

use crate::error::ApiError;
use crate::run_status::RunStatus;
use crate::runner::Runner;

/// State events are spaced at least this much (the loop steps at 5 Hz; a pause polls the
/// battery at 5 Hz too).
pub const STATE_INTERVAL: Duration = Duration::from_millis(100);

/// Events a slow follower may fall behind by before it is told it lagged.
const EVENT_BUFFER: usize = 64;

/// How long a policy switch waits for the loop to take it (a learning step can be slow).
const SWITCH_TIMEOUT: Duration = Duration::from_secs(20);

/// Where the robot stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BridgeStatus {
    /// No robot (yet).
    Disconnected,
    /// Opening the ports and waiting for both boards.
    Connecting,
    /// The policy drives it.
    Driving,
    /// Stopped for a charge (battery low); resumes by itself.
    Paused,
    /// Stopped on request or at shutdown; the ports are let go.
    Stopped,
    /// A link or the loop failed; the ports are let go.
    Failed,
}

/// A pose in the odometry frame (where the robot started).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseView {
    /// Metres forward of the start.
    pub x: f32,
    /// Metres left of the start.
    pub y: f32,
    /// Radians counter-clockwise from the start heading.
    pub yaw: f32,
}

/// The three bumpers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct BumpersView {
    /// Left bumper pressed.
    pub left: bool,
    /// Centre bumper pressed.
    pub centre: bool,
    /// Right bumper pressed.
    pub right: bool,
}

/// The links the robot was connected through.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PortsView {
    /// The Kobuki's serial port.
    pub kobuki: String,
    /// The IR Arduino's serial port.
    pub ranges: String,
    /// The depth source.
    pub depth: String,
}

/// What `GET /api/robot` answers and `state` events carry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotState {
    /// Whether a control loop holds the ports now.
    pub connected: bool,
    /// Where it stands.
    pub status: BridgeStatus,
    /// The run's step count.
    pub step: u64,
    /// The odometry pose.
    pub pose: Option<PoseView>,
    /// Filtered IR ranges `[left, centre, right]`, metres.
    pub ranges: Option<[f32; 3]>,
    /// The bumpers.
    pub bumpers: Option<BumpersView>,
    /// Battery voltage.
    pub battery_v: Option<f32>,
    /// `charged`, `charging` or `discharging`.
    pub charger: Option<&'static str>,
    /// The BaseControl on the wire now: speed, mm/s.
    pub speed_mm_s: i16,
    /// The BaseControl on the wire now: radius, mm (0 straight, 1 on the spot).
    pub radius_mm: i16,
    /// Whether the last step collided.
    pub collided: bool,
    /// Collisions so far in this connection.
    pub collisions: u64,
    /// Hazard stops so far (bumper, cliff, wheel drop).
    pub hazard_stops: u64,
    /// The weights driving it (a run id or a shipped model's name).
    pub weights: Option<String>,
    /// Whether it keeps learning on board.
    pub learning: bool,
    /// The run on the robot, a directory of `DATA/robot/`.
    pub run: Option<String>,
    /// Its links.
    pub ports: Option<PortsView>,
    /// Why it failed or would not connect.
    pub error: Option<String>,
}

impl RobotState {
    fn disconnected() -> Self {
        Self {
            connected: false,
            status: BridgeStatus::Disconnected,
            step: 0,
            pose: None,
            ranges: None,
            bumpers: None,
            battery_v: None,
            charger: None,
            speed_mm_s: 0,
            radius_mm: 0,
            collided: false,
            collisions: 0,
            hazard_stops: 0,
            weights: None,
            learning: false,
            run: None,
            ports: None,
            error: None,
        }
    }
}

/// One event of `GET /api/robot/events`.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotEvent {
    /// SSE `state`: the whole state, at a bounded rate.
    State(Box<RobotState>),
    /// SSE `status`: where the robot stands changed.
    Status {
        /// The new status.
        status: BridgeStatus,
        /// The step then.
        step: u64,
        /// Why, for a failure.
        error: Option<String>,
    },
    /// SSE `policy`: other weights drive it from this step on.
    Policy {
        /// The weights' name.
        weights: String,
        /// The step.
        step: u64,
    },
}

impl RobotEvent {
    /// The SSE event name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::State(_) => "state",
            Self::Status { .. } => "status",
            Self::Policy { .. } => "policy",
        }
    }

    /// The SSE data: one JSON object.
    pub fn data(&self) -> String {
        match self {
            Self::State(state) => serde_json::to_string(state).expect("state serialises"),
            Self::Status {
                status,
                step,
                error,
            } => crate::events::status_data(status, *step, error.as_deref()),
            Self::Policy { weights, step } => {
                serde_json::json!({ "weights": weights, "step": step }).to_string()
            }
        }
    }
}

/// A connect request, checked: the links, the weights file and how to learn.
#[derive(Debug, Clone)]
pub struct ConnectPlan {
    /// The three links.
    pub ports: RobotPorts,
    /// The weights' name (a run id or a shipped model).
    pub weights: String,
    /// The weights file.
    pub weights_path: PathBuf,
    /// Keep learning on board.
    pub learn: bool,
    /// Exploration (ε or σ); `None` for the default.
    pub epsilon: Option<f32>,
}

/// Finds the weights called `name`: a finished run's `weights.mdrl` first, else a shipped
/// model `MODELS/{name}.mdrl`. `name` must already be checked with [`crate::names::checked`].
pub fn resolve_weights(
    runner: &Runner,
    models_dir: &Path,
    field: &str,
    name: &str,
) -> Result<PathBuf, ApiError> {
    if let Ok(run) = runner.get(name) {
        if run.status != RunStatus::Finished {
            return Err(ApiError::bad_field(
                field,
                format!(
                    "run {name} is {}; only a finished run's weights drive the robot",
                    run.status.as_str()
                ),
            ));
        }
        let path = runner.store().weights(name);
        if path.is_file() {
            return Ok(path);
        }
        return Err(ApiError::bad_field(
            field,
            format!("run {name} has no weights"),
        ));
    }
    let path = models_dir.join(format!("{name}.mdrl"));
    if path.is_file() {
        return Ok(path);
    }
    Err(ApiError::not_found(
        field,
        format!("no finished run and no shipped model named \"{name}\" (see GET /api/models)"),
    ))
}

/// Reads weights for the robot.
fn load_policy(field: &str, path: &Path) -> Result<Policy, ApiError> {
    let bytes = std::fs::read(path)
        .map_err(|e| ApiError::internal(format!("reading {}: {e}", path.display())))?;
    Policy::from_bytes(&bytes, &cpu_device())
        .map_err(|e| ApiError::bad_field(field, format!("not usable weights: {e}")))
}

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

/// The server's view of the loop.
struct Bridge<'a> {
    inner: &'a Inner,
    interrupt: &'a AtomicBool,
    switches: mpsc::Receiver<Switch>,
    last_sent: Option<Instant>,
}

impl Bridge<'_> {
    fn observe(&mut self, job: &Job<KobukiBody>, report: Option<&StepReport>) {
        let body = job.trainer().body();
        let status = body.status();
        let (_, collisions) = body.counts();
        self.inner.update(|s| {
            s.step = job.steps();
            s.pose = Some(PoseView {
                x: status.pose.x,
                y: status.pose.y,
                yaw: status.pose.yaw,
            });
            s.ranges = status.ranges;
            if let Some(core) = status.core {
                s.bumpers = Some(BumpersView {
                    left: core.bumper_left(),
                    centre: core.bumper_centre(),
                    right: core.bumper_right(),
                });
                s.battery_v = Some(core.battery_volts());
                s.charger = Some(if core.charger.is_charged() {
                    "charged"
                } else if core.charger.is_charging() {
                    "charging"
                } else {
                    "discharging"
                });
            }
            s.speed_mm_s = status.sending.speed_mm_s;
            s.radius_mm = status.sending.radius_mm;
            s.hazard_stops = status.hazard_stops;
            s.collisions = collisions;
            if let Some(report) = report {
                s.collided = report.collided;
            }
        });
        if self
            .last_sent
            .is_none_or(|t| t.elapsed() >= self.inner.state_interval)
        {
            self.last_sent = Some(Instant::now());
            self.inner.publish_state();
        }
    }
}

impl Supervisor for Bridge<'_> {
    fn interrupted(&self) -> bool {
        self.interrupt.load(Ordering::SeqCst)
    }

    fn between_steps(&mut self, job: &mut Job<KobukiBody>) {
        while let Ok(switch) = self.switches.try_recv() {
            let loaded = job
                .trainer_mut()
                .agent_mut()
                .load_policy(&switch.policy)
                .map_err(|e| e.to_string());
            if loaded.is_ok() {
                let step = job.steps();
                self.inner
                    .update(|s| s.weights = Some(switch.weights.clone()));
                tracing::info!("robot: {} drives from step {step}", switch.weights);
                let _ = self.inner.events.send(RobotEvent::Policy {
                    weights: switch.weights.clone(),
                    step,
                });
            }
            let _ = switch.reply.send(loaded);
        }
    }

    fn stepped(&mut self, job: &Job<KobukiBody>, report: &StepReport) {
        self.observe(job, Some(report));
    }

    fn paused(&mut self, job: &Job<KobukiBody>, volts: f32) {
        tracing::info!("robot: battery low ({volts} V), paused for a charge");
        self.observe(job, None);
        self.inner.set_status(BridgeStatus::Paused, None);
    }

    fn waiting(&mut self, job: &Job<KobukiBody>) {
        self.observe(job, None);
    }

    fn resumed(&mut self, job: &Job<KobukiBody>, volts: f32, _charged: bool) {
        tracing::info!("robot: charged ({volts} V), driving on");
        self.observe(job, None);
        self.inner.set_status(BridgeStatus::Driving, None);
    }
}

/// The robot thread: drive until stopped or failed, then speed 0, checkpoint, let go.
fn drive(
    inner: Arc<Inner>,
    mut control: ControlLoop,
    interrupt: Arc<AtomicBool>,
    switches: mpsc::Receiver<Switch>,
) {
    let mut bridge = Bridge {
        inner: &inner,
        interrupt: &interrupt,
        switches,
        last_sent: None,
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        control.run(None, &mut bridge)
    }));
    drop(bridge);
    let finished = control.finish();
    let (status, error) = match outcome {
        Ok(Ok(_)) => (BridgeStatus::Stopped, None),
        Ok(Err(e)) => (BridgeStatus::Failed, Some(e)),
        Err(_) => (
            BridgeStatus::Failed,
            Some("the robot's control loop panicked".to_string()),
        ),
    };
    if let Err(e) = &finished.saved {
        tracing::error!("robot: saving the run's checkpoint: {e}");
    }
    match &error {
        Some(e) => tracing::error!("robot: stopped at step {}: {e}", finished.step),
        None => tracing::info!("robot: stopped at step {}", finished.step),
    }
    inner.update(|s| {
        s.connected = false;
        s.step = finished.step;
        s.speed_mm_s = 0;
        s.radius_mm = 0;
    });
    inner.set_status(status, error);
}
