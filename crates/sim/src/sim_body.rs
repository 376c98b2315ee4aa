//! [`SimBody`]: the simulated robot behind the [`Body`] seam.

use glam::Vec2;
use mdrl_core::{
    Body, BodyError, BodyErrorKind, CameraConfig, ConfigError, DriveOutcome, FRAME_LEN, Pose,
    RangeSensorConfig, RawSensors, Rng, RobotConfig, Twist,
};
use serde::{Deserialize, Serialize};

use crate::bumpers;
use crate::coverage::CoverageGrid;
use crate::depth_camera::{CameraScratch, DepthCamera};
use crate::drive;
use crate::grid::GridScratch;
use crate::noise::NoiseConfig;
use crate::range_sensors::RangeSensors;
use crate::scene::Scene;
use crate::world::World;
use crate::world_file::{WorldError, check_start};

/// RNG streams of one seed, one per source of randomness, so that switching one off does not
/// change the others.
const DEPTH_STREAM: u64 = 1;
const RANGE_STREAM: u64 = 2;

/// Everything about the simulated robot that is not the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// The Kobuki base.
    pub robot: RobotConfig,
    /// The depth camera's mounting and optics.
    pub camera: CameraConfig,
    /// The IR range sensors.
    pub ranges: RangeSensorConfig,
    /// Sensor noise.
    pub noise: NoiseConfig,
    /// Sub-steps per control period for integrating motion (10: 20 ms each). Collisions are
    /// exact at any count; more sub-steps only follow curved paths more closely.
    pub substeps: u32,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            robot: RobotConfig::default(),
            camera: CameraConfig::default(),
            ranges: RangeSensorConfig::default(),
            noise: NoiseConfig::default(),
            substeps: 10,
        }
    }
}

impl SimConfig {
    /// Checks every field; errors carry the dotted path (`camera.max_range_m`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.robot.validate().map_err(|e| e.within("robot"))?;
        self.camera.validate().map_err(|e| e.within("camera"))?;
        self.ranges.validate().map_err(|e| e.within("ranges"))?;
        self.noise.validate().map_err(|e| e.within("noise"))?;
        if !(1..=1000).contains(&self.substeps) {
            return Err(ConfigError::new(
                "substeps",
                format!("must be from 1 to 1000, got {}", self.substeps),
            ));
        }
        Ok(())
    }
}

/// Why a [`SimBody`] could not be made.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// A configuration field cannot work.
    Config(ConfigError),
    /// The world cannot hold this robot.
    World(WorldError),
}

impl core::fmt::Display for SimError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Config(e) => write!(f, "invalid simulator config: {e}"),
            Self::World(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SimError {}

/// Running totals of a simulated body's life.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SimStats {
    /// Control periods driven.
    pub steps: u64,
    /// Control periods whose move was blocked.
    pub collisions: u64,
    /// Distance the body's centre travelled, metres.
    pub distance_m: f64,
    /// Distance each wheel rolled, metres, `[left, right]`, signed (what encoders count).
    pub wheel_travel_m: [f64; 2],
}

/// A seeded, deterministic simulated Kobuki in a world.
#[derive(Debug, Clone)]
pub struct SimBody {
    scene: Scene,
    config: SimConfig,
    camera: DepthCamera,
    range_sensors: RangeSensors,
    pose: Pose,
    depth_rng: Rng,
    range_rng: Rng,
    coverage: CoverageGrid,
    stats: SimStats,
    camera_scratch: CameraScratch,
    /// Shared by the range sensors, the bumpers and the motion, which query one at a time.
    grid_scratch: GridScratch,
}

impl SimBody {
    /// A robot at `world`'s start pose, its noise drawn from `seed`.
    pub fn new(world: World, config: SimConfig, seed: u64) -> Result<Self, SimError> {
        config.validate().map_err(SimError::Config)?;
        let label = format!("world \"{}\"", world.name);
        let scene = Scene::new(world);
        check_start(&scene, config.robot.radius_m, config.robot.height_m, &label)
            .map_err(SimError::World)?;
        let start = scene.world().start;
        let mut coverage = CoverageGrid::new(&scene, config.robot.height_m);
        coverage.cover_disc(Vec2::new(start.x, start.y), config.robot.radius_m);
        Ok(Self {
            camera: DepthCamera::new(&config.camera),
            range_sensors: RangeSensors::new(&config.ranges, config.robot.radius_m),
            pose: start,
            depth_rng: Rng::for_stream(seed, DEPTH_STREAM),
            range_rng: Rng::for_stream(seed, RANGE_STREAM),
            coverage,
            stats: SimStats::default(),
            camera_scratch: CameraScratch::new(&scene),
            grid_scratch: GridScratch::new(scene.prisms.len()),
            scene,
            config,
        })
    }

