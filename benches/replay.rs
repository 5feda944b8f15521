//! Replay throughput: a 10 Hz recording of 32k-point clouds (plus 50 Hz
//! odometry) through the whole pipeline — bag reading, CDR decoding, the
//! Navigator (rasterising, replanning at its default 1 s period, following)
//! and writing the output bag. Target: >= 50x real time, i.e. >= 500
//! clouds/s (criterion's "elements" here are clouds). The input bag is zstd
//! (the writer's default), so reading includes decompression.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use hexnav::bag::{BagReader, BagWriter, Compression, WriteOptions};
use hexnav::core::capability::CapabilityModel;
use hexnav::nav::navigator::Navigator;
use hexnav::nav::params::Params;
use hexnav::replay::{replay, ReplayOptions};

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("hexnav-bench-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bag = dir.join("in");
    let seconds = 10.0;
    hexnav::demo::write_bag(&bag, seconds, 0.05).expect("write the input bag");
    let clouds = (seconds * 10.0) as u64;
    let weights =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/capability-hexapod.safetensors");
    let model = CapabilityModel::from_safetensors(&std::fs::read(weights).unwrap()).unwrap();
    let reader = BagReader::open(&bag).unwrap();

    let mut group = c.benchmark_group("replay");
    group.sample_size(10);
    group.throughput(Throughput::Elements(clouds));
    // As `hexnav replay` runs by default (outputs only, lz4), and with
    // `--with-inputs` (lz4 and uncompressed).
    for (name, copy_inputs, compression) in [
        ("10hz_32k_points_outputs_only", false, Compression::Lz4),
        ("10hz_32k_points_with_inputs_lz4", true, Compression::Lz4),
        (
            "10hz_32k_points_with_inputs_uncompressed",
            true,
            Compression::None,
        ),
    ] {
        let mut run = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                run += 1;
                let out = dir.join(format!("{name}_{run}.mcap"));
                let mut nav = Navigator::new(Params::default(), model.clone()).unwrap();
                let write_options = WriteOptions {
                    compression,
                    ..WriteOptions::default()
                };
                let mut writer = BagWriter::create(&out, &write_options).unwrap();
                let options = ReplayOptions {
                    goal: None,
                    copy_inputs,
                };
                let summary = replay(&reader, &mut writer, &mut nav, &options, || {}).unwrap();
                writer.finish().unwrap();
                let _ = std::fs::remove_file(&out);
                assert_eq!(summary.clouds as u64, clouds);
                summary
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
