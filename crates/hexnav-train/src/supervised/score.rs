//! Scoring: held-out transition accuracy (all, near the limit), accuracy on
//! recorded walks, and the hard examples mined from the training maps.

use super::*;

/// Share of `samples` whose observed next state the model ranks first.
pub fn recorded_accuracy(model: &CapabilityModel, samples: &[Sample]) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    let predicted = predicted_outcomes(model, samples);
    let correct = samples
        .iter()
        .zip(&predicted)
        .filter(|(s, &p)| p == s.label)
        .count();
    correct as f64 / samples.len() as f64
}

/// Accuracy on one kind of recorded transition.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct KindScore {
    /// Transitions of the kind.
    pub n: usize,
    /// Share of them whose outcome was ranked first (NaN when none).
    pub accuracy: f64,
}

/// How predictions do on recorded transitions, by how the robot's step
/// ended: where it went, where it stayed, elsewhere; and near the gait's
/// limit (the move's height change within a quarter of the limit from it).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RecordedScore {
    /// All transitions.
    pub all: KindScore,
    /// The robot entered the cell the action aims at.
    pub moved: KindScore,
    /// It stayed in its cell.
    pub stayed: KindScore,
    /// It went to another neighbour (slipped).
    pub other: KindScore,
    /// Near the limit, whatever the outcome.
    pub near_limit: KindScore,
}

/// The share of a move's climb limit within which it counts as near it.
pub const NEAR_LIMIT: f32 = 0.25;

impl RecordedScore {
    /// Scores `predicted` (each sample's predicted patch index) against
    /// `samples`' outcomes.
    pub fn of(
        samples: &[Sample],
        predicted: &[usize],
        encoding: &PatchEncoding,
        dynamics: &Dynamics,
    ) -> Self {
        let mut tally = [(0usize, 0usize); 5];
        for (s, &p) in samples.iter().zip(predicted) {
            let kind = 1 + outcome_kind(s, encoding, dynamics);
            let right = usize::from(p == s.label);
            for k in [0, kind] {
                tally[k].0 += 1;
                tally[k].1 += right;
            }
            if s.margin <= NEAR_LIMIT {
                tally[4].0 += 1;
                tally[4].1 += right;
            }
        }
        let score = |(n, right): (usize, usize)| KindScore {
            n,
            accuracy: if n == 0 {
                f64::NAN
            } else {
                right as f64 / n as f64
            },
        };
        Self {
            all: score(tally[0]),
            moved: score(tally[1]),
            stayed: score(tally[2]),
            other: score(tally[3]),
            near_limit: score(tally[4]),
        }
    }
}

/// What the robot did on one gait over one band of height change.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct ClimbRow {
    /// The gait (0 = the highest step).
    pub gait: usize,
    /// The band of `|dh|` on the perceived map, from and to [m] (the
    /// last band has no upper end: `None`); `None`, `None` for an unknown
    /// height.
    pub band_m: [Option<f64>; 2],
    /// Transitions in it.
    pub n: usize,
    /// Shares that moved to the aimed-at cell, stayed, went elsewhere.
    pub moved: f64,
    /// Stayed.
    pub stayed: f64,
    /// Went elsewhere.
    pub other: f64,
}

/// The bands of [`climb_table`] [m].
pub const CLIMB_BANDS_M: [f64; 8] = [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, f64::INFINITY];

/// The robot's walks as a table: for each gait and band of height change
/// on the map it perceived, how often it moved, stayed or went elsewhere:
/// its capability as its walks show it, to set beside the rule's limits.
pub fn climb_table(
    samples: &[Sample],
    encoding: &PatchEncoding,
    dynamics: &Dynamics,
) -> Vec<ClimbRow> {
    let gaits = dynamics.actions.len().div_ceil(8);
    let bands = CLIMB_BANDS_M.len(); // the last slot: unknown
    let mut tally = vec![[0usize; 3]; gaits * bands];
    for s in samples {
        let band = if s.climb_m.is_nan() {
            bands - 1
        } else {
            let dh = f64::from(s.climb_m.abs());
            CLIMB_BANDS_M
                .windows(2)
                .position(|w| dh >= w[0] && dh < w[1])
                .unwrap_or(bands - 2)
        };
        let kind = outcome_kind(s, encoding, dynamics);
        tally[(s.action / 8) * bands + band][kind] += 1;
    }
    let mut out = Vec::new();
    for (i, t) in tally.iter().enumerate() {
        let n: usize = t.iter().sum();
        if n == 0 {
            continue;
        }
        let band = i % bands;
        let band_m = if band == bands - 1 {
            [None, None]
        } else {
            let to = CLIMB_BANDS_M[band + 1];
            [Some(CLIMB_BANDS_M[band]), to.is_finite().then_some(to)]
        };
        let share = |k: usize| t[k] as f64 / n as f64;
        out.push(ClimbRow {
            gait: i / bands,
            band_m,
            n,
            moved: share(0),
            stayed: share(1),
            other: share(2),
        });
    }
    out
}

