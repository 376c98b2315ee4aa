//! A device-side emulator of the Kobuki base: a pure state machine over bytes, so the real
//! robot's driver can be run against the simulator (through a pseudo-terminal wired up
//! elsewhere) and tested without hardware.
//!
//! The host's bytes go in through [`KobukiEmulator::receive`]; it reads commands with the same
//! frame parser the host uses and keeps the last BaseControl, as the base does (KOBUKI.md: the
//! base drives on its last command until told otherwise). The simulator asks what that command
//! means as a [`Twist`], drives its robot, and reports back what really happened through
//! [`KobukiEmulator::advance`]: how far each wheel rolled (less than commanded when the robot was
//! blocked) and whether it touched something. [`KobukiEmulator::feedback_frame`] then encodes
//! the base's 50 Hz feedback: encoders, bumpers, battery and charger, and the gyro's heading
//! (the inertia packet), which reads the true heading relative to where the base was powered on.
//!
//! A real base's wheels scrub when it turns, so its encoders overstate the turn; the gyro does
//! not (kobuki_core takes the heading from it for this reason). [`KobukiEmulator::with_turn_slip`]
//! models that: the encoders' share of a step's turn is `1 + slip` times the true one.

use std::time::Duration;

use mdrl_core::Twist;

use crate::kobuki::command::{BaseControl, Command, CommandError, decode_commands};
use crate::kobuki::feedback::{
    BATTERY_DANGEROUS_V, BATTERY_FULL_V, Bumpers, Charger, Cliffs, CoreSensors, Feedback, Inertia,
    WheelDrops,
};
use crate::kobuki::frame::{FrameError, FrameParser};
use crate::kobuki::odometry::{TICKS_PER_METRE, WheelTravel};

/// Where the emulated base gets power from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PowerSource {
    /// The battery alone: it drains.
    #[default]
    Battery,
    /// The docking station: it charges.
    Dock,
    /// The wall adapter: it charges.
    Adapter,
}

/// How the emulated battery behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryModel {
    /// Voltage at start, volts.
    pub initial_v: f32,
    /// Voltage lost per second on battery, volts (default: full to dangerous in 3 hours, a
    /// Kobuki's rated run time with a small load).
    pub drain_v_per_s: f32,
    /// Voltage gained per second while charging, volts (default: dangerous to full in 90
    /// minutes).
    pub charge_v_per_s: f32,
    /// Voltage of a full battery, volts; charging stops there.
    pub full_v: f32,
}

impl Default for BatteryModel {
    fn default() -> Self {
        Self {
            initial_v: BATTERY_FULL_V,
            drain_v_per_s: (BATTERY_FULL_V - BATTERY_DANGEROUS_V) / (3.0 * 3600.0),
            charge_v_per_s: (BATTERY_FULL_V - BATTERY_DANGEROUS_V) / (1.5 * 3600.0),
            full_v: BATTERY_FULL_V,
        }
    }
}

/// Something the host sent that is not a drive command, kept for the emulator's owner to show
/// or test (a sound the real base would play).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HostEvent {
    /// A command other than BaseControl.
    Command(Command),
    /// A frame that failed its checksum or structure.
    BadFrame(FrameError),
    /// A sub-payload the base does not understand.
    BadCommand(CommandError),
}

/// The emulated base.
#[derive(Debug, Clone)]
pub struct KobukiEmulator {
    parser: FrameParser,
    command: BaseControl,
    commands_received: u64,
    events: Vec<HostEvent>,
    elapsed: Duration,
    left_ticks: f64,
    right_ticks: f64,
    battery: BatteryModel,
    battery_v: f32,
    power: PowerSource,
    bumpers: Bumpers,
    wheel_drops: WheelDrops,
    cliffs: Cliffs,
    /// The true heading turned since power-on, radians (what the gyro reads).
    heading_rad: f64,
    /// How much the encoders overstate a turn (0: not at all).
    turn_slip: f64,
}

impl Default for KobukiEmulator {
    fn default() -> Self {
        Self::new(BatteryModel::default())
    }
}

impl KobukiEmulator {
    /// A base at rest, encoders at 0, clock at 0, with `battery`.
    pub fn new(battery: BatteryModel) -> Self {
        Self {
            parser: FrameParser::new(),
            command: BaseControl::STOP,
            commands_received: 0,
            events: Vec::new(),
            elapsed: Duration::ZERO,
            left_ticks: 0.0,
            right_ticks: 0.0,
            battery_v: battery.initial_v,
            battery,
            power: PowerSource::Battery,
            bumpers: Bumpers::default(),
            wheel_drops: WheelDrops::default(),
            cliffs: Cliffs::default(),
            heading_rad: 0.0,
            turn_slip: 0.0,
        }
    }

