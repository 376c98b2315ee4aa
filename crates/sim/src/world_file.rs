//! Reading `worlds/*.json`: parse, then check that the world can exist. Every error names the
//! file, the object (`shapes[3]`) and the field (`shapes[3].size[0]`), because a world author
//! fixing a typo should not have to guess where it is.

use std::path::Path;

use glam::Vec2;
use mdrl_core::{Pose, RobotConfig};
use serde::Deserialize;

use crate::scene::Scene;
use crate::world::{BoxShape, Cylinder, Floor, Shape, Table, Wall, World};

/// The longest side a floor may have, metres: the coverage grid has one cell per 0.25 m, and a
/// typo like `3000` should be an error, not a gigabyte.
pub const MAX_FLOOR_SIDE_M: f32 = 200.0;

/// A world file that cannot be read or cannot exist.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorldError {
    /// The file (or other source) the world came from.
    pub file: String,
    /// Where in it: `shapes[2].size[0]`, `start`, or empty for the whole file.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl WorldError {
    fn new(file: &str, path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: file.to_string(),
            path: path.into(),
            message: message.into(),
        }
    }
}

impl core::fmt::Display for WorldError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(f, "{}: {}: {}", self.file, self.path, self.message)
        }
    }
}

impl std::error::Error for WorldError {}

/// The top level of a world file, parsed straight from the text so that every error, even a
/// number out of range, comes with the path of its field.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WorldFile {
    name: String,
    #[serde(default)]
    description: String,
    floor: FloorFile,
    start: StartFile,
    #[serde(default)]
    shapes: Vec<ShapeFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FloorFile {
    min: [f32; 2],
    max: [f32; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartFile {
    x: f32,
    y: f32,
    #[serde(default)]
    yaw: f32,
}

/// Every field any shape may have; [`ShapeFile::into_shape`] checks which belong to its kind.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ShapeFile {
    #[serde(rename = "type")]
    kind: Option<String>,
    from: Option<[f32; 2]>,
    to: Option<[f32; 2]>,
    thickness: Option<f32>,
    centre: Option<[f32; 2]>,
    size: Option<[f32; 2]>,
    yaw: Option<f32>,
    radius: Option<f32>,
    height: Option<f32>,
    top_thickness: Option<f32>,
    leg_radius: Option<f32>,
    leg_inset: Option<f32>,
}

/// The fields of each kind of shape: required, then optional.
const KINDS: [(&str, &[&str], &[&str]); 4] = [
    ("wall", &["from", "to", "thickness", "height"], &[]),
    ("box", &["centre", "size", "height"], &["yaw"]),
    ("cylinder", &["centre", "radius", "height"], &[]),
    (
        "table",
        &["centre", "size", "height"],
        &["yaw", "top_thickness", "leg_radius", "leg_inset"],
    ),
];

impl ShapeFile {
    fn present(&self) -> [(&'static str, bool); 11] {
        [
            ("from", self.from.is_some()),
            ("to", self.to.is_some()),
            ("thickness", self.thickness.is_some()),
            ("centre", self.centre.is_some()),
            ("size", self.size.is_some()),
            ("yaw", self.yaw.is_some()),
            ("radius", self.radius.is_some()),
            ("height", self.height.is_some()),
            ("top_thickness", self.top_thickness.is_some()),
            ("leg_radius", self.leg_radius.is_some()),
            ("leg_inset", self.leg_inset.is_some()),
        ]
    }

    fn into_shape(self, file: &str, path: &str) -> Result<Shape, WorldError> {
        let names = || KINDS.iter().map(|k| k.0).collect::<Vec<_>>().join(", ");
        let Some(kind) = self.kind.as_deref() else {
            return Err(WorldError::new(
                file,
                format!("{path}.type"),
                format!("missing: one of {}", names()),
            ));
        };
        let Some(&(kind, required, optional)) = KINDS.iter().find(|k| k.0 == kind) else {
            return Err(WorldError::new(
                file,
                format!("{path}.type"),
                format!("unknown shape \"{kind}\", expected one of {}", names()),
            ));
        };
        for (field, present) in self.present() {
            if present && !required.contains(&field) && !optional.contains(&field) {
                return Err(WorldError::new(
                    file,
                    format!("{path}.{field}"),
                    format!("a {kind} has no field `{field}`"),
                ));
            }
            if !present && required.contains(&field) {
                return Err(WorldError::new(
                    file,
                    format!("{path}.{field}"),
                    format!("missing: a {kind} needs {}", required.join(", ")),
                ));
            }
        }
        // Every required field is present from here on.
        let f = |v: Option<f32>| v.unwrap_or_default();
        let p = |v: Option<[f32; 2]>| v.unwrap_or_default();
        Ok(match kind {
            "wall" => Shape::Wall(Wall {
                from: p(self.from),
                to: p(self.to),
                thickness: f(self.thickness),
                height: f(self.height),
            }),
            "box" => Shape::Box(BoxShape {
                centre: p(self.centre),
                size: p(self.size),
                yaw: f(self.yaw),
                height: f(self.height),
            }),
            "cylinder" => Shape::Cylinder(Cylinder {
                centre: p(self.centre),
                radius: f(self.radius),
                height: f(self.height),
            }),
            _ => Shape::Table(Table {
                centre: p(self.centre),
                size: p(self.size),
                yaw: f(self.yaw),
                height: f(self.height),
                top_thickness: self.top_thickness.unwrap_or(Table::DEFAULT_TOP_THICKNESS_M),
                leg_radius: self.leg_radius.unwrap_or(Table::DEFAULT_LEG_RADIUS_M),
                leg_inset: self.leg_inset.unwrap_or(Table::DEFAULT_LEG_INSET_M),
            }),
        })
    }
}

/// Reads and validates a world from a file.
pub fn load_world(path: &Path) -> Result<World, WorldError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| WorldError::new(&file, "", format!("cannot read: {e}")))?;
    parse_world(&text, &file)
}

