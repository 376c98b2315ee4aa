//! Feedback from the Kobuki base (KOBUKI.md "Feedback"): the payload of each 50 Hz frame is a
//! run of sub-payloads, of which this crate reads core sensors (id 1), inertia (id 4) and the
//! cliff ADC (id 5), and skips every other id by its length, as the base may send more than a
//! driver asks for.
//!
//! Core sensors carry what the learning loop needs from the base (SPEC section 10): the wheel
//! encoders for odometry, the bumpers (a collision on the real robot), the wheel drops and
//! cliffs (reasons to halt), and the battery and charger (the paper's stop, save and resume
//! when the battery runs low). The encoder side ([`Feedback::encode`]) exists so that an
//! emulator can speak for the base.

use core::fmt;

use super::frame::{PayloadBuilder, sub_payloads};

/// Sub-payload id of [`CoreSensors`].
pub const ID_CORE_SENSORS: u8 = 1;
/// Sub-payload id of [`Inertia`].
pub const ID_INERTIA: u8 = 4;
/// Sub-payload id of [`CliffAdc`].
pub const ID_CLIFF_ADC: u8 = 5;

/// Data bytes of [`CoreSensors`].
pub const CORE_SENSORS_LEN: usize = 15;
const INERTIA_LEN: usize = 7;
const CLIFF_ADC_LEN: usize = 6;

