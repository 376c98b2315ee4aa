//! Mirror augmentation (`dqn.mirror`) learns a flipped frame as what the robot would see in the
//! mirror image of its room. This checks that claim against the simulator: in `simple`
//! reflected about its x axis, at the reflected pose, the fused frame is the original frame
//! with every row reversed, and the IR readings and bumpers trade sides.

use mdrl_core::{Body, FRAME_HEIGHT, FRAME_LEN, FRAME_WIDTH, Pose, fuse};
use mdrl_learn::RunConfig;
use mdrl_learn::mirror::mirror_odd_transitions;
use mdrl_learn::replay::Batch;
use mdrl_sim::{NoiseConfig, Shape, SimBody, SimConfig, World, shipped};

/// `world` reflected about the x axis (y → −y, yaw → −yaw), its start pose `start`.
fn reflected(world: &World, start: Pose) -> World {
    let flip = |[x, y]: [f32; 2]| [x, -y];
    let shapes = world
        .shapes
        .iter()
        .map(|shape| match shape.clone() {
            Shape::Wall(mut w) => {
                (w.from, w.to) = (flip(w.from), flip(w.to));
                Shape::Wall(w)
            }
            Shape::Box(mut b) => {
                (b.centre, b.yaw) = (flip(b.centre), -b.yaw);
                Shape::Box(b)
            }
            Shape::Cylinder(mut c) => {
                c.centre = flip(c.centre);
                Shape::Cylinder(c)
            }
            Shape::Table(mut t) => {
                (t.centre, t.yaw) = (flip(t.centre), -t.yaw);
                Shape::Table(t)
            }
        })
        .collect();
    let mut floor = world.floor;
    (floor.min[1], floor.max[1]) = (-world.floor.max[1], -world.floor.min[1]);
    World {
        floor,
        start: Pose::new(start.x, -start.y, -start.yaw),
        shapes,
        ..world.clone()
    }
}

/// What a noiseless robot placed at `pose` in `world` senses, or `None` where it does not fit.
fn sense_at(world: &World, pose: Pose) -> Option<mdrl_core::RawSensors> {
    let placed = World {
        start: pose,
        ..world.clone()
    };
    let config = SimConfig {
        noise: NoiseConfig::off(),
        ..SimConfig::default()
    };
    let mut body = SimBody::new(placed, config, 0).ok()?;
    Some(body.sense().expect("a simulated body always senses"))
}

/// The exploring DQN's fusion without the bands drawn from the memory of visits, which are not
/// the camera's: this is the sensing.
fn sensing_fusion() -> mdrl_core::FusionConfig {
    mdrl_core::FusionConfig {
        visit_rows: 0,
        frontier_rows: 0,
        planner_rows: 0,
        ..RunConfig::preset("explore-dqn-novelty-led-n1")
            .unwrap()
            .fusion
    }
}

#[test]
fn a_mirrored_frame_is_what_the_robot_sees_in_the_mirrored_room() {
    let simple = shipped::world("simple").unwrap().unwrap();
    let fusion = sensing_fusion();
    let (mut poses, mut near_ir, mut pressed, mut pixels, mut off_by_one) = (0, 0, 0, 0, 0);
    for xi in -4..=4 {
        for yi in -4..=4 {
            for yaw in [0.0_f32, 0.9, 2.3, -1.4, -2.9] {
                let pose = Pose::new(xi as f32 * 0.62, yi as f32 * 0.62 + 0.1, yaw);
                let mirror = reflected(&simple, pose);
                let (Some(seen), Some(seen_mirrored)) =
                    (sense_at(&simple, pose), sense_at(&mirror, mirror.start))
                else {
                    continue;
                };
                poses += 1;
                // The IR sensors and bumpers are [left, centre, right]: they trade sides.
                let mut ranges = seen.ranges;
                ranges.reverse();
                for (a, b) in ranges.iter().zip(seen_mirrored.ranges) {
                    assert!(
                        (a - b).abs() < 1e-4,
                        "ranges {:?} against {:?}",
                        seen.ranges,
                        seen_mirrored.ranges
                    );
                }
                let mut bumpers = seen.bumpers;
                bumpers.reverse();
                assert_eq!(bumpers, seen_mirrored.bumpers);
                near_ir += usize::from(seen.ranges.iter().any(|&r| r < fusion.threshold_m));
                pressed += usize::from(seen.bumpers.iter().any(|&b| b));

                let frame = fuse(&seen, &fusion);
                let frame_mirrored = fuse(&seen_mirrored, &fusion);
                for row in 0..FRAME_HEIGHT {
                    for column in 0..FRAME_WIDTH {
                        let a = frame.get(row, column);
                        let b = frame_mirrored.get(row, FRAME_WIDTH - 1 - column);
                        // The same ray cast the other way round the room: equal depths up to
                        // float rounding, which may cross one byte of the encoding.
                        assert!(
                            a.abs_diff(b) <= 1,
                            "pose {pose:?}, row {row}, column {column}: {a} against {b}"
                        );
                        off_by_one += usize::from(a != b);
                        pixels += 1;
                    }
                }
            }
        }
    }
    assert!(poses > 100, "only {poses} poses fit");
    assert!(
        near_ir > 10,
        "the IR fusion was met at {near_ir} poses only"
    );
    assert!(pressed > 0, "no pose pressed a bumper");
    assert!(
        off_by_one * 1000 < pixels,
        "{off_by_one} of {pixels} pixels off by one"
    );
}

#[test]
fn the_augmentation_flips_a_real_frame_into_the_mirrored_rooms_frame() {
    // The same check through the batch the DQN learns from: a state and its mirror image.
    let simple = shipped::world("simple").unwrap().unwrap();
    let fusion = sensing_fusion();
    let pose = Pose::new(1.0, 0.4, 0.7);
    let mirror = reflected(&simple, pose);
    let as_state = |sensors| -> Vec<f32> {
        fuse(&sensors, &fusion)
            .as_bytes()
            .iter()
            .map(|&b| f32::from(b) / 255.0)
            .collect()
    };
    let state = as_state(sense_at(&simple, pose).unwrap());
    let state_mirrored = as_state(sense_at(&mirror, mirror.start).unwrap());
    assert_ne!(
        state, state_mirrored,
        "an asymmetric view, or the test says nothing"
    );
    let mut batch = Batch {
        states: [state.clone(), state.clone()].concat(),
        next_states: [state.clone(), state.clone()].concat(),
        actions: vec![[0.0, 0.0]; 2],
        rewards: vec![0.0; 2],
        size: 2,
        ..Batch::default()
    };
    mirror_odd_transitions(&mut batch, 1);
    assert_eq!(&batch.states[..FRAME_LEN], &state[..]);
    let flipped = &batch.states[FRAME_LEN..];
    let worst = flipped
        .iter()
        .zip(&state_mirrored)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0_f32, f32::max);
    assert!(worst <= 1.0 / 255.0 + 1e-6, "largest difference {worst}");
}
