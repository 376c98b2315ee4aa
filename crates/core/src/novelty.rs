//! A novelty bonus from the body's own pose: the floor is cut into square cells, and a step that
//! enters a cell the body has not been in recently earns `RewardConfig::novelty_bonus`. The
//! paper's reward (eq. 6) pays for open space and forward motion, but not for going somewhere
//! new, and a policy that has learnt it can turn in place or shuttle between two walls for
//! ever. The pose comes from odometry on the robot and from the simulator in training, so the
//! real robot can learn on with the same reward. Off (bonus 0) in the paper's presets.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::config::RewardConfig;
use crate::kinematics::Pose;

/// The step at which each visited cell was last entered.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "Vec<(i32, i32, u64)>", into = "Vec<(i32, i32, u64)>")]
pub struct NoveltyMemory {
    /// The last step the body was in each cell.
    last_entered: HashMap<(i32, i32), u64>,
    /// The cell it is in now.
    current: Option<(i32, i32)>,
}

impl From<Vec<(i32, i32, u64)>> for NoveltyMemory {
    fn from(cells: Vec<(i32, i32, u64)>) -> Self {
        // The current cell is the one entered last (ties cannot happen: one cell per step).
        let current = cells.iter().max_by_key(|c| c.2).map(|c| (c.0, c.1));
        Self {
            last_entered: cells.into_iter().map(|(x, y, s)| ((x, y), s)).collect(),
            current,
        }
    }
}

impl From<NoveltyMemory> for Vec<(i32, i32, u64)> {
    fn from(memory: NoveltyMemory) -> Self {
        let mut cells: Vec<(i32, i32, u64)> = memory
            .last_entered
            .into_iter()
            .map(|((x, y), s)| (x, y, s))
            .collect();
        // A stable order, so that equal memories give equal checkpoints.
        cells.sort_unstable();
        cells
    }
}

impl NoveltyMemory {
    /// The bonus for being at `pose` after step `step`, and the visit recorded: the config's
    /// bonus when the body has just entered a cell it was not in within the window, else 0.
    /// Staying in one cell earns nothing, so turning in place never does.
    pub fn visit(&mut self, pose: Pose, step: u64, config: &RewardConfig) -> f32 {
        if config.novelty_bonus == 0.0 {
            return 0.0;
        }
        if self.enter(pose, step, config) {
            config.novelty_bonus
        } else {
            0.0
        }
    }

    /// Records the body at `pose` after step `step` whatever the bonus (the visit band of
    /// `crate::visit_band` needs the memory when the bonus is off), and says whether it has just
    /// entered a cell it was not in within the window.
    pub fn enter(&mut self, pose: Pose, step: u64, config: &RewardConfig) -> bool {
        let cell = cell_of(pose.x, pose.y, config.novelty_cell_m);
        if self.current == Some(cell) {
            self.last_entered.insert(cell, step);
            return false;
        }
        self.current = Some(cell);
        match self.last_entered.insert(cell, step) {
            None => true,
            Some(last) => {
                config.novelty_window_steps > 0 && step - last > config.novelty_window_steps
            }
        }
    }

    /// Whether the cell holding the floor point (`x`, `y`) would be novel at step `step`: never
    /// entered, or not within the window.
    pub fn is_novel_at(&self, x: f32, y: f32, step: u64, config: &RewardConfig) -> bool {
        match self.last_entered.get(&cell_of(x, y, config.novelty_cell_m)) {
            None => true,
            Some(&last) => {
                config.novelty_window_steps > 0
                    && step.saturating_sub(last) > config.novelty_window_steps
            }
        }
    }

    /// Cells visited so far.
    pub fn cells(&self) -> usize {
        self.last_entered.len()
    }
}

/// The square cell of side `cell_m` that holds the floor point (`x`, `y`).
pub(crate) fn cell_of(x: f32, y: f32, cell_m: f32) -> (i32, i32) {
    ((x / cell_m).floor() as i32, (y / cell_m).floor() as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(window: u64) -> RewardConfig {
        RewardConfig {
            novelty_bonus: 2.0,
            novelty_cell_m: 0.5,
            novelty_window_steps: window,
            ..RewardConfig::default()
        }
    }

    #[test]
    fn entering_a_new_cell_pays_and_staying_or_returning_does_not() {
        let config = config(0);
        let mut memory = NoveltyMemory::default();
        assert_eq!(
            memory.visit(Pose::new(0.1, 0.1, 0.0), 1, &config),
            2.0,
            "the first cell"
        );
        assert_eq!(
            memory.visit(Pose::new(0.2, 0.4, 1.0), 2, &config),
            0.0,
            "the same cell, turned"
        );
        assert_eq!(
            memory.visit(Pose::new(0.6, 0.4, 0.0), 3, &config),
            2.0,
            "a new cell"
        );
        assert_eq!(
            memory.visit(Pose::new(0.4, 0.4, 0.0), 4, &config),
            0.0,
            "back to the first"
        );
        assert_eq!(
            memory.visit(Pose::new(-0.1, 0.4, 0.0), 5, &config),
            2.0,
            "x < 0 is its own cell"
        );
        assert_eq!(memory.cells(), 3);
    }

    #[test]
    fn with_a_window_a_cell_is_novel_again_once_it_is_old_enough() {
        let config = config(10);
        let mut memory = NoveltyMemory::default();
        memory.visit(Pose::new(0.1, 0.1, 0.0), 1, &config);
        memory.visit(Pose::new(0.6, 0.1, 0.0), 2, &config);
        // Left the first cell at step 1: back at step 11 is 10 steps later, not more.
        assert_eq!(memory.visit(Pose::new(0.1, 0.1, 0.0), 11, &config), 0.0);
        memory.visit(Pose::new(0.6, 0.1, 0.0), 12, &config);
        // The first cell was last in at step 11, so at step 22 it is novel again.
        assert_eq!(memory.visit(Pose::new(0.1, 0.1, 0.0), 22, &config), 2.0);
    }

    #[test]
    fn off_by_default_and_survives_a_checkpoint() {
        let mut memory = NoveltyMemory::default();
        assert_eq!(
            memory.visit(Pose::new(0.0, 0.0, 0.0), 1, &RewardConfig::default()),
            0.0
        );
        assert_eq!(memory.cells(), 0, "the paper's reward keeps no memory");
        let config = config(0);
        memory.visit(Pose::new(0.1, 0.1, 0.0), 1, &config);
        memory.visit(Pose::new(0.6, 0.1, 0.0), 2, &config);
        let json = serde_json::to_string(&memory).unwrap();
        let mut restored: NoveltyMemory = serde_json::from_str(&json).unwrap();
        assert_eq!(restored, memory);
        assert_eq!(
            restored.visit(Pose::new(0.7, 0.2, 0.0), 3, &config),
            0.0,
            "still in the current cell"
        );
    }
}