/// Each sample's outcome as `model` ranks it first (the patch index).
pub fn predicted_outcomes(model: &CapabilityModel, samples: &[Sample]) -> Vec<usize> {
    if samples.is_empty() {
        return Vec::new();
    }
    let in_len = samples[0].input.len();
    let f2 = in_len / 2;
    let a_count = model.num_actions();
    let mut batch = Vec::with_capacity(samples.len() * in_len);
    for s in samples {
        batch.extend_from_slice(&s.input);
    }
    let probs = model.probabilities(&batch, samples.len());
    samples
        .iter()
        .enumerate()
        .map(|(n, s)| {
            let row = &probs[(n * a_count + s.action) * f2..(n * a_count + s.action + 1) * f2];
            most_likely(row.iter().copied().enumerate()).unwrap_or(usize::MAX)
        })
        .collect()
}

/// Each sample's outcome as the exact rule decides it on the map: the
/// aimed-at cell if the move's height change is within its gait's climb
/// limit, else staying. An unknown height is crossed by the highest step
/// only, as the Navigator's unknown-cell layer lets it
/// (`planner.allow_unknown`).
pub fn rule_outcomes(
    samples: &[Sample],
    encoding: &PatchEncoding,
    dynamics: &Dynamics,
) -> Vec<usize> {
    let highest = dynamics
        .actions
        .actions
        .iter()
        .map(|a| a.max_climb_m)
        .fold(f32::NEG_INFINITY, f32::max);
    samples
        .iter()
        .map(|s| {
            let act = &dynamics.actions.actions[s.action];
            let climbs = if s.climb_m.is_nan() {
                act.max_climb_m >= highest
            } else {
                s.climb_m.abs() <= act.max_climb_m + hexnav_core::env::CLIMB_TOLERANCE_M
            };
            let (dr, dc) = if climbs {
                (act.drow as i64, act.dcol as i64)
            } else {
                (0, 0)
            };
            offset_index(encoding, dr, dc)
        })
        .collect()
}

/// The patch index of the cell `(dr, dc)` from the patch's centre.
fn offset_index(encoding: &PatchEncoding, dr: i64, dc: i64) -> usize {
    let r = encoding.radius() as i64;
    ((r + dr) * encoding.size as i64 + (r + dc)) as usize
}

/// How a recorded step ended: 0 it moved to the aimed-at cell, 1 it
/// stayed, 2 it went elsewhere.
fn outcome_kind(s: &Sample, encoding: &PatchEncoding, dynamics: &Dynamics) -> usize {
    let act = &dynamics.actions.actions[s.action];
    if s.label == offset_index(encoding, 0, 0) {
        1
    } else if s.label == offset_index(encoding, act.drow as i64, act.dcol as i64) {
        0
    } else {
        2
    }
}

/// Indices of up to 300,000 random training samples whose observed next state
/// the network does not currently rank first.
pub(super) fn mine_hard(
    net: &Net,
    samples: &[Sample],
    rng: &mut ChaCha8Rng,
    a_count: usize,
    f2: usize,
    in_len: usize,
) -> Result<Vec<usize>, TrainError> {
    let n = samples.len().min(300_000);
    let picks: Vec<usize> = (0..n).map(|_| rng.random_range(0..samples.len())).collect();
    let mut x = Vec::with_capacity(n * in_len);
    for &i in &picks {
        x.extend_from_slice(&samples[i].input);
    }
    let logits: Vec<f32> = net
        .forward(&Tensor::from_vec(x, (n, in_len), &Device::Cpu)?)?
        .flatten_all()?
        .to_vec1()?;
    Ok(picks
        .into_iter()
        .enumerate()
        .filter(|&(row, i)| {
            let s = &samples[i];
            let group =
                &logits[(row * a_count + s.action) * f2..(row * a_count + s.action + 1) * f2];
            most_likely(group.iter().copied().enumerate()) != Some(s.label)
        })
        .map(|(_, i)| i)
        .collect())
}

/// Held-out transition accuracy: on fresh maps, every (state, action) pair's
/// most likely predicted next state against the true one.
pub fn heldout_accuracy(
    model: &CapabilityModel,
    dynamics: &Dynamics,
    encoding: &PatchEncoding,
    maps: &[HeightMap],
) -> (usize, f64, Option<f64>) {
    let f = encoding.size;
    let a_count = dynamics.actions.len();
    let f2 = f * f;
    let (mut pairs, mut correct, mut near, mut near_ok) = (0usize, 0usize, 0usize, 0usize);
    let mut input = vec![0.0; encoding.input_len()];
    for map in maps {
        let cells: Vec<Cell> = (0..map.len())
            .map(|i| map.cell(i))
            .filter(|&c| map[c].is_finite())
            .collect();
        let mut batch = Vec::with_capacity(cells.len() * input.len());
        for &c in &cells {
            encoding.encode(map, c, &mut input);
            batch.extend_from_slice(&input);
        }
        let probs = model.probabilities(&batch, cells.len());
        for (n, &c) in cells.iter().enumerate() {
            for a in 0..a_count {
                let row = &probs[(n * a_count + a) * f2..(n * a_count + a + 1) * f2];
                let predicted = most_likely(row.iter().copied().enumerate());
                // The most likely true outcome (with slip >= 0.5 that is staying).
                let to = most_likely(dynamics.transition(map, c, a)).unwrap_or(c);
                let truth = Some(encoding.index_of(c, to));
                pairs += 1;
                correct += usize::from(predicted == truth);
                if dynamics.margin(map, c, a).is_some_and(|m| m <= 0.1) {
                    near += 1;
                    near_ok += usize::from(predicted == truth);
                }
            }
        }
    }
    let acc = correct as f64 / pairs.max(1) as f64;
    (pairs, acc, (near > 0).then(|| near_ok as f64 / near as f64))
}

