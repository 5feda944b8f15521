//! A suite's pictures: a grid of every run (small), and each failed run
//! large, as `hexnav sim` draws a run.

use std::path::Path;

use anyhow::Context;
use image::{imageops, RgbImage};

use hexnav::core::grid::{Grid, HeightMap};
use hexnav::physics::scenes::Scene;
use hexnav::render::{render_run, RunPicture};
use hexnav::sim::suite::RunRecord;

/// Ground sampling of the pictures [m].
const PICTURE_SPACING_M: f64 = 0.05;
/// Width of one run in the grid [px].
const TILE_PX: u32 = 480;
/// Runs per row of the grid.
const COLUMNS: usize = 4;

/// The scene's ground top (boxes included) on a lattice, rows along +y.
fn heights(scene: &Scene) -> (HeightMap, (f64, f64)) {
    let [x0, y0, x1, y1] = scene.ground.field.bounds();
    let cols = ((x1 - x0) / PICTURE_SPACING_M).floor().max(1.0) as usize;
    let rows = ((y1 - y0) / PICTURE_SPACING_M).floor().max(1.0) as usize;
    let mut h = Grid::filled(rows, cols, f32::NAN);
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = (
                x0 + (c as f64 + 0.5) * PICTURE_SPACING_M,
                y0 + (r as f64 + 0.5) * PICTURE_SPACING_M,
            );
            h[hexnav::core::grid::Cell::new(r, c)] =
                scene.ground.height_at(x, y).map_or(f32::NAN, |v| v as f32);
        }
    }
    (h, (x0, y0))
}

/// One run drawn.
pub fn picture(record: &RunRecord, scene: &Scene) -> anyhow::Result<RgbImage> {
    let s = &record.summary;
    let outcome = s.outcome.map_or("running", |o| o.name());
    let title = format!(
        "{} seed {}: {outcome} in {:.0} s, SPL {:.2}, {:.1} m from the goal",
        s.family, s.seed, s.sim_time_s, record.spl, s.distance_to_goal_m
    );
    let (h, origin) = heights(scene);
    let trajectory: Vec<(f64, f64)> = record.trajectory.iter().map(|p| (p[0], p[1])).collect();
    let plan: Vec<(f64, f64)> = record.last_path.iter().map(|p| (p[0], p[1])).collect();
    let run = RunPicture {
        title: &title,
        heights: &h,
        resolution_m: PICTURE_SPACING_M,
        origin,
        trajectory: &trajectory,
        plan: &plan,
        goal: (scene.goal[0], scene.goal[1]),
    };
    Ok(render_run(&run)?)
}

/// Runs drawn in the grid at most (the rest are in the table).
const GRID_RUNS: usize = 240;

/// grid.png (every run, up to [`GRID_RUNS`]) and
/// failures/<family>_<seed>.png, each run's scene from `scene_of`.
pub fn write_pictures(
    out: &Path,
    records: &[RunRecord],
    scene_of: impl Fn(&RunRecord) -> anyhow::Result<Scene>,
) -> anyhow::Result<()> {
    let failures = out.join("failures");
    std::fs::create_dir_all(&failures)
        .with_context(|| format!("creating {}", failures.display()))?;
    let mut tiles = Vec::new();
    for (i, record) in records.iter().enumerate() {
        let scene = match scene_of(record) {
            Ok(s) => s,
            Err(e) => {
                eprintln!(
                    "{} seed {}: no picture ({e:#})",
                    record.summary.family, record.summary.seed
                );
                continue;
            }
        };
        let big = picture(record, &scene)?;
        if !record.summary.success() {
            let path = failures.join(format!(
                "{}_{}.png",
                record.summary.family, record.summary.seed
            ));
            big.save(&path)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        if i < GRID_RUNS {
            let h = (big.height() as f64 * TILE_PX as f64 / big.width() as f64).round() as u32;
            tiles.push(imageops::resize(
                &big,
                TILE_PX,
                h.max(1),
                imageops::FilterType::Triangle,
            ));
        }
    }
    if tiles.is_empty() {
        return Ok(());
    }
    let tile_h = tiles.iter().map(|t| t.height()).max().unwrap_or(1);
    let rows = tiles.len().div_ceil(COLUMNS) as u32;
    let mut grid = RgbImage::from_pixel(
        COLUMNS as u32 * TILE_PX,
        rows * tile_h,
        image::Rgb([255, 255, 255]),
    );
    for (i, t) in tiles.iter().enumerate() {
        let (x, y) = (
            (i % COLUMNS) as u32 * TILE_PX,
            (i / COLUMNS) as u32 * tile_h,
        );
        imageops::overlay(&mut grid, t, x as i64, y as i64);
    }
    let path = out.join("grid.png");
    grid.save(&path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
