//! Golden outputs: what hexnav produces on fixed inputs, held message for
//! message so that a restructuring (or any other change meant to keep
//! behaviour) shows every drift.
//!
//! - `replay`: `hexnav replay --deterministic` over every bag in `bags/`;
//! - `sim`: `hexnav sim` for every world with seeds 0-2 (bag and summary;
//!   the clouds are left out of the bag: hundreds of MB a run, and what
//!   the Navigator made of them is in its outputs);
//! - `eval`: `hexnav eval --json` on mazes (both action sets) and terrain
//!   at m = 15.
//!
//! Each output bag is read with the `mcap` crate (not hexnav's reader) and
//! summarised per topic: its schema, its message count and a SHA-256 over
//! every message's log time, publish time, sequence and data, in order. The
//! bytes of each written file are held too (`file` lines). A change of
//! chunk layout alone (another writer, another compression) changes only
//! `file` lines; every other line is behaviour.
//!
//! The figures live in `tests/golden/*.txt`. `HEXNAV_BLESS=1 cargo test
//! --test golden` rewrites them from the current build: do that only for a
//! change meant to alter behaviour, and say so in its commit.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

mod common;
use common::{hexnav, text};

/// Every world `hexnav sim` knows.
const WORLDS: [&str; 7] = hexnav::sim::world::WORLD_NAMES;
const SEEDS: [u64; 3] = [0, 1, 2];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(what: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexnav-golden-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// The golden lines of one written bag folder: its files' bytes and its
/// messages topic by topic.
fn bag_lines(label: &str, dir: &Path) -> String {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let mut out = String::new();
    for file in &files {
        let name = file.file_name().unwrap().to_string_lossy();
        let bytes = std::fs::read(file).unwrap();
        writeln!(out, "{label} file {name} {}", hex(&Sha256::digest(&bytes))).unwrap();
    }
    // topic -> (schema, encoding, count, hasher)
    let mut topics: BTreeMap<String, (String, usize, Sha256)> = BTreeMap::new();
    for file in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "mcap"))
    {
        let bytes = std::fs::read(file).unwrap();
        let stream =
            mcap::MessageStream::new(&bytes).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        for message in stream {
            let m = message.unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            let schema = m
                .channel
                .schema
                .as_ref()
                .map(|s| format!("{}/{}", s.encoding, s.name))
                .unwrap_or_default();
            let entry = topics.entry(m.channel.topic.clone()).or_insert_with(|| {
                (
                    format!("{schema} {}", m.channel.message_encoding),
                    0,
                    Sha256::new(),
                )
            });
            entry.1 += 1;
            entry.2.update(m.log_time.to_le_bytes());
            entry.2.update(m.publish_time.to_le_bytes());
            entry.2.update(m.sequence.to_le_bytes());
            entry.2.update((m.data.len() as u64).to_le_bytes());
            entry.2.update(&m.data);
        }
    }
    for (topic, (schema, count, hasher)) in topics {
        writeln!(
            out,
            "{label} topic {topic} {schema} {count} {}",
            hex(&hasher.finalize())
        )
        .unwrap();
    }
    out
}