pub(super) fn heldout(
    options: &SupervisedOptions,
    dynamics: &Dynamics,
    encoding: &PatchEncoding,
    model: &CapabilityModel,
    samples: usize,
    final_loss: f32,
) -> TrainReport {
    // Held-out maps come from a different seed stream than the training maps.
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0x05ee_d0f4_e1d0_u64);
    let maps: Vec<HeightMap> = (0..options.heldout_maps)
        .map(|_| {
            let m = rng.random_range(8..=options.map_size.max(8));
            make_map(options.env, m, options.continuous, &mut rng)
        })
        .collect();
    let (pairs, acc, boundary) = heldout_accuracy(model, dynamics, encoding, &maps);
    TrainReport {
        samples,
        final_loss,
        heldout_pairs: pairs,
        heldout_accuracy: acc,
        heldout_boundary_accuracy: boundary,
    }
}

#[cfg(test)]
mod recorded_tests {
    use super::*;

    /// A recorded step: action `a`, outcome at patch offset (dr, dc).
    fn sample(encoding: &PatchEncoding, a: usize, (dr, dc): (i64, i64), climb_m: f32) -> Sample {
        let r = encoding.radius() as i64;
        Sample {
            input: Vec::new(),
            action: a,
            label: ((r + dr) * encoding.size as i64 + (r + dc)) as usize,
            margin: f32::INFINITY,
            climb_m,
        }
    }

    fn hexapod() -> (Dynamics, PatchEncoding) {
        let (d, e, _) = setup(TrainEnv::Hexapod {
            resolution_m: 0.2,
            slip: 0.0,
        });
        (d, e)
    }

    #[test]
    fn scores_split_by_outcome() {
        let (d, e) = hexapod();
        // Action 16: the long gait, east (one column on).
        let s = [
            sample(&e, 16, (0, 1), 0.0),
            sample(&e, 16, (0, 0), 0.2),
            sample(&e, 16, (1, 1), 0.0),
        ];
        let east = s[0].label;
        let score = RecordedScore::of(&s, &[east, east, east], &e, &d);
        assert_eq!(
            (score.all.n, score.moved.n, score.stayed.n, score.other.n),
            (3, 1, 1, 1)
        );
        assert_eq!(
            (
                score.moved.accuracy,
                score.stayed.accuracy,
                score.other.accuracy
            ),
            (1.0, 0.0, 0.0)
        );
        assert!((score.all.accuracy - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn the_rule_climbs_within_the_limit_and_unknown_only_on_the_high_step() {
        let (d, e) = hexapod();
        let (east, stay) = (
            sample(&e, 16, (0, 1), 0.0).label,
            sample(&e, 16, (0, 0), 0.0).label,
        );
        let s = [
            sample(&e, 16, (0, 1), 0.05),     // long gait, 0.1 m limit
            sample(&e, 16, (0, 1), 0.15),     // over it
            sample(&e, 16, (0, 1), f32::NAN), // unknown, long gait
            sample(&e, 0, (0, 1), f32::NAN),  // unknown, high step
        ];
        assert_eq!(rule_outcomes(&s, &e, &d), vec![east, stay, stay, east]);
    }

    #[test]
    fn the_climb_table_puts_each_step_in_one_band() {
        let (d, e) = hexapod();
        let s = [
            sample(&e, 16, (0, 1), 0.07),
            sample(&e, 16, (0, 0), -0.08),
            sample(&e, 16, (0, 1), 0.4),
            sample(&e, 16, (0, 1), f32::NAN),
        ];
        let t = climb_table(&s, &e, &d);
        let row = |band: [Option<f64>; 2]| t.iter().find(|r| r.band_m == band).copied();
        let mid = row([Some(0.05), Some(0.1)]).unwrap();
        assert_eq!((mid.gait, mid.n, mid.moved, mid.stayed), (2, 2, 0.5, 0.5));
        assert_eq!(row([Some(0.3), None]).unwrap().n, 1);
        assert_eq!(row([None, None]).unwrap().n, 1);
        assert_eq!(t.iter().map(|r| r.n).sum::<usize>(), 4);
    }
}
