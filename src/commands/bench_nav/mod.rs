//! `hexnav bench-nav`: navigation suites in the physics world.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use anyhow::Context;
use clap::Args;

use hexnav::physics::scenes::{Family, Scene};
use hexnav::sim::physical::{PhysicalParams, PhysicalSim};
use hexnav::sim::reference::{shortest_feasible_path, Abilities};
use hexnav::sim::suite::{markdown, table, RunRecord, Split};

use super::replay::{load_hexapod_model, load_params};
use super::CliError;

pub(super) mod grid;

/// Run navigation suites in the physics world: families of worlds over a
/// seed range, several at once, into a table, JSON and a picture grid.
///
/// Each run builds a world of its family from its seed (continuous
/// terrain, a random odom frame), walks the rapier hexapod under the
/// Navigator until it reaches the goal, falls, finds no path or runs out
/// of time, and scores it: success (the true base within the goal
/// tolerance when the Navigator says "reached"), SPL against the shortest
/// path a planner knowing the true terrain and the robot's measured
/// abilities finds, falls, stalls, body collisions, planning time.
///
/// Seeds come in three disjoint ranges per family: train 0..10000 (tune
/// on it), validation 10000..20000 (choose settings on it), held-out
/// 20000..30000 (report only). `--split held-out --count 20` runs the first
/// 20 held-out seeds of every family asked for.
///
/// Suites shard by seed (`--shard 2/8` runs every eighth run from the
/// second); `--merge DIR...` joins shards' `runs.json` into one table.
///
/// `--compare NAME=DIR...` sets suites run with different planners (or
/// parameters) side by side, on the worlds they all ran, into
/// `--out/compare.md`.
///
/// Writes into --out: runs.json (every run), table.md, table.json, grid.png
/// (a small picture per run) and failures/*.png (each failed run, large).
#[derive(Debug, Args)]
pub struct BenchNavArgs {
    /// The worlds.
    #[command(flatten)]
    pub worlds: WorldArgs,
    /// Join these suites' output folders (their runs.json) instead of running.
    #[arg(long, num_args = 1..)]
    pub merge: Vec<PathBuf>,
    /// Set these suites side by side (`NAME=DIR`, each DIR a suite's output
    /// folder) instead of running: success, SPL, falls, stalls and time on
    /// the worlds every one ran.
    #[arg(long, num_args = 1.., value_name = "NAME=DIR", conflicts_with = "merge")]
    pub compare: Vec<String>,
    /// Output folder (created; files in it replaced).
    #[arg(long, default_value = "bench-nav")]
    pub out: PathBuf,
    /// Cap every world's time limit at this [s] (a quick look; the table
    /// then measures less than the worlds ask).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// The Navigator's outputs reach the robot this long after its input [s].
    #[arg(long, default_value_t = 0.1)]
    pub latency: f64,
    /// Delay the outputs by the Navigator's measured compute time instead.
    #[arg(long)]
    pub measured_latency: bool,
    /// Navigator parameter file (ROS 2 format, see params/hexnav.yaml).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Override one Navigator parameter: `-p planner.replan_period_s:=0.5`.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    pub overrides: Vec<String>,
}

