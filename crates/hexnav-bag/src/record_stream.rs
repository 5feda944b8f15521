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

/// What is learned about a file at open, without decoding any chunk.
pub struct FileProbe {
    /// The file.
    pub path: PathBuf,
    /// Its summary section, when it has one that is readable and matches
    /// its CRC.
    pub summary: Option<Summary>,
    /// Where the summary's chunk index says each chunk record starts, and its
    /// length; `None` without a trustworthy index. The record pass checks
    /// the file against it, so a corrupted record header cannot hide a chunk.
    pub indexed_chunks: Option<HashMap<u64, u64>>,
    /// Earliest log time of each unit (chunk or loose message) of the data
    /// section, in file order, up to the first damage.
    pub unit_start_ns: Vec<u64>,
}

/// Opens `path`, checks the magic and reads what the file says about
/// itself. A file cut short inside its magic is accepted (its damage shows
/// when reading); any other start is [`BagError::NotMcap`].
pub fn probe(path: &Path) -> Result<FileProbe, BagError> {
    let io_error = |source: io::Error| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = File::open(path).map_err(io_error)?;
    let len = file.metadata().map_err(io_error)?.len();
    let mut magic = [0u8; 8];
    let got = read_up_to(&mut file, &mut magic).map_err(io_error)?;
    if magic[..got] != MAGIC[..got] {
        return Err(BagError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let summary = read_summary(&mut file, len).filter(|_| summary_crc_matches(&mut file, len));
    let indexed_chunks = summary.as_ref().and_then(|summary| {
        let counted = summary.stats.as_ref().map(|s| s.chunk_count as usize);
        let complete = match counted {
            Some(count) => count == summary.chunk_indexes.len(),
            None => !summary.chunk_indexes.is_empty(),
        };
        complete.then(|| {
            summary
                .chunk_indexes
                .iter()
                .map(|c| (c.chunk_start_offset, c.chunk_length))
                .collect()
        })
    });
    let unit_start_ns = scan_unit_starts(file, len);
    Ok(FileProbe {
        path: path.to_path_buf(),
        summary,
        indexed_chunks,
        unit_start_ns,
    })
}

/// Footer record and end magic: opcode, length, summary start, summary
/// offset start, CRC, magic.
const FOOTER_AND_MAGIC_LEN: u64 = 1 + 8 + 8 + 8 + 4 + 8;

/// Whether the summary section matches the CRC in the footer (a CRC of 0
/// means the writer did not compute one).
fn summary_crc_matches(file: &mut File, len: u64) -> bool {
    let Some(footer_start) = len.checked_sub(FOOTER_AND_MAGIC_LEN) else {
        return false;
    };
    let mut footer = [0u8; FOOTER_AND_MAGIC_LEN as usize];
    if file.seek(SeekFrom::Start(footer_start)).is_err()
        || read_up_to(file, &mut footer).ok() != Some(footer.len())
    {
        return false;
    }
    let field = |at: usize| {
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(&footer[at..at + 8]);
        u64::from_le_bytes(bytes)
    };
    let summary_start = field(9);
    let mut crc = [0u8; 4];
    crc.copy_from_slice(&footer[25..29]);
    let stored = u32::from_le_bytes(crc);
    if footer[0] != op::FOOTER || footer[29..] != *MAGIC {
        return false;
    }
    if stored == 0 || summary_start == 0 {
        return true;
    }
    // The CRC covers the summary section and the footer up to its CRC field.
    let covered_end = footer_start + 25;
    if summary_start < MAGIC.len() as u64 || summary_start > footer_start {
        return false;
    }
    let mut remaining = covered_end - summary_start;
    if file.seek(SeekFrom::Start(summary_start)).is_err() {
        return false;
    }
    let mut hasher = crc32fast::Hasher::new();
    let mut buf = vec![0u8; 64 * 1024];
    while remaining > 0 {
        let want = remaining.min(buf.len() as u64) as usize;
        if read_up_to(file, &mut buf[..want]).ok() != Some(want) {
            return false;
        }
        hasher.update(&buf[..want]);
        remaining -= want as u64;
    }
    hasher.finalize() == stored
}

/// Reads until `buf` is full or the file ends; returns the bytes read.
fn read_up_to(source: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match source.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// One read, retried on `Interrupted`.
fn read_once(source: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    loop {
        match source.read(buf) {
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            other => return other,
        }
    }
}

/// The summary section, or `None` when there is none or it cannot be read
/// (a truncated file has no footer; that damage is reported by the pass).
fn read_summary(file: &mut File, len: u64) -> Option<Summary> {
    let limit = usize::try_from(len)
        .unwrap_or(usize::MAX)
        .min(MAX_CHUNK_BYTES + RECORD_OVERHEAD_BYTES);
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(len)
            .with_record_length_limit(limit),
    );
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            SummaryReadEvent::ReadRequest(n) => {
                let got = read_once(file, reader.insert(n)).ok()?;
                reader.notify_read(got);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to).ok()?;
                reader.notify_seeked(pos);
            }
        }
    }
    reader.finish()
}

