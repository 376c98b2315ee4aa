//! [`KobukiBody`]: the real robot behind the same [`Body`] seam as the simulator (SPEC section
//! 10), so the paper's loop runs on it unchanged (section 4.3).
//!
//! The learning loop decides at 5 Hz and may spend most of a period learning, but the base
//! reports every 20 ms and must be told to stop the moment a bumper fires. So each serial link
//! has a thread that owns it: the Kobuki thread reads feedback into a [`KobukiHost`], stops the
//! motors on the frame where a hazard appears, and re-sends the command in force every tick
//! through the watchdog (a policy that falls silent for 0.6 s gets speed 0); the IR thread
//! feeds an [`IrHost`]. [`Body::drive`] only hands the thread a command and waits out the
//! control period; [`Body::sense`] reads the latest ranges and one depth frame. Fusion is the
//! trainer's business, as in simulation.
//!
//! Hazards (bumper, cliff, wheel drop) stop the forward motion at once and count as a collision
//! of the period they happen in. While a bumper or cliff stays pressed, a command that drives
//! forward keeps only its turn, in place ([`Twist::turn_in_place`]): turning away is how the
//! robot gets free, and a blocked move in the simulator does the same. A dropped wheel stops
//! all motion until it is back on the floor.
//!
//! Speed 0 is the last thing written before a link is let go: when the body is dropped (also
//! while unwinding from a panic), when [`StopHandle::stop`] is called (Ctrl-C, SIGTERM), and
//! when a link fails.

use std::io::{self, Read, Write};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, mpsc};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use mdrl_core::{
    Body, BodyError, BodyErrorKind, BodyPart, DriveOutcome, FRAME_LEN, Pose, RawSensors, Twist,
};

use crate::depth_source::DepthSource;
use crate::ir::host::IrHost;
use crate::ir::protocol::IrStats;
use crate::kobuki::command::{BaseControl, BaseLimits, Command};
use crate::kobuki::feedback::CoreSensors;
use crate::kobuki::frame::ParserStats;
use crate::kobuki::host::KobukiHost;
use crate::kobuki::watchdog::CommandWatchdog;
use crate::serial::{Link, is_quiet};

/// Timing and limits of a [`KobukiBody`].
#[derive(Debug, Clone, PartialEq)]
pub struct KobukiBodyConfig {
    /// One decision's period (0.2 s, SPEC section 1).
    pub control_period: Duration,
    /// How often the command in force is re-sent (20 ms: the base's own feedback rate).
    pub tick: Duration,
    /// A command older than this is replaced by stop (0.6 s, KOBUKI.md).
    pub watchdog: Duration,
    /// Longest silence of either board before sensing fails with a timeout (1 s).
    pub link_timeout: Duration,
    /// What an IR reading farther than the sensor's useful range reports, metres (the range
    /// sensors' maximum, 2.0 m, as the simulator reports nothing in front).
    pub ir_too_far_m: f32,
    /// The base's speed limits.
    pub limits: BaseLimits,
}

impl Default for KobukiBodyConfig {
    fn default() -> Self {
        Self {
            control_period: Duration::from_millis(200),
            tick: Duration::from_millis(20),
            watchdog: crate::kobuki::watchdog::COMMAND_TIMEOUT,
            link_timeout: Duration::from_secs(1),
            ir_too_far_m: mdrl_core::RangeSensorConfig::default().max_range_m,
            limits: BaseLimits::default(),
        }
    }
}

/// What the robot's links report now, for logs, the battery policy and a status display.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotStatus {
    /// The latest core sensors (battery, charger, bumpers...), once any arrived.
    pub core: Option<CoreSensors>,
    /// The odometry pose.
    pub pose: Pose,
    /// The latest filtered ranges `[left, centre, right]` in metres, once a line arrived.
    pub ranges: Option<[f32; 3]>,
    /// The BaseControl being sent now.
    pub sending: BaseControl,
    /// Counts of the Kobuki frame parser.
    pub kobuki: ParserStats,
    /// Counts of the IR line parser.
    pub ir: IrStats,
    /// Hazard stops so far (motors stopped on a bumper, cliff or wheel drop).
    pub hazard_stops: u64,
    /// Time since the policy's last command (`None` before the first).
    pub since_command: Option<Duration>,
    /// Why a link failed, if one did.
    pub failure: Option<String>,
}

