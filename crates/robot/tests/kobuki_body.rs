//! `KobukiBody` against the device emulators over in-memory links, each device on its own
//! thread at the real boards' 50 Hz. Tests wait for what the device saw on its wire, with
//! generous deadlines that only fail a test.

use std::io::{self, Read, Write};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use mdrl_core::{Body, BodyErrorKind, FRAME_LEN, Twist};
use mdrl_robot::emulator::{ArduinoEmulator, KobukiEmulator, wheel_travel};
use mdrl_robot::kobuki::feedback::{Bumpers, Cliffs, WheelDrops};
use mdrl_robot::{
    BaseControl, DepthError, DepthSource, KobukiBody, KobukiBodyConfig, serial::Link,
};

/// One end of an in-memory byte link whose reads time out like a serial port's.
struct MemLink {
    rx: Receiver<Vec<u8>>,
    tx: Sender<Vec<u8>>,
    pending: Vec<u8>,
}

fn mem_pair() -> (MemLink, MemLink) {
    let (a_tx, b_rx) = channel();
    let (b_tx, a_rx) = channel();
    (
        MemLink {
            rx: a_rx,
            tx: a_tx,
            pending: Vec::new(),
        },
        MemLink {
            rx: b_rx,
            tx: b_tx,
            pending: Vec::new(),
        },
    )
}

impl Read for MemLink {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        if self.pending.is_empty() {
            match self.rx.recv_timeout(Duration::from_millis(10)) {
                Ok(bytes) => self.pending = bytes,
                Err(RecvTimeoutError::Timeout) => return Err(io::ErrorKind::TimedOut.into()),
                Err(RecvTimeoutError::Disconnected) => return Ok(0),
            }
        }
        let n = out.len().min(self.pending.len());
        out[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        Ok(n)
    }
}

