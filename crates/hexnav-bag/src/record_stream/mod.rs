//! One MCAP file, read front to back: the probe at open (magic, summary, the
//! start time of every chunk and loose message) and the record pass that
//! turns chunks into messages.
//!
//! Records come through the `mcap` crate's sans-IO reader over a buffered
//! file, so memory follows the largest chunk, not the file, and nothing is
//! mapped (a bag still being written or cut short cannot fault the process).
//! It checks the magic, the record lengths and the data and summary section
//! CRCs, and hands over each chunk record whole. Each chunk is decompressed
//! whole here, with the zstd and lz4 crates the `mcap` crate uses, into one
//! reused buffer, and its CRC checked before any of its records is parsed: a
//! chunk comes out complete and verified, or not at all (why not through the
//! crate's reader: see `chunk.rs`). Around the crate's reading this module
//! keeps what it does not do: the chunks as units (for log-time order), the
//! offset of each record (for damage), and the checks against the summary's
//! chunk index.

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

/// The record length limit for a reader of a file of `file_len` bytes.
fn record_length_limit(file_len: u64) -> usize {
    usize::try_from(file_len)
        .unwrap_or(usize::MAX)
        .min(MAX_CHUNK_BYTES + RECORD_OVERHEAD_BYTES)
}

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
    source: Source,
    outer: LinearReader,
    places: Places,
    channels: Channels,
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
        let outer = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_check_finishes_after_end_magic(true)
                .with_record_length_limit(record_length_limit(file_len)),
        );
        Ok(Self {
            path: path.to_path_buf(),
            source: Source {
                file_len,
                reader: BufReader::with_capacity(READ_BUFFER_BYTES, file),
                bytes_read: 0,
            },
            outer,
            places: Places {
                next_record_offset: MAGIC.len() as u64,
                last_record_offset: 0,
                last_opcode: None,
                indexed_chunks,
            },
            channels: Channels::default(),
            chunks: ChunkDecoder::default(),
            finished: false,
        })
    }

    /// The damage record for `kind` at `offset` in this file.
    pub fn damage_at(&self, offset: u64, kind: DamageKind) -> Damage {
        let file_len = self.source.file_len;
        Damage {
            path: self.path.clone(),
            offset: offset.min(file_len),
            file_len,
            kind,
        }
    }

    /// Where the last record read starts.
    pub fn last_record_offset(&self) -> u64 {
        self.places.last_record_offset
    }

    /// Every channel met so far, in the order they were met.
    pub fn channels_in_order(&self) -> &[Arc<Channel<'static>>] {
        &self.channels.in_order
    }

    /// Reads the next record.
    pub fn next_step(&mut self) -> Step {
        if self.finished {
            return Step::End;
        }
        match self.read_step() {
            Ok(Step::End) => {
                self.finished = true;
                Step::End
            }
            Ok(step) => step,
            Err((offset, kind)) => {
                self.finished = true;
                Step::Damaged(self.damage_at(offset, kind))
            }
        }
    }

    /// Feeds the reader until it yields a record, and decodes that; damage
    /// comes with the offset of the record it is in.
    fn read_step(&mut self) -> Result<Step, (u64, DamageKind)> {
        loop {
            let offset = self.places.next_record_offset;
            let at = |kind| (offset, kind);
            match self.outer.next_event() {
                None => return Ok(Step::End),
                Some(Err(error)) => return Err(at(classify(&error, offset))),
                Some(Ok(LinearReadEvent::ReadRequest(n))) => {
                    self.source
                        .fill(&mut self.outer, n)
                        .map_err(|error| at(DamageKind::Io(error.to_string())))?
                }
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    self.places.record(opcode, data.len()).map_err(at)?;
                    let step = match opcode {
                        op::CHUNK => self.chunks.decode(data, &mut self.channels).map(Step::Unit),
                        op::MESSAGE => {
                            let mut messages = Vec::with_capacity(1);
                            let added = self.channels.add(opcode, data, &mut messages);
                            added.map(|()| Step::Unit(messages))
                        }
                        _ => self
                            .channels
                            .add(opcode, data, &mut Vec::new())
                            .map(|()| Step::Other),
                    };
                    return step.map_err(at);
                }
            }
        }
    }
}

