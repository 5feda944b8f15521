//! Laws of the value-iteration module under exact (ground-truth) kernels:
//! it reaches the Dijkstra optimum, both schedules agree, warm starts land on
//! the same fixed point, and the argmax policy is optimal from every state.

use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use hexnav::core::actions::Mechanism;
use hexnav::core::dijkstra;
use hexnav::core::env::{hexapod, maze, terrain, Dynamics};
use hexnav::core::grid::{Cell, HeightMap};
use hexnav::core::kernels::Kernels;
use hexnav::core::metrics::score_policy;
use hexnav::core::value_iteration::{value_iteration, Schedule, ViOptions};

fn opts(schedule: Schedule) -> ViOptions {
    ViOptions {
        schedule,
        ..ViOptions::default()
    }
}

/// V(s) = r_p + r_n * dist(s) for every reachable state; the floor elsewhere.
fn assert_values_match_dijkstra(
    map: &HeightMap,
    dynamics: &Dynamics,
    goal: Cell,
    schedule: Schedule,
) {
    let kernels = Kernels::from_dynamics(map, dynamics);
    let o = opts(schedule);
    let vm = value_iteration(&kernels, goal, o, None);
    assert!(vm.converged);
    let dist = dijkstra::distances(map, dynamics, goal);
    for i in 0..map.len() {
        let c = map.cell(i);
        if !map[c].is_finite() {
            continue;
        }
        let d = dist[c];
        if d.is_finite() {
            let want = o.goal_reward as f64 + o.living_cost as f64 * d;
            let tol = 1e-3 + 1e-5 * want.abs();
            assert!(
                (vm.values[c] as f64 - want).abs() <= tol,
                "{schedule:?} cell {c}: V = {} but Dijkstra says {want}",
                vm.values[c]
            );
        } else {
            assert!(
                !vm.reaches_goal(c),
                "{schedule:?} cell {c} unreachable but has V = {}",
                vm.values[c]
            );
        }
    }
    let score = score_policy(map, dynamics, goal, &vm.policy, &dist);
    assert_eq!(
        score.optimal, score.states,
        "{schedule:?}: every state's policy path is optimal"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn maze_values_equal_dijkstra(seed in any::<u64>(), m in 5usize..40, moore in any::<bool>()) {
        let mz = maze::generate(m, &mut ChaCha8Rng::seed_from_u64(seed));
        let mech = if moore { Mechanism::Moore } else { Mechanism::News };
        let dynamics = Dynamics::maze(mech);
        for schedule in [Schedule::Prioritised, Schedule::Jacobi] {
            assert_values_match_dijkstra(&mz.heights(), &dynamics, mz.goal, schedule);
        }
    }

    #[test]
    fn terrain_values_equal_dijkstra(seed in any::<u64>(), m in 5usize..40) {
        let t = terrain::generate(m, terrain::TerrainOptions::default(), &mut ChaCha8Rng::seed_from_u64(seed));
        let dynamics = Dynamics::terrain(0.25);
        for schedule in [Schedule::Prioritised, Schedule::Jacobi] {
            assert_values_match_dijkstra(&t.heights, &dynamics, t.goal, schedule);
        }
    }

    #[test]
    fn hexapod_values_equal_weighted_dijkstra_with_slip(seed in any::<u64>(), m in 5usize..30, slip in 0.0f32..0.5) {
        let t = hexapod::generate(m, &mut ChaCha8Rng::seed_from_u64(seed));
        let dynamics = Dynamics::hexapod(0.2, slip);
        assert_values_match_dijkstra(&t.heights, &dynamics, t.goal, Schedule::Prioritised);
    }

    #[test]
    fn warm_start_reaches_the_cold_fixed_point(seed in any::<u64>(), m in 6usize..40) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let t = terrain::generate(m, terrain::TerrainOptions::default(), &mut rng);
        let dynamics = Dynamics::terrain(0.25);
        let before = value_iteration(&Kernels::from_dynamics(&t.heights, &dynamics), t.goal, opts(Schedule::Prioritised), None);
        // The world changes: walls appear and disappear, ground rises.
        let mut changed = t.heights.clone();
        for i in 0..changed.len() {
            let c = changed.cell(i);
            if c == t.goal { continue; }
            let r: f32 = rand::Rng::random(&mut rng);
            if r < 0.08 { changed[c] = f32::NAN; }
            else if r < 0.12 { changed[c] = 0.0; }
            else if r < 0.2 && changed[c].is_finite() { changed[c] += 0.4; }
        }
        let kernels = Kernels::from_dynamics(&changed, &dynamics);
        for schedule in [Schedule::Prioritised, Schedule::Jacobi] {
            let cold = value_iteration(&kernels, t.goal, opts(schedule), None);
            let warm = value_iteration(&kernels, t.goal, opts(schedule), Some(&before.values));
            for i in 0..changed.len() {
                let c = changed.cell(i);
                if !changed[c].is_finite() { continue; }
                prop_assert_eq!(cold.reaches_goal(c), warm.reaches_goal(c), "{:?} reachability at {}", schedule, c);
                if cold.reaches_goal(c) {
                    prop_assert!((cold.values[c] - warm.values[c]).abs() < 1e-2,
                        "{:?} at {}: cold {} warm {}", schedule, c, cold.values[c], warm.values[c]);
                }
            }
        }
    }
}

#[test]
fn unreachable_goal_gives_no_policy_anywhere() {
    let (mz, start) = maze::from_ascii(
        "
        #######
        #S..#G#
        #...###
        #######",
    )
    .unwrap();
    let kernels = Kernels::from_dynamics(&mz.heights(), &Dynamics::maze(Mechanism::Moore));
    let vm = value_iteration(&kernels, mz.goal, ViOptions::default(), None);
    assert!(!vm.reaches_goal(start.unwrap()));
    assert_eq!(vm.policy[start.unwrap()], -1);
}