impl Write for MemLink {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.tx
            .send(bytes.to_vec())
            .map_err(|_| io::Error::from(io::ErrorKind::BrokenPipe))?;
        Ok(bytes.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

struct FlatDepth;

impl DepthSource for FlatDepth {
    fn next_frame(&mut self) -> Result<Vec<f32>, DepthError> {
        Ok(vec![2.0; FRAME_LEN])
    }
}

/// What the emulated devices saw and what a test makes them do.
#[derive(Default)]
struct Wire {
    /// Every change of the BaseControl in force, with when it arrived.
    commands: Vec<(Instant, BaseControl)>,
    bumpers: u8,
    wheel_drop: bool,
    ir_silent: bool,
    stop: bool,
}

struct Rig {
    wire: Arc<Mutex<Wire>>,
    body: Option<KobukiBody>,
    device: Option<thread::JoinHandle<()>>,
}

impl Rig {
    fn new() -> Self {
        let (host_kobuki, mut dev_kobuki) = mem_pair();
        let (host_ir, mut dev_ir) = mem_pair();
        let wire = Arc::new(Mutex::new(Wire::default()));
        let device = {
            let wire = wire.clone();
            thread::spawn(move || {
                let mut base = KobukiEmulator::default();
                let mut arduino = ArduinoEmulator::default();
                let tick = Duration::from_millis(20);
                let mut buf = [0u8; 256];
                let mut next = Instant::now();
                loop {
                    let mut host_closed = false;
                    while let Ok(n) = dev_kobuki.read(&mut buf) {
                        if n == 0 {
                            host_closed = true;
                            break;
                        }
                        base.receive(&buf[..n]);
                    }
                    let mut w = wire.lock().unwrap();
                    if w.commands.last().map(|c| c.1) != Some(base.command()) {
                        w.commands.push((Instant::now(), base.command()));
                    }
                    if w.stop || host_closed {
                        return;
                    }
                    base.set_bumpers(Bumpers(w.bumpers));
                    let drops = WheelDrops(if w.wheel_drop { WheelDrops::LEFT } else { 0 });
                    base.set_hazards(drops, Cliffs(0));
                    let ir_silent = w.ir_silent;
                    drop(w);
                    base.advance(tick, wheel_travel(base.commanded_twist(), tick));
                    let _ = dev_kobuki.write_all(&base.feedback_frame());
                    if !ir_silent {
                        let _ = dev_ir.write_all(&arduino.line([0.5, 0.3, f32::INFINITY]));
                    }
                    next += tick;
                    thread::sleep(next.saturating_duration_since(Instant::now()));
                }
            })
        };
        let body = KobukiBody::new(
            Box::new(host_kobuki) as Box<dyn Link>,
            Box::new(host_ir),
            Box::new(FlatDepth),
            KobukiBodyConfig::default(),
        );
        body.wait_ready(Duration::from_secs(5))
            .expect("both boards report");
        Rig {
            wire,
            body: Some(body),
            device: Some(device),
        }
    }

    fn body(&mut self) -> &mut KobukiBody {
        self.body.as_mut().unwrap()
    }

    fn set(&self, f: impl FnOnce(&mut Wire)) {
        f(&mut self.wire.lock().unwrap_or_else(|e| e.into_inner()));
    }

    /// Waits (at most 5 s) until a command matching `want` arrived after `since`.
    fn wait_command(&self, since: Instant, want: impl Fn(BaseControl) -> bool) -> Instant {
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            {
                let w = self.wire.lock().unwrap();
                if let Some((at, _)) = w.commands.iter().find(|(at, c)| *at >= since && want(*c)) {
                    return *at;
                }
            }
            assert!(
                Instant::now() < deadline,
                "no such command on the wire: {:?}",
                self.wire.lock().unwrap().commands
            );
            thread::yield_now();
        }
    }

    fn last_command(&self) -> BaseControl {
        self.wire.lock().unwrap().commands.last().unwrap().1
    }

    /// Waits (at most 5 s) until the body has seen a hazard (a hazard stop counted).
    fn wait_hazard_stop(&mut self) {
        let deadline = Instant::now() + Duration::from_secs(5);
        while self.body().status().hazard_stops == 0 {
            assert!(
                Instant::now() < deadline,
                "the hazard never reached the body"
            );
            thread::yield_now();
        }
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        drop(self.body.take());
        self.set(|w| w.stop = true);
        if let Some(d) = self.device.take() {
            let _ = d.join();
        }
    }
}

#[test]
fn driving_moves_the_base_and_odometry_follows() {
    let mut rig = Rig::new();
    let start = rig.body().pose();
    for _ in 0..5 {
        let outcome = rig.body().drive(Twist::new(0.25, 0.0)).unwrap();
        assert!(!outcome.collided);
    }
    assert_eq!(rig.last_command().speed_mm_s, 250);
    let pose = rig.body().pose();
    // Five periods of 0.2 s at 0.25 m/s, give or take a tick of link delay.
    assert!(
        (pose.x - start.x - 0.25).abs() < 0.03,
        "odometry after 1 s forward: {pose:?}"
    );
    let sensors = rig.body().sense().unwrap();
    assert_eq!(sensors.depth.len(), FRAME_LEN);
    assert!(
        (sensors.ranges[0] - 0.5).abs() < 0.02,
        "{:?}",
        sensors.ranges
    );
    assert!(
        (sensors.ranges[1] - 0.3).abs() < 0.02,
        "{:?}",
        sensors.ranges
    );
    assert_eq!(
        sensors.ranges[2], 2.0,
        "nothing on the right reads the max range"
    );
}

#[test]
fn a_bumper_stops_the_motors_within_a_tick_and_counts_as_a_collision() {
    let mut rig = Rig::new();
    rig.body().drive(Twist::new(0.25, 0.0)).unwrap();
    rig.wait_command(Instant::now() - Duration::from_secs(1), |c| {
        c.speed_mm_s == 250
    });
    let pressed = Instant::now();
    rig.set(|w| w.bumpers = Bumpers::CENTRE);
    let stopped = rig.wait_command(pressed, |c| c == BaseControl::STOP);
    assert!(
        stopped - pressed < Duration::from_millis(200),
        "stop {:?} after the press",
        stopped - pressed
    );
    // The press fell in this period or the next: it is reported once.
    let a = rig.body().drive(Twist::new(0.25, 0.0)).unwrap().collided;
    assert!(a, "forward into a pressed bumper is refused and collides");
    assert_eq!(rig.last_command(), BaseControl::STOP);
    let turned = Instant::now();
    rig.body().drive(Twist::new(0.0, 1.0)).unwrap();
    rig.wait_command(turned, |c| c.radius_mm == 1 && c.speed_mm_s != 0);
    assert_eq!(rig.body().status().hazard_stops, 1);
}

#[test]
fn a_forward_command_against_a_pressed_bumper_keeps_only_its_turn() {
    let mut rig = Rig::new();
    rig.set(|w| w.bumpers = Bumpers::CENTRE);
    rig.wait_hazard_stop();
    let sent = Instant::now();
    let collided = rig.body().drive(Twist::new(0.1, 1.0)).unwrap().collided;
    assert!(
        collided,
        "driving forward into the pressed bumper is a collision"
    );
    // Radius 1 is the Kobuki's turn in place; the speed is the wheel speed of 1 rad/s.
    rig.wait_command(sent, |c| c.radius_mm == 1 && c.speed_mm_s > 0);
    let last = rig.last_command();
    assert!(
        last.radius_mm == 1 && last.speed_mm_s > 0,
        "the base is still turning left in place at the period's end: {last:?}"
    );
}

#[test]
fn a_silent_policy_is_stopped_by_the_watchdog() {
    let mut rig = Rig::new();
    rig.body().drive(Twist::new(0.0, 1.0)).unwrap();
    let last_command = Instant::now() - Duration::from_millis(200);
    let stopped = rig.wait_command(last_command, |c| c == BaseControl::STOP);
    let silence = stopped - last_command;
    assert!(
        silence >= Duration::from_millis(550) && silence < Duration::from_millis(900),
        "the watchdog stopped the base after {silence:?} of silence"
    );
}

#[test]
fn a_dropped_wheel_refuses_all_motion() {
    let mut rig = Rig::new();
    rig.set(|w| w.wheel_drop = true);
    let t = Instant::now();
    rig.wait_command(t - Duration::from_secs(1), |c| c == BaseControl::STOP);
    // Once the body has seen the drop, try to turn.
    rig.wait_hazard_stop();
    assert!(rig.body().drive(Twist::new(0.0, 1.0)).unwrap().collided);
    assert_eq!(rig.last_command(), BaseControl::STOP);
}

#[test]
fn dropping_the_body_leaves_speed_zero_on_the_wire() {
    let mut rig = Rig::new();
    rig.body().drive(Twist::new(0.3, 0.0)).unwrap();
    let dropped = Instant::now();
    drop(rig.body.take());
    rig.wait_command(dropped, |c| c == BaseControl::STOP);
    assert_eq!(rig.last_command(), BaseControl::STOP);
}

#[test]
fn a_stop_handle_halts_driving() {
    let mut rig = Rig::new();
    rig.body().drive(Twist::new(0.3, 0.0)).unwrap();
    let handle = rig.body().stop_handle();
    assert!(!handle.is_stopped());
    let t = Instant::now();
    handle.stop();
    assert!(handle.is_stopped());
    let stopped = rig.wait_command(t, |c| c == BaseControl::STOP);
    assert!(stopped - t < Duration::from_millis(100));
    let err = rig.body().drive(Twist::new(0.3, 0.0)).unwrap_err();
    assert_eq!(err.kind, BodyErrorKind::Halted);
}

#[test]
fn a_silent_arduino_makes_sensing_time_out() {
    let mut rig = Rig::new();
    rig.body().sense().unwrap();
    rig.set(|w| w.ir_silent = true);
    let err = rig.body().sense().and_then(|_| {
        // The last line may still be fresh: the next second cannot be.
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            let r = rig.body().sense();
            if r.is_err() || Instant::now() > deadline {
                return r;
            }
        }
    });
    let err = err.unwrap_err();
    assert_eq!(err.kind, BodyErrorKind::Timeout, "{err}");
    assert!(err.message.contains("IR"), "{err}");
}

