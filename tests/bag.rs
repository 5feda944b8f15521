//! rosbag2 MCAP bags: reading the real third-party recordings in
//! `../shared/data/`, writing and reading back (bytes unchanged, every
//! compression, folder and bare file), order across overlapping chunks and
//! files, damage (truncation, bad CRCs, garbage: never a panic, always a
//! prefix, reported once), and the Python readers `rosbags` and
//! `mcap-ros2-support` on what `BagWriter` writes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use hexnav::bag::{
    BagError, BagMessage, BagReader, BagWriter, Compression, Damage, DamageKind, MessageEncoding,
    OfferedQos, QosProfile, WriteOptions,
};
use mcap::records::MessageHeader;
use proptest::prelude::*;

// ---------------------------------------------------------------------------
// Helpers.

fn shared_data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(name)
}

const DERIVED: &str = "derived_realclouds_rosbags_mcap";
const SICK: &str = "sick_rms_lms_converted_ros2_mcap";

/// Reads every message and the damage list.
fn read_all(path: &Path) -> (BagReader, Vec<BagMessage>, Vec<Damage>) {
    let reader = BagReader::open(path).unwrap_or_else(|e| panic!("open {}: {e}", path.display()));
    let mut messages = reader.messages().expect("messages");
    let all: Vec<_> = messages.by_ref().collect();
    let damage = messages.damage().to_vec();
    (reader, all, damage)
}

/// What identifies a message for comparisons: topic, type, stamps,
/// sequence, bytes.
type Fingerprint = (String, String, u64, u64, u32, Vec<u8>);

fn fingerprint(m: &BagMessage) -> Fingerprint {
    (
        m.topic.name.clone(),
        m.topic.type_name.clone(),
        m.log_time_ns,
        m.publish_time_ns,
        m.sequence,
        m.data.clone(),
    )
}

fn fingerprints(messages: &[BagMessage]) -> Vec<Fingerprint> {
    messages.iter().map(fingerprint).collect()
}

fn counts(messages: &[BagMessage]) -> BTreeMap<String, u64> {
    let mut counts = BTreeMap::new();
    for m in messages {
        *counts.entry(m.topic.name.clone()).or_insert(0) += 1;
    }
    counts
}

fn assert_log_time_order(messages: &[BagMessage]) {
    for pair in messages.windows(2) {
        assert!(
            pair[0].log_time_ns <= pair[1].log_time_ns,
            "{} at {} before {} at {}",
            pair[0].topic.name,
            pair[0].log_time_ns,
            pair[1].topic.name,
            pair[1].log_time_ns
        );
    }
}

/// A minimal little-endian CDR walker, independent of `hexnav::msgs`.
struct Cdr<'a> {
    body: &'a [u8],
    pos: usize,
}

impl<'a> Cdr<'a> {
    fn new(payload: &'a [u8]) -> Self {
        assert_eq!(&payload[..4], &[0, 1, 0, 0], "little-endian CDR header");
        Self {
            body: &payload[4..],
            pos: 0,
        }
    }
    fn align(&mut self, n: usize) {
        self.pos = self.pos.div_ceil(n) * n;
    }
    fn bytes(&mut self, n: usize) -> &'a [u8] {
        let out = &self.body[self.pos..self.pos + n];
        self.pos += n;
        out
    }
    fn u8(&mut self) -> u8 {
        self.bytes(1)[0]
    }
    fn u32(&mut self) -> u32 {
        self.align(4);
        u32::from_le_bytes(self.bytes(4).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let len = self.u32() as usize;
        let raw = self.bytes(len);
        String::from_utf8(raw[..len - 1].to_vec()).unwrap()
    }
}

/// The layout facts of a `sensor_msgs/msg/PointCloud2` payload.
#[derive(Debug)]
struct CloudLayout {
    frame_id: String,
    width: u32,
    height: u32,
    field_names: Vec<String>,
    point_step: u32,
    data_len: usize,
    total_len: usize,
}

fn cloud_layout(payload: &[u8]) -> CloudLayout {
    let mut cdr = Cdr::new(payload);
    let _sec = cdr.u32();
    let _nanosec = cdr.u32();
    let frame_id = cdr.string();
    let height = cdr.u32();
    let width = cdr.u32();
    let fields = cdr.u32();
    let mut field_names = Vec::new();
    for _ in 0..fields {
        field_names.push(cdr.string());
        let _offset = cdr.u32();
        let _datatype = cdr.u8();
        let _count = cdr.u32();
    }
    let _is_bigendian = cdr.u8();
    let point_step = cdr.u32();
    let _row_step = cdr.u32();
    let data_len = cdr.u32() as usize;
    cdr.bytes(data_len);
    let _is_dense = cdr.u8();
    CloudLayout {
        frame_id,
        width,
        height,
        field_names,
        point_step,
        data_len,
        total_len: 4 + cdr.pos,
    }
}

/// Reads a bag and writes it through `BagWriter` to `out`.
fn copy_bag(source: &Path, out: &Path, options: &WriteOptions) -> Vec<BagMessage> {
    let (reader, messages, damage) = read_all(source);
    assert!(damage.is_empty(), "{damage:?}");
    let mut writer = BagWriter::create(out, options).expect("create");
    // Topics first, in the source's order (and those without messages too).
    for topic in reader.topics() {
        writer.add_topic_from(topic).expect("add topic");
    }
    for m in &messages {
        writer.copy_message(m).expect("copy");
    }
    let finished = writer.finish().expect("finish");
    assert_eq!(finished.message_count, messages.len() as u64);
    messages
}

fn compressions() -> [Compression; 4] {
    [
        Compression::None,
        Compression::Lz4,
        Compression::Zstd { level: 1 },
        Compression::Zstd { level: 3 },
    ]
}

const STRING_SCHEMA: &str = "string data\n";

