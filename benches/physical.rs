//! The closed loop in the physics world: the first 10 s of `stairs` seed 0
//! (2,400 physics steps of the rapier hexapod and its gait controller, 100
//! lidar sweeps of 28,800 rays cast from the moving body, 480 odometry
//! periods, the Navigator), nothing written. Criterion's "elements" are
//! simulated seconds, so its throughput is the real-time factor.
//!
//! - `one_core`: everything on one thread;
//! - `two_cores`: the Navigator on a thread of its own and the lidar's
//!   rays cast on two (the same run: fixed latency).
//!
//! Target: at least 5x real time on two cores.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use hexnav::core::capability::CapabilityModel;
use hexnav::nav::params::Params;
use hexnav::physics::scenes::{Family, Scene};
use hexnav::sim::physical::{describe_robot, PhysicalParams, PhysicalSim};

fn bench(c: &mut Criterion) {
    let weights =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/capability-hexapod.safetensors");
    let model = CapabilityModel::from_safetensors(&std::fs::read(weights).unwrap()).unwrap();
    let scene = Scene::generate(Family::Stairs, 0).unwrap();
    let seconds = 10.0;
    let mut group = c.benchmark_group("physical");
    group.sample_size(10);
    group.throughput(Throughput::Elements(seconds as u64));
    for (name, threaded, lidar_threads) in [("one_core", false, 1), ("two_cores", true, 2)] {
        let params = PhysicalParams {
            planning_thread: threaded,
            lidar_threads,
            ..PhysicalParams::default()
        };
        let mut nav = Params::default();
        describe_robot(&mut nav, &params);
        group.bench_function(format!("stairs_10s_{name}"), |b| {
            b.iter(|| {
                let mut sim =
                    PhysicalSim::new(scene.clone(), params.clone(), nav.clone(), model.clone(), 0)
                        .unwrap();
                while sim.time_s() < seconds && sim.outcome().is_none() {
                    std::hint::black_box(sim.step());
                }
                sim.summary()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
