//! The lidar's tests: the DDA against parry on random block terrains, the
//! spinning fast path against casting each ray, analytic floor and wall
//! ranges, the cloud layout through the crate's decoder, noise, and inputs
//! that must not panic.

use crate::SimError;
use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use hexnav_core::grid::{Cell, Grid};
use hexnav_msgs::pointcloud::CloudLayout;
use hexnav_nav::transforms::isometry_from_xyz_rpy;

/// A random block terrain: stairs of 0.1-0.3 m steps, tall thin walls,
/// voids and small bumps painted as rectangles over a flat floor.
fn random_terrain(seed: u64, rows: usize, cols: usize, resolution_m: f64) -> Terrain {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut heights = Grid::filled(rows, cols, rng.random_range(-0.5f32..0.5));
    for _ in 0..(rows * cols / 12) {
        let (r0, c0) = (rng.random_range(0..rows), rng.random_range(0..cols));
        let kind = rng.random_range(0..10);
        let (dr, dc) = match kind {
            // Walls: one or two cells thick, long.
            6 | 7 if rng.random_bool(0.5) => (rng.random_range(1..3), rng.random_range(3..12)),
            6 | 7 => (rng.random_range(3..12), rng.random_range(1..3)),
            _ => (rng.random_range(1..6), rng.random_range(1..6)),
        };
        let step = rng.random_range(0.1f32..0.3);
        let wall = rng.random_range(1.5f32..3.0);
        for r in r0..(r0 + dr).min(rows) {
            for c in c0..(c0 + dc).min(cols) {
                let h = &mut heights[Cell::new(r, c)];
                *h = match kind {
                    0..=5 if h.is_finite() => *h + step,
                    0..=5 => step,
                    6 | 7 => wall,
                    8 => f32::NAN,
                    _ => rng.random_range(-0.05f32..0.05),
                };
            }
        }
    }
    Terrain::new(heights, resolution_m, (-1.3, 2.1))
}

/// A random ray origin over `terrain`: mostly above the ground of a cell
/// inside the world, sometimes over a void, sometimes outside the world.
fn random_origin(rng: &mut impl Rng, terrain: &Terrain) -> Point3<f64> {
    let (x0, y0, x1, y1) = terrain.bounds();
    let (lo, hi) = (
        f64::from(terrain.min_height()),
        f64::from(terrain.max_height()),
    );
    if rng.random_bool(0.1) {
        // Outside the world, within 3 m of it.
        let x = rng.random_range(x0 - 3.0..x1 + 3.0);
        let y = if (x0..x1).contains(&x) {
            if rng.random_bool(0.5) {
                rng.random_range(y0 - 3.0..y0)
            } else {
                rng.random_range(y1..y1 + 3.0)
            }
        } else {
            rng.random_range(y0 - 3.0..y1 + 3.0)
        };
        return Point3::new(x, y, rng.random_range(lo..hi + 1.0));
    }
    let (x, y) = (rng.random_range(x0..x1), rng.random_range(y0..y1));
    let z = match terrain.ground_at(x, y) {
        Some(h) => f64::from(h) + rng.random_range(0.05..2.5),
        None => rng.random_range(lo..hi + 1.0),
    };
    Point3::new(x, y, z)
}

/// A random unit direction: uniform on the sphere, downward, with an
/// exactly axis-aligned horizontal part, or (nearly) vertical.
fn random_direction(rng: &mut impl Rng) -> Vector3<f64> {
    let azimuth = rng.random_range(0.0..2.0 * PI);
    let elevation = match rng.random_range(0..10) {
        0..=3 => (rng.random_range(-1.0f64..1.0)).asin(),
        4..=7 => rng.random_range(-40f64..-1.0).to_radians(),
        8 => {
            let (e, c) = (
                rng.random_range(-30f64..10.0).to_radians(),
                rng.random_range(0..4),
            );
            let (h, v) = (e.cos(), e.sin());
            return [
                Vector3::new(h, 0.0, v),
                Vector3::new(-h, 0.0, v),
                Vector3::new(0.0, h, v),
                Vector3::new(0.0, -h, v),
            ][c];
        }
        _ => {
            let sideways = [0.0, 1e-15, 1e-9, 1e-6, 1e-3][rng.random_range(0..5)];
            let down = if rng.random_bool(0.8) { -1.0 } else { 1.0 };
            return Vector3::new(sideways * azimuth.cos(), sideways * azimuth.sin(), down)
                .normalize();
        }
    };
    Vector3::new(
        elevation.cos() * azimuth.cos(),
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
    )
}

/// The ray as parry sees it: origin and direction rounded to `f32`, so
/// that both casters cast the same ray.
fn as_f32(origin: Point3<f64>, dir: Vector3<f64>) -> (Point3<f64>, Vector3<f64>) {
    let round = |v: f64| f64::from(v as f32);
    (origin.map(round), dir.map(round))
}

/// Cosine of the angle between a ray and the surface it hit.
fn cos_incidence(dir: &Vector3<f64>, hit: &RayHit) -> f64 {
    dir.normalize().dot(&hit.normal).abs()
}

