//! `DATA binary_compressed`: LZF-compressed, field-major data unpacked into
//! the point-major layout.

use super::*;

/// `DATA binary_compressed`: `u32` compressed size, `u32` uncompressed size,
/// LZF data holding each field's values for all points in turn.
pub(super) fn unpack_compressed(
    data: &[u8],
    fields: &[FieldDesc],
    points: u64,
    need: u64,
    data_length: impl Fn(usize) -> FormatError,
) -> Result<Vec<u8>, FormatError> {
    let (Some(compressed), Some(uncompressed)) = (
        data.first_chunk::<4>().map(|b| u32::from_le_bytes(*b)),
        data.get(4..).and_then(<[u8]>::first_chunk::<4>),
    ) else {
        return Err(err(
            "DATA",
            None,
            "8 bytes of compressed and uncompressed sizes",
            format!("{} bytes", data.len()),
        ));
    };
    let uncompressed = u32::from_le_bytes(*uncompressed);
    if u64::from(uncompressed) != need {
        return Err(err(
            "DATA",
            None,
            format!("an uncompressed size of {need} bytes (points x point size)"),
            uncompressed.to_string(),
        ));
    }
    let body = data
        .get(8..)
        .and_then(|d| d.get(..compressed as usize))
        .ok_or_else(|| {
            err(
                "DATA",
                None,
                format!("{compressed} bytes of compressed data"),
                format!("{}", data.len().saturating_sub(8)),
            )
        })?;
    // need == uncompressed fits a u32, so a usize.
    let need = uncompressed as usize;
    let soa =
        lzf_decompress(body, need).map_err(|reason| err("DATA", None, "valid LZF data", reason))?;
    if soa.len() != need {
        return Err(data_length(soa.len()));
    }
    // Interleave: field i's values for all points sit in one block.
    let points = points as usize;
    let point_step: usize = fields
        .iter()
        .map(|f| datatype::size(f.datatype).unwrap_or(0) as usize * f.count as usize)
        .sum();
    let mut out = vec![0u8; need];
    let mut block = 0;
    for field in fields {
        let width = datatype::size(field.datatype).unwrap_or(0) as usize * field.count as usize;
        let offset = field.offset as usize;
        if width == 0 {
            continue;
        }
        let src = soa.get(block..block + width * points).unwrap_or_default();
        for (p, value) in src.chunks_exact(width).enumerate() {
            let start = p * point_step + offset;
            if let Some(dst) = out.get_mut(start..start + width) {
                dst.copy_from_slice(value);
            }
        }
        block += width * points;
    }
    Ok(out)
}

/// Decompresses `liblzf` data, refusing to produce more than `limit` bytes.
///
/// The format is a sequence of runs: a control byte below 32 copies the next
/// `ctrl + 1` bytes; any other is a back reference of length
/// `(ctrl >> 5) + 2` (plus a following byte when `ctrl >> 5 == 7`) to
/// `((ctrl & 31) << 8) + next byte + 1` bytes back in the output.
pub fn lzf_decompress(input: &[u8], limit: usize) -> Result<Vec<u8>, String> {
    // A back reference of 3 input bytes yields at most 264 output bytes, so
    // the output is bounded by the input too.
    let mut out = Vec::with_capacity(limit.min(input.len().saturating_mul(88)));
    let mut i = 0;
    while i < input.len() {
        let ctrl = usize::from(input[i]);
        i += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            let literal = input
                .get(i..i + len)
                .ok_or_else(|| format!("a literal run past the end of the data at byte {i}"))?;
            if out.len() + len > limit {
                return Err(format!("more than {limit} bytes"));
            }
            out.extend_from_slice(literal);
            i += len;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += usize::from(
                    *input
                        .get(i)
                        .ok_or_else(|| "a back reference cut short at the end".to_string())?,
                );
                i += 1;
            }
            let low = usize::from(
                *input
                    .get(i)
                    .ok_or_else(|| "a back reference cut short at the end".to_string())?,
            );
            i += 1;
            let distance = ((ctrl & 0x1f) << 8) + low + 1;
            let len = len + 2;
            let start = out.len().checked_sub(distance).ok_or_else(|| {
                format!(
                    "a back reference {distance} bytes back after {} bytes of output",
                    out.len()
                )
            })?;
            if out.len() + len > limit {
                return Err(format!("more than {limit} bytes"));
            }
            // The copy may overlap what it appends (a run), so byte by byte;
            // `k < out.len()` always (`out.len() == k + distance`).
            for k in start..start + len {
                let b = out.get(k).copied().unwrap_or_default();
                out.push(b);
            }
        }
    }
    Ok(out)
}