/// Which worlds: families x seeds of a split, maybe one shard of them.
#[derive(Debug, Args)]
pub struct WorldArgs {
    /// Families, comma-separated [default: every generated family].
    #[arg(long, value_delimiter = ',')]
    pub families: Vec<String>,
    /// The seed range to draw from.
    #[arg(long, default_value = "train")]
    pub split: String,
    /// Seeds per family (the first of the split's range).
    #[arg(long, default_value_t = 5)]
    pub count: u64,
    /// Skip this many seeds of the split first.
    #[arg(long, default_value_t = 0)]
    pub skip: u64,
    /// The folder holding the real-terrain files (hdl_localization_map2.pcd,
    /// grid_map_terrain.png, grid_map_heightmap_generated.png): adds the
    /// real-terrain worlds.
    #[arg(long)]
    pub real_terrain: Option<PathBuf>,
    /// Runs at once [default: the machine's cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only shard K of N (`K/N`, K from 1).
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s.split_once('/').ok_or("expected K/N, e.g. 2/8")?;
    let (k, n): (usize, usize) = (
        k.trim()
            .parse()
            .map_err(|_| format!("bad shard index '{k}'"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("bad shard count '{n}'"))?,
    );
    if n == 0 || k == 0 || k > n {
        return Err(format!("shard {k}/{n}: need 1 <= K <= N"));
    }
    Ok((k, n))
}

/// One world to run.
#[derive(Debug, Clone)]
pub(super) struct Job {
    /// Its family (or real-terrain world).
    pub family: String,
    /// Its seed.
    pub seed: u64,
}

/// Runs the command.
pub fn run(args: BenchNavArgs, quiet: bool) -> anyhow::Result<()> {
    if !args.merge.is_empty() {
        return merge(&args);
    }
    if !args.compare.is_empty() {
        return compare(&args, quiet);
    }
    let jobs = plan_jobs(&args.worlds)?;
    check_real_files(&jobs, args.worlds.real_terrain.as_deref())?;
    if let Some(t) = args.time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(CliError::Usage(format!("--time-limit {t}: must be > 0")).into());
        }
    }
    let nav_params = load_params(args.params.as_deref(), &args.overrides)?;
    let model = load_hexapod_model(&nav_params)?.1;
    let threads = args.worlds.threads();
    let params = PhysicalParams {
        planning_latency_s: args.latency,
        measured_latency: args.measured_latency,
        ..PhysicalParams::default()
    };
    params
        .validate()
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let done = run_jobs(&jobs, threads, &args, &params, &nav_params, &model, quiet);
    let (mut records, failed) = successes(done);
    records.sort_by_key(|r| (r.summary.family.clone(), r.summary.seed));
    write_outputs(&args.out, &records, args.worlds.real_terrain.as_deref())?;
    if !quiet {
        print!("{}", markdown(&records));
    }
    if failed > 0 {
        anyhow::bail!(
            "{failed} of {} runs could not run (above); the table leaves them out",
            jobs.len()
        );
    }
    Ok(())
}

/// The runs of the suite written into `dir`.
fn read_runs(dir: &Path) -> anyhow::Result<Vec<RunRecord>> {
    let path = dir.join("runs.json");
    let text = super::read_text(&path)?;
    serde_json::from_str(&text)
        .with_context(|| format!("{}: not a suite's runs.json", path.display()))
}

/// `--compare`: suites side by side, into compare.md.
fn compare(args: &BenchNavArgs, quiet: bool) -> anyhow::Result<()> {
    let mut planners = Vec::new();
    for item in &args.compare {
        let Some((name, dir)) = item
            .split_once('=')
            .filter(|(n, d)| !n.is_empty() && !d.is_empty())
        else {
            return Err(CliError::Usage(format!(
                "--compare {item}: expected NAME=DIR, e.g. cin=bench-nav-cin"
            ))
            .into());
        };
        if planners.iter().any(|(n, _)| n == name) {
            return Err(CliError::Usage(format!("--compare: {name} named twice")).into());
        }
        planners.push((name.to_string(), read_runs(Path::new(dir))?));
    }
    let md = hexnav::sim::suite::compare_markdown(&planners);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let path = args.out.join("compare.md");
    std::fs::write(&path, &md).with_context(|| format!("writing {}", path.display()))?;
    if !quiet {
        print!("{md}");
    }
    Ok(())
}

/// `--merge`: the shards' runs joined, their pictures drawn again.
fn merge(args: &BenchNavArgs) -> anyhow::Result<()> {
    let mut records = Vec::new();
    for dir in &args.merge {
        records.append(&mut read_runs(dir)?);
    }
    let key = |r: &RunRecord| (r.summary.family.clone(), r.summary.seed);
    records.sort_by_key(key);
    records.dedup_by_key(|r| key(r));
    // SPL again with this build's reference, on the scenes rebuilt from
    // their seeds.
    let nav = load_params(args.params.as_deref(), &args.overrides)?;
    let real = args.worlds.real_terrain.as_deref();
    for r in &mut records {
        match scene(&r.summary.family, r.summary.seed, real) {
            Ok(sc) => r.rescore(reference_path(&sc, &nav)),
            Err(e) => eprintln!(
                "{} seed {}: SPL kept as recorded ({e:#})",
                r.summary.family, r.summary.seed
            ),
        }
    }
    write_outputs(&args.out, &records, real)
}

