//! A classical explorer to measure learnt policies against: frontier-based exploration
//! (Yamauchi 1997) on the robot's own odometry, camera and IR sensors, with a planner over the
//! floor it has seen. It is the `frontier` baseline (`mdrl sim --policy frontier`).
//!
//! `wander` has no memory, so it says how far reacting alone gets. A learnt policy that beats
//! it may still be far from what its sensors allow. This explorer keeps the memory the frontier
//! band and the novelty bonus keep (floor cells of 0.25 m: which the camera has shown open, which
//! the body has covered) and adds what no network here has, a search: the memory and the search
//! are `crate::frontier_planner`'s (the planner band shows the same plan to a network). Each
//! step the explorer takes in the sensors, then turns towards the planner's waypoint, 0.75 m
//! along the path to the frontier cell it can reach soonest, or drives Forward when it faces
//! it, unless a Forward move would run into something (a bumper, a blocked move, an IR reading
//! under 0.3 m): then the floor ahead is closed to the plan, the target given up, and it turns
//! towards the side with more room.
//!
//! So it never steers at new floor behind a wall, as a straight-line distance would. It needs no
//! more than the real robot has. It is deliberately simple (no obstacle inflation, no path
//! smoothing, no tuning on the evaluation worlds): a yardstick of what memory and search give on
//! these sensors, not a tuned planner.

use crate::action::DiscreteAction;
use crate::frontier_planner::{ALIGNED_RAD, FrontierPlanner, bearing_to, forward_blocked};
use crate::kinematics::Pose;
use crate::rng::Rng;
use crate::sensors::{RANGE_LEFT, RANGE_RIGHT, RawSensors};

/// The explorer's memory and search (`crate::frontier_planner`) and its current turn.
#[derive(Debug, Clone)]
pub struct FrontierExplorer {
    rng: Rng,
    planner: FrontierPlanner,
    /// A turn in progress and the steps it has left.
    turn: Option<(DiscreteAction, u32)>,
}

impl FrontierExplorer {
    /// An explorer that has seen nothing, drawing its random turn lengths from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: Rng::new(seed),
            planner: FrontierPlanner::new(),
            turn: None,
        }
    }

    /// The next action, given the raw readings at odometry pose `pose` and whether the last
    /// move collided.
    pub fn act(&mut self, sensors: &RawSensors, pose: Pose, collided: bool) -> DiscreteAction {
        self.planner.remember(sensors, pose);
        // Every step counts towards giving the target up, turning ones included.
        self.planner.tick();
        if let Some((action, left)) = self.turn {
            self.turn = (left > 1).then_some((action, left - 1));
            return action;
        }
        let Some(waypoint) = self.planner.waypoint(pose) else {
            // Nothing seen to reach (the camera shows nothing open): turn to look around.
            return self.start_turn(DiscreteAction::Left, 4);
        };
        let bearing = bearing_to(waypoint, pose);
        if bearing.abs() <= ALIGNED_RAD {
            if !forward_blocked(sensors, collided) {
                return DiscreteAction::Forward;
            }
            // The plan runs into something the camera did not show (below its view, or
            // nearer than it reads): the floor just ahead is closed to the plan from now on,
            // and the body turns towards the side with more room. A round body turning in
            // place touches nothing new, so only a Forward move is ever held back.
            self.planner.abandon_ahead(pose);
            let ranges = sensors.ranges;
            let action = if ranges[RANGE_LEFT] >= ranges[RANGE_RIGHT] {
                DiscreteAction::Left
            } else {
                DiscreteAction::Right
            };
            let steps = 2 + self.rng.below(4);
            return self.start_turn(action, steps);
        }
        let action = if bearing > 0.0 {
            DiscreteAction::Left
        } else {
            DiscreteAction::Right
        };
        let steps = (bearing.abs() / self.planner.turn_per_step_rad())
            .round()
            .max(1.0) as u32;
        self.start_turn(action, steps)
    }

    /// Cells seen open so far.
    pub fn seen_cells(&self) -> usize {
        self.planner.seen_cells()
    }

    /// Cells reached so far.
    pub fn reached_cells(&self) -> usize {
        self.planner.reached_cells()
    }

    fn start_turn(&mut self, action: DiscreteAction, steps: u32) -> DiscreteAction {
        self.turn = (steps > 1).then_some((action, steps - 1));
        action
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{FRAME_HEIGHT, FRAME_WIDTH};
    use crate::frontier_planner::GIVE_UP_STEPS;
    use crate::frontier_planner::tests::open;

    #[test]
    fn drives_at_seen_floor_ahead() {
        let mut explorer = FrontierExplorer::new(1);
        let pose = Pose::new(0.125, 0.125, 0.0);
        assert_eq!(
            explorer.act(&open(3.0), pose, false),
            DiscreteAction::Forward
        );
        assert!(
            explorer.planner.seen_cells() > 20,
            "the camera's view is remembered"
        );
    }

    #[test]
    fn turns_back_towards_unreached_floor_it_saw() {
        let mut explorer = FrontierExplorer::new(1);
        // It sees 3 m of open floor heading east, then turns to face west, where the camera
        // shows a wall right in front (no floor seen that way).
        explorer.act(&open(3.0), Pose::new(0.125, 0.125, 0.0), false);
        explorer.turn = None;
        let wall = RawSensors {
            depth: vec![0.5; FRAME_WIDTH * FRAME_HEIGHT],
            ..open(0.5)
        };
        let facing_west = Pose::new(0.125, 0.125, std::f32::consts::PI);
        let action = explorer.act(&wall, facing_west, false);
        assert!(action.is_turning(), "turns back towards the seen floor");
        // It keeps turning until it faces east again: about π / 0.2 steps in all.
        let mut turns = 1;
        while explorer.turn.is_some() {
            assert_eq!(explorer.act(&wall, facing_west, false), action);
            turns += 1;
        }
        assert!((14..=17).contains(&turns), "turned {turns} steps");
    }

    #[test]
    fn holds_back_a_blocked_forward_move_and_turns_towards_the_open_side() {
        let mut explorer = FrontierExplorer::new(1);
        let pose = Pose::new(0.125, 0.125, 0.0);
        // Open floor ahead, so the plan says Forward; the last move was blocked, and there is
        // more room on the right.
        let mut sensors = open(3.0);
        sensors.ranges = [0.3, 0.4, 1.5];
        assert_eq!(explorer.act(&sensors, pose, true), DiscreteAction::Right);
        assert!(explorer.planner.target.is_none(), "the target is given up");
        assert!(
            explorer.planner.blocked.contains(&(1, 0)),
            "the floor ahead is closed to the plan"
        );
        explorer.turn = None;
        explorer.act(&open(3.0), pose, false);
        assert!(!explorer.planner.seen.contains(&(1, 0)), "and stays closed");
    }

    #[test]
    fn gives_up_a_target_it_cannot_reach() {
        let mut explorer = FrontierExplorer::new(1);
        let pose = Pose::new(0.125, 0.125, 0.0);
        explorer.act(&open(3.0), pose, false);
        let first = explorer.planner.target.expect("a target").0;
        // Held in place (pushed against nothing it can see), it pursues the same cell until
        // it gives it up and picks another.
        for _ in 0..=GIVE_UP_STEPS {
            explorer.turn = None;
            explorer.act(&open(3.0), pose, false);
        }
        assert!(explorer.planner.given_up.contains(&first));
        assert_ne!(explorer.planner.target.expect("another target").0, first);
    }
}
