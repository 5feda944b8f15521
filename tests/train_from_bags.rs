//! `hexnav train --env hexapod --from-bags`: a simulated walk is cut into
//! transitions (commanded action, true outcome) and learnt with the grid
//! model's; bad uses are refused clearly.

use std::path::{Path, PathBuf};

use hexnav::core::capability::CapabilityModel;

mod common;
use common::{hexnav, text};

fn record(dir: &Path, world: &str, seconds: &str) -> PathBuf {
    let out = dir.join(world);
    let o = hexnav(&[
        "sim",
        "--world",
        world,
        "--time-limit",
        seconds,
        "--no-clouds",
        "--png",
        "none",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.code().is_some_and(|c| c == 0 || c == 4),
        "{}",
        text(&o)
    );
    out
}

#[test]
fn a_simulated_walk_trains_the_capability_module() {
    let dir = tempfile::tempdir().unwrap();
    let stairs = record(dir.path(), "stairs", "20");
    let uneven = record(dir.path(), "uneven", "20");
    let weights = dir.path().join("walks.safetensors");
    let o = hexnav(&[
        "train",
        "--env",
        "hexapod",
        "--steps",
        "60",
        "--maps",
        "40",
        "--batch",
        "256",
        "-q",
        "--from-bags",
        stairs.to_str().unwrap(),
        uneven.to_str().unwrap(),
        "--out",
        weights.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
    let rec = &summary["recorded"];
    let t = &rec["transitions"];
    let moved = t["moved"].as_u64().unwrap();
    let stayed = t["stayed"].as_u64().unwrap();
    let other = t["other"].as_u64().unwrap();
    // Walking the stairs and the stones for 20 s each is dozens of steps,
    // most made as commanded; the stones stall some.
    assert!(moved >= 20, "{summary}");
    assert!(moved > 4 * other, "{summary}");
    assert!(stayed >= 1, "{summary}");
    let kept = rec["train"].as_u64().unwrap() + rec["heldout"].as_u64().unwrap();
    assert_eq!(kept, moved + stayed + other, "{summary}");
    let acc = rec["heldout_accuracy"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&acc), "{summary}");

    // Same weight format, with what it learnt from recorded.
    let model = CapabilityModel::from_safetensors(&std::fs::read(&weights).unwrap()).unwrap();
    assert_eq!(model.meta.environment, "hexapod");
    let training: std::collections::HashMap<_, _> = model.meta.training.iter().cloned().collect();
    assert_eq!(
        training["recorded_samples"],
        rec["train"].as_u64().unwrap().to_string()
    );
    assert!(training["method"].contains("recorded walks"));
}

#[test]
fn bad_recorded_training_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Not the hexapod.
    let o = hexnav(&["train", "--env", "maze", "--from-bags", "bags/wall_step"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("--from-bags needs --env hexapod"),
        "{}",
        text(&o)
    );
    // No such bag.
    let missing = dir.path().join("nope");
    let o = hexnav(&[
        "train",
        "--env",
        "hexapod",
        "--from-bags",
        missing.to_str().unwrap(),
        "--out",
        dir.path().join("w.safetensors").to_str().unwrap(),
    ]);
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("reading the recorded walks"),
        "{}",
        text(&o)
    );
    assert!(!text(&o).contains("panicked"), "{}", text(&o));
    // A bag without hexnav's outputs: the input-only demo bag.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let o = hexnav(&[
        "train",
        "--env",
        "hexapod",
        "--from-bags",
        root.join("bags/wall_step").to_str().unwrap(),
        "--out",
        dir.path().join("w.safetensors").to_str().unwrap(),
    ]);
    assert!(!o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("no usable steps"), "{}", text(&o));
    assert!(!dir.path().join("w.safetensors").exists());
    // A bad share.
    let o = hexnav(&[
        "train",
        "--env",
        "hexapod",
        "--recorded-share",
        "1.5",
        "--from-bags",
        "x",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // Continuous heights are the terrain's, and supervised training's.
    for args in [
        &["train", "--env", "hexapod", "--continuous"][..],
        &["train", "--env", "maze", "--end-to-end", "--continuous"][..],
    ] {
        let o = hexnav(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains("--continuous is for"), "{}", text(&o));
    }
}
