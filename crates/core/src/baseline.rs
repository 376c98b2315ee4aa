//! Hand-written policies to compare learnt ones against, and to drive the simulator before
//! anything is trained: uniform random actions, always forward, a reactive wanderer, and a
//! frontier explorer with a memory and a search (`crate::frontier_explorer`).

use serde::{Deserialize, Serialize};

use crate::action::DiscreteAction;
use crate::frontier_explorer::FrontierExplorer;
use crate::kinematics::Pose;
use crate::rng::Rng;
use crate::sensors::{RANGE_CENTRE, RANGE_LEFT, RANGE_RIGHT, RawSensors};

/// A policy that needs no learning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BaselinePolicy {
    /// Each step a uniformly random discrete action.
    Random,
    /// Always Forward: shows how far driving blind gets, and how often it collides.
    Forward,
    /// Forward until an IR sensor reads near or a move collides, then turn towards the side
    /// with more room for a few steps: a reactive explorer with no memory.
    Wander,
    /// Steers along the shortest path over the floor it has seen to the seen floor it can
    /// reach soonest and has not covered, holding back Forward where an IR reading, a bumper or
    /// a blocked move says it would hit something: classical frontier-based exploration on
    /// odometry, the camera and the IR (`crate::frontier_explorer`).
    Frontier,
}

impl BaselinePolicy {
    /// Every baseline, for listings and help.
    pub const ALL: [BaselinePolicy; 4] =
        [Self::Random, Self::Forward, Self::Wander, Self::Frontier];

    /// The policy's name as used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Random => "random",
            Self::Forward => "forward",
            Self::Wander => "wander",
            Self::Frontier => "frontier",
        }
    }

    /// Every baseline's name, comma-separated, for help and errors.
    pub fn names() -> String {
        let names: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
        names.join(", ")
    }

    /// The policy called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// A running baseline with the little state the wanderer keeps between steps.
#[derive(Debug, Clone)]
pub struct BaselineAgent {
    /// The policy, and the frontier explorer's memory where it is `frontier`.
    kind: Kind,
    rng: Rng,
    turn: Option<(DiscreteAction, u32)>,
}

/// What a [`BaselineAgent`] drives with: only the frontier explorer keeps a memory of its own.
#[derive(Debug, Clone)]
enum Kind {
    Random,
    Forward,
    Wander,
    Frontier(Box<FrontierExplorer>),
}

/// Range below which the wanderer turns away, metres.
const WANDER_NEAR_M: f32 = 0.45;

impl BaselineAgent {
    /// A `policy` drawing its random choices from `seed`.
    pub fn new(policy: BaselinePolicy, seed: u64) -> Self {
        let kind = match policy {
            BaselinePolicy::Random => Kind::Random,
            BaselinePolicy::Forward => Kind::Forward,
            BaselinePolicy::Wander => Kind::Wander,
            BaselinePolicy::Frontier => Kind::Frontier(Box::new(FrontierExplorer::new(seed))),
        };
        Self {
            kind,
            rng: Rng::new(seed),
            turn: None,
        }
    }

    /// The next action given the latest raw readings, the odometry pose and whether the last
    /// move collided. Only `frontier` uses the pose and the depth image; the others act on the
    /// ranges alone.
    pub fn act(&mut self, sensors: &RawSensors, pose: Pose, collided: bool) -> DiscreteAction {
        match &mut self.kind {
            Kind::Random => DiscreteAction::ALL[self.rng.below(3) as usize],
            Kind::Forward => DiscreteAction::Forward,
            Kind::Wander => self.wander(sensors.ranges, collided),
            Kind::Frontier(explorer) => explorer.act(sensors, pose, collided),
        }
    }

    fn wander(&mut self, ranges: [f32; 3], collided: bool) -> DiscreteAction {
        if let Some((action, left)) = self.turn {
            self.turn = (left > 1).then_some((action, left - 1));
            return action;
        }
        let nearest = ranges[RANGE_LEFT]
            .min(ranges[RANGE_CENTRE])
            .min(ranges[RANGE_RIGHT]);
        let exploring_turn = self.rng.below(40) == 0;
        if collided || nearest < WANDER_NEAR_M || exploring_turn {
            let action = if ranges[RANGE_LEFT] >= ranges[RANGE_RIGHT] {
                DiscreteAction::Left
            } else {
                DiscreteAction::Right
            };
            // 1.0 rad/s for 0.2 s is 11.5° a step: 2 to 9 steps turn 23° to 103°.
            let steps = 2 + self.rng.below(8);
            self.turn = Some((action, steps - 1));
            action
        } else {
            DiscreteAction::Forward
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn act(agent: &mut BaselineAgent, ranges: [f32; 3], collided: bool) -> DiscreteAction {
        agent.act(&RawSensors::blank(ranges), Pose::default(), collided)
    }

    #[test]
    fn wanderer_turns_towards_the_open_side_when_near() {
        let mut agent = BaselineAgent::new(BaselinePolicy::Wander, 1);
        let first = act(&mut agent, [1.5, 0.3, 0.4], false);
        assert_eq!(first, DiscreteAction::Left, "more room on the left");
        let mut agent = BaselineAgent::new(BaselinePolicy::Wander, 1);
        assert_eq!(
            act(&mut agent, [0.2, 0.3, 1.9], true),
            DiscreteAction::Right
        );
        assert_eq!(
            act(&mut agent, [2.0, 2.0, 2.0], false),
            DiscreteAction::Right,
            "keeps turning"
        );
    }

    #[test]
    fn names_round_trip() {
        for policy in BaselinePolicy::ALL {
            assert_eq!(BaselinePolicy::from_name(policy.name()), Some(policy));
        }
        assert_eq!(BaselinePolicy::from_name("spin"), None);
        assert_eq!(BaselinePolicy::names(), "random, forward, wander, frontier");
    }
}
