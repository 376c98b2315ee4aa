//! The memory and the search of frontier-based exploration (Yamauchi 1997) on the robot's own
//! odometry, camera and IR sensors: which floor the camera has shown open, which the body has
//! covered, and the shortest path over that floor to the frontier it can reach soonest.
//!
//! Two users share it. The `frontier` baseline (`crate::frontier_explorer`) drives along the
//! path itself. The planner band (`crate::planner_band`) draws the path's direction into the
//! frame, so that a learnt policy can see where the search would go and still choose its own
//! moves. Each step:
//!
//! 1. it marks the floor each image column shows open, stopping 0.55 m short of what the
//!    column's level ray meets, and the cells whose centres are under the body;
//! 2. it finds, by breadth-first search over the open cells, the frontier cell (seen open, not
//!    yet covered, not given up) it can reach in the fewest steps, driving along the path plus
//!    turning to face the cell, and keeps it until it is covered or given up;
//! 3. it steers for a point 0.75 m along the path (the waypoint);
//! 4. where a Forward move towards the waypoint would run into something the camera did not
//!    show (a bumper, a blocked move, an IR reading under 0.3 m), the floor just ahead is closed
//!    to the plan and the target given up;
//! 5. once every seen cell is covered it forgets what it covered and sweeps the same floor again.
//!
//! With re-targeting on (`fusion.planner_retarget`, for the planner band), step 2 looks for the
//! cheapest frontier every step, from where the body now is, and drops the kept target for it
//! when it is cheaper by more than one cell's drive. The baseline turns to face its target and
//! drives to it, so its target stays ahead of it; a policy that steers itself, and the random
//! actions it is evaluated with, turn the body away, and a kept target then stays behind the
//! body until it is given up, up to 60 steps later.
//!
//! So it never steers at new floor behind a wall, as a straight-line distance (the frontier
//! band's) would. It needs no more than the real robot has. It is deliberately simple (no
//! obstacle inflation, no path smoothing, no tuning on the evaluation worlds).

use std::collections::hash_map::Entry;
use std::collections::{HashMap, HashSet, VecDeque};

use serde::{Deserialize, Serialize};

use crate::config::{ActionConfig, FusionConfig, RewardConfig, RobotConfig};
use crate::frontier_band::SEEN_RANGE_M;
use crate::kinematics::{Pose, normalize_angle};
use crate::novelty::cell_of;
use crate::sensors::RawSensors;
use crate::visit_band::column_rays;

/// A cell counts as covered once the body's centre comes this near the cell's centre, metres:
/// the body's radius (0.177 m) and a little, as the coverage metric counts a cell whose centre
/// has been under the body. A wider reach marks floor beside the path done that the metric
/// does not count.
const REACHED_M: f32 = 0.2;

/// How far short of what a column's ray meets the planner counts floor as open for the body,
/// metres: the range at which a Forward move is held back, and a cell (0.25 m), so that it does
/// not target floor the body would stop short of.
const STANDOFF_M: f32 = REFLEX_M + 0.25;

/// Range below which a Forward move counts as blocked, metres. Nearer than `wander`'s 0.45 m:
/// the plan keeps to floor seen at least [`STANDOFF_M`] clear, and a reflex that fired beside
/// every table would undo each turn the plan makes.
const REFLEX_M: f32 = 0.3;

/// Cells along the planned path to the point it steers for: 0.75 m ahead.
const LOOKAHEAD_CELLS: usize = 3;

/// Bearing within which the waypoint counts as straight ahead, radians (about 14°).
pub(crate) const ALIGNED_RAD: f32 = 0.25;

/// Steps a target may be pursued before it is given up as out of the body's reach.
pub(crate) const GIVE_UP_STEPS: u32 = 60;

/// The most cells one search visits: a 25 m × 25 m floor.
const SEARCH_LIMIT: usize = 10_000;

/// A floor cell of the planner's grid.
type Cell = (i32, i32);

