use std::collections::BTreeSet;
use std::sync::OnceLock;

use super::*;

const SEEDS: std::ops::Range<u64> = 0..20;

/// Every family's scenes for [`SEEDS`], drawn once for all the tests.
fn all() -> &'static [Scene] {
    static SCENES: OnceLock<Vec<Scene>> = OnceLock::new();
    SCENES.get_or_init(|| {
        let mut out = Vec::new();
        let mut failed = Vec::new();
        for family in Family::ALL {
            for seed in SEEDS {
                match Scene::generate(family, seed) {
                    Ok(s) => out.push(s),
                    Err(e) => failed.push(format!("{family} {seed}: {e}")),
                }
            }
        }
        assert!(failed.is_empty(), "{failed:#?}");
        out
    })
}

fn of(family: Family) -> impl Iterator<Item = &'static Scene> {
    all().iter().filter(move |s| s.family == family)
}

/// The largest height difference of the ground within `r` of `p`.
fn relief(g: &Ground, p: [f64; 2], r: f64) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in -10..=10 {
        for j in -10..=10 {
            let (dx, dy) = (r * i as f64 / 10.0, r * j as f64 / 10.0);
            if dx.hypot(dy) > r {
                continue;
            }
            let h = g.height_at(p[0] + dx, p[1] + dy).expect("on the field");
            lo = lo.min(h);
            hi = hi.max(h);
        }
    }
    hi - lo
}

fn off_grid(v: f64, cell: f64) -> bool {
    let k = v / cell;
    (k - k.round()).abs() * cell > 1e-6
}

#[test]
fn every_family_draws_a_good_layout_first_time_for_seeds_0_to_20() {
    // The retry in `generate` is a safety net, not the design: the first
    // draw of every (family, seed) here passes the route check.
    for family in Family::ALL {
        for seed in SEEDS {
            let first = Scene::attempt(family, seed, 0);
            assert!(first.is_ok(), "{family} {seed}: {}", first.unwrap_err());
        }
    }
    assert_eq!(all().len(), Family::ALL.len() * SEEDS.count());
}

#[test]
fn scenes_are_deterministic_per_family_and_seed() {
    for s in all().iter().filter(|s| s.seed % 5 == 0) {
        assert_eq!(&Scene::generate(s.family, s.seed).unwrap(), s, "{}", s.name);
    }
    // A family's stream is its own: the same seed is another world.
    let a = Scene::generate(Family::Rubble, 3).unwrap();
    let b = Scene::generate(Family::Steps, 3).unwrap();
    assert_ne!(a.ground.field, b.ground.field);
}

#[test]
fn each_seed_is_a_new_layout() {
    for family in Family::ALL {
        let scenes: Vec<&Scene> = of(family).collect();
        let descriptions: BTreeSet<&str> = scenes.iter().map(|s| s.description.as_str()).collect();
        assert_eq!(
            descriptions.len(),
            scenes.len(),
            "{family}: {descriptions:#?}"
        );
        // Not only noise: the boxes (walls, stones, treads) differ in size.
        let sizes: BTreeSet<Vec<i64>> = scenes
            .iter()
            .map(|s| {
                let mut v: Vec<i64> = s
                    .ground
                    .blocks
                    .iter()
                    .flat_map(|b| {
                        b.half_extents_m[..2]
                            .iter()
                            .map(|h| (h * 100.0).round() as i64)
                    })
                    .collect();
                v.sort();
                v
            })
            .collect();
        assert_eq!(sizes.len(), scenes.len(), "{family}");
        for pair in scenes.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let moved = (a.start[0] - b.start[0]).hypot(a.start[1] - b.start[1]);
            assert!(moved > 0.05, "{} and {}: the same start", a.name, b.name);
        }
    }
}

