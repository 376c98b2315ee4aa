//! A classical explorer to measure learnt policies against: frontier-based exploration
//! (Yamauchi 1997) on the robot's own odometry, camera and IR sensors, with a planner over the
//! floor it has seen. It is the `frontier` baseline (`mdrl sim --policy frontier`).
//!
//! `wander` has no memory, so it says how far reacting alone gets. A learnt policy that beats
//! it may still be far from what its sensors allow. This explorer keeps the memory the frontier
//! band and the novelty bonus keep (floor cells of 0.25 m: which the camera has shown open, which
//! the body has covered) and adds what no network here has, a search. Each step:
//!
//! 1. it marks the floor each image column shows open, stopping 0.55 m short of what the
//!    column's level ray meets, and the cells whose centres are under the body;
//! 2. it finds, by breadth-first search over the open cells, the frontier cell (seen open, not
//!    yet covered, not given up) it can reach in the fewest steps, driving along the path plus
//!    turning to face the cell, and keeps it until it is covered or given up;
//! 3. it turns towards a point 0.75 m along the path, or drives Forward when it
//!    faces it, unless a Forward move would run into something (a bumper, a blocked move, an IR
//!    reading under 0.3 m): then the floor ahead is closed to the plan, the target given
//!    up, and it turns towards the side with more room;
//! 4. once every seen cell is covered it forgets what it covered and sweeps the same floor again.
//!
//! So it never steers at new floor behind a wall, as a straight-line distance would. It needs no
//! more than the real robot has. It is deliberately simple (no obstacle inflation, no path
//! smoothing, no tuning on the evaluation worlds): a yardstick of what memory and search give on
//! these sensors, not a tuned planner.

use std::collections::hash_map::Entry;
use std::collections::{HashMap, HashSet, VecDeque};

use crate::action::DiscreteAction;
use crate::config::{ActionConfig, FusionConfig, RewardConfig, RobotConfig};
use crate::frontier_band::SEEN_RANGE_M;
use crate::kinematics::{Pose, normalize_angle};
use crate::novelty::cell_of;
use crate::rng::Rng;
use crate::sensors::{RANGE_LEFT, RANGE_RIGHT, RawSensors};
use crate::visit_band::column_rays;

/// A cell counts as covered once the body's centre comes this near the cell's centre, metres:
/// the body's radius (0.177 m) and a little, as the coverage metric counts a cell whose centre
/// has been under the body. A wider reach marks floor beside the path done that the metric
/// does not count.
const REACHED_M: f32 = 0.2;

/// How far short of what a column's ray meets the explorer counts floor as open for the body,
/// metres: the range at which it holds back Forward, and a cell (0.25 m), so that it does not
/// target floor it would stop short of.
const STANDOFF_M: f32 = REFLEX_M + 0.25;

/// Range below which the explorer holds back a Forward move, metres. Nearer than `wander`'s
/// 0.45 m: the plan keeps to floor seen at least [`STANDOFF_M`] clear, and a reflex that fired
/// beside every table would undo each turn the plan makes.
const REFLEX_M: f32 = 0.3;

/// Cells along the planned path to the point it steers for: 0.75 m ahead.
const LOOKAHEAD_CELLS: usize = 3;

/// Bearing within which the explorer drives on instead of turning, radians (about 14°).
const ALIGNED_RAD: f32 = 0.25;

/// Steps a target may be pursued before the explorer gives it up as out of the body's reach.
const GIVE_UP_STEPS: u32 = 60;

/// The most cells one search visits: a 25 m × 25 m floor.
const SEARCH_LIMIT: usize = 10_000;

/// The explorer's memory and its current commitment.
#[derive(Debug, Clone)]
pub struct FrontierExplorer {
    rng: Rng,
    /// Cells the camera has shown open to the body (at least [`STANDOFF_M`] short of what it
    /// saw).
    seen: HashSet<(i32, i32)>,
    reached: HashSet<(i32, i32)>,
    /// Cells a Forward move towards was held back from: closed to the plan for good.
    blocked: HashSet<(i32, i32)>,
    given_up: HashSet<(i32, i32)>,
    /// The frontier cell pursued and for how many steps.
    target: Option<((i32, i32), u32)>,
    /// A turn in progress and the steps it has left.
    turn: Option<(DiscreteAction, u32)>,
    fusion: FusionConfig,
    /// Side of the explorer's cells, metres: the novelty bonus's default cell (0.25 m), as the
    /// frontier band's memory uses.
    cell_m: f32,
    /// Radians one turning step turns and metres one Forward step drives, with the default
    /// actions and control period (1.0 rad/s and 0.25 m/s for 0.2 s).
    turn_per_step_rad: f32,
    forward_per_step_m: f32,
}

