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

mod files;
mod stream;
mod topics;

use files::*;
pub use stream::*;
pub use topics::*;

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
            .try_fold(0u64, |sum, c| c.map(|c| sum.saturating_add(c)))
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