macro_rules! bits {
    ($(#[$doc:meta])* $name:ident { $($(#[$bdoc:meta])* $bit:ident = $value:expr, $get:ident;)* }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
        pub struct $name(pub u8);

        impl $name {
            $($(#[$bdoc])* pub const $bit: u8 = $value;)*

            $(
                #[doc = concat!("Whether the `", stringify!($bit), "` bit is set.")]
                pub const fn $get(self) -> bool {
                    self.0 & Self::$bit != 0
                }
            )*

            /// Whether any defined bit is set.
            pub const fn any(self) -> bool {
                self.0 & (0 $(| Self::$bit)*) != 0
            }
        }
    };
}

bits! {
    /// Which bumpers are pressed.
    Bumpers {
        /// Right bumper.
        RIGHT = 0x01, right;
        /// Centre bumper.
        CENTRE = 0x02, centre;
        /// Left bumper.
        LEFT = 0x04, left;
    }
}

bits! {
    /// Which wheels have dropped (the robot is lifted or a wheel hangs over an edge).
    WheelDrops {
        /// Right wheel.
        RIGHT = 0x01, right;
        /// Left wheel.
        LEFT = 0x02, left;
    }
}

bits! {
    /// Which cliff sensors see no floor.
    Cliffs {
        /// Right cliff sensor.
        RIGHT = 0x01, right;
        /// Centre cliff sensor.
        CENTRE = 0x02, centre;
        /// Left cliff sensor.
        LEFT = 0x04, left;
    }
}

bits! {
    /// Which of the base's buttons are pressed.
    Buttons {
        /// Button B0.
        B0 = 0x01, b0;
        /// Button B1.
        B1 = 0x02, b1;
        /// Button B2.
        B2 = 0x04, b2;
    }
}

bits! {
    /// Which wheel motors draw too much current (a stalled wheel).
    OverCurrent {
        /// Left motor.
        LEFT = 0x01, left;
        /// Right motor.
        RIGHT = 0x02, right;
    }
}

/// The charger byte: 0 discharging, 2 charged, 6 charging, with 0x10 set when the power comes
/// from the adapter rather than the dock (KOBUKI.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Charger(pub u8);

impl Charger {
    /// Running on the battery.
    pub const DISCHARGING: u8 = 0;
    /// Connected, battery full.
    pub const CHARGED: u8 = 2;
    /// Connected, battery charging.
    pub const CHARGING: u8 = 6;
    /// Set when connected through the adapter.
    pub const ADAPTER: u8 = 0x10;

    /// Connected to a power source (dock or adapter).
    pub const fn is_connected(self) -> bool {
        self.0 & 0x0F != Self::DISCHARGING
    }

    /// Connected and charging.
    pub const fn is_charging(self) -> bool {
        self.0 & 0x0F == Self::CHARGING
    }

    /// Connected with the battery full.
    pub const fn is_charged(self) -> bool {
        self.0 & 0x0F == Self::CHARGED
    }

    /// Powered through the adapter (as opposed to the dock).
    pub const fn on_adapter(self) -> bool {
        self.0 & Self::ADAPTER != 0
    }
}

/// How much charge is left, by the thresholds of KOBUKI.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum BatteryLevel {
    /// Below 13.2 V: stop now.
    Dangerous,
    /// Below 14.0 V: stop, save a checkpoint and wait for a charge (SPEC section 10).
    Low,
    /// Anything above that.
    Healthy,
}

/// Battery voltage of a full pack, volts.
pub const BATTERY_FULL_V: f32 = 16.5;
/// Below this the battery is low, volts.
pub const BATTERY_LOW_V: f32 = 14.0;
/// Below this the battery is dangerously low, volts.
pub const BATTERY_DANGEROUS_V: f32 = 13.2;

/// The core sensors packet (id 1, 15 bytes), fields as the base sends them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct CoreSensors {
    /// The base's clock in ms; wraps at 65 536.
    pub time_stamp_ms: u16,
    /// Bumper bits.
    pub bumpers: Bumpers,
    /// Wheel drop bits.
    pub wheel_drops: WheelDrops,
    /// Cliff bits.
    pub cliffs: Cliffs,
    /// Left wheel encoder, ticks; wraps.
    pub left_encoder: u16,
    /// Right wheel encoder, ticks; wraps.
    pub right_encoder: u16,
    /// Left motor PWM.
    pub left_pwm: i8,
    /// Right motor PWM.
    pub right_pwm: i8,
    /// Button bits.
    pub buttons: Buttons,
    /// Charger state.
    pub charger: Charger,
    /// Battery voltage in tenths of a volt.
    pub battery_decivolts: u8,
    /// Over-current bits.
    pub over_current: OverCurrent,
}

impl CoreSensors {
    /// Left bumper pressed.
    pub const fn bumper_left(&self) -> bool {
        self.bumpers.left()
    }
    /// Centre bumper pressed.
    pub const fn bumper_centre(&self) -> bool {
        self.bumpers.centre()
    }
    /// Right bumper pressed.
    pub const fn bumper_right(&self) -> bool {
        self.bumpers.right()
    }
    /// Any bumper pressed: the real robot's collision (SPEC section 1).
    pub const fn any_bumper(&self) -> bool {
        self.bumpers.any()
    }
    /// Left wheel dropped.
    pub const fn wheel_drop_left(&self) -> bool {
        self.wheel_drops.left()
    }
    /// Right wheel dropped.
    pub const fn wheel_drop_right(&self) -> bool {
        self.wheel_drops.right()
    }
    /// Left cliff sensor sees no floor.
    pub const fn cliff_left(&self) -> bool {
        self.cliffs.left()
    }
    /// Centre cliff sensor sees no floor.
    pub const fn cliff_centre(&self) -> bool {
        self.cliffs.centre()
    }
    /// Right cliff sensor sees no floor.
    pub const fn cliff_right(&self) -> bool {
        self.cliffs.right()
    }
    /// Button B0 pressed.
    pub const fn button_0(&self) -> bool {
        self.buttons.b0()
    }
    /// Button B1 pressed.
    pub const fn button_1(&self) -> bool {
        self.buttons.b1()
    }
    /// Button B2 pressed.
    pub const fn button_2(&self) -> bool {
        self.buttons.b2()
    }
    /// Left motor over current.
    pub const fn over_current_left(&self) -> bool {
        self.over_current.left()
    }
    /// Right motor over current.
    pub const fn over_current_right(&self) -> bool {
        self.over_current.right()
    }
    /// Whether the base must not drive: a wheel dropped or a cliff below (the driver halts,
    /// `BodyErrorKind::Halted`).
    pub const fn unsafe_to_drive(&self) -> bool {
        self.wheel_drops.any() || self.cliffs.any()
    }

    /// Battery voltage in volts.
    pub fn battery_volts(&self) -> f32 {
        self.battery_decivolts as f32 / 10.0
    }

    /// The battery's state by KOBUKI.md's thresholds.
    pub fn battery_level(&self) -> BatteryLevel {
        // Compare in decivolts so 14.0 V reads exactly "not low".
        if self.battery_decivolts < 132 {
            BatteryLevel::Dangerous
        } else if self.battery_decivolts < 140 {
            BatteryLevel::Low
        } else {
            BatteryLevel::Healthy
        }
    }

    /// The 15 data bytes as the base sends them.
    pub fn to_bytes(&self) -> [u8; CORE_SENSORS_LEN] {
        let t = self.time_stamp_ms.to_le_bytes();
        let l = self.left_encoder.to_le_bytes();
        let r = self.right_encoder.to_le_bytes();
        [
            t[0],
            t[1],
            self.bumpers.0,
            self.wheel_drops.0,
            self.cliffs.0,
            l[0],
            l[1],
            r[0],
            r[1],
            self.left_pwm as u8,
            self.right_pwm as u8,
            self.buttons.0,
            self.charger.0,
            self.battery_decivolts,
            self.over_current.0,
        ]
    }
}

impl TryFrom<&[u8]> for CoreSensors {
    type Error = FeedbackError;

    fn try_from(d: &[u8]) -> Result<Self, Self::Error> {
        expect_len(ID_CORE_SENSORS, d, CORE_SENSORS_LEN)?;
        Ok(Self {
            time_stamp_ms: u16::from_le_bytes([d[0], d[1]]),
            bumpers: Bumpers(d[2]),
            wheel_drops: WheelDrops(d[3]),
            cliffs: Cliffs(d[4]),
            left_encoder: u16::from_le_bytes([d[5], d[6]]),
            right_encoder: u16::from_le_bytes([d[7], d[8]]),
            left_pwm: d[9] as i8,
            right_pwm: d[10] as i8,
            buttons: Buttons(d[11]),
            charger: Charger(d[12]),
            battery_decivolts: d[13],
            over_current: OverCurrent(d[14]),
        })
    }
}

/// The inertia packet (id 4): the base's gyro heading and rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Inertia {
    /// Heading in hundredths of a degree.
    pub angle_centideg: i16,
    /// Turn rate in hundredths of a degree per second.
    pub angle_rate_centideg_s: i16,
    /// Raw accelerometer bytes.
    pub acceleration: [u8; 3],
}

