//! A chunk decompressed whole into a reused buffer and checked against its
//! CRC before any of its records is parsed.
//!
//! The `mcap` crate's sans-IO reader can do this too (fed one chunk record
//! at a time, with `prevalidate_chunk_crcs`), but `benches/read.rs`
//! measured it slower, medians of 10 alternating runs: 16 MiB of
//! uncompressed chunks took 38 % longer (5.3 ms, here 3.9), of zstd chunks
//! 11 % (21.5 ms, here 19.3), the bundled bags 24 % (72 ms, here 58); lz4
//! came out even (16.6 ms). It copies each chunk record into its own
//! buffer, zero-fills the chunk's decompressed size before decoding into it,
//! and decodes zstd through a streaming context; here an uncompressed
//! chunk's records are read where they lie and zstd is decoded in one call.

use super::*;

/// Decompresses and checks chunks, reusing its buffer and zstd context.
#[derive(Default)]
pub(super) struct ChunkDecoder {
    buffer: Vec<u8>,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl ChunkDecoder {
    /// Decodes one chunk record's body (everything after opcode and length)
    /// into its messages, registering its schemas and channels. The CRC is
    /// checked over the whole decompressed chunk before any record in it is
    /// parsed; nothing allocated exceeds [`MAX_CHUNK_BYTES`] whatever the
    /// header says.
    pub(super) fn decode(
        &mut self,
        body: &[u8],
        channels: &mut Channels,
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
        let mut rest = self.decompress(&header.compression, &data, claimed)?;
        if rest.len() != claimed {
            return Err(DamageKind::Malformed(format!(
                "chunk holds {} bytes, its header says {claimed}",
                rest.len()
            )));
        }
        if header.uncompressed_crc != 0 {
            let computed = crc32fast::hash(rest);
            if computed != header.uncompressed_crc {
                return Err(DamageKind::BadChunkCrc {
                    stored: header.uncompressed_crc,
                    computed,
                });
            }
        }
        let mut messages = Vec::new();
        while !rest.is_empty() {
            let (opcode, record, after) = split_record(rest)?;
            channels.add(opcode, record, &mut messages)?;
            rest = after;
        }
        Ok(messages)
    }

    /// The chunk's records: `data` itself when it is not compressed, else
    /// what it decompresses to (at most one byte more than `claimed`).
    fn decompress<'a>(
        &'a mut self,
        compression: &str,
        data: &'a [u8],
        claimed: usize,
    ) -> Result<&'a [u8], DamageKind> {
        self.buffer.clear();
        match compression {
            "" => return Ok(data),
            "zstd" => {
                self.buffer.reserve(claimed);
                let zstd = match &mut self.zstd {
                    Some(zstd) => zstd,
                    None => self.zstd.insert(
                        zstd::bulk::Decompressor::new()
                            .map_err(|e| DamageKind::Malformed(format!("zstd: {e}")))?,
                    ),
                };
                zstd.decompress_to_buffer(data, &mut self.buffer)
                    .map_err(|e| DamageKind::Malformed(format!("zstd: {e}")))?;
            }
            "lz4" => {
                self.buffer.reserve(claimed);
                lz4::Decoder::new(data)
                    .and_then(|decoder| {
                        decoder
                            .take(claimed as u64 + 1)
                            .read_to_end(&mut self.buffer)
                    })
                    .map_err(|e| DamageKind::Malformed(format!("lz4: {e}")))?;
            }
            other => return Err(DamageKind::UnsupportedCompression(other.to_string())),
        }
        Ok(&self.buffer)
    }
}

/// The first record of a chunk's records: its opcode, its body, and the
/// records after it.
fn split_record(records: &[u8]) -> Result<(u8, &[u8], &[u8]), DamageKind> {
    let malformed = || DamageKind::Malformed("chunk ends inside a record".into());
    let (prefix, after) = records
        .split_first_chunk::<{ RECORD_PREFIX_LEN as usize }>()
        .ok_or_else(malformed)?;
    let (&opcode, len) = prefix.split_first().ok_or_else(malformed)?;
    let len = len
        .try_into()
        .map(u64::from_le_bytes)
        .ok()
        .and_then(|len| usize::try_from(len).ok())
        .filter(|&len| len <= after.len())
        .ok_or_else(malformed)?;
    let (record, rest) = after.split_at(len);
    Ok((opcode, record, rest))
}
