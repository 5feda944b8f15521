//! `hexnav bench-nav` on a small fixed subset of the physics worlds (the
//! CI's): a suite writes its table, JSON and pictures; the same suite run
//! as two shards and merged gives the same runs; bad command lines are
//! refused with a reason.

use std::path::Path;
use std::process::{Command, Output};

fn hexnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hexnav"))
        .args(args)
        .output()
        .expect("run hexnav")
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

const SUITE: &[&str] = &[
    "bench-nav",
    "--families",
    "hills,walls,stairs",
    "--split",
    "validation",
    "--count",
    "1",
    "--time-limit",
    "25",
    "--jobs",
    "2",
    "-q",
];

fn suite(out: &Path, extra: &[&str]) -> Vec<serde_json::Value> {
    let mut args: Vec<&str> = SUITE.to_vec();
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    let o = hexnav(&args);
    assert!(o.status.success(), "{}", text(&o));
    runs(out)
}

fn runs(out: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(out.join("runs.json")).expect("runs.json");
    serde_json::from_str(&text).expect("runs.json is JSON")
}

/// What must agree between two runs of one world (not the wall clock).
fn key(r: &serde_json::Value) -> String {
    let s = &r["summary"];
    format!(
        "{} {} {} {} {} {}",
        s["family"], s["seed"], s["outcome"], s["sim_time_s"], s["walked_m"], r["spl"]
    )
}

#[test]
fn a_suite_writes_its_table_and_pictures_and_shards_merge_to_it() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    let all = suite(&full, &[]);
    assert_eq!(all.len(), 3);
    for r in &all {
        let s = &r["summary"];
        assert!(
            s["seed"].as_u64().unwrap() >= 10_000,
            "a validation seed: {s}"
        );
        assert_eq!(r["split"], "validation");
        let spl = r["spl"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&spl));
        assert_eq!(
            spl > 0.0,
            s["outcome"] == "reached" && !r["l_opt_m"].is_null(),
            "{r}"
        );
        assert!(s["outcome"].is_string(), "every run ended: {s}");
        assert!(s["sim_time_s"].as_f64().unwrap() <= 25.0 + 1e-6);
    }
    let table = std::fs::read_to_string(full.join("table.md")).unwrap();
    for family in ["hills", "walls", "stairs", "all"] {
        assert!(table.contains(&format!("| {family} |")), "{table}");
    }
    assert!(table.contains("validation success [95% CI]"), "{table}");
    assert!(full.join("grid.png").is_file() && full.join("table.json").is_file());
    let failed = all
        .iter()
        .filter(|r| r["summary"]["outcome"] != "reached")
        .count();
    let pictures = std::fs::read_dir(full.join("failures")).unwrap().count();
    assert_eq!(pictures, failed);

    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    let a = suite(&one, &["--shard", "1/2"]);
    let b = suite(&two, &["--shard", "2/2"]);
    assert_eq!(a.len() + b.len(), 3);
    let merged = dir.path().join("merged");
    let o = hexnav(&[
        "bench-nav",
        "-q",
        "--out",
        merged.to_str().unwrap(),
        "--merge",
        one.to_str().unwrap(),
        two.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let compared = dir.path().join("compared");
    let o = hexnav(&[
        "bench-nav",
        "-q",
        "--out",
        compared.to_str().unwrap(),
        "--compare",
        &format!("full={}", full.display()),
        &format!("shard={}", one.display()),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(compared.join("compare.md")).unwrap();
    // Only the shard's worlds are shared, and there the runs are the same.
    assert!(
        md.starts_with(&format!("{} worlds every planner ran.", a.len())),
        "{md}"
    );
    let row = |name: &str| {
        let line = md
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap();
        // Success, SPL, falls, stalls, time to goal (planning time is the
        // machine's).
        line.split(" | ")
            .skip(1)
            .take(5)
            .collect::<Vec<_>>()
            .join(" | ")
    };
    assert_eq!(row("full"), row("shard"), "{md}");
    let merged = runs(&merged);
    let keys = |v: &[serde_json::Value]| v.iter().map(key).collect::<Vec<_>>();
    assert_eq!(keys(&merged), keys(&all));
}

#[test]
fn bad_suites_are_refused_with_a_reason() {
    let missing = [
        "bench-nav",
        "--families",
        "hdl_map",
        "--real-terrain",
        "/nonexistent",
        "--count",
        "1",
        "-q",
    ];
    let o = hexnav(&missing);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    for (args, reason) in [
        (
            &["bench-nav", "--families", "moon"][..],
            "unknown family 'moon'",
        ),
        (
            &["bench-nav", "--split", "test"][..],
            "unknown split 'test'",
        ),
        (&["bench-nav", "--shard", "3/2"][..], "shard 3/2"),
        (
            &["bench-nav", "--compare", "nodir"][..],
            "expected NAME=DIR",
        ),
        (
            &["bench-nav", "--families", "hdl_map"][..],
            "needs --real-terrain",
        ),
    ] {
        let o = hexnav(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(reason),
            "{args:?}: {}",
            text(&o)
        );
    }
}
