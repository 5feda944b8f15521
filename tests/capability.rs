//! The shipped capability weights: they load, say what they were trained for,
//! refuse the wrong environment, and predict held-out transitions.

use std::path::PathBuf;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use hexnav::core::actions::{ActionSet, Mechanism};
use hexnav::core::capability::CapabilityModel;
use hexnav::core::env::{hexapod, maze, terrain, Dynamics};
use hexnav::core::grid::HeightMap;
use hexnav::core::CoreError;
use hexnav::train::supervised::{heldout_accuracy, setup, TrainEnv};

fn load(file: &str) -> CapabilityModel {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("params")
        .join(file);
    CapabilityModel::from_safetensors(&std::fs::read(&path).unwrap()).unwrap()
}

fn accuracy(
    env: TrainEnv,
    model: &CapabilityModel,
    maps: &[HeightMap],
) -> (usize, f64, Option<f64>) {
    let (dynamics, _, _) = setup(env);
    let encoding = model.encoding(match env {
        TrainEnv::Terrain => 0.25,
        _ => f32::INFINITY,
    });
    let dynamics = match env {
        TrainEnv::Terrain => Dynamics::terrain(0.25),
        _ => dynamics,
    };
    heldout_accuracy(model, &dynamics, &encoding, maps)
}

#[test]
fn maze_weights_predict_heldout_transitions() {
    for (mech, file) in [
        (Mechanism::News, "capability-maze-news.safetensors"),
        (Mechanism::Moore, "capability-maze-moore.safetensors"),
    ] {
        let model = load(file);
        model
            .check_compatible("maze", &Dynamics::maze(mech).actions, None)
            .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4242);
        let maps: Vec<HeightMap> = (0..60)
            .map(|_| maze::generate(20, &mut rng).heights())
            .collect();
        let (pairs, acc, _) = accuracy(TrainEnv::Maze(mech), &model, &maps);
        assert!(pairs > 10_000);
        assert!(acc >= 0.9999, "{file}: held-out transition accuracy {acc}");
    }
}

#[test]
fn terrain_weights_predict_heldout_transitions_at_any_climb_limit() {
    let model = load("capability-terrain.safetensors");
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    // Maps drawn at 0.25 m; the network sees heights / limit, so it is limit-free.
    let maps: Vec<HeightMap> = (0..40)
        .map(|_| terrain::generate(24, terrain::TerrainOptions::benchmark(0.25), &mut rng).heights)
        .collect();
    let (pairs, acc, boundary) = accuracy(TrainEnv::Terrain, &model, &maps);
    assert!(pairs > 10_000);
    assert!(
        acc >= 0.995,
        "terrain held-out accuracy {acc} (within 10% of the limit: {boundary:?})"
    );
}

#[test]
fn hexapod_weights_predict_heldout_transitions() {
    let model = load("capability-hexapod.safetensors");
    model
        .check_compatible("hexapod", &ActionSet::hexapod(0.2), Some(0.2))
        .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let maps: Vec<HeightMap> = (0..30)
        .map(|_| hexapod::generate(24, &mut rng).heights)
        .collect();
    let env = TrainEnv::Hexapod {
        resolution_m: 0.2,
        slip: 0.0,
    };
    let (pairs, acc, boundary) = accuracy(env, &model, &maps);
    assert!(pairs > 10_000);
    assert!(
        acc >= 0.995,
        "hexapod held-out accuracy {acc} (near limits: {boundary:?})"
    );
}

#[test]
fn weights_refuse_another_environment_resolution_or_action_set() {
    let hexapod = load("capability-hexapod.safetensors");
    let err = hexapod
        .check_compatible("hexapod", &ActionSet::hexapod(0.1), Some(0.1))
        .unwrap_err();
    assert!(
        matches!(
            err,
            CoreError::WeightMismatch {
                what: "resolution_m",
                ..
            }
        ),
        "{err}"
    );
    let news = load("capability-maze-news.safetensors");
    let err = news
        .check_compatible("maze", &ActionSet::moore(), None)
        .unwrap_err();
    assert!(
        matches!(
            err,
            CoreError::WeightMismatch {
                what: "action set",
                ..
            }
        ),
        "{err}"
    );
    let err = news
        .check_compatible("terrain", &ActionSet::news(), None)
        .unwrap_err();
    assert!(
        err.to_string().contains("trained for environment = maze"),
        "{err}"
    );
}

#[test]
fn weights_round_trip_and_corruption_is_an_error_not_a_panic() {
    let model = load("capability-maze-moore.safetensors");
    let bytes = model.to_safetensors().unwrap();
    let back = CapabilityModel::from_safetensors(&bytes).unwrap();
    assert_eq!(back, model);
    for cut in [0, 7, 100, bytes.len() / 2, bytes.len() - 1] {
        assert!(
            CapabilityModel::from_safetensors(&bytes[..cut]).is_err(),
            "truncated at {cut}"
        );
    }
    let mut flipped = bytes.clone();
    // Break the JSON header.
    flipped[10] = b'}';
    assert!(CapabilityModel::from_safetensors(&flipped).is_err());
}

