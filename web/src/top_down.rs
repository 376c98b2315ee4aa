//! The top-down view, drawn where the paper drew SLAM maps: the world (walls, boxes,
//! cylinders, tables as a top on legs), the coverage grid filling in as the robot explores, the
//! exploration path of the whole run with collision points, and the robot with its heading,
//! its three IR rays and the depth camera's field of view.

use core::f64::consts::TAU;

use mdrl_core::Pose;
use mdrl_sim::range_sensors::RangeSensors;
use mdrl_sim::{CoverageGrid, Shape, SimConfig, World};
use web_sys::CanvasRenderingContext2d;

/// What one frame of the view shows.
pub struct Scene<'a> {
    /// The world.
    pub world: &'a World,
    /// The coverage grid.
    pub coverage: &'a CoverageGrid,
    /// The path so far.
    pub path: &'a [[f32; 2]],
    /// Where moves were blocked.
    pub collisions: &'a [[f32; 2]],
    /// The robot's pose.
    pub pose: Pose,
    /// The last IR readings `[left, centre, right]`, metres.
    pub ranges: Option<[f32; 3]>,
    /// The IR sensors' geometry.
    pub range_sensors: &'a RangeSensors,
    /// The robot's and the camera's geometry.
    pub sim: &'a SimConfig,
}

/// World metres to canvas pixels: uniform scale, y up, the floor centred with a margin.
#[derive(Debug, Clone, Copy)]
pub struct Projection {
    scale: f64,
    origin: [f64; 2],
    height: f64,
}

impl Projection {
    /// The projection that fits `world`'s floor into `width` × `height` pixels.
    pub fn fit(world: &World, width: f64, height: f64) -> Self {
        let [w, h] = world.floor.size().map(f64::from);
        let margin = 10.0;
        let scale = ((width - 2.0 * margin) / w)
            .min((height - 2.0 * margin) / h)
            .max(1e-3);
        let origin = [
            (width - w * scale) / 2.0 - f64::from(world.floor.min[0]) * scale,
            (height - h * scale) / 2.0 - f64::from(world.floor.min[1]) * scale,
        ];
        Self {
            scale,
            origin,
            height,
        }
    }

    /// Canvas pixel of world point `p`.
    pub fn point(&self, p: [f32; 2]) -> (f64, f64) {
        (
            self.origin[0] + f64::from(p[0]) * self.scale,
            self.height - (self.origin[1] + f64::from(p[1]) * self.scale),
        )
    }

    /// Pixels of `metres`.
    pub fn length(&self, metres: f32) -> f64 {
        f64::from(metres) * self.scale
    }
}

const FLOOR: &str = "#fbfaf7";
const SOLID: &str = "#5b6472";
const TABLE_TOP: &str = "rgba(120, 94, 60, 0.25)";
const COVERED: &str = "rgba(86, 180, 120, 0.28)";
const PATH: &str = "#2f6fdf";
const COLLISION: &str = "#d6453d";
const ROBOT: &str = "#1d2430";
const IR_RAY: &str = "rgba(214, 69, 61, 0.8)";
const FOV: &str = "rgba(47, 111, 223, 0.12)";

/// Draws `scene` into a `width` × `height` canvas.
pub fn draw(ctx: &CanvasRenderingContext2d, scene: &Scene<'_>, width: f64, height: f64) {
    let view = Projection::fit(scene.world, width, height);
    ctx.clear_rect(0.0, 0.0, width, height);
    let floor = scene.world.floor;
    polygon(
        ctx,
        &view,
        &[
            floor.min,
            [floor.max[0], floor.min[1]],
            floor.max,
            [floor.min[0], floor.max[1]],
        ],
    );
    ctx.set_fill_style_str(FLOOR);
    ctx.fill();
    // Everything else stays on the floor (the camera's field of view would reach past walls).
    ctx.save();
    ctx.clip();
    draw_coverage(ctx, &view, scene.coverage);
    for shape in &scene.world.shapes {
        draw_shape(ctx, &view, shape);
    }
    draw_path(ctx, &view, scene.path);
    ctx.set_fill_style_str(COLLISION);
    for &c in scene.collisions {
        let (x, y) = view.point(c);
        ctx.fill_rect(x - 2.0, y - 2.0, 4.0, 4.0);
    }
    draw_robot(ctx, &view, scene);
    ctx.restore();
}

fn polygon(ctx: &CanvasRenderingContext2d, view: &Projection, points: &[[f32; 2]]) {
    ctx.begin_path();
    for (i, &p) in points.iter().enumerate() {
        let (x, y) = view.point(p);
        if i == 0 {
            ctx.move_to(x, y);
        } else {
            ctx.line_to(x, y);
        }
    }
    ctx.close_path();
}

/// The corners of a `size` rectangle centred at `centre`, turned by `yaw`.
fn rectangle(centre: [f32; 2], size: [f32; 2], yaw: f32) -> [[f32; 2]; 4] {
    let (s, c) = yaw.sin_cos();
    let [hx, hy] = [size[0] / 2.0, size[1] / 2.0];
    [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]
        .map(|[x, y]| [centre[0] + c * x - s * y, centre[1] + s * x + c * y])
}