/// CDR of a `std_msgs/msg/String`.
fn string_payload(text: &str) -> Vec<u8> {
    let mut out = vec![0, 1, 0, 0];
    out.extend_from_slice(&(text.len() as u32 + 1).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    out.push(0);
    out
}

/// A bag of `n` `std_msgs/msg/String` messages on two topics, log times in
/// order with ties, payloads of varied length (a few hundred bytes).
fn write_synthetic(path: &Path, options: &WriteOptions, n: usize) -> Vec<Fingerprint> {
    let mut writer = BagWriter::create(path, options).expect("create");
    let chatter = writer
        .add_topic(
            "/chatter",
            "std_msgs/msg/String",
            STRING_SCHEMA,
            &OfferedQos::reliable(10),
        )
        .unwrap();
    let status = writer
        .add_topic(
            "/status",
            "std_msgs/msg/String",
            STRING_SCHEMA,
            &OfferedQos::latched(),
        )
        .unwrap();
    let mut written = Vec::new();
    for i in 0..n {
        let topic = if i % 3 == 0 { status } else { chatter };
        let name = if i % 3 == 0 { "/status" } else { "/chatter" };
        let text: String = (0..(50 + (i * 37) % 400))
            .map(|k| char::from(b'a' + ((i * 7 + k * 13) % 26) as u8))
            .collect();
        let payload = string_payload(&text);
        let log = 1_000_000_000 + (i as u64 / 2) * 10_000_000;
        writer.write(topic, log, log - 1000, &payload).unwrap();
        written.push((
            name.to_string(),
            "std_msgs/msg/String".to_string(),
            log,
            log - 1000,
            0,
            payload,
        ));
    }
    writer.finish().unwrap();
    // Sequence numbers count each topic's messages from 0.
    let mut next = BTreeMap::new();
    for w in &mut written {
        let seq = next.entry(w.0.clone()).or_insert(0u32);
        w.4 = *seq;
        *seq += 1;
    }
    written
}

fn small_chunks(compression: Compression) -> WriteOptions {
    WriteOptions {
        compression,
        chunk_size_bytes: 8 * 1024,
        ..WriteOptions::default()
    }
}

// ---------------------------------------------------------------------------
// The real bags.

#[test]
fn derived_realclouds_bag_reads_with_topics_counts_and_payloads() {
    let (reader, messages, damage) = read_all(&shared_data(DERIVED));
    assert!(damage.is_empty(), "{damage:?}");

    let topics: Vec<_> = reader
        .topics()
        .iter()
        .map(|t| (t.name.as_str(), t.type_name.as_str(), t.message_count))
        .collect();
    assert_eq!(
        topics,
        [
            ("/velodyne_points", "sensor_msgs/msg/PointCloud2", Some(1)),
            ("/map_cloud", "sensor_msgs/msg/PointCloud2", Some(1)),
            ("/odom", "nav_msgs/msg/Odometry", Some(5)),
            ("/tf", "tf2_msgs/msg/TFMessage", Some(5)),
            ("/tf_static", "tf2_msgs/msg/TFMessage", Some(1)),
        ]
    );
    for topic in reader.topics() {
        assert_eq!(topic.message_encoding, MessageEncoding::Cdr);
        assert_eq!(topic.schema_encoding, "ros2msg");
        assert_eq!(topic.offered_qos_profiles, "");
    }
    assert!(reader
        .topic("/odom")
        .unwrap()
        .schema_text
        .contains("MSG: geometry_msgs/Pose"));
    assert_eq!(reader.message_count(), Some(13));
    assert_eq!(reader.start_time_ns(), Some(1_673_400_472_138_016_708));
    assert_eq!(reader.end_time_ns(), Some(1_673_400_472_538_016_708));
    assert_eq!(reader.topics_not_cdr().count(), 0);

    assert_eq!(messages.len(), 13);
    assert_log_time_order(&messages);
    let expected: BTreeMap<String, u64> = [
        ("/map_cloud", 1),
        ("/odom", 5),
        ("/tf", 5),
        ("/tf_static", 1),
        ("/velodyne_points", 1),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    assert_eq!(counts(&messages), expected);

    // The file holds the lidar frame last; in log-time order it comes after
    // the first /odom and /tf (t0) and before the second (t0 + 100 ms).
    let order: Vec<_> = messages.iter().map(|m| m.topic.name.as_str()).collect();
    assert_eq!(
        order[..7],
        [
            "/tf_static",
            "/map_cloud",
            "/odom",
            "/tf",
            "/velodyne_points",
            "/odom",
            "/tf"
        ]
    );

    let lidar = messages
        .iter()
        .find(|m| m.topic.name == "/velodyne_points")
        .unwrap();
    let layout = cloud_layout(&lidar.data);
    assert_eq!(
        (layout.width * layout.height, layout.point_step),
        (14_831, 32)
    );
    assert_eq!(layout.data_len, 14_831 * 32);
    assert_eq!(layout.total_len, lidar.data.len());
    assert_eq!(
        lidar.data.len(),
        474_897,
        "14,831 x 32 bytes plus header fields"
    );
    assert_eq!(layout.frame_id, "velodyne");
    assert_eq!(layout.field_names[..4], ["x", "y", "z", "intensity"]);

    let map = messages
        .iter()
        .find(|m| m.topic.name == "/map_cloud")
        .unwrap();
    let layout = cloud_layout(&map.data);
    assert_eq!(layout.width * layout.height, 101_080);
    assert_eq!(layout.data_len, 101_080 * layout.point_step as usize);
    assert_eq!(layout.total_len, map.data.len());
}

#[test]
fn sick_recording_reads_in_order_with_its_edge_cases() {
    let (reader, messages, damage) = read_all(&shared_data(SICK));
    assert!(damage.is_empty(), "{damage:?}");
    let topics: Vec<_> = reader
        .topics()
        .iter()
        .map(|t| (t.name.as_str(), t.type_name.as_str(), t.message_count))
        .collect();
    assert_eq!(
        topics,
        [
            ("/sick_lms_1xx/scan", "sensor_msgs/msg/LaserScan", Some(89)),
            ("/cloud", "sensor_msgs/msg/PointCloud2", Some(89)),
            (
                "/cloud_radar_track",
                "sensor_msgs/msg/PointCloud2",
                Some(108)
            ),
            (
                "/cloud_radar_rawtarget",
                "sensor_msgs/msg/PointCloud2",
                Some(139)
            ),
            ("/tf", "tf2_msgs/msg/TFMessage", Some(17)),
        ]
    );
    // rosbags-convert writes an empty QoS list.
    assert_eq!(reader.topic("/cloud").unwrap().offered_qos_profiles, "[]");
    assert_eq!(reader.message_count(), Some(442));
    assert_eq!(messages.len(), 442);
    assert_log_time_order(&messages);
    let start = reader.start_time_ns().unwrap();
    assert_eq!(start, 1_663_929_585_502_548_227);
    assert_eq!(reader.end_time_ns(), Some(start + 1_764_395_993));
    assert_eq!(messages[0].log_time_ns, start);

    for m in &messages {
        if m.topic.type_name != "sensor_msgs/msg/PointCloud2" {
            continue;
        }
        let layout = cloud_layout(&m.data);
        assert_eq!(layout.total_len, m.data.len(), "{}", m.topic.name);
        assert_eq!(
            layout.data_len,
            (layout.width * layout.height * layout.point_step) as usize
        );
        match m.topic.name.as_str() {
            "/cloud" => assert_eq!(layout.width * layout.height, 541),
            "/cloud_radar_rawtarget" => assert_eq!(layout.point_step, 20),
            "/cloud_radar_track" => assert_eq!(layout.point_step, 32),
            other => panic!("unexpected cloud topic {other}"),
        }
    }
    // tf frame ids with a leading slash survive as they are.
    let mut tf_frames = std::collections::BTreeSet::new();
    for m in messages.iter().filter(|m| m.topic.name == "/tf") {
        let mut cdr = Cdr::new(&m.data);
        for _ in 0..cdr.u32() {
            let _stamp = (cdr.u32(), cdr.u32());
            let frame_id = cdr.string();
            let child_frame_id = cdr.string();
            cdr.align(8);
            cdr.bytes(7 * 8);
            tf_frames.insert((frame_id, child_frame_id));
        }
    }
    assert_eq!(
        tf_frames.into_iter().collect::<Vec<_>>(),
        [("/cloud".to_string(), "/radar".to_string())]
    );

    // The bare .mcap of the folder reads the same.
    let (_, bare, damage) = read_all(&shared_data(SICK).join("sick_ros2.mcap"));
    assert!(damage.is_empty());
    assert_eq!(fingerprints(&bare), fingerprints(&messages));
    // So does the folder's metadata.yaml as the path.
    let (_, via_yaml, _) = read_all(&shared_data(SICK).join("metadata.yaml"));
    assert_eq!(via_yaml.len(), 442);
}

#[test]
fn reading_twice_gives_the_same_messages() {
    let (_, first, _) = read_all(&shared_data(DERIVED));
    let (_, second, _) = read_all(&shared_data(DERIVED));
    assert_eq!(fingerprints(&first), fingerprints(&second));
}

// ---------------------------------------------------------------------------
// Round trips.

#[test]
fn shared_bags_round_trip_through_the_writer_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    for source in [DERIVED, SICK] {
        let (original_reader, _, _) = read_all(&shared_data(source));
        for (i, compression) in compressions().into_iter().enumerate() {
            for bare in [false, true] {
                let out = if bare {
                    dir.path().join(format!("{source}_{i}.mcap"))
                } else {
                    dir.path().join(format!("{source}_{i}"))
                };
                let options = WriteOptions {
                    compression,
                    ..WriteOptions::default()
                };
                let original = copy_bag(&shared_data(source), &out, &options);
                let (reader, copied, damage) = read_all(&out);
                assert!(damage.is_empty(), "{damage:?}");
                assert_eq!(
                    fingerprints(&copied),
                    fingerprints(&original),
                    "{source} {compression:?} bare={bare}"
                );
                let describe = |r: &BagReader| -> Vec<_> {
                    r.topics()
                        .iter()
                        .map(|t| {
                            (
                                t.name.clone(),
                                t.type_name.clone(),
                                t.message_encoding.clone(),
                                t.schema_text.clone(),
                                t.offered_qos_profiles.clone(),
                                t.message_count,
                            )
                        })
                        .collect()
                };
                assert_eq!(describe(&reader), describe(&original_reader));
                assert_eq!(reader.start_time_ns(), original_reader.start_time_ns());
                assert_eq!(reader.end_time_ns(), original_reader.end_time_ns());
                if bare {
                    assert!(out.is_file());
                    assert!(reader.metadata().is_none());
                } else {
                    let name = out.file_name().unwrap().to_str().unwrap();
                    let metadata = reader.metadata().expect("metadata.yaml");
                    assert_eq!(metadata.version, 5);
                    assert_eq!(metadata.relative_file_paths, [format!("{name}_0.mcap")]);
                    assert_eq!(metadata.message_count, reader.message_count());
                    assert_eq!(metadata.starting_time_ns, reader.start_time_ns());
                }
            }
        }
    }
}

#[test]
fn written_files_carry_the_rosbag2_profile_schemas_and_qos() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut writer = BagWriter::create(&out, &WriteOptions::default()).unwrap();
    let scan = writer
        .add_topic(
            "/scan_text",
            "std_msgs/msg/String",
            STRING_SCHEMA,
            &OfferedQos::sensor_data(),
        )
        .unwrap();
    let map = writer
        .add_topic(
            "/map_name",
            "std_msgs/msg/String",
            STRING_SCHEMA,
            &OfferedQos::latched(),
        )
        .unwrap();
    let again = writer
        .add_topic(
            "/map_name",
            "std_msgs/msg/String",
            STRING_SCHEMA,
            &OfferedQos::latched(),
        )
        .unwrap();
    assert_eq!(map, again);
    assert!(matches!(
        writer.add_topic(
            "/map_name",
            "nav_msgs/msg/OccupancyGrid",
            "",
            &OfferedQos::latched()
        ),
        Err(BagError::TopicConflict { .. })
    ));
    let _idle = writer
        .add_topic(
            "/idle",
            "std_msgs/msg/String",
            STRING_SCHEMA,
            &OfferedQos::reliable(7),
        )
        .unwrap();
    writer.write(map, 5, 4, &string_payload("lab")).unwrap();
    for i in 0..3u64 {
        writer
            .write(scan, 10 + i, 9 + i, &string_payload(&format!("s{i}")))
            .unwrap();
    }
    let finished = writer.finish().unwrap();
    assert_eq!(finished.mcap_path, out.join("run_0.mcap"));
    assert_eq!(finished.metadata_path, Some(out.join("metadata.yaml")));

    // The raw MCAP records, read with the mcap crate.
    let bytes = std::fs::read(&finished.mcap_path).unwrap();
    let header = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .find_map(|r| match r.unwrap() {
            mcap::records::Record::Header(h) => Some(h),
            _ => None,
        })
        .unwrap();
    assert_eq!(header.profile, "ros2");
    assert_eq!(
        header.library,
        format!("hexnav {}", env!("CARGO_PKG_VERSION"))
    );
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    for channel in summary.channels.values() {
        assert_eq!(channel.message_encoding, "cdr");
        let schema = channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(schema.name, "std_msgs/msg/String");
        assert_eq!(&schema.data[..], STRING_SCHEMA.as_bytes());
        assert!(channel.metadata.contains_key("offered_qos_profiles"));
    }

    let (reader, messages, damage) = read_all(&out);
    assert!(damage.is_empty());
    let qos = |name: &str| reader.topic(name).unwrap().offered_qos_profiles.clone();
    assert_eq!(qos("/scan_text"), OfferedQos::sensor_data().as_str());
    assert_eq!(
        qos("/map_name"),
        OfferedQos::new(&[QosProfile::latched()]).as_str()
    );
    assert_eq!(reader.topic("/idle").unwrap().message_count, Some(0));
    let seqs: Vec<_> = messages
        .iter()
        .map(|m| (m.topic.name.as_str(), m.sequence))
        .collect();
    assert_eq!(
        seqs,
        [
            ("/map_name", 0),
            ("/scan_text", 0),
            ("/scan_text", 1),
            ("/scan_text", 2)
        ]
    );

    // metadata.yaml, as rosbag2 writes it.
    let text = std::fs::read_to_string(out.join("metadata.yaml")).unwrap();
    let yaml: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).unwrap();
    let info = &yaml["rosbag2_bagfile_information"];
    assert_eq!(info["version"].as_u64(), Some(5));
    assert_eq!(info["storage_identifier"].as_str(), Some("mcap"));
    assert_eq!(info["message_count"].as_u64(), Some(4));
    assert_eq!(
        info["starting_time"]["nanoseconds_since_epoch"].as_u64(),
        Some(5)
    );
    assert_eq!(info["duration"]["nanoseconds"].as_u64(), Some(7));
    assert_eq!(info["relative_file_paths"][0].as_str(), Some("run_0.mcap"));
    assert_eq!(info["files"][0]["path"].as_str(), Some("run_0.mcap"));
    assert_eq!(info["files"][0]["message_count"].as_u64(), Some(4));
    let topics = info["topics_with_message_count"].as_sequence().unwrap();
    assert_eq!(topics.len(), 3);
    let scan_entry = &topics[0];
    assert_eq!(scan_entry["message_count"].as_u64(), Some(3));
    let meta = &scan_entry["topic_metadata"];
    assert_eq!(meta["name"].as_str(), Some("/scan_text"));
    assert_eq!(meta["type"].as_str(), Some("std_msgs/msg/String"));
    assert_eq!(meta["serialization_format"].as_str(), Some("cdr"));
    let qos_text = meta["offered_qos_profiles"].as_str().unwrap();
    let qos_yaml: serde_yaml_ng::Value = serde_yaml_ng::from_str(qos_text).unwrap();
    assert_eq!(qos_yaml[0]["reliability"].as_u64(), Some(2), "best effort");
    assert_eq!(qos_yaml[0]["depth"].as_u64(), Some(5));
}

