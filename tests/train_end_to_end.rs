//! End-to-end imitation training (CIN and the VIN baseline): the
//! differentiable planner plans as value iteration does, a seconds-long run
//! learns (the loss falls within one epoch), and the command line trains,
//! scores, plots and refuses bad input.

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use hexnav::core::actions::Mechanism;
use hexnav::core::env::Dynamics;
use hexnav::train::imitation::{
    self, count_errors, Geometry, ImitationOptions, ImitationProgress, LabelledMaze, MazeSet,
    ModelKind,
};

mod common;
use common::{hexnav, text};

fn mazes(m: usize, n: usize, seed: u64) -> MazeSet {
    MazeSet::generate(Mechanism::News, m, n, &mut ChaCha8Rng::seed_from_u64(seed))
}

/// The true maze dynamics as a wall-pattern table: an action moves to its
/// neighbour if that is free, else stays.
fn true_table(mechanism: Mechanism) -> Tensor {
    let actions = Dynamics::maze(mechanism).actions.actions;
    let a_count = actions.len();
    let mut t = vec![0.0f32; 512 * a_count * 9];
    for code in 0..512usize {
        for (a, act) in actions.iter().enumerate() {
            let slot = ((1 + act.drow) * 3 + 1 + act.dcol) as usize;
            let to = if code >> slot & 1 == 1 { slot } else { 4 };
            t[(code * a_count + a) * 9 + to] = 1.0;
        }
    }
    Tensor::from_vec(t, (512, a_count * 9), &Device::Cpu).unwrap()
}

#[test]
fn the_training_planner_with_true_kernels_plans_optimally() {
    for mechanism in [Mechanism::News, Mechanism::Moore] {
        let set = MazeSet::generate(mechanism, 11, 12, &mut ChaCha8Rng::seed_from_u64(3));
        let g = Geometry::new(11, mechanism, &Device::Cpu).unwrap();
        let refs: Vec<&LabelledMaze> = set.mazes.iter().collect();
        let batch = g.batch(&refs, &Device::Cpu).unwrap();
        let longest = set
            .mazes
            .iter()
            .flat_map(|z| z.distance.iter().copied().filter(|&d| d != u32::MAX))
            .max()
            .unwrap() as usize;
        let q = imitation::plan(&g, &batch, &true_table(mechanism), longest + 1).unwrap();
        let (wrong, all) = count_errors(&q, &refs).unwrap();
        assert!(all > 500, "{all} labelled states");
        assert_eq!(wrong, 0, "{mechanism:?}: true kernels, enough steps");
        // Q of the expert's action is the goal reward less a step per move.
        let q: Vec<Vec<Vec<f32>>> = q.to_vec3().unwrap();
        for (bi, z) in set.mazes.iter().enumerate() {
            for (i, &l) in z.label.iter().enumerate() {
                if l >= 0 {
                    let want = 10.0 - 0.5 * z.distance[i] as f32;
                    assert!((q[bi][i][l as usize] - want).abs() < 1e-3);
                }
            }
        }
        // Too few steps leave far states undecided: the planner is K-limited.
        let q = imitation::plan(&g, &batch, &true_table(mechanism), 3).unwrap();
        assert!(count_errors(&q, &refs).unwrap().0 > 0);
    }
}

fn batch_losses(model: ModelKind) -> Vec<f32> {
    let train = mazes(9, 48, 21);
    let valid = mazes(9, 8, 22);
    let mut options = ImitationOptions::new(model);
    options.epochs = 1;
    options.batch = 4;
    options.k = 20;
    options.seed = 5;
    let mut losses = Vec::new();
    let (trained, curve) = imitation::train(&options, &train, &valid, |p| {
        if let ImitationProgress::Batch { loss, .. } = p {
            losses.push(loss);
        }
    })
    .unwrap();
    assert_eq!(curve.len(), 1);
    assert!(curve[0].valid_error.is_finite() && curve[0].mazes_per_s > 0.0);
    assert!(!trained.to_safetensors().unwrap().is_empty());
    losses
}

fn falls(losses: &[f32]) -> bool {
    let n = losses.len();
    let first: f32 = losses[..3].iter().sum::<f32>() / 3.0;
    let last: f32 = losses[n - 3..].iter().sum::<f32>() / 3.0;
    last < first
}

