//! `hexnav plan`: plan on one map and print the result as JSON; optionally a
//! PNG of the map, the value map and the path side by side.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use hexnav::core::actions::Mechanism;
use hexnav::core::env::Dynamics;
use hexnav::core::grid::{Cell, HeightMap};
use hexnav::core::kernels::{KernelOptions, Kernels, PatchCache};
use hexnav::core::planner::plan;
use hexnav::core::value_iteration::{Schedule, ViOptions};
use hexnav::formats;
use hexnav::render::{render_plan, RenderOptions};

use super::eval::ScheduleName;
use super::{emit, CliError, EnvName, MechanismName};

/// The bundled default map (a real outdoor lidar map rasterised at 0.2 m).
const DEFAULT_MAP: &str = "maps/hdl_map2.npy";
const DEFAULT_START: &str = "30,50";
const DEFAULT_GOAL: &str = "120,100";

/// Plan on one map and print path, actions, iterations and timings as JSON.
///
/// Maps: a `.npy` 2-D height map in metres (rows along +y, NaN = no ground;
/// planned with the hexapod's 24 actions by default), or a `map_server` YAML
/// with its PGM/PNG occupancy image (planned as a Moore maze by default).
/// Without --map, plans on the bundled real outdoor map.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Height map (.npy) or map_server YAML (.yaml/.yml).
    #[arg(long)]
    map: Option<PathBuf>,
    /// Start as x,y: cells (column,row), or metres with --metres.
    #[arg(long, allow_hyphen_values = true)]
    start: Option<String>,
    /// Goal as x,y: cells (column,row), or metres with --metres.
    #[arg(long, allow_hyphen_values = true)]
    goal: Option<String>,
    /// Read --start and --goal in metres in the map frame.
    #[arg(long)]
    metres: bool,
    /// Action set and dynamics (default: hexapod for .npy, maze for YAML).
    #[arg(long, value_enum)]
    env: Option<EnvName>,
    /// Maze action set, with --env maze.
    #[arg(long, value_enum, default_value = "moore")]
    mechanism: MechanismName,
    /// Cell size of a .npy map, metres.
    #[arg(long, default_value_t = 0.2)]
    resolution: f32,
    /// Climb limit with --env terrain, metres.
    #[arg(long, default_value_t = 0.25)]
    max_climb: f32,
    /// Capability weights (default: the bundled ones for the environment).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Value-iteration schedule.
    #[arg(long, value_enum, default_value = "prioritised")]
    schedule: ScheduleName,
    /// Write map | value map | path side by side to this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
}

struct LoadedMap {
    heights: HeightMap,
    resolution_m: f64,
    origin: (f64, f64),
    default_env: EnvName,
}

fn parse_xy(text: &str, what: &str) -> anyhow::Result<(f64, f64)> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || CliError::Usage(format!("--{what} must be x,y (two numbers), got {text:?}"));
    if parts.len() != 2 {
        return Err(bad().into());
    }
    let x: f64 = parts[0].parse().map_err(|_| bad())?;
    let y: f64 = parts[1].parse().map_err(|_| bad())?;
    if !x.is_finite() || !y.is_finite() {
        return Err(bad().into());
    }
    Ok((x, y))
}

fn load_map(path: &Path, resolution_m: f32) -> anyhow::Result<LoadedMap> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "npy" => {
            let bytes = super::read_file(path)?;
            let array = formats::npy::read_npy(&bytes)
                .with_context(|| format!("reading {}", path.display()))?;
            let heights = formats::npy::height_map(&array)
                .with_context(|| format!("reading {}", path.display()))?;
            Ok(LoadedMap {
                heights,
                resolution_m: resolution_m as f64,
                origin: (0.0, 0.0),
                default_env: EnvName::Hexapod,
            })
        }
        "yaml" | "yml" => {
            let text = super::read_text(path)?;
            let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
            let map = formats::map_server::parse_map_server(&text, |name: &str| {
                let p = Path::new(name);
                std::fs::read(if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    dir.join(p)
                })
            })
            .with_context(|| format!("reading {}", path.display()))?;
            let heights = map.cells.map(|&v| if v == 0 { 0.0 } else { f32::NAN });
            Ok(LoadedMap {
                heights,
                resolution_m: map.resolution_m,
                origin: (map.origin_x_m, map.origin_y_m),
                default_env: EnvName::Maze,
            })
        }
        _ => Err(CliError::Input(format!(
            "{}: unknown map type (expected .npy heights or a map_server .yaml)",
            path.display()
        ))
        .into()),
    }
}