/// Walks the data section's record headers (seeking over bodies) and
/// returns the earliest log time of each chunk and loose message. Stops at
/// the data end record, the footer, or the first record that does not fit
/// in the file.
fn scan_unit_starts(file: File, len: u64) -> Vec<u64> {
    let mut source = BufReader::with_capacity(16 * 1024, file);
    let mut starts = Vec::new();
    if source.seek(SeekFrom::Start(MAGIC.len() as u64)).is_err() {
        return starts;
    }
    let mut pos = MAGIC.len() as u64;
    loop {
        let mut prefix = [0u8; RECORD_PREFIX_LEN as usize];
        if pos.saturating_add(RECORD_PREFIX_LEN) > len
            || read_up_to(&mut source, &mut prefix).ok() != Some(prefix.len())
        {
            break;
        }
        let opcode = prefix[0];
        let mut body_len = [0u8; 8];
        body_len.copy_from_slice(&prefix[1..]);
        let body_len = u64::from_le_bytes(body_len);
        let body_start = pos + RECORD_PREFIX_LEN;
        let Some(next) = body_start.checked_add(body_len).filter(|&next| next <= len) else {
            break;
        };
        // Bytes of the body to read: a chunk starts with its start time, a
        // message with channel (2), sequence (4), log time (8).
        let (wanted, time_at) = match opcode {
            op::CHUNK => (8, 0),
            op::MESSAGE => (14, 6),
            op::DATA_END | op::FOOTER => break,
            _ => (0, 0),
        };
        if body_len < wanted {
            break;
        }
        let mut head = [0u8; 14];
        if wanted > 0 {
            let head = &mut head[..wanted as usize];
            if read_up_to(&mut source, head).ok() != Some(head.len()) {
                break;
            }
            let mut time = [0u8; 8];
            time.copy_from_slice(&head[time_at..time_at + 8]);
            starts.push(u64::from_le_bytes(time));
        }
        let skip = next - (body_start + wanted);
        match i64::try_from(skip) {
            Ok(skip) if source.seek_relative(skip).is_ok() => {}
            _ => break,
        }
        pos = next;
    }
    starts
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
    file_len: u64,
    source: BufReader<File>,
    /// Bytes handed to `outer` so far.
    bytes_read: u64,
    outer: LinearReader,
    /// Where the next top-level record starts.
    next_record_offset: u64,
    /// Where the last top-level record read starts.
    last_record_offset: u64,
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

/// Decompresses and checks chunks, reusing its buffer and zstd context.
#[derive(Default)]
struct ChunkDecoder {
    buffer: Vec<u8>,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl ChunkDecoder {
    /// Decodes one chunk record's body (everything after opcode and length)
    /// into its messages. The CRC is checked over the whole decompressed
    /// chunk before any record in it is parsed; nothing allocated exceeds
    /// [`MAX_CHUNK_BYTES`] whatever the header says.
    fn decode(
        &mut self,
        body: &[u8],
        channels: &mut ChannelAccumulator<'static>,
        channels_in_order: &mut Vec<Arc<Channel<'static>>>,
    ) -> Result<Vec<RawMessage>, DamageKind> {
        let Record::Chunk { header, data } =
            mcap::parse_record(op::CHUNK, body).map_err(|e| DamageKind::from_mcap(&e))?
        else {
            return Err(DamageKind::Malformed("chunk record does not parse".into()));
        };
        let claimed = usize::try_from(header.uncompressed_size)
            .ok()
            .filter(|&n| n <= MAX_CHUNK_BYTES)
            .ok_or_else(|| {
                DamageKind::Malformed(format!(
                    "chunk claims {} uncompressed bytes",
                    header.uncompressed_size
                ))
            })?;
        let decompressed: &[u8] = match header.compression.as_str() {
            "" => &data,
            "zstd" => {
                self.buffer.clear();
                self.buffer.reserve(claimed);
                let zstd = match &mut self.zstd {
                    Some(zstd) => zstd,
                    None => self.zstd.insert(
                        zstd::bulk::Decompressor::new()
                            .map_err(|e| DamageKind::Malformed(format!("zstd: {e}")))?,
                    ),
                };
                zstd.decompress_to_buffer(&data, &mut self.buffer)
                    .map_err(|e| DamageKind::Malformed(format!("zstd: {e}")))?;
                &self.buffer
            }
            "lz4" => {
                self.buffer.clear();
                self.buffer.reserve(claimed);
                let decoder = lz4::Decoder::new(&data[..])
                    .map_err(|e| DamageKind::Malformed(format!("lz4: {e}")))?;
                decoder
                    .take(claimed as u64 + 1)
                    .read_to_end(&mut self.buffer)
                    .map_err(|e| DamageKind::Malformed(format!("lz4: {e}")))?;
                &self.buffer
            }
            other => return Err(DamageKind::UnsupportedCompression(other.to_string())),
        };
        if decompressed.len() != claimed {
            return Err(DamageKind::Malformed(format!(
                "chunk holds {} bytes, its header says {claimed}",
                decompressed.len()
            )));
        }
        if header.uncompressed_crc != 0 {
            let computed = crc32fast::hash(decompressed);
            if computed != header.uncompressed_crc {
                return Err(DamageKind::BadChunkCrc {
                    stored: header.uncompressed_crc,
                    computed,
                });
            }
        }
        let mut messages = Vec::new();
        let mut rest = decompressed;
        while !rest.is_empty() {
            let malformed = || DamageKind::Malformed("chunk ends inside a record".into());
            let (prefix, after) = rest
                .split_first_chunk::<{ RECORD_PREFIX_LEN as usize }>()
                .ok_or_else(malformed)?;
            let (opcode, len) = prefix.split_first().ok_or_else(malformed)?;
            let len = len
                .try_into()
                .map(u64::from_le_bytes)
                .ok()
                .and_then(|len| usize::try_from(len).ok())
                .filter(|&len| len <= after.len())
                .ok_or_else(malformed)?;
            let (record, remaining) = after.split_at(len);
            rest = remaining;
            if matches!(*opcode, op::MESSAGE | op::SCHEMA | op::CHANNEL) {
                let record =
                    mcap::parse_record(*opcode, record).map_err(|e| DamageKind::from_mcap(&e))?;
                handle_record(record, channels, channels_in_order, &mut messages)?;
            }
        }
        Ok(messages)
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
