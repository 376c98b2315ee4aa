//! The three IR range sensors (SPEC section 2): on the body's rim at −30°, 0° and +30°, 0.10 m
//! above the floor, reading 0 to 2 m along a horizontal ray. At that height they see table legs
//! and miss table tops, which the depth camera sees.

use glam::Vec2;
use mdrl_core::{Pose, RangeSensorConfig, Rng};

use crate::grid::GridScratch;
use crate::prism::Aabb;
use crate::scene::Scene;

/// The three sensors' mounting, precomputed from a [`RangeSensorConfig`] and the body radius.
#[derive(Debug, Clone)]
pub struct RangeSensors {
    config: RangeSensorConfig,
    /// Each sensor's angle off the heading, radians, ordered left, centre, right.
    angles: [f32; 3],
    body_radius: f32,
}

impl RangeSensors {
    /// Sensors mounted per `config` on the rim of a body of `body_radius`.
    pub fn new(config: &RangeSensorConfig, body_radius: f32) -> Self {
        Self {
            config: config.clone(),
            angles: config.angles_deg.map(f32::to_radians),
            body_radius,
        }
    }

    /// Where sensor `i` sits and the unit direction it looks in, for a robot at `pose`.
    pub fn ray(&self, pose: Pose, i: usize) -> (Vec2, Vec2) {
        let heading = pose.yaw + self.angles[i];
        let dir = Vec2::new(libm::cosf(heading), libm::sinf(heading));
        (Vec2::new(pose.x, pose.y) + dir * self.body_radius, dir)
    }

    /// Reads the three sensors at `pose`, `[left, centre, right]` in metres, each within
    /// `[0, max_range]`; `noise` adds Gaussian noise of σ metres to readings below the maximum.
    pub(crate) fn read(
        &self,
        scene: &Scene,
        pose: Pose,
        scratch: &mut GridScratch,
        mut noise: Option<(f32, &mut Rng)>,
    ) -> [f32; 3] {
        let max = self.config.max_range_m;
        let height = self.config.height_m;
        let mut readings = [max; 3];
        for (i, reading) in readings.iter_mut().enumerate() {
            let (origin, dir) = self.ray(pose, i);
            let end = origin + dir * max;
            scene.grid.query(
                Aabb::around(&[origin, end]),
                &mut scratch.mailbox,
                &mut scratch.candidates,
            );
            let mut nearest = max;
            for &index in &scratch.candidates {
                let prism = &scene.prisms[index as usize];
                if !prism.spans_height(height) {
                    continue;
                }
                if let Some((t_in, t_out)) = prism.footprint.ray_interval(origin, dir)
                    && t_out >= 0.0
                {
                    nearest = nearest.min(t_in.max(0.0));
                }
            }
            if let Some((sigma, rng)) = noise.as_mut()
                && nearest < max
            {
                nearest += *sigma * rng.normal();
            }
            *reading = nearest.clamp(0.0, max);
        }
        readings
    }
}
