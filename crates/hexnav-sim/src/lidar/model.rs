//! The lidar's model: its parameters with VLP-16 defaults, their
//! validation, and the validated [`Lidar`] with the direction tables of its
//! scan pattern (beams evenly spaced in elevation, azimuth steps of one
//! revolution).

use crate::SimError;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::dda::FanBeam;
use super::*;

/// Most beams a model may have.
pub const MAX_BEAMS: u32 = 1024;

/// Most rays a scan may cast (2^24, about 16.8 million).
pub const MAX_RAYS_PER_SCAN: u64 = 1 << 24;

/// A spinning multi-beam lidar's parameters, VLP-16 by default. Validate
/// with [`LidarModel::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarModel {
    /// Beams (rings), evenly spaced from `min_elevation_deg` (ring 0) to
    /// `max_elevation_deg`; one beam is at `min_elevation_deg`.
    pub beams: u32,
    /// Elevation of the lowest beam above the lidar's xy plane \[deg\].
    pub min_elevation_deg: f64,
    /// Elevation of the highest beam \[deg\].
    pub max_elevation_deg: f64,
    /// Azimuth between successive firings \[deg\]; a revolution has
    /// `360 / azimuth_step_deg` steps (rounded up unless within 1e-6 of a
    /// whole number).
    pub azimuth_step_deg: f64,
    /// Revolutions per second \[Hz\].
    pub rate_hz: f64,
    /// Shortest range returned \[m\].
    pub min_range_m: f64,
    /// Longest range returned \[m\].
    pub max_range_m: f64,
    /// Standard deviation of the Gaussian range noise \[m\].
    pub range_noise_m: f64,
}

impl Default for LidarModel {
    /// A Velodyne VLP-16 at 10 Hz: 16 beams over -15..+15 deg, 0.2 deg
    /// azimuth steps (1800 a revolution), 0.3-30 m, 2 cm noise.
    fn default() -> Self {
        Self {
            beams: 16,
            min_elevation_deg: -15.0,
            max_elevation_deg: 15.0,
            azimuth_step_deg: 0.2,
            rate_hz: 10.0,
            min_range_m: 0.3,
            max_range_m: 30.0,
            range_noise_m: 0.02,
        }
    }
}

impl LidarModel {
    /// Checks every parameter and builds the lidar's direction tables.
    ///
    /// Errors: no beams or more than [`MAX_BEAMS`]; an elevation outside
    /// -90..=90 deg or the lowest above the highest; an azimuth step outside
    /// (0, 360] deg; a rate that is not positive; a negative minimum range,
    /// a maximum not above it; negative noise; anything NaN or infinite;
    /// more than [`MAX_RAYS_PER_SCAN`] rays a scan.
    pub fn validate(&self) -> Result<Lidar, SimError> {
        let invalid = |field, value: f64, expected| SimError::InvalidLidarModel {
            field,
            value,
            expected,
        };
        let finite_positive = |x: f64| x.is_finite() && x > 0.0;
        let finite_non_negative = |x: f64| x.is_finite() && x >= 0.0;
        if !(1..=MAX_BEAMS).contains(&self.beams) {
            return Err(invalid("beams", f64::from(self.beams), "1 ..= 1024"));
        }
        let elevation_range = -90.0..=90.0;
        if !elevation_range.contains(&self.min_elevation_deg) {
            return Err(invalid(
                "min_elevation_deg",
                self.min_elevation_deg,
                "within -90 ..= 90",
            ));
        }
        if !elevation_range.contains(&self.max_elevation_deg) {
            return Err(invalid(
                "max_elevation_deg",
                self.max_elevation_deg,
                "within -90 ..= 90",
            ));
        }
        if self.max_elevation_deg < self.min_elevation_deg {
            return Err(invalid(
                "max_elevation_deg",
                self.max_elevation_deg,
                "at least min_elevation_deg",
            ));
        }
        if !(finite_positive(self.azimuth_step_deg) && self.azimuth_step_deg <= 360.0) {
            return Err(invalid(
                "azimuth_step_deg",
                self.azimuth_step_deg,
                "in (0, 360]",
            ));
        }
        if !finite_positive(self.rate_hz) {
            return Err(invalid("rate_hz", self.rate_hz, "finite and > 0"));
        }
        if !finite_non_negative(self.min_range_m) {
            return Err(invalid("min_range_m", self.min_range_m, "finite and >= 0"));
        }
        if !(self.max_range_m.is_finite() && self.max_range_m > self.min_range_m) {
            return Err(invalid(
                "max_range_m",
                self.max_range_m,
                "finite and > min_range_m",
            ));
        }
        if !finite_non_negative(self.range_noise_m) {
            return Err(invalid(
                "range_noise_m",
                self.range_noise_m,
                "finite and >= 0",
            ));
        }
        let turns = 360.0 / self.azimuth_step_deg;
        let steps = if (turns - turns.round()).abs() < 1e-6 {
            turns.round()
        } else {
            turns.ceil()
        };
        // Saturating float-to-int conversion: a huge count fails below.
        let steps = steps as u64;
        let rays = steps.saturating_mul(u64::from(self.beams));
        if rays > MAX_RAYS_PER_SCAN {
            return Err(SimError::TooManyRays {
                rays,
                max: MAX_RAYS_PER_SCAN,
            });
        }
        Ok(Lidar::new(*self, steps as usize))
    }