#[test]
fn output_paths_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let options = WriteOptions::default();
    // A non-empty folder is refused, an empty one is used.
    let busy = dir.path().join("busy");
    std::fs::create_dir(&busy).unwrap();
    std::fs::write(busy.join("note.txt"), "x").unwrap();
    let err = BagWriter::create(&busy, &options).unwrap_err();
    assert!(matches!(
        err,
        BagError::AlreadyExists {
            is_folder: true,
            ..
        }
    ));
    assert!(err.to_string().contains("not empty"), "{err}");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    BagWriter::create(&empty, &options)
        .unwrap()
        .finish()
        .unwrap();
    assert!(empty.join("empty_0.mcap").is_file());
    // An existing .mcap is not overwritten.
    let file = dir.path().join("one.mcap");
    BagWriter::create(&file, &options)
        .unwrap()
        .finish()
        .unwrap();
    assert!(matches!(
        BagWriter::create(&file, &options),
        Err(BagError::AlreadyExists {
            is_folder: false,
            ..
        })
    ));
    // An empty bag reads as empty.
    let (reader, messages, damage) = read_all(&file);
    assert!(messages.is_empty() && damage.is_empty());
    assert_eq!(reader.message_count(), Some(0));
    assert_eq!(reader.start_time_ns(), None);
}

