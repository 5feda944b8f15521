//! One VLP-16-like scan (16 beams over -15..+15 degrees of elevation, 1800
//! azimuths: 28,800 rays to 30 m) from 0.5 m above a 12 m x 12 m field at
//! 0.05 m (rolling hills) with 20 yawed boxes: the ground caster one ray
//! at a time (`cast_many`) and a fan an azimuth (`cast_scan`), on one and
//! two threads, and parry's `HeightField` and `Cuboid`s, each cast.

use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use hexnav_physics::caster::{GroundCaster, ParryGround, RayHit};
use hexnav_physics::ground::{Block, Ground, HeightField};

const RANGE_M: f64 = 30.0;

/// Rolling hills over 12 m x 12 m, and 20 boxes on them.
fn ground() -> Ground {
    let hills =
        |x: f64, y: f64| 0.25 * (0.9 * x).sin() * (0.6 * y).cos() + 0.1 * (2.1 * x + 1.3 * y).sin();
    let field = HeightField::from_fn([-6.0, -6.0], [12.0, 12.0], 0.05, hills).expect("a field");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut ground = Ground::new(field);
    ground.blocks = (0..20)
        .map(|_| {
            let (x, y) = (rng.random_range(-5.5..5.5), rng.random_range(-5.5..5.5));
            let half = [
                rng.random_range(0.05..0.6),
                rng.random_range(0.05..0.6),
                rng.random_range(0.05..0.5),
            ];
            Block {
                center_m: [x, y, hills(x, y) + 0.5 * half[2]],
                half_extents_m: half,
                yaw_rad: rng.random_range(-PI..PI),
            }
        })
        .collect();
    ground
}

/// The lidar's origin, 0.5 m above the ground near the field's middle.
fn origin(ground: &Ground) -> [f64; 3] {
    let (x, y) = (0.3, -0.2);
    [x, y, ground.height_at(x, y).expect("on the field") + 0.5]
}

/// The beams' elevations [rad], lowest first.
fn elevations() -> Vec<f64> {
    (0..16)
        .map(|b| (-15.0 + 2.0 * f64::from(b)).to_radians())
        .collect()
}

/// The azimuths' horizontal headings.
fn headings() -> Vec<[f64; 2]> {
    (0..1800)
        .map(|a| f64::from(a) * 2.0 * PI / 1800.0)
        .map(|az| [az.cos(), az.sin()])
        .collect()
}

/// The scan's rays, azimuth-major.
fn scan(ground: &Ground) -> Vec<([f64; 3], [f64; 3])> {
    let o = origin(ground);
    let elevations = elevations();
    let mut rays = Vec::with_capacity(16 * 1800);
    for [hx, hy] in headings() {
        for &el in &elevations {
            rays.push((o, [el.cos() * hx, el.cos() * hy, el.sin()]));
        }
    }
    rays
}

fn bench_scan(c: &mut Criterion) {
    let ground = ground();
    let rays = scan(&ground);
    let caster = GroundCaster::new(&ground);
    let parry = ParryGround::new(&ground);
    let mut out: Vec<Option<RayHit>> = Vec::new();
    caster.cast_many(&rays, RANGE_M, 1, &mut out);
    let hits = out.iter().flatten().count();
    let reference = rays
        .iter()
        .filter(|&&(o, d)| parry.cast_ray(o, d, RANGE_M).is_some())
        .count();
    println!("{} rays: {hits} hits (parry: {reference})", rays.len());

    let (o, heads, els) = (origin(&ground), headings(), elevations());
    let mut g = c.benchmark_group("scan_28800_rays");
    g.sample_size(30).measurement_time(Duration::from_secs(6));
    for threads in [1, 2] {
        g.bench_function(format!("ground_caster_each_ray_{threads}_thread"), |b| {
            b.iter(|| {
                caster.cast_many(black_box(&rays), RANGE_M, threads, &mut out);
                black_box(out.len())
            })
        });
        g.bench_function(format!("ground_caster_fans_{threads}_thread"), |b| {
            b.iter(|| {
                caster.cast_scan(o, black_box(&heads), &els, RANGE_M, threads, &mut out);
                black_box(out.len())
            })
        });
    }
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("parry_heightfield_and_cuboids", |b| {
        b.iter(|| {
            black_box(&rays)
                .iter()
                .filter(|&&(o, d)| parry.cast_ray(o, d, RANGE_M).is_some())
                .count()
        })
    });
    g.finish();
}

criterion_group!(benches, bench_scan);
criterion_main!(benches);