#[test]
fn dda_hits_where_parry_hits_on_random_terrains() {
    let terrains = [
        random_terrain(1, 30, 25, 0.2),
        random_terrain(2, 40, 40, 0.25),
        random_terrain(3, 12, 50, 0.1),
        random_terrain(4, 60, 20, 0.2),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let (mut rays, mut hits, mut faces, mut tops, mut max_error_m) = (0, 0, 0, 0, 0.0f64);
    for terrain in &terrains {
        let voids = terrain
            .heights()
            .as_slice()
            .iter()
            .filter(|h| h.is_nan())
            .count();
        assert!(voids > 0, "the terrain has voids");
        assert!(terrain.max_height() > 1.4, "the terrain has walls");
        let mesh = TerrainMesh::new(terrain).expect("ground");
        for _ in 0..4000 {
            let (origin, dir) =
                as_f32(random_origin(&mut rng, terrain), random_direction(&mut rng));
            let dda = cast_ray(terrain, &origin, &dir, 30.0);
            let parry = mesh.cast_ray(&origin, &dir, 30.0);
            rays += 1;
            match (dda, parry) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    hits += 1;
                    if a.normal.z == 1.0 {
                        tops += 1;
                    } else {
                        faces += 1;
                    }
                    // parry is f32: a grazing ray (small cosine of incidence)
                    // turns its rounding into distance.
                    let error_m = (a.distance_m - b.distance_m).abs();
                    let allowed_m = 1e-4f64.max(2e-6 / cos_incidence(&dir, &a));
                    assert!(
                        error_m <= allowed_m,
                        "{origin} {dir}: dda {a:?} parry {b:?}"
                    );
                    if cos_incidence(&dir, &a) > 0.02 {
                        max_error_m = max_error_m.max(error_m);
                    }
                    assert!(
                        (a.normal - b.normal).norm() < 1e-3,
                        "{origin} {dir}: dda {a:?} parry {b:?}"
                    );
                }
                (a, b) => panic!("{origin} {dir}: dda {a:?} parry {b:?}"),
            }
        }
    }
    assert!(max_error_m <= 1e-4, "{max_error_m}");
    // Not vacuous: many hits, both kinds of surface, many misses.
    assert!(hits > rays / 3 && hits < rays * 9 / 10, "{hits} of {rays}");
    assert!(
        faces > rays / 5 && tops > rays / 10,
        "{faces} faces, {tops} tops"
    );
}

/// Asserts that two casts of a scan give the same hits.
fn assert_same_hits(a: &[Option<RayHit>], b: &[Option<RayHit>], tolerance_m: f64, what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        match (x, y) {
            (None, None) => {}
            (Some(x), Some(y)) => {
                assert!(
                    (x.distance_m - y.distance_m).abs() <= tolerance_m
                        && (x.normal - y.normal).norm() < 1e-3,
                    "{what}: ray {i}: {x:?} vs {y:?}"
                );
            }
            _ => panic!("{what}: ray {i}: {x:?} vs {y:?}"),
        }
    }
}

#[test]
fn spinning_fast_path_equals_per_ray_casting_for_whole_scans() {
    let lidar = LidarModel::default().validate().expect("valid");
    // A fan with vertical beams at both ends, cast outside the march.
    let dome = LidarModel {
        beams: 7,
        min_elevation_deg: -90.0,
        max_elevation_deg: 90.0,
        azimuth_step_deg: 1.0,
        ..LidarModel::default()
    }
    .validate()
    .expect("valid");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut checked = 0;
    for seed in [11, 12, 13] {
        let terrain = random_terrain(seed, 120, 100, 0.2);
        let (x0, y0, x1, y1) = terrain.bounds();
        for _ in 0..3 {
            let (x, y) = (rng.random_range(x0..x1), rng.random_range(y0..y1));
            let ground = terrain.ground_at(x, y).map_or(0.0, f64::from);
            let yaw = rng.random_range(-PI..PI);
            let pose =
                isometry_from_xyz_rpy([x, y, ground + rng.random_range(0.2..1.0)], [0.0, 0.0, yaw]);
            for lidar in [&lidar, &dome] {
                let fast = lidar.cast_scan(&Raycaster::Dda, &terrain, &pose, 30.0);
                let per_ray = lidar.cast_scan(&Raycaster::DdaPerRay, &terrain, &pose, 30.0);
                let hits = fast.iter().flatten().count();
                assert!(hits > fast.len() / 8, "{hits} of {}", fast.len());
                assert_same_hits(&fast, &per_ray, 1e-9, "fast vs per ray");
                checked += fast.len();
            }
        }
    }
    assert_eq!(checked, 9 * (28_800 + 7 * 360));
    // The scan itself reports the path it took, and the clouds agree.
    let terrain = random_terrain(11, 120, 100, 0.2);
    let ground = terrain.ground_at(5.0, 9.0).map_or(0.0, f64::from);
    let pose = isometry_from_xyz_rpy([5.0, 9.0, ground + 0.6], [0.0, 0.0, 0.3]);
    let (fast, fast_stats) = lidar.scan_with(
        &Raycaster::Dda,
        &terrain,
        &pose,
        Time::new(3, 0),
        "lidar",
        &mut ChaCha8Rng::seed_from_u64(1),
    );
    let (per_ray, per_ray_stats) = lidar.scan_with(
        &Raycaster::DdaPerRay,
        &terrain,
        &pose,
        Time::new(3, 0),
        "lidar",
        &mut ChaCha8Rng::seed_from_u64(1),
    );
    assert!(fast_stats.spinning_fast_path && !per_ray_stats.spinning_fast_path);
    assert_eq!(fast_stats.rays, 28_800);
    assert_eq!(
        (fast_stats.hits, fast_stats.returns),
        (per_ray_stats.hits, per_ray_stats.returns)
    );
    assert!(fast_stats.returns > 5000, "{fast_stats:?}");
    assert_eq!(fast.data.len(), per_ray.data.len());
}

