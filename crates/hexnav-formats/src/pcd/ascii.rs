//! `DATA ascii`: whitespace-separated values packed into the binary point
//! layout.

use super::*;

/// `DATA ascii`: one line per point, `sum(COUNT)` values, packed little-endian.
pub(super) fn parse_ascii(
    data: &[u8],
    first_line: usize,
    fields: &[FieldDesc],
    points: u64,
    need: u64,
) -> Result<Vec<u8>, FormatError> {
    let values_per_point: u64 = fields.iter().map(|f| u64::from(f.count)).sum();
    // Every value takes at least one character: a header whose points the
    // text cannot hold is refused before anything is allocated.
    if points.saturating_mul(values_per_point) > data.len() as u64 {
        return Err(err(
            "DATA",
            Some(first_line),
            format!("{points} points of {values_per_point} values"),
            format!("{} bytes of text", data.len()),
        ));
    }
    let text = std::str::from_utf8(data)
        .map_err(|_| err("DATA", Some(first_line), "ASCII text", "binary bytes"))?;
    // need <= 8 * points * values_per_point <= 8 * data.len().
    let mut out = Vec::with_capacity(usize::try_from(need).unwrap_or(0));
    let mut read: u64 = 0;
    for (i, line) in text.lines().enumerate() {
        let line_no = first_line + i;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if read == points {
            return Err(err(
                "DATA",
                Some(line_no),
                format!("{points} point lines"),
                "more",
            ));
        }
        let mut tokens = line.split_ascii_whitespace();
        for field in fields {
            for _ in 0..field.count {
                let token = tokens.next().ok_or_else(|| {
                    err(
                        "DATA",
                        Some(line_no),
                        format!("{values_per_point} values"),
                        "fewer",
                    )
                })?;
                push_value(&mut out, field, token).ok_or_else(|| {
                    err("DATA", Some(line_no), value_label(field), truncate(token))
                })?;
            }
        }
        if tokens.next().is_some() {
            return Err(err(
                "DATA",
                Some(line_no),
                format!("{values_per_point} values"),
                "more",
            ));
        }
        read += 1;
    }
    if read != points {
        return Err(err(
            "DATA",
            None,
            format!("{points} point lines"),
            read.to_string(),
        ));
    }
    Ok(out)
}

/// What a value of `field` must look like, for an error message.
pub(super) fn value_label(field: &FieldDesc) -> String {
    let kind = match field.datatype {
        datatype::FLOAT32 | datatype::FLOAT64 => "a number",
        datatype::INT8 | datatype::INT16 | datatype::INT32 => "an integer",
        _ => "a non-negative integer",
    };
    format!(
        "{kind} ({}) for field '{}'",
        datatype::name(field.datatype).unwrap_or("?"),
        field.name
    )
}

/// Parses one ASCII value as `field`'s type and appends its bytes; `None` if
/// it does not parse or is out of range.
pub(super) fn push_value(out: &mut Vec<u8>, field: &FieldDesc, token: &str) -> Option<()> {
    match field.datatype {
        datatype::INT8 => out.extend_from_slice(&token.parse::<i8>().ok()?.to_le_bytes()),
        datatype::UINT8 => out.extend_from_slice(&token.parse::<u8>().ok()?.to_le_bytes()),
        datatype::INT16 => out.extend_from_slice(&token.parse::<i16>().ok()?.to_le_bytes()),
        datatype::UINT16 => out.extend_from_slice(&token.parse::<u16>().ok()?.to_le_bytes()),
        datatype::INT32 => out.extend_from_slice(&token.parse::<i32>().ok()?.to_le_bytes()),
        datatype::UINT32 => out.extend_from_slice(&token.parse::<u32>().ok()?.to_le_bytes()),
        datatype::FLOAT32 => out.extend_from_slice(&token.parse::<f32>().ok()?.to_le_bytes()),
        datatype::FLOAT64 => out.extend_from_slice(&token.parse::<f64>().ok()?.to_le_bytes()),
        _ => return None,
    }
    Some(())
}