// ---------------------------------------------------------------------------
// Layouts and errors.

#[test]
fn folder_errors_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    // A file listed in metadata.yaml that is missing.
    let bag = dir.path().join("lost");
    write_synthetic(&bag, &WriteOptions::default(), 5);
    std::fs::remove_file(bag.join("lost_0.mcap")).unwrap();
    let err = BagReader::open(&bag).unwrap_err();
    assert!(matches!(err, BagError::MissingFile { .. }), "{err}");
    assert!(err.to_string().contains("lost_0.mcap"), "{err}");

    // sqlite3, by metadata and by file.
    let sqlite = dir.path().join("old");
    std::fs::create_dir(&sqlite).unwrap();
    std::fs::write(
        sqlite.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n  \
         relative_file_paths: [old_0.db3]\n",
    )
    .unwrap();
    std::fs::write(sqlite.join("old_0.db3"), "SQLite format 3\0").unwrap();
    let err = BagReader::open(&sqlite).unwrap_err();
    assert!(matches!(err, BagError::Sqlite3 { .. }), "{err}");
    assert!(err
        .to_string()
        .contains("sqlite3 bags are not supported; convert with"));
    std::fs::remove_file(sqlite.join("metadata.yaml")).unwrap();
    assert!(matches!(
        BagReader::open(&sqlite),
        Err(BagError::Sqlite3 { .. })
    ));
    assert!(matches!(
        BagReader::open(sqlite.join("old_0.db3")),
        Err(BagError::Sqlite3 { .. })
    ));

    assert!(matches!(
        BagReader::open(dir.path().join("nowhere")),
        Err(BagError::NotFound { .. })
    ));
    let not_mcap = dir.path().join("text.mcap");
    std::fs::write(&not_mcap, "hello, world").unwrap();
    assert!(matches!(
        BagReader::open(&not_mcap),
        Err(BagError::NotMcap { .. })
    ));
    let nothing = dir.path().join("nothing");
    std::fs::create_dir(&nothing).unwrap();
    assert!(matches!(
        BagReader::open(&nothing),
        Err(BagError::NoMcapFiles { .. })
    ));
}

