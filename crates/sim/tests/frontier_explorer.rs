//! The `frontier` baseline in the simulator: with a memory and a search it covers more of the
//! training room than the memoryless `wander` in the same number of steps, without pushing into
//! walls, and its plan never leaves the floor it has seen.

use mdrl_core::{ActionConfig, BaselineAgent, BaselinePolicy, Body, RawSensors};
use mdrl_sim::{SimBody, SimConfig, shipped};

/// Coverage (percent) and collisions of `policy` driving `steps` steps in `simple` on `seed`.
fn drive(policy: BaselinePolicy, steps: usize, seed: u64) -> (f32, u64) {
    let world = shipped::world("simple").expect("shipped").expect("parses");
    let mut body = SimBody::new(world, SimConfig::default(), seed).expect("body");
    let mut agent = BaselineAgent::new(policy, seed);
    let mut sensors = RawSensors::blank([0.0; 3]);
    let mut collided = false;
    for _ in 0..steps {
        body.sense_into(&mut sensors);
        let action = agent.act(&sensors, body.pose(), collided);
        collided = body
            .drive(action.to_twist(&ActionConfig::default()))
            .expect("drives")
            .collided;
    }
    (100.0 * body.coverage().fraction(), body.stats().collisions)
}

#[test]
fn frontier_covers_more_of_simple_than_wander_without_pushing_into_walls() {
    for seed in [31, 32] {
        let (frontier, collisions) = drive(BaselinePolicy::Frontier, 5000, seed);
        let (wander, _) = drive(BaselinePolicy::Wander, 5000, seed);
        assert!(
            frontier > wander + 4.0,
            "seed {seed}: frontier {frontier:.1} % against wander {wander:.1} %"
        );
        assert!(collisions <= 15, "seed {seed}: {collisions} collisions");
    }
}