/// Stops the motors from anywhere (a signal handler): from the next tick on, the Kobuki
/// thread sends speed 0 whatever the policy says, and driving fails with
/// [`BodyErrorKind::Halted`].
#[derive(Clone)]
pub struct StopHandle(Arc<Shared>);

impl StopHandle {
    /// Stops the robot for good.
    pub fn stop(&self) {
        let mut state = self.0.lock();
        state.halted = true;
        state.urgent = true;
        drop(state);
        self.0.changed.notify_all();
    }

    /// Whether [`Self::stop`] was called (or the body was dropped): a step that fails after it
    /// failed because of it.
    pub fn is_stopped(&self) -> bool {
        self.0.lock().halted
    }
}

struct Shared {
    state: Mutex<State>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

struct State {
    start: Instant,
    host: KobukiHost,
    ir: IrHost,
    /// A hazard was seen since the last drive took the latch.
    hazard_latch: bool,
    /// The hazards of the last feedback read: bumper, cliff, wheel drop.
    hazards: [bool; 3],
    hazard_stops: u64,
    /// Send the command now rather than at the next tick.
    urgent: bool,
    halted: bool,
    shutdown: bool,
    pending: Vec<Command>,
    last_command_at: Option<Duration>,
    failure: Option<String>,
    /// The first bytes each port sent, up to [`SAMPLE_BYTES`]: what tells swapped ports apart
    /// from silent or broken ones when a board never reports.
    kobuki_sample: Vec<u8>,
    ir_sample: Vec<u8>,
}

/// How many of each port's first bytes are kept to recognise a board on the other's port: a
/// few IR lines (about 30 bytes each) or Kobuki frames (about 80).
const SAMPLE_BYTES: usize = 512;

/// Adds `bytes` to `sample` up to [`SAMPLE_BYTES`].
fn keep_sample(sample: &mut Vec<u8>, bytes: &[u8]) {
    let room = SAMPLE_BYTES.saturating_sub(sample.len());
    sample.extend_from_slice(&bytes[..room.min(bytes.len())]);
}

/// Whether `bytes` hold at least one valid line of the Arduino's IR protocol.
fn holds_ir_lines(bytes: &[u8]) -> bool {
    crate::ir::protocol::IrLineParser::new()
        .feed(bytes)
        .any(|reading| reading.is_ok())
}

/// Whether `bytes` hold at least one valid Kobuki frame.
fn holds_kobuki_frames(bytes: &[u8]) -> bool {
    crate::kobuki::frame::FrameParser::new()
        .feed(bytes)
        .any(|frame| frame.is_ok())
}

/// What to add to a "no report" error when the boards' ports look swapped, from what each sent.
fn swapped_ports_hint(state: &State, kobuki_missing: bool, ir_missing: bool) -> Option<String> {
    let kobuki_has_ir = kobuki_missing && holds_ir_lines(&state.kobuki_sample);
    let ir_has_kobuki = ir_missing && holds_kobuki_frames(&state.ir_sample);
    match (kobuki_has_ir, ir_has_kobuki) {
        (false, false) => None,
        (true, true) => Some(
            "the --kobuki port sends the IR board's lines and the --ranges port sends Kobuki \
             frames: the two ports are swapped"
                .into(),
        ),
        (true, false) => Some(
            "the --kobuki port sends lines like the IR board's: is it the Arduino's port \
             (are --kobuki and --ranges swapped)?"
                .into(),
        ),
        (false, true) => Some(
            "the --ranges port sends Kobuki feedback frames: is it the base's port (are \
             --kobuki and --ranges swapped)?"
                .into(),
        ),
    }
}

impl State {
    fn now(&self) -> Duration {
        self.start.elapsed()
    }

