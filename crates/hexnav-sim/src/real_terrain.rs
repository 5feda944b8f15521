//! Real terrain as physics scenes: the outdoor lidar map of
//! hdl_localization (a `.pcd`) and grid_map's demo height images (`.png`),
//! read from their files and made into continuous height fields by
//! [`hexnav_physics::scenes::real`] (its documentation says how the ground
//! is estimated and holes are filled).

use std::path::Path;

use hexnav_formats::pcd::parse_pcd;
use hexnav_physics::scenes::{real, Scene};

use crate::SimError;

/// The lidar map's own resolution [m]: it was voxel-downsampled at 0.1 m.
pub const HDL_SPACING_M: f64 = 0.1;

/// Which of grid_map's demo height images a file is: each has its own
/// scale and height range (as grid_map's demos read them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridMapImage {
    /// `terrain.png`: 500 x 500 RGBA at 0.02 m a pixel, heights -0.5..1.0
    /// m, alpha a validity mask.
    Terrain,
    /// `heightmap_generated.png`: 250 x 195 16-bit at 0.03 m a pixel,
    /// heights -0.3..0.4 m.
    HeightmapGenerated,
}

impl GridMapImage {
    /// The scene's name.
    pub fn name(self) -> &'static str {
        match self {
            GridMapImage::Terrain => "grid_map_terrain",
            GridMapImage::HeightmapGenerated => "grid_map_heightmap_generated",
        }
    }

    /// Metres a pixel.
    pub fn m_per_px(self) -> f64 {
        match self {
            GridMapImage::Terrain => 0.02,
            GridMapImage::HeightmapGenerated => 0.03,
        }
    }

    /// The heights of black and of white [m].
    pub fn z_range(self) -> (f64, f64) {
        match self {
            GridMapImage::Terrain => (-0.5, 1.0),
            GridMapImage::HeightmapGenerated => (-0.3, 0.4),
        }
    }
}

fn read(path: &Path) -> Result<Vec<u8>, SimError> {
    std::fs::read(path).map_err(|e| SimError::Read {
        path: path.display().to_string(),
        why: e.to_string(),
    })
}

/// The hdl_localization map at `path` as a scene at [`HDL_SPACING_M`];
/// `seed` draws the field's offset, the start and the goal.
pub fn hdl_map(path: impl AsRef<Path>, seed: u64) -> Result<Scene, SimError> {
    let bytes = read(path.as_ref())?;
    let cloud = parse_pcd(&bytes)?;
    let mut points = Vec::with_capacity(cloud.len());
    cloud
        .layout()
        .for_each_point(|p| points.push([p[0] as f64, p[1] as f64, p[2] as f64]))
        .map_err(|e| SimError::MapPoints(e.to_string()))?;
    Ok(real::from_points("hdl_map", &points, HDL_SPACING_M, seed)?)
}