/// A flat floor at height 0, `cells` square, centred on the origin.
fn flat_floor(cells: usize, resolution_m: f64) -> Terrain {
    let half = cells as f64 * resolution_m / 2.0;
    Terrain::new(
        Grid::filled(cells, cells, 0.0),
        resolution_m,
        (-half, -half),
    )
}

/// The points of a cloud: x, y, z, intensity, ring, time.
fn points(cloud: &PointCloud2) -> Vec<([f32; 4], u16, f32)> {
    let f32_at = |p: &[u8], o: usize| f32::from_le_bytes([p[o], p[o + 1], p[o + 2], p[o + 3]]);
    cloud
        .data
        .chunks_exact(POINT_STEP as usize)
        .map(|p| {
            (
                [f32_at(p, 0), f32_at(p, 4), f32_at(p, 8), f32_at(p, 12)],
                u16::from_le_bytes([p[16], p[17]]),
                f32_at(p, 18),
            )
        })
        .collect()
}

fn noiseless() -> LidarModel {
    LidarModel {
        range_noise_m: 0.0,
        ..LidarModel::default()
    }
}

#[test]
fn flat_floor_gives_analytic_ranges_and_no_upward_returns() {
    let model = noiseless();
    let lidar = model.validate().expect("valid");
    // 80 m square: the world reaches past the range everywhere.
    let terrain = flat_floor(400, 0.2);
    let height_m = 0.6;
    let pose = isometry_from_xyz_rpy([0.05, -0.13, height_m], [0.0, 0.0, 1.0]);
    let cloud = lidar.scan(
        &terrain,
        &pose,
        Time::new(1, 0),
        "lidar",
        &mut ChaCha8Rng::seed_from_u64(0),
    );
    let mut per_ring = [0usize; 16];
    for ([x, y, z, intensity], ring, _) in points(&cloud) {
        let elevation = model.elevation_deg(usize::from(ring)).to_radians();
        assert!(elevation < 0.0, "ring {ring} looks up and returned");
        let range = f64::from(x).hypot(f64::from(y)).hypot(f64::from(z));
        let want = height_m / (-elevation).sin();
        assert!(
            (range - want).abs() < 1e-5,
            "ring {ring}: {range} vs {want}"
        );
        assert!((f64::from(z) + height_m).abs() < 1e-5, "z {z}");
        let want_intensity = 100.0 * (-elevation).sin() / (1.0 + 0.02 * want);
        assert!(
            (f64::from(intensity) - want_intensity).abs() < 1e-3,
            "{intensity} vs {want_intensity}"
        );
        per_ring[usize::from(ring)] += 1;
    }
    // Rings -15..-3 deg reach the floor within 30 m (0.6 / sin 1 deg = 34 m
    // does not); every azimuth step returns for each of them.
    let want: Vec<usize> = (0..16)
        .map(|ring| {
            let e = model.elevation_deg(ring).to_radians();
            if e < 0.0 && height_m / (-e).sin() <= 30.0 {
                1800
            } else {
                0
            }
        })
        .collect();
    assert_eq!(per_ring.to_vec(), want);
    assert_eq!(want.iter().sum::<usize>(), 7 * 1800);
}

#[test]
fn wall_in_front_gives_its_distance() {
    let lidar = noiseless().validate().expect("valid");
    let mut heights = Grid::filled(100, 100, 0.0f32);
    // A 2 m wall filling column 65: its face at x = 3.0 m.
    for r in 0..100 {
        heights[Cell::new(r, 65)] = 2.0;
    }
    let terrain = Terrain::new(heights, 0.2, (-10.0, -10.0));
    let pose = isometry_from_xyz_rpy([0.0, 0.3, 0.5], [0.0, 0.0, 0.0]);
    let hits = lidar.cast_scan(&Raycaster::Dda, &terrain, &pose, 30.0);
    // Azimuth step 0 looks along +x: the rings that are still above the
    // floor 3 m out meet the wall (all but the three lowest), the others the
    // floor at 0.5 / tan(-elevation).
    let mut on_wall = 0;
    for (ring, hit) in hits[..16].iter().enumerate() {
        let elevation = noiseless().elevation_deg(ring).to_radians();
        let hit = hit.expect("the wall or the floor");
        let z_at_wall_m = 0.5 + 3.0 * elevation.tan();
        assert!(z_at_wall_m < 2.0, "ring {ring} passes below the wall's top");
        if z_at_wall_m >= 0.0 {
            let want = 3.0 / elevation.cos();
            assert!(
                (hit.distance_m - want).abs() < 1e-12,
                "{ring}: {hit:?} vs {want}"
            );
            assert_eq!(hit.normal, -Vector3::x());
            on_wall += 1;
        } else {
            let want = 0.5 / (-elevation).sin();
            assert!(
                (hit.distance_m - want).abs() < 1e-12,
                "{ring}: {hit:?} vs {want}"
            );
            assert_eq!(hit.normal, Vector3::z());
        }
    }
    assert_eq!(on_wall, 13);
    // Looking 45 deg to the left (step 225), the face is sqrt(2) times as far.
    let hit = hits[225 * 16 + 8].expect("the wall");
    let want = 3.0 * 2f64.sqrt() / 1f64.to_radians().cos();
    assert!(
        (hit.distance_m - want).abs() < 1e-9,
        "{} vs {want}",
        hit.distance_m
    );
    // Backwards (step 900) the world is open: the upper rings see nothing.
    assert!(hits[900 * 16 + 8..900 * 16 + 16]
        .iter()
        .all(Option::is_none));
}

