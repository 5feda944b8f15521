//! rosbag2's `metadata.yaml` (`rosbag2_bagfile_information`): read versions
//! 4 to 9, write version 5.
//!
//! Version 5 is the one every current reader takes: Humble writes it, Jazzy
//! and Python `rosbags` read it, and it needs no fields this crate cannot fill
//! (version 7 adds RIHS01 type hashes). Its QoS text uses integer policy
//! codes, matching the channel metadata (see [`super::qos`]).

use std::path::Path;

use serde::Serialize;
use serde_yaml_ng::Value;

use super::error::BagError;

/// Oldest and newest `metadata.yaml` versions read.
pub const READ_VERSIONS: std::ops::RangeInclusive<i64> = 4..=9;

/// The version written.
pub const WRITE_VERSION: u32 = 5;

/// What a reader needs from `metadata.yaml`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMetadata {
    /// `version`.
    pub version: i64,
    /// `relative_file_paths`, relative to the bag folder.
    pub relative_file_paths: Vec<String>,
    /// `starting_time.nanoseconds_since_epoch`.
    pub starting_time_ns: Option<u64>,
    /// `duration.nanoseconds`.
    pub duration_ns: Option<u64>,
    /// `message_count`.
    pub message_count: Option<u64>,
    /// `topics_with_message_count`.
    pub topics: Vec<MetadataTopic>,
}

/// One entry of `topics_with_message_count`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataTopic {
    /// `topic_metadata.name`.
    pub name: String,
    /// `topic_metadata.type`, e.g. `sensor_msgs/msg/PointCloud2`.
    pub type_name: String,
    /// `topic_metadata.serialization_format`, e.g. `cdr`.
    pub serialization_format: String,
    /// `topic_metadata.offered_qos_profiles` as YAML text (version 9 stores
    /// a list; it is turned back into text).
    pub offered_qos_profiles: String,
    /// `message_count`.
    pub message_count: Option<u64>,
}

/// Parses `metadata.yaml` text. `path` names the file in errors.
pub fn parse(text: &str, path: &Path) -> Result<BagMetadata, BagError> {
    let error = |message: String| BagError::Metadata {
        path: path.to_path_buf(),
        message,
    };
    let root: Value =
        serde_yaml_ng::from_str(text).map_err(|e| error(format!("not valid YAML: {e}")))?;
    let info = root
        .get("rosbag2_bagfile_information")
        .ok_or_else(|| error("no `rosbag2_bagfile_information` key".into()))?;
    let version = readable_version(info, path)?;
    let relative_file_paths = relative_file_paths(info).map_err(error)?;
    let topics = topics(info).map_err(error)?;
    let nested_u64 =
        |value: Option<&Value>, key: &str| value.and_then(|v| v.get(key)).and_then(Value::as_u64);
    Ok(BagMetadata {
        version,
        relative_file_paths,
        starting_time_ns: nested_u64(info.get("starting_time"), "nanoseconds_since_epoch"),
        duration_ns: nested_u64(info.get("duration"), "nanoseconds"),
        message_count: info.get("message_count").and_then(Value::as_u64),
        topics,
    })
}

/// The `version` of a bag this crate can read: MCAP storage, a version in
/// [`READ_VERSIONS`], no rosbag2 compression; anything else is the error
/// that says so.
fn readable_version(info: &Value, path: &Path) -> Result<i64, BagError> {
    let error = |message: &str| BagError::Metadata {
        path: path.to_path_buf(),
        message: message.to_string(),
    };
    let storage = info
        .get("storage_identifier")
        .and_then(Value::as_str)
        .ok_or_else(|| error("no `storage_identifier`"))?;
    match storage {
        "mcap" => {}
        "sqlite3" => {
            return Err(BagError::Sqlite3 {
                path: path.parent().unwrap_or(path).to_path_buf(),
            })
        }
        other => {
            return Err(BagError::UnsupportedStorage {
                path: path.to_path_buf(),
                storage: other.to_string(),
            })
        }
    }

    let version = info
        .get("version")
        .and_then(Value::as_i64)
        .ok_or_else(|| error("no integer `version`"))?;
    if !READ_VERSIONS.contains(&version) {
        return Err(BagError::MetadataVersion {
            path: path.to_path_buf(),
            version,
        });
    }

    let text_field = |key: &str| info.get(key).and_then(Value::as_str).unwrap_or("");
    let mode = text_field("compression_mode");
    if !mode.is_empty() && !mode.eq_ignore_ascii_case("none") {
        return Err(BagError::CompressedBag {
            path: path.to_path_buf(),
            mode: mode.to_lowercase(),
            format: text_field("compression_format").to_string(),
        });
    }
    Ok(version)
}