impl Inertia {
    /// Heading in radians, counter-clockwise.
    pub fn angle_rad(&self) -> f32 {
        (self.angle_centideg as f32 / 100.0).to_radians()
    }

    /// Turn rate in rad/s.
    pub fn rate_rad_s(&self) -> f32 {
        (self.angle_rate_centideg_s as f32 / 100.0).to_radians()
    }

    fn to_bytes(self) -> [u8; INERTIA_LEN] {
        let a = self.angle_centideg.to_le_bytes();
        let r = self.angle_rate_centideg_s.to_le_bytes();
        let [x, y, z] = self.acceleration;
        [a[0], a[1], r[0], r[1], x, y, z]
    }
}

impl TryFrom<&[u8]> for Inertia {
    type Error = FeedbackError;

    fn try_from(d: &[u8]) -> Result<Self, Self::Error> {
        expect_len(ID_INERTIA, d, INERTIA_LEN)?;
        Ok(Self {
            angle_centideg: i16::from_le_bytes([d[0], d[1]]),
            angle_rate_centideg_s: i16::from_le_bytes([d[2], d[3]]),
            acceleration: [d[4], d[5], d[6]],
        })
    }
}

/// The cliff ADC packet (id 5): raw readings of the right, centre and left cliff sensors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct CliffAdc(pub [u16; 3]);

impl TryFrom<&[u8]> for CliffAdc {
    type Error = FeedbackError;

    fn try_from(d: &[u8]) -> Result<Self, Self::Error> {
        expect_len(ID_CLIFF_ADC, d, CLIFF_ADC_LEN)?;
        let at = |i: usize| u16::from_le_bytes([d[2 * i], d[2 * i + 1]]);
        Ok(Self([at(0), at(1), at(2)]))
    }
}