    fn fail(&mut self, what: String) {
        self.failure.get_or_insert(what);
    }
}

/// The real Kobuki with its IR sensors and depth camera.
pub struct KobukiBody {
    shared: Arc<Shared>,
    depth: Box<dyn DepthSource + Send>,
    config: KobukiBodyConfig,
    kobuki_thread: Option<JoinHandle<()>>,
    /// Disconnects when the IR thread has let go of its port: a body dropped waits on it (at
    /// most [`IR_RELEASE_WAIT`]), so that a stop followed by a connect finds the port free.
    ir_released: mpsc::Receiver<()>,
    period_end: Option<Instant>,
    steps: u64,
    collisions: u64,
}

impl KobukiBody {
    /// Starts the two link threads. `kobuki` and `ir` should time out on reads (see
    /// [`Link`]); `depth` is read on the caller's thread at each [`Body::sense`].
    pub fn new(
        kobuki: Box<dyn Link>,
        ir: Box<dyn Read + Send>,
        depth: Box<dyn DepthSource + Send>,
        config: KobukiBodyConfig,
    ) -> Self {
        let watchdog = CommandWatchdog::new(config.watchdog);
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                start: Instant::now(),
                host: KobukiHost::with(Pose::default(), watchdog, config.limits),
                ir: IrHost::default(),
                hazard_latch: false,
                hazards: [false; 3],
                hazard_stops: 0,
                urgent: false,
                halted: false,
                shutdown: false,
                pending: Vec::new(),
                last_command_at: None,
                failure: None,
                kobuki_sample: Vec::new(),
                ir_sample: Vec::new(),
            }),
            changed: Condvar::new(),
        });
        let kobuki_thread = {
            let shared = shared.clone();
            let tick = config.tick;
            thread::Builder::new()
                .name("kobuki-link".into())
                .spawn(move || kobuki_loop(kobuki, &shared, tick))
                .expect("a thread starts")
        };
        let (ir_thread_alive, ir_released) = mpsc::channel::<()>();
        {
            let shared = shared.clone();
            // The IR link is only read; its thread is not joined, so a reader without a
            // timeout cannot hold up shutting down. Its port is dropped when `ir_loop` returns,
            // and the sender after it.
            thread::Builder::new()
                .name("ir-link".into())
                .spawn(move || {
                    ir_loop(ir, &shared);
                    drop(ir_thread_alive);
                })
                .expect("a thread starts");
        }
        Self {
            shared,
            depth,
            config,
            kobuki_thread: Some(kobuki_thread),
            ir_released,
            period_end: None,
            steps: 0,
            collisions: 0,
        }
    }

    /// A handle that stops the motors from another thread.
    pub fn stop_handle(&self) -> StopHandle {
        StopHandle(self.shared.clone())
    }

    /// Waits until both boards have reported, or `timeout` passes.
    pub fn wait_ready(&self, timeout: Duration) -> Result<(), BodyError> {
        let state = self.wait(timeout, |s| {
            s.host.core().is_some() && s.ir.ranges().is_some()
        });
        if let Some(failure) = &state.failure {
            return Err(BodyError::new(BodyErrorKind::Io, failure.clone()));
        }
        match (state.host.core().is_some(), state.ir.ranges().is_some()) {
            (true, true) => Ok(()),
            (kobuki, ir) => Err(BodyError::new(
                BodyErrorKind::Timeout,
                format!(
                    "no {} within {timeout:?}{}",
                    match (kobuki, ir) {
                        (false, false) => "feedback from the Kobuki and no IR line",
                        (false, true) => "feedback from the Kobuki",
                        _ => "IR line from the Arduino",
                    },
                    swapped_ports_hint(&state, !kobuki, !ir)
                        .map_or_else(String::new, |hint| format!("; {hint}"))
                ),
            )
            .from_part(if kobuki {
                BodyPart::Ranges
            } else {
                BodyPart::Base
            })),
        }
    }

    /// Stops the motors now (the policy's next command moves them again).
    pub fn stop_now(&self) {
        let mut state = self.shared.lock();
        let now = state.now();
        state.host.set_command(now, Twist::STOP);
        state.urgent = true;
    }

    /// Sends `command` (a sound, say) with the next tick's frame.
    pub fn send(&self, command: Command) {
        let mut state = self.shared.lock();
        state.pending.push(command);
        state.urgent = true;
    }

    /// What the links report now.
    pub fn status(&self) -> RobotStatus {
        let state = self.shared.lock();
        let now = state.now();
        RobotStatus {
            core: state.host.core().copied(),
            pose: state.host.pose(),
            ranges: state.ir.ranges().map(|r| self.metres(r)),
            sending: if state.halted {
                BaseControl::STOP
            } else {
                state.host.base_control(now)
            },
            kobuki: state.host.parser_stats(),
            ir: state.ir.stats(),
            hazard_stops: state.hazard_stops,
            since_command: state.last_command_at.map(|at| now.saturating_sub(at)),
            failure: state.failure.clone(),
        }
    }

    /// Control periods driven and how many of them collided.
    pub fn counts(&self) -> (u64, u64) {
        (self.steps, self.collisions)
    }

    fn metres(&self, ranges: [crate::ir::sharp::IrRange; 3]) -> [f32; 3] {
        ranges.map(|r| r.metres_or(0.0, self.config.ir_too_far_m))
    }

    /// Waits on the link threads until `done` holds, a link fails or `timeout` passes.
    fn wait(&self, timeout: Duration, done: impl Fn(&State) -> bool) -> MutexGuard<'_, State> {
        let state = self.shared.lock();
        self.shared
            .changed
            .wait_timeout_while(state, timeout, |s| !done(s) && s.failure.is_none())
            .unwrap_or_else(|e| e.into_inner())
            .0
    }

    fn check(state: &State) -> Result<(), BodyError> {
        if let Some(failure) = &state.failure {
            return Err(BodyError::new(BodyErrorKind::Io, failure.clone()));
        }
        if state.halted {
            return Err(BodyError::new(
                BodyErrorKind::Halted,
                "the robot was stopped",
            ));
        }
        Ok(())
    }
}

