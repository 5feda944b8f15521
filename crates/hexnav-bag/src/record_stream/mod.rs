//! One MCAP file, read front to back: the probe at open (magic, summary, the
//! start time of every chunk and loose message) and the record pass that
//! turns chunks into messages.
//!
//! Records come through the `mcap` crate's sans-IO reader over a buffered
//! file, so memory follows the largest chunk, not the file, and nothing is
//! mapped (a bag still being written or cut short cannot fault the process).
//! Each chunk is decompressed whole here, with the zstd and lz4 crates the
//! `mcap` crate uses, into one reused buffer, and its CRC checked before any
//! of its records is parsed: a chunk comes out complete and verified, or not
//! at all.

use std::collections::HashMap;
use std::fs::File;
use std::io::{self, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::read::ChannelAccumulator;
use mcap::records::{op, MessageHeader, Record};
use mcap::sans_io::{
    LinearReadEvent, LinearReader, LinearReaderOptions, SummaryReadEvent, SummaryReader,
    SummaryReaderOptions,
};
use mcap::{Channel, Summary, MAGIC};

use super::error::{BagError, Damage, DamageKind};

mod chunk;
mod probe;

use chunk::*;
pub use probe::*;

/// Opcode and length in front of every record.
const RECORD_PREFIX_LEN: u64 = 9;

/// Read buffer for the record pass: large enough that small records do not
/// cost a system call each.
const READ_BUFFER_BYTES: usize = 256 * 1024;

/// The largest record or chunk (compressed or not) read; a larger one, or a
/// header claiming one, is damage. Real writers close chunks at 1-4 MiB, or
/// at one message if that is larger.
pub const MAX_CHUNK_BYTES: usize = 1 << 30;

/// A record's opcode, length and chunk header fit in this much on top of
/// its contents.
const RECORD_OVERHEAD_BYTES: usize = 4096;

/// The most requested from the reader's buffer in one read: it zero-fills
/// what it is asked for, so a length field that lies is not paid for up
/// front.
const MAX_READ_BYTES: u64 = 16 << 20;

/// A message as read, before its channel is turned into a topic.
pub struct RawMessage {
    /// Its channel (and through it the schema).
    pub channel: Arc<Channel<'static>>,
    /// Channel id, sequence and times.
    pub header: MessageHeader,
    /// The payload.
    pub data: Vec<u8>,
}

/// One step of the record pass.
pub enum Step {
    /// The messages of one unit (a chunk or a loose message), in file order.
    Unit(Vec<RawMessage>),
    /// A record without messages.
    Other,
    /// The end of the file, reached cleanly.
    End,
    /// Damage; the pass is over.
    Damaged(Damage),
}

/// Reads one MCAP file's records front to back.
pub struct RecordPass {
    path: PathBuf,
    file_len: u64,
    source: BufReader<File>,
    /// Bytes handed to `outer` so far.
    bytes_read: u64,
    outer: LinearReader,
    /// Where the next top-level record starts.
    next_record_offset: u64,
    /// Where the last top-level record read starts.
    last_record_offset: u64,
    /// The opcode of the last top-level record read.
    last_opcode: Option<u8>,
    channels: ChannelAccumulator<'static>,
    channels_in_order: Vec<Arc<Channel<'static>>>,
    indexed_chunks: Option<HashMap<u64, u64>>,
    chunks: ChunkDecoder,
    finished: bool,
}

impl RecordPass {
    /// Opens `path` for a pass from its first record, checking chunk records
    /// against `indexed_chunks` (see [`FileProbe::indexed_chunks`]).
    pub fn open(path: &Path, indexed_chunks: Option<HashMap<u64, u64>>) -> Result<Self, BagError> {
        let io_error = |source: io::Error| BagError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(|source| {
            if source.kind() == io::ErrorKind::NotFound {
                BagError::MissingFile {
                    path: path.to_path_buf(),
                }
            } else {
                io_error(source)
            }
        })?;
        let file_len = file.metadata().map_err(io_error)?.len();
        let limit = usize::try_from(file_len)
            .unwrap_or(usize::MAX)
            .min(MAX_CHUNK_BYTES + RECORD_OVERHEAD_BYTES);
        let outer = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_check_finishes_after_end_magic(true)
                .with_record_length_limit(limit),
        );
        Ok(Self {
            path: path.to_path_buf(),
            file_len,
            source: BufReader::with_capacity(READ_BUFFER_BYTES, file),
            bytes_read: 0,
            outer,
            next_record_offset: MAGIC.len() as u64,
            last_record_offset: 0,
            last_opcode: None,
            channels: ChannelAccumulator::default(),
            channels_in_order: Vec::new(),
            indexed_chunks,
            chunks: ChunkDecoder::default(),
            finished: false,
        })
    }

    /// The damage record for `kind` at `offset` in this file.
    pub fn damage_at(&self, offset: u64, kind: DamageKind) -> Damage {
        Damage {
            path: self.path.clone(),
            offset: offset.min(self.file_len),
            file_len: self.file_len,
            kind,
        }
    }

    /// Where the last record read starts.
    pub fn last_record_offset(&self) -> u64 {
        self.last_record_offset
    }

    /// Every channel met so far, in the order they were met.
    pub fn channels_in_order(&self) -> &[Arc<Channel<'static>>] {
        &self.channels_in_order
    }

    fn fail(&mut self, offset: u64, kind: DamageKind) -> Step {
        self.finished = true;
        Step::Damaged(self.damage_at(offset, kind))
    }

    /// Reads the next record.
    pub fn next_step(&mut self) -> Step {
        if self.finished {
            return Step::End;
        }
        loop {
            let Some(event) = self.outer.next_event() else {
                self.finished = true;
                return Step::End;
            };
            let (opcode, data) = match event {
                Err(error) => {
                    let offset = self.next_record_offset;
                    let kind = match error {
                        // The magic at the start was checked at open, so a
                        // bad magic here is at the end; a short file cut
                        // inside its first magic is truncated.
                        mcap::McapError::BadMagic if offset <= MAGIC.len() as u64 => {
                            DamageKind::Truncated
                        }
                        ref other => DamageKind::from_mcap(other),
                    };
                    return self.fail(offset, kind);
                }
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    // Ask for no more than the file can still hold (a file
                    // still being written may hold more: read on in steps).
                    let left = self.file_len.saturating_sub(self.bytes_read);
                    let n = (n as u64).min(left.max(64 * 1024)).min(MAX_READ_BYTES) as usize;
                    match read_once(&mut self.source, self.outer.insert(n)) {
                        Ok(got) => {
                            self.bytes_read += got as u64;
                            self.outer.notify_read(got);
                        }
                        Err(error) => {
                            let offset = self.next_record_offset;
                            return self.fail(offset, DamageKind::Io(error.to_string()));
                        }
                    }
                    continue;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
            };
            let offset = self.next_record_offset;
            let record_len = RECORD_PREFIX_LEN + data.len() as u64;
            self.last_record_offset = offset;
            self.next_record_offset = offset + record_len;
            let previous = self.last_opcode.replace(opcode);
            if let Some(problem) = out_of_place(opcode, previous) {
                return self.fail(offset, DamageKind::Malformed(problem.to_string()));
            }
            if let Some(index) = &self.indexed_chunks {
                let indexed_len = index.get(&offset).copied();
                let problem = match (opcode == op::CHUNK, indexed_len) {
                    (true, Some(len)) if len == record_len => None,
                    (true, _) => Some("a chunk record the summary's chunk index does not list"),
                    (false, Some(_)) => Some("the summary's chunk index puts a chunk here"),
                    (false, None) => None,
                };
                if let Some(problem) = problem {
                    return self.fail(offset, DamageKind::Malformed(problem.to_string()));
                }
            }
            let result = match opcode {
                op::CHUNK => self
                    .chunks
                    .decode(data, &mut self.channels, &mut self.channels_in_order)
                    .map(Step::Unit),
                op::MESSAGE | op::SCHEMA | op::CHANNEL => match mcap::parse_record(opcode, data) {
                    Ok(record) => {
                        let mut messages = Vec::new();
                        handle_record(
                            record,
                            &mut self.channels,
                            &mut self.channels_in_order,
                            &mut messages,
                        )
                        .map(|()| {
                            if opcode == op::MESSAGE {
                                Step::Unit(messages)
                            } else {
                                Step::Other
                            }
                        })
                    }
                    Err(error) => Err(DamageKind::from_mcap(&error)),
                },
                _ => Ok(Step::Other),
            };
            return match result {
                Ok(step) => step,
                Err(kind) => self.fail(offset, kind),
            };
        }
    }
}

