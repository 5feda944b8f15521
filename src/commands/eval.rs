//! `hexnav eval`: the paper's tables. Fresh test sets from the environment
//! generators (or a GPPN / terrain `.npz`), planned with the learned capability
//! module, scored with GPPN's %Opt and %Suc against Dijkstra.

mod table;

use table::{write_policies, Table};

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use hexnav::core::actions::Mechanism;
use hexnav::core::capability::CapabilityModel;
use hexnav::core::dijkstra;
use hexnav::core::env::{maze, terrain, Dynamics};
use hexnav::core::grid::{Cell, Grid, HeightMap};
use hexnav::core::kernels::{KernelOptions, Kernels, PatchCache, Symmetrise};
use hexnav::core::metrics::{score_policy, Score};
use hexnav::core::value_iteration::{value_iteration, Schedule, ViOptions};
use hexnav::formats;
use hexnav::train::vin::VinModel;

use super::{emit, CliError, EnvName, MechanismName};

/// Value-iteration schedule on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScheduleName {
    /// Value-ordered asynchronous backups (fast; same fixed point).
    Prioritised,
    /// The paper's synchronous sweeps.
    Jacobi,
}

/// Score the planner with GPPN's metrics on fresh test sets or a dataset file.
///
/// For every free state from which the goal is reachable, the argmax policy is
/// followed under the true dynamics: %Suc = reaches the goal, %Opt = reaches it
/// in exactly the Dijkstra number of steps (no step cap; loops fail).
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Environment.
    #[arg(long, value_enum, default_value = "maze")]
    env: EnvName,
    /// Maze action set.
    #[arg(long, value_enum, default_value = "news")]
    mechanism: MechanismName,
    /// Map sizes of the generated test sets.
    #[arg(long, value_delimiter = ',', default_value = "8,15,28,45")]
    sizes: Vec<usize>,
    /// Test maps per size.
    #[arg(long, default_value_t = 1000)]
    n: usize,
    /// Seed of the test sets.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Climb limit of generated terrain, metres.
    #[arg(long, default_value_t = 0.25)]
    max_climb: f32,
    /// Generated terrain with continuous heights instead of the benchmark's
    /// quantised ones (steps of 8% of the limit) (see the README).
    #[arg(long)]
    continuous: bool,
    /// Read the test split of this `.npz` instead of generating (GPPN's maze
    /// format, or heights/goals/max_climb for terrain).
    #[arg(long)]
    dataset: Option<PathBuf>,
    /// Capability weights (default: the bundled ones for the environment);
    /// several (comma-separated) are scored one after another on the same
    /// test sets. A VIN weight file (`hexnav train --end-to-end --model
    /// vin`) is run as VIN (maze only).
    #[arg(long, value_delimiter = ',')]
    weights: Vec<PathBuf>,
    /// VIN's recurrent steps (default: its training K scaled by the map side
    /// over the training side, so the recurrence spans the map).
    #[arg(long)]
    vin_k: Option<usize>,
    /// Use the exact ground-truth kernels instead of the learned module
    /// (a reference run; rows are labelled `ground-truth`).
    #[arg(long)]
    ground_truth: bool,
    /// Write the argmax action of every cell of every map, `(N, m, m)` int8.
    #[arg(long)]
    policies_out: Option<PathBuf>,
    /// Value-iteration schedule.
    #[arg(long, value_enum, default_value = "prioritised")]
    schedule: ScheduleName,
    /// Drop kernel probabilities below this and renormalise (default: the
    /// threshold an end-to-end weight file was calibrated with, else 0.02).
    #[arg(long)]
    prune: Option<f32>,
    /// Average the capability module over the 8 symmetries of the square
    /// (rotations and mirrors): `all` patches (8 network evaluations each),
    /// or only `uncertain` ones (some outcome probability in (0.02, 0.98)).
    #[arg(long, value_enum, default_value = "off")]
    symmetrise: SymmetriseName,
    /// One JSON object per line instead of a markdown table.
    #[arg(long)]
    json: bool,
}

/// `--symmetrise` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SymmetriseName {
    /// One evaluation per patch.
    Off,
    /// 8 evaluations for patches with an uncertain outcome.
    Uncertain,
    /// 8 evaluations for every patch.
    All,
}

