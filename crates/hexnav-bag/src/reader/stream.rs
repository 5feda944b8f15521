//! The messages of every file, merged in log-time order.

use super::*;

/// One file's messages in log-time order.
pub(super) struct FileStream {
    pub(super) pass: RecordPass,
    pub(super) order: TimeOrder<BagMessage>,
    pub(super) topics_by_key: Arc<HashMap<TopicKey, Arc<TopicInfo>>>,
    pub(super) topics_by_channel: HashMap<u16, Arc<TopicInfo>>,
    pub(super) damage: Option<Damage>,
    pub(super) ended: bool,
}

impl FileStream {
    pub(super) fn topic_of(&mut self, channel: &Channel<'_>) -> Arc<TopicInfo> {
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

    pub(super) fn message(&mut self, raw: RawMessage) -> (u64, BagMessage) {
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

    pub(super) fn end(&mut self, damage: Option<Damage>) {
        self.damage = damage;
        self.ended = true;
        self.order.release_all();
    }

    pub(super) fn next(&mut self) -> Option<BagMessage> {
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
    pub(super) streams: Vec<FileStream>,
    pub(super) heads: Vec<Option<BagMessage>>,
    pub(super) exhausted: Vec<bool>,
    pub(super) damage: Vec<Damage>,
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
