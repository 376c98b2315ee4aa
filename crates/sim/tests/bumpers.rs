//! The simulated bumpers: pressed on the side where something touches the front half of the
//! body, so that a blocked Forward shows in the state even where no other sensor looks.

use mdrl_core::{Body, Twist};
use mdrl_sim::bumpers::{BUMPER_CENTRE, BUMPER_LEFT, BUMPER_RIGHT};
use mdrl_sim::{NoiseConfig, SimBody, SimConfig, parse_world};

const FORWARD: Twist = Twist {
    linear: 0.25,
    angular: 0.0,
};
const LEFT: Twist = Twist {
    linear: 0.0,
    angular: 1.0,
};

/// A large floor with `shapes` (JSON objects) and the robot at the origin facing +x.
fn body_with(shapes: &str) -> SimBody {
    let json = format!(
        r#"{{"name": "test", "floor": {{"min": [-10, -10], "max": [10, 10]}},
            "start": {{"x": 0, "y": 0, "yaw": 0}}, "shapes": [{shapes}]}}"#
    );
    let config = SimConfig {
        noise: NoiseConfig::off(),
        ..SimConfig::default()
    };
    SimBody::new(parse_world(&json, "test.json").unwrap(), config, 1).unwrap()
}

/// A wall across the x axis whose near face is at x = 1.
const WALL: &str =
    r#"{"type": "wall", "from": [1.05, -3], "to": [1.05, 3], "thickness": 0.1, "height": 1.0}"#;

fn bumpers(body: &mut SimBody) -> [bool; 3] {
    body.sense().unwrap().bumpers
}

fn only(bumper: usize) -> [bool; 3] {
    let mut pressed = [false; 3];
    pressed[bumper] = true;
    pressed
}

#[test]
fn driving_into_a_wall_presses_the_centre_then_turning_moves_the_contact_round_and_off() {
    let mut body = body_with(WALL);
    assert_eq!(bumpers(&mut body), [false; 3], "0.82 m from the wall");
    let mut blocked = false;
    for _ in 0..30 {
        blocked = body.drive(FORWARD).unwrap().collided;
        if blocked {
            break;
        }
    }
    assert!(blocked, "Forward reaches the wall");
    assert_eq!(bumpers(&mut body), only(BUMPER_CENTRE), "head on");

    // Each Left turns 0.2 rad in place, which a round body can always do; the contact then
    // lies to the right of the heading.
    for _ in 0..4 {
        assert!(!body.drive(LEFT).unwrap().collided);
    }
    assert_eq!(bumpers(&mut body), only(BUMPER_RIGHT), "contact at −46°");
    assert!(
        body.drive(FORWARD).unwrap().collided,
        "Forward is still blocked, and the bumper says so"
    );
    for _ in 0..5 {
        body.drive(LEFT).unwrap();
    }
    assert_eq!(
        bumpers(&mut body),
        [false; 3],
        "contact behind the side, at −92°"
    );
    assert!(
        !body.drive(FORWARD).unwrap().collided,
        "and Forward is free again"
    );
}

#[test]
fn a_pillar_at_the_left_front_presses_the_left_bumper_where_no_other_sensor_sees_it() {
    // A pillar of radius 0.1 m whose surface is 1 mm from the body's outline, at 60° to the
    // left: between the left range sensor's ray (+30°) and the side, and outside the camera.
    let (bearing, distance) = (60f32.to_radians(), 0.177 + 0.1 + 0.001);
    let mut body = body_with(&format!(
        r#"{{"type": "cylinder", "centre": [{}, {}], "radius": 0.1, "height": 0.5}}"#,
        distance * bearing.cos(),
        distance * bearing.sin()
    ));
    let sensors = body.sense().unwrap();
    assert_eq!(sensors.bumpers, only(BUMPER_LEFT));
    assert!(
        sensors.ranges.iter().all(|&r| r > 0.5),
        "no range sensor reads it: {:?}",
        sensors.ranges
    );
    assert_eq!(
        sensors.depth,
        body_with("").sense().unwrap().depth,
        "nor the camera: the image is the one of the empty floor"
    );
    assert!(
        body.drive(FORWARD).unwrap().collided,
        "yet Forward is blocked"
    );
}

#[test]
fn a_table_top_the_body_stands_under_presses_nothing() {
    // The top spans x from 0.1 to 1.1 m, over the front of the body; the legs are far.
    let mut body =
        body_with(r#"{"type": "table", "centre": [0.6, 0], "size": [1.0, 1.4], "height": 0.75}"#);
    assert_eq!(bumpers(&mut body), [false; 3]);
}