/// The reference's shortest feasible path of `scene` [m].
fn reference_path(scene: &Scene, nav: &hexnav::nav::params::Params) -> Option<f64> {
    shortest_feasible_path(
        &scene.ground,
        [scene.start[0], scene.start[1]],
        scene.goal,
        nav.planner.goal_tolerance_m,
        &Abilities::default(),
    )
}

/// Runs `jobs` on `threads` threads with a progress bar: each run's
/// record, or why it could not run.
fn run_jobs(
    jobs: &[Job],
    threads: usize,
    args: &BenchNavArgs,
    params: &PhysicalParams,
    nav_params: &hexnav::nav::params::Params,
    model: &hexnav::core::capability::CapabilityModel,
    quiet: bool,
) -> Vec<(Job, anyhow::Result<RunRecord>)> {
    let real = args.worlds.real_terrain.as_deref();
    in_parallel(jobs, threads, quiet, "worlds", |job| {
        run_job(job, real, params, nav_params, model, args.time_limit)
    })
}

/// `run` of every job, `threads` at a time, with a progress bar labelled
/// `what`; the results in the order they finished.
pub(super) fn in_parallel<T: Send>(
    jobs: &[Job],
    threads: usize,
    quiet: bool,
    what: &'static str,
    run: impl Fn(&Job) -> T + Sync,
) -> Vec<(Job, T)> {
    let bar = super::progress_bar(jobs.len() as u64, quiet, what);
    let next = AtomicUsize::new(0);
    let done = Mutex::new(Vec::with_capacity(jobs.len()));
    std::thread::scope(|scope| {
        for _ in 0..threads.min(jobs.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = jobs.get(i) else { break };
                let result = run(job);
                bar.inc(1);
                if let Ok(mut d) = done.lock() {
                    d.push((job.clone(), result));
                }
            });
        }
    });
    bar.finish_and_clear();
    done.into_inner().unwrap_or_default()
}

/// The runs that ran, and how many could not (each said on stderr).
pub(super) fn successes<T>(done: Vec<(Job, anyhow::Result<T>)>) -> (Vec<T>, usize) {
    let mut ok = Vec::new();
    let mut failed = 0;
    for (job, result) in done {
        match result {
            Ok(r) => ok.push(r),
            Err(e) => {
                failed += 1;
                eprintln!("{} seed {}: {e:#}", job.family, job.seed);
            }
        }
    }
    (ok, failed)
}

/// Each real-terrain file `jobs` use, read once before the runs: a bad one
/// is the command's error (exit 3), not every run's.
pub(super) fn check_real_files(jobs: &[Job], real: Option<&Path>) -> anyhow::Result<()> {
    for (family, _) in REAL_WORLDS
        .iter()
        .filter(|(f, _)| jobs.iter().any(|j| j.family == *f))
    {
        scene(family, 0, real)?;
    }
    Ok(())
}

impl WorldArgs {
    /// Runs at once: `--jobs`, or the machine's cores.
    pub(super) fn threads(&self) -> usize {
        self.jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            .clamp(1, 256)
    }
}

/// The real-terrain worlds: family name, file in `--real-terrain`.
const REAL_WORLDS: [(&str, &str); 3] = [
    ("hdl_map", "hdl_localization_map2.pcd"),
    ("grid_map_terrain", "grid_map_terrain.png"),
    (
        "grid_map_heightmap_generated",
        "grid_map_heightmap_generated.png",
    ),
];