#[test]
fn start_and_goal_are_inside_the_walls_on_gentle_ground() {
    for s in all() {
        let g = &s.ground;
        for (what, p) in [("start", [s.start[0], s.start[1]]), ("goal", s.goal)] {
            let r = relief(g, p, 0.45);
            assert!(
                r <= 0.06,
                "{} {what}: {r:.3} m of relief within 0.45 m",
                s.name
            );
            // Every way out meets a wall: a rise of a metre or more.
            for k in 0..24 {
                let a = k as f64 * std::f64::consts::TAU / 24.0;
                let along = |d: f64| g.height_at(p[0] + d * a.cos(), p[1] + d * a.sin());
                let walled = (1..2000).any(|i| {
                    let (d0, d1) = ((i - 1) as f64 * 0.02, i as f64 * 0.02);
                    matches!((along(d0), along(d1)), (Some(h0), Some(h1)) if h1 - h0 >= 1.0)
                });
                assert!(walled, "{} {what}: no wall towards {a:.2} rad", s.name);
            }
        }
        let d = s.straight_distance();
        assert!((4.0..=12.0).contains(&d), "{}: {d:.2} m apart", s.name);
        let route = s
            .route_length()
            .unwrap_or_else(|e| panic!("{}: {e}", s.name));
        assert!(
            route >= d - 0.1,
            "{}: route {route} shorter than {d}",
            s.name
        );
    }
}

#[test]
fn fields_are_fine_bounded_and_their_origins_off_the_planning_grid() {
    let mut on_grid = 0;
    for s in all() {
        let f = &s.ground.field;
        assert_eq!(f.spacing(), FIELD_SPACING_M);
        assert!(
            f.rows() <= 400 && f.cols() <= 400,
            "{}: {} x {}",
            s.name,
            f.cols(),
            f.rows()
        );
        let [x0, y0, x1, y1] = f.bounds();
        assert!((x1 - x0).max(y1 - y0) >= 6.0, "{}: a small world", s.name);
        for v in [x0, y0] {
            assert!(
                off_grid(v, 0.2) && off_grid(v, FIELD_SPACING_M),
                "{}: origin {v}",
                s.name
            );
        }
        for b in &s.ground.blocks {
            if !off_grid(b.center_m[0], 0.2) && !off_grid(b.center_m[1], 0.2) {
                on_grid += 1;
            }
            assert!(
                off_grid(b.yaw_rad, std::f64::consts::FRAC_PI_2),
                "{}: {b:?}",
                s.name
            );
        }
        for v in [s.start[0], s.start[1], s.goal[0], s.goal[1]] {
            assert!(off_grid(v, 0.2), "{}: {v}", s.name);
        }
    }
    assert_eq!(on_grid, 0, "boxes centred on the 0.2 m grid");
}

#[test]
fn heights_are_not_whole_centimetres() {
    for s in all() {
        let whole = |h: f64| (h * 100.0 - (h * 100.0).round()).abs() < 1e-4;
        let hs = s.ground.field.heights();
        let n = hs.iter().filter(|&&h| whole(h as f64)).count();
        assert!(n * 50 < hs.len(), "{}: {n} of {} samples", s.name, hs.len());
        let tops: Vec<f64> = s
            .ground
            .blocks
            .iter()
            .map(|b| b.center_m[2] + b.half_extents_m[2])
            .collect();
        let n = tops.iter().filter(|&&h| whole(h)).count();
        assert!(
            n * 10 <= tops.len(),
            "{}: {n} of {} box tops",
            s.name,
            tops.len()
        );
    }
}

/// The risers met walking straight from the start to the goal.
fn risers(s: &Scene) -> Vec<f64> {
    let g = &s.ground;
    let ([x0, y0], [x1, y1]) = ([s.start[0], s.start[1]], s.goal);
    let n = (s.straight_distance() / 0.005) as usize;
    let hs: Vec<f64> = (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            g.height_at(x0 + t * (x1 - x0), y0 + t * (y1 - y0)).unwrap()
        })
        .collect();
    hs.windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| d.abs() > 0.04)
        .collect()
}

#[test]
fn stairs_risers_are_0_08_to_0_28_and_differ_per_seed() {
    let mut seen = BTreeSet::new();
    let mut downs = 0;
    for s in of(Family::Stairs) {
        let r = risers(s);
        let ups = r.iter().filter(|d| **d > 0.0).count();
        assert!((3..=6).contains(&ups), "{}: {r:?}", s.name);
        for d in &r {
            assert!(
                (0.074..=0.286).contains(&d.abs()),
                "{}: riser {d:.3} in {r:?}",
                s.name
            );
        }
        downs += usize::from(r.iter().any(|d| *d < 0.0));
        let key: Vec<i64> = r.iter().map(|d| (d * 1000.0).round() as i64).collect();
        assert!(
            seen.insert(key),
            "{}: the same risers as another seed",
            s.name
        );
    }
    assert!(
        (4..=16).contains(&downs),
        "{downs} of 20 flights go down again"
    );
}