    /// Reads the sensors into `out` without allocating (the same as [`Body::sense`]).
    pub fn sense_into(&mut self, out: &mut RawSensors) {
        out.depth.resize(FRAME_LEN, 0.0);
        let noise = &self.config.noise;
        let depth_noise = noise.enabled.then_some((noise, &mut self.depth_rng));
        self.camera.render(
            &self.scene,
            self.pose,
            &mut self.camera_scratch,
            depth_noise,
            &mut out.depth,
        );
        let range_noise = noise
            .enabled
            .then_some((noise.range_sigma_m, &mut self.range_rng));
        out.ranges =
            self.range_sensors
                .read(&self.scene, self.pose, &mut self.grid_scratch, range_noise);
        out.bumpers = bumpers::pressed(
            &self.scene,
            self.pose,
            &self.config.robot,
            &mut self.grid_scratch,
        );
    }

    /// The world the body is in.
    pub fn world(&self) -> &World {
        self.scene.world()
    }

    /// The compiled world.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The configuration the body was made with.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The depth camera, for drawing its field of view.
    pub fn camera(&self) -> &DepthCamera {
        &self.camera
    }

    /// The IR sensors, for drawing their rays.
    pub fn range_sensors(&self) -> &RangeSensors {
        &self.range_sensors
    }

    /// What the body has covered of the free floor.
    pub fn coverage(&self) -> &CoverageGrid {
        &self.coverage
    }

    /// Steps, collisions, distance and wheel travel so far.
    pub fn stats(&self) -> &SimStats {
        &self.stats
    }
}

impl Body for SimBody {
    fn sense(&mut self) -> Result<RawSensors, BodyError> {
        let mut sensors = RawSensors::blank([0.0; 3]);
        self.sense_into(&mut sensors);
        Ok(sensors)
    }

    fn drive(&mut self, twist: Twist) -> Result<DriveOutcome, BodyError> {
        let robot = &self.config.robot;
        let mut twist = drive::achievable(twist, robot);
        let dt = robot.control_period_s / self.config.substeps as f32;
        let half = f64::from(robot.wheel_separation_m) * 0.5;
        let mut collided = false;
        for _ in 0..self.config.substeps {
            let step = drive::sub_step(
                &self.scene,
                robot,
                self.pose,
                twist,
                dt,
                &mut self.grid_scratch,
            );
            let moved = Vec2::new(step.pose.x - self.pose.x, step.pose.y - self.pose.y).length();
            // Each wheel's travel: the translation's share up to contact, the rotation's in full.
            let rolled = f64::from(twist.linear) * f64::from(dt * step.fraction);
            let turned = f64::from(twist.angular) * half * f64::from(dt);
            self.stats.distance_m += f64::from(moved);
            self.stats.wheel_travel_m[0] += rolled - turned;
            self.stats.wheel_travel_m[1] += rolled + turned;
            self.pose = step.pose;
            self.coverage
                .cover_disc(Vec2::new(self.pose.x, self.pose.y), robot.radius_m);
            if step.blocked {
                // Stopped at contact for the rest of the period, like a bumper stop on the
                // robot, but still turning in place as commanded.
                collided = true;
                twist = twist.turn_in_place();
            }
        }
        self.stats.steps += 1;
        self.stats.collisions += u64::from(collided);
        Ok(DriveOutcome { collided })
    }

    fn pose(&self) -> Pose {
        self.pose
    }

    fn coverage(&self) -> Option<f32> {
        Some(self.coverage.fraction())
    }

    fn save_state(&self) -> Vec<u8> {
        let state = SimState {
            world: self.world().name.clone(),
            pose: self.pose,
            depth_rng: self.depth_rng.clone(),
            range_rng: self.range_rng.clone(),
            covered: self.coverage.covered_mask(),
            stats: self.stats.clone(),
        };
        serde_json::to_vec(&state).expect("a sim state serialises")
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), BodyError> {
        let bad = |message: String| BodyError::new(BodyErrorKind::Protocol, message);
        let state: SimState = serde_json::from_slice(bytes)
            .map_err(|e| bad(format!("not a simulator state: {e}")))?;
        if state.world != self.world().name {
            return Err(bad(format!(
                "the state is of world \"{}\", this body is in \"{}\"",
                state.world,
                self.world().name
            )));
        }
        let pose = state.pose;
        let floor = &self.scene.floor;
        let on_floor = pose.yaw.is_finite()
            && (floor.min.x..=floor.max.x).contains(&pose.x)
            && (floor.min.y..=floor.max.y).contains(&pose.y);
        if !on_floor {
            return Err(bad(format!(
                "the state's pose ({}, {}, {}) is not on this world's floor",
                pose.x, pose.y, pose.yaw
            )));
        }
        self.coverage.restore_mask(&state.covered).map_err(bad)?;
        self.pose = state.pose;
        self.depth_rng = state.depth_rng;
        self.range_rng = state.range_rng;
        self.stats = state.stats;
        Ok(())
    }
}

/// What [`Body::save_state`] stores for a simulated body.
#[derive(Serialize, Deserialize)]
struct SimState {
    world: String,
    pose: Pose,
    depth_rng: Rng,
    range_rng: Rng,
    covered: Vec<u8>,
    stats: SimStats,
}