    /// The elevation of ring `beam` \[deg\] (ring 0 the lowest).
    pub fn elevation_deg(&self, beam: usize) -> f64 {
        if self.beams <= 1 {
            return self.min_elevation_deg;
        }
        let span = self.max_elevation_deg - self.min_elevation_deg;
        self.min_elevation_deg + span * beam as f64 / f64::from(self.beams - 1)
    }
}

/// A validated [`LidarModel`] with its direction tables: the lidar that
/// scans.
#[derive(Debug, Clone)]
pub struct Lidar {
    pub(super) model: LidarModel,
    /// Per ring, ascending: `(sin, cos)` of the elevation.
    pub(super) elevations: Vec<(f64, f64)>,
    /// Per azimuth step: `(cos, sin)` of the azimuth.
    pub(super) azimuths: Vec<(f64, f64)>,
    /// Per ring: the fan beam of an upright lidar.
    pub(super) fan: Vec<FanBeam>,
    /// Rings `fan_rings` are not vertical (the others, at the ends, are).
    pub(super) fan_rings: std::ops::Range<usize>,
}

impl Lidar {
    fn new(model: LidarModel, steps: usize) -> Self {
        let elevations: Vec<(f64, f64)> = (0..model.beams as usize)
            .map(|k| model.elevation_deg(k).to_radians().sin_cos())
            .collect();
        let azimuths = (0..steps)
            .map(|a| {
                let (sin, cos) = (a as f64 * model.azimuth_step_deg).to_radians().sin_cos();
                (cos, sin)
            })
            .collect();
        let fan = elevations
            .iter()
            .map(|&(sin, cos)| FanBeam {
                dz: sin,
                t_per_s: 1.0 / cos,
            })
            .collect();
        let slanted = |&(_, cos): &(f64, f64)| cos >= VERTICAL_TOLERANCE;
        let first = elevations.iter().position(slanted).unwrap_or(0);
        let last = elevations.iter().rposition(slanted).map_or(0, |k| k + 1);
        Self {
            model,
            elevations,
            azimuths,
            fan,
            fan_rings: first..last.max(first),
        }
    }

    /// The model this lidar was validated from.
    pub fn model(&self) -> &LidarModel {
        &self.model
    }

    /// Azimuth steps per revolution.
    pub fn steps_per_revolution(&self) -> usize {
        self.azimuths.len()
    }

    /// Rays per scan: beams x azimuth steps.
    pub fn rays_per_scan(&self) -> usize {
        self.azimuths.len() * self.elevations.len()
    }

    /// The unit direction of ring `beam` at azimuth step `step`, in the
    /// lidar frame; `None` outside the tables.
    pub fn direction(&self, step: usize, beam: usize) -> Option<Vector3<f64>> {
        let &(cos_a, sin_a) = self.azimuths.get(step)?;
        let &(sin_e, cos_e) = self.elevations.get(beam)?;
        Some(Vector3::new(cos_e * cos_a, cos_e * sin_a, sin_e))
    }
}
