//! A world compiled for casting rays and moving discs: its shapes as prisms, indexed by a
//! uniform grid.

use glam::Vec2;

use crate::grid::{Grid, Mailbox};
use crate::prism::{Aabb, Footprint, Prism};
use crate::world::{Shape, World};

/// Side of a grid cell in metres: about the size of the smaller shapes, so a cell holds few.
const GRID_CELL_M: f32 = 0.5;

/// A [`World`] ready for simulation.
#[derive(Debug, Clone)]
pub struct Scene {
    world: World,
    pub(crate) prisms: Vec<Prism>,
    pub(crate) grid: Grid,
    pub(crate) floor: Aabb,
}

impl Scene {
    /// Compiles `world`. The world should have passed validation ([`crate::parse_world`]).
    pub fn new(world: World) -> Self {
        let prisms: Vec<Prism> = world
            .shapes
            .iter()
            .enumerate()
            .flat_map(|(index, shape)| prisms_of(shape, index as u32))
            .collect();
        let floor = Aabb {
            min: Vec2::from(world.floor.min),
            max: Vec2::from(world.floor.max),
        };
        let mut bounds = floor;
        for prism in &prisms {
            let b = prism.footprint.aabb();
            bounds = Aabb {
                min: bounds.min.min(b.min),
                max: bounds.max.max(b.max),
            };
        }
        let grid = Grid::new(&prisms, bounds, GRID_CELL_M);
        Self {
            world,
            prisms,
            grid,
            floor,
        }
    }

    /// The world this scene was compiled from.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// A fresh mailbox for this scene's grid queries.
    pub(crate) fn mailbox(&self) -> Mailbox {
        Mailbox::new(self.prisms.len())
    }

    /// Index of a shape that a disc of `radius` and `height` at `centre` overlaps, or `None`
    /// if it stands free. Shapes whose underside is above `height` (a table top) do not count.
    pub fn disc_overlap(&self, centre: Vec2, radius: f32, height: f32) -> Option<usize> {
        self.prisms
            .iter()
            .filter(|p| p.z_min < height)
            .find(|p| p.footprint.distance(centre) < radius)
            .map(|p| p.shape as usize)
    }

    /// Whether a point of the floor is free of every shape that reaches below `height`.
    pub fn point_is_free(&self, point: Vec2, height: f32) -> bool {
        let floor = &self.floor;
        point.cmpge(floor.min).all()
            && point.cmple(floor.max).all()
            && self
                .prisms
                .iter()
                .all(|p| p.z_min >= height || p.footprint.distance(point) > 0.0)
    }
}

/// The prisms a shape is made of.
fn prisms_of(shape: &Shape, index: u32) -> Vec<Prism> {
    let prism = |footprint, z_min, z_max| Prism {
        footprint,
        z_min,
        z_max,
        shape: index,
    };
    match shape {
        Shape::Wall(w) => {
            let (from, to) = (Vec2::from(w.from), Vec2::from(w.to));
            let along = to - from;
            let yaw = libm::atan2f(along.y, along.x);
            let size = Vec2::new(along.length() + w.thickness, w.thickness);
            vec![prism(
                Footprint::rect((from + to) * 0.5, size, yaw),
                0.0,
                w.height,
            )]
        }
        Shape::Box(b) => {
            vec![prism(
                Footprint::rect(Vec2::from(b.centre), Vec2::from(b.size), b.yaw),
                0.0,
                b.height,
            )]
        }
        Shape::Cylinder(c) => {
            vec![prism(
                Footprint::Circle {
                    centre: Vec2::from(c.centre),
                    radius: c.radius,
                },
                0.0,
                c.height,
            )]
        }
        Shape::Table(t) => {
            let centre = Vec2::from(t.centre);
            let size = Vec2::from(t.size);
            let under_top = t.height - t.top_thickness;
            let mut parts = vec![prism(
                Footprint::rect(centre, size, t.yaw),
                under_top,
                t.height,
            )];
            let axis = Vec2::new(libm::cosf(t.yaw), libm::sinf(t.yaw));
            let leg = size * 0.5 - Vec2::splat(t.leg_inset + t.leg_radius);
            for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
                let local = Vec2::new(sx * leg.x, sy * leg.y);
                let at = centre + axis * local.x + axis.perp() * local.y;
                parts.push(prism(
                    Footprint::Circle {
                        centre: at,
                        radius: t.leg_radius,
                    },
                    0.0,
                    under_top,
                ));
            }
            parts
        }
    }
}
