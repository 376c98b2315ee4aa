//! The OpenAPI document lists exactly the routes the router serves: the `.route(...)` calls of
//! `app.rs` name the same paths and methods as the document, every documented operation is
//! answered by its handler (not the router's 404 or 405), and every other method on those
//! paths is refused with 405.

mod common;

use std::collections::BTreeSet;

use axum::body::Body;
use axum::http::{Method, Request, StatusCode};
use common::{TempDir, TestApp};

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
