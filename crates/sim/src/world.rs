//! The world a simulated robot lives in: a floor, a start pose and shapes standing on the
//! floor. This is the file format of `worlds/*.json` (see `worlds/README.md`); reading and
//! validating it lives in [`crate::world_file`].

use mdrl_core::Pose;
use serde::{Deserialize, Serialize};

/// A floor plan with a start pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// Short name, the file's stem for shipped worlds (`simple`, `complex`, `lab`).
    pub name: String,
    /// One line for people choosing a world.
    pub description: String,
    /// The rectangle of floor; the robot cannot leave it.
    pub floor: Floor,
    /// Where the robot starts. It is never put anywhere else afterwards (learning is
    /// non-episodic, SPEC section 1).
    pub start: Pose,
    /// Everything standing on the floor.
    pub shapes: Vec<Shape>,
}

/// An axis-aligned rectangle of floor, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Floor {
    /// The corner with the smallest x and y.
    pub min: [f32; 2],
    /// The corner with the largest x and y.
    pub max: [f32; 2],
}

impl Floor {
    /// Width (x) and depth (y) in metres.
    pub fn size(&self) -> [f32; 2] {
        [self.max[0] - self.min[0], self.max[1] - self.min[1]]
    }
}

/// One object of a world. All stand on the floor; a table's top floats on its legs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Shape {
    /// A straight wall along a centre line.
    Wall(Wall),
    /// A box, rotated about its centre.
    Box(BoxShape),
    /// An upright cylinder.
    Cylinder(Cylinder),
    /// A table: a thin top at a height on four round legs.
    Table(Table),
}

impl Shape {
    /// The shape's kind as written in the file.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Wall(_) => "wall",
            Self::Box(_) => "box",
            Self::Cylinder(_) => "cylinder",
            Self::Table(_) => "table",
        }
    }
}

/// A wall: a box of `thickness` around the segment `from`–`to`, extended by half its thickness
/// at each end so that two walls meeting at a point close the corner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// One end of the centre line, metres.
    pub from: [f32; 2],
    /// The other end of the centre line, metres.
    pub to: [f32; 2],
    /// Thickness in metres.
    pub thickness: f32,
    /// Height in metres.
    pub height: f32,
}

/// A box standing on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxShape {
    /// Centre of the footprint, metres.
    pub centre: [f32; 2],
    /// Footprint size along its own x and y axes, metres.
    pub size: [f32; 2],
    /// Rotation of the footprint about its centre, radians counter-clockwise.
    #[serde(default)]
    pub yaw: f32,
    /// Height in metres.
    pub height: f32,
}

/// An upright cylinder (a pillar, a bin, a person's legs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cylinder {
    /// Centre, metres.
    pub centre: [f32; 2],
    /// Radius, metres.
    pub radius: f32,
    /// Height in metres.
    pub height: f32,
}

/// A table: a top whose upper face is at `height`, on four cylindrical legs at the corners.
/// The IR sensors (0.10 m up) see only the legs; the camera sees legs and top. That
/// difference is why the paper fuses the two.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Centre of the top, metres.
    pub centre: [f32; 2],
    /// Size of the top along its own x and y axes, metres.
    pub size: [f32; 2],
    /// Rotation about the centre, radians counter-clockwise.
    #[serde(default)]
    pub yaw: f32,
    /// Height of the top's upper face, metres (a desk: 0.75).
    pub height: f32,
    /// Thickness of the top, metres.
    #[serde(default = "Table::default_top_thickness")]
    pub top_thickness: f32,
    /// Radius of each leg, metres.
    #[serde(default = "Table::default_leg_radius")]
    pub leg_radius: f32,
    /// Gap between a leg and the top's edges, metres.
    #[serde(default = "Table::default_leg_inset")]
    pub leg_inset: f32,
}

impl Table {
    /// Thickness of a table top when the file gives none, metres.
    pub const DEFAULT_TOP_THICKNESS_M: f32 = 0.04;
    /// Radius of a leg when the file gives none, metres.
    pub const DEFAULT_LEG_RADIUS_M: f32 = 0.025;
    /// Gap between a leg and the top's edges when the file gives none, metres.
    pub const DEFAULT_LEG_INSET_M: f32 = 0.05;

    fn default_top_thickness() -> f32 {
        Self::DEFAULT_TOP_THICKNESS_M
    }
    fn default_leg_radius() -> f32 {
        Self::DEFAULT_LEG_RADIUS_M
    }
    fn default_leg_inset() -> f32 {
        Self::DEFAULT_LEG_INSET_M
    }
}
