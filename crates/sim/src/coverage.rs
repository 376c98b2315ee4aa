//! Exploration coverage (SPEC section 9): the share of the free floor, on a 0.25 m grid, that
//! the robot's body has passed over. The reward alone does not show exploration: a robot
//! circling in an open spot scores well and sees nothing new.

use glam::Vec2;
use serde::Serialize;

use crate::scene::Scene;

/// Side of a coverage cell, metres.
pub const COVERAGE_CELL_M: f32 = 0.25;

/// Which floor cells exist, which are free, and which the body has covered.
///
/// A cell is free when its centre is on the floor, outside every shape that reaches below the
/// robot's top, and connected to the start through free cells (so closed-off space behind
/// walls does not count). A cell counts as covered once its centre has been under the body.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoverageGrid {
    /// World position of the corner of cell (0, 0).
    pub origin: [f32; 2],
    /// Side of a cell, metres.
    pub cell_m: f32,
    /// Cells along x.
    pub columns: usize,
    /// Cells along y.
    pub rows: usize,
    free: Vec<bool>,
    covered: Vec<bool>,
    free_count: usize,
    covered_count: usize,
}

impl CoverageGrid {
    /// The grid of `scene`'s floor for a robot of `height`, reachable from the world's start.
    pub fn new(scene: &Scene, height: f32) -> Self {
        let floor = &scene.world().floor;
        let [width, depth] = floor.size();
        let columns = ((width / COVERAGE_CELL_M).ceil() as usize).max(1);
        let rows = ((depth / COVERAGE_CELL_M).ceil() as usize).max(1);
        let origin = Vec2::from(floor.min);
        let centre =
            |c: usize, r: usize| origin + (Vec2::new(c as f32, r as f32) + 0.5) * COVERAGE_CELL_M;
        let open: Vec<bool> = (0..rows * columns)
            .map(|i| scene.point_is_free(centre(i % columns, i / columns), height))
            .collect();

        // Flood fill from the start's cell over open cells.
        let mut free = vec![false; rows * columns];
        let start = scene.world().start;
        let start_cell = ((Vec2::new(start.x, start.y) - origin) / COVERAGE_CELL_M).floor();
        let (sc, sr) = (start_cell.x as usize, start_cell.y as usize);
        let mut stack = vec![];
        if sc < columns && sr < rows && open[sr * columns + sc] {
            stack.push(sr * columns + sc);
            free[sr * columns + sc] = true;
        }
        while let Some(i) = stack.pop() {
            let (c, r) = (i % columns, i / columns);
            let neighbours = [
                (c.wrapping_sub(1), r),
                (c + 1, r),
                (c, r.wrapping_sub(1)),
                (c, r + 1),
            ];
            for (nc, nr) in neighbours {
                if nc < columns && nr < rows {
                    let n = nr * columns + nc;
                    if open[n] && !free[n] {
                        free[n] = true;
                        stack.push(n);
                    }
                }
            }
        }
        let free_count = free.iter().filter(|&&f| f).count();
        Self {
            origin: floor.min,
            cell_m: COVERAGE_CELL_M,
            columns,
            rows,
            covered: vec![false; free.len()],
            free,
            free_count,
            covered_count: 0,
        }
    }

    /// Marks the free cells whose centres lie under a body of `radius` at `centre`.
    pub fn cover_disc(&mut self, centre: Vec2, radius: f32) {
        let origin = Vec2::from(self.origin);
        let lo = ((centre - Vec2::splat(radius) - origin) / self.cell_m - 0.5)
            .ceil()
            .max(Vec2::ZERO);
        let hi = ((centre + Vec2::splat(radius) - origin) / self.cell_m - 0.5).floor();
        if hi.x < 0.0 || hi.y < 0.0 {
            return;
        }
        let (c0, r0) = (lo.x as usize, lo.y as usize);
        let (c1, r1) = (
            (hi.x as usize).min(self.columns - 1),
            (hi.y as usize).min(self.rows - 1),
        );
        for r in r0..=r1 {
            for c in c0..=c1 {
                let cell_centre = origin + (Vec2::new(c as f32, r as f32) + 0.5) * self.cell_m;
                let i = r * self.columns + c;
                if self.free[i]
                    && !self.covered[i]
                    && cell_centre.distance_squared(centre) <= radius * radius
                {
                    self.covered[i] = true;
                    self.covered_count += 1;
                }
            }
        }
    }

    /// Covered share of the free floor, 0 to 1.
    pub fn fraction(&self) -> f32 {
        if self.free_count == 0 {
            0.0
        } else {
            self.covered_count as f32 / self.free_count as f32
        }
    }

    /// Number of free cells.
    pub fn free_cells(&self) -> usize {
        self.free_count
    }

    /// Number of covered cells.
    pub fn covered_cells(&self) -> usize {
        self.covered_count
    }

    /// Free floor area in square metres.
    pub fn free_area_m2(&self) -> f32 {
        self.free_count as f32 * self.cell_m * self.cell_m
    }

    /// The covered cells as a bit mask (row-major, least significant bit first), for
    /// checkpoints.
    pub fn covered_mask(&self) -> Vec<u8> {
        let mut mask = vec![0u8; self.covered.len().div_ceil(8)];
        for (i, _) in self.covered.iter().enumerate().filter(|(_, c)| **c) {
            mask[i / 8] |= 1 << (i % 8);
        }
        mask
    }

    /// Restores the covered cells from [`CoverageGrid::covered_mask`] of the same grid.
    pub fn restore_mask(&mut self, mask: &[u8]) -> Result<(), String> {
        if mask.len() != self.covered.len().div_ceil(8) {
            return Err(format!(
                "coverage mask of {} bytes does not fit a grid of {} cells",
                mask.len(),
                self.covered.len()
            ));
        }
        let mut covered_count = 0;
        for (i, cell) in self.covered.iter_mut().enumerate() {
            *cell = mask[i / 8] & (1 << (i % 8)) != 0;
            if *cell && !self.free[i] {
                return Err(format!(
                    "coverage mask marks cell {i}, which is not free floor"
                ));
            }
            covered_count += usize::from(*cell);
        }
        self.covered_count = covered_count;
        Ok(())
    }

    /// Whether cell (`column`, `row`) is free floor.
    pub fn is_free(&self, column: usize, row: usize) -> bool {
        self.free[row * self.columns + column]
    }

    /// Whether cell (`column`, `row`) has been covered.
    pub fn is_covered(&self, column: usize, row: usize) -> bool {
        self.covered[row * self.columns + column]
    }
}
