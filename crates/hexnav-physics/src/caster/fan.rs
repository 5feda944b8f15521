//! The spinning fast path: the beams of one heading cast together, and a
//! whole revolution of headings from one origin.

use super::field::Found;
use super::{GroundCaster, RayHit, MIN_RAYS_A_THREAD};

/// The most beams cast as one fan (more are cast in fans of this many).
pub(super) const MAX_FAN: usize = 64;

/// Beams steeper than this [rad] (85 degrees) are cast one at a time: a
/// fan walks horizontal metres, which a near-vertical beam hardly moves.
const MAX_FAN_ELEVATION: f64 = 85.0 * std::f64::consts::PI / 180.0;

impl GroundCaster {
    /// The beams from `origin` along the horizontal `heading` (any length
    /// but 0) at `elevations_rad` (up from the horizontal), into `out`:
    /// the same as [`Self::cast_ray`] with direction `(cos e heading,
    /// sin e)` for each elevation `e` that has a slot in `out` (the rest
    /// are left). With the elevations ascending the beams share one walk
    /// ([the module doc](super) has why that is exact); otherwise each is
    /// cast alone.
    pub fn cast_fan(
        &self,
        origin: [f64; 3],
        heading: [f64; 2],
        elevations_rad: &[f64],
        max_range_m: f64,
        out: &mut [Option<RayHit>],
    ) {
        let n = elevations_rad.len().min(out.len());
        let (elevations, out) = (&elevations_rad[..n], &mut out[..n]);
        out.fill(None);
        let m = heading[0].abs().max(heading[1].abs());
        let usable =
            m.is_finite() && m > 0.0 && origin.iter().all(|v| v.is_finite()) && max_range_m >= 0.0;
        if !usable {
            return;
        }
        let (hx, hy) = (heading[0] / m, heading[1] / m);
        let len = (hx * hx + hy * hy).sqrt();
        let h = [hx / len, hy / len];
        let ascending = elevations.windows(2).all(|w| w[0] <= w[1]);
        let fans = |e: &f64| e.abs() <= MAX_FAN_ELEVATION;
        let (start, end) = match (
            elevations.iter().position(fans),
            elevations.iter().rposition(fans),
        ) {
            (Some(a), Some(b)) if ascending => (a, b + 1),
            _ => (n, n),
        };
        for (k, &e) in elevations.iter().enumerate() {
            if !(start..end).contains(&k) {
                let (s, c) = e.sin_cos();
                out[k] = self.cast_ray(origin, [c * h[0], c * h[1], s], max_range_m);
            }
        }
        let mut k = start;
        while k < end {
            let stop = (k + MAX_FAN).min(end);
            self.fan(
                origin,
                h,
                &elevations[k..stop],
                max_range_m,
                &mut out[k..stop],
            );
            k = stop;
        }
    }

    /// One fan of at most [`MAX_FAN`] ascending beams, none steeper than
    /// [`MAX_FAN_ELEVATION`]: the field's walk, then the boxes before its
    /// hits.
    fn fan(
        &self,
        origin: [f64; 3],
        heading: [f64; 2],
        elevations: &[f64],
        max_range_m: f64,
        out: &mut [Option<RayHit>],
    ) {
        let n = elevations.len();
        let (mut slopes, mut ends) = ([0.0; MAX_FAN], [0.0; MAX_FAN]);
        for (k, &e) in elevations.iter().enumerate() {
            let (s, c) = e.sin_cos();
            (slopes[k], ends[k]) = (s / c, max_range_m * c);
        }
        let mut hits: [Found; MAX_FAN] = [None; MAX_FAN];
        let (slopes, ends, hits) = (&slopes[..n], &ends[..n], &mut hits[..n]);
        self.field.cast_fan(origin, heading, slopes, ends, hits);
        let mut bounds = [0.0; MAX_FAN];
        for k in 0..n {
            bounds[k] = hits[k].map_or(ends[k], |(s, _)| s);
        }
        self.boxes
            .cast_fan(origin, heading, slopes, &mut bounds[..n], hits);
        for (k, o) in out.iter_mut().enumerate() {
            // Horizontal metres to metres along the beam.
            let secant = 1.0 / elevations[k].cos();
            *o = hits[k]
                .map(|(s, normal)| RayHit {
                    distance_m: s * secant,
                    normal,
                })
                .filter(|h| h.distance_m.is_finite());
        }
    }

    /// A revolution from one `origin`: [`Self::cast_fan`] for each of
    /// `headings`, into `out` (cleared first) heading-major, on up to
    /// `threads` threads (0 or 1: on this one; fewer for a small scan).
    pub fn cast_scan(
        &self,
        origin: [f64; 3],
        headings: &[[f64; 2]],
        elevations_rad: &[f64],
        max_range_m: f64,
        threads: usize,
        out: &mut Vec<Option<RayHit>>,
    ) {
        let beams = elevations_rad.len();
        out.clear();
        out.resize(headings.len() * beams, None);
        if beams == 0 {
            return;
        }
        let rays = out.len();
        let threads = threads.clamp(1, rays.div_ceil(MIN_RAYS_A_THREAD).max(1));
        let cast = |headings: &[[f64; 2]], out: &mut [Option<RayHit>]| {
            for (h, o) in headings.iter().zip(out.chunks_mut(beams)) {
                self.cast_fan(origin, *h, elevations_rad, max_range_m, o);
            }
        };
        if threads == 1 {
            cast(headings, out);
            return;
        }
        let chunk = headings.len().div_ceil(threads);
        std::thread::scope(|scope| {
            let mut parts = headings.chunks(chunk).zip(out.chunks_mut(chunk * beams));
            let mine = parts.next();
            for (h, o) in parts {
                scope.spawn(move || cast(h, o));
            }
            if let Some((h, o)) = mine {
                cast(h, o);
            }
        });
    }
}

#[cfg(test)]
mod tests;
