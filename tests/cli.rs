//! The `mdrl` command line end to end: each verb's output, and one clear line naming the
//! argument (with exit code 2, never a panic) for each kind of bad argument.

use std::process::{Command, Output};

fn mdrl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mdrl"))
        .args(args)
        .output()
        .expect("the mdrl binary runs")
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// Runs `args`, expects failure with exactly one line on stderr, and returns that line.
fn refused(args: &[&str]) -> String {
    let output = mdrl(args);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(
        output.status.code(),
        Some(2),
        "{args:?} must exit with 2, stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?} must give one line, got: {stderr}");
    lines[0].to_string()
}

#[test]
fn worlds_lists_the_shipped_worlds() {
    let output = mdrl(&["worlds", "--json"]);
    assert!(output.status.success());
    let worlds: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let names: Vec<&str> = worlds
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["simple", "complex", "lab"]);
    assert!(
        worlds[1]["free_area_m2"].as_f64().unwrap() > worlds[0]["free_area_m2"].as_f64().unwrap()
    );
    let table = stdout(&mdrl(&["worlds"]));
    assert!(
        table.lines().count() == 4 && table.contains("6 x 6"),
        "{table}"
    );
}

#[test]
fn sense_reports_depth_ranges_and_fused_frame() {
    let output = mdrl(&[
        "sense",
        "--world",
        "simple",
        "--pose",
        "0,0,0",
        "--no-noise",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(doc["depth_m"].as_array().unwrap().len(), 60);
    assert_eq!(doc["depth_m"][0].as_array().unwrap().len(), 80);
    assert_eq!(doc["fused"][59].as_array().unwrap().len(), 80);
    // Facing +x from the centre of simple: the wall's inner face is at 2.9 m, beyond IR range.
    assert_eq!(doc["ranges_m"]["centre"].as_f64().unwrap(), 2.0);

    let pgm = mdrl(&[
        "sense",
        "--world",
        "worlds/lab.json",
        "--pose=-0.6,0.2,0",
        "--format",
        "pgm",
    ]);
    assert!(pgm.status.success());
    let header = b"P5\n";
    assert_eq!(&pgm.stdout[..3], header);
    let text = String::from_utf8_lossy(&pgm.stdout[..200]);
    assert!(
        text.contains("160 60\n255\n"),
        "raw and fused side by side: {text}"
    );
}

#[test]
fn sense_shows_the_clearance_view_closing_a_gap_the_body_cannot_pass() {
    // Against the east wall of the development world flat, facing north: the camera sees on
    // past the pillar through a 0.35 m gap (the body is 0.354 m across).
    let middle = |radius: &str| -> Vec<u64> {
        let output = mdrl(&[
            "sense",
            "--world",
            "worlds/dev/flat.json",
            "--pose=4.22,-0.7,1.5708",
            "--no-noise",
            "--clearance-radius-m",
            radius,
        ]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let doc: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
        (36..44)
            .map(|c| doc["fused"][29][c].as_u64().unwrap())
            .collect()
    };
    // Byte 51 is 1 m: the paper's fusion shows more, the clearance view less than half of it.
    assert!(middle("0").iter().all(|&b| b > 51), "{:?}", middle("0"));
    assert!(middle("0.2").iter().all(|&b| b < 25), "{:?}", middle("0.2"));
    for bad in ["-1", "nan", "2"] {
        assert!(
            refused(&[
                "sense",
                "--world",
                "simple",
                "--pose",
                "0,0,0",
                "--clearance-radius-m",
                bad
            ])
            .contains("--clearance-radius-m"),
            "{bad}"
        );
    }
}

#[test]
fn sim_drives_a_policy_and_reports_exploration() {
    let output = mdrl(&[
        "sim", "--world", "simple", "--steps", "300", "--policy", "forward", "--seed", "3",
    ]);
    assert!(output.status.success());
    let text = stdout(&output);
    for field in ["steps/s", "coverage", "collisions", "reward sum"] {
        assert!(text.contains(field), "missing {field}: {text}");
    }
    // Straight ahead from the centre of simple hits the wall after about 55 steps.
    let collisions: u64 = text
        .lines()
        .find(|l| l.trim_start().starts_with("collisions"))
        .unwrap()
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        collisions > 200,
        "forward only must keep hitting the wall: {text}"
    );
}

#[test]
fn sim_prints_the_evaluation_record_as_json_and_drives_the_frontier_explorer() {
    let run = |policy: &str| -> serde_json::Value {
        let output = mdrl(&[
            "sim", "--world", "simple", "--steps", "2000", "--policy", policy, "--seed", "31",
            "--json",
        ]);
        assert!(output.status.success());
        serde_json::from_str(stdout(&output).trim()).expect("one JSON line")
    };
    let frontier = run("frontier");
    assert_eq!(frontier["policy"], "frontier");
    assert_eq!(frontier["world"], "simple");
    assert_eq!(frontier["steps"], 2000);
    // Driven again, the same record: a seeded drive is reproduced.
    assert_eq!(run("frontier"), frontier, "a seeded drive is reproduced");
    let forward = run("forward");
    assert!(
        forward["collisions_per_1k"].as_f64().unwrap() > 500.0,
        "{forward}"
    );
    assert!(
        frontier["collisions_per_1k"].as_f64().unwrap() < 10.0
            && frontier["coverage"].as_f64().unwrap() > forward["coverage"].as_f64().unwrap(),
        "{frontier}"
    );
}

#[test]
fn bad_arguments_get_one_line_naming_the_argument() {
    assert!(refused(&["sim", "--steps", "-5"]).contains("--steps"));
    assert!(refused(&["sim", "--steps", "many"]).contains("--steps"));
    assert!(refused(&["sim", "--steps", "0"]).contains("--steps"));
    assert!(refused(&["sim", "--policy", "spin"]).contains("--policy"));
    assert!(refused(&["sim", "--world", "nowhere"]).contains("--world"));
    assert!(refused(&["sim", "--world", "missing/file.json"]).contains("--world"));
    assert!(refused(&["sim", "--seed", "x"]).contains("--seed"));
    assert!(refused(&["sense", "--world", "simple", "--pose", "1,2"]).contains("--pose"));
    assert!(refused(&["sense", "--world", "simple", "--pose", "1,2,nan"]).contains("--pose"));
    assert!(
        refused(&["sense", "--world", "simple", "--pose", "2.9,0,0"]).contains("--pose"),
        "inside the wall"
    );
    assert!(
        refused(&[
            "sense", "--world", "simple", "--pose", "0,0,0", "--format", "png"
        ])
        .contains("--format")
    );
    assert!(
        refused(&["sense", "--pose", "0,0,0"]).contains("--world"),
        "a missing argument is named"
    );
    assert!(refused(&["fly"]).contains("fly"));
}

#[test]
fn a_malformed_world_file_is_named_with_its_field() {
    let dir = std::env::temp_dir().join(format!("mdrl-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.json");
    std::fs::write(&path, r#"{"name": "b", "floor": {"min": [0, 0], "max": [4, 4]}, "start": {"x": 1, "y": 1}, "shapes": [{"type": "box", "centre": [3, 3], "size": [-1, 1], "height": 1}]}"#).unwrap();
    let line = refused(&["sim", "--world", path.to_str().unwrap()]);
    assert!(
        line.contains("broken.json") && line.contains("shapes[0].size[0]"),
        "{line}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