#[test]
fn a_folder_of_mcap_files_is_merged_in_log_time_order() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("split");
    std::fs::create_dir(&bag).unwrap();
    // Three files whose time ranges interleave; names sort naturally.
    let mut expected = Vec::new();
    for (file, offset) in [
        ("split_10.mcap", 2u64),
        ("split_2.mcap", 1),
        ("split_1.mcap", 0),
    ] {
        let mut writer =
            BagWriter::create(bag.join(file), &small_chunks(Compression::Lz4)).unwrap();
        let topic = writer
            .add_topic(
                "/n",
                "std_msgs/msg/String",
                STRING_SCHEMA,
                &OfferedQos::reliable(1),
            )
            .unwrap();
        for i in 0..40u64 {
            let log = i * 3 + offset;
            let payload = string_payload(&format!("{file} {i} {}", "x".repeat(600)));
            writer.write(topic, log, log, &payload).unwrap();
            expected.push((log, payload));
        }
        writer.finish().unwrap();
    }
    // Equal times would keep file order; here every time is distinct.
    expected.sort();
    let (reader, messages, damage) = read_all(&bag);
    assert!(damage.is_empty());
    let names: Vec<_> = reader
        .files()
        .map(|p| p.file_name().unwrap().to_str().unwrap().to_string())
        .collect();
    assert_eq!(names, ["split_1.mcap", "split_2.mcap", "split_10.mcap"]);
    assert_eq!(reader.topic("/n").unwrap().message_count, Some(120));
    let got: Vec<_> = messages
        .iter()
        .map(|m| (m.log_time_ns, m.data.clone()))
        .collect();
    assert_eq!(got, expected);

    // Damage in one file ends that file only.
    let victim = bag.join("split_2.mcap");
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() / 2]).unwrap();
    let (_, messages, damage) = read_all(&bag);
    assert_eq!(damage.len(), 1);
    assert_eq!(damage[0].path, victim);
    assert_eq!(damage[0].kind, DamageKind::Truncated);
    let from = |offset: u64| {
        messages
            .iter()
            .filter(|m| m.log_time_ns % 3 == offset)
            .count()
    };
    assert_eq!((from(0), from(2)), (40, 40));
    assert!(from(1) < 40);
    assert_log_time_order(&messages);
}

/// Writes messages with the given log times with `mcap::Writer` directly,
/// in this file order, `per_chunk` messages a chunk.
fn write_raw_order(path: &Path, times: &[u64], per_chunk: usize, use_chunks: bool) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut writer = mcap::WriteOptions::new()
        .profile("ros2")
        .use_chunks(use_chunks)
        .chunk_size(None)
        .compression(None)
        .create(file)
        .unwrap();
    let schema = writer
        .add_schema("std_msgs/msg/String", "ros2msg", STRING_SCHEMA.as_bytes())
        .unwrap();
    let channel = writer
        .add_channel(schema, "/t", "cdr", &BTreeMap::new())
        .unwrap();
    for (i, &t) in times.iter().enumerate() {
        if use_chunks && i > 0 && i % per_chunk.max(1) == 0 {
            writer.flush().unwrap();
        }
        let header = MessageHeader {
            channel_id: channel,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        writer
            .write_to_known_channel(&header, &string_payload(&i.to_string()))
            .unwrap();
    }
    writer.finish().unwrap();
}

/// (log time, file index) in a stable sort by log time.
fn stable_order(times: &[u64]) -> Vec<(u64, u32)> {
    let mut order: Vec<_> = times
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, i as u32))
        .collect();
    order.sort_by_key(|&(t, _)| t);
    order
}

