//! `mdrl sense`: what the robot would perceive at a pose.

use std::io::Write;

use mdrl_core::{Body, FRAME_HEIGHT, FRAME_WIDTH, FusionConfig, encode_depth, fuse};
use mdrl_sim::{NoiseConfig, SimBody, SimConfig, World};
use serde_json::json;

use crate::cli::{SenseArgs, SenseFormat};
use crate::world_arg;

pub fn run(args: SenseArgs) -> Result<(), String> {
    let fusion = FusionConfig {
        clearance_radius_m: args.clearance_radius_m,
        ..FusionConfig::default()
    };
    fusion
        .validate()
        .map_err(|e| format!("--clearance-radius-m: {}", e.message))?;
    let world = world_arg::resolve(&args.world)?;
    let name = world.name.clone();
    // A body made at the pose asked for: a fresh robot placed there, not a running one moved.
    let placed = World {
        start: args.pose,
        ..world
    };
    let noise = if args.no_noise {
        NoiseConfig::off()
    } else {
        NoiseConfig::default()
    };
    let config = SimConfig {
        noise,
        ..SimConfig::default()
    };
    let mut body = SimBody::new(placed, config, args.seed).map_err(|e| match e {
        mdrl_sim::SimError::World(e) => format!("--pose: {}", e.message),
        other => other.to_string(),
    })?;
    let sensors = body.sense().map_err(|e| e.to_string())?;
    let frame = fuse(&sensors, &fusion);
    let mut out = std::io::stdout().lock();
    match args.format {
        SenseFormat::Json => {
            let depth: Vec<Vec<f32>> = sensors
                .depth
                .chunks(FRAME_WIDTH)
                .map(|row| row.iter().map(|d| (d * 1000.0).round() / 1000.0).collect())
                .collect();
            let fused: Vec<&[u8]> = frame.as_bytes().chunks(FRAME_WIDTH).collect();
            let doc = json!({
                "world": name,
                "pose": args.pose,
                "ranges_m": { "left": sensors.ranges[0], "centre": sensors.ranges[1], "right": sensors.ranges[2] },
                "depth_m": depth,
                "fused": fused,
            });
            writeln!(out, "{doc}").map_err(|e| e.to_string())
        }
        SenseFormat::Pgm => {
            let [l, c, r] = sensors.ranges;
            let header = format!(
                "P5\n# mdrl sense: world {name}, pose {:.3},{:.3},{:.3}; left raw depth, right fused\n# ir_m left={l:.3} centre={c:.3} right={r:.3}\n{} {}\n255\n",
                args.pose.x,
                args.pose.y,
                args.pose.yaw,
                2 * FRAME_WIDTH,
                FRAME_HEIGHT
            );
            let mut pixels = Vec::with_capacity(2 * FRAME_WIDTH * FRAME_HEIGHT);
            for row in 0..FRAME_HEIGHT {
                pixels.extend(
                    sensors.depth[row * FRAME_WIDTH..(row + 1) * FRAME_WIDTH]
                        .iter()
                        .map(|&d| encode_depth(d)),
                );
                pixels.extend_from_slice(
                    &frame.as_bytes()[row * FRAME_WIDTH..(row + 1) * FRAME_WIDTH],
                );
            }
            out.write_all(header.as_bytes())
                .and_then(|_| out.write_all(&pixels))
                .map_err(|e| e.to_string())
        }
    }
}
