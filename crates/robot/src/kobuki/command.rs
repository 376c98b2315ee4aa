//! Commands from the host to the Kobuki base (KOBUKI.md "Commands"): BaseControl (drive),
//! Sound, SoundSequence, RequestExtra and SetDigitalOut, each a sub-payload of a frame.
//!
//! The policy thinks in [`Twist`]s (SPEC section 1); the base wants a speed in mm/s and a turn
//! radius in mm. [`BaseControl::from_twist`] is that mapping (KOBUKI.md, after kobuki_core's
//! `DiffDrive::velocityCommands`), and [`BaseControl::to_twist`] is its inverse, which an
//! emulator needs to turn what the host sent back into motion.

use core::fmt;

use mdrl_core::Twist;

use super::frame::{PayloadBuilder, PayloadTooLong, SubPayload, sub_payloads};

/// Distance between the two wheels' contact points, metres (KOBUKI.md, SPEC section 1).
pub const WHEEL_SEPARATION_M: f32 = 0.230;

/// Sub-payload id of [`Command::BaseControl`].
pub const ID_BASE_CONTROL: u8 = 1;
/// Sub-payload id of [`Command::Sound`].
pub const ID_SOUND: u8 = 3;
/// Sub-payload id of [`Command::SoundSequence`].
pub const ID_SOUND_SEQUENCE: u8 = 4;
/// Sub-payload id of [`Command::RequestExtra`].
pub const ID_REQUEST_EXTRA: u8 = 9;
/// Sub-payload id of [`Command::SetDigitalOut`].
pub const ID_SET_DIGITAL_OUT: u8 = 12;

/// Below this, a speed or turn rate counts as zero (KOBUKI.md: 1e-4).
const EPSILON: f64 = 1e-4;

/// How fast the base may be asked to go. A twist beyond either limit is scaled down as a
/// whole, so the robot follows the same arc, only slower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseLimits {
    /// Fastest forward or backward speed, m/s (the Kobuki's rated 0.7 m/s).
    pub max_linear_m_s: f32,
    /// Fastest turn rate, rad/s (the Kobuki's rated 180°/s).
    pub max_angular_rad_s: f32,
}

impl Default for BaseLimits {
    fn default() -> Self {
        Self {
            max_linear_m_s: 0.7,
            max_angular_rad_s: core::f32::consts::PI,
        }
    }
}

impl BaseLimits {
    /// `twist` scaled down (both parts by the same factor) to fit these limits; a twist with a
    /// part that is not a finite number becomes [`Twist::STOP`].
    pub fn clamp(&self, twist: Twist) -> Twist {
        if !(twist.linear.is_finite() && twist.angular.is_finite()) {
            return Twist::STOP;
        }
        let mut scale = 1.0f32;
        if twist.linear.abs() > self.max_linear_m_s {
            scale = scale.min(self.max_linear_m_s / twist.linear.abs());
        }
        if twist.angular.abs() > self.max_angular_rad_s {
            scale = scale.min(self.max_angular_rad_s / twist.angular.abs());
        }
        Twist::new(twist.linear * scale, twist.angular * scale)
    }
}

/// The drive command (id 1): `speed` mm/s and turn `radius` mm, as the base reads them.
///
/// Radius 0 means straight; radius 1 means turn in place, with `speed` the speed of each wheel
/// (positive turns counter-clockwise); otherwise the base drives an arc of `radius` (positive
/// to the left) with `speed` the speed of the outer wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BaseControl {
    /// mm/s.
    pub speed_mm_s: i16,
    /// mm; 0 straight, 1 turn in place.
    pub radius_mm: i16,
}

impl BaseControl {
    /// Standing still.
    pub const STOP: BaseControl = BaseControl {
        speed_mm_s: 0,
        radius_mm: 0,
    };

    /// The command for `twist` within the Kobuki's rated [`BaseLimits`].
    pub fn from_twist(twist: Twist) -> Self {
        Self::from_twist_within(twist, &BaseLimits::default())
    }

