//! `hexnav explore`: exploration walks in the physics world. A walk's bag
//! holds one perceived map and one one-cell plan per step, and `hexnav
//! train --from-bags` cuts it into transitions; bad arguments are clear
//! errors.

use std::path::{Path, PathBuf};

use hexnav::bag::BagReader;
use hexnav::core::actions::HEXAPOD_DIRECTIONS;
use hexnav::msgs::decode;
use hexnav::msgs::hexnav_msgs::GaitPlan;

mod common;
use common::{hexnav, text};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexnav-explore-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn plans(bag: &Path) -> Vec<GaitPlan> {
    let reader = BagReader::open(bag).unwrap();
    let mut out = Vec::new();
    for m in reader.messages().unwrap() {
        if m.topic.name == "/hexnav/gait_plan" {
            out.push(decode::<GaitPlan>(&m.data).unwrap());
        }
    }
    out
}

/// `hexnav train --env hexapod` on a walk (a few steps only), scored on
/// `heldout` walks if given; its JSON report.
fn train(bag: &Path, heldout: Option<&Path>, weights: &Path) -> serde_json::Value {
    let mut args = vec![
        "train",
        "--env",
        "hexapod",
        "--from-bags",
        bag.to_str().unwrap(),
        "--cycle-s",
        "1.1",
        "--steps",
        "5",
        "--maps",
        "5",
        "--out",
        weights.to_str().unwrap(),
    ];
    if let Some(h) = heldout {
        args.extend(["--heldout-bags", h.to_str().unwrap()]);
    }
    let o = hexnav(&args);
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn a_walk_is_one_cell_steps_that_train_cuts_into_transitions() {
    let dir = scratch("walk");
    let o = hexnav(&[
        "explore",
        "--families",
        "hills",
        "--count",
        "1",
        "--duration",
        "20",
        "--jobs",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let walks: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("walks.json")).unwrap()).unwrap();
    let walk = &walks[0];
    let steps = walk["explorer"]["steps"].as_u64().unwrap() as usize;
    assert!(steps >= 5, "{walk}");
    let bag = dir.join("hills_0");
    let reader = BagReader::open(&bag).unwrap();
    let count = |t: &str| reader.topic(t).and_then(|t| t.message_count).unwrap_or(0);
    assert_eq!(count("/hexnav/height_map") as usize, steps);
    assert_eq!(count("/hexnav/gait_plan") as usize, steps);
    assert!(count("/joint_states") > 0 && count("/odom") > 0);
    assert_eq!(count("/points"), 0, "clouds are left out by default");
    for p in plans(&bag) {
        // One command from the robot's cell to a neighbour, in its direction.
        assert_eq!((p.commands.len(), p.poses.len()), (1, 2), "{p:?}");
        let c = &p.commands[0];
        let (a, b) = (&p.poses[0].position, &p.poses[1].position);
        let (dx, dy) = HEXAPOD_DIRECTIONS[c.direction as usize];
        let step = ((b.x - a.x) / 0.2, (b.y - a.y) / 0.2);
        assert!(
            (step.0 - dx as f64).abs() < 1e-6 && (step.1 - dy as f64).abs() < 1e-6,
            "{step:?} for direction {}",
            c.direction
        );
        assert!(c.gait < 3 && c.distance_m > 0.0);
    }
    // The walk as training data.
    let weights = dir.join("w.safetensors");
    let report = train(&bag, None, &weights);
    let t = &report["recorded"]["transitions"];
    let kept = ["moved", "stayed", "other"]
        .iter()
        .map(|k| t[k].as_u64().unwrap())
        .sum::<u64>() as usize;
    assert!(
        kept * 2 >= steps,
        "{kept} transitions of {steps} steps: {t}"
    );
    // Every transition in the table by gait and height change, once.
    let rows = report["recorded"]["by_climb"].as_array().unwrap();
    let tabled: u64 = rows.iter().map(|r| r["n"].as_u64().unwrap()).sum();
    assert_eq!(tabled, kept as u64, "{rows:?}");
    for r in rows {
        let shares = ["moved", "stayed", "other"].map(|k| r[k].as_f64().unwrap());
        assert!((shares.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{r}");
    }

    // Scored on whole walks of other worlds (here the same walk): every
    // transition, by how it ended, for the model, the bundled weights and
    // the exact rule.
    let report = train(&bag, Some(&bag), &weights);
    let r = &report["recorded"];
    assert_eq!(r["heldout"].as_u64(), Some(kept as u64), "{r}");
    for who in [
        "heldout_score",
        "compare_heldout_score",
        "rule_heldout_score",
    ] {
        let s = &r[who];
        let n = |k: &str| s[k]["n"].as_u64().unwrap();
        assert_eq!(n("all"), kept as u64, "{who}: {s}");
        assert_eq!(
            n("moved") + n("stayed") + n("other"),
            n("all"),
            "{who}: {s}"
        );
        let acc = s["all"]["accuracy"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&acc), "{who}: {s}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_explore_arguments_are_clear_errors() {
    let dir = scratch("bad");
    for (args, says) in [
        (vec!["--toward-goal", "2"], "--toward-goal"),
        (vec!["--duration", "0"], "--duration"),
        (vec!["--families", "moon"], "unknown family"),
        (vec!["--families", "hdl_map"], "--real-terrain"),
    ] {
        let mut all = vec!["explore", "--out", dir.to_str().unwrap()];
        all.extend(args.iter().copied());
        let o = hexnav(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(says),
            "{args:?}: {}",
            text(&o)
        );
    }
}
