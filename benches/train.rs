//! End-to-end training throughput, CIN against VIN: one epoch (forward
//! through K = 40 value-iteration steps, backward, Adam) over 64 generated
//! 15 x 15 NEWS mazes in batches of 32, the comparison's settings.
//! The CIN export's pruning calibration is left out.
//! Throughput is in training mazes per second, on one thread (the bench
//! sets `RAYON_NUM_THREADS=1` unless it is set, as `hexnav learning-curves`
//! does for each run).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use hexnav::core::actions::Mechanism;
use hexnav::train::imitation::{self, ImitationOptions, MazeSet, ModelKind};

const MAZES: usize = 64;

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let train = MazeSet::generate(Mechanism::News, 15, MAZES, &mut rng);
    let valid = MazeSet::generate(Mechanism::News, 15, 1, &mut rng);
    let mut group = c.benchmark_group("end_to_end_epoch");
    group.sample_size(10);
    group.throughput(Throughput::Elements(MAZES as u64));
    for model in [ModelKind::Cin, ModelKind::Vin] {
        let mut options = ImitationOptions::new(model);
        options.epochs = 1;
        // Training alone: not the pruning calibration at the end.
        options.calibrate = false;
        group.bench_function(format!("{}_64_mazes_k40", model.name()), |b| {
            b.iter(|| {
                let out = imitation::train(&options, &train, &valid, |_| {}).expect("training");
                black_box(out.1)
            })
        });
    }
    group.finish();
}

fn config() -> Criterion {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // Before candle's first parallel op starts rayon's pool.
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    Criterion::default()
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench
}
criterion_main!(benches);