#[test]
fn tilted_lidar_falls_back_and_still_matches_parry() {
    let lidar = noiseless().validate().expect("valid");
    let terrain = random_terrain(21, 150, 150, 0.2);
    let caster = Raycaster::new(RaycastMethod::Parry, &terrain).expect("ground");
    // Off the cell centres and edges (see the corner test for those).
    let (x, y) = (14.037, 17.0191);
    let ground = terrain.ground_at(x, y).map_or(0.0, f64::from);
    let mut fast = 0;
    for rpy in [
        [0.0, 0.2, 0.7],
        [0.1, -0.15, -2.0],
        [1e-6, 0.0, 0.0],
        [PI, 0.0, 0.0],
    ] {
        // An origin exact in f32, so that parry casts from the same point.
        let z = f64::from(ground as f32 + 0.75);
        let pose = isometry_from_xyz_rpy([x, y, z], rpy);
        let (_, stats) = lidar.scan_with(
            &Raycaster::Dda,
            &terrain,
            &pose,
            Time::default(),
            "lidar",
            &mut ChaCha8Rng::seed_from_u64(0),
        );
        assert!(!stats.spinning_fast_path, "{rpy:?} is tilted");
        let dda = lidar.cast_scan(&Raycaster::Dda, &terrain, &pose, 30.0);
        let parry = lidar.cast_scan(&caster, &terrain, &pose, 30.0);
        let hits = dda.iter().flatten().count();
        assert!(hits > 5000, "{rpy:?}: {hits}");
        // parry rounds the directions to f32 (~2e-6 m sideways at 30 m):
        // distances agree within that error over the incidence.
        let mut disagree = Vec::new();
        for (i, (a, b)) in dda.iter().zip(&parry).enumerate() {
            match (a, b) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    let dir =
                        rotation_matrix(&pose) * lidar.direction(i / 16, i % 16).expect("ray");
                    let allowed_m = 1e-4f64.max(2e-6 / cos_incidence(&dir, a));
                    if (a.distance_m - b.distance_m).abs() > allowed_m
                        || (a.normal - b.normal).norm() > 1e-3
                    {
                        disagree.push((i, Some(*a), Some(*b)));
                    }
                }
                _ => disagree.push((i, *a, *b)),
            }
        }
        // A ray within the rounding of a cell's edge may see either side.
        assert!(disagree.len() <= 2, "{rpy:?}: {disagree:?}");
        if stats.spinning_fast_path {
            fast += 1;
        }
    }
    assert_eq!(fast, 0);
}

