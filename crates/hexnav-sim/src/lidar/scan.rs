//! Scanning: one revolution cast from one pose with the chosen caster (the
//! spinning fast path when the lidar is upright), range noise, intensity,
//! and the points of the cloud; what the scan did.

use std::f64::consts::TAU;

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;

use super::cloud::{push_point, velodyne_cloud};
use super::dda::TerrainView;
use super::*;

/// The spin axis counts as vertical when its horizontal components are
/// within this of zero (a level pose built from a yaw is exactly vertical).
const UPRIGHT_TOLERANCE: f64 = 1e-12;

/// How far past `max_range_m` rays are cast, in noise sigmas.
pub(super) const NOISE_MARGIN_SIGMAS: f64 = 4.0;

/// What one scan did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ScanStats {
    /// Rays cast (0 for a non-finite pose).
    pub rays: usize,
    /// Rays that met the ground within the cast range.
    pub hits: usize,
    /// Points in the cloud (hits whose noisy range is within the limits).
    pub returns: usize,
    /// True if the spinning fast path cast the scan.
    pub spinning_fast_path: bool,
}

impl Lidar {
    /// One revolution with the DDA caster (the spinning fast path when the
    /// lidar is upright): the cloud in the lidar frame, stamped `stamp` (the
    /// start of the revolution) in `frame_id`. See the module docs for the
    /// layout; a non-finite pose gives an empty cloud.
    pub fn scan(
        &self,
        terrain: &Terrain,
        world_from_lidar: &Isometry3<f64>,
        stamp: Time,
        frame_id: &str,
        rng: &mut impl Rng,
    ) -> PointCloud2 {
        self.scan_with(
            &Raycaster::Dda,
            terrain,
            world_from_lidar,
            stamp,
            frame_id,
            rng,
        )
        .0
    }

    /// [`Lidar::scan`] with a chosen caster, and what the scan did. The
    /// same generator state gives the same noise whatever the caster.
    pub fn scan_with(
        &self,
        caster: &Raycaster,
        terrain: &Terrain,
        world_from_lidar: &Isometry3<f64>,
        stamp: Time,
        frame_id: &str,
        rng: &mut impl Rng,
    ) -> (PointCloud2, ScanStats) {
        let model = &self.model;
        let sigma_m = model.range_noise_m;
        let cast_range_m = model.max_range_m + NOISE_MARGIN_SIGMAS * sigma_m;
        let world_rot_lidar = rotation_matrix(world_from_lidar);
        let seconds_per_step = 1.0 / (self.azimuths.len() as f64 * model.rate_hz);
        let mut stats = ScanStats::default();
        let mut data = Vec::with_capacity(self.rays_per_scan() * POINT_STEP as usize);
        let mut noise = Gaussian::default();
        let fast_path = self.cast_each_step(
            caster,
            terrain,
            world_from_lidar,
            cast_range_m,
            |step, hits| {
                let time_s = (step as f64 * seconds_per_step) as f32;
                for (beam, hit) in hits.iter().enumerate() {
                    let Some(hit) = hit else { continue };
                    let ray = (step, beam, &world_rot_lidar, time_s);
                    self.emit_return(&mut data, &mut stats, &mut noise, rng, ray, hit);
                }
            },
        );
        if let Some(fast_path) = fast_path {
            stats.rays = self.rays_per_scan();
            stats.spinning_fast_path = fast_path;
        }
        (velodyne_cloud(stamp, frame_id, data), stats)
    }

    /// The noiseless first hit of every ray of one revolution within
    /// `max_range_m`, azimuth-major (`step * beams + beam`); `None` for every
    /// ray if the pose is not finite or the range NaN.
    pub fn cast_scan(
        &self,
        caster: &Raycaster,
        terrain: &Terrain,
        world_from_lidar: &Isometry3<f64>,
        max_range_m: f64,
    ) -> Vec<Option<RayHit>> {
        let mut all = Vec::with_capacity(self.rays_per_scan());
        let cast =
            self.cast_each_step(caster, terrain, world_from_lidar, max_range_m, |_, hits| {
                all.extend_from_slice(hits)
            });
        if cast.is_none() {
            all.resize(self.rays_per_scan(), None);
        }
        all
    }