/// Parses and validates a world from JSON text; `file` names its source in errors.
pub fn parse_world(text: &str, file: &str) -> Result<World, WorldError> {
    let top: WorldFile = serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(
        text,
    ))
    .map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        WorldError::new(file, path, e.into_inner().to_string())
    })?;
    let mut shapes = Vec::with_capacity(top.shapes.len());
    for (index, shape) in top.shapes.into_iter().enumerate() {
        shapes.push(shape.into_shape(file, &format!("shapes[{index}]"))?);
    }
    let world = World {
        name: top.name,
        description: top.description,
        floor: Floor {
            min: top.floor.min,
            max: top.floor.max,
        },
        start: Pose {
            x: top.start.x,
            y: top.start.y,
            yaw: top.start.yaw,
        },
        shapes,
    };
    validate(&world, file)?;
    let world = World {
        start: Pose::new(world.start.x, world.start.y, world.start.yaw),
        ..world
    };
    let robot = RobotConfig::default();
    check_start(
        &Scene::new(world.clone()),
        robot.radius_m,
        robot.height_m,
        file,
    )?;
    Ok(world)
}

/// Checks one number; `path` names it in the error.
struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    fn finite(&self, path: String, v: f32) -> Result<(), WorldError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(WorldError::new(
                self.file,
                path,
                format!("must be a finite number, got {v}"),
            ))
        }
    }
    fn point(&self, path: &str, p: [f32; 2]) -> Result<(), WorldError> {
        self.finite(format!("{path}[0]"), p[0])?;
        self.finite(format!("{path}[1]"), p[1])
    }
    fn positive(&self, path: String, v: f32) -> Result<(), WorldError> {
        self.finite(path.clone(), v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(WorldError::new(
                self.file,
                path,
                format!("must be positive, got {v}"),
            ))
        }
    }
    fn size(&self, path: &str, s: [f32; 2]) -> Result<(), WorldError> {
        self.positive(format!("{path}[0]"), s[0])?;
        self.positive(format!("{path}[1]"), s[1])
    }
}