#[test]
fn the_crates_decoder_reads_the_cloud_back() {
    let model = noiseless();
    let lidar = model.validate().expect("valid");
    let terrain = random_terrain(31, 100, 100, 0.2);
    let pose = isometry_from_xyz_rpy([8.0, 10.0, 2.5], [0.0, 0.0, -0.4]);
    let cloud = lidar.scan(
        &terrain,
        &pose,
        Time::new(42, 500),
        "velodyne",
        &mut ChaCha8Rng::seed_from_u64(3),
    );
    assert_eq!(cloud.header.stamp, Time::new(42, 500));
    assert_eq!(cloud.header.frame_id, "velodyne");
    assert_eq!(
        (
            cloud.height,
            cloud.point_step,
            cloud.is_bigendian,
            cloud.is_dense
        ),
        (1, 22, false, true)
    );
    assert_eq!(cloud.row_step, cloud.width * 22);
    assert_eq!(cloud.data.len(), cloud.row_step as usize);
    let names: Vec<(&str, u32, u8)> = cloud
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.offset, f.datatype))
        .collect();
    assert_eq!(
        names,
        [
            ("x", 0, PointField::FLOAT32),
            ("y", 4, PointField::FLOAT32),
            ("z", 8, PointField::FLOAT32),
            ("intensity", 12, PointField::FLOAT32),
            ("ring", 16, PointField::UINT16),
            ("time", 18, PointField::FLOAT32),
        ]
    );
    let decoder = CloudLayout::of(&cloud)
        .decoder()
        .expect("a readable layout");
    assert_eq!(decoder.len(), cloud.width as usize);
    assert!(decoder.has_intensity());
    let mut decoded = Vec::new();
    let stats = decoder
        .for_each_point_with_intensity(|xyz, i| decoded.push((xyz, i)))
        .expect("intensity");
    assert_eq!(stats.non_finite, 0);
    let raw = points(&cloud);
    assert!(raw.len() > 5000);
    assert_eq!(decoded.len(), raw.len());
    // The points are the noiseless hits, in the lidar frame, in scan order.
    let hits = lidar.cast_scan(&Raycaster::Dda, &terrain, &pose, 30.0);
    let mut kept = hits.iter().enumerate().filter_map(|(i, h)| {
        h.filter(|h| (0.3..=30.0).contains(&h.distance_m))
            .map(|h| (i, h))
    });
    let mut last_time = 0.0f32;
    for ((xyz, intensity), (raw_xyzi, ring, time)) in decoded.iter().zip(&raw) {
        let (i, hit) = kept.next().expect("as many hits as points");
        let (step, beam) = (i / 16, i % 16);
        assert_eq!(usize::from(*ring), beam);
        assert_eq!(*time, (step as f64 / 1800.0 / 10.0) as f32);
        assert!(*time >= last_time && *time < 0.1);
        last_time = *time;
        let want = lidar.direction(step, beam).expect("ray") * hit.distance_m;
        for axis in 0..3 {
            assert_eq!(xyz[axis], raw_xyzi[axis]);
            assert!((f64::from(xyz[axis]) - want[axis]).abs() < 1e-5);
        }
        assert_eq!(*intensity, raw_xyzi[3]);
        assert!((0.0..=100.0).contains(intensity));
    }
    assert!(kept.next().is_none(), "as many points as hits in range");
}

#[test]
fn range_noise_is_gaussian_seeded_and_kept_within_limits() {
    let model = LidarModel {
        range_noise_m: 0.02,
        ..LidarModel::default()
    };
    let lidar = model.validate().expect("valid");
    let terrain = flat_floor(400, 0.2);
    let pose = isometry_from_xyz_rpy([0.0, 0.0, 0.6], [0.0, 0.0, 0.0]);
    let scan = |seed| {
        lidar.scan(
            &terrain,
            &pose,
            Time::default(),
            "lidar",
            &mut ChaCha8Rng::seed_from_u64(seed),
        )
    };
    let cloud = scan(8);
    assert_eq!(cloud, scan(8), "the same seed gives the same cloud");
    assert_ne!(cloud.data, scan(9).data, "another seed, other noise");
    let errors: Vec<f64> = points(&cloud)
        .iter()
        .map(|([x, y, z, _], ring, _)| {
            let e = model.elevation_deg(usize::from(*ring)).to_radians();
            let range = f64::from(*x).hypot(f64::from(*y)).hypot(f64::from(*z));
            range - 0.6 / (-e).sin()
        })
        .collect();
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(n > 12_000.0, "{n}");
    // 12,600 samples: the mean within 4 standard errors, the deviation 3%.
    assert!(mean.abs() < 4.0 * 0.02 / n.sqrt(), "mean {mean}");
    assert!((sd - 0.02).abs() < 0.0006, "sd {sd}");
    let beyond = errors.iter().filter(|e| e.abs() > 3.0 * 0.02).count() as f64 / n;
    assert!(beyond < 0.006, "{beyond} beyond 3 sigma");
    // Returns are cut at the limits after the noise.
    let ranges = points(&cloud)
        .iter()
        .map(|([x, y, z, _], _, _)| f64::from(*x).hypot(f64::from(*y)).hypot(f64::from(*z)))
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
            (lo.min(r), hi.max(r))
        });
    assert!(
        ranges.0 >= 0.3 - 1e-6 && ranges.1 <= 30.0 + 1e-5,
        "{ranges:?}"
    );
}

#[test]
fn vertical_and_near_vertical_rays() {
    let mut heights = Grid::filled(10, 10, 0.3f32);
    heights[Cell::new(5, 6)] = f32::NAN;
    let terrain = Terrain::new(heights, 0.2, (0.0, 0.0));
    let origin = Point3::new(1.01, 0.5, 1.0);
    for sideways in [0.0, 1e-15, 1e-12, 1e-9, 1e-6] {
        let dir = Vector3::new(sideways, -sideways, -1.0);
        let hit = cast_ray(&terrain, &origin, &dir, 30.0).expect("the floor");
        // 0.3 as f32 is 0.30000001.
        assert!((hit.distance_m - 0.7).abs() < 1e-7, "{sideways}: {hit:?}");
        assert_eq!(hit.normal, Vector3::z());
        // Upward: nothing.
        assert_eq!(cast_ray(&terrain, &origin, &-dir, 30.0), None);
        // Out of range.
        assert_eq!(cast_ray(&terrain, &origin, &dir, 0.69), None);
    }
    // Straight down through a void: nothing (cell (5, 6) spans x 1.2-1.4, y 1.0-1.2).
    assert_eq!(
        cast_ray(&terrain, &Point3::new(1.3, 1.1, 1.0), &-Vector3::z(), 30.0),
        None
    );
    // Straight down outside the world: nothing.
    assert_eq!(
        cast_ray(&terrain, &Point3::new(-0.1, 1.1, 1.0), &-Vector3::z(), 30.0),
        None
    );
    // A not-unit direction gives distances along the unit one.
    let hit = cast_ray(&terrain, &origin, &Vector3::new(0.0, 0.0, -5.0), 30.0).expect("floor");
    assert!((hit.distance_m - 0.7).abs() < 1e-7);
}

