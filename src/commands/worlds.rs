//! `mdrl worlds`: the shipped worlds at a glance.

use mdrl_sim::{SimBody, SimConfig, shipped};
use serde::Serialize;

use crate::cli::WorldsArgs;

#[derive(Serialize)]
struct WorldSummary {
    name: String,
    width_m: f32,
    depth_m: f32,
    shapes: usize,
    free_area_m2: f32,
    description: String,
}

pub fn run(args: WorldsArgs) -> Result<(), String> {
    let mut rows = Vec::new();
    for name in shipped::names() {
        let world = shipped::world(name)
            .expect("listed name")
            .map_err(|e| e.to_string())?;
        let [width_m, depth_m] = world.floor.size();
        let body =
            SimBody::new(world.clone(), SimConfig::default(), 0).map_err(|e| e.to_string())?;
        rows.push(WorldSummary {
            name: world.name,
            width_m,
            depth_m,
            shapes: world.shapes.len(),
            free_area_m2: body.coverage().free_area_m2(),
            description: world.description,
        });
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    println!(
        "{:<10} {:>11} {:>7} {:>10}  description",
        "world", "size (m)", "shapes", "free (m²)"
    );
    for row in rows {
        let size = format!("{} x {}", row.width_m, row.depth_m);
        println!(
            "{:<10} {:>11} {:>7} {:>10.1}  {}",
            row.name, size, row.shapes, row.free_area_m2, row.description
        );
    }
    Ok(())
}
