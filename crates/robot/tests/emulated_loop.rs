//! The host side against the device-side emulators over bytes only, as the robot's control
//! loop will run against the simulator: commands at 5 Hz, feedback and IR lines at 50 Hz.

use std::time::Duration;

use mdrl_core::Twist;
use mdrl_robot::emulator::{ArduinoEmulator, KobukiEmulator, wheel_travel};
use mdrl_robot::{IrHost, KobukiHost};

const TICK: Duration = Duration::from_millis(20);

struct Rig {
    host: KobukiHost,
    base: KobukiEmulator,
    now: Duration,
}

impl Rig {
    fn new() -> Self {
        let mut rig = Rig {
            host: KobukiHost::default(),
            base: KobukiEmulator::default(),
            now: Duration::ZERO,
        };
        // The first feedback only sets the odometry's reference.
        let bytes = rig.base.feedback_frame();
        rig.host.receive(rig.now, &bytes);
        rig
    }

    /// One 20 ms tick: host writes its command, the base drives it, the base reports back.
    fn tick(&mut self, collided: bool) {
        let command = self.host.command_bytes(self.now);
        self.base.receive(&command);
        let twist = self.base.commanded_twist();
        let travel = if collided {
            Default::default()
        } else {
            wheel_travel(twist, TICK)
        };
        self.base.set_collision(collided);
        self.base.advance(TICK, travel);
        self.now += TICK;
        let feedback = self.base.feedback_frame();
        let got = self.host.receive(self.now, &feedback);
        assert_eq!(got.frames, 1, "every feedback frame reads");
    }
}

#[test]
fn host_drives_the_emulated_base_and_odometry_tracks_it() {
    let mut rig = Rig::new();
    // Two seconds forward at 0.25 m/s, the policy deciding every 0.2 s.
    for step in 0..100 {
        if step % 10 == 0 {
            rig.host.set_command(rig.now, Twist::new(0.25, 0.0));
        }
        rig.tick(false);
    }
    let pose = rig.host.pose();
    // The command sent at t is driven from t, so 2 s of 0.25 m/s is 0.5 m.
    assert!((pose.x - 0.5).abs() < 1e-3, "{pose:?}");
    assert!(pose.y.abs() < 1e-4 && pose.yaw.abs() < 1e-4, "{pose:?}");
    assert!(!rig.host.take_bumped());
}

#[test]
fn a_silent_policy_stops_the_base_after_the_watchdog_timeout() {
    let mut rig = Rig::new();
    rig.host.set_command(rig.now, Twist::new(0.0, 1.0));
    for _ in 0..100 {
        rig.tick(false);
    }
    // Fresh for 0.6 s (30 ticks, plus the tick at exactly 0.6 s), then stopped.
    let yaw = rig.host.pose().yaw;
    assert!((yaw - 0.62).abs() < 0.01, "turned for 0.62 s only: {yaw}");
    assert_eq!(rig.base.command(), mdrl_robot::BaseControl::STOP);
    assert!(
        rig.base.commands_received() >= 100,
        "the stop is re-sent every tick"
    );
}

#[test]
fn a_collision_between_decisions_reaches_the_policy() {
    let mut rig = Rig::new();
    rig.host.set_command(rig.now, Twist::new(0.25, 0.0));
    for i in 0..10 {
        rig.tick(i == 3);
    }
    assert!(rig.host.take_bumped(), "one 20 ms press is latched");
    assert!(!rig.host.core().unwrap().any_bumper());
}

#[test]
fn ir_lines_from_the_emulated_arduino_become_ranges() {
    let mut arduino = ArduinoEmulator::default();
    let mut host = IrHost::default();
    let mut now = Duration::ZERO;
    for _ in 0..25 {
        now += TICK;
        let line = arduino.line([0.45, 0.3, f32::INFINITY]);
        // The link cuts lines anywhere.
        let (a, b) = line.split_at(line.len() / 2);
        host.receive(now, a);
        host.receive(now, b);
    }
    let [left, centre, right] = host.ranges().unwrap();
    assert!((left.metres().unwrap() - 0.45).abs() < 0.01, "{left:?}");
    assert!((centre.metres().unwrap() - 0.3).abs() < 0.01, "{centre:?}");
    assert_eq!(right.metres(), None, "nothing in range on the right");
    assert_eq!(host.stats().lines, 25);
    assert_eq!(host.stats().errors, 0);
}
