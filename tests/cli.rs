//! The command line end to end: results on stdout, clear one-line errors and
//! distinct exit codes on bad input.

use std::path::PathBuf;
use std::process::Output;

use hexnav::core::dijkstra;
use hexnav::core::env::Dynamics;
use hexnav::core::grid::Cell;
use hexnav::formats;

mod common;
use common::hexnav;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixture(name: &str) -> String {
    root()
        .join("tests/fixtures")
        .join(name)
        .display()
        .to_string()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexnav-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "hexnav failed: {}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

fn cells(v: &serde_json::Value) -> Vec<Cell> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|xy| {
            Cell::new(
                xy[1].as_u64().unwrap() as usize,
                xy[0].as_u64().unwrap() as usize,
            )
        })
        .collect()
}

/// The learned hexapod capability places each gait's climb limit to within
/// about a centimetre (its held-out figures are in the weight metadata); on a
/// real map whose heights are continuous, a step that close to a limit can be
/// misjudged. Steps are held to the limit plus this margin.
const LEARNED_LIMIT_MARGIN_M: f32 = 0.01;

#[test]
fn default_plan_is_a_contiguous_near_optimal_hexapod_path_on_the_bundled_map() {
    let png = scratch("plan.png");
    let out = json(&hexnav(&["plan", "--png", png.to_str().unwrap()]));
    let bytes = std::fs::read(root().join("params/maps/hdl_map2.npy")).unwrap();
    let map = formats::npy::height_map(&formats::npy::read_npy(&bytes).unwrap()).unwrap();
    let dynamics = Dynamics::hexapod(0.2, 0.0);
    let path = cells(&out["path"]);
    let actions: Vec<&str> = out["actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert_eq!(path.len(), actions.len() + 1);
    let start = Cell::new(
        out["start"][1].as_u64().unwrap() as usize,
        out["start"][0].as_u64().unwrap() as usize,
    );
    let goal = Cell::new(
        out["goal"][1].as_u64().unwrap() as usize,
        out["goal"][0].as_u64().unwrap() as usize,
    );
    assert_eq!(path[0], start);
    assert_eq!(*path.last().unwrap(), goal);
    // Every step moves as its action says, onto ground, within the gait's limit.
    let mut cost = 0.0f64;
    for (i, name) in actions.iter().enumerate() {
        let a = dynamics
            .actions
            .actions
            .iter()
            .position(|x| x.name == *name)
            .expect("known action");
        let act = &dynamics.actions.actions[a];
        let to = path[i]
            .offset(act.drow, act.dcol, map.rows(), map.cols())
            .expect("stays on the map");
        assert_eq!(to, path[i + 1], "step {i} {name}");
        let dh = (map[to] - map[path[i]]).abs();
        assert!(
            dh <= act.max_climb_m + LEARNED_LIMIT_MARGIN_M,
            "step {i} {name} from {} climbs {dh} m",
            path[i]
        );
        cost += act.cost as f64;
    }
    // Near the optimum of the true dynamics.
    let dist = dijkstra::distances(&map, &dynamics, goal);
    assert!(dist[start].is_finite());
    assert!(
        cost <= dist[start] * 1.05,
        "path cost {cost} vs optimal {}",
        dist[start]
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 1000, "PNG written");
}

#[test]
fn plans_on_a_map_server_occupancy_map_in_metres() {
    let out = json(&hexnav(&[
        "plan",
        "--map",
        &fixture("map_small.yaml"),
        "--metres",
        "--start=-0.88,-0.38",
        "--goal=-0.12,-0.38",
    ]));
    assert_eq!(out["env"], "maze");
    let path = cells(&out["path"]);
    for w in path.windows(2) {
        let (dr, dc) = (w[0].row.abs_diff(w[1].row), w[0].col.abs_diff(w[1].col));
        assert!(
            dr <= 1 && dc <= 1 && dr + dc > 0,
            "contiguous 8-connected path"
        );
    }
    assert_eq!(out["goal"], serde_json::json!([17, 2]));
}

#[test]
fn bad_input_gives_one_line_errors_and_distinct_exit_codes() {
    let garbage = scratch("garbage.npy");
    std::fs::write(
        &garbage,
        b"\x93NUMPY\x01\x00{'descr': '<f4', 'fortran_order': False, 'shape': (3, 3, 3), }",
    )
    .unwrap();
    let wrong_rank = scratch("rank3.npy");
    std::fs::write(
        &wrong_rank,
        formats::npy::write_npy_f32(&[2, 2, 2], &[0.0; 8]),
    )
    .unwrap();
    let terrain_weights = root().join("params/capability-terrain.safetensors");
    let cases: Vec<(Vec<String>, i32, &str)> = vec![
        (
            vec![
                "plan".into(),
                "--map".into(),
                "/nonexistent/map.npy".into(),
                "--start".into(),
                "0,0".into(),
                "--goal".into(),
                "1,1".into(),
            ],
            3,
            "reading",
        ),
        (
            vec![
                "plan".into(),
                "--map".into(),
                garbage.display().to_string(),
                "--start".into(),
                "0,0".into(),
                "--goal".into(),
                "1,1".into(),
            ],
            3,
            "npy",
        ),
        (
            vec![
                "plan".into(),
                "--map".into(),
                wrong_rank.display().to_string(),
                "--start".into(),
                "0,0".into(),
                "--goal".into(),
                "1,1".into(),
            ],
            3,
            "dimension",
        ),
        (
            vec!["plan".into(), "--start".into(), "0,0".into()],
            4,
            "occupied",
        ),
        (
            vec!["plan".into(), "--goal".into(), "1000,3".into()],
            4,
            "outside",
        ),
        (
            vec!["plan".into(), "--start".into(), "one,two".into()],
            2,
            "--start must be x,y",
        ),
        (vec!["plan".into(), "--start=-3,4".into()], 4, "outside"),
        (
            vec!["plan".into(), "--start".into(), "1.5,4".into()],
            2,
            "whole numbers",
        ),
        (
            vec!["plan".into(), "--max-climb".into(), "nan".into()],
            2,
            "--max-climb",
        ),
        (
            vec![
                "plan".into(),
                "--map".into(),
                fixture("map_small.yaml"),
                "--start".into(),
                "2,2".into(),
                "--goal".into(),
                "15,3".into(),
            ],
            4,
            "occupied",
        ),
        (
            vec![
                "plan".into(),
                "--weights".into(),
                terrain_weights.display().to_string(),
            ],
            5,
            "trained for environment",
        ),
        (
            vec![
                "eval".into(),
                "--dataset".into(),
                fixture("gppn_news_8.npz"),
                "--mechanism".into(),
                "moore".into(),
            ],
            3,
            "actions",
        ),
        (
            vec!["eval".into(), "--dataset".into(), fixture("map_small.pgm")],
            3,
            "zip",
        ),
        (
            vec![
                "eval".into(),
                "--sizes".into(),
                "2".into(),
                "--n".into(),
                "1".into(),
            ],
            2,
            "--sizes",
        ),
        (vec!["eval".into(), "--n".into(), "0".into()], 2, "--n"),
        // Waits and rates a Duration cannot hold are refused, not panics.
        (
            vec!["run".into(), "--duration".into(), "1e20".into()],
            2,
            "--duration",
        ),
        (
            vec!["play".into(), "x".into(), "--rate".into(), "1e-300".into()],
            2,
            "--rate",
        ),
        (
            vec!["play".into(), "x".into(), "--delay".into(), "inf".into()],
            2,
            "--delay",
        ),
        (
            vec!["eval".into(), "--bogus".into()],
            2,
            "unexpected argument",
        ),
    ];
    for (args, code, needle) in cases {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = hexnav(&refs);
        let err = stderr(&o);
        assert_eq!(
            o.status.code(),
            Some(code),
            "{args:?}: exit code; stderr: {err}"
        );
        assert!(
            err.to_lowercase().contains(&needle.to_lowercase()),
            "{args:?}: stderr {err:?} lacks {needle:?}"
        );
        if code != 2 {
            assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
            assert!(!err.contains("panicked"), "{args:?}: {err}");
        }
    }
}

#[test]
fn no_path_is_reported_as_a_planning_failure() {
    // Two rooms with no door.
    let map = scratch("rooms.npy");
    let mut h = vec![0.0f32; 5 * 7];
    for r in 0..5 {
        h[r * 7 + 3] = f32::NAN;
    }
    std::fs::write(&map, formats::npy::write_npy_f32(&[5, 7], &h)).unwrap();
    let o = hexnav(&[
        "plan",
        "--map",
        map.to_str().unwrap(),
        "--start",
        "0,0",
        "--goal",
        "6,4",
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(stderr(&o).contains("no path"), "{}", stderr(&o));
}

#[test]
fn eval_prints_json_lines_with_the_documented_keys() {
    let o = hexnav(&[
        "eval",
        "--env",
        "maze",
        "--mechanism",
        "moore",
        "--sizes",
        "8,15",
        "--n",
        "40",
        "--seed",
        "3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    assert_eq!(lines.len(), 2);
    for (line, m) in lines.iter().zip([8, 15]) {
        for key in [
            "env",
            "mechanism",
            "size",
            "n",
            "pct_opt",
            "pct_suc",
            "plan_ms_median",
        ] {
            assert!(line.get(key).is_some(), "missing {key}: {line}");
        }
        assert_eq!(line["size"], m);
        assert_eq!(line["n"], 40);
        assert_eq!(line["mechanism"], "moore");
        assert!(line["pct_opt"].as_f64().unwrap() >= 99.0, "{line}");
    }
}

#[test]
fn eval_reads_gppn_and_terrain_datasets_and_writes_policies() {
    let policies = scratch("policies.npy");
    let o = hexnav(&[
        "eval",
        "--dataset",
        &fixture("gppn_news_8.npz"),
        "--mechanism",
        "news",
        "--json",
        "--policies-out",
        policies.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let row: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(row["n"], 3);
    assert_eq!(row["size"], 8);
    assert_eq!(row["pct_opt"], 100.0);
    let arr = formats::npy::read_npy(&std::fs::read(&policies).unwrap()).unwrap();
    assert_eq!(arr.shape, vec![3, 8, 8]);
    assert!(matches!(arr.data, formats::npy::NpyData::I8(_)));
    // The policies agree with GPPN's optimal actions wherever the map says one.
    let data =
        formats::gppn::parse_gppn_npz(&std::fs::read(fixture("gppn_news_8.npz")).unwrap()).unwrap();
    let formats::npy::NpyData::I8(p) = &arr.data else {
        unreachable!()
    };
    let dynamics = Dynamics::maze(hexnav::core::actions::Mechanism::News);
    let mut checked = 0;
    for n in 0..3 {
        let heights = hexnav::core::env::maze::occupancy_to_heights(&data.test.mazes[n]);
        let goal = data.test.goals[n];
        let dist = dijkstra::distances(&heights, &dynamics, goal);
        for r in 0..8 {
            for c in 0..8 {
                let cell = Cell::new(r, c);
                if cell == goal || !dist[cell].is_finite() {
                    continue;
                }
                // Our action is optimal, and GPPN's label is one of the optimal ones.
                let ours = p[n * 64 + r * 8 + c];
                let optimal = dijkstra::optimal_actions(&heights, &dynamics, &dist, cell);
                assert!(
                    optimal.contains(&(ours as usize)),
                    "maze {n} {cell}: {ours} not in {optimal:?}"
                );
                let theirs = data
                    .test
                    .optimal_action(n, cell)
                    .expect("GPPN labels every cell");
                assert!(
                    optimal.contains(&theirs),
                    "maze {n} {cell}: GPPN label {theirs} not in {optimal:?}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 20);

    let o = hexnav(&[
        "eval",
        "--env",
        "terrain",
        "--dataset",
        &fixture("terrain_8.npz"),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let row: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(row["env"], "terrain");
    assert_eq!(row["n"], 3);
}

/// Every exit code `hexnav --help` lists, each reached by a run that fails
/// (or not) in that way; the table in the help and the cases must agree.
#[test]
fn every_exit_code_in_the_help_is_reached_by_its_kind_of_failure() {
    let help = hexnav(&["--help"]);
    let text = String::from_utf8_lossy(&help.stdout).replace('\n', " ");
    let listed = text
        .split("Exit codes:")
        .nth(1)
        .unwrap_or_else(|| panic!("--help lists no exit codes: {text}"));
    let codes: Vec<i32> = listed
        .split(';')
        .map(|row| {
            let code = row.split_whitespace().next().unwrap_or_default();
            code.parse()
                .unwrap_or_else(|_| panic!("row {row:?} does not start with a code: {listed}"))
        })
        .collect();
    assert_eq!(codes, vec![0, 1, 2, 3, 4, 5], "{listed}");

    let out_dir = scratch("exit-codes");
    let _ = std::fs::remove_dir_all(&out_dir);
    let terrain_weights = root().join("params/capability-terrain.safetensors");
    let unwritable = "/proc/hexnav-cannot-write-here/bag";
    let cases: Vec<(i32, Vec<String>)> = vec![
        (0, vec!["demo-bag".into(), out_dir.display().to_string()]),
        (1, vec!["demo-bag".into(), unwritable.into()]),
        (2, vec!["plan".into(), "--start".into(), "one,two".into()]),
        (
            3,
            vec![
                "plan".into(),
                "--map".into(),
                "/nonexistent/map.npy".into(),
                "--start".into(),
                "0,0".into(),
                "--goal".into(),
                "1,1".into(),
            ],
        ),
        (4, vec!["plan".into(), "--start".into(), "0,0".into()]),
        (
            5,
            vec![
                "plan".into(),
                "--weights".into(),
                terrain_weights.display().to_string(),
            ],
        ),
    ];
    for code in &codes {
        let (_, args) = cases
            .iter()
            .find(|(c, _)| c == code)
            .unwrap_or_else(|| panic!("no case reaches exit {code}"));
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = hexnav(&refs);
        assert_eq!(o.status.code(), Some(*code), "{args:?}: {}", stderr(&o));
        if *code != 0 {
            assert!(!stderr(&o).contains("panicked"), "{args:?}: {}", stderr(&o));
        }
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}
