//! A chunk decompressed whole into a reused buffer and checked against its
//! CRC before any of its records is parsed.

use super::*;

/// Decompresses and checks chunks, reusing its buffer and zstd context.
#[derive(Default)]
pub(super) struct ChunkDecoder {
    pub(super) buffer: Vec<u8>,
    pub(super) zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl ChunkDecoder {
    /// Decodes one chunk record's body (everything after opcode and length)
    /// into its messages. The CRC is checked over the whole decompressed
    /// chunk before any record in it is parsed; nothing allocated exceeds
    /// [`MAX_CHUNK_BYTES`] whatever the header says.
    pub(super) fn decode(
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
