//! `cargo install` gives a `hexnav` that runs its defaults from any
//! directory: the weights and the map travel inside the binary.
//!
//! The install shares this build's target directory and profile (`--debug`),
//! so it links what the test build already compiled.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::text;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn install(into: &Path) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let o = Command::new(cargo)
        .args(["install", "--locked", "--debug", "--offline", "--path"])
        .arg(root())
        .arg("--root")
        .arg(into)
        .arg("--target-dir")
        .arg(target)
        .output()
        .expect("cargo install");
    assert!(o.status.success(), "cargo install: {}", text(&o));
    let bin = into.join("bin").join("hexnav");
    assert!(bin.is_file(), "no {}", bin.display());
    bin
}

#[test]
fn an_installed_hexnav_replays_and_plans_from_outside_the_checkout() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = install(&tmp.path().join("root"));
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let bag = root().join("bags/wall_step");

    let run = |args: &[&str]| {
        Command::new(&bin)
            .args(args)
            .current_dir(&elsewhere)
            .env_remove("CARGO_MANIFEST_DIR")
            .output()
            .expect("run the installed hexnav")
    };
    // The README's main job, with the default (bundled) weights.
    let o = run(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        "out",
        "--deterministic",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(summary["plans"].as_u64().unwrap() > 0, "{summary}");
    assert!(elsewhere.join("out/metadata.yaml").is_file());

    // The same replay by the binary under test writes the same bag.
    let here = tmp.path().join("here");
    let o = common::hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        here.to_str().unwrap(),
        "--deterministic",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let mcap = |dir: &Path| std::fs::read(dir.join("out_0.mcap")).ok();
    let installed = mcap(&elsewhere.join("out")).expect("out/out_0.mcap");
    let tested = std::fs::read(here.join("here_0.mcap")).expect("here/here_0.mcap");
    assert!(
        installed == tested,
        "the installed binary replays differently"
    );

    // `plan` on its bundled map.
    let o = run(&["plan"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));

    // A file of a bundled name in the working directory wins over the
    // built-in copy: terrain weights there do not fit the hexapod.
    let local = elsewhere.join("params");
    std::fs::create_dir_all(&local).unwrap();
    std::fs::copy(
        root().join("params/capability-terrain.safetensors"),
        local.join("capability-hexapod.safetensors"),
    )
    .unwrap();
    let o = run(&["replay", bag.to_str().unwrap(), "--out", "out2"]);
    assert_eq!(o.status.code(), Some(5), "{}", text(&o));
    std::fs::remove_dir_all(&local).unwrap();

    // A weight file that is named but missing is still an error.
    let o = run(&[
        "replay",
        bag.to_str().unwrap(),
        "-p",
        "planner.weights:=nope.safetensors",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
}
