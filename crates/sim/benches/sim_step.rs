//! One simulator step (sense + fuse + drive) per shipped world, single thread, noise on.
//! `cargo bench -p mdrl-sim --bench sim_step`; figures in docs/BENCHMARKS.md.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mdrl_core::{
    ActionConfig, BaselineAgent, BaselinePolicy, Body, Frame, FusionConfig, RawSensors, fusion,
};
use mdrl_sim::{SimBody, SimConfig, shipped};

fn sim_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim_step");
    group.throughput(Throughput::Elements(1));
    for name in shipped::names() {
        let world = shipped::world(name).unwrap().unwrap();
        let mut body = SimBody::new(world, SimConfig::default(), 1).unwrap();
        // The wanderer keeps the robot moving through the world rather than pinned to a wall.
        let mut agent = BaselineAgent::new(BaselinePolicy::Wander, 1);
        let (fusion_config, actions) = (FusionConfig::default(), ActionConfig::default());
        let mut sensors = RawSensors::blank([0.0; 3]);
        let mut frame = Frame::zeros();
        let mut collided = false;
        group.bench_function(name, |b| {
            b.iter(|| {
                body.sense_into(&mut sensors);
                fusion::fuse_into(&sensors, &fusion_config, &mut frame);
                let action = agent.act(&sensors, body.pose(), collided);
                collided = body.drive(action.to_twist(&actions)).unwrap().collided;
                std::hint::black_box(&frame);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, sim_step);
criterion_main!(benches);