#[test]
fn the_state_carries_the_odometry_pose_across_a_checkpoint() {
    let mut rig = Rig::new();
    for _ in 0..3 {
        rig.body().drive(Twist::new(0.0, 1.0)).unwrap();
    }
    let saved = rig.body().save_state();
    let pose = rig.body().pose();
    let mut other = Rig::new();
    other.body().load_state(&saved).unwrap();
    let loaded = other.body().pose();
    assert!(
        (loaded.yaw - pose.yaw).abs() < 0.05,
        "{loaded:?} vs {pose:?}"
    );
    assert!(pose.yaw > 0.3, "it turned: {pose:?}");
    assert_eq!(other.body().counts(), (3, 0));
    assert!(other.body().load_state(b"junk").is_err());
}

#[test]
fn swapped_ports_are_named_as_swapped_from_what_each_sent() {
    // The Arduino's lines arrive on the port given as the Kobuki's, and the base's frames on
    // the IR port.
    let (host_kobuki, mut dev_kobuki) = mem_pair();
    let (host_ir, mut dev_ir) = mem_pair();
    let stop = Arc::new(Mutex::new(false));
    let device = {
        let stop = stop.clone();
        thread::spawn(move || {
            let base = KobukiEmulator::default();
            let mut arduino = ArduinoEmulator::default();
            while !*stop.lock().unwrap() {
                let _ = dev_kobuki.write_all(&arduino.line([0.5, 0.3, 1.0]));
                let _ = dev_ir.write_all(&base.feedback_frame());
                thread::sleep(Duration::from_millis(20));
            }
        })
    };
    let body = KobukiBody::new(
        Box::new(host_kobuki) as Box<dyn Link>,
        Box::new(host_ir),
        Box::new(FlatDepth),
        KobukiBodyConfig::default(),
    );
    let error = body.wait_ready(Duration::from_millis(600)).unwrap_err();
    *stop.lock().unwrap() = true;
    drop(body);
    device.join().unwrap();
    assert_eq!(error.kind, BodyErrorKind::Timeout);
    let message = error.to_string();
    assert!(message.contains("swapped"), "{message}");
    assert!(
        message.contains("--kobuki port sends the IR board's lines"),
        "{message}"
    );
}

