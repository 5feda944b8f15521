//! The simulator's lidar: one full VLP-16 revolution (16 beams x 1800
//! azimuth steps = 28,800 rays, noise and the PointCloud2 included) on a
//! 200 x 200 cell terrain at 0.2 m (40 m square: flat ground with small
//! bumps, stairs of 0.15 m steps, 1.5-2.5 m walls and a few voids), from an
//! upright lidar 0.5 m above the ground in the middle, by each caster: the
//! DDA's spinning fast path, the DDA one ray at a time, and parry on the
//! terrain's triangle mesh. Throughput is in rays per second.
//!
//! Target (one core): the fast path well under 5 ms a scan, so that a 10 Hz
//! lidar costs a few percent of a closed-loop simulation at 10x real time.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use hexnav::core::grid::{Cell, Grid};
use hexnav::msgs::builtin_interfaces::Time;
use hexnav::nav::transforms::isometry_from_xyz_rpy;
use hexnav::sim::lidar::{LidarModel, RaycastMethod, Raycaster};
use hexnav::sim::terrain::Terrain;

const CELLS: usize = 200;
const RESOLUTION_M: f64 = 0.2;

/// Bumpy ground, four staircases, walls and voids.
fn terrain() -> Terrain {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut heights = Grid::filled(CELLS, CELLS, 0.0f32);
    for h in heights.as_mut_slice() {
        *h = rng.random_range(-0.02..0.02);
    }
    // Staircases: 10 steps of 0.15 m, 3 cells deep, in each quadrant.
    for (r0, c0) in [(20, 20), (20, 130), (130, 20), (130, 130)] {
        for step in 0..10 {
            for r in r0..r0 + 40 {
                for c in c0 + 3 * step..c0 + 3 * step + 3 {
                    heights[Cell::new(r, c)] = 0.15 * (step + 1) as f32;
                }
            }
        }
    }
    // Walls, some with gaps, and voids.
    for _ in 0..40 {
        let (r, c) = (rng.random_range(0..CELLS), rng.random_range(0..CELLS));
        let len = rng.random_range(5..30);
        let height = rng.random_range(1.5..2.5);
        let along_rows = rng.random_bool(0.5);
        for i in 0..len {
            let cell = if along_rows {
                Cell::new((r + i).min(CELLS - 1), c)
            } else {
                Cell::new(r, (c + i).min(CELLS - 1))
            };
            heights[cell] = height;
        }
    }
    for _ in 0..15 {
        let (r, c) = (
            rng.random_range(0..CELLS - 4),
            rng.random_range(0..CELLS - 4),
        );
        for cell in (r..r + 4).flat_map(|r| (c..c + 4).map(move |c| Cell::new(r, c))) {
            heights[cell] = f32::NAN;
        }
    }
    let half = CELLS as f64 * RESOLUTION_M / 2.0;
    Terrain::new(heights, RESOLUTION_M, (-half, -half))
}

fn scans(c: &mut Criterion) {
    let terrain = terrain();
    let lidar = LidarModel::default().validate().expect("the default model");
    let ground = terrain.ground_at(0.1, 0.1).map_or(0.0, f64::from);
    let world_from_lidar = isometry_from_xyz_rpy([0.1, 0.1, ground + 0.5], [0.0, 0.0, 0.3]);
    let mut group = c.benchmark_group("lidar_scan");
    group.throughput(Throughput::Elements(lidar.rays_per_scan() as u64));
    for method in RaycastMethod::ALL {
        let caster = Raycaster::new(method, &terrain).expect("ground");
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (_, stats) = lidar.scan_with(
            &caster,
            &terrain,
            &world_from_lidar,
            Time::default(),
            "lidar",
            &mut rng,
        );
        eprintln!("{method}: {stats:?}");
        group.bench_function(method.name(), |b| {
            b.iter(|| {
                lidar.scan_with(
                    &caster,
                    &terrain,
                    black_box(&world_from_lidar),
                    Time::default(),
                    "lidar",
                    &mut rng,
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, scans);
criterion_main!(benches);