/// A record that cannot stand where it does: the reserved opcode 0, or
/// message index records after anything but a chunk or its other indexes
/// (writers put a chunk's indexes right behind it: what precedes them was
/// a chunk whose opcode was damaged, and skipping it as an unknown record
/// would drop its messages unnoticed when no summary lists the chunks).
fn out_of_place(opcode: u8, previous: Option<u8>) -> Option<&'static str> {
    if opcode == 0 {
        return Some("a record with the reserved opcode 0x00");
    }
    let follows_chunk = matches!(previous, Some(op::CHUNK | op::MESSAGE_INDEX));
    (opcode == op::MESSAGE_INDEX && !follows_chunk)
        .then_some("message index records that follow no chunk (a damaged chunk record?)")
}

/// Registers a schema or channel, or resolves a message's channel and
/// appends the message to `messages`.
fn handle_record(
    record: Record<'_>,
    channels: &mut ChannelAccumulator<'static>,
    channels_in_order: &mut Vec<Arc<Channel<'static>>>,
    messages: &mut Vec<RawMessage>,
) -> Result<(), DamageKind> {
    let malformed = |error: mcap::McapError| DamageKind::Malformed(error.to_string());
    match record {
        Record::Schema { header, data } => channels
            .add_schema_from_slice(header, &data)
            .map_err(malformed),
        Record::Channel(channel) => {
            let id = channel.id;
            let is_new = channels.get(id).is_none();
            channels.add_channel(channel).map_err(malformed)?;
            if is_new {
                if let Some(channel) = channels.get(id) {
                    channels_in_order.push(channel);
                }
            }
            Ok(())
        }
        Record::Message { header, data } => {
            let channel = channels.get(header.channel_id).ok_or_else(|| {
                DamageKind::Malformed(format!("message on unknown channel {}", header.channel_id))
            })?;
            messages.push(RawMessage {
                channel,
                header,
                data: data.into_owned(),
            });
            Ok(())
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_scan_sees_chunks_and_loose_messages() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("loose.mcap");
        {
            let file = std::io::BufWriter::new(File::create(&path).unwrap());
            let mut writer = mcap::WriteOptions::new()
                .use_chunks(false)
                .create(file)
                .unwrap();
            let channel = writer
                .add_channel(0, "/t", "cdr", &Default::default())
                .unwrap();
            for (i, t) in [30u64, 10, 20].into_iter().enumerate() {
                let header = MessageHeader {
                    channel_id: channel,
                    sequence: i as u32,
                    log_time: t,
                    publish_time: t,
                };
                writer.write_to_known_channel(&header, &[1, 2, 3]).unwrap();
            }
            writer.finish().unwrap();
        }
        let probe = probe(&path).unwrap();
        assert_eq!(probe.unit_start_ns, [30, 10, 20]);
        assert!(probe.summary.is_some());
    }
}
