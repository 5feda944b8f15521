//! The closed loop on `stairs`: 10 s of simulated time (100 lidar scans of
//! 28,800 rays, 500 odometry periods, the Navigator replanning at its
//! default 1 s period, the hexapod walking), nothing written. Target: at
//! least 10x real time, at most 1 s an iteration (criterion's "elements"
//! are simulated seconds).

use hexnav::sim::closed_loop::block_robot_params;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use hexnav::core::capability::CapabilityModel;
use hexnav::sim::closed_loop::{Sim, SimParams};
use hexnav::sim::world::World;

fn bench(c: &mut Criterion) {
    let weights =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/capability-hexapod.safetensors");
    let model = CapabilityModel::from_safetensors(&std::fs::read(weights).unwrap()).unwrap();
    let seconds = 10.0;
    let mut group = c.benchmark_group("sim");
    group.sample_size(10);
    group.throughput(Throughput::Elements(seconds as u64));
    group.bench_function("stairs_10s", |b| {
        b.iter(|| {
            let mut sim = Sim::new(
                World::stairs(),
                SimParams::default(),
                block_robot_params(),
                model.clone(),
                0,
            )
            .unwrap();
            while sim.time_s() < seconds && sim.outcome().is_none() {
                std::hint::black_box(sim.step());
            }
            sim.summary()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
