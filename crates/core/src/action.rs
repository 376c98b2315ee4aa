//! The two action spaces and their velocity commands (SPEC section 1).

use serde::{Deserialize, Serialize};

use crate::config::ActionConfig;
use crate::kinematics::Twist;

/// The discrete actions of the DQN, in the order of its three Q outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiscreteAction {
    /// Turn counter-clockwise in place.
    Left = 0,
    /// Turn clockwise in place.
    Right = 1,
    /// Drive straight ahead.
    Forward = 2,
}

impl DiscreteAction {
    /// Every action, in Q-output order.
    pub const ALL: [DiscreteAction; 3] = [Self::Left, Self::Right, Self::Forward];

    /// The index of this action's Q output.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The action of Q output `index`, if there is one.
    pub fn from_index(index: usize) -> Option<Self> {
        Self::ALL.get(index).copied()
    }

    /// Whether this action turns (paper eq. 6: `A_turning`).
    pub fn is_turning(self) -> bool {
        matches!(self, Self::Left | Self::Right)
    }

    /// The turn the other way (Left for Right and Right for Left); Forward has none.
    pub fn opposite_turn(self) -> Option<Self> {
        match self {
            Self::Left => Some(Self::Right),
            Self::Right => Some(Self::Left),
            Self::Forward => None,
        }
    }

    /// The velocity command: Forward drives at `forward_speed_mps`, Left and Right turn in
    /// place at ±`turn_rate_radps`.
    pub fn to_twist(self, config: &ActionConfig) -> Twist {
        match self {
            Self::Left => Twist::new(0.0, config.turn_rate_radps),
            Self::Right => Twist::new(0.0, -config.turn_rate_radps),
            Self::Forward => Twist::new(config.forward_speed_mps, 0.0),
        }
    }
}

/// The continuous action of the DDPG actor: how hard to turn and how much gas to give.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContinuousAction {
    /// Turn command in [−1, 1], counter-clockwise positive.
    pub turn: f32,
    /// Forward command in [0, 1].
    pub gas: f32,
}

impl ContinuousAction {
    /// An action with each component clipped to its range (NaN becomes 0).
    pub fn new(turn: f32, gas: f32) -> Self {
        let clip = |v: f32, lo: f32, hi: f32| if v.is_nan() { 0.0 } else { v.clamp(lo, hi) };
        Self {
            turn: clip(turn, -1.0, 1.0),
            gas: clip(gas, 0.0, 1.0),
        }
    }

    /// linear = gas · `max_linear_mps`, angular = turn · `max_angular_radps`.
    pub fn to_twist(self, config: &ActionConfig) -> Twist {
        Twist::new(
            self.gas * config.max_linear_mps,
            self.turn * config.max_angular_radps,
        )
    }

    /// Whether the step mostly turns rather than drives: the turn command outweighs the gas.
    /// Used for the turning-fraction metric, which exposes a policy that spins in place.
    pub fn is_turning(self) -> bool {
        self.turn.abs() > self.gas
    }
}

/// An action of either space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// A DQN action.
    Discrete(DiscreteAction),
    /// A DDPG action.
    Continuous(ContinuousAction),
}

impl Action {
    /// The velocity command for this action.
    pub fn to_twist(self, config: &ActionConfig) -> Twist {
        match self {
            Self::Discrete(a) => a.to_twist(config),
            Self::Continuous(a) => a.to_twist(config),
        }
    }

    /// Whether this action counts as a turning step.
    pub fn is_turning(self) -> bool {
        match self {
            Self::Discrete(a) => a.is_turning(),
            Self::Continuous(a) => a.is_turning(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_actions_map_to_spec_twists() {
        let config = ActionConfig::default();
        assert_eq!(
            DiscreteAction::Forward.to_twist(&config),
            Twist::new(0.25, 0.0)
        );
        assert_eq!(DiscreteAction::Left.to_twist(&config), Twist::new(0.0, 1.0));
        assert_eq!(
            DiscreteAction::Right.to_twist(&config),
            Twist::new(0.0, -1.0)
        );
        for action in DiscreteAction::ALL {
            assert_eq!(DiscreteAction::from_index(action.index()), Some(action));
        }
        assert_eq!(DiscreteAction::from_index(3), None);
    }

    #[test]
    fn continuous_actions_are_clipped_then_scaled() {
        let config = ActionConfig::default();
        let action = ContinuousAction::new(-2.0, 0.5);
        assert_eq!(
            action,
            ContinuousAction {
                turn: -1.0,
                gas: 0.5
            }
        );
        let twist = action.to_twist(&config);
        assert!((twist.linear - 0.15).abs() < 1e-6 && (twist.angular + 1.5).abs() < 1e-6);
        assert_eq!(
            ContinuousAction::new(f32::NAN, -1.0),
            ContinuousAction {
                turn: 0.0,
                gas: 0.0
            }
        );
    }
}