impl CliffAdc {
    fn to_bytes(self) -> [u8; CLIFF_ADC_LEN] {
        let mut out = [0; CLIFF_ADC_LEN];
        for (i, v) in self.0.iter().enumerate() {
            out[2 * i..2 * i + 2].copy_from_slice(&v.to_le_bytes());
        }
        out
    }
}

fn expect_len(id: u8, data: &[u8], expected: usize) -> Result<(), FeedbackError> {
    if data.len() == expected {
        Ok(())
    } else {
        Err(FeedbackError::BadLength {
            id,
            len: data.len(),
            expected,
        })
    }
}

/// A feedback payload that could not be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeedbackError {
    /// A known packet with a length other than its own.
    BadLength {
        /// The packet id.
        id: u8,
        /// The length received.
        len: usize,
        /// The packet's length.
        expected: usize,
    },
    /// A sub-payload runs past the end of the payload.
    Truncated {
        /// The packet id.
        id: u8,
        /// Where it starts in the payload.
        offset: usize,
    },
}

impl fmt::Display for FeedbackError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FeedbackError::BadLength { id, len, expected } => write!(
                f,
                "Kobuki feedback packet {id} has {len} bytes, expected {expected}"
            ),
            FeedbackError::Truncated { id, offset } => write!(
                f,
                "Kobuki feedback packet {id} at offset {offset} runs past the end of its frame"
            ),
        }
    }
}

impl std::error::Error for FeedbackError {}

/// One feedback frame's packets; those the frame did not carry are `None`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Feedback {
    /// Core sensors (id 1).
    pub core: Option<CoreSensors>,
    /// Gyro (id 4).
    pub inertia: Option<Inertia>,
    /// Cliff ADC (id 5).
    pub cliff_adc: Option<CliffAdc>,
    /// Ids of the packets that were skipped by their length, in order.
    pub skipped: Vec<u8>,
}

impl Feedback {
    /// Reads a frame's payload (as returned by the frame parser). A packet repeated within a
    /// frame counts once, the last one.
    pub fn decode(payload: &[u8]) -> Result<Self, FeedbackError> {
        let mut out = Feedback::default();
        for sub in sub_payloads(payload) {
            let sub = sub.map_err(|t| FeedbackError::Truncated {
                id: t.id,
                offset: t.offset,
            })?;
            match sub.id {
                ID_CORE_SENSORS => out.core = Some(CoreSensors::try_from(sub.data)?),
                ID_INERTIA => out.inertia = Some(Inertia::try_from(sub.data)?),
                ID_CLIFF_ADC => out.cliff_adc = Some(CliffAdc::try_from(sub.data)?),
                id => out.skipped.push(id),
            }
        }
        Ok(out)
    }

    /// The payload carrying the packets that are `Some` (skipped ids are not re-sent).
    pub fn encode(&self) -> Vec<u8> {
        self.builder().payload().to_vec()
    }

    /// The whole frame, ready to write to the line.
    pub fn frame(&self) -> Vec<u8> {
        self.builder().frame()
    }