impl From<SymmetriseName> for Symmetrise {
    fn from(s: SymmetriseName) -> Self {
        match s {
            SymmetriseName::Off => Symmetrise::Off,
            SymmetriseName::Uncertain => Symmetrise::Uncertain,
            SymmetriseName::All => Symmetrise::All,
        }
    }
}

struct TestMap {
    heights: HeightMap,
    goal: Cell,
}

struct Row {
    size: (usize, usize),
    n: usize,
    score: Score,
    plan_ms_median: f64,
    policies: Vec<Grid<i8>>,
}

pub fn run(args: EvalArgs, quiet: bool) -> anyhow::Result<()> {
    let mechanism: Mechanism = args.mechanism.into();
    let env_name = match args.env {
        EnvName::Maze => "maze",
        EnvName::Terrain => "terrain",
        EnvName::Hexapod => {
            return Err(CliError::Usage(
                "eval covers the paper's benchmarks: --env maze or terrain".into(),
            )
            .into())
        }
    };
    let reference = match args.env {
        EnvName::Maze => Dynamics::maze(mechanism),
        _ => Dynamics::terrain(1.0),
    };
    let planners = load_planners(&args, env_name, &reference)?;
    check_args(&args)?;
    let vi = ViOptions {
        schedule: match args.schedule {
            ScheduleName::Prioritised => Schedule::Prioritised,
            ScheduleName::Jacobi => Schedule::Jacobi,
        },
        ..ViOptions::default()
    };
    let kernel_options = KernelOptions {
        prune_below: args.prune.unwrap_or(KernelOptions::default().prune_below),
        symmetrise: args.symmetrise.into(),
    };
    let table = Table {
        env_name,
        mechanism_label: if args.env == EnvName::Maze {
            mechanism.name()
        } else {
            "moore"
        },
        json: args.json,
        schedule: vi.schedule,
    };
    if !args.json {
        emit("| env | mechanism | m | n | %Opt | %Suc | plan ms (median) | kernels |\n|---|---|---|---|---|---|---|---|")?;
    }
    if args.policies_out.is_some() && planners.len() != 1 {
        return Err(CliError::Usage("--policies-out needs one --weights file".into()).into());
    }
    for planner in &planners {
        let setting = Setting {
            env: args.env,
            mechanism,
            planner,
            vin_k: args.vin_k,
            kernel_options: KernelOptions {
                prune_below: match (args.prune, planner) {
                    (None, Planner::Cin(m)) => {
                        calibrated_prune(m).unwrap_or(kernel_options.prune_below)
                    }
                    _ => kernel_options.prune_below,
                },
                ..kernel_options
            },
            vi,
            keep_policies: args.policies_out.is_some(),
            quiet,
        };
        for row in rows(&args, &setting)? {
            let row = row?;
            table.emit_row(&row, &setting)?;
            if let Some(out) = &args.policies_out {
                write_policies(out, &row)?;
            }
        }
    }
    Ok(())
}

/// The command-line values clap cannot check.
fn check_args(args: &EvalArgs) -> Result<(), CliError> {
    if args.dataset.is_none() {
        if args.sizes.is_empty() || args.sizes.iter().any(|m| !(4..=2000).contains(m)) {
            return Err(CliError::Usage(format!(
                "--sizes must be between 4 and 2000, got {:?}",
                args.sizes
            )));
        }
        if !(1..=1_000_000).contains(&args.n) {
            return Err(CliError::Usage(format!(
                "--n must be between 1 and 1000000, got {}",
                args.n
            )));
        }
        if !(args.max_climb.is_finite() && args.max_climb > 0.0) {
            return Err(CliError::Usage(format!(
                "--max-climb must be positive, got {}",
                args.max_climb
            )));
        }
        if args.policies_out.is_some() && args.sizes.len() != 1 {
            return Err(CliError::Usage(
                "--policies-out needs one test set: a single --sizes value or --dataset".into(),
            ));
        }
    }
    if let Some(p) = args
        .prune
        .filter(|p| !(p.is_finite() && (0.0..1.0).contains(p)))
    {
        return Err(CliError::Usage(format!(
            "--prune must be in [0, 1), got {p}"
        )));
    }
    Ok(())
}