    /// The command for `twist` (KOBUKI.md's three cases), after scaling it into `limits`.
    ///
    /// Values are rounded to the nearest mm (kobuki_core truncates; rounding keeps the golden
    /// vector exact under f32 arithmetic). An arc too wide for an i16 radius (over 32.767 m)
    /// keeps its forward speed and gets the widest radius, the turn rate giving way.
    pub fn from_twist_within(twist: Twist, limits: &BaseLimits) -> Self {
        let twist = limits.clamp(twist);
        let linear = twist.linear as f64;
        let angular = twist.angular as f64;
        let half_base_mm = 1000.0 * WHEEL_SEPARATION_M as f64 / 2.0;
        if angular.abs() < EPSILON {
            return Self {
                speed_mm_s: to_i16(1000.0 * linear),
                radius_mm: 0,
            };
        }
        let radius = 1000.0 * linear / angular;
        if linear.abs() < EPSILON || radius.abs() <= 1.0 {
            return Self {
                speed_mm_s: to_i16(half_base_mm * angular),
                radius_mm: 1,
            };
        }
        let radius = radius.clamp(-(i16::MAX as f64), i16::MAX as f64);
        // KOBUKI.md: speed = (radius ± b/2) · angular; written through linear = radius ·
        // angular so that a clamped radius keeps the forward speed.
        let outer = if radius > 0.0 {
            radius + half_base_mm
        } else {
            radius - half_base_mm
        };
        Self {
            speed_mm_s: to_i16(1000.0 * linear * outer / radius),
            radius_mm: to_i16(radius),
        }
    }

    /// The twist the base drives for this command: the inverse of
    /// [`BaseControl::from_twist`], up to rounding.
    pub fn to_twist(&self) -> Twist {
        let speed = self.speed_mm_s as f64;
        let half_base_mm = 1000.0 * WHEEL_SEPARATION_M as f64 / 2.0;
        match self.radius_mm {
            0 => Twist::new((speed / 1000.0) as f32, 0.0),
            1 | -1 => Twist::new(0.0, (speed / half_base_mm) as f32),
            r => {
                let r = r as f64;
                let outer = if r > 0.0 {
                    r + half_base_mm
                } else {
                    r - half_base_mm
                };
                let angular = speed / outer;
                Twist::new((angular * r / 1000.0) as f32, angular as f32)
            }
        }
    }

    /// The four data bytes: speed then radius, little-endian.
    pub fn to_bytes(&self) -> [u8; 4] {
        let s = self.speed_mm_s.to_le_bytes();
        let r = self.radius_mm.to_le_bytes();
        [s[0], s[1], r[0], r[1]]
    }
}

fn to_i16(value: f64) -> i16 {
    // `as` saturates at the i16 limits and maps NaN to 0.
    value.round() as i16
}

/// The base's built-in tunes (id 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum SoundSequence {
    /// Power on.
    On = 0,
    /// Power off.
    Off = 1,
    /// Recharge: a robot stopping for a low battery signals with this (SPEC section 10).
    Recharge = 2,
    /// A button press.
    Button = 3,
    /// An error.
    Error = 4,
    /// Cleaning start.
    CleaningStart = 5,
    /// Cleaning end.
    CleaningEnd = 6,
}

impl SoundSequence {
    /// The sequence with wire value `value`, if there is one.
    pub fn from_u8(value: u8) -> Option<Self> {
        Some(match value {
            0 => Self::On,
            1 => Self::Off,
            2 => Self::Recharge,
            3 => Self::Button,
            4 => Self::Error,
            5 => Self::CleaningStart,
            6 => Self::CleaningEnd,
            _ => return None,
        })
    }
}

/// The base's buzzer period unit: the note field is `1 / (frequency · 2.75 µs)` (Kobuki
/// protocol notes; not in KOBUKI.md's table).
const SOUND_PERIOD_UNIT_S: f64 = 0.000_002_75;