/// `relative_file_paths`, or what is wrong with it.
fn relative_file_paths(info: &Value) -> Result<Vec<String>, String> {
    info.get("relative_file_paths")
        .and_then(Value::as_sequence)
        .ok_or("no `relative_file_paths` list")?
        .iter()
        .map(|entry| {
            entry
                .as_str()
                .map(str::to_string)
                .ok_or_else(|| "`relative_file_paths` holds a non-string".to_string())
        })
        .collect()
}

/// `topics_with_message_count` (none when absent), or what is wrong with it.
fn topics(info: &Value) -> Result<Vec<MetadataTopic>, String> {
    match info.get("topics_with_message_count") {
        None | Some(Value::Null) => Ok(Vec::new()),
        Some(Value::Sequence(entries)) => entries
            .iter()
            .map(|entry| parse_topic(entry).ok_or_else(|| "malformed topic entry".to_string()))
            .collect(),
        Some(_) => Err("`topics_with_message_count` is not a list".into()),
    }
}

fn parse_topic(entry: &Value) -> Option<MetadataTopic> {
    let topic = entry.get("topic_metadata")?;
    let text = |key: &str| topic.get(key).and_then(Value::as_str).map(str::to_string);
    let offered_qos_profiles = match topic.get("offered_qos_profiles") {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(text)) => text.clone(),
        Some(Value::Sequence(list)) if list.is_empty() => String::new(),
        Some(other) => serde_yaml_ng::to_string(other).ok()?.trim_end().to_string(),
    };
    Some(MetadataTopic {
        name: text("name")?,
        type_name: text("type")?,
        serialization_format: text("serialization_format").unwrap_or_default(),
        offered_qos_profiles,
        message_count: entry.get("message_count").and_then(Value::as_u64),
    })
}

/// What the writer records about one topic.
#[derive(Debug, Clone)]
pub struct WrittenTopic<'a> {
    /// Topic name.
    pub name: &'a str,
    /// Type name.
    pub type_name: &'a str,
    /// Message encoding, `cdr` for what rosbag2 records.
    pub serialization_format: &'a str,
    /// `offered_qos_profiles` text.
    pub offered_qos_profiles: &'a str,
    /// Messages written.
    pub message_count: u64,
}

/// The bag-level facts of a finished recording of one file.
#[derive(Debug, Clone)]
pub struct WrittenBag<'a> {
    /// The file name inside the bag folder.
    pub file_name: &'a str,
    /// Earliest log time, ns (0 for an empty bag).
    pub starting_time_ns: u64,
    /// Latest minus earliest log time, ns.
    pub duration_ns: u64,
    /// Messages written.
    pub message_count: u64,
    /// Every topic added, messages or not.
    pub topics: Vec<WrittenTopic<'a>>,
}

#[derive(Serialize)]
struct Document<'a> {
    rosbag2_bagfile_information: Information<'a>,
}

#[derive(Serialize)]
struct Information<'a> {
    version: u32,
    storage_identifier: &'a str,
    duration: Nanoseconds,
    starting_time: SinceEpoch,
    message_count: u64,
    topics_with_message_count: Vec<TopicWithCount<'a>>,
    compression_format: &'a str,
    compression_mode: &'a str,
    relative_file_paths: Vec<&'a str>,
    files: Vec<FileEntry<'a>>,
}

#[derive(Serialize)]
struct Nanoseconds {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct SinceEpoch {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct TopicWithCount<'a> {
    topic_metadata: TopicMetadata<'a>,
    message_count: u64,
}

#[derive(Serialize)]
struct TopicMetadata<'a> {
    name: &'a str,
    #[serde(rename = "type")]
    type_name: &'a str,
    serialization_format: &'a str,
    offered_qos_profiles: &'a str,
}

#[derive(Serialize)]
struct FileEntry<'a> {
    path: &'a str,
    starting_time: SinceEpoch,
    duration: Nanoseconds,
    message_count: u64,
}