pub fn run(args: PlanArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    check_positive("--resolution", args.resolution)?;
    check_positive("--max-climb", args.max_climb)?;
    let (map_path, start_text, goal_text) = match &args.map {
        Some(p) => (
            p.clone(),
            args.start
                .clone()
                .ok_or_else(|| CliError::Usage("--start is required with --map".into()))?,
            args.goal
                .clone()
                .ok_or_else(|| CliError::Usage("--goal is required with --map".into()))?,
        ),
        None => (
            super::params_dir().join(DEFAULT_MAP),
            args.start.clone().unwrap_or_else(|| DEFAULT_START.into()),
            args.goal.clone().unwrap_or_else(|| DEFAULT_GOAL.into()),
        ),
    };
    let map = load_map(&map_path, args.resolution)?;
    let env = args.env.unwrap_or(map.default_env);
    let start = cell_of(&map, parse_xy(&start_text, "start")?, "start", args.metres)?;
    let goal = cell_of(&map, parse_xy(&goal_text, "goal")?, "goal", args.metres)?;

    let setup = EnvSetup::new(env, &args, map.resolution_m);
    let weights = args
        .weights
        .clone()
        .unwrap_or_else(|| super::params_dir().join(&setup.default_weights));
    let model = super::load_model(
        &weights,
        setup.env_name,
        &setup.dynamics.actions,
        setup.resolution,
    )?;
    let loaded_ms = started.elapsed().as_secs_f64() * 1e3;

    let t = Instant::now();
    let mut cache = PatchCache::new();
    let kernels = Kernels::from_model(
        &map.heights,
        &model,
        setup.climb,
        KernelOptions::default(),
        &mut cache,
    );
    let kernels_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let vi = ViOptions {
        schedule: match args.schedule {
            ScheduleName::Prioritised => Schedule::Prioritised,
            ScheduleName::Jacobi => Schedule::Jacobi,
        },
        ..ViOptions::default()
    };
    let result = plan(&kernels, start, goal, vi, None);
    let plan_ms = t.elapsed().as_secs_f64() * 1e3;
    let result = result.with_context(|| format!("planning on {}", map_path.display()))?;

    let timings = [loaded_ms, kernels_ms, plan_ms];
    let out = plan_json(
        &map_path,
        &map,
        &setup,
        (start, goal),
        &result,
        cache.misses,
        timings,
    );
    emit(&serde_json::to_string_pretty(&out)?)?;
    if let Some(png) = &args.png {
        write_png(png, &map, &result, start, goal)?;
    }
    Ok(())
}

/// The plan as `hexnav plan` prints it: the path in cells and metres, its
/// actions and cost, the value iteration's effort and the timings (load,
/// kernels, value iteration and path) [ms].
fn plan_json(
    map_path: &std::path::Path,
    map: &LoadedMap,
    setup: &EnvSetup,
    (start, goal): (Cell, Cell),
    result: &hexnav::core::planner::Plan,
    distinct_patches: usize,
    [loaded_ms, kernels_ms, plan_ms]: [f64; 3],
) -> serde_json::Value {
    let path = &result.path;
    let actions = &setup.dynamics.actions.actions;
    let cost: f32 = path.actions.iter().map(|&a| actions[a].cost).sum();
    let centre = |c: &Cell| {
        [
            map.origin.0 + (c.col as f64 + 0.5) * map.resolution_m,
            map.origin.1 + (c.row as f64 + 0.5) * map.resolution_m,
        ]
    };
    serde_json::json!({
        "map": map_path.display().to_string(),
        "env": setup.env_name,
        "rows": map.heights.rows(),
        "cols": map.heights.cols(),
        "resolution_m": map.resolution_m,
        "start": [start.col, start.row],
        "goal": [goal.col, goal.row],
        "steps": path.actions.len(),
        "cost": cost,
        "path": path.cells.iter().map(|c| [c.col, c.row]).collect::<Vec<_>>(),
        "path_m": path.cells.iter().map(centre).collect::<Vec<_>>(),
        "actions": path.actions.iter().map(|&a| actions[a].name.clone()).collect::<Vec<_>>(),
        "iterations": result.value_map.iterations,
        "backups": result.value_map.backups,
        "converged": result.value_map.converged,
        "distinct_patches": distinct_patches,
        "timings_ms": {
            "load": loaded_ms,
            "kernels": kernels_ms,
            "value_iteration_and_path": plan_ms,
            "plan": kernels_ms + plan_ms,
        },
    })
}