/// One command to the base; several can share a frame ([`encode_commands`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Drive (id 1).
    BaseControl(BaseControl),
    /// Play one tone (id 3).
    Sound {
        /// The tone's period in 2.75 µs units; see [`Command::tone`].
        note: u16,
        /// How long, in ms.
        duration_ms: u8,
    },
    /// Play a built-in tune (id 4).
    SoundSequence(SoundSequence),
    /// Ask for hardware version, firmware version or unique id packets (id 9; flags as in the
    /// Kobuki protocol: 0x01 hardware, 0x02 firmware, 0x08 unique id).
    RequestExtra(u16),
    /// Set the digital outputs (id 12).
    SetDigitalOut(u16),
}

impl Command {
    /// A tone of `frequency_hz` for `duration_ms`; frequencies the field cannot hold saturate.
    pub fn tone(frequency_hz: f32, duration_ms: u8) -> Self {
        let note = 1.0 / (frequency_hz as f64 * SOUND_PERIOD_UNIT_S);
        let note = if note.is_finite() {
            note.round().clamp(0.0, u16::MAX as f64) as u16
        } else {
            0
        };
        Command::Sound { note, duration_ms }
    }

    /// The sub-payload id.
    pub fn id(&self) -> u8 {
        match self {
            Command::BaseControl(_) => ID_BASE_CONTROL,
            Command::Sound { .. } => ID_SOUND,
            Command::SoundSequence(_) => ID_SOUND_SEQUENCE,
            Command::RequestExtra(_) => ID_REQUEST_EXTRA,
            Command::SetDigitalOut(_) => ID_SET_DIGITAL_OUT,
        }
    }

    /// The sub-payload's data bytes.
    pub fn data(&self) -> Vec<u8> {
        match *self {
            Command::BaseControl(b) => b.to_bytes().to_vec(),
            Command::Sound { note, duration_ms } => {
                let n = note.to_le_bytes();
                vec![n[0], n[1], duration_ms]
            }
            Command::SoundSequence(s) => vec![s as u8],
            Command::RequestExtra(v) | Command::SetDigitalOut(v) => v.to_le_bytes().to_vec(),
        }
    }

    /// This command alone in a frame, ready to write to the port.
    pub fn frame(&self) -> Vec<u8> {
        let mut builder = PayloadBuilder::new();
        builder
            .push(self.id(), &self.data())
            .expect("one command fits a frame");
        builder.frame()
    }

    /// Reads one command from a sub-payload, as the base (or an emulator of it) does.
    pub fn decode(sub: SubPayload<'_>) -> Result<Self, CommandError> {
        let SubPayload { id, data } = sub;
        let want = match id {
            ID_BASE_CONTROL => 4,
            ID_SOUND => 3,
            ID_SOUND_SEQUENCE => 1,
            ID_REQUEST_EXTRA | ID_SET_DIGITAL_OUT => 2,
            _ => return Err(CommandError::UnknownId { id }),
        };
        if data.len() != want {
            return Err(CommandError::BadLength {
                id,
                len: data.len(),
                expected: want,
            });
        }
        let u16_at = |i: usize| u16::from_le_bytes([data[i], data[i + 1]]);
        Ok(match id {
            ID_BASE_CONTROL => Command::BaseControl(BaseControl {
                speed_mm_s: u16_at(0) as i16,
                radius_mm: u16_at(2) as i16,
            }),
            ID_SOUND => Command::Sound {
                note: u16_at(0),
                duration_ms: data[2],
            },
            ID_SOUND_SEQUENCE => Command::SoundSequence(
                SoundSequence::from_u8(data[0])
                    .ok_or(CommandError::BadValue { id, value: data[0] })?,
            ),
            ID_REQUEST_EXTRA => Command::RequestExtra(u16_at(0)),
            _ => Command::SetDigitalOut(u16_at(0)),
        })
    }
}