/// The `metadata.yaml` text for a one-file recording.
pub fn render(bag: &WrittenBag<'_>) -> String {
    let document = Document {
        rosbag2_bagfile_information: Information {
            version: WRITE_VERSION,
            storage_identifier: "mcap",
            duration: Nanoseconds {
                nanoseconds: bag.duration_ns,
            },
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: bag.starting_time_ns,
            },
            message_count: bag.message_count,
            topics_with_message_count: bag
                .topics
                .iter()
                .map(|topic| TopicWithCount {
                    topic_metadata: TopicMetadata {
                        name: topic.name,
                        type_name: topic.type_name,
                        serialization_format: topic.serialization_format,
                        offered_qos_profiles: topic.offered_qos_profiles,
                    },
                    message_count: topic.message_count,
                })
                .collect(),
            compression_format: "",
            compression_mode: "",
            relative_file_paths: vec![bag.file_name],
            files: vec![FileEntry {
                path: bag.file_name,
                starting_time: SinceEpoch {
                    nanoseconds_since_epoch: bag.starting_time_ns,
                },
                duration: Nanoseconds {
                    nanoseconds: bag.duration_ns,
                },
                message_count: bag.message_count,
            }],
        },
    };
    // Plain structs of strings and integers: serialising cannot fail.
    serde_yaml_ng::to_string(&document).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qos::OfferedQos;

    #[test]
    fn written_metadata_reads_back() {
        let qos = OfferedQos::reliable(10);
        let bag = WrittenBag {
            file_name: "run_0.mcap",
            starting_time_ns: 1_700_000_000_000_000_000,
            duration_ns: 2_500_000_000,
            message_count: 3,
            topics: vec![WrittenTopic {
                name: "/odom",
                type_name: "nav_msgs/msg/Odometry",
                serialization_format: "cdr",
                offered_qos_profiles: qos.as_str(),
                message_count: 3,
            }],
        };
        let text = render(&bag);
        let parsed = parse(&text, Path::new("metadata.yaml")).unwrap();
        assert_eq!(parsed.version, 5);
        assert_eq!(parsed.relative_file_paths, ["run_0.mcap"]);
        assert_eq!(parsed.starting_time_ns, Some(1_700_000_000_000_000_000));
        assert_eq!(parsed.duration_ns, Some(2_500_000_000));
        assert_eq!(parsed.message_count, Some(3));
        assert_eq!(parsed.topics.len(), 1);
        assert_eq!(parsed.topics[0].offered_qos_profiles, qos.as_str());
        assert_eq!(parsed.topics[0].serialization_format, "cdr");
        assert_eq!(parsed.topics[0].message_count, Some(3));
    }

    #[test]
    fn sqlite_and_versions_are_clear_errors() {
        let sqlite =
            "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n  \
                      relative_file_paths: [a_0.db3]\n";
        let err = parse(sqlite, Path::new("bag/metadata.yaml")).unwrap_err();
        assert!(
            err.to_string().contains("sqlite3 bags are not supported"),
            "{err}"
        );
        let old = "rosbag2_bagfile_information:\n  version: 3\n  storage_identifier: mcap\n  \
                   relative_file_paths: [a_0.mcap]\n";
        let err = parse(old, Path::new("metadata.yaml")).unwrap_err();
        assert!(
            matches!(err, BagError::MetadataVersion { version: 3, .. }),
            "{err}"
        );
        let compressed =
            "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  \
                          compression_mode: FILE\n  compression_format: zstd\n  \
                          relative_file_paths: [a_0.mcap.zstd]\n";
        let err = parse(compressed, Path::new("metadata.yaml")).unwrap_err();
        assert!(matches!(err, BagError::CompressedBag { .. }), "{err}");
        assert!(parse("- [", Path::new("metadata.yaml")).is_err());
    }

    #[test]
    fn version_9_qos_list_becomes_text() {
        let text = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
                    relative_file_paths: [a_0.mcap]\n  topics_with_message_count:\n  \
                    - message_count: 2\n    topic_metadata:\n      name: /map\n      \
                    type: nav_msgs/msg/OccupancyGrid\n      serialization_format: cdr\n      \
                    offered_qos_profiles:\n      - history: keep_last\n        depth: 1\n";
        let parsed = parse(text, Path::new("metadata.yaml")).unwrap();
        let qos: Value = serde_yaml_ng::from_str(&parsed.topics[0].offered_qos_profiles).unwrap();
        assert_eq!(qos[0]["history"].as_str(), Some("keep_last"));
    }
}
