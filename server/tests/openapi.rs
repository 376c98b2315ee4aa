//! The OpenAPI document lists exactly the routes the router serves: the `.route(...)` calls of
//! `app.rs` name the same paths and methods as the document, every documented operation is
//! answered by its handler (not the router's 404 or 405), and every other method on those
//! paths is refused with 405.

mod common;

use std::collections::BTreeSet;

use axum::body::Body;
use axum::http::{Method, Request, StatusCode};
use common::{TempDir, TestApp};
use serde_json::Value;

/// (path, method) of every operation in the document.
fn documented() -> BTreeSet<(String, String)> {
    let doc = mdrl_server::routes::openapi::openapi();
    let mut ops = BTreeSet::new();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for method in item.as_object().unwrap().keys() {
            ops.insert((path.clone(), method.to_uppercase()));
        }
    }
    ops
}

/// (path, method) of every `.route("PATH", METHOD(..).METHOD(..))` in app.rs.
fn registered() -> BTreeSet<(String, String)> {
    let source = include_str!("../src/app.rs");
    let mut ops = BTreeSet::new();
    for call in source.split(".route(\"").skip(1) {
        let (path, rest) = call.split_once('"').unwrap();
        // The handler chain runs to the end of the call: up to the next `.route`/`.layer`.
        let chain = rest.split("\n        .").next().unwrap();
        for method in ["get", "post", "put", "delete", "patch"] {
            if chain.contains(&format!("{method}(")) {
                ops.insert((path.to_string(), method.to_uppercase()));
            }
        }
    }
    ops
}

#[test]
fn the_document_and_the_router_name_the_same_operations() {
    let registered = registered();
    assert!(registered.len() >= 14, "parsed the routes: {registered:?}");
    assert_eq!(documented(), registered);
}

fn concrete(path: &str) -> String {
    path.replace("{id}", "no-such-run")
        .replace("{name}", "simple")
}

#[tokio::test]
async fn documented_operations_are_served_and_other_methods_refused() {
    let data = TempDir::new("openapi");
    let app = TestApp::new(&data.0, 1);
    let ops = documented();
    let paths: BTreeSet<&String> = ops.iter().map(|(p, _)| p).collect();
    for path in paths {
        for method in [
            Method::GET,
            Method::POST,
            Method::PUT,
            Method::DELETE,
            Method::PATCH,
        ] {
            let request = Request::builder()
                .method(method.clone())
                .uri(concrete(path))
                .header("content-type", "application/json")
                .body(Body::from("{\"steps\": 0}"))
                .unwrap();
            let response = tower::ServiceExt::oneshot(app.router.clone(), request)
                .await
                .unwrap();
            let status = response.status();
            // An event stream that stays open (the robot's) is not read to its end.
            let streaming = response
                .headers()
                .get("content-type")
                .is_some_and(|v| v == "text/event-stream");
            let bytes = if streaming {
                Vec::new()
            } else {
                http_body_util::BodyExt::collect(response.into_body())
                    .await
                    .unwrap()
                    .to_bytes()
                    .to_vec()
            };
            let body = String::from_utf8_lossy(&bytes);
            if ops.contains(&(path.clone(), method.to_string())) {
                assert_ne!(status, StatusCode::METHOD_NOT_ALLOWED, "{method} {path}");
                assert!(
                    !body.contains("no such API route"),
                    "{method} {path} reached the fallback"
                );
            } else {
                assert_eq!(
                    status,
                    StatusCode::METHOD_NOT_ALLOWED,
                    "{method} {path}: {body}"
                );
            }
        }
    }
}

/// `schema` with a `$ref` (possibly inside `allOf` or `oneOf`, next to `null`) followed to its
/// component.
fn resolve<'a>(doc: &'a Value, schema: &'a Value) -> &'a Value {
    if let Some(reference) = schema["$ref"].as_str() {
        let name = reference.trim_start_matches("#/components/schemas/");
        return resolve(doc, &doc["components"]["schemas"][name]);
    }
    for key in ["allOf", "oneOf", "anyOf"] {
        if let Some(parts) = schema[key].as_array()
            && let Some(part) = parts.iter().find(|p| p.get("$ref").is_some())
        {
            return resolve(doc, part);
        }
    }
    schema
}

/// Every leaf of `value` (a serialised run config) as (dotted path, value).
fn leaves(prefix: &str, value: &Value, out: &mut Vec<(String, Value)>) {
    match value.as_object() {
        Some(fields) => {
            for (name, field) in fields {
                let path = if prefix.is_empty() {
                    name.clone()
                } else {
                    format!("{prefix}.{name}")
                };
                leaves(&path, field, out);
            }
        }
        None => out.push((prefix.to_string(), value.clone())),
    }
}

