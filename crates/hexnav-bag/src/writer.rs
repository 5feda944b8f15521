//! Writing rosbag2 MCAP recordings.

use std::collections::{BTreeMap, HashMap};
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;

use super::error::BagError;
use super::metadata_yaml::{self, WrittenBag, WrittenTopic};
use super::qos::OfferedQos;
use super::reader::{BagMessage, TopicInfo, QOS_METADATA_KEY};

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Chunks stored as they are.
    None,
    /// LZ4 frames (fastest to read, larger files).
    Lz4,
    /// Zstandard at `level` (1 fastest, 19 smallest; 0 means zstd's default, 3).
    Zstd {
        /// zstd compression level.
        level: u32,
    },
}

impl Default for Compression {
    /// zstd level 1: see [`WriteOptions::compression`].
    fn default() -> Self {
        Self::Zstd { level: 1 }
    }
}

/// How a recording is written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriteOptions {
    /// Chunk compression. Default zstd level 1: on real point clouds its
    /// files are as small as level 3's, it writes twice as fast, and it reads
    /// back at about 500 MB/s (see the table in [`crate`]).
    pub compression: Compression,
    /// A chunk is closed once it holds this many uncompressed bytes (a larger
    /// message gets a chunk of its own). Default 1 MiB: 4 MiB measured no
    /// smaller or faster, and a smaller chunk is less to lose in a crash and
    /// less for a reader to hold.
    pub chunk_size_bytes: u64,
    /// zstd worker threads; 0 compresses on the calling thread. Default 0:
    /// two workers wrote slower on this 2-core machine, and the caller should
    /// decide how many cores recording may take.
    pub zstd_threads: u32,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            compression: Compression::default(),
            chunk_size_bytes: 1 << 20,
            zstd_threads: 0,
        }
    }
}

/// A topic handle from [`BagWriter::add_topic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(usize);

#[derive(Debug)]
struct WriterTopic {
    name: String,
    type_name: String,
    message_encoding: String,
    offered_qos_profiles: String,
    channel_id: u16,
    message_count: u64,
    next_sequence: u32,
}

/// Where the recording goes.
#[derive(Debug)]
enum Layout {
    /// One `.mcap` file and nothing else.
    Bare,
    /// A bag folder: `<folder>_0.mcap` and `metadata.yaml`.
    Folder { folder: PathBuf, file_name: String },
}

/// What [`BagWriter::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FinishedBag {
    /// The MCAP file.
    pub mcap_path: PathBuf,
    /// The `metadata.yaml`, for a bag folder.
    pub metadata_path: Option<PathBuf>,
    /// Messages written.
    pub message_count: u64,
}

/// Writes a rosbag2 recording: profile `ros2`, schemas `ros2msg`, payloads
/// `cdr`, QoS in the channel metadata, chunked and indexed.
///
/// A path ending in `.mcap` is written as exactly that file. Any other path
/// is a bag folder (created; an existing one must be empty) holding
/// `<folder name>_0.mcap` and, after [`Self::finish`], `metadata.yaml` — the
/// layout of `ros2 bag record -s mcap -o FOLDER`. Dropping the writer without
/// `finish` still closes the MCAP file properly, but writes no
/// `metadata.yaml` (readers here and `rosbags` can still open the file).
pub struct BagWriter {
    mcap: mcap::Writer<BufWriter<File>>,
    mcap_path: PathBuf,
    layout: Layout,
    topics: Vec<WriterTopic>,
    topics_by_name: HashMap<String, usize>,
    time_range_ns: Option<(u64, u64)>,
    message_count: u64,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("mcap_path", &self.mcap_path)
            .field("topics", &self.topics)
            .field("message_count", &self.message_count)
            .finish_non_exhaustive()
    }
}

