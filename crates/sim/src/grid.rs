//! A uniform grid over the world's prisms, so that a ray or a move tests only the prisms near
//! it and a frame's cost grows with what is in view, not with the size of the world.

use glam::Vec2;

use crate::prism::{Aabb, Prism};

/// Cells of `cell` metres; each lists the prisms whose bounding box overlaps it.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    origin: Vec2,
    inv_cell: f32,
    nx: usize,
    ny: usize,
    /// `items[starts[c]..starts[c + 1]]` are the prisms of cell `c` (row-major).
    starts: Vec<u32>,
    items: Vec<u32>,
}

/// Marks prisms already returned by one query, so that a prism spanning many cells is
/// returned once. One stamp per prism instead of clearing a set each query.
#[derive(Debug, Clone, Default)]
pub(crate) struct Mailbox {
    stamps: Vec<u32>,
    epoch: u32,
}

impl Mailbox {
    pub fn new(prisms: usize) -> Self {
        Self {
            stamps: vec![0; prisms],
            epoch: 0,
        }
    }

    fn next_epoch(&mut self) {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.stamps.fill(0);
            self.epoch = 1;
        }
    }
}

/// The buffers a grid query reuses: its mailbox and the prisms it found. The range sensors,
/// the motion and the bumpers of one body query one after the other, so they share one.
#[derive(Debug, Clone)]
pub(crate) struct GridScratch {
    pub mailbox: Mailbox,
    pub candidates: Vec<u32>,
}

impl GridScratch {
    /// Buffers for a world of `prisms` prisms.
    pub fn new(prisms: usize) -> Self {
        Self {
            mailbox: Mailbox::new(prisms),
            candidates: Vec::new(),
        }
    }
}

impl Grid {
    pub fn new(prisms: &[Prism], bounds: Aabb, cell: f32) -> Self {
        let size = bounds.max - bounds.min;
        let nx = ((size.x / cell).ceil() as usize).max(1);
        let ny = ((size.y / cell).ceil() as usize).max(1);
        let mut grid = Self {
            origin: bounds.min,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            starts: vec![],
            items: vec![],
        };
        let mut cells: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (index, prism) in prisms.iter().enumerate() {
            let (x0, y0, x1, y1) = grid.cell_range(prism.footprint.aabb());
            for y in y0..=y1 {
                for x in x0..=x1 {
                    cells[y * nx + x].push(index as u32);
                }
            }
        }
        grid.starts.push(0);
        for cell in cells {
            grid.items.extend(cell);
            grid.starts.push(grid.items.len() as u32);
        }
        grid
    }

    /// Inclusive cell index ranges covering `aabb`, clamped to the grid.
    fn cell_range(&self, aabb: Aabb) -> (usize, usize, usize, usize) {
        let clamp = |v: f32, n: usize| (v.max(0.0) as usize).min(n - 1);
        let lo = (aabb.min - self.origin) * self.inv_cell;
        let hi = (aabb.max - self.origin) * self.inv_cell;
        (
            clamp(lo.x, self.nx),
            clamp(lo.y, self.ny),
            clamp(hi.x, self.nx),
            clamp(hi.y, self.ny),
        )
    }

    /// Puts into `out` (cleared first) every prism whose cells overlap `aabb`, once each.
    pub fn query(&self, aabb: Aabb, mailbox: &mut Mailbox, out: &mut Vec<u32>) {
        out.clear();
        mailbox.next_epoch();
        let (x0, y0, x1, y1) = self.cell_range(aabb);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let c = y * self.nx + x;
                for &item in &self.items[self.starts[c] as usize..self.starts[c + 1] as usize] {
                    let stamp = &mut mailbox.stamps[item as usize];
                    if *stamp != mailbox.epoch {
                        *stamp = mailbox.epoch;
                        out.push(item);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prism::Footprint;

    #[test]
    fn query_returns_nearby_prisms_once() {
        let prisms: Vec<Prism> = (0..10)
            .map(|i| Prism {
                footprint: Footprint::Circle {
                    centre: Vec2::new(i as f32, 0.0),
                    radius: 0.2,
                },
                z_min: 0.0,
                z_max: 1.0,
                shape: i,
            })
            .chain(std::iter::once(Prism {
                footprint: Footprint::rect(Vec2::new(5.0, 2.0), Vec2::new(10.0, 0.1), 0.0),
                z_min: 0.0,
                z_max: 1.0,
                shape: 10,
            }))
            .collect();
        let bounds = Aabb {
            min: Vec2::new(-1.0, -1.0),
            max: Vec2::new(11.0, 3.0),
        };
        let grid = Grid::new(&prisms, bounds, 0.5);
        let mut mailbox = Mailbox::new(prisms.len());
        let mut out = Vec::new();
        grid.query(
            Aabb {
                min: Vec2::new(2.8, -0.5),
                max: Vec2::new(4.2, 2.5),
            },
            &mut mailbox,
            &mut out,
        );
        out.sort();
        assert_eq!(
            out,
            vec![3, 4, 10],
            "two pillars and the long wall, the wall once"
        );
    }
}