/// The steepest planar face of the field [deg]: samples whose height runs
/// straight over two samples either way along both axes.
fn steepest_plane(f: &crate::ground::HeightField) -> f64 {
    let mut worst = 0.0f64;
    let s = f.spacing();
    for r in 2..f.rows() - 2 {
        for c in 2..f.cols() - 2 {
            let h = |dr: isize, dc: isize| {
                f.sample((r as isize + dr) as usize, (c as isize + dc) as usize) as f64
            };
            let straight = |a: f64, b: f64, m: f64, x: f64, y: f64| {
                (a - 2.0 * m + b).abs() < 0.002 && (x - 2.0 * m + y).abs() < 0.002
            };
            let m = h(0, 0);
            if !straight(h(0, -2), h(0, 2), m, h(0, -1), h(0, 1)) {
                continue;
            }
            if !straight(h(-2, 0), h(2, 0), m, h(-1, 0), h(1, 0)) {
                continue;
            }
            let gx = (h(0, 2) - h(0, -2)) / (4.0 * s);
            let gy = (h(2, 0) - h(-2, 0)) / (4.0 * s);
            worst = worst.max(gx.hypot(gy).atan().to_degrees());
        }
    }
    worst
}

#[test]
fn slopes_reach_35_degrees_across_seeds_and_keep_a_way_round() {
    let steepest: Vec<f64> = of(Family::Slopes)
        .map(|s| steepest_plane(&s.ground.field))
        .collect();
    let too_steep = steepest.iter().filter(|&&d| d > 30.0).count();
    assert!(too_steep >= 10, "{steepest:.1?}");
    assert!(steepest.iter().any(|&d| d >= 33.0), "{steepest:.1?}");
    assert!(steepest.iter().all(|&d| d <= 40.0), "{steepest:.1?}");
    // Hills stay walkable: their steepest slope is drawn up to 24 deg.
    for s in of(Family::Hills) {
        let w = walk::Walkability::new(&s.ground);
        let (rows, cols) = w.shape();
        let inside = (0..rows * cols).filter(|&i| w.walkable(i)).count();
        assert!(
            inside * 3 > rows * cols,
            "{}: {inside} walkable samples",
            s.name
        );
    }
}

