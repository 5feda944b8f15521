//! Training data: maps from the environment's generators (and near-limit
//! "hard" maps), random-policy transitions on them.

use super::*;

/// The dynamics, encoding and metadata skeleton of an environment.
pub fn setup(env: TrainEnv) -> (Dynamics, PatchEncoding, ModelMeta) {
    let (dynamics, scale, height_scale, clip, resolution) = match env {
        TrainEnv::Maze(m) => (
            Dynamics::maze(m),
            1.0,
            HeightScale::MaxClimb(1.0),
            3.0,
            None,
        ),
        // Terrain trains at limit 1.0; inputs are heights / limit.
        TrainEnv::Terrain => (
            Dynamics::terrain(1.0),
            1.0,
            HeightScale::MaxClimb(1.0),
            3.0,
            None,
        ),
        TrainEnv::Hexapod { resolution_m, slip } => (
            Dynamics::hexapod(resolution_m, slip),
            0.1,
            HeightScale::Metres(0.1),
            5.0,
            Some(resolution_m),
        ),
    };
    let encoding = PatchEncoding {
        size: 2 * dynamics.actions.reach() + 1,
        height_scale_m: scale,
        clip,
    };
    let meta = ModelMeta {
        environment: env.name().into(),
        mechanism: dynamics.actions.mechanism.name().into(),
        actions: dynamics.actions.names(),
        patch_size: encoding.size,
        resolution_m: resolution,
        height_scale,
        clip,
        training: Vec::new(),
    };
    (dynamics, encoding, meta)
}

/// A training or held-out map for `env`, in the units the encoding expects.
/// (`continuous`: terrain heights not quantised.)
pub(super) fn make_map(
    env: TrainEnv,
    m: usize,
    continuous: bool,
    rng: &mut ChaCha8Rng,
) -> HeightMap {
    match env {
        TrainEnv::Maze(_) => maze::generate(m, rng).heights(),
        // Terrain trains at climb limit 1.0: inputs are heights / limit anyway.
        TrainEnv::Terrain => {
            let options = if continuous {
                terrain::TerrainOptions::continuous(1.0)
            } else {
                terrain::TerrainOptions::benchmark(1.0)
            };
            terrain::generate(m, options, rng).heights
        }
        TrainEnv::Hexapod { .. } => hexapod::generate(m, rng).heights,
    }
}

/// A map for the curriculum's hard stage: platforms near the climb limits.
pub(super) fn make_hard_map(
    env: TrainEnv,
    m: usize,
    continuous: bool,
    rng: &mut ChaCha8Rng,
) -> Option<HeightMap> {
    match env {
        TrainEnv::Maze(_) => None,
        TrainEnv::Terrain => Some(terrain::generate_near_limit(
            m,
            &[1.0],
            (!continuous).then_some(terrain::BENCHMARK_QUANTUM),
            rng,
        )),
        TrainEnv::Hexapod { .. } => Some(terrain::generate_near_limit(
            m,
            &hexnav_core::actions::HEXAPOD_GAITS.map(|g| g.max_climb_m),
            Some(hexapod::HEXAPOD_QUANTUM_M),
            rng,
        )),
    }
}

pub(super) fn collect(
    env: TrainEnv,
    dynamics: &Dynamics,
    encoding: &PatchEncoding,
    options: &SupervisedOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<Sample> {
    let mut samples = Vec::new();
    for i in 0..options.maps {
        let m = rng.random_range(8..=options.map_size.max(8));
        // Every other map is a hard one (where the environment has a limit).
        let continuous = options.continuous;
        let map = match (i % 2 == 1)
            .then(|| make_hard_map(env, m, continuous, rng))
            .flatten()
        {
            Some(hard) => hard,
            None => make_map(env, m, continuous, rng),
        };
        let ground: Vec<usize> = (0..map.len())
            .filter(|&i| map.as_slice()[i].is_finite())
            .collect();
        if ground.is_empty() {
            continue;
        }
        for _ in 0..options.trajectories_per_map {
            let mut cur = map.cell(ground[rng.random_range(0..ground.len())]);
            for _ in 0..options.trajectory_len {
                let a = rng.random_range(0..dynamics.actions.len());
                let mut next = dynamics.step(&map, cur, a);
                if next != cur && dynamics.slip > 0.0 && rng.random::<f32>() < dynamics.slip {
                    next = cur;
                }
                let mut input = vec![0.0; encoding.input_len()];
                encoding.encode(&map, cur, &mut input);
                let label = encoding.index_of(cur, next);
                samples.push(Sample {
                    input,
                    action: a,
                    label,
                    margin: dynamics.margin(&map, cur, a).unwrap_or(f32::INFINITY),
                    climb_m: dynamics.climb(&map, cur, a).unwrap_or(f32::NAN),
                });
                cur = next;
            }
        }
    }
    samples
}
