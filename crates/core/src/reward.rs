//! The reward of paper eq. 6 (Algorithm 1, REWARD; SPEC section 5).

use crate::action::Action;
use crate::config::RewardConfig;
use crate::kinematics::{Pose, normalize_angle};

/// `R = (s_left + s_centre + s_right) + w (A_forward − A_turning)`, ranges scaled to [0, 1],
/// `w` the config's `motion_weight` (1 in the paper's reward).
///
/// Discrete: `A_forward` = 1 for Forward, `A_turning` = 1 for Left or Right. Continuous:
/// `A_forward` = gas and `A_turning` = `continuous_turn_penalty` × |turn|, 0 in the paper's
/// reward (SPEC section 5, decided). `collided` costs `collision_penalty`, which is 0 in the
/// paper's reward.
pub fn reward(ranges: [f32; 3], action: Action, collided: bool, config: &RewardConfig) -> f32 {
    let external: f32 = ranges
        .iter()
        .map(|r| (r / config.range_scale_m).clamp(0.0, 1.0))
        .sum();
    let (forward, turning) = match action {
        Action::Discrete(a) if a.is_turning() => (0.0, 1.0),
        Action::Discrete(_) => (1.0, 0.0),
        Action::Continuous(a) => (a.gas, config.continuous_turn_penalty * a.turn.abs()),
    };
    let penalty = if collided {
        config.collision_penalty
    } else {
        0.0
    };
    // Weighted term by term, so that at weight 1 the sum is the paper's, bit for bit.
    let w = config.motion_weight;
    external + w * forward - w * turning - penalty
}

/// The reversal penalty of a step that takes `action` after `previous`: the config's
/// `reversal_penalty` when a discrete turn follows the opposite turn, else 0 (our extension,
/// 0 in the paper's reward).
pub fn reversal_penalty(previous: Option<Action>, action: Action, config: &RewardConfig) -> f32 {
    use crate::action::DiscreteAction::{Left, Right};
    match (previous, action) {
        (Some(Action::Discrete(Left)), Action::Discrete(Right))
        | (Some(Action::Discrete(Right)), Action::Discrete(Left)) => config.reversal_penalty,
        _ => 0.0,
    }
}

/// The frontier progress reward of a step that took the body from `before_m` to `after_m`
/// metres of the nearest novel seen floor, both measured on the memory before the step
/// (`crate::frontier_band::nearest_novel_m`): `frontier_progress` × (`before_m` − `after_m`),
/// negative for a step away (our extension, 0 in the paper's reward). Under one memory the
/// payments of any closed path sum to 0, and the memory's own changes are never paid, so
/// driving back and forth earns nothing.
pub fn frontier_progress(before_m: f32, after_m: f32, config: &RewardConfig) -> f32 {
    config.frontier_progress * (before_m - after_m)
}

/// The planner heading reward of a step that took the body from `before` to `after`, when the
/// state it acted on showed the frontier planner's waypoint at `bearing` radians from the
/// heading at `before` (`crate::frontier_planner`): `planner_heading` × the step's displacement
/// along the waypoint's direction, metres, negative for a step away, 0 without a waypoint (our
/// extension, 0 in the paper's reward). A turn in place moves the body's centre by nothing and
/// earns nothing; a blocked move, by as little as it moved.
pub fn planner_heading(
    before: Pose,
    after: Pose,
    bearing: Option<f32>,
    config: &RewardConfig,
) -> f32 {
    let Some(bearing) = bearing else {
        return 0.0;
    };
    let (sin, cos) = (before.yaw + bearing).sin_cos();
    config.planner_heading * ((after.x - before.x) * cos + (after.y - before.y) * sin)
}