fn circle(ctx: &CanvasRenderingContext2d, view: &Projection, centre: [f32; 2], radius: f32) {
    let (x, y) = view.point(centre);
    ctx.begin_path();
    let _ = ctx.arc(x, y, view.length(radius).max(1.0), 0.0, TAU);
}

fn draw_shape(ctx: &CanvasRenderingContext2d, view: &Projection, shape: &Shape) {
    ctx.set_fill_style_str(SOLID);
    match shape {
        Shape::Wall(w) => {
            let (dx, dy) = (w.to[0] - w.from[0], w.to[1] - w.from[1]);
            let length = (dx * dx + dy * dy).sqrt();
            let centre = [(w.from[0] + w.to[0]) / 2.0, (w.from[1] + w.to[1]) / 2.0];
            polygon(
                ctx,
                view,
                &rectangle(centre, [length, w.thickness], dy.atan2(dx)),
            );
            ctx.fill();
        }
        Shape::Box(b) => {
            polygon(ctx, view, &rectangle(b.centre, b.size, b.yaw));
            ctx.fill();
        }
        Shape::Cylinder(c) => {
            circle(ctx, view, c.centre, c.radius);
            ctx.fill();
        }
        Shape::Table(t) => {
            // The top (which the IR sensors pass under) is drawn light; the legs solid.
            polygon(ctx, view, &rectangle(t.centre, t.size, t.yaw));
            ctx.set_fill_style_str(TABLE_TOP);
            ctx.fill();
            ctx.set_stroke_style_str(SOLID);
            ctx.set_line_width(1.0);
            ctx.stroke();
            ctx.set_fill_style_str(SOLID);
            let inset = t.leg_inset + t.leg_radius;
            let legs = rectangle(
                t.centre,
                [t.size[0] - 2.0 * inset, t.size[1] - 2.0 * inset],
                t.yaw,
            );
            for leg in legs {
                circle(ctx, view, leg, t.leg_radius);
                ctx.fill();
            }
        }
    }
}

fn draw_coverage(ctx: &CanvasRenderingContext2d, view: &Projection, grid: &CoverageGrid) {
    ctx.set_fill_style_str(COVERED);
    let side = view.length(grid.cell_m);
    for row in 0..grid.rows {
        for column in 0..grid.columns {
            if grid.is_covered(column, row) {
                let corner = [
                    grid.origin[0] + column as f32 * grid.cell_m,
                    grid.origin[1] + (row + 1) as f32 * grid.cell_m,
                ];
                let (x, y) = view.point(corner);
                ctx.fill_rect(x, y, side + 0.5, side + 0.5);
            }
        }
    }
}

fn draw_path(ctx: &CanvasRenderingContext2d, view: &Projection, path: &[[f32; 2]]) {
    if path.len() < 2 {
        return;
    }
    ctx.begin_path();
    let (x, y) = view.point(path[0]);
    ctx.move_to(x, y);
    for &p in &path[1..] {
        let (x, y) = view.point(p);
        ctx.line_to(x, y);
    }
    ctx.set_stroke_style_str(PATH);
    ctx.set_line_width(1.5);
    ctx.stroke();
}

fn draw_robot(ctx: &CanvasRenderingContext2d, view: &Projection, scene: &Scene<'_>) {
    let pose = scene.pose;
    let at = [pose.x, pose.y];
    // The camera's horizontal field of view, out to its range.
    let camera = &scene.sim.camera;
    let half = camera.horizontal_fov_deg.to_radians() / 2.0;
    let reach = camera.max_range_m.min(2.5);
    let (cx, cy) = view.point(at);
    ctx.begin_path();
    ctx.move_to(cx, cy);
    for k in 0..=16 {
        let a = pose.yaw - half + 2.0 * half * k as f32 / 16.0;
        let (x, y) = view.point([pose.x + reach * a.cos(), pose.y + reach * a.sin()]);
        ctx.line_to(x, y);
    }
    ctx.close_path();
    ctx.set_fill_style_str(FOV);
    ctx.fill();
    // The three IR rays, as long as they read.
    if let Some(ranges) = scene.ranges {
        ctx.set_stroke_style_str(IR_RAY);
        ctx.set_line_width(1.5);
        for (i, &range) in ranges.iter().enumerate() {
            let (origin, dir) = scene.range_sensors.ray(pose, i);
            let end = origin + dir * range;
            let (x0, y0) = view.point(origin.to_array());
            let (x1, y1) = view.point(end.to_array());
            ctx.begin_path();
            ctx.move_to(x0, y0);
            ctx.line_to(x1, y1);
            ctx.stroke();
        }
    }
    // The body and its heading.
    let radius = scene.sim.robot.radius_m;
    circle(ctx, view, at, radius);
    ctx.set_fill_style_str("#ffffff");
    ctx.fill();
    ctx.set_stroke_style_str(ROBOT);
    ctx.set_line_width(2.0);
    ctx.stroke();
    let (hx, hy) = view.point([
        pose.x + radius * pose.yaw.cos(),
        pose.y + radius * pose.yaw.sin(),
    ]);
    ctx.begin_path();
    ctx.move_to(cx, cy);
    ctx.line_to(hx, hy);
    ctx.stroke();
}