fn read_order(path: &Path) -> Vec<(u64, u32)> {
    let (_, messages, damage) = read_all(path);
    assert!(damage.is_empty(), "{damage:?}");
    messages
        .iter()
        .map(|m| (m.log_time_ns, m.sequence))
        .collect()
}

#[test]
fn overlapping_chunks_and_unchunked_files_come_out_sorted_and_stable() {
    let dir = tempfile::tempdir().unwrap();
    let times = [50, 10, 10, 40, 5, 60, 10, 30, 30, 5, 70, 20];
    for (per_chunk, chunked) in [(3, true), (1, true), (5, true), (1, false)] {
        let path = dir.path().join(format!("order_{per_chunk}_{chunked}.mcap"));
        write_raw_order(&path, &times, per_chunk, chunked);
        assert_eq!(
            read_order(&path),
            stable_order(&times),
            "{per_chunk} {chunked}"
        );
    }
}

#[test]
fn other_encodings_are_listed_per_topic_and_still_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mixed.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .create(file)
            .unwrap();
        let schema = writer
            .add_schema("std_msgs/msg/String", "ros2msg", STRING_SCHEMA.as_bytes())
            .unwrap();
        let cdr = writer
            .add_channel(schema, "/cdr", "cdr", &BTreeMap::new())
            .unwrap();
        let json = writer
            .add_channel(0, "/json", "json", &BTreeMap::new())
            .unwrap();
        for (i, (channel, data)) in [
            (cdr, string_payload("a")),
            (json, br#"{"a":1}"#.to_vec()),
            (json, br#"{"a":2}"#.to_vec()),
        ]
        .into_iter()
        .enumerate()
        {
            let header = MessageHeader {
                channel_id: channel,
                sequence: 0,
                log_time: i as u64,
                publish_time: i as u64,
            };
            writer.write_to_known_channel(&header, &data).unwrap();
        }
        writer.finish().unwrap();
    }
    let (reader, messages, damage) = read_all(&path);
    assert!(damage.is_empty());
    let others: Vec<_> = reader.topics_not_cdr().map(|t| t.name.as_str()).collect();
    assert_eq!(others, ["/json"]);
    let json = reader.topic("/json").unwrap();
    assert_eq!(json.message_encoding, MessageEncoding::Other("json".into()));
    assert_eq!(json.type_name, "");
    let skipped = messages
        .iter()
        .filter(|m| !m.topic.message_encoding.is_cdr())
        .count();
    assert_eq!(skipped, 2);
    assert_eq!(messages.len(), 3);
}

// ---------------------------------------------------------------------------
// Damage.

/// Byte ranges of a written file: chunk records, and where the summary
/// starts.
struct Layout {
    chunks: Vec<(u64, u64)>,
    summary_start: u64,
}

fn file_layout(bytes: &[u8]) -> Layout {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let footer = mcap::read::footer(bytes).unwrap();
    Layout {
        chunks: summary
            .chunk_indexes
            .iter()
            .map(|c| (c.chunk_start_offset, c.chunk_start_offset + c.chunk_length))
            .collect(),
        summary_start: footer.summary_start,
    }
}

/// Reads `bytes` as a bare file; `None` if it cannot be opened at all.
fn read_bytes(dir: &Path, name: &str, bytes: &[u8]) -> Option<(Vec<Fingerprint>, Vec<Damage>)> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let reader = match BagReader::open(&path) {
        Ok(reader) => reader,
        Err(BagError::NotMcap { .. }) => return None,
        Err(e) => panic!("{e}"),
    };
    let mut messages = reader.messages().unwrap();
    let got = fingerprints(&messages.by_ref().collect::<Vec<_>>());
    let damage = messages.damage().to_vec();
    std::fs::remove_file(&path).unwrap();
    Some((got, damage))
}

fn assert_prefix(got: &[Fingerprint], all: &[Fingerprint]) {
    assert!(got.len() <= all.len(), "more messages than written");
    assert!(
        got == &all[..got.len()],
        "not a prefix of the written messages"
    );
}

#[test]
fn truncation_keeps_everything_before_the_cut() {
    let dir = tempfile::tempdir().unwrap();
    for compression in compressions() {
        let path = dir.path().join("whole.mcap");
        let written = write_synthetic(&path, &small_chunks(compression), 150);
        let bytes = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let (got, damage) = read_bytes(dir.path(), "intact.mcap", &bytes).unwrap();
        assert!(damage.is_empty());
        assert_eq!(got, written);
        let layout = file_layout(&bytes);
        assert!(layout.chunks.len() >= 4, "{} chunks", layout.chunks.len());

        // Mid-chunk: the chunks before are delivered, the cut one is not.
        let (start, end) = layout.chunks[2];
        let (got, damage) = read_bytes(
            dir.path(),
            "cut.mcap",
            &bytes[..((start + end) / 2) as usize],
        )
        .unwrap();
        assert_prefix(&got, &written);
        assert!(!got.is_empty() && got.len() < written.len());
        assert_eq!(damage.len(), 1, "{damage:?}");
        assert_eq!(damage[0].kind, DamageKind::Truncated);
        assert_eq!(damage[0].offset, start, "the cut chunk's record");
        assert!(damage[0].to_string().contains("cut.mcap"));

        // In the summary: every message, then the damage.
        for cut in [
            layout.summary_start + 1,
            (layout.summary_start + bytes.len() as u64) / 2,
            bytes.len() as u64 - 3,
        ] {
            let (got, damage) = read_bytes(dir.path(), "sum.mcap", &bytes[..cut as usize]).unwrap();
            assert_eq!(got, written, "cut at {cut}");
            assert_eq!(damage.len(), 1);
            assert!(matches!(
                damage[0].kind,
                DamageKind::Truncated | DamageKind::BadEndMagic
            ));
        }

        // A file cut in the summary has no footer; its topics still list.
        let path = dir.path().join("nosummary.mcap");
        std::fs::write(&path, &bytes[..layout.summary_start as usize + 5]).unwrap();
        let reader = BagReader::open(&path).unwrap();
        assert_eq!(reader.topic("/chatter").unwrap().message_count, Some(100));
        assert_eq!(reader.topic("/status").unwrap().message_count, Some(50));
        std::fs::remove_file(&path).unwrap();
    }
}

