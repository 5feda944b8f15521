//! A revolution from a moving sensor: each azimuth step cast from the
//! lidar's pose at the moment it fires (a walking robot rolls, pitches and
//! moves during the 0.1 s of a sweep), against any ground the caller casts
//! rays at. The points are in the lidar frame of their own moment, as a
//! spinning lidar's driver gives them (no deskewing); `time` says when.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;

use super::cloud::velodyne_cloud;
use super::scan::Gaussian;
use super::*;

impl Lidar {
    /// One revolution whose azimuth step `k` is cast from `pose_at(k)`
    /// (world from lidar) with `cast(origin, unit direction, range)`,
    /// split over `threads` threads (1 casts inline). Noise is drawn from
    /// `rng` afterwards in ray order, so the cloud does not depend on the
    /// number of threads. Steps with a non-finite pose give no points.
    #[allow(clippy::too_many_arguments)]
    pub fn sweep<C, P>(
        &self,
        cast: &C,
        pose_at: &P,
        threads: usize,
        stamp: Time,
        frame_id: &str,
        rng: &mut impl Rng,
    ) -> (PointCloud2, ScanStats)
    where
        C: Fn(&Point3<f64>, &Vector3<f64>, f64) -> Option<RayHit> + Sync,
        P: Fn(usize) -> Isometry3<f64> + Sync,
    {
        let model = &self.model;
        let sigma_m = model.range_noise_m;
        let cast_range_m = model.max_range_m + super::scan::NOISE_MARGIN_SIGMAS * sigma_m;
        let steps = self.azimuths.len();
        let beams = self.elevations.len();
        let hits = self.cast_steps(cast, pose_at, threads.max(1), cast_range_m);
        let seconds_per_step = 1.0 / (steps as f64 * model.rate_hz);
        let mut stats = ScanStats {
            rays: steps * beams,
            ..ScanStats::default()
        };
        let mut data = Vec::with_capacity(steps * beams * POINT_STEP as usize);
        let mut noise = Gaussian::default();
        for step in 0..steps {
            let time_s = (step as f64 * seconds_per_step) as f32;
            let rot = rotation_matrix(&pose_at(step));
            for beam in 0..beams {
                if let Some(hit) = hits[step * beams + beam] {
                    let ray = (step, beam, &rot, time_s);
                    self.emit_return(&mut data, &mut stats, &mut noise, rng, ray, &hit);
                }
            }
        }
        (velodyne_cloud(stamp, frame_id, data), stats)
    }

    /// Every ray's hit, azimuth-major, cast over `threads` threads.
    fn cast_steps<C, P>(
        &self,
        cast: &C,
        pose_at: &P,
        threads: usize,
        range_m: f64,
    ) -> Vec<Option<RayHit>>
    where
        C: Fn(&Point3<f64>, &Vector3<f64>, f64) -> Option<RayHit> + Sync,
        P: Fn(usize) -> Isometry3<f64> + Sync,
    {
        let steps = self.azimuths.len();
        let beams = self.elevations.len();
        let mut hits = vec![None; steps * beams];
        let cast_range = |first: usize, out: &mut [Option<RayHit>]| {
            for (i, chunk) in out.chunks_mut(beams).enumerate() {
                let step = first + i;
                let pose = pose_at(step);
                let origin = Point3::from(pose.translation.vector);
                if !origin.iter().all(|v| v.is_finite()) {
                    continue;
                }
                let rot = rotation_matrix(&pose);
                let (cos_a, sin_a) = self.azimuths[step];
                for (beam, hit) in chunk.iter_mut().enumerate() {
                    let (sin_e, cos_e) = self.elevations[beam];
                    let dir = rot * Vector3::new(cos_e * cos_a, cos_e * sin_a, sin_e);
                    *hit = cast(&origin, &dir, range_m);
                }
            }
        };
        let per = steps.div_ceil(threads.min(steps.max(1)));
        if threads <= 1 || per == 0 {
            cast_range(0, &mut hits);
            return hits;
        }
        std::thread::scope(|scope| {
            for (i, part) in hits.chunks_mut(per * beams).enumerate() {
                let cast_range = &cast_range;
                scope.spawn(move || cast_range(i * per, part));
            }
        });
        hits
    }
}