/// One of grid_map's demo height images at `path` as a scene: a pixel's
/// height from its grey level (Rec. 601 luma of its colour, as OpenCV's
/// grey conversion that grid_map reads images with), 0..1 over
/// [`GridMapImage::z_range`]; where the image has alpha, pixels under one
/// half are invalid (filled in, never a start or goal).
pub fn grid_map_image(
    path: impl AsRef<Path>,
    which: GridMapImage,
    seed: u64,
) -> Result<Scene, SimError> {
    let bytes = read(path.as_ref())?;
    let img = image::load_from_memory(&bytes).map_err(|e| SimError::Image(e.to_string()))?;
    let has_alpha = img.color().has_alpha();
    let (width, height) = (img.width() as usize, img.height() as usize);
    let rgba = img.to_rgba16();
    let full = u16::MAX as f32;
    let heights: Vec<f32> = rgba
        .pixels()
        .map(|p| {
            let [r, g, b, _] = p.0.map(|v| v as f32 / full);
            (0.299 * r + 0.587 * g + 0.114 * b).clamp(0.0, 1.0)
        })
        .collect();
    let valid: Option<Vec<bool>> =
        has_alpha.then(|| rgba.pixels().map(|p| p.0[3] as f32 >= 0.5 * full).collect());
    let (z_min, z_max) = which.z_range();
    Ok(real::from_height_image(
        which.name(),
        &heights,
        width,
        height,
        which.m_per_px(),
        z_min,
        z_max,
        valid.as_deref(),
        seed,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(file: &str) -> String {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/").to_string() + file
    }

    fn check_ends(s: &Scene) {
        let route = s
            .route_length()
            .unwrap_or_else(|e| panic!("{}: {e}", s.name));
        let d = s.straight_distance();
        assert!((4.0..=12.0).contains(&d), "{}: {d:.2} m apart", s.name);
        assert!(route >= d - 0.15, "{}: {route} < {d}", s.name);
        assert!(s.time_limit_s > 3.0 * d / 0.2, "{}", s.name);
        for p in [[s.start[0], s.start[1]], s.goal] {
            let h = s.ground.height_at(p[0], p[1]).expect("on the field");
            let f = s.ground.field.height_at(p[0], p[1]).unwrap();
            assert!((h - f).abs() < 1e-9, "{}: {p:?} is on a wall", s.name);
        }
    }

    #[test]
    fn the_lidar_map_is_a_field_at_its_own_resolution() {
        let s = hdl_map(data("hdl_localization_map2.pcd"), 0).unwrap();
        let f = &s.ground.field;
        assert_eq!(f.spacing(), HDL_SPACING_M);
        let [x0, y0, x1, y1] = f.bounds();
        assert!((25.0..33.0).contains(&(x1 - x0)) && (25.0..33.0).contains(&(y1 - y0)));
        let (lo, hi) = f.range();
        assert!(lo >= -1.76 && hi <= 2.46, "heights {lo}..{hi}");
        assert!(hi - lo > 2.0, "heights {lo}..{hi}: the relief survived");
        // Not blocks: most neighbouring samples differ, and heights take
        // many values.
        let hs = f.heights();
        let same = hs.windows(2).filter(|w| w[0] == w[1]).count();
        assert!(
            same * 2 < hs.len(),
            "{same} of {} equal neighbours",
            hs.len()
        );
        let distinct: std::collections::BTreeSet<u32> = hs.iter().map(|h| h.to_bits()).collect();
        assert!(
            distinct.len() * 3 > hs.len(),
            "{} distinct heights",
            distinct.len()
        );
        check_ends(&s);
        let again = hdl_map(data("hdl_localization_map2.pcd"), 0).unwrap();
        assert_eq!(again, s);
        let other = hdl_map(data("hdl_localization_map2.pcd"), 1).unwrap();
        assert_ne!((other.start, other.goal), (s.start, s.goal));
        check_ends(&other);
    }

    #[test]
    fn grid_map_images_are_fields_in_their_height_ranges() {
        for (file, which, size) in [
            ("grid_map_terrain.png", GridMapImage::Terrain, [10.0, 10.0]),
            (
                "grid_map_heightmap_generated.png",
                GridMapImage::HeightmapGenerated,
                [7.5, 5.85],
            ),
        ] {
            let s = grid_map_image(data(file), which, 3).unwrap();
            let f = &s.ground.field;
            let (z0, z1) = which.z_range();
            let (lo, hi) = f.range();
            assert!(
                lo as f64 >= z0 - 1e-6 && hi as f64 <= z1 + 1e-6,
                "{file}: {lo}..{hi}"
            );
            assert!(hi - lo > 0.3, "{file}: {lo}..{hi}");
            let [x0, y0, x1, y1] = f.bounds();
            assert!((x1 - x0 - size[0]).abs() < 0.15 && (y1 - y0 - size[1]).abs() < 0.15);
            check_ends(&s);
        }
    }

    #[test]
    fn missing_and_broken_files_are_errors() {
        let e = hdl_map("/nonexistent/map.pcd", 0).unwrap_err();
        assert!(matches!(e, SimError::Read { .. }), "{e}");
        let e = grid_map_image(data("hdl_localization_map2.pcd"), GridMapImage::Terrain, 0);
        assert!(matches!(e, Err(SimError::Image(_))));
    }
}