impl Body for KobukiBody {
    fn sense(&mut self) -> Result<RawSensors, BodyError> {
        let timeout = self.config.link_timeout;
        let (pose, ranges, bumpers) = {
            let state = self.wait(timeout, |s| {
                s.host.core().is_some() && s.ir.ranges().is_some()
            });
            Self::check(&state)?;
            let now = state.now();
            let stale = |age: Option<Duration>| age.is_none_or(|a| a > timeout);
            if stale(state.host.feedback_age(now)) {
                return Err(BodyError::new(
                    BodyErrorKind::Timeout,
                    format!("no feedback from the Kobuki for over {timeout:?}"),
                )
                .from_part(BodyPart::Base));
            }
            if stale(state.ir.age(now)) {
                return Err(BodyError::new(
                    BodyErrorKind::Timeout,
                    format!("no IR line from the Arduino for over {timeout:?}"),
                )
                .from_part(BodyPart::Ranges));
            }
            let ranges = state.ir.ranges().expect("waited for a line");
            let core = state.host.core().expect("waited for feedback");
            let bumpers = [
                core.bumper_left(),
                core.bumper_centre(),
                core.bumper_right(),
            ];
            (state.host.pose(), self.metres(ranges), bumpers)
        };
        self.depth.observe_pose(pose);
        let depth = self.depth.next_frame().map_err(|e| {
            let kind = match &e {
                crate::DepthError::Io(io) if io.kind() == io::ErrorKind::TimedOut => {
                    BodyErrorKind::Timeout
                }
                crate::DepthError::Io(_) | crate::DepthError::EndOfStream => BodyErrorKind::Io,
                _ => BodyErrorKind::Protocol,
            };
            BodyError::new(kind, e.to_string()).from_part(BodyPart::Depth)
        })?;
        if depth.len() != FRAME_LEN {
            return Err(BodyError::new(
                BodyErrorKind::Protocol,
                format!("a depth frame of {} values, not {FRAME_LEN}", depth.len()),
            )
            .from_part(BodyPart::Depth));
        }
        Ok(RawSensors {
            depth,
            ranges,
            bumpers,
        })
    }

