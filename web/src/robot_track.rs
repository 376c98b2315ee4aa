//! The real robot's path, drawn the way the viewer draws the simulated one. The robot knows no
//! map, only its odometry from where it connected, so the view fits itself to the path so far
//! (at least 2 m across) with a 0.5 m grid. It shows the path, the collision points, the robot
//! with its heading, and its three IR rays, from the server's `GET /api/robot/events` states.

use core::f64::consts::TAU;

use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// Where the IR sensors point, radians from the heading: left, centre, right (the robot's
/// default config, as on the real Kobuki).
fn ray_angles() -> [f32; 3] {
    mdrl_core::RangeSensorConfig::default()
        .angles_deg
        .map(f32::to_radians)
}

/// The Kobuki's radius, metres.
fn radius_m() -> f32 {
    mdrl_core::RobotConfig::default().radius_m
}

/// The odometry path of a robot, as it arrives.
#[wasm_bindgen]
#[derive(Debug, Default, Clone)]
pub struct RobotTrack {
    path: Vec<[f32; 2]>,
    collisions: Vec<[f32; 2]>,
    yaw: f32,
    ranges: Option<[f32; 3]>,
}

#[wasm_bindgen]
impl RobotTrack {
    /// An empty track.
    #[wasm_bindgen(constructor)]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one state: the odometry pose, whether the step collided, and the IR ranges
    /// (negative when unknown).
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        x: f32,
        y: f32,
        yaw: f32,
        collided: bool,
        left: f32,
        centre: f32,
        right: f32,
    ) {
        if self.path.last() != Some(&[x, y]) {
            self.path.push([x, y]);
        }
        if collided {
            self.collisions.push([x, y]);
        }
        self.yaw = yaw;
        self.ranges =
            (left >= 0.0 && centre >= 0.0 && right >= 0.0).then_some([left, centre, right]);
    }

    /// Points on the path so far.
    pub fn len(&self) -> usize {
        self.path.len()
    }

    /// Whether nothing has arrived yet.
    pub fn is_empty(&self) -> bool {
        self.path.is_empty()
    }

    /// Forgets the path.
    pub fn clear(&mut self) {
        self.path.clear();
        self.collisions.clear();
    }

    /// Draws the track into a `width` × `height` canvas.
    pub fn draw(&self, ctx: &CanvasRenderingContext2d, width: f64, height: f64) {
        ctx.clear_rect(0.0, 0.0, width, height);
        let (min, max) = self.bounds();
        let margin = 12.0;
        let scale = ((width - 2.0 * margin) / f64::from(max[0] - min[0]))
            .min((height - 2.0 * margin) / f64::from(max[1] - min[1]));
        let centre = [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0];
        let px = |p: [f32; 2]| {
            (
                width / 2.0 + f64::from(p[0] - centre[0]) * scale,
                height / 2.0 - f64::from(p[1] - centre[1]) * scale,
            )
        };
        // A 0.5 m grid, so distances can be read.
        ctx.set_stroke_style_str("#eee");
        ctx.set_line_width(1.0);
        let step = 0.5_f32;
        let mut gx = (min[0] / step).floor() * step;
        while gx <= max[0] {
            let (x, _) = px([gx, 0.0]);
            ctx.begin_path();
            ctx.move_to(x, 0.0);
            ctx.line_to(x, height);
            ctx.stroke();
            gx += step;
        }
        let mut gy = (min[1] / step).floor() * step;
        while gy <= max[1] {
            let (_, y) = px([0.0, gy]);
            ctx.begin_path();
            ctx.move_to(0.0, y);
            ctx.line_to(width, y);
            ctx.stroke();
            gy += step;
        }
        if self.path.len() >= 2 {
            ctx.begin_path();
            let (x, y) = px(self.path[0]);
            ctx.move_to(x, y);
            for &p in &self.path[1..] {
                let (x, y) = px(p);
                ctx.line_to(x, y);
            }
            ctx.set_stroke_style_str("#2f6fdf");
            ctx.set_line_width(1.5);
            ctx.stroke();
        }
        ctx.set_fill_style_str("#d6453d");
        for &c in &self.collisions {
            let (x, y) = px(c);
            ctx.fill_rect(x - 2.0, y - 2.0, 4.0, 4.0);
        }
        let Some(&at) = self.path.last() else {
            return;
        };
        if let Some(ranges) = self.ranges {
            ctx.set_stroke_style_str("rgba(214, 69, 61, 0.8)");
            for (angle, range) in ray_angles().iter().zip(ranges) {
                let heading = self.yaw + angle;
                let (s, c) = heading.sin_cos();
                let from = [at[0] + radius_m() * c, at[1] + radius_m() * s];
                let to = [from[0] + range * c, from[1] + range * s];
                let ((x0, y0), (x1, y1)) = (px(from), px(to));
                ctx.begin_path();
                ctx.move_to(x0, y0);
                ctx.line_to(x1, y1);
                ctx.stroke();
            }
        }
        let (cx, cy) = px(at);
        ctx.begin_path();
        let _ = ctx.arc(cx, cy, f64::from(radius_m()) * scale, 0.0, TAU);
        ctx.set_fill_style_str("#fff");
        ctx.fill();
        ctx.set_stroke_style_str("#1d2430");
        ctx.set_line_width(2.0);
        ctx.stroke();
        let (hx, hy) = px([
            at[0] + radius_m() * self.yaw.cos(),
            at[1] + radius_m() * self.yaw.sin(),
        ]);
        ctx.begin_path();
        ctx.move_to(cx, cy);
        ctx.line_to(hx, hy);
        ctx.stroke();
    }
}

impl RobotTrack {
    /// The box the view shows: the path's, grown to at least 2 m on each side.
    pub fn bounds(&self) -> ([f32; 2], [f32; 2]) {
        let mut min = [f32::INFINITY; 2];
        let mut max = [f32::NEG_INFINITY; 2];
        for p in &self.path {
            for k in 0..2 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        if self.path.is_empty() {
            (min, max) = ([0.0; 2], [0.0; 2]);
        }
        for k in 0..2 {
            let middle = (min[k] + max[k]) / 2.0;
            let half = ((max[k] - min[k]) / 2.0 + radius_m()).max(1.0);
            min[k] = middle - half;
            max[k] = middle + half;
        }
        (min, max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_holds_the_whole_path_and_at_least_two_metres() {
        let mut track = RobotTrack::new();
        assert_eq!(track.bounds(), ([-1.0, -1.0], [1.0, 1.0]));
        track.push(0.0, 0.0, 0.0, false, -1.0, -1.0, -1.0);
        track.push(3.0, 0.5, 0.0, true, 0.5, 0.5, 0.5);
        track.push(3.0, 0.5, 1.0, false, 0.5, 0.5, 0.5);
        assert_eq!(track.len(), 2, "a turn on the spot adds no point");
        let (min, max) = track.bounds();
        assert!(min[0] <= -radius_m() && max[0] >= 3.0 + radius_m());
        assert!(max[1] - min[1] >= 2.0);
        assert_eq!(track.collisions, vec![[3.0, 0.5]]);
    }
}