#[test]
fn rays_from_under_the_ground_or_outside_the_world() {
    let mut heights = Grid::filled(10, 10, 0.0f32);
    heights[Cell::new(4, 0)] = 1.0;
    let terrain = Terrain::new(heights, 0.5, (0.0, 0.0));
    // Under the ground: a hit at distance 0 with a zero normal.
    for dir in [Vector3::x(), Vector3::z(), Vector3::new(1.0, 1.0, 0.2)] {
        let hit = cast_ray(&terrain, &Point3::new(0.2, 2.2, 0.5), &dir, 30.0).expect("inside");
        assert_eq!((hit.distance_m, hit.normal), (0.0, Vector3::zeros()));
    }
    // From outside the world, below the top of the edge cell (row 4,
    // column 0: y 2.0-2.5): its outer face at x = 0.
    let origin = Point3::new(-2.0, 2.2, 0.5);
    let hit = cast_ray(&terrain, &origin, &Vector3::x(), 30.0).expect("the edge face");
    assert!((hit.distance_m - 2.0).abs() < 1e-12);
    assert_eq!(hit.normal, -Vector3::x());
    let mesh = TerrainMesh::new(&terrain).expect("ground");
    let reference = mesh
        .cast_ray(&origin, &Vector3::x(), 30.0)
        .expect("the edge face");
    assert!((reference.distance_m - 2.0).abs() < 1e-5 && reference.normal == hit.normal);
    // Beside it (row 3, height 0) the ray runs above the floor and leaves.
    assert_eq!(
        cast_ray(&terrain, &Point3::new(-2.0, 1.7, 0.5), &Vector3::x(), 30.0),
        None
    );
    // Descending from outside: the floor, past the edge.
    let dir = Vector3::new(1.0, 0.0, -0.25);
    let hit = cast_ray(&terrain, &Point3::new(-1.0, 1.7, 0.5), &dir, 30.0).expect("floor");
    assert!((hit.distance_m - 2.0 * dir.norm()).abs() < 1e-12, "{hit:?}");
    // Along a wall's length in the world's edge row (exactly horizontal).
    assert_eq!(
        cast_ray(&terrain, &Point3::new(2.0, -1.0, 0.5), &Vector3::x(), 30.0),
        None
    );
}

#[test]
fn models_validate_or_say_what_is_wrong() {
    let lidar = LidarModel::default()
        .validate()
        .expect("the default is valid");
    assert_eq!(
        (lidar.steps_per_revolution(), lidar.rays_per_scan()),
        (1800, 28_800)
    );
    let model = lidar.model();
    assert_eq!(model.elevation_deg(0), -15.0);
    assert_eq!(model.elevation_deg(15), 15.0);
    assert!((model.elevation_deg(8) - 1.0).abs() < 1e-12);
    let d = lidar.direction(450, 15).expect("ray");
    let want = Vector3::new(0.0, 15f64.to_radians().cos(), 15f64.to_radians().sin());
    assert!((d - want).norm() < 1e-12, "step 450 is 90 deg: {d}");
    assert_eq!(lidar.direction(1800, 0), None);
    assert_eq!(lidar.direction(0, 16), None);
    let invalid = |edit: fn(&mut LidarModel)| {
        let mut m = LidarModel::default();
        edit(&mut m);
        m.validate().map(|_| ()).expect_err("invalid")
    };
    let field = |e: SimError| match e {
        SimError::InvalidLidarModel { field, .. } => field,
        other => panic!("{other}"),
    };
    assert_eq!(field(invalid(|m| m.beams = 0)), "beams");
    assert_eq!(field(invalid(|m| m.beams = 5000)), "beams");
    assert_eq!(
        field(invalid(|m| m.min_elevation_deg = f64::NAN)),
        "min_elevation_deg"
    );
    assert_eq!(
        field(invalid(|m| m.max_elevation_deg = 91.0)),
        "max_elevation_deg"
    );
    assert_eq!(
        field(invalid(|m| m.max_elevation_deg = -20.0)),
        "max_elevation_deg"
    );
    assert_eq!(
        field(invalid(|m| m.azimuth_step_deg = 0.0)),
        "azimuth_step_deg"
    );
    assert_eq!(
        field(invalid(|m| m.azimuth_step_deg = -0.2)),
        "azimuth_step_deg"
    );
    assert_eq!(
        field(invalid(|m| m.azimuth_step_deg = f64::NAN)),
        "azimuth_step_deg"
    );
    assert_eq!(field(invalid(|m| m.rate_hz = 0.0)), "rate_hz");
    assert_eq!(field(invalid(|m| m.rate_hz = f64::INFINITY)), "rate_hz");
    assert_eq!(field(invalid(|m| m.min_range_m = -1.0)), "min_range_m");
    assert_eq!(field(invalid(|m| m.max_range_m = 0.3)), "max_range_m");
    assert_eq!(field(invalid(|m| m.max_range_m = f64::NAN)), "max_range_m");
    assert_eq!(field(invalid(|m| m.range_noise_m = -0.01)), "range_noise_m");
    let too_many = invalid(|m| m.azimuth_step_deg = 1e-9);
    assert!(
        matches!(too_many, SimError::TooManyRays { .. }),
        "{too_many}"
    );
    assert_eq!(
        invalid(|m| m.beams = 0).to_string(),
        "lidar model: beams = 0, expected 1 ..= 1024"
    );
    // A step that does not divide the turn: rounded up.
    let odd = LidarModel {
        azimuth_step_deg: 0.7,
        ..LidarModel::default()
    }
    .validate()
    .expect("valid");
    assert_eq!(odd.steps_per_revolution(), 515);
    // One beam at the lowest elevation.
    let single = LidarModel {
        beams: 1,
        ..LidarModel::default()
    };
    assert_eq!(single.elevation_deg(0), -15.0);
    assert_eq!(single.validate().expect("valid").rays_per_scan(), 1800);
}

