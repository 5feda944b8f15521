//! Full replans on 200 x 200 grids (kernels from the learned capability module
//! + value iteration + path) and Dijkstra on the same grids, in one run.
//!
//! Targets (2 cores): maze replan <= 10 ms, terrain with learned dense kernels
//! <= 50 ms, value iteration within 3x of Dijkstra.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use hexnav::core::actions::Mechanism;
use hexnav::core::capability::CapabilityModel;
use hexnav::core::dijkstra;
use hexnav::core::env::{hexapod, maze, terrain, Dynamics};
use hexnav::core::grid::{Cell, Grid, HeightMap};
use hexnav::core::kernels::{KernelOptions, Kernels, PatchCache, Symmetrise};
use hexnav::core::path::rollout;
use hexnav::core::value_iteration::{value_iteration, Schedule, ViOptions};

const M: usize = 200;

fn model(file: &str) -> CapabilityModel {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("params")
        .join(file);
    let bytes = std::fs::read(&path).expect("bundled weights (run hexnav train)");
    CapabilityModel::from_safetensors(&bytes).expect("valid weights")
}

fn farthest(map: &HeightMap, dynamics: &Dynamics, goal: Cell) -> Cell {
    let dist = dijkstra::distances(map, dynamics, goal);
    let i = (0..dist.len())
        .filter(|&i| dist.as_slice()[i].is_finite())
        .max_by(|&a, &b| dist.as_slice()[a].total_cmp(&dist.as_slice()[b]))
        .unwrap_or(0);
    dist.cell(i)
}

fn random_obstacles(m: usize, density: f64, rng: &mut ChaCha8Rng) -> (HeightMap, Cell) {
    let mut g = Grid::filled(m, m, 0.0f32);
    for v in g.as_mut_slice() {
        if rng.random_bool(density) {
            *v = f32::NAN;
        }
    }
    let goal = Cell::new(m / 2, m / 2);
    g[goal] = 0.0;
    (g, goal)
}

fn bench_case(
    c: &mut Criterion,
    name: &str,
    map: &HeightMap,
    goal: Cell,
    dynamics: &Dynamics,
    model: &CapabilityModel,
    climb: f32,
) {
    let start = farthest(map, dynamics, goal);
    let vi = ViOptions::default();
    let mut group = c.benchmark_group(name);
    group.sample_size(20);
    group.bench_function("replan_learned", |b| {
        b.iter(|| {
            let mut cache = PatchCache::new();
            let k = Kernels::from_model(map, model, climb, KernelOptions::default(), &mut cache);
            let vm = value_iteration(&k, goal, vi, None);
            rollout(&k, &vm, start, goal).ok()
        })
    });
    let mut cache = PatchCache::new();
    let k = Kernels::from_model(map, model, climb, KernelOptions::default(), &mut cache);
    group.bench_function("kernels_learned", |b| {
        b.iter(|| {
            let mut cache = PatchCache::new();
            Kernels::from_model(map, model, climb, KernelOptions::default(), &mut cache)
        })
    });
    // A rebuild whose patches are all unchanged (the live node's common case).
    group.bench_function("kernels_learned_cached", |b| {
        b.iter(|| Kernels::from_model(map, model, climb, KernelOptions::default(), &mut cache))
    });
    group.bench_function("value_iteration", |b| {
        b.iter(|| value_iteration(&k, goal, vi, None))
    });
    group.bench_function("value_iteration_jacobi", |b| {
        b.iter(|| {
            value_iteration(
                &k,
                goal,
                ViOptions {
                    schedule: Schedule::Jacobi,
                    ..vi
                },
                None,
            )
        })
    });
    group.bench_function("dijkstra", |b| {
        b.iter(|| dijkstra::distances(map, dynamics, goal))
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mz = maze::generate(M, &mut rng);
    let news = model("capability-maze-news.safetensors");
    bench_case(
        c,
        "maze200_news",
        &mz.heights(),
        mz.goal,
        &Dynamics::maze(Mechanism::News),
        &news,
        f32::INFINITY,
    );

    let moore = model("capability-maze-moore.safetensors");
    let (obst, goal) = random_obstacles(M, 0.3, &mut rng);
    bench_case(
        c,
        "obstacles200_moore",
        &obst,
        goal,
        &Dynamics::maze(Mechanism::Moore),
        &moore,
        f32::INFINITY,
    );

    let t = terrain::generate(M, terrain::TerrainOptions::default(), &mut rng);
    let tm = model("capability-terrain.safetensors");
    {
        let enc = tm.encoding(0.25);
        let mut input = vec![0.0f32; enc.input_len() * M * M];
        for i in 0..M * M {
            let cell = t.heights.cell(i);
            if t.heights[cell].is_finite() {
                enc.encode(
                    &t.heights,
                    cell,
                    &mut input[i * enc.input_len()..(i + 1) * enc.input_len()],
                );
            }
        }
        c.bench_function("terrain200/mlp_probabilities_40k_one_thread", |b| {
            b.iter(|| tm.probabilities(&input, M * M))
        });
    }
    bench_case(
        c,
        "terrain200",
        &t.heights,
        t.goal,
        &Dynamics::terrain(0.25),
        &tm,
        0.25,
    );
    // The accuracy configurations: the network averaged over the 8
    // symmetries of the square (for every patch, or for patches with an
    // uncertain outcome), argmax kernels (prune 0.5).
    let start = farthest(&t.heights, &Dynamics::terrain(0.25), t.goal);
    for (name, symmetrise) in [
        ("terrain200/replan_learned_symmetrised_all", Symmetrise::All),
        (
            "terrain200/replan_learned_symmetrised_uncertain",
            Symmetrise::Uncertain,
        ),
    ] {
        let options = KernelOptions {
            symmetrise,
            prune_below: 0.5,
        };
        c.bench_function(name, |b| {
            b.iter(|| {
                let mut cache = PatchCache::new();
                let k = Kernels::from_model(&t.heights, &tm, 0.25, options, &mut cache);
                let vm = value_iteration(&k, t.goal, ViOptions::default(), None);
                rollout(&k, &vm, start, t.goal).ok()
            })
        });
    }

    let h = hexapod::generate(M, &mut rng);
    let hm = model("capability-hexapod.safetensors");
    bench_case(
        c,
        "hexapod200",
        &h.heights,
        h.goal,
        &Dynamics::hexapod(0.2, 0.0),
        &hm,
        f32::INFINITY,
    );
}

criterion_group!(replan, benches);
criterion_main!(replan);