#[test]
fn bad_crcs_and_garbage_are_reported_after_a_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("whole.mcap");
    let written = write_synthetic(&path, &small_chunks(Compression::None), 150);
    let bytes = std::fs::read(&path).unwrap();
    let layout = file_layout(&bytes);

    // A flipped byte in the middle of a chunk's records: bad chunk CRC.
    let (start, end) = layout.chunks[3];
    let mut flipped = bytes.clone();
    flipped[((start + end) / 2) as usize] ^= 0x5a;
    let (got, damage) = read_bytes(dir.path(), "crc.mcap", &flipped).unwrap();
    assert_prefix(&got, &written);
    assert!(!got.is_empty());
    assert_eq!(damage.len(), 1);
    assert!(
        matches!(damage[0].kind, DamageKind::BadChunkCrc { .. }),
        "{damage:?}"
    );
    assert_eq!(damage[0].offset, start);

    // A chunk's opcode overwritten: its record reads as an unknown one and
    // would be skipped, but the summary's chunk index says a chunk is there.
    let mut hidden = bytes.clone();
    let (second, _) = layout.chunks[1];
    hidden[second as usize] = 0x00;
    let (got, damage) = read_bytes(dir.path(), "hidden.mcap", &hidden).unwrap();
    assert_prefix(&got, &written);
    assert_eq!(damage.len(), 1);
    assert_eq!(damage[0].offset, second);
    assert!(
        matches!(damage[0].kind, DamageKind::Malformed(_)),
        "{damage:?}"
    );

    // Garbage over the second half of the file.
    let mut garbage = bytes.clone();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for byte in &mut garbage[bytes.len() / 2..] {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        *byte = state as u8;
    }
    let (got, damage) = read_bytes(dir.path(), "garbage.mcap", &garbage).unwrap();
    assert_prefix(&got, &written);
    assert_eq!(damage.len(), 1, "{damage:?}");

    // Garbage right after the magic.
    let mut only_garbage = bytes[..8].to_vec();
    only_garbage.extend_from_slice(&garbage[bytes.len() / 2..]);
    let (got, damage) = read_bytes(dir.path(), "junk.mcap", &only_garbage).unwrap();
    assert!(got.is_empty());
    assert_eq!(damage.len(), 1);

    // A flipped byte in a zstd chunk is damage too.
    let zstd_path = dir.path().join("z.mcap");
    let written = write_synthetic(&zstd_path, &small_chunks(Compression::default()), 150);
    let bytes = std::fs::read(&zstd_path).unwrap();
    let (start, end) = file_layout(&bytes).chunks[1];
    let mut flipped = bytes.clone();
    flipped[((start + end) / 2) as usize] ^= 0x01;
    let (got, damage) = read_bytes(dir.path(), "zcrc.mcap", &flipped).unwrap();
    assert_prefix(&got, &written);
    assert_eq!(damage.len(), 1);
    assert_eq!(damage[0].offset, start);

    // Appending garbage after a complete file.
    let mut appended = bytes.clone();
    appended.extend_from_slice(b"trailing junk");
    let (got, damage) = read_bytes(dir.path(), "appended.mcap", &appended).unwrap();
    assert_eq!(got, written);
    assert_eq!(damage.len(), 1);
    assert_eq!(damage[0].kind, DamageKind::TrailingBytes);
}

/// A written file for the property tests.
struct Fixture {
    bytes: Vec<u8>,
    written: Vec<Fingerprint>,
    summary_start: u64,
}

/// One written file per compression.
fn fixtures() -> &'static [Fixture] {
    static FIXTURES: std::sync::OnceLock<Vec<Fixture>> = std::sync::OnceLock::new();
    FIXTURES.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        compressions()[..3]
            .iter()
            .enumerate()
            .map(|(i, &compression)| {
                let path = dir.path().join(format!("fixture_{i}.mcap"));
                let written = write_synthetic(&path, &small_chunks(compression), 60);
                let bytes = std::fs::read(&path).unwrap();
                let summary_start = file_layout(&bytes).summary_start;
                Fixture {
                    bytes,
                    written,
                    summary_start,
                }
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn any_truncation_reads_a_prefix_and_reports_it(which in 0usize..3, cut in any::<prop::sample::Index>()) {
        let Fixture { bytes, written, summary_start } = &fixtures()[which];
        let cut = cut.index(bytes.len());
        let dir = tempfile::tempdir().unwrap();
        let (got, damage) = read_bytes(dir.path(), "t.mcap", &bytes[..cut])
            .expect("a cut file still starts like an MCAP file");
        assert_prefix(&got, written);
        prop_assert_eq!(damage.len(), 1, "cut at {} of {}", cut, bytes.len());
        if cut as u64 >= *summary_start {
            prop_assert_eq!(got.len(), written.len());
        }
    }

    #[test]
    fn any_byte_flips_read_a_prefix_and_report_it(
        which in 0usize..3,
        flips in prop::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 1..4),
    ) {
        let Fixture { bytes, written, .. } = &fixtures()[which];
        let mut damaged = bytes.clone();
        for (at, xor) in &flips {
            damaged[at.index(bytes.len())] ^= xor;
        }
        let dir = tempfile::tempdir().unwrap();
        match read_bytes(dir.path(), "f.mcap", &damaged) {
            // Only a flip in the leading magic makes it not an MCAP file.
            None => prop_assert!(flips.iter().any(|(at, _)| at.index(bytes.len()) < 8)),
            Some((got, damage)) => {
                assert_prefix(&got, written);
                // Every byte is under a CRC or a magic check.
                prop_assert_eq!(damage.len(), 1, "flips {:?}", flips);
            }
        }
    }

    #[test]
    fn any_chunk_layout_comes_out_in_stable_log_time_order(
        times in prop::collection::vec(0u64..20, 0..60),
        per_chunk in 1usize..8,
        chunked in any::<bool>(),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.mcap");
        write_raw_order(&path, &times, per_chunk, chunked);
        prop_assert_eq!(read_order(&path), stable_order(&times));
    }
}

