//! Scoring: held-out transition accuracy (all, near the limit), accuracy on
//! recorded walks, and the hard examples mined from the training maps.

use super::*;

/// Share of `samples` whose observed next state the model ranks first.
pub fn recorded_accuracy(model: &CapabilityModel, samples: &[Sample]) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    let in_len = samples[0].input.len();
    let f2 = in_len / 2;
    let a_count = model.num_actions();
    let mut batch = Vec::with_capacity(samples.len() * in_len);
    for s in samples {
        batch.extend_from_slice(&s.input);
    }
    let probs = model.probabilities(&batch, samples.len());
    let correct = samples
        .iter()
        .enumerate()
        .filter(|(n, s)| {
            let row = &probs[(n * a_count + s.action) * f2..(n * a_count + s.action + 1) * f2];
            most_likely(row.iter().copied().enumerate()) == Some(s.label)
        })
        .count();
    correct as f64 / samples.len() as f64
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
            make_map(options.env, m, &mut rng)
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