/// The planner's memory and its current target.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontierPlanner {
    /// Cells the camera has shown open to the body (at least [`STANDOFF_M`] short of what it
    /// saw).
    pub(crate) seen: HashSet<Cell>,
    pub(crate) reached: HashSet<Cell>,
    /// Cells a Forward move towards was held back from: closed to the plan for good.
    pub(crate) blocked: HashSet<Cell>,
    pub(crate) given_up: HashSet<Cell>,
    /// The frontier cell pursued and for how many steps.
    pub(crate) target: Option<(Cell, u32)>,
    /// Whether the kept target gives way to a frontier cheaper from where the body now is.
    retarget: bool,
    fusion: FusionConfig,
    /// Side of the planner's cells, metres: the novelty bonus's default cell (0.25 m), as the
    /// frontier band's memory uses.
    cell_m: f32,
    /// Radians one turning step turns and metres one Forward step drives, with the default
    /// actions and control period (1.0 rad/s and 0.25 m/s for 0.2 s).
    turn_per_step_rad: f32,
    forward_per_step_m: f32,
}

impl Default for FrontierPlanner {
    fn default() -> Self {
        Self::new()
    }
}

impl FrontierPlanner {
    /// A planner that has seen nothing.
    pub fn new() -> Self {
        let actions = ActionConfig::default();
        let period_s = RobotConfig::default().control_period_s;
        Self {
            seen: HashSet::new(),
            reached: HashSet::new(),
            blocked: HashSet::new(),
            given_up: HashSet::new(),
            target: None,
            retarget: false,
            fusion: FusionConfig::default(),
            cell_m: RewardConfig::default().novelty_cell_m,
            turn_per_step_rad: actions.turn_rate_radps * period_s,
            forward_per_step_m: actions.forward_speed_mps * period_s,
        }
    }

    /// One step of the planner for a policy that drives by itself (the planner band): takes in
    /// the raw readings at odometry pose `pose` and whether the last move collided, and gives
    /// the waypoint's bearing, radians counter-clockwise from the heading, or `None` when there
    /// is no floor seen to go to. Where the waypoint is straight ahead and a Forward move would
    /// run into something, the floor ahead is closed to the plan, the target given up and the
    /// plan made again, as the `frontier` baseline does before it turns away.
    pub fn observe(&mut self, sensors: &RawSensors, pose: Pose, collided: bool) -> Option<f32> {
        self.remember(sensors, pose);
        self.tick();
        let bearing = bearing_to(self.waypoint(pose)?, pose);
        if bearing.abs() > ALIGNED_RAD || !forward_blocked(sensors, collided) {
            return Some(bearing);
        }
        self.abandon_ahead(pose);
        Some(bearing_to(self.waypoint(pose)?, pose))
    }

    /// Turns re-targeting on or off (`fusion.planner_retarget`; off in a new planner). It is the
    /// run's setting, not memory, so a checkpoint does not keep it.
    pub fn set_retarget(&mut self, on: bool) {
        self.retarget = on;
    }

    /// Counts one more step towards giving the current target up.
    pub(crate) fn tick(&mut self) {
        if let Some((_, steps)) = self.target.as_mut() {
            *steps += 1;
        }
    }

    /// The point to steer for ([`FrontierPlanner::plan`]); once everything seen has been
    /// covered, the planner forgets what it covered and plans over the same floor again, as a
    /// cleaner sweeps a room again, rather than drive blind. `None` when the camera has shown
    /// nothing open to go to.
    pub(crate) fn waypoint(&mut self, pose: Pose) -> Option<(f32, f32)> {
        if let Some(waypoint) = self.plan(pose) {
            return Some(waypoint);
        }
        self.reached.clear();
        self.given_up.clear();
        self.mark_covered(pose);
        self.plan(pose)
    }

    /// What a Forward move held back towards the waypoint costs the plan: the floor just ahead
    /// is closed to it from now on (`block_ahead`) and the target is given up
    /// for good.
    pub(crate) fn abandon_ahead(&mut self, pose: Pose) {
        self.block_ahead(pose);
        if let Some((cell, _)) = self.target.take() {
            self.given_up.insert(cell);
        }
    }

    /// Radians one turning step turns, with the default actions and control period.
    pub(crate) fn turn_per_step_rad(&self) -> f32 {
        self.turn_per_step_rad
    }

    /// Cells seen open so far.
    pub fn seen_cells(&self) -> usize {
        self.seen.len()
    }

