//! `GET /api/openapi.json`: an OpenAPI 3.1 document of every API route, derived with utoipa
//! from the handlers' `#[utoipa::path]` attributes and the request and response types, so a
//! field or a bound of the run config cannot drift from the document (the run config's types
//! derive their schemas, bounds included, under `mdrl-learn`'s and `mdrl-core`'s `openapi`
//! feature). Tests check it against the routes the router serves and every run config field
//! against the validation.

use axum::Json;
use serde_json::Value;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::{Modify, OpenApi};

use crate::routes::{events, health, metrics, models, presets, robot, runs, weights, worlds};

/// The document's description, paths and schemas.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "mdrl",
        description = "Training runs of memory-based deep RL for robot exploration (DQN and pixel DDPG), their live progress, metrics and weights, and a real robot driven by them."
    ),
    paths(
        health::health,
        worlds::list,
        worlds::get,
        presets::list,
        runs::list,
        runs::create,
        runs::get,
        runs::delete,
        metrics::get,
        events::stream,
        runs::stop,
        runs::resume,
        weights::get,
        models::list,
        robot::get,
        robot::events,
        robot::connect,
        robot::policy,
        robot::stop,
        document,
    ),
    modifiers(&TokenScheme)
)]
struct ApiDoc;

/// The `token` security scheme: the bearer token of `mdrl serve --token`.
struct TokenScheme;

impl Modify for TokenScheme {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "token",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "The token of mdrl serve --token; requests from 127.0.0.1 or ::1 need none",
                    ))
                    .build(),
            ),
        );
    }
}

/// The document, as JSON.
pub fn openapi() -> Value {
    serde_json::to_value(ApiDoc::openapi()).expect("the OpenAPI document serialises")
}

/// Serves the document.
#[utoipa::path(get, path = "/api/openapi.json", tag = "server", summary = "This document",
    responses((status = 200, description = "OpenAPI 3.1", body = Object)))]
pub async fn document() -> Json<Value> {
    Json(openapi())
}