/// The planner turn reward of a step that took the body from `before` to `after`, when the
/// state it acted on showed the frontier planner's waypoint at `bearing` radians from the
/// heading at `before`: `planner_turn` × how much nearer to 0 the step's turn brought that
/// bearing, |bearing| − |bearing − Δyaw| (radians), negative for a turn away, 0 without a
/// waypoint or a turn (our extension, 0 in the paper's reward). The waypoint is taken where the
/// state showed it, so under one plan the turns of a closed loop sum to 0 and a change of plan
/// is never paid; no step earns more than `planner_turn` × |Δyaw|. The bearing's change from
/// the body's own move is left out: it is small at the waypoint's 0.75 m, and the heading
/// reward pays for the move.
pub fn planner_turn(before: Pose, after: Pose, bearing: Option<f32>, config: &RewardConfig) -> f32 {
    let Some(bearing) = bearing else {
        return 0.0;
    };
    let turned = normalize_angle(after.yaw - before.yaw);
    if config.planner_turn == 0.0 || turned == 0.0 {
        return 0.0;
    }
    config.planner_turn * (bearing.abs() - normalize_angle(bearing - turned).abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::{ContinuousAction, DiscreteAction};

    const RANGES: [f32; 3] = [0.5, 1.0, 2.0]; // scaled: 0.25 + 0.5 + 1.0 = 1.75

    #[test]
    fn discrete_rewards_match_hand_computed_values() {
        let config = RewardConfig::default();
        let r = |a| reward(RANGES, Action::Discrete(a), false, &config);
        assert!((r(DiscreteAction::Forward) - 2.75).abs() < 1e-6);
        assert!((r(DiscreteAction::Left) - 0.75).abs() < 1e-6);
        assert!((r(DiscreteAction::Right) - 0.75).abs() < 1e-6);
    }

    #[test]
    fn the_motion_weight_scales_only_the_forward_and_turning_terms() {
        let config = RewardConfig {
            motion_weight: 0.25,
            collision_penalty: 3.0,
            ..RewardConfig::default()
        };
        let r = |a, collided| reward(RANGES, Action::Discrete(a), collided, &config);
        // Ranges 1.75, then ± 0.25 for the motion, − 3 for a collision.
        assert!((r(DiscreteAction::Forward, false) - 2.0).abs() < 1e-6);
        assert!((r(DiscreteAction::Left, false) - 1.5).abs() < 1e-6);
        assert!((r(DiscreteAction::Forward, true) + 1.0).abs() < 1e-6);
        let gas = Action::Continuous(ContinuousAction {
            turn: 0.5,
            gas: 0.8,
        });
        let turning = RewardConfig {
            continuous_turn_penalty: 1.0,
            ..config.clone()
        };
        // 1.75 + 0.25 × (0.8 − 0.5).
        assert!((reward(RANGES, gas, false, &turning) - 1.825).abs() < 1e-6);
        let still = RewardConfig {
            motion_weight: 0.0,
            ..config
        };
        let r = |a| reward(RANGES, Action::Discrete(a), false, &still);
        assert_eq!(
            r(DiscreteAction::Left),
            r(DiscreteAction::Forward),
            "at 0 only the ranges and penalties count"
        );
    }

    #[test]
    fn only_a_turn_right_after_the_opposite_turn_pays_the_reversal_penalty() {
        use DiscreteAction::{Forward, Left, Right};
        let config = RewardConfig {
            reversal_penalty: 2.0,
            ..RewardConfig::default()
        };
        let d = Action::Discrete;
        assert_eq!(reversal_penalty(Some(d(Left)), d(Right), &config), 2.0);
        assert_eq!(reversal_penalty(Some(d(Right)), d(Left), &config), 2.0);
        assert_eq!(reversal_penalty(Some(d(Left)), d(Left), &config), 0.0);
        assert_eq!(reversal_penalty(Some(d(Forward)), d(Right), &config), 0.0);
        assert_eq!(reversal_penalty(None, d(Right), &config), 0.0);
        let paper = RewardConfig::default();
        assert_eq!(reversal_penalty(Some(d(Left)), d(Right), &paper), 0.0);
    }

    #[test]
    fn frontier_progress_pays_for_the_distance_gained_and_charges_for_the_distance_lost() {
        let config = RewardConfig {
            frontier_progress: 10.0,
            ..RewardConfig::default()
        };
        assert!((frontier_progress(2.0, 1.95, &config) - 0.5).abs() < 1e-5);
        assert!((frontier_progress(1.95, 2.0, &config) + 0.5).abs() < 1e-5);
        assert_eq!(frontier_progress(2.0, 2.0, &config), 0.0);
        assert_eq!(frontier_progress(2.0, 1.0, &RewardConfig::default()), 0.0);
    }

    #[test]
    fn continuous_reward_counts_gas_as_forward() {
        let config = RewardConfig::default();
        let action = Action::Continuous(ContinuousAction::new(0.9, 0.4));
        assert!((reward(RANGES, action, false, &config) - 2.15).abs() < 1e-6);
    }

    #[test]
    fn a_continuous_turn_costs_only_with_the_option() {
        let circling = Action::Continuous(ContinuousAction::new(-1.0, 1.0));
        let paper = RewardConfig::default();
        assert!((reward(RANGES, circling, false, &paper) - 2.75).abs() < 1e-6);
        let costed = RewardConfig {
            continuous_turn_penalty: 0.5,
            ..paper
        };
        assert!((reward(RANGES, circling, false, &costed) - 2.25).abs() < 1e-6);
        assert!(
            costed.validate().is_ok()
                && RewardConfig {
                    continuous_turn_penalty: -0.1,
                    ..paper
                }
                .validate()
                .is_err()
        );
    }

    #[test]
    fn ranges_beyond_the_scale_count_as_one_and_penalty_is_optional() {
        let paper = RewardConfig::default();
        let far = reward(
            [5.0, 5.0, 5.0],
            Action::Discrete(DiscreteAction::Left),
            true,
            &paper,
        );
        assert!(
            (far - 2.0).abs() < 1e-6,
            "3 × 1.0 − 1, and no penalty in the paper's reward"
        );
        let penalised = RewardConfig {
            collision_penalty: 0.5,
            ..paper
        };
        let hit = reward(
            [0.0; 3],
            Action::Discrete(DiscreteAction::Forward),
            true,
            &penalised,
        );
        assert!((hit - 0.5).abs() < 1e-6);
    }

    #[test]
    fn the_planner_turn_pays_the_turn_towards_the_waypoint() {
        let config = RewardConfig {
            planner_turn: 10.0,
            ..RewardConfig::default()
        };
        let before = Pose::new(1.0, 2.0, 3.0);
        let left = Pose::new(1.0, 2.0, 3.2); // 0.2 rad to the left, across ±π
        let right = Pose::new(1.0, 2.0, 2.8);
        let paid = |after, bearing| planner_turn(before, after, bearing, &config);
        // The waypoint 90° to the left: a left turn brings it 0.2 rad nearer, a right one
        // takes it 0.2 rad further.
        let side = Some(std::f32::consts::FRAC_PI_2);
        assert!(
            (paid(left, side) - 2.0).abs() < 1e-4,
            "{}",
            paid(left, side)
        );
        assert!((paid(right, side) + 2.0).abs() < 1e-4);
        // A turn past the waypoint earns only what it brought nearer: from 0.1 rad left to
        // 0.1 rad right is no nearer.
        assert!(paid(left, Some(0.1)).abs() < 1e-4);
        assert!((paid(left, Some(0.15)) - 1.0).abs() < 1e-4);
        // Behind the body either turn brings it nearer (from π to 0.2 short of it).
        assert!((paid(left, Some(std::f32::consts::PI)) - 2.0).abs() < 1e-4);
        // A move without a turn, no waypoint, or the term off: nothing.
        let forward = Pose::new(1.05, 2.0, 3.0);
        assert_eq!(paid(forward, side), 0.0);
        assert_eq!(paid(left, None), 0.0);
        assert_eq!(
            planner_turn(before, left, side, &RewardConfig::default()),
            0.0
        );
        // A closed loop under one plan sums to 0: left then back right.
        let back = planner_turn(
            left,
            before,
            Some(std::f32::consts::FRAC_PI_2 - 0.2),
            &config,
        );
        assert!((paid(left, side) + back).abs() < 1e-4);
    }

    #[test]
    fn the_planner_heading_pays_the_move_along_the_waypoint_direction() {
        let config = RewardConfig {
            planner_heading: 20.0,
            ..RewardConfig::default()
        };
        let before = Pose::new(1.0, 2.0, std::f32::consts::FRAC_PI_2);
        // Forward 0.05 m, heading north.
        let forward = Pose::new(1.0, 2.05, std::f32::consts::FRAC_PI_2);
        let paid = |bearing| planner_heading(before, forward, bearing, &config);
        assert!((paid(Some(0.0)) - 1.0).abs() < 1e-5, "straight at it");
        assert!(
            (paid(Some(std::f32::consts::PI)) + 1.0).abs() < 1e-5,
            "straight away"
        );
        // 60° to the left of the heading: half the move is towards it.
        assert!((paid(Some(std::f32::consts::FRAC_PI_3)) - 0.5).abs() < 1e-5);
        assert!(
            paid(Some(std::f32::consts::FRAC_PI_2)).abs() < 1e-5,
            "across it"
        );
        assert_eq!(paid(None), 0.0, "nowhere to go");
        // A turn in place earns nothing, whatever the bearing.
        let turned = Pose::new(1.0, 2.0, 2.0);
        assert_eq!(planner_heading(before, turned, Some(0.3), &config), 0.0);
        // Off, nothing.
        let off = RewardConfig::default();
        assert_eq!(planner_heading(before, forward, Some(0.0), &off), 0.0);
    }
}