    /// Cells reached so far.
    pub fn reached_cells(&self) -> usize {
        self.reached.len()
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
    pub(crate) fn remember(&mut self, sensors: &RawSensors, pose: Pose) {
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

    pub(crate) fn is_frontier(&self, cell: Cell) -> bool {
        !self.reached.contains(&cell) && !self.given_up.contains(&cell)
    }

    /// The point to steer for: [`LOOKAHEAD_CELLS`] along the shortest path, over cells seen
    /// open or reached, to the target; `None` when no frontier cell can be reached. The target
    /// is kept until it is reached or given up, or, with re-targeting on, until another is
    /// cheaper by more than a cell's drive. Choosing the nearest frontier afresh every step
    /// would spin the body in place: a turn shows new floor at the edge of the camera's view,
    /// which is then the nearest frontier, so the next step turns further the same way. The
    /// margin keeps a target that a turn has made only a little dearer.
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
            Some(path) if !self.retarget => path,
            Some(path) => match self.cheapest_frontier(start, pose) {
                Some(fresh)
                    if self.steps_to(&fresh, pose) + self.steps_per_cell()
                        < self.steps_to(&path, pose) =>
                {
                    self.target = Some((*fresh.last().expect("a path ends at its goal"), 0));
                    fresh
                }
                _ => path,
            },
            None => {
                self.target = None;
                let path = self.cheapest_frontier(start, pose)?;
                self.target = Some((*path.last().expect("a path ends at its goal"), 0));
                path
            }
        };
        Some(self.centre(path[LOOKAHEAD_CELLS.min(path.len() - 1)]))
    }

    /// Control steps a Forward move takes to cross one cell.
    fn steps_per_cell(&self) -> f32 {
        self.cell_m / self.forward_per_step_m
    }

    /// Control steps to the end of `path` from the body at `pose`: driving along it plus
    /// turning to face its last cell, the cost [`FrontierPlanner::cheapest_frontier`] ranks by.
    fn steps_to(&self, path: &[Cell], pose: Pose) -> f32 {
        let goal = *path.last().expect("a path ends at its goal");
        self.drive_and_turn_steps(goal, path.len() - 1, pose)
    }

    /// Control steps to reach `cell`, `depth` cells along a path, from the body at `pose`:
    /// the drive plus the turn to face it.
    fn drive_and_turn_steps(&self, cell: Cell, depth: usize, pose: Pose) -> f32 {
        depth as f32 * self.steps_per_cell()
            + bearing_to(self.centre(cell), pose).abs() / self.turn_per_step_rad
    }