    /// Casts every ray of a revolution, handing each azimuth step's hits
    /// (by ring) to `visit`. Returns whether the fast path ran, or `None`
    /// (and visits nothing) if the pose is not finite or the range NaN.
    fn cast_each_step(
        &self,
        caster: &Raycaster,
        terrain: &Terrain,
        world_from_lidar: &Isometry3<f64>,
        max_range_m: f64,
        mut visit: impl FnMut(usize, &[Option<RayHit>]),
    ) -> Option<bool> {
        let t = world_from_lidar.translation.vector;
        let q = world_from_lidar.rotation.quaternion();
        if max_range_m.is_nan() || !t.iter().chain(q.coords.iter()).all(|v| v.is_finite()) {
            return None;
        }
        let m = rotation_matrix(world_from_lidar);
        let origin = Point3::from(t);
        let view = TerrainView::of(terrain);
        let upright = m[(0, 2)].abs() <= UPRIGHT_TOLERANCE
            && m[(1, 2)].abs() <= UPRIGHT_TOLERANCE
            && m[(2, 2)] > 0.0;
        let fast_path = matches!(caster, Raycaster::Dda) && upright;
        let mut hits = vec![None; self.elevations.len()];
        for (step, &(cos_a, sin_a)) in self.azimuths.iter().enumerate() {
            hits.fill(None);
            match (fast_path, caster, &view) {
                (true, _, Some(view)) => {
                    let ux = m[(0, 0)] * cos_a + m[(0, 1)] * sin_a;
                    let uy = m[(1, 0)] * cos_a + m[(1, 1)] * sin_a;
                    let norm = ux.hypot(uy);
                    let rings = self.fan_rings.clone();
                    view.march_fan(
                        &origin,
                        [ux / norm, uy / norm],
                        &self.fan[rings.clone()],
                        max_range_m,
                        &mut hits[rings.clone()],
                    );
                    let vertical = (0..rings.start).chain(rings.end..self.elevations.len());
                    for beam in vertical {
                        let dz = self.elevations[beam].0.signum();
                        hits[beam] = view.cast_vertical(&origin, dz, max_range_m);
                    }
                }
                (_, Raycaster::Dda | Raycaster::DdaPerRay, Some(view)) => {
                    for (beam, hit) in hits.iter_mut().enumerate() {
                        let (sin_e, cos_e) = self.elevations[beam];
                        let dir = m * Vector3::new(cos_e * cos_a, cos_e * sin_a, sin_e);
                        *hit = view.cast_ray(&origin, &dir, max_range_m);
                    }
                }
                (_, Raycaster::Parry(mesh), _) => {
                    for (beam, hit) in hits.iter_mut().enumerate() {
                        let (sin_e, cos_e) = self.elevations[beam];
                        let dir = m * Vector3::new(cos_e * cos_a, cos_e * sin_a, sin_e);
                        *hit = mesh.cast_ray(&origin, &dir, max_range_m);
                    }
                }
                // A malformed terrain has no ground.
                (_, _, None) => {}
            }
            visit(step, &hits);
        }
        Some(fast_path)
    }
}

impl Lidar {
    /// One hit's return: noise on its range, the range limits, intensity,
    /// the point (in the lidar frame) into `data`. `ray` is the azimuth
    /// step, the beam, the lidar's rotation in the world and the point's
    /// time.
    pub(super) fn emit_return(
        &self,
        data: &mut Vec<u8>,
        stats: &mut ScanStats,
        noise: &mut Gaussian,
        rng: &mut impl Rng,
        (step, beam, world_rot_lidar, time_s): (usize, usize, &Matrix3<f64>, f32),
        hit: &RayHit,
    ) {
        let (model, sigma_m) = (&self.model, self.model.range_noise_m);
        stats.hits += 1;
        let range_m = if sigma_m > 0.0 {
            hit.distance_m + sigma_m * noise.sample(rng)
        } else {
            hit.distance_m
        };
        if !(model.min_range_m..=model.max_range_m).contains(&range_m) {
            return;
        }
        let Some(dir_in_lidar) = self.direction(step, beam) else {
            return;
        };
        let cos_incidence = (world_rot_lidar * dir_in_lidar).dot(&hit.normal).abs();
        let intensity = 100.0 * cos_incidence / (1.0 + 0.02 * range_m);
        push_point(data, &(dir_in_lidar * range_m), intensity, beam, time_s);
        stats.returns += 1;
    }
}

/// Standard normal samples by the Box-Muller transform (polar form), two
/// per pair of uniforms.
#[derive(Debug, Default)]
pub(super) struct Gaussian {
    spare: Option<f64>,
}

impl Gaussian {
    pub(super) fn sample(&mut self, rng: &mut impl Rng) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // Marsaglia's polar form (no trigonometry): a uniform point in the
        // unit disc, 79% of tries. A generator that never lands there (a
        // broken one) gets the trigonometric form from its last pair.
        let (mut u, mut v) = (0.0, 0.0);
        for _ in 0..64 {
            u = 2.0 * rng.random::<f64>() - 1.0;
            v = 2.0 * rng.random::<f64>() - 1.0;
            let r2 = u * u + v * v;
            if r2 > 0.0 && r2 < 1.0 {
                let f = (-2.0 * r2.ln() / r2).sqrt();
                self.spare = Some(v * f);
                return u * f;
            }
        }
        // u1 in (0, 1] keeps the logarithm finite.
        let radius = (-2.0 * (1.0 - (u + 1.0) / 2.0).max(f64::MIN_POSITIVE).ln()).sqrt();
        let (sin, cos) = (TAU * (v + 1.0) / 2.0).sin_cos();
        self.spare = Some(radius * sin);
        radius * cos
    }
}
