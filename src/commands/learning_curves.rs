//! `hexnav learning-curves`: the paper's Fig. 4 in one command. Every model
//! is trained end to end on the same mazes for every seed (one child
//! `hexnav train --end-to-end` process per run, `--jobs` at a time), the
//! curves are merged, plotted and summarised.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};

use anyhow::Context;
use clap::Args;

use hexnav::core::actions::Mechanism;
use hexnav::plot;

use super::imitation::{ImitationArgs, ModelName, CURVE_HEADER};
use super::{CliError, MechanismName};

/// Train CIN and VIN end to end on the same mazes for several seeds; write
/// the learning curves (CSV), their plot (PNG), the weights and a summary.
///
/// Each run is a `hexnav train --env maze --end-to-end` child process on one
/// thread; `--jobs` run at once. The defaults (2,000 15 x 15 mazes, 30
/// epochs, K = 40, 5 seeds, two models) take about 50 minutes on 2 cores.
#[derive(Debug, Args)]
pub struct LearningCurvesArgs {
    /// Models to train.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "cin,vin")]
    models: Vec<ModelName>,
    /// Seeds (initial weights and batch order) per model.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5")]
    seeds: Vec<u64>,
    /// Output folder: curves.csv, curves.png, summary.json, one weight file per run.
    #[arg(long, default_value = "learning-curves")]
    out: PathBuf,
    /// Runs at once (one thread each).
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Maze action set.
    #[arg(long, value_enum, default_value = "news")]
    mechanism: MechanismName,
    /// Mazes per optimiser step (default: the models' own).
    #[arg(long)]
    batch: Option<usize>,
    #[command(flatten)]
    setup: ImitationArgs,
}

struct Run {
    model: ModelName,
    seed: u64,
}

impl Run {
    fn name(&self) -> String {
        format!("{}-seed{}", model_name(self.model), self.seed)
    }
}

fn model_name(m: ModelName) -> &'static str {
    match m {
        ModelName::Cin => "cin",
        ModelName::Vin => "vin",
    }
}

/// The plot's title.
const TITLE: &str = "validation %Error, 15 x 15 mazes";

pub fn run(args: LearningCurvesArgs, quiet: bool) -> anyhow::Result<()> {
    if args.models.is_empty() || args.seeds.is_empty() {
        return Err(CliError::Usage("--models and --seeds need at least one value".into()).into());
    }
    if !(1..=64).contains(&args.jobs) {
        return Err(CliError::Usage(format!("--jobs must be 1..64, got {}", args.jobs)).into());
    }
    // Checks the shared flags before any child starts.
    super::imitation::options(
        &args.setup,
        hexnav::train::imitation::ModelKind::Cin,
        1,
        args.batch,
        None,
        None,
        None,
    )?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let runs: Vec<Run> = args
        .seeds
        .iter()
        .flat_map(|&seed| args.models.iter().map(move |&model| Run { model, seed }))
        .collect();
    let started = std::time::Instant::now();
    let summaries = train_all(&args, &runs, quiet)?;

    let text = merged_curves(&args.out, &runs)?;
    let csv = args.out.join("curves.csv");
    std::fs::write(&csv, &text).with_context(|| format!("writing {}", csv.display()))?;
    let curves =
        plot::parse_curves(&text).map_err(|e| anyhow::anyhow!("{}: {e}", csv.display()))?;
    let png = args.out.join("curves.png");
    plot::learning_curves_png(&curves, TITLE)?
        .save(&png)
        .with_context(|| format!("writing {}", png.display()))?;
    let summary = serde_json::json!({
        "runs": summaries,
        "models": plot::compare(&curves),
        "seconds": started.elapsed().as_secs_f64(),
        "curves": csv.display().to_string(),
        "plot": png.display().to_string(),
    });
    let path = args.out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)?)
        .with_context(|| format!("writing {}", path.display()))?;
    super::emit(&plot::markdown_table(&curves))?;
    super::emit(&format!(
        "\n{} runs in {:.0} s; curves {}, plot {}, summary {}",
        runs.len(),
        started.elapsed().as_secs_f64(),
        csv.display(),
        png.display(),
        path.display()
    ))?;
    Ok(())
}