    /// The path to the frontier cell the body can reach soonest: steps of driving along the
    /// shortest path plus steps of turning to face the cell. The nearest cell by path alone is
    /// often one beside the body, a quarter turn for one cell's gain.
    fn cheapest_frontier(&self, start: Cell, pose: Pose) -> Option<Vec<Cell>> {
        let mut best: Option<(f32, Cell)> = None;
        let parent = self.breadth_first(start, |cell, depth| {
            let drive = depth as f32 * self.steps_per_cell();
            if best.is_some_and(|(cost, _)| drive > cost) {
                // Every cell from here on costs more to drive to than the best costs in all.
                return true;
            }
            if cell != start && self.is_frontier(cell) {
                let cost = self.drive_and_turn_steps(cell, depth as usize, pose);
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
    pub(crate) fn search(&self, start: Cell, goal: impl Fn(Cell) -> bool) -> Option<Vec<Cell>> {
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
        start: Cell,
        mut visit: impl FnMut(Cell, u32) -> bool,
    ) -> HashMap<Cell, Cell> {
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
    fn centre(&self, cell: Cell) -> (f32, f32) {
        (
            (cell.0 as f32 + 0.5) * self.cell_m,
            (cell.1 as f32 + 0.5) * self.cell_m,
        )
    }

    /// The 4-connected neighbours of `cell` that are open to the plan: seen open or covered.
    fn open_neighbours(&self, cell: Cell) -> impl Iterator<Item = Cell> + '_ {
        let (x, y) = cell;
        [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)]
            .into_iter()
            .filter(|next| self.reached.contains(next) || self.seen.contains(next))
    }
}

/// The bearing of floor point `to` from the body at `pose`, radians counter-clockwise from its
/// heading, in (−π, π].
pub(crate) fn bearing_to(to: (f32, f32), pose: Pose) -> f32 {
    normalize_angle((to.1 - pose.y).atan2(to.0 - pose.x) - pose.yaw)
}

/// Whether a Forward move now would run into something: the last move was blocked, a bumper
/// is pressed, or an IR sensor reads nearer than [`REFLEX_M`].
pub(crate) fn forward_blocked(sensors: &RawSensors, collided: bool) -> bool {
    collided || sensors.bumpers.iter().any(|&b| b) || sensors.ranges.iter().any(|&r| r < REFLEX_M)
}

/// The path from `start` to `goal` (both included) that a search's `parent` links hold.
fn path_back(parent: &HashMap<Cell, Cell>, start: Cell, goal: Cell) -> Vec<Cell> {
    let mut path = vec![goal];
    let mut at = goal;
    while at != start {
        at = parent[&at];
        path.push(at);
    }
    path.reverse();
    path
}

/// The planner's memory as a checkpoint keeps it: each set in a stable order, so that equal
/// memories give equal checkpoints. What it does not keep (cell size, step lengths, the camera's
/// fusion) are the defaults [`FrontierPlanner::new`] sets.
#[derive(Serialize, Deserialize)]
struct PlannerMemory {
    seen: Vec<Cell>,
    reached: Vec<Cell>,
    blocked: Vec<Cell>,
    given_up: Vec<Cell>,
    target: Option<(Cell, u32)>,
}

fn sorted(cells: &HashSet<Cell>) -> Vec<Cell> {
    let mut cells: Vec<Cell> = cells.iter().copied().collect();
    cells.sort_unstable();
    cells
}

impl Serialize for FrontierPlanner {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        PlannerMemory {
            seen: sorted(&self.seen),
            reached: sorted(&self.reached),
            blocked: sorted(&self.blocked),
            given_up: sorted(&self.given_up),
            target: self.target,
        }
        .serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for FrontierPlanner {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let memory = PlannerMemory::deserialize(deserializer)?;
        Ok(Self {
            seen: memory.seen.into_iter().collect(),
            reached: memory.reached.into_iter().collect(),
            blocked: memory.blocked.into_iter().collect(),
            given_up: memory.given_up.into_iter().collect(),
            target: memory.target,
            ..Self::new()
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::frame::{FRAME_HEIGHT, FRAME_WIDTH};

    /// Readings of a body in the open: every depth pixel at `depth_m`, nothing near.
    pub(crate) fn open(depth_m: f32) -> RawSensors {
        RawSensors {
            depth: vec![depth_m; FRAME_WIDTH * FRAME_HEIGHT],
            ranges: [2.0; 3],
            bumpers: [false; 3],
        }
    }

    #[test]
    fn search_never_crosses_floor_it_has_not_seen() {
        let mut planner = FrontierPlanner::new();
        // Reached cells in a line from (0, 0) to (4, 0); a frontier cell seen at (10, 0),
        // with no seen or reached cell between.
        for x in 0..=4 {
            planner.reached.insert((x, 0));
        }
        planner.seen = HashSet::from([(10, 0)]);
        let frontier = |cell| cell != (0, 0) && planner.is_frontier(cell);
        assert_eq!(planner.search((0, 0), frontier), None);
        planner.seen = (5..=10).map(|x| (x, 0)).collect();
        let frontier = |cell| cell != (0, 0) && planner.is_frontier(cell);
        let path = planner
            .search((0, 0), frontier)
            .expect("a path along the seen floor");
        assert_eq!(path.first(), Some(&(0, 0)));
        assert_eq!(path.last(), Some(&(5, 0)), "the nearest frontier cell");
    }

    #[test]
    fn observe_points_along_the_path_not_through_a_wall() {
        let mut planner = FrontierPlanner::new();
        let pose = Pose::new(0.125, 0.125, 0.0);
        // Nothing seen yet but what this step's camera shows: floor straight ahead.
        let ahead = planner
            .observe(&open(3.0), pose, false)
            .expect("a waypoint");
        assert!(ahead.abs() < ALIGNED_RAD, "{ahead}");
        // An L-shaped corridor: covered cells run west from the body's cell (0, 0), then
        // north, then east to the one frontier cell, seen open at (1, 6). Between, from (0, 1)
        // to (1, 5), nothing was seen: a wall. The straight line to the frontier points a
        // little right of north; the path goes west first.
        let mut corridor = FrontierPlanner::new();
        corridor.reached = [(0, 0), (-1, 0), (-2, 0)]
            .into_iter()
            .chain((1..=6).map(|y| (-2, y)))
            .chain([(-1, 6), (0, 6)])
            .collect();
        corridor.seen = [(1, 6)].into();
        let facing_north = Pose::new(0.125, 0.125, std::f32::consts::FRAC_PI_2);
        let wall = RawSensors {
            depth: vec![0.0; FRAME_WIDTH * FRAME_HEIGHT],
            ..open(0.0)
        };
        let bearing = corridor
            .observe(&wall, facing_north, false)
            .expect("a path");
        // The waypoint is 0.75 m along the path, cell (-2, 1): 1.1 rad left of north.
        // (0.5 m west and 0.25 m north of the body, so atan2(0.5, 0.25) left of its heading).
        assert!((bearing - 0.5f32.atan2(0.25)).abs() < 1e-5, "{bearing}");
        assert_eq!(corridor.target.map(|t| t.0), Some((1, 6)));
    }

    #[test]
    fn a_blocked_move_closes_the_floor_ahead_and_plans_again() {
        let mut planner = FrontierPlanner::new();
        // Open floor seen all round the body, so that there is somewhere else to go.
        planner.seen = (-3..=6)
            .flat_map(|x| (-3..=3).map(move |y| (x, y)))
            .collect();
        let pose = Pose::new(0.125, 0.125, 0.0);
        let ahead = planner
            .observe(&open(3.0), pose, false)
            .expect("a waypoint");
        assert!(ahead.abs() < ALIGNED_RAD, "{ahead}");
        let first = planner.target.expect("a target").0;
        let mut sensors = open(3.0);
        sensors.bumpers = [false, true, false];
        let away = planner
            .observe(&sensors, pose, true)
            .expect("another waypoint");
        assert!(planner.blocked.contains(&(1, 0)), "{:?}", planner.blocked);
        assert!(planner.blocked.contains(&(2, 0)), "{:?}", planner.blocked);
        assert!(!planner.seen.contains(&(1, 0)));
        assert!(planner.given_up.contains(&first));
        assert_ne!(planner.target.map(|t| t.0), Some(first));
        assert!(away.abs() > ALIGNED_RAD, "no longer straight ahead: {away}");
    }

    #[test]
    fn with_re_targeting_a_target_left_behind_gives_way_to_one_ahead() {
        // Open floor seen all round the body. Facing east, the planner targets the cell ahead,
        // (1, 0). Then the body turns round where it stands, as a policy that steers itself may.
        let planner_facing_east = |retarget| {
            let mut planner = FrontierPlanner::new();
            planner.set_retarget(retarget);
            planner.seen = (-6..=6)
                .flat_map(|x| (-3..=3).map(move |y| (x, y)))
                .collect();
            let bearing = planner.observe(&open(3.0), Pose::new(0.125, 0.125, 0.0), false);
            assert!(bearing.expect("a waypoint").abs() < ALIGNED_RAD);
            assert_eq!(planner.target.map(|t| t.0), Some((1, 0)));
            planner
        };
        let facing = |yaw| Pose::new(0.125, 0.125, yaw);
        let pi = std::f32::consts::PI;

        // Without re-targeting the target stays behind the body.
        let mut keeps = planner_facing_east(false);
        let behind = keeps.observe(&open(3.0), facing(pi), false).unwrap();
        assert!(behind.abs() > 3.0, "{behind}");
        assert_eq!(keeps.target.map(|t| t.0), Some((1, 0)));

        // With it, the cell ahead of the turned body is a cell's drive away where the old
        // target is a cell's drive and a half turn: the plan turns with the body.
        let mut turns = planner_facing_east(true);
        let ahead = turns.observe(&open(3.0), facing(pi), false).unwrap();
        assert!(ahead.abs() < ALIGNED_RAD, "{ahead}");
        assert_eq!(turns.target, Some(((-1, 0), 0)));

        // An eighth of a turn leaves no cell cheaper by a cell's drive: the target is kept,
        // one step older.
        let mut holds = planner_facing_east(true);
        holds.observe(&open(3.0), facing(pi / 4.0), false).unwrap();
        assert_eq!(holds.target, Some(((1, 0), 1)));
    }

    #[test]
    fn a_checkpoint_keeps_the_memory_and_the_target() {
        let mut planner = FrontierPlanner::new();
        planner.observe(&open(3.0), Pose::new(0.125, 0.125, 0.0), false);
        planner.observe(&open(2.0), Pose::new(0.3, 0.125, 0.5), true);
        let json = serde_json::to_string(&planner).unwrap();
        let back: FrontierPlanner = serde_json::from_str(&json).unwrap();
        assert_eq!(back, planner);
        assert_eq!(
            serde_json::to_string(&back).unwrap(),
            json,
            "a stable order"
        );
        // The restored planner plans as the original does.
        let (mut a, mut b) = (planner, back);
        let pose = Pose::new(0.4, 0.2, 1.0);
        assert_eq!(
            a.observe(&open(1.5), pose, false),
            b.observe(&open(1.5), pose, false)
        );
    }
}