#[test]
fn narrow_passages_are_sometimes_too_narrow_and_then_there_is_a_way_round() {
    let mut narrower = 0;
    for s in of(Family::Narrow) {
        let d = &s.description;
        let w: f64 = d
            .split("passage ")
            .nth(1)
            .and_then(|t| t.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{}: {d}", s.name));
        if w < 0.9 {
            narrower += 1;
            assert!(d.contains("a way round"), "{}: {d}", s.name);
        }
    }
    assert!(
        narrower >= 2,
        "{narrower} of 20 passages narrower than the robot"
    );
}

#[test]
fn route_blocking_features_appear_across_seeds() {
    let count =
        |family: Family, what: &str| of(family).filter(|s| s.description.contains(what)).count();
    assert!(count(Family::Ditches, "trench to go round") >= 8);
    assert!(count(Family::Steps, "with a block") >= 5);
    let narrow_gaps = of(Family::Walls)
        .filter(|s| {
            s.description
                .split("gaps ")
                .skip(1)
                .flat_map(|t| t.split(" m").next().unwrap_or("").split(", "))
                .any(|v| v.parse::<f64>().is_ok_and(|w| w < 0.9))
        })
        .count();
    assert!(
        narrow_gaps >= 3,
        "{narrow_gaps} worlds with gaps too narrow"
    );
    let kinds = ["rubble", "ridge", "trench", "wall", "hills", "edge"];
    for k in kinds {
        assert!(count(Family::Mixed, k) >= 3, "mixed worlds with {k}");
    }
}

#[test]
fn time_limits_allow_three_times_the_route_at_the_slow_pace() {
    for s in all() {
        let slow = s.straight_distance() / LIMIT_SPEED_M_S;
        assert!(
            s.time_limit_s >= LIMIT_FACTOR * slow + LIMIT_MARGIN_S - 1.0,
            "{}",
            s.name
        );
        assert!(s.time_limit_s < 1000.0, "{}: {}", s.name, s.time_limit_s);
    }
}

#[test]
fn families_have_names_and_the_real_one_is_not_generated() {
    for f in Family::ALL {
        assert_eq!(f.name().parse::<Family>().unwrap(), f);
        assert_eq!(
            serde_json::to_string(&f).unwrap(),
            format!("\"{}\"", f.name())
        );
    }
    assert_eq!("real".parse::<Family>().unwrap(), Family::Real);
    assert!("moon"
        .parse::<Family>()
        .unwrap_err()
        .to_string()
        .contains("u_turn"));
    assert!(Scene::generate(Family::Real, 0).is_err());
}

#[test]
fn points_become_ground_trunks_stand_and_crowns_do_not() {
    // 12 x 12 m of ground at z = 0.3 every 0.1 m, with a hole, a wall and
    // a tree's crown at 2.5 m.
    let mut pts = Vec::new();
    for i in 0..120 {
        for j in 0..120 {
            let (x, y) = (i as f64 * 0.1 + 0.03, j as f64 * 0.1 - 0.02);
            let hole = (5.0..6.0).contains(&x) && (5.0..6.0).contains(&y);
            if !hole {
                pts.push([x, y, 0.3 + 0.01 * ((i + j) % 3) as f64]);
            }
            if (2.0..2.2).contains(&x) && (2.0..10.0).contains(&y) {
                pts.extend((1..30).map(|k| [x, y, 0.3 + k as f64 * 0.1]));
            }
            if (8.0..10.0).contains(&x) && (8.0..10.0).contains(&y) {
                pts.push([x, y, 2.5]);
            }
        }
    }
    let s = real::from_points("test", &pts, 0.1, 4).unwrap();
    let g = &s.ground;
    let at = |x: f64, y: f64| g.field.height_at(x, y).unwrap();
    assert!(
        (at(5.5, 5.5) - 0.31).abs() < 0.02,
        "the hole is filled: {}",
        at(5.5, 5.5)
    );
    assert!(
        (at(9.0, 9.0) - 0.31).abs() < 0.02,
        "the crown drops out: {}",
        at(9.0, 9.0)
    );
    assert!(at(2.1, 6.0) > 1.0, "the wall stands: {}", at(2.1, 6.0));
    let (lo, hi) = g.field.range();
    assert!(lo >= 0.29 && hi <= 1.5, "{lo}..{hi}");
    assert!((4.0..=12.0).contains(&s.straight_distance()));
    assert_eq!(s, real::from_points("test", &pts, 0.1, 4).unwrap());
    assert_ne!(
        s.start,
        real::from_points("test", &pts, 0.1, 5).unwrap().start
    );
    assert!(real::from_points("test", &pts[..50], 0.1, 4).is_err());
}

#[test]
fn height_images_are_resampled_top_row_north_and_holes_filled() {
    // 300 x 200 px at 0.03 m: a ramp rising to the north (the image's top),
    // with an invalid block.
    let (w, h) = (300usize, 200usize);
    let mut v = Vec::new();
    let mut ok = Vec::new();
    for r in 0..h {
        for c in 0..w {
            v.push(0.2 * (1.0 - r as f32 / (h - 1) as f32));
            ok.push(!((100..120).contains(&r) && (100..130).contains(&c)));
        }
    }
    let s = real::from_height_image("img", &v, w, h, 0.03, -0.3, 0.7, Some(&ok), 1).unwrap();
    let f = &s.ground.field;
    let (lo, hi) = f.range();
    assert!(lo >= -0.3 - 1e-6 && hi <= -0.1 + 1e-3, "{lo}..{hi}");
    let [x0, y0, x1, y1] = f.bounds();
    assert!(f.height_at(4.0, y1 - 0.1).unwrap() > f.height_at(4.0, y0 + 0.1).unwrap());
    assert!(x1 - x0 > 8.8 && y1 - y0 > 5.8);
    assert!(off_grid(x0, 0.2) && off_grid(y0, 0.2));
    assert!(real::from_height_image("img", &v[1..], w, h, 0.03, 0.0, 1.0, None, 1).is_err());
}