// ---------------------------------------------------------------------------
// Independent readers.

/// The interpreter named by `HEXNAV_PYTHON`, or `None` (with a note) when it
/// is unset and `HEXNAV_REQUIRE_PYTHON` is not `1`.
fn python() -> Option<PathBuf> {
    let required = std::env::var("HEXNAV_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    match std::env::var_os("HEXNAV_PYTHON") {
        Some(python) if !python.is_empty() => Some(PathBuf::from(python)),
        _ if required => panic!("HEXNAV_REQUIRE_PYTHON=1 but HEXNAV_PYTHON is not set"),
        _ => {
            eprintln!(
                "skipped: set HEXNAV_PYTHON to a Python with rosbags, mcap and \
                 mcap-ros2-support to check bags with independent readers"
            );
            None
        }
    }
}

/// Per-topic counts from `tests/python/bag_counts.py`: (rosbags, mcap).
fn python_counts(python: &Path, bag: &Path) -> (BTreeMap<String, u64>, BTreeMap<String, u64>) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/bag_counts.py");
    let output = Command::new(python)
        .arg(&script)
        .arg(bag)
        .output()
        .unwrap_or_else(|e| panic!("run {}: {e}", python.display()));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "bag_counts.py on {} failed ({}): {stderr}",
        bag.display(),
        output.status
    );
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    let table = |key: &str| -> BTreeMap<String, u64> {
        json[key]
            .as_object()
            .unwrap_or_else(|| panic!("no {key} in {json}"))
            .iter()
            .map(|(k, v)| (k.clone(), v.as_u64().unwrap()))
            .collect()
    };
    (table("rosbags"), table("mcap"))
}

#[test]
fn python_readers_decode_what_the_writer_writes() {
    let Some(python) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let mut cases: Vec<PathBuf> = Vec::new();
    // The shared bags copied through the writer, as folder and bare file.
    let folder = dir.path().join("derived_copy");
    copy_bag(&shared_data(DERIVED), &folder, &WriteOptions::default());
    cases.push(folder);
    let bare = dir.path().join("sick_copy.mcap");
    let lz4 = WriteOptions {
        compression: Compression::Lz4,
        ..WriteOptions::default()
    };
    copy_bag(&shared_data(SICK), &bare, &lz4);
    cases.push(bare);
    let plain = dir.path().join("sick_plain");
    let none = WriteOptions {
        compression: Compression::None,
        ..WriteOptions::default()
    };
    copy_bag(&shared_data(SICK), &plain, &none);
    cases.push(plain);
    // A bag written from scratch with the writer API.
    let scratch = dir.path().join("scratch");
    write_synthetic(&scratch, &small_chunks(Compression::default()), 90);
    cases.push(scratch);

    for bag in &cases {
        let (reader, messages, damage) = read_all(bag);
        assert!(damage.is_empty());
        let ours = counts(&messages);
        let listed: BTreeMap<String, u64> = reader
            .topics()
            .iter()
            .filter(|t| t.message_count != Some(0))
            .map(|t| (t.name.clone(), t.message_count.unwrap()))
            .collect();
        assert_eq!(listed, ours);
        let (rosbags, mcap) = python_counts(&python, bag);
        assert_eq!(rosbags, ours, "rosbags on {}", bag.display());
        assert_eq!(mcap, ours, "mcap-ros2-support on {}", bag.display());
    }
}

#[test]
fn readers_and_writers_can_move_to_other_threads() {
    fn assert_send<T: Send>() {}
    assert_send::<BagReader>();
    assert_send::<hexnav::bag::Messages>();
    assert_send::<BagWriter>();
    assert_send::<BagMessage>();
}

#[test]
fn topic_infos_are_shared_between_messages() {
    let (reader, messages, _) = read_all(&shared_data(DERIVED));
    let odom = reader.topic("/odom").unwrap();
    for m in messages.iter().filter(|m| m.topic.name == "/odom") {
        assert!(Arc::ptr_eq(&m.topic, odom));
    }
}

/// A damaged chunk opcode (skipped as an unknown record) with the summary
/// damaged too (no chunk index to check against): the chunk's own message
/// indexes give it away, and the file ends there as damage instead of
/// going on past the lost chunk's messages.
#[test]
fn a_chunk_hidden_behind_a_damaged_opcode_is_damage() {
    let Fixture { bytes, written, .. } = &fixtures()[1];
    let layout = file_layout(bytes);
    let (second_chunk, _) = layout.chunks[1];
    let mut damaged = bytes.clone();
    damaged[second_chunk as usize] ^= 0x80; // a private opcode: skipped by the spec
    damaged[layout.summary_start as usize] ^= 1;
    let dir = tempfile::tempdir().unwrap();
    let (got, damage) = read_bytes(dir.path(), "f.mcap", &damaged).unwrap();
    assert_prefix(&got, written);
    assert!(got.len() < written.len());
    assert_eq!(damage.len(), 1, "{damage:?}");
    assert!(
        matches!(&damage[0].kind, DamageKind::Malformed(m) if m.contains("message index")),
        "{damage:?}"
    );
}
