//! The depth camera and the IR sensors against hand-computed geometry, noise off.

use mdrl_core::{
    Body, FRAME_HEIGHT, FRAME_WIDTH, FusionConfig, Pose, RANGE_CENTRE, RANGE_LEFT, RANGE_RIGHT,
    encode_depth, fuse,
};
use mdrl_sim::{NoiseConfig, SimBody, SimConfig, parse_world};

const RADIUS: f32 = 0.177;

fn quiet() -> SimConfig {
    SimConfig {
        noise: NoiseConfig::off(),
        ..SimConfig::default()
    }
}

/// A large floor with the given shapes (JSON objects) and the robot at `start`.
fn body_in(shapes: &str, start: Pose) -> SimBody {
    let json = format!(
        r#"{{"name": "test", "floor": {{"min": [-10, -10], "max": [10, 10]}},
            "start": {{"x": {}, "y": {}, "yaw": {}}}, "shapes": [{shapes}]}}"#,
        start.x, start.y, start.yaw
    );
    SimBody::new(
        parse_world(&json, "test.json").expect("test world is valid"),
        quiet(),
        1,
    )
    .unwrap()
}

/// A 6 m wide, 1 m high wall whose near face is at x = `face`, across the x axis.
fn wall_at(face: f32) -> String {
    format!(
        r#"{{"type": "wall", "from": [{x}, -3], "to": [{x}, 3], "thickness": 0.1, "height": 1.0}}"#,
        x = face + 0.05
    )
}

/// Upward slope of the ray of row `v` (as the camera defines it).
fn row_slope(v: usize) -> f32 {
    let fy = (FRAME_HEIGHT as f32 / 2.0) / (45.0f32.to_radians() / 2.0).tan();
    (FRAME_HEIGHT as f32 / 2.0 - (v as f32 + 0.5)) / fy
}

#[test]
fn wall_two_metres_ahead_reads_two_metres_in_every_pixel_that_sees_it() {
    // Camera on the front edge: the wall face is 2.0 m ahead of it.
    let mut body = body_in(&wall_at(RADIUS + 2.0), Pose::new(0.0, 0.0, 0.0));
    let sensors = body.sense().unwrap();
    let mut wall_pixels = 0;
    for v in 0..FRAME_HEIGHT {
        let s = row_slope(v);
        let height_at_wall = 0.30 + s * 2.0;
        let floor_depth = if s < 0.0 { 0.30 / -s } else { f32::INFINITY };
        for u in 0..FRAME_WIDTH {
            let depth = sensors.depth[v * FRAME_WIDTH + u];
            if (0.0..=1.0).contains(&height_at_wall) && floor_depth > 2.0 {
                assert!(
                    (depth - 2.0).abs() < 1e-4,
                    "pixel ({v}, {u}) sees the wall and must read z-depth 2.0, got {depth}"
                );
                wall_pixels += 1;
            } else if floor_depth <= 2.0 {
                assert!(
                    (depth - floor_depth).abs() < 1e-3,
                    "pixel ({v}, {u}) sees the floor at {floor_depth}, got {depth}"
                );
            } else {
                assert_eq!(
                    depth, 0.0,
                    "pixel ({v}, {u}) looks over the wall at nothing"
                );
            }
        }
    }
    assert!(
        wall_pixels >= 30 * FRAME_WIDTH,
        "most of the image is wall, got {wall_pixels} pixels"
    );
}

#[test]
fn a_wall_nearer_than_half_a_metre_reads_zero_and_fusion_fills_it_in() {
    let mut body = body_in(&wall_at(RADIUS + 0.4), Pose::new(0.0, 0.0, 0.0));
    let sensors = body.sense().unwrap();
    assert!(
        sensors.depth.iter().all(|&d| d == 0.0),
        "the camera is blind under 0.5 m"
    );
    assert!(
        (sensors.ranges[RANGE_CENTRE] - 0.4).abs() < 1e-5,
        "centre IR {:?}",
        sensors.ranges
    );
    let frame = fuse(&sensors, &FusionConfig::default());
    assert_eq!(
        frame.get(30, 40),
        encode_depth(0.4),
        "fusion writes the centre reading into its band"
    );
    let side = (RADIUS + 0.4 - RADIUS * 30f32.to_radians().cos()) / 30f32.to_radians().cos();
    assert!(side < 0.5);
    assert_eq!(frame.get(30, 0), encode_depth(sensors.ranges[RANGE_LEFT]));
    assert_eq!(frame.get(30, 79), encode_depth(sensors.ranges[RANGE_RIGHT]));
}

#[test]
fn side_ir_rays_hit_where_trigonometry_says() {
    let face = 1.5;
    let mut body = body_in(&wall_at(face), Pose::new(0.0, 0.0, 0.0));
    let ranges = body.sense().unwrap().ranges;
    let c = 30f32.to_radians().cos();
    // Each side sensor sits on the rim at ±30° and looks out at ±30°.
    let expected_side = (face - RADIUS * c) / c;
    assert!(
        (ranges[RANGE_LEFT] - expected_side).abs() < 1e-4,
        "left {} vs {expected_side}",
        ranges[RANGE_LEFT]
    );
    assert!(
        (ranges[RANGE_RIGHT] - expected_side).abs() < 1e-4,
        "right {} vs {expected_side}",
        ranges[RANGE_RIGHT]
    );
    assert!((ranges[RANGE_CENTRE] - (face - RADIUS)).abs() < 1e-4);

    // Turned by 30° to the left, the right sensor now looks straight at the wall.
    let mut turned = body_in(&wall_at(face), Pose::new(0.0, 0.0, 30f32.to_radians()));
    let ranges = turned.sense().unwrap().ranges;
    assert!(
        (ranges[RANGE_RIGHT] - (face - RADIUS)).abs() < 1e-4,
        "{ranges:?}"
    );
    let left_origin_x = RADIUS * (60f32.to_radians()).cos();
    let expected_left = (face - left_origin_x) / 60f32.to_radians().cos();
    assert_eq!(
        ranges[RANGE_LEFT], 2.0,
        "at 60° the wall is {expected_left} m away, beyond range"
    );
}