#[test]
fn models_and_methods_read_from_text() {
    let model: LidarModel =
        serde_yaml_ng::from_str("beams: 32\nmax_range_m: 100.0\n").expect("yaml");
    assert_eq!(
        model,
        LidarModel {
            beams: 32,
            max_range_m: 100.0,
            ..LidarModel::default()
        }
    );
    assert!(
        serde_yaml_ng::from_str::<LidarModel>("beam: 32\n").is_err(),
        "unknown fields are refused"
    );
    let text = serde_yaml_ng::to_string(&LidarModel::default()).expect("yaml");
    assert_eq!(
        serde_yaml_ng::from_str::<LidarModel>(&text).expect("yaml"),
        LidarModel::default()
    );
    for method in RaycastMethod::ALL {
        assert_eq!(method.name().parse::<RaycastMethod>(), Ok(method));
        assert_eq!(method.to_string(), method.name());
    }
    assert_eq!(RaycastMethod::default(), RaycastMethod::Dda);
    assert_eq!(
        "embree".parse::<RaycastMethod>(),
        Err(SimError::UnknownRaycaster("embree".into()))
    );
    let terrain = flat_floor(10, 0.2);
    for method in RaycastMethod::ALL {
        assert_eq!(
            Raycaster::new(method, &terrain).expect("ground").method(),
            method
        );
    }
}

#[test]
fn bad_inputs_give_empty_results_not_panics() {
    let lidar = LidarModel::default().validate().expect("valid");
    let terrain = flat_floor(100, 0.2);
    let parry = Raycaster::new(RaycastMethod::Parry, &terrain).expect("ground");
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let good = isometry_from_xyz_rpy([0.0, 0.0, 0.5], [0.0, 0.0, 0.0]);
    let mut poses = vec![
        isometry_from_xyz_rpy([f64::NAN, 0.0, 0.5], [0.0, 0.0, 0.0]),
        isometry_from_xyz_rpy([0.0, f64::INFINITY, 0.5], [0.0, 0.0, 0.0]),
    ];
    let mut nan_rotation = good;
    nan_rotation.rotation =
        nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
    poses.push(nan_rotation);
    for pose in &poses {
        for caster in [&Raycaster::Dda, &Raycaster::DdaPerRay, &parry] {
            let (cloud, stats) =
                lidar.scan_with(caster, &terrain, pose, Time::default(), "lidar", &mut rng);
            assert_eq!((cloud.width, cloud.data.len(), stats.rays), (0, 0, 0));
            assert!(
                CloudLayout::of(&cloud).decoder().is_ok(),
                "an empty cloud is still readable"
            );
            let hits = lidar.cast_scan(caster, &terrain, pose, 30.0);
            assert_eq!(hits.len(), 28_800);
            assert!(hits.iter().all(Option::is_none));
        }
    }
    // Bad rays.
    let o = Point3::new(0.0, 0.0, 0.5);
    let down = -Vector3::z();
    for caster in [&Raycaster::Dda, &parry] {
        assert!(caster.cast_ray(&terrain, &o, &down, 30.0).is_some());
        assert_eq!(caster.cast_ray(&terrain, &o, &Vector3::zeros(), 30.0), None);
        assert_eq!(
            caster.cast_ray(&terrain, &o, &Vector3::new(f64::NAN, 0.0, -1.0), 30.0),
            None
        );
        assert_eq!(
            caster.cast_ray(&terrain, &Point3::new(0.0, f64::NAN, 0.5), &down, 30.0),
            None
        );
        assert_eq!(caster.cast_ray(&terrain, &o, &down, f64::NAN), None);
        assert_eq!(caster.cast_ray(&terrain, &o, &down, -1.0), None);
        assert!(caster
            .cast_ray(&terrain, &o, &Vector3::new(1.0, 0.3, -0.1), f64::INFINITY)
            .is_some());
    }
    // Malformed terrains: no cells, a zero or NaN resolution, no ground.
    let malformed = [
        Terrain::new(Grid::filled(0, 0, 0.0), 0.2, (0.0, 0.0)),
        Terrain::new(Grid::filled(10, 10, 0.0), 0.0, (0.0, 0.0)),
        Terrain::new(Grid::filled(10, 10, 0.0), f64::NAN, (0.0, 0.0)),
        Terrain::new(Grid::filled(10, 10, 0.0), -0.2, (0.0, 0.0)),
        Terrain::new(Grid::filled(10, 10, 0.0), 0.2, (f64::NAN, 0.0)),
        Terrain::new(Grid::filled(10, 10, f32::NAN), 0.2, (0.0, 0.0)),
    ];
    for terrain in &malformed {
        let (cloud, stats) = lidar.scan_with(
            &Raycaster::Dda,
            terrain,
            &good,
            Time::default(),
            "lidar",
            &mut rng,
        );
        assert_eq!((cloud.width, stats.returns), (0, 0));
        assert_eq!(
            cast_ray(terrain, &Point3::new(0.5, 0.5, 1.0), &down, 30.0),
            None
        );
    }
    assert_eq!(
        Raycaster::new(RaycastMethod::Parry, &malformed[5]).map(|_| ()),
        Err(SimError::NoGround)
    );
}

