//! Topics: each file's channels folded into one table by name, type and
//! encoding, with counts and QoS from the summary or `metadata.yaml`.

use super::*;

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
    pub(super) fn from_channel(channel: &Channel<'_>, message_count: Option<u64>) -> Self {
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
pub(super) type TopicKey = (String, String, String);

pub(super) fn channel_key(channel: &Channel<'_>) -> TopicKey {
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

/// Topics gathered over the files of a bag.
#[derive(Default)]
pub(super) struct TopicTable {
    pub(super) order: Vec<TopicKey>,
    pub(super) topics: HashMap<TopicKey, TopicInfo>,
}

impl TopicTable {
    pub(super) fn add(&mut self, channel: &Channel<'_>, count: Option<u64>) {
        let key = channel_key(channel);
        match self.topics.get_mut(&key) {
            Some(topic) => {
                topic.message_count = match (topic.message_count, count) {
                    (Some(a), Some(b)) => Some(a.saturating_add(b)),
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
    pub(super) fn fill_from_metadata(&mut self, metadata: &BagMetadata) {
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

    pub(super) fn finish(mut self) -> Vec<Arc<TopicInfo>> {
        self.order
            .iter()
            .filter_map(|key| self.topics.remove(key))
            .map(Arc::new)
            .collect()
    }
}