/// The scored rows of one planner: one test set at a time (the dataset's,
/// or one generated set per size, scored as its maps are made).
fn rows<'a>(
    args: &'a EvalArgs,
    setting: &'a Setting<'a>,
) -> anyhow::Result<Box<dyn Iterator<Item = anyhow::Result<Row>> + 'a>> {
    let mechanism = setting.mechanism;
    Ok(match &args.dataset {
        Some(path) => {
            let (size, climb, maps) = load_dataset(path, args.env, mechanism)?;
            if maps.is_empty() {
                return Err(CliError::Input(format!(
                    "{}: the test split is empty",
                    path.display()
                ))
                .into());
            }
            let n = maps.len();
            Box::new(std::iter::once(evaluate(
                size,
                climb,
                n,
                maps.into_iter(),
                setting,
            )))
        }
        None => Box::new(args.sizes.iter().map(move |&m| {
            let maps = generate(
                args.env,
                mechanism,
                m,
                args.n,
                args.seed,
                args.max_climb,
                args.continuous,
            );
            evaluate((m, m), args.max_climb, args.n, maps, setting)
        })),
    })
}

/// The pruning threshold an end-to-end module was calibrated with, if any.
fn calibrated_prune(model: &CapabilityModel) -> Option<f32> {
    model
        .meta
        .training
        .iter()
        .find(|(k, _)| k == hexnav::train::imitation::PRUNE_KEY)
        .and_then(|(_, v)| v.parse::<f32>().ok())
        .filter(|p| p.is_finite() && (0.0..1.0).contains(p))
}

/// What plans the test maps.
enum Planner {
    /// The exact kernels (`--ground-truth`).
    GroundTruth,
    /// CIN with a capability module.
    Cin(CapabilityModel),
    /// The VIN baseline.
    Vin(VinModel),
}

impl Planner {
    fn label(&self) -> &'static str {
        match self {
            Planner::GroundTruth => "ground-truth",
            Planner::Cin(_) => "learned",
            Planner::Vin(_) => "vin",
        }
    }
}

fn load_planners(
    args: &EvalArgs,
    env_name: &str,
    reference: &Dynamics,
) -> anyhow::Result<Vec<Planner>> {
    if args.ground_truth {
        return Ok(vec![Planner::GroundTruth]);
    }
    let paths = if args.weights.is_empty() {
        let file = match args.env {
            EnvName::Maze => format!(
                "capability-maze-{}.safetensors",
                Mechanism::from(args.mechanism).name()
            ),
            _ => "capability-terrain.safetensors".into(),
        };
        vec![super::params_dir().join(file)]
    } else {
        args.weights.clone()
    };
    let mut planners = Vec::new();
    for path in &paths {
        let bytes = super::read_file(path)?;
        if VinModel::is_vin(&bytes) {
            let vin = VinModel::from_safetensors(&bytes)
                .map_err(|e| super::CliError::Weights(format!("{}: {e}", path.display())))?;
            if args.env != EnvName::Maze || vin.mechanism != Mechanism::from(args.mechanism) {
                return Err(super::CliError::Weights(format!(
                    "{}: VIN weights for {} mazes, but the run is {} {}",
                    path.display(),
                    vin.mechanism.name(),
                    env_name,
                    Mechanism::from(args.mechanism).name()
                ))
                .into());
            }
            planners.push(Planner::Vin(vin));
        } else {
            planners.push(Planner::Cin(super::load_model(
                path,
                env_name,
                &reference.actions,
                None,
            )?));
        }
    }
    Ok(planners)
}

fn generate(
    env: EnvName,
    mechanism: Mechanism,
    m: usize,
    n: usize,
    seed: u64,
    climb: f32,
    continuous: bool,
) -> impl Iterator<Item = TestMap> {
    // One stream per (seed, size, environment): sets are reproducible and disjoint.
    let tag = match env {
        EnvName::Maze => mechanism as u64,
        _ => 100,
    };
    let stream = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(m as u64 * 1_000_003 + tag);
    let mut rng = ChaCha8Rng::seed_from_u64(stream ^ 0xE7A1_0000);
    (0..n).map(move |_| match env {
        EnvName::Maze => {
            let mz = maze::generate(m, &mut rng);
            TestMap {
                heights: mz.heights(),
                goal: mz.goal,
            }
        }
        _ => {
            let options = if continuous {
                terrain::TerrainOptions::continuous(climb)
            } else {
                terrain::TerrainOptions::benchmark(climb)
            };
            let t = terrain::generate(m, options, &mut rng);
            TestMap {
                heights: t.heights,
                goal: t.goal,
            }
        }
    })
}