    fn drive(&mut self, twist: Twist) -> Result<DriveOutcome, BodyError> {
        let period = self.config.control_period;
        let started = Instant::now();
        {
            let mut state = self.shared.lock();
            Self::check(&state)?;
            let now = state.now();
            let [bumper, cliff, wheel_drop] = state.hazards;
            let blocked = (bumper || cliff) && twist.linear > 0.0;
            if wheel_drop {
                state.host.set_command(now, Twist::STOP);
                state.hazard_latch = true;
            } else if blocked {
                state.host.set_command(now, twist.turn_in_place());
                state.hazard_latch = true;
            } else {
                state.host.set_command(now, twist);
            }
            state.last_command_at = Some(now);
            state.urgent = true;
        }
        self.shared.changed.notify_all();
        // Periods follow one another on a 5 Hz grid, so time spent learning between two
        // commands shortens the next period instead of slowing the loop; a loop that fell
        // far behind starts a new grid rather than sending a command for no time at all.
        let end = match self.period_end {
            Some(end) if end > started + period / 4 => end,
            _ => started + period,
        };
        let mut state = self.shared.lock();
        while state.failure.is_none() && !state.halted && Instant::now() < end {
            state = self
                .shared
                .changed
                .wait_timeout(state, end.saturating_duration_since(Instant::now()))
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        Self::check(&state)?;
        let collided = core::mem::take(&mut state.hazard_latch);
        drop(state);
        self.period_end = Some(end + period);
        self.steps += 1;
        self.collisions += u64::from(collided);
        Ok(DriveOutcome { collided })
    }

    fn pose(&self) -> Pose {
        self.shared.lock().host.pose()
    }

    fn save_state(&self) -> Vec<u8> {
        let pose = self.pose();
        let mut out = Vec::with_capacity(STATE_LEN);
        out.extend_from_slice(STATE_MAGIC);
        for v in [pose.x, pose.y, pose.yaw] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.steps.to_le_bytes());
        out.extend_from_slice(&self.collisions.to_le_bytes());
        out
    }

    fn load_state(&mut self, state: &[u8]) -> Result<(), BodyError> {
        if state.len() != STATE_LEN || &state[..4] != STATE_MAGIC {
            return Err(BodyError::new(
                BodyErrorKind::Protocol,
                "not a Kobuki body's state (a checkpoint of another body?)",
            ));
        }
        let f = |i: usize| f32::from_le_bytes(state[4 + 4 * i..8 + 4 * i].try_into().unwrap());
        let u = |at: usize| u64::from_le_bytes(state[at..at + 8].try_into().unwrap());
        self.shared
            .lock()
            .host
            .reset_pose(Pose::new(f(0), f(1), f(2)));
        self.steps = u(16);
        self.collisions = u(24);
        Ok(())
    }
}

/// A body's checkpoint state: magic, pose (x, y, yaw as f32), steps and collisions (u64), all
/// little-endian. The odometry pose continues from it, so the logged path of a resumed run
/// joins up.
const STATE_MAGIC: &[u8; 4] = b"KBS1";
const STATE_LEN: usize = 4 + 12 + 16;

impl Drop for KobukiBody {
    fn drop(&mut self) {
        {
            let mut state = self.shared.lock();
            state.halted = true;
            state.shutdown = true;
        }
        self.shared.changed.notify_all();
        if let Some(thread) = self.kobuki_thread.take() {
            let _ = thread.join();
        }
        // The IR thread sees the shutdown at its next read, within the port's read timeout
        // (10 ms) on a machine that schedules it; a busy one may take longer, and a connect
        // right after a stop would find the port still held (serialport opens it exclusively).
        let _ = self.ir_released.recv_timeout(IR_RELEASE_WAIT);
    }
}

/// The longest a dropped body waits for the IR thread to let go of its port: a reader without
/// a timeout must not hold up a stop for ever.
const IR_RELEASE_WAIT: Duration = Duration::from_secs(2);

/// Owns the link so that whatever ends the thread, a return, a failure or a panic, the last
/// bytes written are a stop.
struct StopOnDrop(Box<dyn Link>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        let _ = self
            .0
            .write_all(&Command::BaseControl(BaseControl::STOP).frame());
        let _ = self.0.flush();
    }
}