    /// The same base with wheels that scrub: its encoders count `1 + slip` times each step's
    /// true turn (0.05: a 90° turn reads as 94.5°), while the gyro reads the true one.
    pub fn with_turn_slip(mut self, slip: f64) -> Self {
        self.turn_slip = slip;
        self
    }

    /// Takes bytes the host wrote to the base.
    pub fn receive(&mut self, bytes: &[u8]) {
        for frame in self.parser.feed(bytes) {
            match frame {
                Err(e) => self.events.push(HostEvent::BadFrame(e)),
                Ok(payload) => {
                    for command in decode_commands(&payload) {
                        match command {
                            Ok(Command::BaseControl(b)) => {
                                self.command = b;
                                self.commands_received += 1;
                            }
                            Ok(other) => self.events.push(HostEvent::Command(other)),
                            Err(e) => self.events.push(HostEvent::BadCommand(e)),
                        }
                    }
                }
            }
        }
    }

    /// The BaseControl in force (the last one received).
    pub fn command(&self) -> BaseControl {
        self.command
    }

    /// How many BaseControl commands have arrived, so a test or the bridge can tell a host
    /// that keeps sending from one that stopped.
    pub fn commands_received(&self) -> u64 {
        self.commands_received
    }

    /// What the command in force asks the wheels to do: the simulator drives this.
    pub fn commanded_twist(&self) -> Twist {
        self.command.to_twist()
    }

    /// Everything but drive commands the host sent since the last call.
    pub fn take_events(&mut self) -> Vec<HostEvent> {
        core::mem::take(&mut self.events)
    }

    /// Lets `dt` pass in which the wheels rolled `travel` (what the simulated robot really did:
    /// less than commanded when it was blocked). Advances the clock, the encoders and the
    /// battery.
    pub fn advance(&mut self, dt: Duration, travel: WheelTravel) {
        self.elapsed += dt;
        let separation = crate::kobuki::command::WHEEL_SEPARATION_M as f64;
        self.heading_rad += (travel.right_m - travel.left_m) / separation;
        let rolled = (travel.left_m + travel.right_m) / 2.0;
        let turned = (travel.right_m - travel.left_m) / 2.0 * (1.0 + self.turn_slip);
        self.left_ticks += (rolled - turned) * TICKS_PER_METRE;
        self.right_ticks += (rolled + turned) * TICKS_PER_METRE;
        let seconds = dt.as_secs_f32();
        self.battery_v = match self.power {
            PowerSource::Battery => {
                (self.battery_v - self.battery.drain_v_per_s * seconds).max(0.0)
            }
            PowerSource::Dock | PowerSource::Adapter => {
                (self.battery_v + self.battery.charge_v_per_s * seconds).min(self.battery.full_v)
            }
        };
    }

    /// Sets the bumpers from the simulator's collision flag: a blocked move presses the centre
    /// bumper, and a free one releases all.
    pub fn set_collision(&mut self, collided: bool) {
        self.bumpers = Bumpers(if collided { Bumpers::CENTRE } else { 0 });
    }

    /// Sets each bumper.
    pub fn set_bumpers(&mut self, bumpers: Bumpers) {
        self.bumpers = bumpers;
    }

    /// Sets the wheel-drop and cliff sensors (a lifted robot, a stair edge).
    pub fn set_hazards(&mut self, wheel_drops: WheelDrops, cliffs: Cliffs) {
        self.wheel_drops = wheel_drops;
        self.cliffs = cliffs;
    }

    /// Plugs the base into a power source, or unplugs it.
    pub fn set_power(&mut self, power: PowerSource) {
        self.power = power;
    }

    /// Sets the battery voltage (a test starting near empty).
    pub fn set_battery_volts(&mut self, volts: f32) {
        self.battery_v = volts;
    }

    /// The battery voltage now.
    pub fn battery_volts(&self) -> f32 {
        self.battery_v
    }

    /// The core sensors as they read now.
    pub fn core_sensors(&self) -> CoreSensors {
        let charger = match self.power {
            PowerSource::Battery => Charger::DISCHARGING,
            source => {
                let state = if self.battery_v >= self.battery.full_v {
                    Charger::CHARGED
                } else {
                    Charger::CHARGING
                };
                if source == PowerSource::Adapter {
                    state | Charger::ADAPTER
                } else {
                    state
                }
            }
        };
        CoreSensors {
            time_stamp_ms: self.elapsed.as_millis() as u16,
            bumpers: self.bumpers,
            wheel_drops: self.wheel_drops,
            cliffs: self.cliffs,
            left_encoder: encoder(self.left_ticks),
            right_encoder: encoder(self.right_ticks),
            left_pwm: 0,
            right_pwm: 0,
            buttons: Default::default(),
            charger: Charger(charger),
            battery_decivolts: (self.battery_v * 10.0).round().clamp(0.0, 255.0) as u8,
            over_current: Default::default(),
        }
    }