fn load_dataset(
    path: &std::path::Path,
    env: EnvName,
    mechanism: Mechanism,
) -> anyhow::Result<((usize, usize), f32, Vec<TestMap>)> {
    let bytes = super::read_file(path)?;
    match env {
        EnvName::Maze => {
            let data = formats::gppn::parse_gppn_npz(&bytes)
                .with_context(|| format!("reading {}", path.display()))?;
            let split = data.test;
            let want = if mechanism == Mechanism::News { 4 } else { 8 };
            if split.num_actions != 0 && split.num_actions != want {
                return Err(CliError::Input(format!(
                    "{}: the dataset's policies have {} actions but --mechanism {} has {want}",
                    path.display(),
                    split.num_actions,
                    mechanism.name()
                ))
                .into());
            }
            let maps = split
                .mazes
                .iter()
                .zip(&split.goals)
                .map(|(free, &goal)| TestMap {
                    heights: maze::occupancy_to_heights(free),
                    goal,
                })
                .collect();
            Ok(((split.size, split.size), f32::INFINITY, maps))
        }
        _ => {
            let data = formats::terrain_npz::parse_terrain_npz(&bytes)
                .with_context(|| format!("reading {}", path.display()))?;
            let size = data.maps.first().map_or((0, 0), |m| (m.rows(), m.cols()));
            if data.maps.iter().any(|m| (m.rows(), m.cols()) != size) {
                return Err(CliError::Input(format!(
                    "{}: maps of different shapes",
                    path.display()
                ))
                .into());
            }
            let maps = data
                .maps
                .into_iter()
                .zip(data.goals)
                .map(|(heights, goal)| TestMap { heights, goal })
                .collect();
            Ok((size, data.max_climb, maps))
        }
    }
}

/// What every test set is scored with.
struct Setting<'a> {
    env: EnvName,
    mechanism: Mechanism,
    planner: &'a Planner,
    vin_k: Option<usize>,
    kernel_options: KernelOptions,
    vi: ViOptions,
    keep_policies: bool,
    quiet: bool,
}

fn evaluate(
    size: (usize, usize),
    climb: f32,
    n: usize,
    maps: impl Iterator<Item = TestMap>,
    setting: &Setting<'_>,
) -> anyhow::Result<Row> {
    let Setting {
        env,
        mechanism,
        planner,
        vin_k,
        kernel_options,
        vi,
        keep_policies,
        quiet,
    } = *setting;
    let dynamics = match env {
        EnvName::Maze => Dynamics::maze(mechanism),
        _ => Dynamics::terrain(climb),
    };
    let mut cache = PatchCache::new();
    let mut score = Score::default();
    let mut times = Vec::with_capacity(n);
    let mut policies = Vec::new();
    let bar = super::progress_bar(n as u64, quiet, &format!("m={}", size.0));
    for map in maps {
        let started = Instant::now();
        let policy = match planner {
            Planner::Vin(vin) => {
                let free = map.heights.map(|h| u8::from(h.is_finite()));
                // The recurrence must span the map: K grows with its side.
                let k = vin_k.unwrap_or_else(|| {
                    (vin.trained_k * size.0.max(size.1)).div_ceil(vin.trained_size)
                });
                vin.policy(&free, map.goal, k)?
            }
            Planner::Cin(model) => {
                let kernels =
                    Kernels::from_model(&map.heights, model, climb, kernel_options, &mut cache);
                value_iteration(&kernels, map.goal, vi, None).policy
            }
            Planner::GroundTruth => {
                let kernels = Kernels::from_dynamics(&map.heights, &dynamics);
                value_iteration(&kernels, map.goal, vi, None).policy
            }
        };
        times.push(started.elapsed().as_secs_f64() * 1e3);
        let dist = dijkstra::distances(&map.heights, &dynamics, map.goal);
        score.add(score_policy(
            &map.heights,
            &dynamics,
            map.goal,
            &policy,
            &dist,
        ));
        if keep_policies {
            policies.push(policy);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    times.sort_by(f64::total_cmp);
    Ok(Row {
        size,
        n: times.len(),
        score,
        plan_ms_median: times.get(times.len() / 2).copied().unwrap_or(0.0),
        policies,
    })
}