impl FrontierExplorer {
    /// An explorer that has seen nothing, drawing its random turn lengths from `seed`.
    pub fn new(seed: u64) -> Self {
        let actions = ActionConfig::default();
        let period_s = RobotConfig::default().control_period_s;
        Self {
            rng: Rng::new(seed),
            seen: HashSet::new(),
            reached: HashSet::new(),
            blocked: HashSet::new(),
            given_up: HashSet::new(),
            target: None,
            turn: None,
            fusion: FusionConfig::default(),
            cell_m: RewardConfig::default().novelty_cell_m,
            turn_per_step_rad: actions.turn_rate_radps * period_s,
            forward_per_step_m: actions.forward_speed_mps * period_s,
        }
    }

    /// The next action, given the raw readings at odometry pose `pose` and whether the last
    /// move collided.
    pub fn act(&mut self, sensors: &RawSensors, pose: Pose, collided: bool) -> DiscreteAction {
        self.remember(sensors, pose);
        // Every step counts towards giving the target up, turning ones included.
        if let Some((_, steps)) = self.target.as_mut() {
            *steps += 1;
        }
        if let Some((action, left)) = self.turn {
            self.turn = (left > 1).then_some((action, left - 1));
            return action;
        }
        let waypoint = match self.plan(pose) {
            Some(waypoint) => Some(waypoint),
            None => {
                // Everything seen has been reached: start over on the same floor, as a
                // cleaner sweeps a room again, rather than drive blind.
                self.reached.clear();
                self.given_up.clear();
                self.mark_covered(pose);
                self.plan(pose)
            }
        };
        let Some(waypoint) = waypoint else {
            // Nothing seen to reach (the camera shows nothing open): turn to look around.
            return self.start_turn(DiscreteAction::Left, 4);
        };
        let bearing = normalize_angle((waypoint.1 - pose.y).atan2(waypoint.0 - pose.x) - pose.yaw);
        if bearing.abs() <= ALIGNED_RAD {
            if !forward_blocked(sensors, collided) {
                return DiscreteAction::Forward;
            }
            // The plan runs into something the camera did not show (below its view, or
            // nearer than it reads): the floor just ahead is closed to the plan from now on,
            // and the body turns towards the side with more room. A round body turning in
            // place touches nothing new, so only a Forward move is ever held back.
            self.block_ahead(pose);
            if let Some((cell, _)) = self.target.take() {
                self.given_up.insert(cell);
            }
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
        let steps = (bearing.abs() / self.turn_per_step_rad).round().max(1.0) as u32;
        self.start_turn(action, steps)
    }

    /// Cells seen open so far.
    pub fn seen_cells(&self) -> usize {
        self.seen.len()
    }

    /// Cells reached so far.
    pub fn reached_cells(&self) -> usize {
        self.reached.len()
    }

    fn start_turn(&mut self, action: DiscreteAction, steps: u32) -> DiscreteAction {
        self.turn = (steps > 1).then_some((action, steps - 1));
        action
    }

    /// Closes the floor cells 0.25 and 0.5 m ahead of the body at `pose` to the plan.
    fn block_ahead(&mut self, pose: Pose) {
        let (sin, cos) = pose.yaw.sin_cos();
        for d in [self.cell_m, 2.0 * self.cell_m] {
            let cell = cell_of(pose.x + cos * d, pose.y + sin * d, self.cell_m);
            if cell != cell_of(pose.x, pose.y, self.cell_m) {
                self.blocked.insert(cell);
                self.seen.remove(&cell);
            }
        }
    }

    /// Marks what the camera shows open and the cells under the body.
    fn remember(&mut self, sensors: &RawSensors, pose: Pose) {
        self.see(sensors, pose);
        self.mark_covered(pose);
    }

    /// Marks the floor each image column shows open, [`STANDOFF_M`] short of what it meets.
    fn see(&mut self, sensors: &RawSensors, pose: Pose) {
        let cell_m = self.cell_m;
        // A column with no reading (nearer than the camera's 0.5 m or beyond its 5 m) shows
        // nothing open: near a wall it would show the floor behind the wall.
        for ray in column_rays(sensors, &self.fusion)
            .into_iter()
            .filter(|ray| ray.open_m.is_finite())
        {
            let reach = (ray.open_m - STANDOFF_M).min(SEEN_RANGE_M);
            let (sin, cos) = (pose.yaw + ray.bearing).sin_cos();
            let mut d = cell_m;
            while d <= reach {
                let cell = cell_of(pose.x + cos * d, pose.y + sin * d, cell_m);
                if !self.blocked.contains(&cell) {
                    self.seen.insert(cell);
                }
                d += cell_m;
            }
        }
    }

    /// Marks the cells whose centres are within [`REACHED_M`] of the body's centre as covered.
    fn mark_covered(&mut self, pose: Pose) {
        let (cx, cy) = cell_of(pose.x, pose.y, self.cell_m);
        for gy in cy - 2..=cy + 2 {
            for gx in cx - 2..=cx + 2 {
                let (x, y) = self.centre((gx, gy));
                if (x - pose.x).powi(2) + (y - pose.y).powi(2) <= REACHED_M * REACHED_M {
                    self.reached.insert((gx, gy));
                }
            }
        }
    }

    fn is_frontier(&self, cell: (i32, i32)) -> bool {
        !self.reached.contains(&cell) && !self.given_up.contains(&cell)
    }

    /// The point to steer for: [`LOOKAHEAD_CELLS`] along the shortest path, over cells seen
    /// open or reached, to the target; `None` when no frontier cell can be reached. The target
    /// is kept until it is reached or given up. Choosing the nearest frontier afresh every step
    /// would spin the body in place: a turn shows new floor at the edge of the camera's view,
    /// which is then the nearest frontier, so the next step turns further the same way.
    fn plan(&mut self, pose: Pose) -> Option<(f32, f32)> {
        let start = cell_of(pose.x, pose.y, self.cell_m);
        let kept = self.target.and_then(|(goal, steps)| {
            if !self.is_frontier(goal) {
                return None;
            }
            let path = (steps < GIVE_UP_STEPS)
                .then(|| self.search(start, |cell| cell == goal))
                .flatten();
            if path.is_none() {
                // Pursued too long, or no longer reachable over the open floor.
                self.given_up.insert(goal);
            }
            path
        });
        let path = match kept {
            Some(path) => path,
            None => {
                self.target = None;
                let path = self.cheapest_frontier(start, pose)?;
                self.target = Some((*path.last().expect("a path ends at its goal"), 0));
                path
            }
        };
        Some(self.centre(path[LOOKAHEAD_CELLS.min(path.len() - 1)]))
    }

    /// The path to the frontier cell the body can reach soonest: steps of driving along the
    /// shortest path plus steps of turning to face the cell. The nearest cell by path alone is
    /// often one beside the body, a quarter turn for one cell's gain.
    fn cheapest_frontier(&self, start: (i32, i32), pose: Pose) -> Option<Vec<(i32, i32)>> {
        let steps_per_cell = self.cell_m / self.forward_per_step_m;
        let mut best: Option<(f32, (i32, i32))> = None;
        let parent = self.breadth_first(start, |cell, depth| {
            let drive = depth as f32 * steps_per_cell;
            if best.is_some_and(|(cost, _)| drive > cost) {
                // Every cell from here on costs more to drive to than the best costs in all.
                return true;
            }
            if cell != start && self.is_frontier(cell) {
                let (x, y) = self.centre(cell);
                let bearing = normalize_angle((y - pose.y).atan2(x - pose.x) - pose.yaw);
                let cost = drive + bearing.abs() / self.turn_per_step_rad;
                if best.is_none_or(|(b, _)| cost < b) {
                    best = Some((cost, cell));
                }
            }
            false
        });
        let (_, goal) = best?;
        Some(path_back(&parent, start, goal))
    }

    /// The shortest path (`start` first) to the nearest cell that is a `goal`.
    fn search(
        &self,
        start: (i32, i32),
        goal: impl Fn((i32, i32)) -> bool,
    ) -> Option<Vec<(i32, i32)>> {
        let mut found = None;
        let parent = self.breadth_first(start, |cell, _| {
            let stop = goal(cell);
            if stop {
                found = Some(cell);
            }
            stop
        });
        found.map(|cell| path_back(&parent, start, cell))
    }

    /// Breadth-first search, 4-connected, from `start` over cells seen open or reached, handing
    /// each cell taken from the queue and its depth to `visit` until it says stop, the queue
    /// empties or [`SEARCH_LIMIT`] cells are found: the links back towards `start`.
    fn breadth_first(
        &self,
        start: (i32, i32),
        mut visit: impl FnMut((i32, i32), u32) -> bool,
    ) -> HashMap<(i32, i32), (i32, i32)> {
        let mut parent = HashMap::new();
        parent.insert(start, start);
        let mut queue = VecDeque::from([(start, 0u32)]);
        while let Some((cell, depth)) = queue.pop_front() {
            if visit(cell, depth) || parent.len() > SEARCH_LIMIT {
                break;
            }
            for next in self.open_neighbours(cell) {
                if let Entry::Vacant(entry) = parent.entry(next) {
                    entry.insert(cell);
                    queue.push_back((next, depth + 1));
                }
            }
        }
        parent
    }

    /// The centre of `cell`, metres.
    fn centre(&self, cell: (i32, i32)) -> (f32, f32) {
        (
            (cell.0 as f32 + 0.5) * self.cell_m,
            (cell.1 as f32 + 0.5) * self.cell_m,
        )
    }

    /// The 4-connected neighbours of `cell` that are open to the plan: seen open or covered.
    fn open_neighbours(&self, cell: (i32, i32)) -> impl Iterator<Item = (i32, i32)> + '_ {
        let (x, y) = cell;
        [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)]
            .into_iter()
            .filter(|next| self.reached.contains(next) || self.seen.contains(next))
    }
}

