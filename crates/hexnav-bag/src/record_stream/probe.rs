//! The probe at open: the magic, the summary section (checked against its
//! CRC), and the start time of every chunk and loose message from a scan of
//! the record headers.

use super::*;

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
    let summary = read_summary(&mut file, len)
        .filter(|&(_, start)| summary_crc_matches(&mut file, len, start))
        .map(|(summary, _)| summary);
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

/// A data end record with no data section CRC: the `mcap` crate checks the
/// summary CRC over what follows one.
const DATA_END_WITHOUT_CRC: [u8; 13] = [op::DATA_END, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0];

/// Whether the summary section from `summary_start` to the end of the file
/// reads as records and matches the CRC in the footer (a CRC of 0 means the
/// writer did not compute one).
pub(super) fn summary_crc_matches(file: &mut File, len: u64, summary_start: u64) -> bool {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_emit_chunks(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(record_length_limit(len.saturating_sub(summary_start))),
    );
    reader
        .insert(DATA_END_WITHOUT_CRC.len())
        .copy_from_slice(&DATA_END_WITHOUT_CRC);
    reader.notify_read(DATA_END_WITHOUT_CRC.len());
    if file.seek(SeekFrom::Start(summary_start)).is_err() {
        return false;
    }
    while let Some(event) = reader.next_event() {
        match event {
            Err(_) => return false,
            Ok(LinearReadEvent::ReadRequest(n)) => match read_once(file, reader.insert(n)) {
                Ok(got) => reader.notify_read(got),
                Err(_) => return false,
            },
            Ok(LinearReadEvent::Record { .. }) => {}
        }
    }
    true
}

/// Reads until `buf` is full or the file ends; returns the bytes read.
pub(super) fn read_up_to(source: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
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
pub(super) fn read_once(source: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    loop {
        match source.read(buf) {
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            other => return other,
        }
    }
}

/// The summary section and where it starts, or `None` when there is none or
/// it cannot be read (a truncated file has no footer; that damage is
/// reported by the pass).
pub(super) fn read_summary(file: &mut File, len: u64) -> Option<(Summary, u64)> {
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(len)
            .with_record_length_limit(record_length_limit(len)),
    );
    // The reader seeks to the footer, then to the summary it names.
    let mut last_seek = 0;
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            SummaryReadEvent::ReadRequest(n) => {
                let got = read_once(file, reader.insert(n)).ok()?;
                reader.notify_read(got);
            }
            SummaryReadEvent::SeekRequest(to) => {
                last_seek = file.seek(to).ok()?;
                reader.notify_seeked(last_seek);
            }
        }
    }
    reader.finish().map(|summary| (summary, last_seek))
}

/// Walks the data section's record headers (seeking over bodies) and
/// returns the earliest log time of each chunk and loose message. Stops at
/// the data end record, the footer, or the first record that does not fit
/// in the file.
///
/// Hand-written: the `mcap` crate's readers take every byte of the file.
/// Done with its `LinearReader` (chunks whole, not decompressed) this scan
/// alone took 4.5 ms on the bundled bags (`benches/read.rs`,
/// `bundled_unit_starts_by_mcap_reader`, median of 8), the whole open with
/// this one 1.7 ms.
pub(super) fn scan_unit_starts(file: File, len: u64) -> Vec<u64> {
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
