//! Resolving `--world`: a shipped world's name or the path of a world file.

use std::path::Path;

use mdrl_sim::{World, shipped};

/// The world `arg` names. A path (anything with a `/` or ending in `.json`) is read from disk;
/// otherwise it is a shipped world's name.
pub fn resolve(arg: &str) -> Result<World, String> {
    if arg.contains('/') || arg.ends_with(".json") {
        return mdrl_sim::load_world(Path::new(arg)).map_err(|e| format!("--world: {e}"));
    }
    match shipped::world(arg) {
        Some(world) => world.map_err(|e| format!("--world: {e}")),
        None => {
            let names: Vec<&str> = shipped::names().collect();
            Err(format!(
                "--world: no shipped world named \"{arg}\" (shipped: {}; or give a path to a .json file)",
                names.join(", ")
            ))
        }
    }
}