fn validate(world: &World, file: &str) -> Result<(), WorldError> {
    let check = Check { file };
    if world.name.trim().is_empty() {
        return Err(WorldError::new(file, "name", "must not be empty"));
    }
    check.point("floor.min", world.floor.min)?;
    check.point("floor.max", world.floor.max)?;
    for axis in 0..2 {
        let side = world.floor.max[axis] - world.floor.min[axis];
        if side <= 0.0 {
            return Err(WorldError::new(
                file,
                format!("floor.max[{axis}]"),
                "must be greater than floor.min",
            ));
        }
        if side > MAX_FLOOR_SIDE_M {
            return Err(WorldError::new(
                file,
                format!("floor.max[{axis}]"),
                format!("floor side of {side} m exceeds {MAX_FLOOR_SIDE_M} m"),
            ));
        }
    }
    check.finite("start.x".into(), world.start.x)?;
    check.finite("start.y".into(), world.start.y)?;
    check.finite("start.yaw".into(), world.start.yaw)?;
    for (index, shape) in world.shapes.iter().enumerate() {
        let at = |field: &str| format!("shapes[{index}].{field}");
        match shape {
            Shape::Wall(w) => {
                check.point(&at("from"), w.from)?;
                check.point(&at("to"), w.to)?;
                check.positive(at("thickness"), w.thickness)?;
                check.positive(at("height"), w.height)?;
                if Vec2::from(w.from) == Vec2::from(w.to) {
                    return Err(WorldError::new(
                        file,
                        at("to"),
                        "must differ from `from`: a wall needs a length",
                    ));
                }
            }
            Shape::Box(b) => {
                check.point(&at("centre"), b.centre)?;
                check.size(&at("size"), b.size)?;
                check.finite(at("yaw"), b.yaw)?;
                check.positive(at("height"), b.height)?;
            }
            Shape::Cylinder(c) => {
                check.point(&at("centre"), c.centre)?;
                check.positive(at("radius"), c.radius)?;
                check.positive(at("height"), c.height)?;
            }
            Shape::Table(t) => {
                check.point(&at("centre"), t.centre)?;
                check.size(&at("size"), t.size)?;
                check.finite(at("yaw"), t.yaw)?;
                check.positive(at("height"), t.height)?;
                check.positive(at("top_thickness"), t.top_thickness)?;
                check.positive(at("leg_radius"), t.leg_radius)?;
                check.finite(at("leg_inset"), t.leg_inset)?;
                if t.leg_inset < 0.0 {
                    return Err(WorldError::new(
                        file,
                        at("leg_inset"),
                        format!("must be ≥ 0, got {}", t.leg_inset),
                    ));
                }
                if t.top_thickness >= t.height {
                    return Err(WorldError::new(
                        file,
                        at("top_thickness"),
                        "must be less than the table's height",
                    ));
                }
                let leg_span = 2.0 * (t.leg_inset + t.leg_radius);
                if leg_span > t.size[0].min(t.size[1]) {
                    return Err(WorldError::new(
                        file,
                        at("leg_radius"),
                        "legs with this radius and inset do not fit under the top",
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Checks that a robot of `radius` and `height` fits at the world's start pose.
pub(crate) fn check_start(
    scene: &Scene,
    radius: f32,
    height: f32,
    file: &str,
) -> Result<(), WorldError> {
    let world = scene.world();
    let start = Vec2::new(world.start.x, world.start.y);
    let floor = &world.floor;
    let inside = start.x - radius >= floor.min[0]
        && start.x + radius <= floor.max[0]
        && start.y - radius >= floor.min[1]
        && start.y + radius <= floor.max[1];
    if !inside {
        return Err(WorldError::new(
            file,
            "start",
            format!(
                "the robot (radius {radius} m) does not fit on the floor at ({}, {})",
                start.x, start.y
            ),
        ));
    }
    if let Some(shape) = scene.disc_overlap(start, radius, height) {
        return Err(WorldError::new(
            file,
            "start",
            format!(
                "the robot (radius {radius} m) at ({}, {}) overlaps shapes[{shape}] ({})",
                start.x,
                start.y,
                world.shapes[shape].kind()
            ),
        ));
    }
    Ok(())
}
