//! The depth camera (SPEC section 2): 80×60 z-depth, 58°×45° field of view, readings from
//! 0.5 m to 5.0 m, one 3-D ray per pixel against the floor and every shape.
//!
//! The camera looks straight ahead and every shape is a vertical prism, so all pixels of one
//! column share the horizontal part of their rays. Each column's ray is intersected once
//! with the footprints near it, giving the parameter intervals where it is above each prism;
//! each pixel then intersects that with the interval where its own height is between the
//! prism's floor and ceiling. That is exactly the 3-D ray–prism test, with the horizontal work
//! done once per column instead of once per pixel. With the ray direction written as
//! (1, a, s) in camera coordinates, the parameter t *is* the z-depth.

use glam::Vec2;
use mdrl_core::{CameraConfig, FRAME_HEIGHT, FRAME_WIDTH, Pose, Rng};

use crate::grid::Mailbox;
use crate::noise::NoiseConfig;
use crate::prism::Aabb;
use crate::scene::Scene;

/// Where one column's ray is above one prism, and that prism's heights relative to the camera.
#[derive(Debug, Clone, Copy)]
struct Span {
    t_in: f32,
    t_out: f32,
    /// z_min − camera height.
    below: f32,
    /// z_max − camera height.
    above: f32,
}

/// Reusable buffers for rendering, so a frame allocates nothing.
#[derive(Debug, Clone)]
pub(crate) struct CameraScratch {
    mailbox: Mailbox,
    candidates: Vec<u32>,
    columns: Vec<Vec<Span>>,
}

impl CameraScratch {
    pub fn new(scene: &Scene) -> Self {
        Self {
            mailbox: scene.mailbox(),
            candidates: Vec::new(),
            columns: vec![Vec::new(); FRAME_WIDTH],
        }
    }
}

/// A pinhole depth camera with the geometry of a [`CameraConfig`].
#[derive(Debug, Clone)]
pub struct DepthCamera {
    config: CameraConfig,
    /// Focal lengths in pixels and the principal point (the image centre).
    fx: f32,
    cx: f32,
    /// Per column u: the ray's leftward slope a = y / x (column 0 is the left edge).
    column_slope: [f32; FRAME_WIDTH],
    /// Per row v: the ray's upward slope s = z / x (row 0 is the top).
    row_slope: [f32; FRAME_HEIGHT],
    inv_row_slope: [f32; FRAME_HEIGHT],
    /// Per row: the z-depth at which the ray meets the floor, infinite if it never does.
    floor_depth: [f32; FRAME_HEIGHT],
}

impl DepthCamera {
    /// A camera with `config`'s mounting and field of view.
    pub fn new(config: &CameraConfig) -> Self {
        let half_h = config.horizontal_fov_deg.to_radians() * 0.5;
        let half_v = config.vertical_fov_deg.to_radians() * 0.5;
        let cx = FRAME_WIDTH as f32 * 0.5;
        let cy = FRAME_HEIGHT as f32 * 0.5;
        let fx = cx / libm::tanf(half_h);
        let fy = cy / libm::tanf(half_v);
        let mut camera = Self {
            config: config.clone(),
            fx,
            cx,
            column_slope: [0.0; FRAME_WIDTH],
            row_slope: [0.0; FRAME_HEIGHT],
            inv_row_slope: [0.0; FRAME_HEIGHT],
            floor_depth: [f32::INFINITY; FRAME_HEIGHT],
        };
        for (u, a) in camera.column_slope.iter_mut().enumerate() {
            *a = (cx - (u as f32 + 0.5)) / fx;
        }
        for v in 0..FRAME_HEIGHT {
            let s = (cy - (v as f32 + 0.5)) / fy;
            camera.row_slope[v] = s;
            camera.inv_row_slope[v] = 1.0 / s;
            if s < 0.0 {
                camera.floor_depth[v] = config.height_m / -s;
            }
        }
        camera
    }

    /// The camera's configuration.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// The optical centre on the floor plan and the unit forward direction for a robot pose.
    pub fn mount(&self, pose: Pose) -> (Vec2, Vec2) {
        let forward = Vec2::new(libm::cosf(pose.yaw), libm::sinf(pose.yaw));
        (
            Vec2::new(pose.x, pose.y) + forward * self.config.forward_offset_m,
            forward,
        )
    }