/// The patch cache is only a speed-up: kernels built from a cache warmed on
/// other maps (and on the same one) equal kernels built cold, cell by cell.
#[test]
fn patch_cache_changes_no_kernel() {
    use hexnav::core::kernels::{KernelOptions, Kernels, PatchCache};
    let model = load("capability-terrain.safetensors");
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let options = terrain::TerrainOptions::benchmark(0.25);
    let maps: Vec<HeightMap> = (0..3)
        .map(|_| terrain::generate(64, options, &mut rng).heights)
        .collect();
    let mut warm = PatchCache::new();
    for map in maps.iter().chain(&maps) {
        let hot = Kernels::from_model(map, &model, 0.25, KernelOptions::default(), &mut warm);
        let cold = Kernels::from_model(
            map,
            &model,
            0.25,
            KernelOptions::default(),
            &mut PatchCache::new(),
        );
        assert_eq!(hot.num_states(), cold.num_states());
        for i in 0..map.len() {
            let cell = map.cell(i);
            for a in 0..model.num_actions() {
                assert_eq!(
                    hot.outcomes(cell, a),
                    cold.outcomes(cell, a),
                    "{cell:?} {a}"
                );
            }
        }
    }
    // The second pass over the same maps evaluated nothing.
    assert_eq!(warm.misses, 0);
    assert!(warm.hits > 1000);
}

/// The symmetrised module is equivariant: a rotated or mirrored patch gets
/// the rotated or mirrored answer, and each action's outcomes sum to 1.
#[test]
fn symmetrised_module_is_equivariant() {
    let model = load("capability-terrain.safetensors");
    let set = model.action_set().unwrap();
    let enc = model.encoding(0.25);
    let (f2, a_count, len) = (9, model.num_actions(), enc.input_len());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let map = terrain::generate(20, terrain::TerrainOptions::benchmark(0.25), &mut rng).heights;
    let cells: Vec<_> = (0..map.len())
        .map(|i| map.cell(i))
        .filter(|&c| map[c].is_finite())
        .collect();
    let mut inputs = vec![0.0; cells.len() * len];
    for (n, &c) in cells.iter().enumerate() {
        enc.encode(&map, c, &mut inputs[n * len..(n + 1) * len]);
    }
    let base = model.probabilities_symmetrised(&inputs, cells.len());
    let plain = model.probabilities(&inputs, cells.len());
    assert_ne!(base, plain, "averaging must change something");
    for row in base.chunks_exact(f2) {
        assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-4);
    }
    let tables = set.symmetries(3);
    assert_eq!(tables.len(), 8);
    for (perm, amap) in &tables {
        let mut moved = vec![0.0; inputs.len()];
        for (src, dst) in inputs.chunks_exact(len).zip(moved.chunks_exact_mut(len)) {
            for k in 0..f2 {
                dst[perm[k]] = src[k];
                dst[f2 + perm[k]] = src[f2 + k];
            }
        }
        let got = model.probabilities_symmetrised(&moved, cells.len());
        for n in 0..cells.len() {
            for a in 0..a_count {
                for k in 0..f2 {
                    let want = base[(n * a_count + a) * f2 + k];
                    let have = got[(n * a_count + amap[a]) * f2 + perm[k]];
                    assert!((want - have).abs() < 1e-5, "cell {n} action {a} k {k}");
                }
            }
        }
    }
}

/// Under the learned (stochastic) kernels the prioritised schedule, cold
/// or warm-started from the values of an older map, lands on the fixed
/// point of the paper's synchronous sweeps.
#[test]
fn prioritised_value_iteration_under_learned_kernels_reaches_the_sweeps_fixed_point() {
    use hexnav::core::kernels::{KernelOptions, Kernels, PatchCache};
    use hexnav::core::value_iteration::{value_iteration, Schedule, ViOptions};
    let model = load("capability-terrain.safetensors");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let options = terrain::TerrainOptions::default();
    let mut cache = PatchCache::new();
    let vi = ViOptions::default();
    let sweeps = ViOptions {
        schedule: Schedule::Jacobi,
        eps: 1e-5,
        ..vi
    };
    for round in 0..3 {
        let t = terrain::generate(48, options, &mut rng);
        let mut kernels = |map: &HeightMap| {
            Kernels::from_model(map, &model, 0.25, KernelOptions::default(), &mut cache)
        };
        let before = value_iteration(&kernels(&t.heights), t.goal, vi, None);
        // Walls appear and go, ground rises in a band.
        let mut changed = t.heights.clone();
        for i in 0..changed.len() {
            let c = changed.cell(i);
            if c == t.goal {
                continue;
            }
            let r: f32 = rand::Rng::random(&mut rng);
            if r < 0.02 {
                changed[c] = f32::NAN;
            } else if r < 0.05 {
                changed[c] = 0.0;
            } else if c.row % 7 == round && changed[c].is_finite() {
                changed[c] += 0.1;
            }
        }
        let k = kernels(&changed);
        let reference = value_iteration(&k, t.goal, sweeps, None);
        let cold = value_iteration(&k, t.goal, vi, None);
        let warm = value_iteration(&k, t.goal, vi, Some(&before.values));
        assert!(reference.converged && cold.converged && warm.converged);
        let mut compared = 0;
        for i in 0..changed.len() {
            let c = changed.cell(i);
            if !changed[c].is_finite() {
                continue;
            }
            for (name, vm) in [("cold", &cold), ("warm", &warm)] {
                let reaches = reference.reaches_goal(c);
                assert_eq!(reaches, vm.reaches_goal(c), "round {round}, {name}, {c}");
                if reaches {
                    compared += 1;
                    assert!(
                        (reference.values[c] - vm.values[c]).abs() < 0.05,
                        "round {round}, {name} at {c}: {} against the sweeps' {}",
                        vm.values[c],
                        reference.values[c]
                    );
                }
            }
        }
        assert!(compared > 1500, "round {round}: {compared} comparisons");
    }
}

