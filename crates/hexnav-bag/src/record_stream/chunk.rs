//! A chunk record's messages, through the `mcap` crate's sans-IO reader: fed
//! one chunk record at a time, it decompresses the chunk whole and checks its
//! CRC before yielding any record in it.

use super::*;

/// A chunk header's fixed fields (start and end time, uncompressed size and
/// CRC, the compression string's length, compressed size): the header is
/// this plus the compression string.
pub(super) const CHUNK_HEADER_FIXED_LEN: usize = 8 + 8 + 8 + 4 + 4 + 8;

/// Decodes chunk records, keeping one reader (its buffers and
/// decompression contexts) across them.
pub(super) struct ChunkDecoder {
    reader: LinearReader,
}

impl Default for ChunkDecoder {
    fn default() -> Self {
        let options = LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(MAX_CHUNK_BYTES);
        Self {
            reader: LinearReader::new_with_options(options),
        }
    }
}

impl ChunkDecoder {
    /// Decodes one chunk record's body (everything after opcode and length)
    /// into its messages, registering its schemas and channels. Nothing
    /// allocated exceeds [`MAX_CHUNK_BYTES`] whatever the header says.
    pub(super) fn decode(
        &mut self,
        body: &[u8],
        channels: &mut Channels,
    ) -> Result<Vec<RawMessage>, DamageKind> {
        let result = self.decode_in_reader(body, channels);
        if result.is_err() {
            // Part of the chunk may still be in the reader: start afresh.
            *self = Self::default();
        }
        result
    }

    fn decode_in_reader(
        &mut self,
        body: &[u8],
        channels: &mut Channels,
    ) -> Result<Vec<RawMessage>, DamageKind> {
        let Record::Chunk { header, data } =
            mcap::parse_record(op::CHUNK, body).map_err(|e| DamageKind::from_mcap(&e))?
        else {
            return Err(DamageKind::Malformed("chunk record does not parse".into()));
        };
        // The reader frames an uncompressed chunk's records by their
        // stored length, a compressed one's by the header's uncompressed
        // size: they must agree.
        if header.compression.is_empty() && data.len() as u64 != header.uncompressed_size {
            return Err(DamageKind::Malformed(format!(
                "uncompressed chunk of {} bytes, its header says {}",
                data.len(),
                header.uncompressed_size
            )));
        }
        // The reader gets the chunk record up to the end of its records
        // (bytes a damaged header leaves after them would be read as records
        // of an uncompressed chunk).
        let used = CHUNK_HEADER_FIXED_LEN + header.compression.len() + data.len();
        let used = body.get(..used).ok_or_else(|| {
            DamageKind::Malformed("chunk header and records overrun the record".into())
        })?;
        let total = RECORD_PREFIX_LEN as usize + used.len();
        let (prefix, rest) = self
            .reader
            .insert(total)
            .split_at_mut(RECORD_PREFIX_LEN as usize);
        prefix[0] = op::CHUNK;
        prefix[1..].copy_from_slice(&(used.len() as u64).to_le_bytes());
        rest.copy_from_slice(used);
        self.reader.notify_read(total);

        let mut messages = Vec::new();
        let mut framed = 0u64;
        // The reader asks for more once the chunk record is used up.
        while let Some(event) = self.reader.next_event() {
            match event.map_err(|e| DamageKind::from_mcap(&e))? {
                LinearReadEvent::Record { opcode, data } => {
                    framed += RECORD_PREFIX_LEN + data.len() as u64;
                    channels.add(opcode, data, &mut messages)?;
                }
                LinearReadEvent::ReadRequest(_) => break,
            }
        }
        // Short of the chunk's end, a record ran past it (caught by the CRC
        // unless the writer left it out) and the reader holds part of it.
        if framed != header.uncompressed_size {
            let claimed = header.uncompressed_size;
            return Err(DamageKind::Malformed(format!(
                "chunk records end after {framed} of the {claimed} bytes its header gives"
            )));
        }
        Ok(messages)
    }
}