/// The schema of the run config field at dotted `path`.
fn field_schema<'a>(doc: &'a Value, path: &str) -> Option<&'a Value> {
    let mut schema = resolve(doc, &doc["components"]["schemas"]["RunConfig"]);
    for name in path.split('.') {
        schema = resolve(doc, schema["properties"].get(name)?);
    }
    Some(schema)
}

fn with_field(config: &Value, path: &str, value: Value) -> String {
    let mut config = config.clone();
    let mut at = &mut config;
    for name in path.split('.') {
        at = &mut at[name];
    }
    *at = value;
    config.to_string()
}

/// What validation says of `config` with `path` set to `value`: Ok, or the field it blames.
fn verdict(config: &Value, path: &str, value: f64, integer: bool) -> Result<(), String> {
    let value = if integer {
        serde_json::json!(value as i64)
    } else {
        serde_json::json!(value)
    };
    mdrl_learn::RunConfig::from_json(&with_field(config, path, value))
        .map(|_| ())
        .map_err(|e| e.field)
}

#[test]
fn every_run_config_field_is_documented_with_the_bounds_validation_holds() {
    let doc = mdrl_server::routes::openapi::openapi();
    let mut checked_bounds = 0;
    // DQN's fields are validated in a DQN config and DDPG's in a DDPG one (the turn hold, DQN's
    // only, too); both presets have one frame a state, so the largest batch stays under the
    // batch byte limit.
    for (preset, skip) in [
        ("dqn-n1", &["ddpg."][..]),
        ("ddpg", &["dqn.", "actions.turn_hold_steps"][..]),
    ] {
        let config = serde_json::to_value(mdrl_learn::RunConfig::preset(preset).unwrap()).unwrap();
        let mut fields = Vec::new();
        leaves("", &config, &mut fields);
        assert!(fields.len() > 40, "{} fields", fields.len());
        for (path, value) in fields {
            let schema = field_schema(&doc, &path)
                .unwrap_or_else(|| panic!("{path} is missing from the document"));
            if skip.iter().any(|s| path.starts_with(s)) || !value.is_number() {
                continue;
            }
            let integer = schema["type"] == "integer";
            let step = if integer { 1.0 } else { 1e-3 };
            let (minimum, exclusive_minimum) = (
                schema["minimum"].as_f64(),
                schema["exclusiveMinimum"].as_f64(),
            );
            assert!(
                minimum.is_some() || exclusive_minimum.is_some(),
                "{path} has no lower bound in the document: {schema}"
            );
            let bounds = [
                (minimum, true, -step),
                (exclusive_minimum, false, step),
                (schema["maximum"].as_f64(), true, step),
                (schema["exclusiveMaximum"].as_f64(), false, -step),
            ];
            for (bound, inclusive, outward_or_inward) in bounds {
                let Some(bound) = bound else { continue };
                checked_bounds += 1;
                if inclusive {
                    assert_eq!(
                        verdict(&config, &path, bound, integer),
                        Ok(()),
                        "{path} = {bound}"
                    );
                    let beyond = bound + outward_or_inward;
                    assert_eq!(
                        verdict(&config, &path, beyond, integer),
                        Err(path.clone()),
                        "{path} = {beyond}, past the documented bound {bound}"
                    );
                } else {
                    assert_eq!(
                        verdict(&config, &path, bound, integer),
                        Err(path.clone()),
                        "{path} = {bound}, the documented exclusive bound"
                    );
                    let inside = bound + outward_or_inward;
                    assert_eq!(
                        verdict(&config, &path, inside, integer),
                        Ok(()),
                        "{path} = {inside}"
                    );
                }
            }
        }
    }
    assert!(checked_bounds > 40, "{checked_bounds} bounds checked");
    // And the other way: the document names no field the config lacks.
    let config = serde_json::to_value(mdrl_learn::RunConfig::default()).unwrap();
    let top = resolve(&doc, &doc["components"]["schemas"]["RunConfig"]);
    for name in top["properties"].as_object().unwrap().keys() {
        assert!(
            config.get(name).is_some(),
            "the document's {name} is no config field"
        );
    }
}

#[test]
fn the_queue_limit_the_document_states_is_the_runners() {
    let doc = mdrl_server::routes::openapi::openapi();
    let said = doc["paths"]["/api/runs"]["post"]["responses"]["429"]["description"]
        .as_str()
        .unwrap();
    let limit = mdrl_server::runner::MAX_QUEUED_RUNS.to_string();
    assert!(said.starts_with(&format!("{limit} runs")), "{said}");
}