/// Trains every run, `--jobs` at a time; their JSON summaries in run order,
/// or the first failure.
fn train_all(
    args: &LearningCurvesArgs,
    runs: &[Run],
    quiet: bool,
) -> anyhow::Result<Vec<serde_json::Value>> {
    let exe = std::env::current_exe().context("finding the hexnav executable")?;
    let bar = super::progress_bar(runs.len() as u64, quiet, "runs");
    let queue = Arc::new(Mutex::new(runs.iter().enumerate().collect::<Vec<_>>()));
    let results: Mutex<Vec<(usize, anyhow::Result<serde_json::Value>)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..args.jobs.min(runs.len()) {
            let queue = Arc::clone(&queue);
            let (results, bar, exe) = (&results, &bar, &exe);
            scope.spawn(move || loop {
                let next = queue.lock().map(|mut q| q.pop()).unwrap_or(None);
                let Some((i, run)) = next else { break };
                let outcome = train_child(exe, args, run);
                bar.inc(1);
                if let Err(e) = &outcome {
                    bar.println(format!("{}: {e:#}", run.name()));
                }
                if let Ok(mut r) = results.lock() {
                    r.push((i, outcome));
                }
            });
        }
    });
    bar.finish_and_clear();
    let mut results = results.into_inner().unwrap_or_default();
    results.sort_by_key(|(i, _)| *i);
    results
        .into_iter()
        .map(|(i, r)| r.with_context(|| format!("run {} failed", runs[i].name())))
        .collect()
}

/// Every run's curve file as one CSV, in run order; each file's header must
/// be [`CURVE_HEADER`].
fn merged_curves(out: &Path, runs: &[Run]) -> anyhow::Result<String> {
    let mut merged = csv::Writer::from_writer(Vec::new());
    merged.write_record(CURVE_HEADER.split(','))?;
    for run in runs {
        let part = curve_path(out, run);
        let bytes = super::read_file(&part)?;
        let mut reader = csv::Reader::from_reader(bytes.as_slice());
        let reading = || format!("reading {}", part.display());
        let header = reader.headers().with_context(reading)?;
        if !header.iter().eq(CURVE_HEADER.split(',')) {
            anyhow::bail!("{}: the header is not {CURVE_HEADER:?}", part.display());
        }
        for record in reader.records() {
            merged.write_record(&record.with_context(reading)?)?;
        }
    }
    let bytes = merged.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8(bytes)?)
}

fn curve_path(out: &Path, run: &Run) -> PathBuf {
    out.join(format!("curve-{}.csv", run.name()))
}

/// One run as a child `hexnav train --end-to-end` on one thread; its JSON summary.
fn train_child(
    exe: &Path,
    args: &LearningCurvesArgs,
    run: &Run,
) -> anyhow::Result<serde_json::Value> {
    let curve = curve_path(&args.out, run);
    // A fresh curve per run (the child appends).
    let _ = std::fs::remove_file(&curve);
    let s = &args.setup;
    let mut cmd = Command::new(exe);
    cmd.env("RAYON_NUM_THREADS", "1")
        .args(["-q", "train", "--env", "maze", "--end-to-end"])
        .args(["--mechanism", Mechanism::from(args.mechanism).name()])
        .args(["--model", model_name(run.model)])
        .args(["--seed", &run.seed.to_string()])
        .args(["--epochs", &s.epochs.to_string()])
        .args(["--k", &s.k.to_string()])
        .args(["--mazes", &s.mazes.to_string()])
        .args(["--valid", &s.valid.to_string()])
        .args(["--size", &s.size.to_string()])
        .args(["--data-seed", &s.data_seed.to_string()])
        .arg("--curve")
        .arg(&curve)
        .arg("--out")
        .arg(args.out.join(format!("{}.safetensors", run.name())))
        .stdin(Stdio::null());
    if let Some(d) = &s.dataset {
        cmd.arg("--dataset").arg(d);
    }
    if let Some(b) = args.batch {
        cmd.args(["--batch", &b.to_string()]);
    }
    let output = cmd.output().context("starting hexnav train")?;
    if !output.status.success() {
        anyhow::bail!(
            "hexnav train exited with {}: {}",
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout.lines().last().unwrap_or_default();
    serde_json::from_str(line).with_context(|| format!("reading the summary of {}", run.name()))
}
