//! Opening a rosbag2 recording and reading its messages in log-time order.

use std::cmp::Ordering;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::Channel;

use super::error::{BagError, Damage, DamageKind};
use super::metadata_yaml::{self, BagMetadata};
use super::record_stream::{probe, FileProbe, RawMessage, RecordPass, Step};
use super::time_order::{later_minima, TimeOrder};

/// The channel metadata key rosbag2 keeps the offered QoS profiles under.
pub const QOS_METADATA_KEY: &str = "offered_qos_profiles";

/// How a topic's payloads are serialised.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum MessageEncoding {
    /// OMG CDR, what rosbag2 records.
    Cdr,
    /// Anything else (`json`, `protobuf`, ...): count and skip it.
    Other(String),
}

impl MessageEncoding {
    /// From the MCAP channel's `message_encoding` (or rosbag2's
    /// `serialization_format`).
    pub fn from_name(name: &str) -> Self {
        if name == "cdr" {
            Self::Cdr
        } else {
            Self::Other(name.to_string())
        }
    }

    /// Whether this is CDR.
    pub fn is_cdr(&self) -> bool {
        *self == Self::Cdr
    }

    /// The encoding's name as stored.
    pub fn name(&self) -> &str {
        match self {
            Self::Cdr => "cdr",
            Self::Other(name) => name,
        }
    }
}

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/velodyne_points`.
    pub name: String,
    /// Type name from the schema, e.g. `sensor_msgs/msg/PointCloud2` (empty
    /// when the channel has no schema).
    pub type_name: String,
    /// How the payloads are serialised.
    pub message_encoding: MessageEncoding,
    /// The schema's encoding, `ros2msg` for rosbag2.
    pub schema_encoding: String,
    /// The schema text: the `.msg` definition and, after `=====` separator
    /// lines, those of the types it uses.
    pub schema_text: String,
    /// The `offered_qos_profiles` YAML text, empty when not recorded.
    pub offered_qos_profiles: String,
    /// Messages on the topic, when the summary sections (or, failing them,
    /// `metadata.yaml`) say.
    pub message_count: Option<u64>,
}

impl TopicInfo {
    fn from_channel(channel: &Channel<'_>, message_count: Option<u64>) -> Self {
        let schema = channel.schema.as_deref();
        Self {
            name: channel.topic.clone(),
            type_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
            message_encoding: MessageEncoding::from_name(&channel.message_encoding),
            schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
            schema_text: schema
                .map(|s| String::from_utf8_lossy(&s.data).into_owned())
                .unwrap_or_default(),
            offered_qos_profiles: channel
                .metadata
                .get(QOS_METADATA_KEY)
                .cloned()
                .unwrap_or_default(),
            message_count,
        }
    }
}

/// Topics are told apart by name, type and encoding.
type TopicKey = (String, String, String);

fn channel_key(channel: &Channel<'_>) -> TopicKey {
    (
        channel.topic.clone(),
        channel
            .schema
            .as_deref()
            .map(|s| s.name.clone())
            .unwrap_or_default(),
        channel.message_encoding.clone(),
    )
}

/// One message of a bag, payload as recorded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagMessage {
    /// Its topic: name, type, encoding, schema text.
    pub topic: Arc<TopicInfo>,
    /// When the recorder received it, ns since the epoch (the order of
    /// reading).
    pub log_time_ns: u64,
    /// When it was published, ns since the epoch (as the recorder knew it).
    pub publish_time_ns: u64,
    /// The writer's sequence number (often 0).
    pub sequence: u32,
    /// The serialised message (for CDR: the 4-byte encapsulation header, then
    /// the body).
    pub data: Vec<u8>,
}

/// What a reader keeps about one file between passes.
#[derive(Debug, Clone)]
struct FilePlan {
    path: PathBuf,
    indexed_chunks: Option<HashMap<u64, u64>>,
    later_min_ns: Vec<u64>,
}

/// A rosbag2 recording opened for reading: a bag folder (`metadata.yaml`
/// and its `.mcap` files, or just `.mcap` files) or one bare `.mcap` file.
///
/// Opening reads each file's summary section and walks its record headers;
/// no chunk is decoded unless a file has no usable summary (a recording cut
/// short), in which case it is read once to list its topics. Every call to
/// [`Self::messages`] reads the files again from the start.
#[derive(Debug, Clone)]
pub struct BagReader {
    path: PathBuf,
    files: Vec<FilePlan>,
    topics: Vec<Arc<TopicInfo>>,
    metadata: Option<BagMetadata>,
    start_time_ns: Option<u64>,
    end_time_ns: Option<u64>,
    message_count: Option<u64>,
}

impl BagReader {
    /// Opens a bag folder, its `metadata.yaml`, or a bare `.mcap` file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, BagError> {
        let path = path.as_ref();
        let (files, metadata) = resolve_files(path)?;
        let mut topics = TopicTable::default();
        let mut time_range: Option<(u64, u64)> = None;
        let mut plans = Vec::with_capacity(files.len());
        for file in &files {
            let probe = probe(file)?;
            let facts = file_facts(&probe)?;
            for (channel, count) in &facts.channels {
                topics.add(channel, *count);
            }
            if let Some((start, end)) = facts.time_range_ns {
                time_range = Some(match time_range {
                    None => (start, end),
                    Some((s, e)) => (s.min(start), e.max(end)),
                });
            }
            plans.push(FilePlan {
                path: probe.path,
                indexed_chunks: probe.indexed_chunks,
                later_min_ns: later_minima(&probe.unit_start_ns),
            });
        }
        if let Some(metadata) = &metadata {
            topics.fill_from_metadata(metadata);
            if time_range.is_none() {
                if let Some(start) = metadata.starting_time_ns {
                    let end = start.saturating_add(metadata.duration_ns.unwrap_or(0));
                    time_range = metadata
                        .message_count
                        .filter(|&n| n > 0)
                        .map(|_| (start, end));
                }
            }
        }
        let topics = topics.finish();
        let message_count = topics
            .iter()
            .map(|t| t.message_count)
            .sum::<Option<u64>>()
            .or_else(|| metadata.as_ref().and_then(|m| m.message_count));
        Ok(Self {
            path: path.to_path_buf(),
            files: plans,
            topics,
            metadata,
            start_time_ns: time_range.map(|(s, _)| s),
            end_time_ns: time_range.map(|(_, e)| e),
            message_count,
        })
    }

    /// The path the bag was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The `.mcap` files read, in order.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|f| f.path.as_path())
    }

    /// Every topic, in the order the files list them.
    pub fn topics(&self) -> &[Arc<TopicInfo>] {
        &self.topics
    }

    /// The first topic with this name.
    pub fn topic(&self, name: &str) -> Option<&Arc<TopicInfo>> {
        self.topics.iter().find(|t| t.name == name)
    }

    /// Topics whose payloads are not CDR; their messages are still read, for
    /// the caller to count and skip.
    pub fn topics_not_cdr(&self) -> impl Iterator<Item = &Arc<TopicInfo>> {
        self.topics
            .iter()
            .filter(|t| t.message_encoding != MessageEncoding::Cdr)
    }

    /// Earliest log time, ns, when known.
    pub fn start_time_ns(&self) -> Option<u64> {
        self.start_time_ns
    }

    /// Latest log time, ns, when known.
    pub fn end_time_ns(&self) -> Option<u64> {
        self.end_time_ns
    }

    /// Messages in the bag, when known.
    pub fn message_count(&self) -> Option<u64> {
        self.message_count
    }

    /// The bag folder's `metadata.yaml`, if it has one.
    pub fn metadata(&self) -> Option<&BagMetadata> {
        self.metadata.as_ref()
    }

    /// All messages in log-time order (equal times: file order, then the
    /// order of the files). Damage ends a file's messages; see
    /// [`Messages::damage`]. Fails only if a file can no longer be opened.
    pub fn messages(&self) -> Result<Messages, BagError> {
        let by_key: HashMap<TopicKey, Arc<TopicInfo>> = self
            .topics
            .iter()
            .map(|t| {
                let key = (
                    t.name.clone(),
                    t.type_name.clone(),
                    t.message_encoding.name().to_string(),
                );
                (key, Arc::clone(t))
            })
            .collect();
        let by_key = Arc::new(by_key);
        let streams = self
            .files
            .iter()
            .map(|plan| {
                Ok(FileStream {
                    pass: RecordPass::open(&plan.path, plan.indexed_chunks.clone())?,
                    order: TimeOrder::new(plan.later_min_ns.clone()),
                    topics_by_key: Arc::clone(&by_key),
                    topics_by_channel: HashMap::new(),
                    damage: None,
                    ended: false,
                })
            })
            .collect::<Result<Vec<_>, BagError>>()?;
        let heads = streams.iter().map(|_| None).collect();
        Ok(Messages {
            streams,
            heads,
            exhausted: vec![false; self.files.len()],
            damage: Vec::new(),
        })
    }
}

/// Natural order for file names: digit runs compare as numbers, so
/// `bag_2.mcap` comes before `bag_10.mcap`.
fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (&a[..da], &b[..db]);
                let strip = |n: &[u8]| -> usize { n.iter().take_while(|&&c| c == b'0').count() };
                let (na, nb) = (&na[strip(na)..], &nb[strip(nb)..]);
                let order = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
                if order != Ordering::Equal {
                    return order;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

/// The `.mcap` files of a bag path and its `metadata.yaml`, if any.
fn resolve_files(path: &Path) -> Result<(Vec<PathBuf>, Option<BagMetadata>), BagError> {
    let io_error = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let kind = std::fs::metadata(path).map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            BagError::NotFound {
                path: path.to_path_buf(),
            }
        } else {
            io_error(source)
        }
    })?;
    if kind.is_file() {
        if path.file_name().is_some_and(|n| n == "metadata.yaml") {
            let folder = path.parent().unwrap_or(Path::new("."));
            return resolve_files(if folder.as_os_str().is_empty() {
                Path::new(".")
            } else {
                folder
            });
        }
        if path.extension().is_some_and(|e| e == "db3") {
            return Err(BagError::Sqlite3 {
                path: path.to_path_buf(),
            });
        }
        return Ok((vec![path.to_path_buf()], None));
    }

    let metadata_path = path.join("metadata.yaml");
    if metadata_path.is_file() {
        let text = std::fs::read_to_string(&metadata_path).map_err(|source| BagError::Io {
            path: metadata_path.clone(),
            source,
        })?;
        let metadata = metadata_yaml::parse(&text, &metadata_path)?;
        let files = metadata
            .relative_file_paths
            .iter()
            .map(|relative| {
                let listed = path.join(relative);
                if listed.is_file() {
                    return Ok(listed);
                }
                // Some writers list `folder/file`; rosbags reads the bare name.
                let bare = Path::new(relative).file_name().map(|name| path.join(name));
                match bare {
                    Some(bare) if bare.is_file() => Ok(bare),
                    _ => Err(BagError::MissingFile { path: listed }),
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        return Ok((files, Some(metadata)));
    }

    let mut mcaps = Vec::new();
    let mut has_db3 = false;
    for entry in std::fs::read_dir(path).map_err(io_error)? {
        let entry = entry.map_err(io_error)?;
        let file = entry.path();
        match file.extension().and_then(|e| e.to_str()) {
            Some("mcap") if file.is_file() => mcaps.push(file),
            Some("db3") => has_db3 = true,
            _ => {}
        }
    }
    if mcaps.is_empty() {
        return Err(if has_db3 {
            BagError::Sqlite3 {
                path: path.to_path_buf(),
            }
        } else {
            BagError::NoMcapFiles {
                path: path.to_path_buf(),
            }
        });
    }
    mcaps.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    Ok((mcaps, None))
}

/// Channels, message counts and time range of one file.
struct FileFacts {
    channels: Vec<(Arc<Channel<'static>>, Option<u64>)>,
    time_range_ns: Option<(u64, u64)>,
}

/// From the summary when it lists every channel with counts; otherwise from
/// one pass over the readable part of the file.
fn file_facts(probe: &FileProbe) -> Result<FileFacts, BagError> {
    if let Some(summary) = &probe.summary {
        if let Some(stats) = &summary.stats {
            if summary.channels.len() == stats.channel_count as usize {
                let mut channels: Vec<_> = summary.channels.values().cloned().collect();
                channels.sort_by_key(|c| c.id);
                return Ok(FileFacts {
                    channels: channels
                        .into_iter()
                        .map(|c| {
                            let count = stats.channel_message_counts.get(&c.id).copied();
                            (c, Some(count.unwrap_or(0)))
                        })
                        .collect(),
                    time_range_ns: (stats.message_count > 0)
                        .then_some((stats.message_start_time, stats.message_end_time)),
                });
            }
        }
    }
    let mut pass = RecordPass::open(&probe.path, None)?;
    let mut counts: HashMap<u16, u64> = HashMap::new();
    let mut time_range: Option<(u64, u64)> = None;
    loop {
        match pass.next_step() {
            Step::Unit(messages) => {
                for message in messages {
                    *counts.entry(message.header.channel_id).or_default() += 1;
                    let t = message.header.log_time;
                    time_range = Some(time_range.map_or((t, t), |(s, e)| (s.min(t), e.max(t))));
                }
            }
            Step::Other => {}
            Step::End | Step::Damaged(_) => break,
        }
    }
    Ok(FileFacts {
        channels: pass
            .channels_in_order()
            .iter()
            .map(|c| (Arc::clone(c), Some(counts.get(&c.id).copied().unwrap_or(0))))
            .collect(),
        time_range_ns: time_range,
    })
}

/// Topics gathered over the files of a bag.
#[derive(Default)]
struct TopicTable {
    order: Vec<TopicKey>,
    topics: HashMap<TopicKey, TopicInfo>,
}

impl TopicTable {
    fn add(&mut self, channel: &Channel<'_>, count: Option<u64>) {
        let key = channel_key(channel);
        match self.topics.get_mut(&key) {
            Some(topic) => {
                topic.message_count = match (topic.message_count, count) {
                    (Some(a), Some(b)) => Some(a + b),
                    _ => None,
                };
                if topic.offered_qos_profiles.is_empty() {
                    if let Some(qos) = channel.metadata.get(QOS_METADATA_KEY) {
                        topic.offered_qos_profiles = qos.clone();
                    }
                }
            }
            None => {
                self.order.push(key.clone());
                self.topics
                    .insert(key, TopicInfo::from_channel(channel, count));
            }
        }
    }

    /// Topics only `metadata.yaml` knows, and QoS text and counts the files
    /// lack.
    fn fill_from_metadata(&mut self, metadata: &BagMetadata) {
        for listed in &metadata.topics {
            let key = (
                listed.name.clone(),
                listed.type_name.clone(),
                listed.serialization_format.clone(),
            );
            match self.topics.get_mut(&key) {
                Some(topic) => {
                    if topic.offered_qos_profiles.is_empty() {
                        topic
                            .offered_qos_profiles
                            .clone_from(&listed.offered_qos_profiles);
                    }
                    if topic.message_count.is_none() {
                        topic.message_count = listed.message_count;
                    }
                }
                None => {
                    self.order.push(key.clone());
                    self.topics.insert(
                        key,
                        TopicInfo {
                            name: listed.name.clone(),
                            type_name: listed.type_name.clone(),
                            message_encoding: MessageEncoding::from_name(
                                &listed.serialization_format,
                            ),
                            schema_encoding: String::new(),
                            schema_text: String::new(),
                            offered_qos_profiles: listed.offered_qos_profiles.clone(),
                            message_count: listed.message_count,
                        },
                    );
                }
            }
        }
    }

    fn finish(mut self) -> Vec<Arc<TopicInfo>> {
        self.order
            .iter()
            .filter_map(|key| self.topics.remove(key))
            .map(Arc::new)
            .collect()
    }
}

/// One file's messages in log-time order.
struct FileStream {
    pass: RecordPass,
    order: TimeOrder<BagMessage>,
    topics_by_key: Arc<HashMap<TopicKey, Arc<TopicInfo>>>,
    topics_by_channel: HashMap<u16, Arc<TopicInfo>>,
    damage: Option<Damage>,
    ended: bool,
}

impl FileStream {
    fn topic_of(&mut self, channel: &Channel<'_>) -> Arc<TopicInfo> {
        if let Some(topic) = self.topics_by_channel.get(&channel.id) {
            return Arc::clone(topic);
        }
        let topic = self
            .topics_by_key
            .get(&channel_key(channel))
            .cloned()
            .unwrap_or_else(|| Arc::new(TopicInfo::from_channel(channel, None)));
        self.topics_by_channel
            .insert(channel.id, Arc::clone(&topic));
        topic
    }

    fn message(&mut self, raw: RawMessage) -> (u64, BagMessage) {
        let topic = self.topic_of(&raw.channel);
        let log_time_ns = raw.header.log_time;
        let message = BagMessage {
            topic,
            log_time_ns,
            publish_time_ns: raw.header.publish_time,
            sequence: raw.header.sequence,
            data: raw.data,
        };
        (log_time_ns, message)
    }

    fn end(&mut self, damage: Option<Damage>) {
        self.damage = damage;
        self.ended = true;
        self.order.release_all();
    }

    fn next(&mut self) -> Option<BagMessage> {
        loop {
            if let Some((_, message)) = self.order.pop() {
                return Some(message);
            }
            if self.ended {
                return None;
            }
            match self.pass.next_step() {
                Step::Unit(raw) => {
                    let items: Vec<_> = raw.into_iter().map(|r| self.message(r)).collect();
                    if self.order.push_unit(items).is_err() {
                        let offset = self.pass.last_record_offset();
                        let damage = self.pass.damage_at(offset, DamageKind::ChunkTimeRange);
                        self.end(Some(damage));
                    }
                }
                Step::Other => {}
                Step::End => self.end(None),
                Step::Damaged(damage) => self.end(Some(damage)),
            }
        }
    }
}

/// The messages of a bag in log-time order, across its files.
///
/// Damage in a file ends that file's messages (those before it have been
/// yielded) and is recorded once; the other files go on. After the iterator
/// returns `None`, [`Self::damage`] lists what was found.
pub struct Messages {
    streams: Vec<FileStream>,
    heads: Vec<Option<BagMessage>>,
    exhausted: Vec<bool>,
    damage: Vec<Damage>,
}

impl Messages {
    /// Damage found so far, one entry per damaged file, in the order found.
    /// Complete once iteration has ended.
    pub fn damage(&self) -> &[Damage] {
        &self.damage
    }
}

impl Iterator for Messages {
    type Item = BagMessage;

    fn next(&mut self) -> Option<BagMessage> {
        for (i, stream) in self.streams.iter_mut().enumerate() {
            if self.heads[i].is_some() || self.exhausted[i] {
                continue;
            }
            match stream.next() {
                Some(message) => self.heads[i] = Some(message),
                None => {
                    self.exhausted[i] = true;
                    if let Some(damage) = stream.damage.take() {
                        self.damage.push(damage);
                    }
                }
            }
        }
        let next = self
            .heads
            .iter()
            .enumerate()
            .filter_map(|(i, head)| head.as_ref().map(|m| (m.log_time_ns, i)))
            .min()?;
        self.heads[next.1].take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order_of_split_files() {
        let mut names = vec!["b_10.mcap", "b_2.mcap", "b_1.mcap", "a.mcap", "b_02x.mcap"];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            names,
            ["a.mcap", "b_1.mcap", "b_2.mcap", "b_02x.mcap", "b_10.mcap"]
        );
    }
}
