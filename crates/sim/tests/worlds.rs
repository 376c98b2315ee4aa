//! Shipped worlds load; malformed or impossible worlds are refused with an error that names the
//! file, the object and the field.

use mdrl_sim::{SimBody, SimConfig, WorldError, parse_world, shipped};

fn error_of(json: &str) -> WorldError {
    parse_world(json, "bad.json").expect_err("this world must be refused")
}

/// A valid world around `shapes`, so each test breaks exactly one thing.
fn with_shapes(shapes: &str) -> String {
    format!(
        r#"{{"name": "t", "floor": {{"min": [-3, -3], "max": [3, 3]}}, "start": {{"x": 0, "y": 0}}, "shapes": [{shapes}]}}"#
    )
}

const GOOD_BOX: &str = r#"{"type": "box", "centre": [2, 2], "size": [0.5, 0.5], "height": 0.5}"#;

#[test]
fn every_shipped_world_loads_and_holds_a_robot() {
    let names: Vec<&str> = shipped::names().collect();
    assert_eq!(names, ["simple", "complex", "lab"]);
    for name in names {
        let world = shipped::world(name)
            .expect("listed")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(world.name, name);
        let body = SimBody::new(world, SimConfig::default(), 0).unwrap();
        let free = body.coverage().free_area_m2();
        assert!(free > 20.0, "{name}: free floor {free} m²");
    }
    assert!(shipped::world("nowhere").is_none());
}

#[test]
fn shipped_world_files_on_disk_are_the_embedded_ones() {
    for name in shipped::names() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../worlds/{name}.json"));
        let from_disk = mdrl_sim::load_world(&path).unwrap();
        assert_eq!(from_disk, shipped::world(name).unwrap().unwrap());
    }
}

/// The development worlds (`worlds/dev/`, never shipped in the binary) are read from disk by
/// the development sweeps: each must load, hold the robot at its start and have open floor.
#[test]
fn every_development_world_loads_and_holds_a_robot() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/dev");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "json"))
        .map(|path| {
            let world = mdrl_sim::load_world(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                Some(world.name.as_str()),
                path.file_stem().and_then(|s| s.to_str())
            );
            let body = SimBody::new(world.clone(), SimConfig::default(), 0).unwrap();
            let free = body.coverage().free_area_m2();
            assert!(free > 30.0, "{}: free floor {free} m²", world.name);
            world.name
        })
        .collect();
    names.sort();
    assert_eq!(names, ["flat", "hall", "office", "workshop"]);
}

#[test]
fn complex_is_bigger_and_busier_than_simple() {
    let simple = shipped::world("simple").unwrap().unwrap();
    let complex = shipped::world("complex").unwrap().unwrap();
    let area = |w: &mdrl_sim::World| w.floor.size()[0] * w.floor.size()[1];
    assert!(area(&complex) > 2.0 * area(&simple));
    assert!(complex.shapes.len() > 2 * simple.shapes.len());
    let kinds: std::collections::BTreeSet<&str> = complex.shapes.iter().map(|s| s.kind()).collect();
    assert_eq!(kinds.len(), 4, "every kind of shape: {kinds:?}");
    let lab = shipped::world("lab").unwrap().unwrap();
    assert!(
        lab.shapes.iter().filter(|s| s.kind() == "table").count() >= 6,
        "the lab has rows of tables"
    );
}

#[test]
fn an_unknown_shape_is_named_by_index_and_field() {
    let e = error_of(&with_shapes(&format!(
        r#"{GOOD_BOX}, {{"type": "sphere", "centre": [0, 1], "radius": 1}}"#
    )));
    assert_eq!(
        (e.file.as_str(), e.path.as_str()),
        ("bad.json", "shapes[1].type")
    );
    assert!(e.message.contains("sphere"), "{e}");
    assert!(
        e.to_string().starts_with("bad.json: shapes[1].type: "),
        "{e}"
    );
}

#[test]
fn a_negative_size_is_named_by_index_and_field() {
    let e = error_of(&with_shapes(
        r#"{"type": "box", "centre": [2, 2], "size": [0.5, -1], "height": 0.5}"#,
    ));
    assert_eq!(e.path, "shapes[0].size[1]");
    assert!(e.message.contains("positive"), "{e}");
    let e = error_of(&with_shapes(&format!(
        r#"{GOOD_BOX}, {GOOD_BOX}, {{"type": "cylinder", "centre": [-2, 2], "radius": 0, "height": 1}}"#
    )));
    assert_eq!(e.path, "shapes[2].radius");
}