/// What an error of the top-level reader at `offset` means here.
fn classify(error: &mcap::McapError, offset: u64) -> DamageKind {
    match error {
        // The magic at the start was checked at open, so a bad magic here is
        // at the end; a short file cut inside its first magic is truncated.
        mcap::McapError::BadMagic if offset <= MAGIC.len() as u64 => DamageKind::Truncated,
        other => DamageKind::from_mcap(other),
    }
}

/// The file under a record pass.
struct Source {
    file_len: u64,
    reader: BufReader<File>,
    /// Bytes handed to the reader so far.
    bytes_read: u64,
}

impl Source {
    /// Answers the reader's request for `n` more bytes with one read.
    fn fill(&mut self, outer: &mut LinearReader, n: usize) -> io::Result<()> {
        // Ask for no more than the file can still hold (a file still being
        // written may hold more: read on in steps).
        let left = self.file_len.saturating_sub(self.bytes_read);
        let n = (n as u64).min(left.max(64 * 1024)).min(MAX_READ_BYTES) as usize;
        let got = read_once(&mut self.reader, outer.insert(n))?;
        self.bytes_read += got as u64;
        outer.notify_read(got);
        Ok(())
    }
}

/// Where the top-level records are, checked against what may stand there.
struct Places {
    /// Where the next top-level record starts.
    next_record_offset: u64,
    /// Where the last top-level record read starts.
    last_record_offset: u64,
    /// The opcode of the last top-level record read.
    last_opcode: Option<u8>,
    /// See [`FileProbe::indexed_chunks`].
    indexed_chunks: Option<HashMap<u64, u64>>,
}

