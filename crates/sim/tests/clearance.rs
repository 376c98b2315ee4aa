//! The clearance view (`fusion.clearance_radius_m`, `mdrl_core::clearance`) in the simulator:
//! two pillars ahead with a gap between them that the body (0.354 m across) cannot pass look
//! closed, while the camera alone sees straight through; a gap it can pass looks open.

use mdrl_core::{Body, FRAME_HEIGHT, FusionConfig, encode_depth, fuse};
use mdrl_sim::{NoiseConfig, SimBody, SimConfig, parse_world};

/// A 6 m square room, the robot at its centre facing +x, and two pillars of radius 0.1 m whose
/// edges are `gap` metres apart across the robot's heading, 1.2 m ahead.
fn pillars(gap: f32) -> SimBody {
    let y = gap / 2.0 + 0.1;
    let text = format!(
        r#"{{"name": "pillars", "floor": {{"min": [-3, -3], "max": [3, 3]}},
            "start": {{"x": 0, "y": 0, "yaw": 0}},
            "shapes": [
              {{"type": "wall", "from": [-2.95, -2.95], "to": [2.95, -2.95], "thickness": 0.1, "height": 1}},
              {{"type": "wall", "from": [2.95, -2.95], "to": [2.95, 2.95], "thickness": 0.1, "height": 1}},
              {{"type": "wall", "from": [2.95, 2.95], "to": [-2.95, 2.95], "thickness": 0.1, "height": 1}},
              {{"type": "wall", "from": [-2.95, 2.95], "to": [-2.95, -2.95], "thickness": 0.1, "height": 1}},
              {{"type": "cylinder", "centre": [1.2, {y}], "radius": 0.1, "height": 1}},
              {{"type": "cylinder", "centre": [1.2, {neg}], "radius": 0.1, "height": 1}}
            ]}}"#,
        neg = -y
    );
    let world = parse_world(&text, "pillars.json").unwrap();
    let config = SimConfig {
        noise: NoiseConfig::off(),
        ..SimConfig::default()
    };
    SimBody::new(world, config, 0).unwrap()
}

/// The fused bytes of the two middle columns in the rows that look level or up (where the
/// camera meets what stands in the way, not the floor).
fn middle_columns(gap: f32, clearance_radius_m: f32) -> Vec<u8> {
    let sensors = pillars(gap).sense().unwrap();
    let fusion = FusionConfig {
        no_reading_as_far: true,
        clearance_radius_m,
        ..FusionConfig::default()
    };
    let frame = fuse(&sensors, &fusion);
    (5..FRAME_HEIGHT / 2)
        .flat_map(|row| [frame.get(row, 39), frame.get(row, 40)])
        .collect()
}

#[test]
fn a_gap_the_body_cannot_pass_looks_closed_and_one_it_can_looks_open() {
    let near = encode_depth(1.3);
    let far = encode_depth(1.6);
    // The camera alone looks through a 0.3 m gap at the wall 2.8 m off.
    assert!(middle_columns(0.3, 0.0).iter().all(|&b| b > far));
    // With the clearance view the same gap reads about as near as the pillars (1.1 m).
    assert!(middle_columns(0.3, 0.2).iter().all(|&b| b <= near));
    // A 0.8 m gap stays open.
    assert!(middle_columns(0.8, 0.2).iter().all(|&b| b > far));
}

#[test]
fn the_clearance_view_leaves_an_open_view_as_the_camera_has_it() {
    // With the pillars well apart, the middle of the view is the far wall either way; the
    // rows that look over the walls, where the camera has no reading, show that wall's
    // clearance instead of "far".
    let (seen, clear) = (middle_columns(2.0, 0.0), middle_columns(2.0, 0.2));
    let wall = *clear.last().unwrap();
    for (&camera, &view) in seen.iter().zip(&clear) {
        assert_eq!(view, if camera == u8::MAX { wall } else { camera });
    }
    assert!(seen.contains(&u8::MAX) && seen.contains(&wall), "{seen:?}");
}
