//! `GET /api/openapi.json`: an OpenAPI 3.1 document of every API route. Written by hand, so it
//! says what each route means; a test checks it against the routes the router really serves.

use axum::Json;
use serde_json::{Value, json};

fn error_response(description: &str) -> Value {
    json!({
        "description": description,
        "content": { "application/json": { "schema": { "$ref": "#/components/schemas/Error" } } }
    })
}

fn json_response(description: &str, schema: Value) -> Value {
    json!({ "description": description, "content": { "application/json": { "schema": schema } } })
}

fn id_parameter() -> Value {
    json!({
        "name": "id", "in": "path", "required": true,
        "description": "A run id: letters, digits, '_', '-', '.', starting with a letter or digit",
        "schema": { "type": "string", "pattern": "^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$" }
    })
}

fn robot_ref() -> Value {
    json!({ "$ref": "#/components/schemas/Robot" })
}

fn run_ref() -> Value {
    json!({ "$ref": "#/components/schemas/Run" })
}

/// The document.
pub fn openapi() -> Value {
    let not_found = error_response("No run with that id");
    let bad_id = error_response("The id is not a valid id");
    let conflict = error_response("The run's status does not allow it");
    let forbidden = error_response(
        "A route that changes something, from off the loopback interface without the server's token",
    );
    json!({
        "openapi": "3.1.0",
        "info": {
            "title": "mdrl",
            "version": env!("CARGO_PKG_VERSION"),
            "description": "Training runs of memory-based deep RL for robot exploration (DQN and pixel DDPG), their live progress, metrics and weights, and a real robot driven by them."
        },
        "paths": {
            "/api/health": { "get": {
                "summary": "Liveness and version",
                "responses": { "200": json_response("The server is up", json!({ "type": "object", "properties": { "status": { "type": "string" }, "version": { "type": "string" } } })) }
            }},
            "/api/worlds": { "get": {
                "summary": "The shipped worlds",
                "responses": { "200": json_response("Name, description, floor size and shape count of each", json!({ "type": "array", "items": { "type": "object" } })) }
            }},
            "/api/worlds/{name}": { "get": {
                "summary": "One shipped world with its full geometry (floor, start pose, shapes)",
                "parameters": [{ "name": "name", "in": "path", "required": true, "schema": { "type": "string" } }],
                "responses": {
                    "200": json_response("The world, in the format of worlds/README.md", json!({ "type": "object" })),
                    "400": error_response("Not a valid world name"),
                    "404": error_response("No shipped world by that name")
                }
            }},
            "/api/presets": { "get": {
                "summary": "The paper's run presets (dqn-n1, dqn-n5, dqn-n8, ddpg) as full run configs",
                "responses": { "200": json_response("Name and config of each", json!({ "type": "array", "items": { "type": "object", "properties": { "name": { "type": "string" }, "config": { "$ref": "#/components/schemas/RunConfig" } } } })) }
            }},
            "/api/runs": {
                "get": {
                    "summary": "Every run with its status, step, last metrics and config",
                    "responses": { "200": json_response("The runs", json!({ "type": "array", "items": run_ref() })) }
                },
                "post": {
                    "summary": "Start a run from a run config: the preset it names (dqn-n8 if none) with the given fields over it",
                    "security": [{}, { "token": [] }],
                    "requestBody": { "required": true, "content": { "application/json": { "schema": { "$ref": "#/components/schemas/RunConfig" } } } },
                    "responses": {
                        "201": {
                            "description": "Created and queued",
                            "headers": { "Location": { "schema": { "type": "string" }, "description": "/api/runs/{id}" } },
                            "content": { "application/json": { "schema": run_ref() } }
                        },
                        "400": error_response("Malformed JSON, a wrong type, an unknown or out-of-range field, an unknown world; `field` names it"),
                        "413": error_response("The body is over 64 KiB"),
                        "403": forbidden.clone(),
                        "415": error_response("The body is not application/json"),
                        "422": error_response("With `mdrl serve --executor slurm`: Slurm did not take the job; `error` gives sbatch's reason, `field` is `executor`, and no run is kept"),
                        "429": error_response(&format!("{} runs wait in the queue already, the most it takes", crate::runner::MAX_QUEUED_RUNS)),
                        "503": error_response("The server is shutting down")
                    }
                }
            },
            "/api/runs/{id}": {
                "get": {
                    "summary": "One run",
                    "parameters": [id_parameter()],
                    "responses": { "200": json_response("The run", run_ref()), "400": bad_id.clone(), "404": not_found.clone() }
                },
                "delete": {
                    "summary": "Delete a run that is neither running nor queued, with all its files",
                    "parameters": [id_parameter()],
                    "security": [{}, { "token": [] }],
                    "responses": { "204": { "description": "Deleted" }, "400": bad_id.clone(), "403": forbidden.clone(), "404": not_found.clone(), "409": conflict.clone() }
                }
            },
            "/api/runs/{id}/metrics": { "get": {
                "summary": "The run's metric series, one record per window, with the stable metric names",
                "parameters": [
                    id_parameter(),
                    { "name": "from", "in": "query", "schema": { "type": "integer", "minimum": 0 }, "description": "Only records at or after this step" },
                    { "name": "format", "in": "query", "schema": { "type": "string", "enum": ["json", "csv"] } }
                ],
                "responses": {
                    "200": {
                        "description": "The records",
                        "content": {
                            "application/json": { "schema": { "type": "array", "items": { "$ref": "#/components/schemas/MetricRecord" } } },
                            "text/csv": { "schema": { "type": "string" } }
                        }
                    },
                    "400": error_response("A bad id, `from` or `format`, or an unknown query parameter"),
                    "404": not_found.clone()
                }
            }},
            "/api/runs/{id}/events": { "get": {
                "summary": "Server-Sent Events: `status` first and at every change, `progress` at a bounded rate, `lagged` when a slow client missed some. Ends after a status that ends training.",
                "parameters": [id_parameter()],
                "responses": {
                    "200": { "description": "An event stream", "content": { "text/event-stream": { "schema": { "type": "string" } } } },
                    "400": bad_id.clone(),
                    "404": not_found.clone()
                }
            }},
            "/api/runs/{id}/stop": { "post": {
                "summary": "Stop a run: a running run checkpoints, then reports `stopped`; a queued run leaves the queue",
                "parameters": [id_parameter()],
                "security": [{}, { "token": [] }],
                "responses": {
                    "200": json_response("Stopped (it was queued)", run_ref()),
                    "202": json_response("Stopping (it checkpoints first)", run_ref()),
                    "400": bad_id.clone(), "403": forbidden.clone(), "404": not_found.clone(), "409": conflict.clone()
                }
            }},
            "/api/runs/{id}/resume": { "post": {
                "summary": "Queue a stopped, failed or interrupted run to continue from its last checkpoint",
                "parameters": [id_parameter()],
                "security": [{}, { "token": [] }],
                "responses": { "200": json_response("Queued", run_ref()), "400": bad_id.clone(), "403": forbidden.clone(), "404": not_found.clone(), "409": conflict, "422": error_response("With `--executor slurm`: Slurm did not take the job (sbatch's reason in `error`); the run keeps its status"), "429": error_response("The queue is full"), "503": error_response("The server is shutting down") }
            }},
            "/api/runs/{id}/weights": { "get": {
                "summary": "The run's latest inference weights (weights.mdrl), the format the browser and the robot load",
                "parameters": [id_parameter()],
                "responses": {
                    "200": { "description": "The weights file", "content": { "application/octet-stream": { "schema": { "type": "string", "format": "binary" } } } },
                    "400": bad_id,
                    "404": error_response("No such run, or no checkpoint yet")
                }
            }},
            "/api/models": { "get": {
                "summary": "Models the viewer can load: shipped weights and finished runs",
                "responses": { "200": json_response("Name, source, URL and weights header of each", json!({ "type": "array", "items": { "type": "object" } })) }
            }},
            "/api/robot": { "get": {
                "summary": "The robot's state: connected or not, status, step, odometry pose, IR ranges, bumpers, battery, the command on the wire, the weights driving it",
                "responses": { "200": json_response("The state", robot_ref()) }
            }},
            "/api/robot/events": { "get": {
                "summary": "Server-Sent Events of the robot: `state` first and then at most 10 a second while it drives, `status` at every change (disconnected, connecting, driving, paused, stopped, failed), `policy` when other weights take over, `lagged` when a slow client missed some. Lives across connections; ends when the server shuts down.",
                "responses": { "200": { "description": "An event stream", "content": { "text/event-stream": { "schema": { "type": "string" } } } } }
            }},
            "/api/robot/connect": { "post": {
                "summary": "Connect the robot (two serial ports and a depth source) and drive it with the weights of a finished run or a shipped model. Driving route: from off the loopback interface it needs `Authorization: Bearer TOKEN` (mdrl serve --token).",
                "security": [{}, { "token": [] }],
                "requestBody": { "required": true, "content": { "application/json": { "schema": { "$ref": "#/components/schemas/RobotConnect" } } } },
                "responses": {
                    "200": json_response("Connected and driving", robot_ref()),
                    "400": error_response("A missing or bad field, or a port or depth source that cannot be opened; `field` names it"),
                    "403": forbidden.clone(),
                    "404": error_response("No finished run or shipped model by that name (field `weights`)"),
                    "409": error_response("A robot is connected already"),
                    "413": error_response("The body is over 64 KiB"),
                    "415": error_response("The body is not application/json"),
                    "503": error_response("The server is shutting down"),
                    "504": error_response("A board was opened but never reported; `field` names it")
                }
            }},
            "/api/robot/policy": { "post": {
                "summary": "Let other weights (a finished run or a shipped model, same algorithm and n) drive the connected robot from its next step. Driving route.",
                "security": [{}, { "token": [] }],
                "requestBody": { "required": true, "content": { "application/json": { "schema": { "type": "object", "required": ["weights"], "properties": { "weights": { "type": "string" } }, "additionalProperties": false } } } },
                "responses": {
                    "200": json_response("The new weights drive it", robot_ref()),
                    "400": error_response("A bad name, or weights of another algorithm or n (field `weights`)"),
                    "403": forbidden.clone(),
                    "404": error_response("No finished run or shipped model by that name"),
                    "409": error_response("No robot is connected"),
                    "415": error_response("The body is not application/json")
                }
            }},
            "/api/robot/stop": { "post": {
                "summary": "Speed 0 at once, then the run on the robot checkpoints and the ports are let go. Driving route.",
                "security": [{}, { "token": [] }],
                "responses": {
                    "200": json_response("Stopped", robot_ref()),
                    "403": forbidden,
                    "409": error_response("No robot is connected")
                }
            }},
            "/api/openapi.json": { "get": {
                "summary": "This document",
                "responses": { "200": json_response("OpenAPI 3.1", json!({ "type": "object" })) }
            }}
        },
        "components": {
        "securitySchemes": {
            "token": { "type": "http", "scheme": "bearer", "description": "The token of mdrl serve --token; requests from 127.0.0.1 or ::1 need none" }
        },
        "schemas": {
            "RobotConnect": {
                "type": "object",
                "required": ["kobuki", "ranges", "depth", "weights"],
                "additionalProperties": false,
                "properties": {
                    "kobuki": { "type": "string", "description": "The Kobuki's serial port (/dev/ttyUSB0, or a pty of mdrl emulate)" },
                    "ranges": { "type": "string", "description": "The IR Arduino's serial port" },
                    "depth": { "type": "string", "description": "tcp:HOST:PORT (a live stream) or a file or pipe of raw 16-bit little-endian millimetre frames" },
                    "depth_size": { "type": "string", "description": "WIDTHxHEIGHT of the depth frames, default 640x480" },
                    "weights": { "type": "string", "description": "A finished run's id or a shipped model's name (GET /api/models)" },
                    "learn": { "type": "boolean", "description": "Keep learning on board (default false)" },
                    "epsilon": { "type": "number", "minimum": 0, "maximum": 1, "description": "Exploration: ε for DQN, σ for DDPG" }
                }
            },
            "Robot": {
                "type": "object",
                "properties": {
                    "connected": { "type": "boolean" },
                    "status": { "type": "string", "enum": ["disconnected", "connecting", "driving", "paused", "stopped", "failed"] },
                    "step": { "type": "integer" },
                    "pose": { "type": ["object", "null"], "description": "Odometry, from where it connected", "properties": { "x": { "type": "number" }, "y": { "type": "number" }, "yaw": { "type": "number" } } },
                    "ranges": { "type": ["array", "null"], "items": { "type": "number" }, "description": "IR ranges [left, centre, right], metres" },
                    "bumpers": { "type": ["object", "null"], "properties": { "left": { "type": "boolean" }, "centre": { "type": "boolean" }, "right": { "type": "boolean" } } },
                    "battery_v": { "type": ["number", "null"] },
                    "charger": { "type": ["string", "null"], "enum": ["charged", "charging", "discharging", null] },
                    "speed_mm_s": { "type": "integer", "description": "The BaseControl on the wire now" },
                    "radius_mm": { "type": "integer" },
                    "collided": { "type": "boolean" },
                    "collisions": { "type": "integer" },
                    "hazard_stops": { "type": "integer" },
                    "weights": { "type": ["string", "null"] },
                    "learning": { "type": "boolean" },
                    "run": { "type": ["string", "null"], "description": "The run on the robot, a directory of DATA/robot/" },
                    "ports": { "type": ["object", "null"] },
                    "error": { "type": ["string", "null"] }
                }
            },
            "Error": {
                "type": "object",
                "required": ["error", "field"],
                "properties": {
                    "error": { "type": "string", "description": "What was wrong" },
                    "field": { "type": ["string", "null"], "description": "The field at fault, as a dotted path (memory.stack_frames), or null" }
                }
            },
            "RunConfig": {
                "type": "object",
                "description": "Every hyperparameter of a run (see GET /api/presets for complete examples). Unknown fields are refused.",
                "properties": {
                    "preset": { "type": "string", "enum": mdrl_learn::PRESETS },
                    "algorithm": { "type": "string", "enum": ["dqn", "ddpg"] },
                    "world": { "type": "string" },
                    "seed": { "type": "integer", "minimum": 0 },
                    "steps": { "type": "integer", "minimum": 1 },
                    "memory": { "type": "object", "properties": { "stack_frames": { "type": "integer", "minimum": 1, "maximum": 16 }, "replay_capacity": { "type": "integer", "minimum": 2, "maximum": mdrl_core::MAX_REPLAY_CAPACITY, "description": "transitions; at most 1,000,000 (4.8 GB of frames)" } } }
                }
            },
            "MetricRecord": {
                "type": "object",
                "properties": mdrl_learn::metric_names::ALL.iter().map(|name| (name.to_string(), json!({ "type": ["number", "null"] }))).collect::<serde_json::Map<String, Value>>()
            },
            "Run": {
                "type": "object",
                "properties": {
                    "id": { "type": "string" },
                    "status": { "type": "string", "enum": ["queued", "running", "stopped", "finished", "failed", "interrupted"] },
                    "step": { "type": "integer" },
                    "steps": { "type": "integer" },
                    "error": { "type": ["string", "null"] },
                    "created_unix_s": { "type": "integer" },
                    "updated_unix_s": { "type": "integer" },
                    "last_metrics": { "oneOf": [{ "$ref": "#/components/schemas/MetricRecord" }, { "type": "null" }] },
                    "config": { "$ref": "#/components/schemas/RunConfig" }
                }
            }
        }}
    })
}

/// Serves the document.
pub async fn document() -> Json<Value> {
    Json(openapi())
}