impl Places {
    /// Notes a record with `body_len` bytes after its opcode and length at
    /// the next offset; refuses one that cannot stand there.
    fn record(&mut self, opcode: u8, body_len: usize) -> Result<(), DamageKind> {
        let offset = self.next_record_offset;
        let record_len = RECORD_PREFIX_LEN + body_len as u64;
        self.last_record_offset = offset;
        self.next_record_offset = offset + record_len;
        let previous = self.last_opcode.replace(opcode);
        let problem = out_of_place(opcode, previous).or_else(|| {
            let index = self.indexed_chunks.as_ref()?;
            match (opcode == op::CHUNK, index.get(&offset)) {
                (true, Some(&len)) if len == record_len => None,
                (true, _) => Some("a chunk record the summary's chunk index does not list"),
                (false, Some(_)) => Some("the summary's chunk index puts a chunk here"),
                (false, None) => None,
            }
        });
        match problem {
            Some(problem) => Err(DamageKind::Malformed(problem.to_string())),
            None => Ok(()),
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

/// The schemas and channels met so far, through the crate's accumulator
/// (which checks them), and the channels in the order met.
#[derive(Default)]
struct Channels {
    accumulator: ChannelAccumulator<'static>,
    in_order: Vec<Arc<Channel<'static>>>,
}

impl Channels {
    /// Registers a schema or channel record, or resolves a message record's
    /// channel and appends the message to `messages`; other records are
    /// passed over.
    fn add(
        &mut self,
        opcode: u8,
        data: &[u8],
        messages: &mut Vec<RawMessage>,
    ) -> Result<(), DamageKind> {
        if !matches!(opcode, op::MESSAGE | op::SCHEMA | op::CHANNEL) {
            return Ok(());
        }
        let record = mcap::parse_record(opcode, data).map_err(|e| DamageKind::from_mcap(&e))?;
        let malformed = |error: mcap::McapError| DamageKind::Malformed(error.to_string());
        match record {
            Record::Schema { header, data } => self
                .accumulator
                .add_schema_from_slice(header, &data)
                .map_err(malformed),
            Record::Channel(channel) => {
                let id = channel.id;
                let is_new = self.accumulator.get(id).is_none();
                self.accumulator.add_channel(channel).map_err(malformed)?;
                if let Some(channel) = self.accumulator.get(id).filter(|_| is_new) {
                    self.in_order.push(channel);
                }
                Ok(())
            }
            Record::Message { header, data } => {
                let channel = self.accumulator.get(header.channel_id).ok_or_else(|| {
                    let id = header.channel_id;
                    DamageKind::Malformed(format!("message on unknown channel {id}"))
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chunk header's fixed fields (start and end time, uncompressed size
    /// and CRC, the compression string's length, compressed size).
    const CHUNK_HEADER_FIXED_LEN: usize = 8 + 8 + 8 + 4 + 4 + 8;

    /// 30 messages of 100 bytes on one channel in chunks of about 1 KiB,
    /// with or without CRCs (chunks, data and summary section).
    fn written(compression: Option<mcap::Compression>, crcs: bool) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(1024))
            .calculate_chunk_crcs(crcs)
            .calculate_data_section_crc(crcs)
            .calculate_summary_section_crc(crcs)
            .create(&mut out)
            .unwrap();
        let channel = writer
            .add_channel(0, "/t", "cdr", &Default::default())
            .unwrap();
        for i in 0..30u32 {
            let header = MessageHeader {
                channel_id: channel,
                sequence: i,
                log_time: u64::from(i),
                publish_time: u64::from(i),
            };
            writer
                .write_to_known_channel(&header, &[i as u8; 100])
                .unwrap();
        }
        writer.finish().unwrap();
        drop(writer);
        out.into_inner()
    }

    /// Where each chunk record starts.
    fn chunk_offsets(bytes: &[u8]) -> Vec<usize> {
        let summary = Summary::read(bytes).unwrap().unwrap();
        let offsets: Vec<usize> = summary
            .chunk_indexes
            .iter()
            .map(|c| c.chunk_start_offset as usize)
            .collect();
        assert!(offsets.len() >= 3, "{} chunks", offsets.len());
        offsets
    }

    /// Probes `bytes` as a file and reads it: the log times read, and the
    /// damage if any.
    fn read_file(bytes: &[u8]) -> (FileProbe, Vec<u64>, Option<Damage>) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.mcap");
        std::fs::write(&path, bytes).unwrap();
        let probe = probe(&path).unwrap();
        let mut pass = RecordPass::open(&path, probe.indexed_chunks.clone()).unwrap();
        let mut times = Vec::new();
        loop {
            match pass.next_step() {
                Step::Unit(messages) => times.extend(messages.iter().map(|m| m.header.log_time)),
                Step::Other => {}
                Step::End => return (probe, times, None),
                Step::Damaged(damage) => return (probe, times, Some(damage)),
            }
        }
    }

    /// The log times in the first chunk of a file [`written`].
    fn first_chunk_times(bytes: &[u8]) -> Vec<u64> {
        let summary = Summary::read(bytes).unwrap().unwrap();
        let first = &summary.chunk_indexes[0];
        (first.message_start_time..=first.message_end_time).collect()
    }

    #[test]
    fn chunks_read_whole_with_and_without_crcs() {
        for compression in [
            None,
            Some(mcap::Compression::Zstd),
            Some(mcap::Compression::Lz4),
        ] {
            for crcs in [true, false] {
                let bytes = written(compression, crcs);
                let (probe, times, damage) = read_file(&bytes);
                assert_eq!(damage, None, "{compression:?} crcs {crcs}");
                assert_eq!(times, (0..30).collect::<Vec<u64>>());
                assert!(probe.indexed_chunks.is_some());
            }
        }
    }

    #[test]
    fn a_record_running_past_its_chunk_is_damage_without_crcs() {
        let bytes = written(None, false);
        let second = chunk_offsets(&bytes)[1];
        // The chunk's first record: after the chunk's opcode and length and
        // its header (no compression string).
        let first_record = second + 9 + CHUNK_HEADER_FIXED_LEN;
        let len_field = first_record + 1..first_record + 9;
        let mut longer = bytes.clone();
        let len = u64::from_le_bytes(longer[len_field.clone()].try_into().unwrap());
        longer[len_field].copy_from_slice(&(len + 5000).to_le_bytes());
        let (_, times, damage) = read_file(&longer);
        assert_eq!(times, first_chunk_times(&bytes));
        let damage = damage.expect("damage");
        assert_eq!(damage.offset, second as u64);
        assert!(
            matches!(&damage.kind, DamageKind::Malformed(m) if m.contains("chunk ends inside a record")),
            "{damage:?}"
        );
    }

    #[test]
    fn bytes_a_shrunk_compressed_size_leaves_are_not_read_as_records() {
        let bytes = written(None, false);
        let second = chunk_offsets(&bytes)[1];
        let size_field =
            second + 9 + CHUNK_HEADER_FIXED_LEN - 8..second + 9 + CHUNK_HEADER_FIXED_LEN;
        for shrink in [1u64, 5, 9, 100] {
            let mut shrunk = bytes.clone();
            let size = u64::from_le_bytes(shrunk[size_field.clone()].try_into().unwrap());
            shrunk[size_field.clone()].copy_from_slice(&(size - shrink).to_le_bytes());
            let (_, times, damage) = read_file(&shrunk);
            assert_eq!(times, first_chunk_times(&bytes), "shrunk by {shrink}");
            let damage = damage.expect("damage");
            assert_eq!(damage.offset, second as u64, "{damage:?}");
            assert!(
                matches!(damage.kind, DamageKind::Malformed(_)),
                "{damage:?}"
            );
        }
    }

    #[test]
    fn an_uncompressed_chunk_whose_header_gives_another_size_is_damage() {
        let bytes = written(None, false);
        let second = chunk_offsets(&bytes)[1];
        let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
        // After the chunk's opcode and length: start and end time, then the
        // uncompressed size; the records after the header.
        let size_at = second + 9 + 16;
        let records_at = second + 9 + CHUNK_HEADER_FIXED_LEN;
        let records_end = records_at + u64_at(&bytes, size_at) as usize;
        let mut last = records_at;
        while last + 9 + u64_at(&bytes, last + 1) as usize != records_end {
            last += 9 + u64_at(&bytes, last + 1) as usize;
        }
        let last_len = (records_end - last) as u64;
        // The size one record short, or one byte either way; and one record
        // short with that record running past the chunk, so that the reader
        // stops in it just where the header says the chunk ends.
        for (size_change, lengthen_last) in [(-1, false), (1, false), (-1, true)] {
            let mut changed = bytes.clone();
            let change = if lengthen_last { last_len as i64 } else { 1 };
            let size = u64_at(&bytes, size_at).wrapping_add_signed(size_change * change);
            changed[size_at..size_at + 8].copy_from_slice(&size.to_le_bytes());
            if lengthen_last {
                let len = u64_at(&bytes, last + 1) + 1000;
                changed[last + 1..last + 9].copy_from_slice(&len.to_le_bytes());
            }
            let (_, times, damage) = read_file(&changed);
            let case = format!("size {size_change:+} ({lengthen_last})");
            assert_eq!(times, first_chunk_times(&bytes), "{case}");
            let damage = damage.expect("damage");
            assert_eq!(damage.offset, second as u64, "{case}: {damage:?}");
            assert!(
                matches!(damage.kind, DamageKind::Malformed(_)),
                "{case}: {damage:?}"
            );
        }
    }

    #[test]
    fn any_byte_of_a_chunk_without_crcs_flipped_keeps_the_chunks_before() {
        for compression in [
            None,
            Some(mcap::Compression::Zstd),
            Some(mcap::Compression::Lz4),
        ] {
            let bytes = written(compression, false);
            let offsets = chunk_offsets(&bytes);
            let before = first_chunk_times(&bytes);
            for at in offsets[1]..offsets[2] {
                let mut flipped = bytes.clone();
                flipped[at] ^= 0xa5;
                let (_, times, _) = read_file(&flipped);
                assert_eq!(
                    times[..before.len()],
                    before,
                    "{compression:?} flip at {at}"
                );
            }
        }
    }

    #[test]
    fn a_summary_that_fails_its_crc_is_not_trusted() {
        for crcs in [true, false] {
            let bytes = written(Some(mcap::Compression::Zstd), crcs);
            let (probe, _, damage) = read_file(&bytes);
            assert!(damage.is_none());
            assert!(probe.summary.is_some() && probe.indexed_chunks.is_some());
            // The last byte before the footer: the summary offset records'
            // last, which the summary reader passes over.
            let footer_start = bytes.len() - (1 + 8 + 20 + 8);
            let mut flipped = bytes.clone();
            flipped[footer_start - 1] ^= 0x01;
            let (probe, times, damage) = read_file(&flipped);
            assert_eq!(times, (0..30).collect::<Vec<u64>>());
            if crcs {
                assert!(probe.summary.is_none() && probe.indexed_chunks.is_none());
                assert!(
                    matches!(
                        damage.as_ref().map(|d| &d.kind),
                        Some(DamageKind::BadSummaryCrc { .. })
                    ),
                    "{damage:?}"
                );
            } else {
                // No CRC to check: the summary is taken as it reads.
                assert!(probe.summary.is_some() && probe.indexed_chunks.is_some());
                assert_eq!(damage, None);
            }
        }
    }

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