/// Several commands in one frame.
pub fn encode_commands(commands: &[Command]) -> Result<Vec<u8>, PayloadTooLong> {
    let mut builder = PayloadBuilder::new();
    for c in commands {
        builder.push(c.id(), &c.data())?;
    }
    Ok(builder.frame())
}

/// Every command in a frame's payload, in order, each decoded or refused on its own.
pub fn decode_commands(payload: &[u8]) -> Vec<Result<Command, CommandError>> {
    sub_payloads(payload)
        .map(|sub| match sub {
            Ok(sub) => Command::decode(sub),
            Err(t) => Err(CommandError::Truncated { id: t.id }),
        })
        .collect()
}

/// A sub-payload that is not a command this crate knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandError {
    /// No command has this id.
    UnknownId {
        /// The id.
        id: u8,
    },
    /// The command's data has the wrong length.
    BadLength {
        /// The command id.
        id: u8,
        /// Its data length.
        len: usize,
        /// The length that command has.
        expected: usize,
    },
    /// A field holds a value the command does not define.
    BadValue {
        /// The command id.
        id: u8,
        /// The value.
        value: u8,
    },
    /// The sub-payload runs past the end of the payload.
    Truncated {
        /// The command id.
        id: u8,
    },
}

impl fmt::Display for CommandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CommandError::UnknownId { id } => write!(f, "unknown Kobuki command id {id}"),
            CommandError::BadLength { id, len, expected } => write!(
                f,
                "Kobuki command {id} has {len} data bytes, expected {expected}"
            ),
            CommandError::BadValue { id, value } => {
                write!(f, "Kobuki command {id} has undefined value {value}")
            }
            CommandError::Truncated { id } => {
                write!(f, "Kobuki command {id} runs past the end of its frame")
            }
        }
    }
}

impl std::error::Error for CommandError {}

#[cfg(test)]
mod tests {
    use super::*;

    fn bc(speed_mm_s: i16, radius_mm: i16) -> BaseControl {
        BaseControl {
            speed_mm_s,
            radius_mm,
        }
    }

    #[test]
    fn golden_base_control_bytes_from_the_twist_of_speed_100_radius_minus_100() {
        // radius −100 mm = 1000 · v / ω and speed 100 = (radius − 115) · ω, so ω = −100 / 215
        // rad/s (clockwise) and v = 0.1 · 100 / 215 m/s: a gentle right turn.
        let angular = -100.0f32 / 215.0;
        let twist = Twist::new(-0.1 * angular, angular);
        let cmd = BaseControl::from_twist(twist);
        assert_eq!(cmd, bc(100, -100));
        assert_eq!(
            Command::BaseControl(cmd).frame(),
            [0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x9C, 0xFF, 0x04]
        );
    }

    #[test]
    fn straight_twist_has_radius_zero_and_speed_in_mm_s() {
        assert_eq!(BaseControl::from_twist(Twist::new(0.25, 0.0)), bc(250, 0));
        assert_eq!(BaseControl::from_twist(Twist::new(-0.1, 5e-5)), bc(-100, 0));
        assert_eq!(BaseControl::from_twist(Twist::STOP), BaseControl::STOP);
    }

    #[test]
    fn pure_rotation_has_radius_one_and_wheel_speed() {
        // SPEC's Left action: 0 m/s, +1 rad/s → each wheel at 0.115 m/s.
        assert_eq!(BaseControl::from_twist(Twist::new(0.0, 1.0)), bc(115, 1));
        assert_eq!(BaseControl::from_twist(Twist::new(0.0, -1.0)), bc(-115, 1));
        // A radius within ±1 mm counts as turning in place too.
        assert_eq!(BaseControl::from_twist(Twist::new(0.0005, 1.0)), bc(115, 1));
    }