/// Placeholder cells are states in which no action moves, their patches are
/// not evaluated, and every other cell gets the kernel `from_model` gives.
#[test]
fn placeholder_cells_are_still_states_and_change_no_other_kernel() {
    use hexnav::core::kernels::{KernelOptions, Kernels, PatchCache};
    let model = load("capability-terrain.safetensors");
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let map = terrain::generate(40, terrain::TerrainOptions::default(), &mut rng).heights;
    let flags: Vec<bool> = (0..map.len()).map(|i| i % 3 == 0).collect();
    let plain = Kernels::from_model(
        &map,
        &model,
        0.25,
        KernelOptions::default(),
        &mut PatchCache::new(),
    );
    let mut cache = PatchCache::new();
    let some = Kernels::from_model_except(
        &map,
        &model,
        0.25,
        KernelOptions::default(),
        &mut cache,
        &flags,
        &[],
    );
    assert_eq!(plain.num_states(), some.num_states());
    let mut placeholders = 0;
    for (i, &flag) in flags.iter().enumerate() {
        let cell = map.cell(i);
        if !map[cell].is_finite() {
            continue;
        }
        for a in 0..model.num_actions() {
            if flag {
                assert_eq!(some.outcomes(cell, a), vec![(cell, 1.0)], "{cell:?} {a}");
            } else {
                assert_eq!(
                    some.outcomes(cell, a),
                    plain.outcomes(cell, a),
                    "{cell:?} {a}"
                );
            }
        }
        placeholders += usize::from(flag);
    }
    assert!(placeholders > 300);
    // Their patches were never evaluated: fewer than all the map's.
    let mut all = PatchCache::new();
    Kernels::from_model(&map, &model, 0.25, KernelOptions::default(), &mut all);
    assert!(
        cache.misses < all.misses,
        "{} vs {}",
        cache.misses,
        all.misses
    );
}

/// Neighbours flagged level read as ground at the centre's height (mask
/// 1), whatever the map holds for them; the centre itself and unflagged
/// cells are encoded as without the flags.
#[test]
fn level_neighbours_read_as_the_centres_height() {
    let enc = hexnav::core::capability::PatchEncoding {
        size: 3,
        height_scale_m: 0.1,
        clip: 5.0,
    };
    let mut map = hexnav::core::grid::Grid::filled(3, 3, 0.2f32);
    let (centre, east, north) = (
        hexnav::core::grid::Cell::new(1, 1),
        hexnav::core::grid::Cell::new(1, 2),
        hexnav::core::grid::Cell::new(2, 1),
    );
    map[east] = 0.5;
    map[north] = f32::NAN;
    let len = enc.input_len();
    let (mut plain, mut level) = (vec![0.0; len], vec![0.0; len]);
    enc.encode(&map, centre, &mut plain);
    let mut flags = vec![false; 9];
    flags[map.index(east)] = true;
    flags[map.index(north)] = true;
    flags[map.index(centre)] = true;
    enc.encode_level(&map, centre, &flags, &mut level);
    let (e, n) = (enc.index_of(centre, east), enc.index_of(centre, north));
    assert!((plain[e] - 3.0).abs() < 1e-5, "{plain:?}");
    assert_eq!((plain[n], plain[9 + n]), (5.0, 0.0), "no ground: a wall");
    assert_eq!((level[e], level[9 + e]), (0.0, 1.0));
    assert_eq!((level[n], level[9 + n]), (0.0, 1.0));
    for i in (0..9).filter(|&i| i != e && i != n) {
        assert_eq!((plain[i], plain[9 + i]), (level[i], level[9 + i]), "{i}");
    }
}