/// Whether a Forward move now would run into something: the last move was blocked, a bumper
/// is pressed, or an IR sensor reads nearer than [`REFLEX_M`].
fn forward_blocked(sensors: &RawSensors, collided: bool) -> bool {
    collided || sensors.bumpers.iter().any(|&b| b) || sensors.ranges.iter().any(|&r| r < REFLEX_M)
}

/// The path from `start` to `goal` (both included) that a search's `parent` links hold.
fn path_back(
    parent: &HashMap<(i32, i32), (i32, i32)>,
    start: (i32, i32),
    goal: (i32, i32),
) -> Vec<(i32, i32)> {
    let mut path = vec![goal];
    let mut at = goal;
    while at != start {
        at = parent[&at];
        path.push(at);
    }
    path.reverse();
    path
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{FRAME_HEIGHT, FRAME_WIDTH};

    /// Readings of a body in the open: every depth pixel at `depth_m`, nothing near.
    fn open(depth_m: f32) -> RawSensors {
        RawSensors {
            depth: vec![depth_m; FRAME_WIDTH * FRAME_HEIGHT],
            ranges: [2.0; 3],
            bumpers: [false; 3],
        }
    }

    #[test]
    fn drives_at_seen_floor_ahead() {
        let mut explorer = FrontierExplorer::new(1);
        let pose = Pose::new(0.125, 0.125, 0.0);
        assert_eq!(
            explorer.act(&open(3.0), pose, false),
            DiscreteAction::Forward
        );
        assert!(
            explorer.seen_cells() > 20,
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
        assert!(explorer.target.is_none(), "the target is given up");
        assert!(
            explorer.blocked.contains(&(1, 0)),
            "the floor ahead is closed to the plan"
        );
        explorer.turn = None;
        explorer.act(&open(3.0), pose, false);
        assert!(!explorer.seen.contains(&(1, 0)), "and stays closed");
    }

    #[test]
    fn gives_up_a_target_it_cannot_reach() {
        let mut explorer = FrontierExplorer::new(1);
        let pose = Pose::new(0.125, 0.125, 0.0);
        explorer.act(&open(3.0), pose, false);
        let first = explorer.target.expect("a target").0;
        // Held in place (pushed against nothing it can see), it pursues the same cell until
        // it gives it up and picks another.
        for _ in 0..=GIVE_UP_STEPS {
            explorer.turn = None;
            explorer.act(&open(3.0), pose, false);
        }
        assert!(explorer.given_up.contains(&first));
        assert_ne!(explorer.target.expect("another target").0, first);
    }

    #[test]
    fn search_never_crosses_floor_it_has_not_seen() {
        let mut explorer = FrontierExplorer::new(1);
        // Reached cells in a line from (0, 0) to (4, 0); a frontier cell seen at (10, 0),
        // with no seen or reached cell between.
        for x in 0..=4 {
            explorer.reached.insert((x, 0));
        }
        explorer.seen = HashSet::from([(10, 0)]);
        let frontier = |cell| cell != (0, 0) && explorer.is_frontier(cell);
        assert_eq!(explorer.search((0, 0), frontier), None);
        explorer.seen = (5..=10).map(|x| (x, 0)).collect();
        let frontier = |cell| cell != (0, 0) && explorer.is_frontier(cell);
        let path = explorer
            .search((0, 0), frontier)
            .expect("a path along the seen floor");
        assert_eq!(path.first(), Some(&(0, 0)));
        assert_eq!(path.last(), Some(&(5, 0)), "the nearest frontier cell");
    }
}
