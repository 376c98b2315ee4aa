//! `GET /api/worlds` and `GET /api/worlds/{name}`: the shipped worlds, with full geometry for
//! drawing. They come from the simulator's embedded copies, the same bytes the browser build and
//! the trainer use.

use axum::Json;
use axum::extract::Path;
use mdrl_sim::{World, shipped};
use serde_json::{Value, json};

use crate::error::{ApiError, ApiResult};
use crate::names::checked;

/// The shipped world `name`, or a 404 naming it.
pub fn shipped_world(name: &str) -> ApiResult<World> {
    let name = checked("world", name)?;
    match shipped::world(name) {
        Some(Ok(world)) => Ok(world),
        Some(Err(e)) => Err(ApiError::internal(format!("shipped world {name}: {e}"))),
        None => Err(ApiError::not_found(
            "world",
            format!(
                "no shipped world named \"{name}\" (shipped: {})",
                shipped::names().collect::<Vec<_>>().join(", ")
            ),
        )),
    }
}

/// Every shipped world: name, description, floor size and shape count.
#[utoipa::path(get, path = "/api/worlds", tag = "worlds", summary = "The shipped worlds",
    responses((status = 200, description = "Name, description, floor size and shape count of each", body = Vec<Object>)))]
pub async fn list() -> ApiResult<Json<Value>> {
    let mut worlds = Vec::new();
    for name in shipped::names() {
        let world = shipped_world(name)?;
        worlds.push(json!({
            "name": world.name,
            "description": world.description,
            "size_m": world.floor.size(),
            "shapes": world.shapes.len(),
        }));
    }
    Ok(Json(Value::Array(worlds)))
}

/// One world in full: floor, start pose and every shape.
#[utoipa::path(get, path = "/api/worlds/{name}", tag = "worlds",
    summary = "One shipped world with its full geometry (floor, start pose, shapes)",
    params(("name" = String, Path, description = "A shipped world's name (GET /api/worlds)")),
    responses(
        (status = 200, description = "The world, in the format of worlds/README.md", body = Object),
        (status = 400, description = "Not a valid world name", body = crate::error::ErrorBody),
        (status = 404, description = "No shipped world by that name", body = crate::error::ErrorBody)))]
pub async fn get(Path(name): Path<String>) -> ApiResult<Json<World>> {
    Ok(Json(shipped_world(&name)?))
}
