//! Differential drive with collisions: the body stops at contact, counts one collision per
//! blocked step, keeps turning when blocked, and never enters an obstacle.

use mdrl_core::{ActionConfig, Body, DiscreteAction, Pose, Twist};
use mdrl_sim::{NoiseConfig, SimBody, SimConfig, parse_world};

const RADIUS: f32 = 0.177;

fn world(shapes: &str, start: Pose) -> mdrl_sim::World {
    let json = format!(
        r#"{{"name": "test", "floor": {{"min": [-4, -4], "max": [4, 4]}},
            "start": {{"x": {}, "y": {}, "yaw": {}}}, "shapes": [{shapes}]}}"#,
        start.x, start.y, start.yaw
    );
    parse_world(&json, "test.json").expect("valid test world")
}

const WALL_AT_ONE: &str =
    r#"{"type": "wall", "from": [1.05, -3], "to": [1.05, 3], "thickness": 0.1, "height": 1.0}"#;

#[test]
fn driving_forward_into_a_wall_stops_at_contact_with_one_collision_per_blocked_step() {
    let config = SimConfig {
        noise: NoiseConfig::off(),
        ..SimConfig::default()
    };
    let mut body = SimBody::new(world(WALL_AT_ONE, Pose::new(0.0, 0.0, 0.0)), config, 0).unwrap();
    let forward = DiscreteAction::Forward.to_twist(&ActionConfig::default());
    let contact_x = 1.0 - RADIUS;
    let mut blocked_steps = 0;
    let mut first_block = None;
    for step in 0..40 {
        let before = body.pose().x;
        let outcome = body.drive(forward).unwrap();
        let x = body.pose().x;
        assert!(
            x <= contact_x,
            "step {step}: centre at {x} is past contact at {contact_x}"
        );
        if outcome.collided {
            blocked_steps += 1;
            first_block.get_or_insert(step);
            assert!(
                contact_x - x < 1e-3,
                "a blocked move stops at contact, {x} vs {contact_x}"
            );
        } else {
            assert!(
                (x - before - 0.05).abs() < 1e-5,
                "a free step moves 0.25 m/s × 0.2 s"
            );
        }
    }
    // 0.823 m at 0.05 m a step: 16 free steps, then every step is blocked.
    assert_eq!(first_block, Some(16));
    assert_eq!(blocked_steps, 40 - 16);
    assert_eq!(body.stats().collisions, blocked_steps);
    assert_eq!(body.stats().steps, 40);

    // Turning in place against the wall is free, and turning away lets it drive off.
    assert!(!body.drive(Twist::new(0.0, 1.0)).unwrap().collided);
    for _ in 0..14 {
        body.drive(Twist::new(0.0, 1.0)).unwrap();
    }
    assert!(
        !body.drive(forward).unwrap().collided,
        "facing away, forward is free again"
    );
}

#[test]
fn no_speed_or_substep_count_lets_the_body_into_an_obstacle() {
    let shapes = [
        WALL_AT_ONE,
        r#"{"type": "cylinder", "centre": [-1.2, 0.3], "radius": 0.3, "height": 1.0}"#,
        r#"{"type": "box", "centre": [0, -1.5], "size": [1.0, 0.4], "yaw": 0.7, "height": 0.5}"#,
        r#"{"type": "table", "centre": [-1, 2], "size": [1.0, 0.8], "height": 0.75}"#,
    ]
    .join(",");
    let world = world(&shapes, Pose::new(0.0, 0.5, 0.3));
    for substeps in [1, 3, 10, 100] {
        for speed in [0.1, 1.0, 10.0, 100.0] {
            let mut config = SimConfig {
                noise: NoiseConfig::off(),
                substeps,
                ..SimConfig::default()
            };
            config.robot.max_wheel_speed_mps = 1000.0;
            let mut body = SimBody::new(world.clone(), config, 0).unwrap();
            let mut rng = mdrl_core::Rng::new(substeps as u64 * 1000 + speed as u64);
            for step in 0..300 {
                let twist = Twist::new(speed * rng.next_f32(), 4.0 * (rng.next_f32() - 0.5));
                body.drive(twist).unwrap();
                let p = body.pose();
                let inside = body
                    .scene()
                    .disc_overlap(glam::Vec2::new(p.x, p.y), RADIUS, 0.45);
                assert_eq!(
                    inside, None,
                    "substeps {substeps}, speed {speed}, step {step}: body inside shapes at {p:?}"
                );
                assert!(
                    p.x.abs() <= 4.0 - RADIUS + 1e-4 && p.y.abs() <= 4.0 - RADIUS + 1e-4,
                    "left the floor: {p:?}"
                );
            }
            if speed >= 1.0 {
                assert!(
                    body.stats().collisions > 0,
                    "at {speed} m/s something must be hit"
                );
            }
        }
    }
}

