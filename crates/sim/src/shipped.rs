//! The worlds shipped in `worlds/`, embedded so that the browser build (which has no files) and
//! the tests use exactly the same geometry as the command line.

use crate::world::World;
use crate::world_file::{WorldError, parse_world};

/// Names and JSON text of the shipped worlds.
const SHIPPED: [(&str, &str); 3] = [
    ("simple", include_str!("../../../worlds/simple.json")),
    ("complex", include_str!("../../../worlds/complex.json")),
    ("lab", include_str!("../../../worlds/lab.json")),
];

/// The names of the shipped worlds: `simple` (for training), `complex` (never trained on),
/// `lab` (partitions and tables, like the paper's laboratory).
pub fn names() -> impl Iterator<Item = &'static str> {
    SHIPPED.iter().map(|(name, _)| *name)
}

/// The shipped world called `name`, or `None` if there is none by that name.
pub fn world(name: &str) -> Option<Result<World, WorldError>> {
    SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, text)| parse_world(text, &format!("worlds/{n}.json")))
}