impl BagWriter {
    /// Creates the recording at `path` (see the type's docs for the layout).
    pub fn create(path: impl AsRef<Path>, options: &WriteOptions) -> Result<Self, BagError> {
        let path = path.as_ref();
        let io_error = |path: &Path| {
            let path = path.to_path_buf();
            move |source| BagError::WriteIo { path, source }
        };
        let (mcap_path, layout) = if path.extension().is_some_and(|e| e == "mcap") {
            (path.to_path_buf(), Layout::Bare)
        } else {
            let name = path
                .file_name()
                .and_then(|n| n.to_str())
                .filter(|n| !n.is_empty() && *n != "..")
                .ok_or_else(|| BagError::BadPath {
                    path: path.to_path_buf(),
                })?;
            if path.exists() {
                let empty =
                    path.is_dir() && fs::read_dir(path).map_err(io_error(path))?.next().is_none();
                if !empty {
                    return Err(BagError::AlreadyExists {
                        path: path.to_path_buf(),
                        is_folder: path.is_dir(),
                    });
                }
            } else {
                fs::create_dir_all(path).map_err(io_error(path))?;
            }
            let file_name = format!("{name}_0.mcap");
            (
                path.join(&file_name),
                Layout::Folder {
                    folder: path.to_path_buf(),
                    file_name,
                },
            )
        };
        let file = File::create_new(&mcap_path).map_err(|source| {
            if source.kind() == std::io::ErrorKind::AlreadyExists {
                BagError::AlreadyExists {
                    path: mcap_path.clone(),
                    is_folder: false,
                }
            } else {
                BagError::WriteIo {
                    path: mcap_path.clone(),
                    source,
                }
            }
        })?;
        let (compression, level) = match options.compression {
            Compression::None => (None, 0),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), 0),
            Compression::Zstd { level } => (Some(mcap::Compression::Zstd), level),
        };
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("hexnav {}", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .compression_level(level)
            .compression_threads(options.zstd_threads)
            .chunk_size(Some(options.chunk_size_bytes.max(1)))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|source| BagError::WriteMcap {
                path: mcap_path.clone(),
                source,
            })?;
        Ok(Self {
            mcap,
            mcap_path,
            layout,
            topics: Vec::new(),
            topics_by_name: HashMap::new(),
            time_range_ns: None,
            message_count: 0,
        })
    }

    fn mcap_error(&self) -> impl FnOnce(mcap::McapError) -> BagError {
        let path = self.mcap_path.clone();
        move |source| BagError::WriteMcap { path, source }
    }

    /// Adds a CDR topic of type `type_name` (`pkg/msg/Type`) whose
    /// `schema_text` is the full `ros2msg` definition (the type's `.msg`
    /// text, then every nested type after a separator line). Adding a name
    /// again with the same type returns the first handle.
    pub fn add_topic(
        &mut self,
        name: &str,
        type_name: &str,
        schema_text: &str,
        qos: &OfferedQos,
    ) -> Result<TopicId, BagError> {
        self.add_channel(
            name,
            type_name,
            "ros2msg",
            schema_text.as_bytes(),
            "cdr",
            qos.as_str(),
        )
    }

    fn add_channel(
        &mut self,
        name: &str,
        type_name: &str,
        schema_encoding: &str,
        schema_data: &[u8],
        message_encoding: &str,
        qos: &str,
    ) -> Result<TopicId, BagError> {
        if let Some(&index) = self.topics_by_name.get(name) {
            let existing = &self.topics[index];
            if existing.type_name != type_name {
                return Err(BagError::TopicConflict {
                    name: name.to_string(),
                    existing: existing.type_name.clone(),
                    requested: type_name.to_string(),
                });
            }
            return Ok(TopicId(index));
        }
        let schema_id = self
            .mcap
            .add_schema(type_name, schema_encoding, schema_data)
            .map_err(self.mcap_error())?;
        let metadata = BTreeMap::from([(QOS_METADATA_KEY.to_string(), qos.to_string())]);
        let channel_id = self
            .mcap
            .add_channel(schema_id, name, message_encoding, &metadata)
            .map_err(self.mcap_error())?;
        let index = self.topics.len();
        self.topics.push(WriterTopic {
            name: name.to_string(),
            type_name: type_name.to_string(),
            message_encoding: message_encoding.to_string(),
            offered_qos_profiles: qos.to_string(),
            channel_id,
            message_count: 0,
            next_sequence: 0,
        });
        self.topics_by_name.insert(name.to_string(), index);
        Ok(TopicId(index))
    }

    /// Writes one serialised message; its sequence number counts the
    /// topic's messages from 0.
    pub fn write(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        payload: &[u8],
    ) -> Result<(), BagError> {
        let sequence = self
            .topics
            .get(topic.0)
            .ok_or(BagError::UnknownTopic(topic.0))?
            .next_sequence;
        self.write_with_sequence(topic, log_time_ns, publish_time_ns, sequence, payload)
    }

    /// Writes one serialised message with the given sequence number.
    pub fn write_with_sequence(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        sequence: u32,
        payload: &[u8],
    ) -> Result<(), BagError> {
        let channel_id = self
            .topics
            .get(topic.0)
            .ok_or(BagError::UnknownTopic(topic.0))?
            .channel_id;
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.mcap
            .write_to_known_channel(&header, payload)
            .map_err(self.mcap_error())?;
        let entry = &mut self.topics[topic.0];
        entry.message_count += 1;
        entry.next_sequence = sequence.wrapping_add(1);
        self.message_count += 1;
        self.time_range_ns = Some(match self.time_range_ns {
            None => (log_time_ns, log_time_ns),
            Some((s, e)) => (s.min(log_time_ns), e.max(log_time_ns)),
        });
        Ok(())
    }

    /// Adds a topic as another bag describes it: its type, schema text and
    /// encoding, message encoding and QoS text, unchanged. Adding a name
    /// again with the same type returns the first handle.
    pub fn add_topic_from(&mut self, topic: &TopicInfo) -> Result<TopicId, BagError> {
        let schema_encoding = if topic.schema_encoding.is_empty() {
            "ros2msg"
        } else {
            &topic.schema_encoding
        };
        self.add_channel(
            &topic.name,
            &topic.type_name,
            schema_encoding,
            topic.schema_text.as_bytes(),
            topic.message_encoding.name(),
            &topic.offered_qos_profiles,
        )
    }

    /// Copies a message read from a bag: bytes, stamps and sequence
    /// unchanged, nothing re-encoded. Its topic is added with
    /// [`Self::add_topic_from`] the first time it is met.
    pub fn copy_message(&mut self, message: &BagMessage) -> Result<(), BagError> {
        let id = match self.topics_by_name.get(&message.topic.name) {
            Some(&index) if self.topics[index].type_name == message.topic.type_name => {
                TopicId(index)
            }
            _ => self.add_topic_from(&message.topic)?,
        };
        self.write_with_sequence(
            id,
            message.log_time_ns,
            message.publish_time_ns,
            message.sequence,
            &message.data,
        )
    }

    /// Writes the summary and indexes, closes the file and, for a bag
    /// folder, writes `metadata.yaml`.
    pub fn finish(mut self) -> Result<FinishedBag, BagError> {
        self.mcap.finish().map_err(self.mcap_error())?;
        let mcap_path = self.mcap_path.clone();
        let io_error = |path: &Path| {
            let path = path.to_path_buf();
            move |source| BagError::WriteIo { path, source }
        };
        let mut file = self
            .mcap
            .into_inner()
            .into_inner()
            .map_err(|e| e.into_error())
            .map_err(io_error(&mcap_path))?;
        file.flush().map_err(io_error(&mcap_path))?;
        let metadata_path = match &self.layout {
            Layout::Bare => None,
            Layout::Folder { folder, file_name } => {
                let (start, end) = self.time_range_ns.unwrap_or((0, 0));
                let text = metadata_yaml::render(&WrittenBag {
                    file_name,
                    starting_time_ns: start,
                    duration_ns: end - start,
                    message_count: self.message_count,
                    topics: self
                        .topics
                        .iter()
                        .map(|t| WrittenTopic {
                            name: &t.name,
                            type_name: &t.type_name,
                            serialization_format: &t.message_encoding,
                            offered_qos_profiles: &t.offered_qos_profiles,
                            message_count: t.message_count,
                        })
                        .collect(),
                });
                let path = folder.join("metadata.yaml");
                let partial = folder.join(".metadata.yaml.partial");
                fs::write(&partial, text).map_err(io_error(&partial))?;
                fs::rename(&partial, &path).map_err(io_error(&path))?;
                Some(path)
            }
        };
        Ok(FinishedBag {
            mcap_path,
            metadata_path,
            message_count: self.message_count,
        })
    }
}