    fn builder(&self) -> PayloadBuilder {
        let mut b = PayloadBuilder::new();
        // 17 + 9 + 8 bytes: always within a frame.
        if let Some(core) = &self.core {
            b.push(ID_CORE_SENSORS, &core.to_bytes()).expect("fits");
        }
        if let Some(inertia) = self.inertia {
            b.push(ID_INERTIA, &inertia.to_bytes()).expect("fits");
        }
        if let Some(cliff) = self.cliff_adc {
            b.push(ID_CLIFF_ADC, &cliff.to_bytes()).expect("fits");
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> CoreSensors {
        CoreSensors {
            time_stamp_ms: 0xBEEF,
            bumpers: Bumpers(Bumpers::LEFT | Bumpers::RIGHT),
            wheel_drops: WheelDrops(WheelDrops::LEFT),
            cliffs: Cliffs(Cliffs::CENTRE),
            left_encoder: 65_530,
            right_encoder: 7,
            left_pwm: -12,
            right_pwm: 100,
            buttons: Buttons(Buttons::B2),
            charger: Charger(Charger::CHARGING | Charger::ADAPTER),
            battery_decivolts: 152,
            over_current: OverCurrent(OverCurrent::RIGHT),
        }
    }

    #[test]
    fn core_sensors_bytes_are_little_endian_in_kobuki_order() {
        let bytes = sample().to_bytes();
        assert_eq!(
            bytes,
            [
                0xEF, 0xBE, 0x05, 0x02, 0x02, 0xFA, 0xFF, 0x07, 0x00, 0xF4, 0x64, 0x04, 0x16, 152,
                0x02
            ]
        );
        assert_eq!(CoreSensors::try_from(&bytes[..]), Ok(sample()));
    }

    #[test]
    fn bit_accessors_read_each_flag() {
        let s = sample();
        assert!(s.bumper_left() && s.bumper_right() && !s.bumper_centre() && s.any_bumper());
        assert!(s.wheel_drop_left() && !s.wheel_drop_right());
        assert!(s.cliff_centre() && !s.cliff_left() && !s.cliff_right());
        assert!(s.button_2() && !s.button_0() && !s.button_1());
        assert!(s.over_current_right() && !s.over_current_left());
        assert!(s.unsafe_to_drive());
        assert!(s.charger.is_charging() && s.charger.on_adapter() && s.charger.is_connected());
        assert!(!Charger(Charger::CHARGED).on_adapter() && Charger(2).is_charged());
        assert!(!Charger(0).is_connected());
        assert!(!CoreSensors::default().any_bumper());
        assert!(!Bumpers(0xF8).any(), "undefined bits are not bumpers");
    }

    #[test]
    fn battery_levels_follow_the_thresholds() {
        let at = |dv| {
            CoreSensors {
                battery_decivolts: dv,
                ..CoreSensors::default()
            }
            .battery_level()
        };
        assert_eq!(at(165), BatteryLevel::Healthy);
        assert_eq!(at(140), BatteryLevel::Healthy);
        assert_eq!(at(139), BatteryLevel::Low);
        assert_eq!(at(132), BatteryLevel::Low);
        assert_eq!(at(131), BatteryLevel::Dangerous);
        assert!((sample().battery_volts() - 15.2).abs() < 1e-6);
    }

    #[test]
    fn feedback_round_trips_and_unknown_packets_are_skipped_by_length() {
        let fb = Feedback {
            core: Some(sample()),
            inertia: Some(Inertia {
                angle_centideg: -9000,
                angle_rate_centideg_s: 150,
                acceleration: [1, 2, 3],
            }),
            cliff_adc: Some(CliffAdc([1, 2000, 65535])),
            skipped: vec![],
        };
        let payload = fb.encode();
        assert_eq!(Feedback::decode(&payload), Ok(fb.clone()));

        // Hardware version (10) and an unknown id 99 around the core sensors.
        let mut mixed = vec![10, 4, 0, 1, 2, 0];
        mixed.extend_from_slice(&[ID_CORE_SENSORS, 15]);
        mixed.extend_from_slice(&sample().to_bytes());
        mixed.extend_from_slice(&[99, 0]);
        let got = Feedback::decode(&mixed).unwrap();
        assert_eq!(got.core, Some(sample()));
        assert_eq!(got.skipped, vec![10, 99]);
        assert_eq!(got.inertia, None);
        let inertia = fb.inertia.unwrap();
        assert!((inertia.angle_rad() + core::f32::consts::FRAC_PI_2).abs() < 1e-6);
    }

    #[test]
    fn malformed_feedback_gets_typed_errors() {
        assert_eq!(
            Feedback::decode(&[ID_CORE_SENSORS, 2, 0, 0]),
            Err(FeedbackError::BadLength {
                id: 1,
                len: 2,
                expected: 15
            })
        );
        assert_eq!(
            Feedback::decode(&[7, 0, 4, 9, 0]),
            Err(FeedbackError::Truncated { id: 4, offset: 2 })
        );
    }
}
