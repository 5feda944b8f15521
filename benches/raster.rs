//! The lidar front end: PointCloud2 decoding now, the height-grid rasteriser
//! next (add its group to `criterion_group!` below, over the same clouds).
//!
//! Clouds are VLP-16-like: 32-byte points (x, y, z f32, intensity u8,
//! return_type u8, channel u16, azimuth, elevation, distance f32, time_stamp
//! u32, the layout of the shared VLP-16 frame), little-endian, 16 rings of
//! a 20 m scan with a few NaN returns. Throughput is in points per second.
//!
//! Targets (one core): the rasteriser >= 30 M points/s, so decoding must be
//! far faster (a hand-written offset decoder measured 500-580 M points/s).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use hexnav::msgs::pointcloud::{datatype, CloudLayout, FieldDesc};

/// An owned PointCloud2-like cloud; `layout()` borrows it.
struct Cloud {
    name: &'static str,
    fields: Vec<FieldDesc>,
    width: u32,
    point_step: u32,
    data: Vec<u8>,
}

impl Cloud {
    fn layout(&self) -> CloudLayout<'_> {
        CloudLayout {
            width: self.width,
            height: 1,
            fields: &self.fields,
            is_bigendian: false,
            point_step: self.point_step,
            row_step: self.width * self.point_step,
            data: &self.data,
        }
    }

    fn points(&self) -> u64 {
        u64::from(self.width)
    }
}

/// `n` points of a 16-ring scan, 32 bytes each; every 97th return is NaN.
fn vlp16_like(name: &'static str, n: usize) -> Cloud {
    let fields = vec![
        FieldDesc::new("x", 0, datatype::FLOAT32, 1),
        FieldDesc::new("y", 4, datatype::FLOAT32, 1),
        FieldDesc::new("z", 8, datatype::FLOAT32, 1),
        FieldDesc::new("intensity", 12, datatype::UINT8, 1),
        FieldDesc::new("return_type", 13, datatype::UINT8, 1),
        FieldDesc::new("channel", 14, datatype::UINT16, 1),
        FieldDesc::new("azimuth", 16, datatype::FLOAT32, 1),
        FieldDesc::new("elevation", 20, datatype::FLOAT32, 1),
        FieldDesc::new("distance", 24, datatype::FLOAT32, 1),
        FieldDesc::new("time_stamp", 28, datatype::UINT32, 1),
    ];
    let mut data = Vec::with_capacity(n * 32);
    for i in 0..n {
        let ring = (i % 16) as u16;
        let azimuth = (i / 16) as f32 * 0.0035;
        let elevation = (f32::from(ring) * 2.0 - 15.0).to_radians();
        let distance = 2.0 + 18.0 * (((i * 7919) % 1000) as f32 / 1000.0);
        let (x, y, z) = if i % 97 == 0 {
            (f32::NAN, f32::NAN, f32::NAN)
        } else {
            (
                distance * elevation.cos() * azimuth.cos(),
                distance * elevation.cos() * azimuth.sin(),
                distance * elevation.sin(),
            )
        };
        for v in [x, y, z] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.extend_from_slice(&[(i % 256) as u8, 6]);
        data.extend_from_slice(&ring.to_le_bytes());
        for v in [azimuth, elevation, distance] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.extend_from_slice(&(i as u32 * 55).to_le_bytes());
    }
    Cloud {
        name,
        fields,
        width: n as u32,
        point_step: 32,
        data,
    }
}

fn clouds() -> Vec<Cloud> {
    vec![vlp16_like("30k", 30_000), vlp16_like("300k", 300_000)]
}

fn decode(c: &mut Criterion) {
    let mut group = c.benchmark_group("decode");
    for cloud in clouds() {
        group.throughput(Throughput::Elements(cloud.points()));
        // Validate + the f32 little-endian loop; the points are folded into
        // an XOR of their bits (one cycle a point) so nothing is elided.
        group.bench_with_input(
            BenchmarkId::new("for_each_point", cloud.name),
            &cloud,
            |b, cloud| {
                b.iter(|| {
                    let mut bits = 0u32;
                    let stats = black_box(cloud.layout())
                        .for_each_point(|p| {
                            bits ^= p[0].to_bits() ^ p[1].to_bits() ^ p[2].to_bits();
                        })
                        .expect("valid layout");
                    black_box((bits, stats))
                })
            },
        );
        group.bench_with_input(
            BenchmarkId::new("to_vec", cloud.name),
            &cloud,
            |b, cloud| b.iter(|| black_box(cloud.layout()).to_vec().expect("valid layout")),
        );
        // The generic per-channel loop (any datatype), with intensity.
        group.bench_with_input(
            BenchmarkId::new("with_intensity", cloud.name),
            &cloud,
            |b, cloud| {
                let decoder = cloud.layout().decoder().expect("valid layout");
                b.iter(|| {
                    let mut bits = 0u32;
                    let stats = black_box(&decoder)
                        .for_each_point_with_intensity(|p, i| {
                            bits ^= p[0].to_bits() ^ p[1].to_bits() ^ p[2].to_bits() ^ i.to_bits();
                        })
                        .expect("has intensity");
                    black_box((bits, stats))
                })
            },
        );
    }
    group.finish();
}

/// Decode + filter + transform + fuse into the default 200 x 200 grid, one
/// core: the Navigator's per-cloud work before planning. The lidar sits 0.3 m
/// above the base, rotated a little, so every point goes through the full
/// transform and all three filters.
fn rasterise(c: &mut Criterion) {
    let params = hexnav::nav::params::Params::default();
    let odom_from_base =
        hexnav::nav::transforms::isometry_from_xyz_rpy([3.0, -2.0, 0.4], [0.0, 0.0, 0.3]);
    let base_from_lidar =
        hexnav::nav::transforms::isometry_from_xyz_rpy([0.1, 0.0, 0.3], [0.0, 0.05, 0.0]);
    let mut group = c.benchmark_group("rasterise");
    for cloud in clouds() {
        group.throughput(Throughput::Elements(cloud.points()));
        let mut grid = hexnav::nav::height_grid::HeightGrid::new(200, 0.2, 64, (3.0, -2.0));
        let with_rays = hexnav::nav::height_grid::Rasteriser::new(
            &odom_from_base,
            &base_from_lidar,
            &params.filters,
            1,
            &grid,
        );
        // With ray ceilings (grid.height_estimate visible_max, the default)
        // and without (mean).
        for (name, raster) in [
            ("decode_filter_fuse_rays", with_rays),
            ("decode_filter_fuse", with_rays.without_clearing()),
        ] {
            group.bench_with_input(BenchmarkId::new(name, cloud.name), &cloud, |b, cloud| {
                b.iter(|| {
                    let mut stats = hexnav::nav::height_grid::RasterStats::default();
                    black_box(cloud.layout())
                        .for_each_point(|p| raster.add(&mut grid, p, &mut stats))
                        .expect("valid layout");
                    black_box(stats)
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, decode, rasterise);
criterion_main!(benches);