    /// Renders the z-depth image seen from `pose` into `out` (80×60, row-major), with noise
    /// drawn from `noise` when given.
    pub(crate) fn render(
        &self,
        scene: &Scene,
        pose: Pose,
        scratch: &mut CameraScratch,
        noise: Option<(&NoiseConfig, &mut Rng)>,
        out: &mut [f32],
    ) {
        assert_eq!(out.len(), FRAME_WIDTH * FRAME_HEIGHT);
        let (eye, forward) = self.mount(pose);
        let left = forward.perp();
        let max = self.config.max_range_m;
        let height = self.config.height_m;

        // Candidates: prisms in the grid cells under the view wedge (apex at the eye, out to
        // the far plane at the image's edge slopes).
        let edge = self.cx / self.fx;
        let far = eye + forward * max;
        let wedge = Aabb::around(&[eye, far + left * (edge * max), far - left * (edge * max)]);
        scene
            .grid
            .query(wedge, &mut scratch.mailbox, &mut scratch.candidates);

        for column in &mut scratch.columns {
            column.clear();
        }
        for &index in &scratch.candidates {
            let prism = &scene.prisms[index as usize];
            let Some((first, last)) =
                self.columns_covering(prism.footprint.bounding_circle(), eye, forward)
            else {
                continue;
            };
            for u in first..=last {
                let dir = forward + left * self.column_slope[u];
                if let Some((t_in, t_out)) = prism.footprint.ray_interval(eye, dir)
                    && t_out >= 0.0
                    && t_in <= max
                {
                    scratch.columns[u].push(Span {
                        t_in,
                        t_out,
                        below: prism.z_min - height,
                        above: prism.z_max - height,
                    });
                }
            }
        }

        let (noise_config, mut rng) = match noise {
            Some((config, rng)) if config.enabled => (Some(config), Some(rng)),
            _ => (None, None),
        };
        for (u, spans) in scratch.columns.iter_mut().enumerate() {
            spans.sort_unstable_by(|a, b| a.t_in.total_cmp(&b.t_in));
            for v in 0..FRAME_HEIGHT {
                let s = self.row_slope[v];
                let inv_s = self.inv_row_slope[v];
                let mut best = self.floor_depth[v];
                for span in spans.iter() {
                    if span.t_in >= best {
                        break; // sorted: no later span can start nearer
                    }
                    // Parameters where this pixel's ray is between the prism's floor and ceiling.
                    let (lo, hi) = if s > 0.0 {
                        (span.below * inv_s, span.above * inv_s)
                    } else {
                        (span.above * inv_s, span.below * inv_s)
                    };
                    let enter = span.t_in.max(lo);
                    let exit = span.t_out.min(hi);
                    if enter <= exit && exit >= 0.0 {
                        best = best.min(enter.max(0.0));
                    }
                }
                let mut depth = best;
                if let (Some(config), Some(rng)) = (noise_config, rng.as_deref_mut())
                    && depth <= max
                {
                    depth = config.noisy_depth(depth, rng.next_u64());
                }
                out[v * FRAME_WIDTH + u] = if depth >= self.config.min_range_m && depth <= max {
                    depth
                } else {
                    0.0
                };
            }
        }
    }

    /// The columns whose rays may meet a disc (a prism's bounding circle), or `None` if it is
    /// behind the camera, beyond the far plane or outside the field of view. Conservative by
    /// a column on each side: the exact test is done per column afterwards.
    fn columns_covering(
        &self,
        (centre, radius): (Vec2, f32),
        eye: Vec2,
        forward: Vec2,
    ) -> Option<(usize, usize)> {
        let rel = centre - eye;
        let x = rel.dot(forward);
        let y = rel.dot(forward.perp());
        if x + radius <= 0.0 || x - radius > self.config.max_range_m {
            return None;
        }
        let last = FRAME_WIDTH - 1;
        if x - radius <= 1e-3 {
            return Some((0, last)); // the disc reaches the camera plane: test every column
        }
        // Slopes of the two tangents from the eye, by the tangent addition formula; the disc
        // lies wholly ahead, so both tangents point forward and the denominators are positive.
        let t0 = y / x;
        let td = radius / (x * x + y * y - radius * radius).sqrt();
        let slope_low = (t0 - td) / (1.0 + t0 * td);
        let slope_high = (t0 + td) / (1.0 - t0 * td).max(1e-6);
        let to_column = |slope: f32| self.cx - self.fx * slope;
        let (first, last_f) = (to_column(slope_high) - 1.0, to_column(slope_low) + 1.0);
        if last_f < 0.0 || first > last as f32 {
            return None;
        }
        Some((first.max(0.0) as usize, (last_f as usize).min(last)))
    }
}