fn kobuki_loop(link: Box<dyn Link>, shared: &Shared, tick: Duration) {
    let mut link = StopOnDrop(link);
    let mut buf = [0u8; 512];
    // Sends keep to a grid of deadlines one tick apart, not to "a tick since the last send":
    // the check runs only when a read returns (feedback every 20 ms, or the port's read
    // timeout), so measuring from the last send lands each check just short and the send waits
    // for the next read (39 Hz, not 50). A deadline missed by a read's wait is made up at the
    // next one; one missed by more than a tick starts the grid again.
    let mut next_send = Instant::now();
    loop {
        let read = link.0.read(&mut buf);
        let mut state = shared.lock();
        if state.shutdown {
            return;
        }
        match read {
            Ok(0) => {
                state.fail("the Kobuki's port closed".into());
                drop(state);
                shared.changed.notify_all();
                return;
            }
            Ok(n) => {
                let now = state.now();
                keep_sample(&mut state.kobuki_sample, &buf[..n]);
                state.host.receive(now, &buf[..n]);
                check_hazards(&mut state, now);
                shared.changed.notify_all();
            }
            Err(e) if is_quiet(&e) => {}
            Err(e) => {
                state.fail(format!("reading the Kobuki's port: {e}"));
                drop(state);
                shared.changed.notify_all();
                return;
            }
        }
        let due = Instant::now() >= next_send;
        if !(due || state.urgent) {
            continue;
        }
        let now = state.now();
        let drive = if state.halted || state.hazards[2] {
            BaseControl::STOP
        } else {
            state.host.base_control(now)
        };
        let mut bytes = Command::BaseControl(drive).frame();
        for command in state.pending.drain(..) {
            bytes.extend(command.frame());
        }
        state.urgent = false;
        drop(state);
        if due {
            next_send += tick;
            let sent_at = Instant::now();
            if next_send <= sent_at {
                next_send = sent_at + tick;
            }
        }
        if let Err(e) = link.0.write_all(&bytes).and_then(|()| link.0.flush()) {
            shared
                .lock()
                .fail(format!("writing the Kobuki's port: {e}"));
            shared.changed.notify_all();
            return;
        }
    }
}

/// Stops the forward motion on the frame where a hazard appears (all motion for a dropped
/// wheel); latches it as the period's collision.
fn check_hazards(state: &mut State, now: Duration) {
    let pressed_since_last = state.host.take_bumped();
    let Some(core) = state.host.core().copied() else {
        return;
    };
    let now_hazards = [core.any_bumper(), core.cliffs.any(), core.wheel_drops.any()];
    // A press and release between two reads still counts: the host latched it.
    let bumper_event = pressed_since_last && !state.hazards[0];
    let rising = bumper_event
        || (now_hazards[1] && !state.hazards[1])
        || (now_hazards[2] && !state.hazards[2]);
    if rising {
        if now_hazards[2] {
            state.host.set_command(now, Twist::STOP);
        } else {
            state.host.block_forward();
        }
        state.urgent = true;
        state.hazard_latch = true;
        state.hazard_stops += 1;
    }
    if now_hazards[2] {
        state.hazard_latch = true;
    }
    state.hazards = now_hazards;
}

fn ir_loop(mut link: Box<dyn Read + Send>, shared: &Shared) {
    let mut buf = [0u8; 256];
    loop {
        let read = link.read(&mut buf);
        let mut state = shared.lock();
        if state.shutdown {
            return;
        }
        match read {
            Ok(0) => {
                state.fail("the Arduino's port closed".into());
                drop(state);
                shared.changed.notify_all();
                return;
            }
            Ok(n) => {
                let now = state.now();
                keep_sample(&mut state.ir_sample, &buf[..n]);
                state.ir.receive(now, &buf[..n]);
                shared.changed.notify_all();
            }
            Err(e) if is_quiet(&e) => {}
            Err(e) => {
                state.fail(format!("reading the Arduino's port: {e}"));
                drop(state);
                shared.changed.notify_all();
                return;
            }
        }
    }
}
