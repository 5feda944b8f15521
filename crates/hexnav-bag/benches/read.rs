//! Bag reading: opening (summary, its CRC, the scan of record headers) and
//! reading every message in log-time order, on the bundled bags (`bags/*`,
//! zstd chunks, about 20 MB in all) and on one synthetic 16 MiB bag per chunk
//! compression (256 messages of 64 KiB in 1 MiB chunks), which measures chunk
//! decoding with little else. Throughput is in bytes of `.mcap` file, read
//! from the page cache.
//!
//! `bundled_unit_starts_by_mcap_reader` is what the scan of record headers
//! at open would cost done with the `mcap` crate's reader instead: it reads
//! every byte (no decompression), where the scan seeks over chunk bodies.
//!
//! `cargo bench -p hexnav-bag --bench read`

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use hexnav_bag::{BagReader, BagWriter, Compression, OfferedQos, WriteOptions};

/// The bundled bag folders, in name order.
fn bundled() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bags");
    let mut bags: Vec<PathBuf> = std::fs::read_dir(&root)
        .expect("the bundled bags")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join("metadata.yaml").is_file())
        .collect();
    bags.sort();
    assert!(bags.len() >= 8, "{} bundled bags", bags.len());
    bags
}

/// Bytes of `.mcap` file in `bags`.
fn mcap_bytes(bags: &[PathBuf]) -> u64 {
    bags.iter()
        .map(|bag| {
            let reader = BagReader::open(bag).unwrap();
            reader
                .files()
                .map(|f| std::fs::metadata(f).unwrap().len())
                .sum::<u64>()
        })
        .sum()
}

/// Opens every bag and reads all its messages; returns how many.
fn read_all(bags: &[PathBuf]) -> usize {
    bags.iter()
        .map(|bag| {
            let reader = BagReader::open(bag).unwrap();
            let mut messages = reader.messages().unwrap();
            let n = messages.by_ref().map(black_box).count();
            assert!(messages.damage().is_empty());
            n
        })
        .sum()
}

/// The earliest log time of every chunk and loose message of `file`, read
/// with the `mcap` crate's reader (chunks whole, not decompressed).
fn unit_starts_by_mcap_reader(file: &Path) -> Vec<u64> {
    let mut source =
        std::io::BufReader::with_capacity(256 * 1024, std::fs::File::open(file).unwrap());
    let mut reader =
        LinearReader::new_with_options(LinearReaderOptions::default().with_emit_chunks(true));
    let mut starts = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.unwrap() {
            LinearReadEvent::ReadRequest(n) => {
                let got = std::io::Read::read(&mut source, reader.insert(n)).unwrap();
                reader.notify_read(got);
            }
            LinearReadEvent::Record {
                opcode: op::DATA_END,
                ..
            } => break,
            LinearReadEvent::Record { opcode, data }
                if matches!(opcode, op::CHUNK | op::MESSAGE) =>
            {
                match mcap::parse_record(opcode, data).unwrap() {
                    Record::Chunk { header, .. } => starts.push(header.message_start_time),
                    Record::Message { header, .. } => starts.push(header.log_time),
                    _ => {}
                }
            }
            LinearReadEvent::Record { .. } => {}
        }
    }
    starts
}

/// A 16 MiB bag of 64 KiB messages that compress about 3:1.
fn write_synthetic(path: &Path, compression: Compression) {
    let options = WriteOptions {
        compression,
        ..WriteOptions::default()
    };
    let mut writer = BagWriter::create(path, &options).unwrap();
    let topic = writer
        .add_topic(
            "/blob",
            "std_msgs/msg/ByteMultiArray",
            "uint8[] data",
            &OfferedQos::sensor_data(),
        )
        .unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut payload = vec![0u8; 64 * 1024];
    for i in 0..256u64 {
        for word in payload.chunks_mut(8) {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            // Small values in a few low bits: compressible, not trivially.
            word[0] = (state & 0x0f) as u8;
            word[1] = ((state >> 8) & 0x03) as u8;
        }
        let t = 1_000_000_000 + i * 100_000_000;
        writer.write(topic, t, t, &payload).unwrap();
    }
    writer.finish().unwrap();
}

fn bench(c: &mut Criterion) {
    let bags = bundled();
    let mut group = c.benchmark_group("bag_read");
    group.sample_size(20);
    group.throughput(Throughput::Bytes(mcap_bytes(&bags)));
    group.bench_function("bundled_open", |b| {
        b.iter(|| {
            for bag in &bags {
                black_box(BagReader::open(bag).unwrap());
            }
        })
    });
    let files: Vec<PathBuf> = bags
        .iter()
        .flat_map(|bag| {
            BagReader::open(bag)
                .unwrap()
                .files()
                .map(Path::to_path_buf)
                .collect::<Vec<_>>()
        })
        .collect();
    group.bench_function("bundled_unit_starts_by_mcap_reader", |b| {
        b.iter(|| {
            for file in &files {
                black_box(unit_starts_by_mcap_reader(file));
            }
        })
    });
    group.bench_function("bundled_messages", |b| b.iter(|| read_all(&bags)));

    let dir = tempfile::tempdir().unwrap();
    for (name, compression) in [
        ("none", Compression::None),
        ("lz4", Compression::Lz4),
        ("zstd1", Compression::default()),
    ] {
        let path = dir.path().join(format!("{name}.mcap"));
        write_synthetic(&path, compression);
        let bag = vec![path];
        group.throughput(Throughput::Bytes(mcap_bytes(&bag)));
        group.bench_function(format!("synthetic_16mib_{name}"), |b| {
            b.iter(|| read_all(&bag))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