fn check_positive(flag: &str, v: f32) -> Result<(), CliError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CliError::Usage(format!("{flag} must be positive, got {v}")))
    }
}

/// The cell at `(x, y)`: cell indices (whole numbers), or metres in the
/// map's frame with `metres`; off the map is a planning failure.
fn cell_of(map: &LoadedMap, (x, y): (f64, f64), what: &str, metres: bool) -> anyhow::Result<Cell> {
    let (cx, cy) = if metres {
        (
            ((x - map.origin.0) / map.resolution_m).floor(),
            ((y - map.origin.1) / map.resolution_m).floor(),
        )
    } else {
        if x.fract() != 0.0 || y.fract() != 0.0 {
            return Err(CliError::Usage(format!(
                "--{what} {x},{y}: cells are whole numbers (use --metres for metres)"
            ))
            .into());
        }
        (x, y)
    };
    let (cols, rows) = (map.heights.cols() as f64, map.heights.rows() as f64);
    if cx < 0.0 || cy < 0.0 || cx >= cols || cy >= rows {
        return Err(CliError::OffMap(format!(
            "--{what} {x},{y} is outside the {} x {} cell map",
            map.heights.cols(),
            map.heights.rows()
        ))
        .into());
    }
    Ok(Cell::new(cy as usize, cx as usize))
}

/// What an environment plans with: its dynamics (for the action set and
/// costs), its default weights, and the climb limit and resolution the
/// module is given.
struct EnvSetup {
    dynamics: Dynamics,
    env_name: &'static str,
    default_weights: String,
    climb: f32,
    resolution: Option<f32>,
}

impl EnvSetup {
    fn new(env: EnvName, args: &PlanArgs, resolution_m: f64) -> Self {
        let (dynamics, env_name, default_weights, climb, resolution) = match env {
            EnvName::Hexapod => (
                Dynamics::hexapod(resolution_m as f32, 0.0),
                "hexapod",
                "capability-hexapod.safetensors".to_string(),
                f32::INFINITY,
                Some(resolution_m as f32),
            ),
            EnvName::Terrain => (
                Dynamics::terrain(args.max_climb),
                "terrain",
                "capability-terrain.safetensors".into(),
                args.max_climb,
                None,
            ),
            EnvName::Maze => {
                let m: Mechanism = args.mechanism.into();
                (
                    Dynamics::maze(m),
                    "maze",
                    format!("capability-maze-{}.safetensors", m.name()),
                    f32::INFINITY,
                    None,
                )
            }
        };
        Self {
            dynamics,
            env_name,
            default_weights,
            climb,
            resolution,
        }
    }
}

/// The map, the values and the path as a PNG, scaled to about 600 pixels.
fn write_png(
    png: &std::path::Path,
    map: &LoadedMap,
    result: &hexnav::core::planner::Plan,
    start: Cell,
    goal: Cell,
) -> anyhow::Result<()> {
    let scale = (600 / map.heights.rows().max(map.heights.cols()).max(1)).clamp(1, 16) as u32;
    let img = render_plan(
        &map.heights,
        &result.value_map.values,
        result.value_map.floor,
        &result.path.cells,
        start,
        goal,
        RenderOptions {
            scale,
            row0_at_bottom: true,
        },
    )?;
    img.save(png)
        .with_context(|| format!("writing {}", png.display()))
}