#[test]
fn one_epoch_on_a_few_mazes_lowers_the_loss() {
    for model in [ModelKind::Cin, ModelKind::Vin] {
        let losses = batch_losses(model);
        assert_eq!(losses.len(), 12);
        assert!(losses.iter().all(|l| l.is_finite()));
        assert!(falls(&losses), "{model:?}: {losses:?}");
    }
}

#[test]
fn bad_options_are_an_error() {
    let set = mazes(7, 4, 1);
    let mut options = ImitationOptions::new(ModelKind::Cin);
    options.k = 0;
    assert!(imitation::train(&options, &set, &set, |_| {}).is_err());
    let other = mazes(9, 4, 1);
    let options = ImitationOptions::new(ModelKind::Vin);
    assert!(imitation::train(&options, &set, &other, |_| {}).is_err());
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hexnav-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn the_command_line_trains_scores_and_plots_both_models() {
    let curve = scratch("curve.csv");
    let _ = std::fs::remove_file(&curve);
    let mut weights = Vec::new();
    for model in ["cin", "vin"] {
        let out = scratch(&format!("{model}.safetensors"));
        let o = hexnav(&[
            "-q",
            "train",
            "--env",
            "maze",
            "--end-to-end",
            "--model",
            model,
            "--mazes",
            "12",
            "--valid",
            "4",
            "--size",
            "9",
            "--epochs",
            "2",
            "--k",
            "20",
            "--batch",
            "4",
            "--curve",
            curve.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(j["model"], model);
        assert_eq!(j["epochs"], 2);
        weights.push(out.display().to_string());
    }
    let csv = std::fs::read_to_string(&curve).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 2, "{csv}");
    assert!(csv.starts_with("model,seed,epoch,"));

    // eval scores CIN's module with value iteration and VIN with its recurrence.
    let o = hexnav(&[
        "-q",
        "eval",
        "--weights",
        &weights.join(","),
        "--sizes",
        "9",
        "--n",
        "5",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let rows: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["kernels"], "learned");
    assert_eq!(rows[1]["kernels"], "vin");
    assert!(rows.iter().all(|r| r["states"].as_u64().unwrap() > 0));

    let png = scratch("curves.png");
    let o = hexnav(&[
        "plot-curves",
        curve.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let img = image::open(&png).unwrap();
    assert!(img.width() > 500 && img.height() > 300);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("| cin |") && table.contains("| vin |"),
        "{table}"
    );
}

#[test]
fn learning_curves_runs_every_model_and_seed() {
    let dir = scratch("lc");
    let o = hexnav(&[
        "-q",
        "learning-curves",
        "--seeds",
        "1,2",
        "--mazes",
        "6",
        "--valid",
        "3",
        "--size",
        "7",
        "--epochs",
        "1",
        "--k",
        "10",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(dir.join("curves.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4, "{csv}");
    for run in ["cin-seed1", "cin-seed2", "vin-seed1", "vin-seed2"] {
        assert!(dir.join(format!("{run}.safetensors")).exists(), "{run}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["runs"].as_array().unwrap().len(), 4);
    assert!(summary["models"]["cin_vs_vin"].is_object());
    assert!(dir.join("curves.png").exists());
}

#[test]
fn bad_input_is_a_clear_error() {
    // End to end is for mazes.
    let o = hexnav(&["train", "--env", "terrain", "--end-to-end"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // A malformed curve file.
    let bad = scratch("bad.csv");
    std::fs::write(&bad, "model,seed,epoch,valid_error_pct\ncin,one,1,2\n").unwrap();
    let o = hexnav(&["plot-curves", bad.to_str().unwrap(), "--png", "/dev/null"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad seed"));
    // A VIN weight file cut short.
    let o = hexnav(&[
        "-q",
        "train",
        "--env",
        "maze",
        "--end-to-end",
        "--model",
        "vin",
        "--mazes",
        "2",
        "--valid",
        "1",
        "--size",
        "7",
        "--epochs",
        "1",
        "--k",
        "5",
        "--out",
        scratch("cut.safetensors").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(scratch("cut.safetensors")).unwrap();
    let cut = scratch("cut-short.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = hexnav(&[
        "eval",
        "--weights",
        cut.to_str().unwrap(),
        "--sizes",
        "7",
        "--n",
        "2",
    ]);
    assert!(matches!(o.status.code(), Some(3 | 5)), "{}", text(&o));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
}