/// An IR port whose reads time out slowly (100 ms) and which tells when it is dropped, as a
/// serial port is closed then.
struct SlowIrPort {
    closed: Arc<Mutex<bool>>,
}

impl Read for SlowIrPort {
    fn read(&mut self, _: &mut [u8]) -> io::Result<usize> {
        thread::sleep(Duration::from_millis(100));
        Err(io::ErrorKind::TimedOut.into())
    }
}

impl Drop for SlowIrPort {
    fn drop(&mut self) {
        *self.closed.lock().unwrap() = true;
    }
}

/// A body dropped (a stop) has let go of the IR port by the time the drop returns, so a
/// connect right after it can open the port again: serialport opens a port exclusively, and
/// the server's stop-then-connect failed with "Unable to acquire exclusive lock" on a busy
/// machine while the IR thread had not yet woken to see the shutdown.
#[test]
fn a_dropped_body_has_let_go_of_the_ir_port() {
    let (host_kobuki, _dev_kobuki) = mem_pair();
    let closed = Arc::new(Mutex::new(false));
    let body = KobukiBody::new(
        Box::new(host_kobuki) as Box<dyn Link>,
        Box::new(SlowIrPort {
            closed: closed.clone(),
        }),
        Box::new(FlatDepth),
        KobukiBodyConfig::default(),
    );
    drop(body);
    assert!(*closed.lock().unwrap(), "the IR port is still open");
}
