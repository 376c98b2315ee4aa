//! The paper's "software-based solution" to a flat battery (section 4, SPEC section 10): below
//! a threshold the robot stops, saves its learning state, signals and waits; once the charger
//! reports the battery charged, or the voltage is back above a higher resume threshold, it
//! carries on where it was.
//!
//! [`BatteryGuard`] is only the decision, pure over the core sensors and injected times; the
//! control loop does the stopping, saving and signalling. A voltage dip under load (the motors
//! starting) must not stop a run, so the voltage has to stay low for a hold time first; the gap
//! between the two thresholds keeps a battery that recovers a little once the motors stop from
//! resuming at once.

use std::time::Duration;

use crate::kobuki::feedback::{BATTERY_LOW_V, CoreSensors};

/// When to pause and when to resume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryPolicy {
    /// Pause below this voltage, volts (14.0: the Kobuki's "low", KOBUKI.md).
    pub low_v: f32,
    /// Resume at or above this voltage, volts (15.5), or as soon as the charger says charged.
    pub resume_v: f32,
    /// How long the voltage must stay below `low_v` before the robot pauses (1 s).
    pub hold: Duration,
}

impl Default for BatteryPolicy {
    fn default() -> Self {
        Self {
            low_v: BATTERY_LOW_V,
            resume_v: 15.5,
            hold: Duration::from_secs(1),
        }
    }
}

impl BatteryPolicy {
    /// Checks that the thresholds can work: positive, and resuming above pausing.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.low_v.is_finite() && self.low_v > 0.0) {
            return Err(format!(
                "the low threshold must be positive, got {}",
                self.low_v
            ));
        }
        if !(self.resume_v.is_finite() && self.resume_v > self.low_v) {
            return Err(format!(
                "the resume threshold ({} V) must be above the low threshold ({} V)",
                self.resume_v, self.low_v
            ));
        }
        Ok(())
    }
}

/// What the control loop must do now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BatteryEvent {
    /// Nothing changes.
    None,
    /// Stop, checkpoint, signal and wait: the battery is low.
    Pause {
        /// The voltage read.
        volts: f32,
    },
    /// Carry on.
    Resume {
        /// The voltage read.
        volts: f32,
        /// Whether the charger reported the battery charged (otherwise the voltage reached the
        /// resume threshold).
        charged: bool,
    },
}

/// The battery policy's state.
#[derive(Debug, Clone)]
pub struct BatteryGuard {
    policy: BatteryPolicy,
    paused: bool,
    low_since: Option<Duration>,
}

impl BatteryGuard {
    /// A guard of `policy`, running.
    pub fn new(policy: BatteryPolicy) -> Self {
        Self {
            policy,
            paused: false,
            low_since: None,
        }
    }

    /// Whether the robot is waiting for a charge.
    pub fn is_paused(&self) -> bool {
        self.paused
    }

    /// Reads the core sensors at `now` (any fixed origin).
    pub fn update(&mut self, now: Duration, core: &CoreSensors) -> BatteryEvent {
        let volts = core.battery_volts();
        if self.paused {
            let charged = core.charger.is_charged();
            if charged || volts >= self.policy.resume_v {
                self.paused = false;
                self.low_since = None;
                return BatteryEvent::Resume { volts, charged };
            }
            return BatteryEvent::None;
        }
        if volts >= self.policy.low_v {
            self.low_since = None;
            return BatteryEvent::None;
        }
        let since = *self.low_since.get_or_insert(now);
        if now.saturating_sub(since) >= self.policy.hold {
            self.paused = true;
            BatteryEvent::Pause { volts }
        } else {
            BatteryEvent::None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kobuki::feedback::Charger;

    fn core(decivolts: u8, charger: u8) -> CoreSensors {
        CoreSensors {
            battery_decivolts: decivolts,
            charger: Charger(charger),
            ..CoreSensors::default()
        }
    }

    #[test]
    fn a_short_dip_does_not_pause_but_a_lasting_low_does() {
        let mut guard = BatteryGuard::new(BatteryPolicy::default());
        let ms = Duration::from_millis;
        assert_eq!(guard.update(ms(0), &core(139, 0)), BatteryEvent::None);
        assert_eq!(guard.update(ms(600), &core(141, 0)), BatteryEvent::None);
        assert_eq!(guard.update(ms(1200), &core(139, 0)), BatteryEvent::None);
        assert_eq!(
            guard.update(ms(2000), &core(139, 0)),
            BatteryEvent::None,
            "the hold restarts after the voltage came back"
        );
        assert_eq!(
            guard.update(ms(2200), &core(139, 0)),
            BatteryEvent::Pause { volts: 13.9 }
        );
        assert!(guard.is_paused());
    }

    #[test]
    fn it_resumes_when_charged_or_above_the_resume_threshold_only() {
        let policy = BatteryPolicy {
            hold: Duration::ZERO,
            ..BatteryPolicy::default()
        };
        let mut guard = BatteryGuard::new(policy);
        let t = Duration::ZERO;
        assert!(matches!(
            guard.update(t, &core(135, 0)),
            BatteryEvent::Pause { .. }
        ));
        assert_eq!(
            guard.update(t, &core(145, Charger::CHARGING)),
            BatteryEvent::None,
            "above low but below resume, still charging"
        );
        assert_eq!(
            guard.update(t, &core(150, Charger::CHARGED | Charger::ADAPTER)),
            BatteryEvent::Resume {
                volts: 15.0,
                charged: true
            }
        );
        assert!(matches!(
            guard.update(t, &core(139, 0)),
            BatteryEvent::Pause { .. }
        ));
        assert_eq!(
            guard.update(t, &core(155, Charger::CHARGING)),
            BatteryEvent::Resume {
                volts: 15.5,
                charged: false
            }
        );
    }

    #[test]
    fn thresholds_must_leave_a_gap() {
        let bad = BatteryPolicy {
            low_v: 15.0,
            resume_v: 14.0,
            ..BatteryPolicy::default()
        };
        assert!(bad.validate().unwrap_err().contains("resume threshold"));
        assert!(BatteryPolicy::default().validate().is_ok());
    }
}