#[test]
fn nothing_in_range_reads_the_maximum() {
    let mut body = body_in("", Pose::new(0.0, 0.0, 0.0));
    let sensors = body.sense().unwrap();
    assert_eq!(sensors.ranges, [2.0; 3]);
    assert_eq!(sensors.depth[0], 0.0, "top-left looks up at nothing");
    assert!(
        sensors.depth[(FRAME_HEIGHT - 1) * FRAME_WIDTH + 40] > 0.7,
        "the bottom row sees the floor"
    );
}

#[test]
fn a_table_top_shows_in_the_depth_image_but_not_in_the_ir() {
    // A 1.2 m square table 1.5 m ahead, legs at its corners: the IR rays pass between them.
    let table = r#"{"type": "table", "centre": [1.5, 0], "size": [1.2, 1.2], "height": 0.75}"#;
    let mut body = body_in(table, Pose::new(0.0, 0.0, 0.0));
    let sensors = body.sense().unwrap();
    assert_eq!(
        sensors.ranges, [2.0; 3],
        "the IR sensors at 0.10 m see no table top"
    );
    // The top row looks up at the underside (0.71 m) of the top.
    let s = row_slope(0);
    let expected = (0.71 - 0.30) / s;
    let underside = sensors.depth[40];
    assert!(
        (underside - expected).abs() < 1e-3,
        "top row sees the underside at {expected}, got {underside}"
    );

    let mut empty = body_in("", Pose::new(0.0, 0.0, 0.0));
    assert_eq!(
        empty.sense().unwrap().depth[40],
        0.0,
        "without the table the top row sees nothing"
    );

    // Turned towards a leg, the centre IR reads it.
    let leg = glam::Vec2::new(1.5 + 0.6 - 0.075, 0.6 - 0.075);
    let yaw = leg.y.atan2(leg.x);
    let mut facing_leg = body_in(table, Pose::new(0.0, 0.0, yaw));
    let centre = facing_leg.sense().unwrap().ranges[RANGE_CENTRE];
    let expected = leg.length() - 0.025 - RADIUS;
    assert!(
        (centre - expected).abs() < 2e-3,
        "leg at {expected}, read {centre}"
    );
}

#[test]
fn noise_is_seeded_and_switchable() {
    let world = mdrl_sim::shipped::world("simple").unwrap().unwrap();
    let sense = |seed, noise: NoiseConfig| {
        let config = SimConfig {
            noise,
            ..SimConfig::default()
        };
        SimBody::new(world.clone(), config, seed)
            .unwrap()
            .sense()
            .unwrap()
    };
    assert_eq!(
        sense(5, NoiseConfig::default()),
        sense(5, NoiseConfig::default()),
        "same seed, same noise"
    );
    assert_ne!(
        sense(5, NoiseConfig::default()).depth,
        sense(6, NoiseConfig::default()).depth
    );
    assert_eq!(
        sense(5, NoiseConfig::off()),
        sense(6, NoiseConfig::off()),
        "no noise: the seed does not matter"
    );
    let clean = sense(5, NoiseConfig::off());
    let noisy = sense(5, NoiseConfig::default());
    let dropped = clean
        .depth
        .iter()
        .zip(&noisy.depth)
        .filter(|(c, n)| **c > 0.0 && **n == 0.0)
        .count();
    assert!(dropped < 100, "about 0.5 % dropout, got {dropped}");
    let mean_abs: f32 = clean
        .depth
        .iter()
        .zip(&noisy.depth)
        .filter(|(c, n)| **c > 0.0 && **n > 0.0)
        .map(|(c, n)| (c - n).abs())
        .sum::<f32>()
        / 4000.0;
    assert!(
        mean_abs > 1e-4 && mean_abs < 0.02,
        "axial noise of millimetres, got mean |dz| = {mean_abs}"
    );
}

#[test]
fn a_ray_grazing_a_thin_leg_in_lab_reads_the_leg_not_the_wall_behind_it() {
    // A regression pose: column 10 grazes a 25 mm table leg 2.8 m away, 9 to 41 µm inside its
    // edge, and read the wall behind it (4.477 m) until the ray–circle test kept its precision.
    let mut world = mdrl_sim::shipped::world("lab").unwrap().unwrap();
    world.start = Pose::new(0.0571, 2.7012, 2.8999);
    let mut body = SimBody::new(world, quiet(), 1).unwrap();
    let depth = body.sense().unwrap().depth;
    let column = |c: usize| {
        (21..35)
            .map(|v| depth[v * FRAME_WIDTH + c])
            .collect::<Vec<f32>>()
    };
    for (v, reading) in (21..35).zip(column(10)) {
        assert!(
            (reading - 2.81).abs() < 0.02,
            "row {v}, column 10 reads {reading} m, not the leg at about 2.81 m"
        );
    }
    // The next column sees the same leg squarely.
    assert!(
        column(11)
            .iter()
            .all(|reading| (reading - 2.806).abs() < 0.005)
    );
}