/// A JSON summary without the fields that measure the machine (wall
/// times, planning times, speeds), keys in order.
fn stable_json(line: &str) -> String {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                map.retain(|k, _| {
                    !(k.ends_with("_ms")
                        || k.contains("_ms_")
                        || k.contains("wall")
                        || k.contains("real_time")
                        || k.ends_with("_seconds") && k != "bag_seconds"
                        || k == "out"
                        || k == "bag"
                        || k == "png")
                });
                map.values_mut().for_each(strip);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value =
        serde_json::from_str(line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"));
    strip(&mut v);
    serde_json::to_string(&v).unwrap()
}

/// Compares `got` with `tests/golden/<name>.txt`, or rewrites it when
/// `HEXNAV_BLESS` is set.
fn check(name: &str, got: &str) {
    let path = root().join("tests/golden").join(format!("{name}.txt"));
    if std::env::var_os("HEXNAV_BLESS").is_some() {
        std::fs::write(&path, got).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (HEXNAV_BLESS=1 writes it)", path.display()));
    let want_lines: Vec<&str> = want.lines().collect();
    let got_lines: Vec<&str> = got.lines().collect();
    let mut diff = String::new();
    for line in &want_lines {
        if !got_lines.contains(line) {
            writeln!(diff, "- {line}").unwrap();
        }
    }
    for line in &got_lines {
        if !want_lines.contains(line) {
            writeln!(diff, "+ {line}").unwrap();
        }
    }
    if diff.is_empty() && want_lines != got_lines {
        writeln!(diff, "the same lines in another order or number").unwrap();
    }
    assert!(
        diff.is_empty(),
        "{name}: the outputs drifted from {} (- golden, + now):\n{diff}",
        path.display()
    );
}

#[test]
fn replay_outputs_match_the_golden_ones() {
    let dir = scratch("replay");
    let mut bags: Vec<PathBuf> = std::fs::read_dir(root().join("bags"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("metadata.yaml").exists())
        .collect();
    bags.sort();
    assert!(bags.len() >= 8, "bags/ lost its recordings: {bags:?}");
    let mut got = String::new();
    for bag in &bags {
        let name = bag.file_name().unwrap().to_string_lossy().into_owned();
        let out = dir.join(&name);
        let mut args = vec![
            "replay".to_string(),
            bag.to_string_lossy().into_owned(),
            "--out".into(),
            out.to_string_lossy().into_owned(),
            "--deterministic".into(),
            "--json".into(),
        ];
        // The scenario bags' robot is the physics world's.
        if name.starts_with("sim_") {
            args.extend(["-p".into(), common::physics_base_height()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = hexnav(&args);
        assert_eq!(o.status.code(), Some(0), "replay {name}: {}", text(&o));
        let summary = String::from_utf8_lossy(&o.stdout);
        writeln!(got, "replay {name} summary {}", stable_json(summary.trim())).unwrap();
        got.push_str(&bag_lines(&format!("replay {name}"), &out));
    }
    let _ = std::fs::remove_dir_all(&dir);
    check("replay", &got);
}

#[test]
fn sim_outputs_match_the_golden_ones() {
    let dir = scratch("sim");
    let pcd = root().join("../shared/data/hdl_localization_map2.pcd");
    let mut got = String::new();
    for world in WORLDS {
        for seed in SEEDS {
            let label = format!("sim {world} {seed}");
            let out = dir.join(format!("{world}-{seed}"));
            let seed_text = seed.to_string();
            let mut args = vec![
                "sim",
                "--world",
                world,
                "--seed",
                &seed_text,
                "--out",
                out.to_str().unwrap(),
                "--png",
                "none",
                "--no-clouds",
                "--json",
            ];
            if world == "real_map" {
                args.extend(["--map", pcd.to_str().unwrap()]);
            }
            let o = hexnav(&args);
            assert!(
                matches!(o.status.code(), Some(0 | 4)),
                "{label}: {}",
                text(&o)
            );
            let summary = String::from_utf8_lossy(&o.stdout);
            writeln!(
                got,
                "{label} exit {:?} summary {}",
                o.status.code(),
                stable_json(summary.trim())
            )
            .unwrap();
            got.push_str(&bag_lines(&label, &out));
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    check("sim", &got);
}

#[test]
fn eval_outputs_match_the_golden_ones() {
    let mut got = String::new();
    for (env, mechanism) in [("maze", "news"), ("maze", "moore"), ("terrain", "moore")] {
        let o = hexnav(&[
            "eval",
            "--env",
            env,
            "--mechanism",
            mechanism,
            "--sizes",
            "15",
            "--json",
        ]);
        assert_eq!(o.status.code(), Some(0), "eval {env}: {}", text(&o));
        let stdout = String::from_utf8_lossy(&o.stdout);
        let lines: Vec<&str> = stdout.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(
            !lines.is_empty(),
            "eval {env} printed nothing: {}",
            text(&o)
        );
        for line in lines {
            writeln!(got, "eval {env} {mechanism} 15 {}", stable_json(line)).unwrap();
        }
    }
    check("eval", &got);
}