#[test]
fn a_ray_through_a_cell_corner_meets_the_taller_cell_on_either_side() {
    // The lidar at the centre of cell (row, col) (10, 10); the 45 deg rays
    // pass exactly through the corners of the diagonal cells, (2.4, 2.4)
    // between (11, 11) and (12, 12) among them. One tall cell beside that
    // corner, on one side or the other: the ray grazes its vertical edge.
    let corner_s = 0.3 * 2f64.sqrt();
    for (tall, normal) in [
        (Cell::new(11, 12), -Vector3::x()),
        (Cell::new(12, 11), -Vector3::y()),
    ] {
        let mut heights = Grid::filled(30, 30, 0.0f32);
        heights[tall] = 2.0;
        let terrain = Terrain::new(heights, 0.2, (0.0, 0.0));
        let (x, y) = terrain.cell_centre(Cell::new(10, 10));
        let origin = Point3::new(x, y, 0.5);
        for elevation_deg in [10.0f64, 1.0, -1.0] {
            let e = elevation_deg.to_radians();
            let (h, v) = (e.cos() / 2f64.sqrt(), e.sin());
            let hit = cast_ray(&terrain, &origin, &Vector3::new(h, h, v), 30.0)
                .unwrap_or_else(|| panic!("{tall}: the ray passes the edge"));
            assert!(
                (hit.distance_m - corner_s / e.cos()).abs() < 1e-12,
                "{hit:?}"
            );
            assert_eq!(hit.normal, normal, "{tall}");
        }
        // A hair to the side away from the tall cell, the ray passes.
        let away = if tall.col == 12 { 1e-6 } else { -1e-6 };
        let dir = Vector3::new(1.0 - away, 1.0 + away, 0.0);
        assert_eq!(cast_ray(&terrain, &origin, &dir, 30.0), None, "{tall}");
        // The whole scan, upright, yaw 0 and 45 deg (rays along diagonals
        // and axes through corners and edges): the fast path and per-ray
        // casting agree, and the diagonal rays above the floor hit.
        let lidar = noiseless().validate().expect("valid");
        for yaw in [0.0, PI / 4.0] {
            let pose = isometry_from_xyz_rpy([x, y, 0.5], [0.0, 0.0, yaw]);
            let fast = lidar.cast_scan(&Raycaster::Dda, &terrain, &pose, 30.0);
            let per_ray = lidar.cast_scan(&Raycaster::DdaPerRay, &terrain, &pose, 30.0);
            assert_same_hits(&fast, &per_ray, 1e-9, "corners");
            let step = if yaw == 0.0 { 225 } else { 0 };
            for ring in 8..16 {
                assert!(
                    fast[step * 16 + ring].is_some(),
                    "{tall} yaw {yaw} ring {ring}"
                );
            }
        }
    }
}

/// A generator stuck on its largest output.
struct Stuck;

impl rand::RngCore for Stuck {
    fn next_u32(&mut self) -> u32 {
        u32::MAX
    }
    fn next_u64(&mut self) -> u64 {
        u64::MAX
    }
    fn fill_bytes(&mut self, dst: &mut [u8]) {
        dst.fill(u8::MAX);
    }
}

#[test]
fn a_broken_generator_still_gives_a_finite_cloud() {
    // Its uniforms never land inside the unit disc: the polar method gives
    // up after its tries and the cloud is still made, of finite points.
    let lidar = LidarModel::default().validate().expect("valid");
    let terrain = flat_floor(200, 0.2);
    let pose = isometry_from_xyz_rpy([0.0, 0.0, 0.6], [0.0, 0.0, 0.0]);
    let (cloud, stats) = lidar.scan_with(
        &Raycaster::Dda,
        &terrain,
        &pose,
        Time::default(),
        "lidar",
        &mut Stuck,
    );
    assert_eq!(stats.hits, 7 * 1800);
    let decoded = CloudLayout::of(&cloud).decoder().expect("layout").to_vec();
    assert!(cloud.width > 1000, "{stats:?}");
    assert_eq!(decoded.points.len(), cloud.width as usize);
    assert_eq!(decoded.stats.non_finite, 0);
}