/// The runs asked for, in order, this shard's only.
pub(super) fn plan_jobs(args: &WorldArgs) -> anyhow::Result<Vec<Job>> {
    let split: Split = args.split.parse().map_err(CliError::Usage)?;
    let mut families: Vec<String> = if args.families.is_empty() {
        Family::ALL.iter().map(|f| f.name().to_string()).collect()
    } else {
        args.families.clone()
    };
    if args.real_terrain.is_some() && args.families.is_empty() {
        families.extend(REAL_WORLDS.iter().map(|(f, _)| f.to_string()));
    }
    for f in &families {
        let real = REAL_WORLDS.iter().any(|(r, _)| r == f);
        if real && args.real_terrain.is_none() {
            return Err(CliError::Usage(format!("world {f} needs --real-terrain DIR")).into());
        }
        if !real && !f.parse::<Family>().is_ok_and(|f| f != Family::Real) {
            let known: Vec<&str> = Family::ALL
                .iter()
                .map(|f| f.name())
                .chain(REAL_WORLDS.iter().map(|(r, _)| *r))
                .collect();
            return Err(
                CliError::Usage(format!("unknown family '{f}' ({})", known.join(", "))).into(),
            );
        }
    }
    let range = split.range();
    let first = range.start.saturating_add(args.skip).min(range.end);
    let last = first.saturating_add(args.count).min(range.end);
    let mut jobs = Vec::new();
    for seed in first..last {
        for f in &families {
            jobs.push(Job {
                family: f.clone(),
                seed,
            });
        }
    }
    if let Some((k, n)) = args.shard {
        jobs = jobs.into_iter().skip(k - 1).step_by(n).collect();
    }
    Ok(jobs)
}

/// The scene of `family` (a generated family or a real-terrain world from
/// the files in `real`) and `seed`.
pub(super) fn scene(family: &str, seed: u64, real: Option<&Path>) -> anyhow::Result<Scene> {
    use hexnav::sim::real_terrain::{grid_map_image, hdl_map, GridMapImage};
    if let Some(&(_, file)) = REAL_WORLDS.iter().find(|(r, _)| *r == family) {
        let dir = real
            .ok_or_else(|| CliError::Usage(format!("world {family} needs --real-terrain DIR")))?;
        let path = dir.join(file);
        let loaded = match family {
            "hdl_map" => hdl_map(&path, seed),
            "grid_map_terrain" => grid_map_image(&path, GridMapImage::Terrain, seed),
            _ => grid_map_image(&path, GridMapImage::HeightmapGenerated, seed),
        };
        // A file that cannot be read or used is bad input (exit 3).
        return loaded.map_err(|e| {
            let (e, shown) = (e.to_string(), path.display().to_string());
            CliError::Input(if e.contains(&shown) {
                e
            } else {
                format!("{shown}: {e}")
            })
            .into()
        });
    }
    let family: Family = family
        .parse()
        .ok()
        .filter(|f| *f != Family::Real)
        .ok_or_else(|| CliError::Usage(format!("unknown family '{family}'")))?;
    Ok(Scene::generate(family, seed)?)
}

/// One run: its scene, the closed loop to its end, the reference path.
fn run_job(
    job: &Job,
    real: Option<&Path>,
    params: &PhysicalParams,
    nav_params: &hexnav::nav::params::Params,
    model: &hexnav::core::capability::CapabilityModel,
    time_limit: Option<f64>,
) -> anyhow::Result<RunRecord> {
    let mut scene = scene(&job.family, job.seed, real)?;
    if let Some(limit) = time_limit {
        scene.time_limit_s = scene.time_limit_s.min(limit);
    }
    let l_opt = reference_path(&scene, nav_params);
    let mut nav = nav_params.clone();
    hexnav::sim::physical::describe_robot(&mut nav, params);
    let started = std::time::Instant::now();
    let mut sim = PhysicalSim::new(scene, params.clone(), nav, model.clone(), job.seed)?;
    let mut summary = sim.run(|_, _| {});
    summary.wall_s = started.elapsed().as_secs_f64();
    Ok(RunRecord::new(
        summary,
        l_opt,
        sim.trajectory(),
        sim.last_path(),
    ))
}

/// runs.json, table.md, table.json, and with the scenes the pictures.
fn write_outputs(out: &Path, records: &[RunRecord], real: Option<&Path>) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let write = |name: &str, text: String| {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    };
    write("runs.json", serde_json::to_string_pretty(records)?)?;
    write("table.md", markdown(records))?;
    let rows: Vec<serde_json::Value> = table(records)
        .into_iter()
        .map(|((family, split), row)| serde_json::json!({"family": family, "split": split, "row": row}))
        .collect();
    write("table.json", serde_json::to_string_pretty(&rows)?)?;
    grid::write_pictures(out, records, |r| {
        scene(&r.summary.family, r.summary.seed, real)
    })?;
    Ok(())
}