#[test]
fn the_body_passes_under_a_table_top_but_not_through_its_legs() {
    let table = r#"{"type": "table", "centre": [1.5, 0], "size": [1.4, 1.4], "height": 0.75}"#;
    let config = SimConfig {
        noise: NoiseConfig::off(),
        ..SimConfig::default()
    };
    let mut body = SimBody::new(world(table, Pose::new(0.0, 0.0, 0.0)), config.clone(), 0).unwrap();
    for _ in 0..40 {
        assert!(
            !body.drive(Twist::new(0.25, 0.0)).unwrap().collided,
            "between the legs, under the top"
        );
    }
    assert!(body.pose().x > 1.9);
    // Aimed at a leg (at (2.125, 0.625)), it stops.
    let leg = glam::Vec2::new(1.5 + 0.7 - 0.075, 0.7 - 0.075);
    let mut body = SimBody::new(
        world(table, Pose::new(0.0, 0.0, leg.y.atan2(leg.x))),
        config,
        0,
    )
    .unwrap();
    let mut hit = false;
    for _ in 0..60 {
        hit |= body.drive(Twist::new(0.25, 0.0)).unwrap().collided;
    }
    assert!(hit, "the leg blocks the body");
    let p = body.pose();
    assert!((glam::Vec2::new(p.x, p.y).distance(leg) - 0.025 - RADIUS).abs() < 1e-3);
}

#[test]
fn a_blocked_move_keeps_its_turn_and_loses_only_its_translation() {
    let config = SimConfig {
        noise: NoiseConfig::off(),
        ..SimConfig::default()
    };
    // Head-on against the wall, 1 mm short of contact.
    let start = Pose::new(1.0 - RADIUS - 1e-3, 0.0, 0.0);
    let mut body = SimBody::new(world(WALL_AT_ONE, start), config, 0).unwrap();
    // A little gas with a full turn, as a continuous actor whose gas never reaches 0 sends.
    // Wheel speeds of 0.05 ∓ 0.115 m/s are within the limit, so the command is not scaled.
    let outcome = body.drive(Twist::new(0.05, 1.0)).unwrap();
    assert!(outcome.collided, "the forward part runs into the wall");
    let p = body.pose();
    assert!(
        (p.yaw - 0.2).abs() < 1e-4,
        "the whole period's turn, 1 rad/s × 0.2 s, happens: yaw {}",
        p.yaw
    );
    assert!(
        p.x <= 1.0 - RADIUS && p.x >= start.x - 1e-4 && p.y.abs() < 1e-3,
        "the translation stops at contact: {p:?}"
    );
    let [left, right] = body.stats().wheel_travel_m;
    assert!(
        (right - left - 2.0 * 0.115 * 0.2).abs() < 1e-4,
        "the wheels turned the body by the whole 0.2 rad: {left} and {right}"
    );
    // Turning that way while still pressing on, it comes free within a quarter turn or so.
    let freed = (0..20).position(|_| !body.drive(Twist::new(0.05, 1.0)).unwrap().collided);
    assert!(
        freed.is_some_and(|step| step <= 10),
        "turning with a little gas frees the body: {freed:?}"
    );
}

#[test]
fn turning_in_place_keeps_position_and_integrates_heading() {
    let config = SimConfig {
        noise: NoiseConfig::off(),
        ..SimConfig::default()
    };
    let mut body = SimBody::new(world("", Pose::new(0.0, 0.0, 0.0)), config, 0).unwrap();
    for _ in 0..5 {
        body.drive(Twist::new(0.0, 1.0)).unwrap();
    }
    let p = body.pose();
    assert_eq!((p.x, p.y), (0.0, 0.0));
    assert!((p.yaw - 1.0).abs() < 1e-5, "1 rad/s for 1 s, got {}", p.yaw);
    let [left, right] = body.stats().wheel_travel_m;
    assert!(
        (right - 0.115).abs() < 1e-5 && (left + 0.115).abs() < 1e-5,
        "wheels roll ±b/2 per radian"
    );
    // A full circle of radius 0.5 m comes back to the start.
    for _ in 0..((std::f32::consts::TAU / 0.5 / 0.2).round() as usize) {
        body.drive(Twist::new(0.25, 0.5)).unwrap();
    }
    let q = body.pose();
    assert!(
        q.x.abs() < 0.02 && q.y.abs() < 0.02,
        "back near the start: {q:?}"
    );
}

#[test]
fn a_saved_state_with_a_pose_off_the_floor_is_refused() {
    use mdrl_core::Body as _;
    let world = mdrl_sim::shipped::world("simple").unwrap().unwrap();
    let mut body =
        mdrl_sim::SimBody::new(world.clone(), mdrl_sim::SimConfig::default(), 1).unwrap();
    let saved: serde_json::Value = serde_json::from_slice(&body.save_state()).unwrap();
    // JSON has no NaN or infinity, so off the floor is what a damaged state can say.
    for (x, y) in [(1e9, 0.0), (0.0, -1e9), (3.4e38, 3.4e38)] {
        let mut state = saved.clone();
        state["pose"]["x"] = serde_json::json!(x);
        state["pose"]["y"] = serde_json::json!(y);
        let bytes = serde_json::to_vec(&state).unwrap();
        assert!(
            body.load_state(&bytes).is_err(),
            "pose ({x}, {y}) was taken"
        );
    }
    let mut fresh = mdrl_sim::SimBody::new(world, mdrl_sim::SimConfig::default(), 1).unwrap();
    fresh
        .load_state(&serde_json::to_vec(&saved).unwrap())
        .expect("a state of its own floor loads");
}