#[test]
fn a_start_inside_an_obstacle_is_refused() {
    let e = error_of(&with_shapes(&format!(
        r#"{GOOD_BOX}, {{"type": "cylinder", "centre": [0.3, 0], "radius": 0.2, "height": 1}}"#
    )));
    assert_eq!(e.path, "start");
    assert!(
        e.message.contains("shapes[1]") && e.message.contains("cylinder"),
        "{e}"
    );
    let off_floor = r#"{"name": "t", "floor": {"min": [-3, -3], "max": [3, 3]}, "start": {"x": 2.9, "y": 0}, "shapes": []}"#;
    assert_eq!(error_of(off_floor).path, "start");
    // Under a table top is a fine place to start.
    parse_world(
        &with_shapes(r#"{"type": "table", "centre": [0, 0], "size": [1.2, 1.2], "height": 0.75}"#),
        "ok.json",
    )
    .unwrap();
}

#[test]
fn non_finite_and_mistyped_numbers_are_named() {
    let e = error_of(&with_shapes(
        r#"{"type": "cylinder", "centre": [1, 1], "radius": 0.2, "height": 1e999}"#,
    ));
    assert_eq!(e.path, "shapes[0].height", "{e}");
    let e = error_of(&with_shapes(
        r#"{"type": "cylinder", "centre": [1, "x"], "radius": 0.2, "height": 1}"#,
    ));
    assert_eq!(e.path, "shapes[0].centre[1]", "{e}");
    let e = error_of(
        r#"{"name": "t", "floor": {"min": [-3, -3], "max": [3, 3]}, "start": {"x": 0, "y": "0"}}"#,
    );
    assert_eq!(e.path, "start.y", "{e}");
}

#[test]
fn missing_and_unknown_fields_are_named() {
    let e = error_of(&with_shapes(
        r#"{"type": "wall", "from": [1, 1], "to": [1, 2], "height": 1}"#,
    ));
    assert_eq!(e.path, "shapes[0].thickness");
    assert!(e.message.contains("missing"), "{e}");
    let e = error_of(&with_shapes(
        r#"{"type": "box", "centre": [2, 2], "size": [0.5, 0.5], "height": 0.5, "radius": 1}"#,
    ));
    assert_eq!(e.path, "shapes[0].radius", "a box has no radius: {e}");
    let e = error_of(&with_shapes(
        r#"{"type": "box", "centre": [2, 2], "size": [0.5, 0.5], "height": 0.5, "colour": "red"}"#,
    ));
    assert!(
        e.path.starts_with("shapes[0]") && e.message.contains("colour"),
        "{e}"
    );
    let e = error_of(&with_shapes(r#"{"centre": [2, 2]}"#));
    assert_eq!(e.path, "shapes[0].type");
}

#[test]
fn impossible_geometry_is_refused() {
    let e = error_of(
        r#"{"name": "t", "floor": {"min": [3, -3], "max": [-3, 3]}, "start": {"x": 0, "y": 0}}"#,
    );
    assert_eq!(e.path, "floor.max[0]");
    let e = error_of(&with_shapes(
        r#"{"type": "wall", "from": [1, 1], "to": [1, 1], "thickness": 0.1, "height": 1}"#,
    ));
    assert_eq!(e.path, "shapes[0].to");
    let e = error_of(&with_shapes(
        r#"{"type": "table", "centre": [2, 2], "size": [0.2, 1], "height": 0.7, "leg_radius": 0.1}"#,
    ));
    assert_eq!(e.path, "shapes[0].leg_radius");
    let e = error_of(&with_shapes(
        r#"{"type": "table", "centre": [2, 2], "size": [1, 1], "height": 0.03}"#,
    ));
    assert_eq!(e.path, "shapes[0].top_thickness");
}

#[test]
fn broken_json_names_the_file_and_position() {
    let e = error_of(r#"{"name": "t", "floor": "#);
    assert_eq!(e.file, "bad.json");
    assert!(e.message.contains("line 1"), "{e}");
    let missing = std::path::Path::new("/nonexistent/world.json");
    let e = mdrl_sim::load_world(missing).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent/world.json: cannot read"),
        "{e}"
    );
}