    /// The gyro as it reads now: the heading since power-on, in hundredths of a degree within
    /// ±180°, and no rate or acceleration (the host reads only the heading).
    pub fn inertia(&self) -> Inertia {
        let degrees = crate::kobuki::odometry::wrap(self.heading_rad).to_degrees();
        Inertia {
            angle_centideg: (degrees * 100.0).round().clamp(-18_000.0, 18_000.0) as i16,
            ..Inertia::default()
        }
    }

    /// The feedback frame the base would send now (core sensors and the gyro), to write to the
    /// host.
    pub fn feedback_frame(&self) -> Vec<u8> {
        Feedback {
            core: Some(self.core_sensors()),
            inertia: Some(self.inertia()),
            ..Feedback::default()
        }
        .frame()
    }
}

/// A free-running u16 counter from a position in ticks: the low 16 bits of the rounded count.
fn encoder(ticks: f64) -> u16 {
    ticks.round() as i64 as u16
}

/// How far each wheel of a differential drive rolls when the base follows `twist` for `dt`
/// (wheel separation from KOBUKI.md): what an unobstructed simulator reports back.
pub fn wheel_travel(twist: Twist, dt: Duration) -> WheelTravel {
    let s = dt.as_secs_f64();
    let half = crate::kobuki::command::WHEEL_SEPARATION_M as f64 / 2.0;
    let v = twist.linear as f64;
    let w = twist.angular as f64;
    WheelTravel {
        left_m: (v - w * half) * s,
        right_m: (v + w * half) * s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kobuki::command::SoundSequence;
    use crate::kobuki::feedback::BatteryLevel;
    use crate::kobuki::odometry::Odometry;

    fn host_reads(frame: &[u8]) -> CoreSensors {
        let payloads: Vec<_> = FrameParser::new().feed(frame).collect();
        assert_eq!(payloads.len(), 1);
        let payload = payloads[0].as_ref().expect("a good frame");
        Feedback::decode(payload)
            .unwrap()
            .core
            .expect("core sensors")
    }

    #[test]
    fn host_drive_commands_become_the_commanded_twist() {
        let mut base = KobukiEmulator::default();
        assert_eq!(base.commanded_twist(), Twist::STOP);
        let frame = Command::BaseControl(BaseControl::from_twist(Twist::new(0.25, 0.0))).frame();
        // Garbage and a split frame on the line.
        base.receive(&[0x13, 0x37]);
        base.receive(&frame[..4]);
        base.receive(&frame[4..]);
        assert_eq!(
            base.command(),
            BaseControl {
                speed_mm_s: 250,
                radius_mm: 0
            }
        );
        assert!((base.commanded_twist().linear - 0.25).abs() < 1e-6);
        assert_eq!(base.commands_received(), 1);
        base.receive(&Command::SoundSequence(SoundSequence::Recharge).frame());
        let mut broken = frame.clone();
        broken[5] ^= 1;
        base.receive(&broken);
        let events = base.take_events();
        assert_eq!(
            events[0],
            HostEvent::Command(Command::SoundSequence(SoundSequence::Recharge))
        );
        assert!(matches!(
            events[1],
            HostEvent::BadFrame(FrameError::BadChecksum { .. })
        ));
        assert_eq!(
            base.command().speed_mm_s,
            250,
            "a broken frame changes nothing"
        );
    }

    #[test]
    fn feedback_encoders_drive_host_odometry_to_the_same_place() {
        let mut base = KobukiEmulator::default();
        let mut odo = Odometry::default();
        let core = host_reads(&base.feedback_frame());
        odo.update(core.left_encoder, core.right_encoder);
        let dt = Duration::from_millis(20);
        // 4 s forward at 0.25 m/s, then a quarter turn left in place at 1 rad/s.
        for (twist, steps) in [(Twist::new(0.25, 0.0), 200), (Twist::new(0.0, 1.0), 79)] {
            for _ in 0..steps {
                base.advance(dt, wheel_travel(twist, dt));
                let core = host_reads(&base.feedback_frame());
                odo.update(core.left_encoder, core.right_encoder);
            }
        }
        let pose = odo.pose();
        assert!((pose.x - 1.0).abs() < 1e-3, "{pose:?}");
        assert!(pose.y.abs() < 1e-3, "{pose:?}");
        assert!((pose.yaw - 1.58).abs() < 1e-2, "{pose:?}");
        let core = host_reads(&base.feedback_frame());
        assert_eq!(core.time_stamp_ms, 279 * 20);
    }

    #[test]
    fn with_scrubbing_wheels_the_gyro_keeps_the_host_on_the_true_path() {
        // A square of 1 m sides turned in place at 1 rad/s, by a base whose encoders overstate
        // each turn by 5 %: the host's pose (wheels for distance, the gyro for heading) stays on
        // the true square; the same encoders without the gyro end far off it.
        let dt = Duration::from_millis(20);
        let mut base = KobukiEmulator::default().with_turn_slip(0.05);
        let mut host = crate::kobuki::host::KobukiHost::new(mdrl_core::Pose::new(0.0, 0.0, 0.0));
        let mut wheels_only = Odometry::default();
        let mut now = Duration::ZERO;
        let mut read = |base: &KobukiEmulator, host: &mut crate::kobuki::host::KobukiHost| {
            now += dt;
            let frame = base.feedback_frame();
            host.receive(now, &frame);
            let core = host_reads(&frame);
            wheels_only.update(core.left_encoder, core.right_encoder);
        };
        read(&base, &mut host);
        for _ in 0..4 {
            // 1 m forward, then a quarter turn (π/2 rad at 1 rad/s is 78.5 steps of 20 ms).
            for (twist, steps) in [(Twist::new(0.25, 0.0), 200), (Twist::new(0.0, 1.0), 78)] {
                for _ in 0..steps {
                    base.advance(dt, wheel_travel(twist, dt));
                    read(&base, &mut host);
                }
            }
            let rest = core::f64::consts::FRAC_PI_2 - 78.0 * 0.02;
            base.advance(dt, wheel_travel(Twist::new(0.0, (rest / 0.02) as f32), dt));
            read(&base, &mut host);
        }
        let fused = host.pose();
        assert!(
            fused.x.abs() < 0.02 && fused.y.abs() < 0.02,
            "back at the start: {fused:?}"
        );
        assert!(fused.yaw.abs() < 0.01, "{fused:?}");
        let drifted = wheels_only.pose();
        assert!(
            (drifted.x.powi(2) + drifted.y.powi(2)).sqrt() > 0.2 && drifted.yaw.abs() > 0.25,
            "without the gyro the 5 % slip shows: {drifted:?}"
        );
    }

    #[test]
    fn encoders_wrap_and_run_backwards() {
        let mut base = KobukiEmulator::default();
        let back = WheelTravel {
            left_m: -0.01,
            right_m: -0.01,
        };
        base.advance(Duration::from_millis(20), back);
        let core = base.core_sensors();
        assert_eq!(
            core.left_encoder,
            (-(0.01 * TICKS_PER_METRE).round() as i32) as u16
        );
        assert!(core.left_encoder > 65_000, "wrapped below zero");
    }

    #[test]
    fn collisions_press_the_bumper_and_hazards_show() {
        let mut base = KobukiEmulator::default();
        base.set_collision(true);
        assert!(host_reads(&base.feedback_frame()).bumper_centre());
        base.set_collision(false);
        assert!(!host_reads(&base.feedback_frame()).any_bumper());
        base.set_hazards(WheelDrops(WheelDrops::LEFT), Cliffs(0));
        assert!(host_reads(&base.feedback_frame()).unsafe_to_drive());
    }

    #[test]
    fn battery_drains_on_battery_and_charges_on_the_dock() {
        let mut base = KobukiEmulator::new(BatteryModel {
            initial_v: 14.2,
            drain_v_per_s: 0.1,
            charge_v_per_s: 0.5,
            full_v: 16.5,
        });
        let still = WheelTravel::default();
        assert_eq!(base.core_sensors().battery_level(), BatteryLevel::Healthy);
        base.advance(Duration::from_secs(3), still);
        let core = host_reads(&base.feedback_frame());
        assert_eq!(core.battery_decivolts, 139);
        assert_eq!(core.battery_level(), BatteryLevel::Low);
        assert!(!core.charger.is_connected());
        base.set_power(PowerSource::Dock);
        base.advance(Duration::from_secs(1), still);
        let core = host_reads(&base.feedback_frame());
        assert!(core.charger.is_charging() && !core.charger.on_adapter());
        assert_eq!(core.battery_decivolts, 144);
        base.set_power(PowerSource::Adapter);
        base.advance(Duration::from_secs(60), still);
        let core = host_reads(&base.feedback_frame());
        assert!(core.charger.is_charged() && core.charger.on_adapter());
        assert_eq!(core.battery_decivolts, 165, "charging stops at full");
    }
}