    #[test]
    fn arc_uses_the_outer_wheel_speed() {
        // 0.3 m/s at 1.5 rad/s: radius 200 mm to the left, outer wheel (200 + 115) · 1.5.
        assert_eq!(BaseControl::from_twist(Twist::new(0.3, 1.5)), bc(473, 200));
        // Backwards while turning right: radius +200 again (v and ω both negative).
        assert_eq!(
            BaseControl::from_twist(Twist::new(-0.3, -1.5)),
            bc(-473, 200)
        );
        assert_eq!(
            BaseControl::from_twist(Twist::new(0.2, -0.5)),
            bc(258, -400)
        );
    }

    #[test]
    fn twists_beyond_the_limits_are_scaled_onto_the_same_arc() {
        let cmd = BaseControl::from_twist(Twist::new(1.4, 1.0));
        assert_eq!(cmd.radius_mm, 1400, "the arc is kept");
        let t = cmd.to_twist();
        assert!((t.linear - 0.7).abs() < 1e-3, "linear capped at 0.7: {t:?}");
        let spin = BaseControl::from_twist(Twist::new(0.0, 10.0));
        assert_eq!(spin, bc(361, 1), "115 mm · π rad/s");
        assert_eq!(
            BaseControl::from_twist(Twist::new(f32::NAN, 1.0)),
            BaseControl::STOP
        );
    }

    #[test]
    fn an_arc_wider_than_an_i16_radius_keeps_its_forward_speed() {
        let cmd = BaseControl::from_twist(Twist::new(0.5, 0.0002));
        assert_eq!(cmd.radius_mm, i16::MAX);
        assert!((cmd.speed_mm_s - 502).abs() <= 1, "{cmd:?}");
    }

    #[test]
    fn to_twist_inverts_from_twist() {
        for twist in [
            Twist::new(0.25, 0.0),
            Twist::new(0.0, 1.0),
            Twist::new(0.0, -1.2),
            Twist::new(0.3, 1.5),
            Twist::new(0.2, -0.5),
            Twist::new(-0.15, 0.4),
        ] {
            let back = BaseControl::from_twist(twist).to_twist();
            assert!(
                (back.linear - twist.linear).abs() < 3e-3
                    && (back.angular - twist.angular).abs() < 1e-2,
                "{twist:?} came back as {back:?}"
            );
        }
    }

    #[test]
    fn sound_commands_encode_and_decode() {
        let tone = Command::tone(440.0, 100);
        assert_eq!(
            tone,
            Command::Sound {
                note: 826,
                duration_ms: 100
            }
        );
        let frame = encode_commands(&[
            tone,
            Command::SoundSequence(SoundSequence::Recharge),
            Command::BaseControl(bc(-5, 300)),
            Command::RequestExtra(0x0B),
            Command::SetDigitalOut(0x00F0),
        ])
        .unwrap();
        assert_eq!(&frame[3..8], &[3, 3, 0x3A, 0x03, 100]);
        assert_eq!(&frame[8..11], &[4, 1, 2]);
        let payload = &frame[3..frame.len() - 1];
        let decoded: Vec<_> = decode_commands(payload)
            .into_iter()
            .map(Result::unwrap)
            .collect();
        assert_eq!(decoded[0], tone);
        assert_eq!(decoded[1], Command::SoundSequence(SoundSequence::Recharge));
        assert_eq!(decoded[2], Command::BaseControl(bc(-5, 300)));
        assert_eq!(decoded[3], Command::RequestExtra(0x0B));
        assert_eq!(decoded[4], Command::SetDigitalOut(0x00F0));
    }

    #[test]
    fn bad_commands_get_typed_errors() {
        assert_eq!(
            decode_commands(&[2, 0, 1, 3, 0, 0, 0, 4, 1, 9, 3, 7]),
            vec![
                Err(CommandError::UnknownId { id: 2 }),
                Err(CommandError::BadLength {
                    id: 1,
                    len: 3,
                    expected: 4
                }),
                Err(CommandError::BadValue { id: 4, value: 9 }),
                Err(CommandError::Truncated { id: 3 }),
            ]
        );
    }
}
