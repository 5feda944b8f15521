//! PCL's `.pcd` point-cloud files, read into the same layout a
//! `sensor_msgs/PointCloud2` has, so that one decoder
//! ([`hexnav_msgs::pointcloud`]) reads both.
//!
//! The header (`VERSION`, `FIELDS`, `SIZE`, `TYPE`, `COUNT`, `WIDTH`,
//! `HEIGHT`, `VIEWPOINT`, `POINTS`, `DATA`; `#` comments) becomes a list of
//! [`FieldDesc`]s packed in header order with no padding, `point_step` their
//! total size and `row_step = width * point_step`, little-endian — what PCL
//! itself builds when it loads a file. The three data encodings are read:
//!
//! - `binary`: the points as stored, borrowed from the input (no copy);
//! - `ascii`: one line per point, values in field order, packed into bytes;
//! - `binary_compressed`: LZF-compressed (the `liblzf` format PCL writes), the
//!   fields stored one after another for all points, unpacked to the
//!   interleaved layout.
//!
//! Types: `I`/`U` of size 1, 2, 4 and `F` of size 4, 8 (the `PointField`
//! datatypes); 64-bit integers have no `PointField` type and are an error.
//! Keywords are matched as PCL writes them (upper case); an unknown keyword,
//! a repeated one, a `POINTS` other than `WIDTH * HEIGHT` or a data section
//! that does not match the header is a [`FormatError::Pcd`] (or
//! [`FormatError::DataLength`] / [`FormatError::TooLarge`]), never a panic.
//! Nothing is allocated from a header size that the data does not back.

use std::borrow::Cow;

use super::FormatError;
use hexnav_msgs::pointcloud::{datatype, CloudLayout, FieldDesc, MAX_POINTS};

/// How a PCD file's data section is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PcdEncoding {
    /// `DATA ascii`: text, one point per line.
    Ascii,
    /// `DATA binary`: packed little-endian points.
    Binary,
    /// `DATA binary_compressed`: LZF, field by field.
    BinaryCompressed,
}

/// A parsed PCD file: its header and its points in `PointCloud2` layout.
#[derive(Debug, Clone, PartialEq)]
pub struct PcdCloud<'a> {
    /// The `VERSION` value as written (e.g. `0.7`); empty if absent.
    pub version: String,
    /// The channels, packed in header order from offset 0.
    pub fields: Vec<FieldDesc>,
    /// Points per row.
    pub width: u32,
    /// Rows (1 for an unordered cloud).
    pub height: u32,
    /// The acquisition viewpoint: translation `tx ty tz`, then the rotation
    /// quaternion `qw qx qy qz`; `0 0 0 1 0 0 0` if absent.
    pub viewpoint: [f64; 7],
    /// How the data section was stored.
    pub encoding: PcdEncoding,
    /// Bytes per point: the sum of the fields' `SIZE * COUNT`.
    pub point_step: u32,
    /// `width * height * point_step` bytes of little-endian points, borrowed
    /// from the input for `binary` files.
    pub data: Cow<'a, [u8]>,
}

impl PcdCloud<'_> {
    /// The points as a `PointCloud2` layout (little-endian, rows without
    /// padding), ready for [`CloudLayout::decoder`].
    pub fn layout(&self) -> CloudLayout<'_, FieldDesc> {
        CloudLayout {
            width: self.width,
            height: self.height,
            fields: &self.fields,
            is_bigendian: false,
            point_step: self.point_step,
            // Checked to fit a u32 when the file was parsed.
            row_step: self.width.saturating_mul(self.point_step),
            data: &self.data,
        }
    }

    /// Points in the file, `width * height`.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// True if the file holds no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The header keywords, in the order PCL writes them.
const KEYWORDS: [&str; 10] = [
    "VERSION",
    "FIELDS",
    "SIZE",
    "TYPE",
    "COUNT",
    "WIDTH",
    "HEIGHT",
    "VIEWPOINT",
    "POINTS",
    "DATA",
];

/// A `FormatError::Pcd`.
fn err(
    key: &str,
    line: Option<usize>,
    expected: impl Into<String>,
    found: impl Into<String>,
) -> FormatError {
    FormatError::Pcd {
        key: key.to_owned(),
        line,
        expected: expected.into(),
        found: found.into(),
    }
}

/// One header line: its 1-based line number and its values.
#[derive(Debug, Clone, Default)]
struct Entry<'h> {
    line: usize,
    values: Vec<&'h str>,
}

/// Parses a PCD file held in memory.
pub fn parse_pcd(bytes: &[u8]) -> Result<PcdCloud<'_>, FormatError> {
    let (entries, data, data_line) = split_header(bytes)?;
    let get = |key: &str| {
        KEYWORDS
            .iter()
            .position(|k| *k == key)
            .and_then(|i| entries[i].as_ref())
    };

    let version = match get("VERSION") {
        Some(e) => one_value("VERSION", e)?.to_owned(),
        None => String::new(),
    };
    let names = get("FIELDS")
        .filter(|e| !e.values.is_empty())
        .ok_or_else(|| {
            err(
                "FIELDS",
                None,
                "a FIELDS line naming at least one field",
                "none",
            )
        })?;
    let n = names.values.len();
    let per_field = |key: &'static str| -> Result<Option<&Entry>, FormatError> {
        match get(key) {
            Some(e) if e.values.len() != n => Err(err(
                key,
                Some(e.line),
                format!("{n} values, one per field"),
                format!("{} values", e.values.len()),
            )),
            e => Ok(e),
        }
    };
    let sizes = per_field("SIZE")?.ok_or_else(|| err("SIZE", None, "a SIZE line", "none"))?;
    let types = per_field("TYPE")?.ok_or_else(|| err("TYPE", None, "a TYPE line", "none"))?;
    let counts = per_field("COUNT")?;

    let mut fields = Vec::with_capacity(n);
    let mut point_step: u64 = 0;
    for i in 0..n {
        let size: u32 = parse_int("SIZE", sizes.line, sizes.values[i])?;
        let code = match (types.values[i], size) {
            ("I", 1) => datatype::INT8,
            ("U", 1) => datatype::UINT8,
            ("I", 2) => datatype::INT16,
            ("U", 2) => datatype::UINT16,
            ("I", 4) => datatype::INT32,
            ("U", 4) => datatype::UINT32,
            ("F", 4) => datatype::FLOAT32,
            ("F", 8) => datatype::FLOAT64,
            (t, s) => {
                return Err(err(
                    "TYPE",
                    Some(types.line),
                    "I or U with SIZE 1, 2 or 4, or F with SIZE 4 or 8",
                    format!("TYPE {t} SIZE {s} for field '{}'", names.values[i]),
                ))
            }
        };
        let count: u32 = match counts {
            Some(c) => parse_int("COUNT", c.line, c.values[i])?,
            None => 1,
        };
        if count == 0 {
            return Err(err(
                "COUNT",
                counts.map(|c| c.line),
                "a count >= 1",
                format!("0 for field '{}'", names.values[i]),
            ));
        }
        let offset = u32::try_from(point_step).map_err(|_| too_large(0, 0))?;
        fields.push(FieldDesc::new(names.values[i], offset, code, count));
        point_step += u64::from(size) * u64::from(count);
    }

    let points_entry = get("POINTS");
    let points_value: Option<u64> = match points_entry {
        Some(e) => Some(parse_int("POINTS", e.line, one_value("POINTS", e)?)?),
        None => None,
    };
    let (width, height): (u32, u32) = match (get("WIDTH"), get("HEIGHT")) {
        (Some(w), h) => (
            parse_int("WIDTH", w.line, one_value("WIDTH", w)?)?,
            match h {
                Some(h) => parse_int("HEIGHT", h.line, one_value("HEIGHT", h)?)?,
                None => 1,
            },
        ),
        // PCD 0.5 has no WIDTH/HEIGHT: an unordered cloud of POINTS points.
        (None, None) => match (points_value, points_entry) {
            (Some(p), Some(e)) => (
                u32::try_from(p).map_err(|_| {
                    err("POINTS", Some(e.line), "at most 4294967295", p.to_string())
                })?,
                1,
            ),
            _ => return Err(err("WIDTH", None, "a WIDTH or POINTS line", "neither")),
        },
        (None, Some(h)) => return Err(err("WIDTH", Some(h.line), "a WIDTH line", "none")),
    };
    let points = u64::from(width) * u64::from(height);
    if let (Some(p), Some(e)) = (points_value, points_entry) {
        if p != points {
            return Err(err(
                "POINTS",
                Some(e.line),
                format!("WIDTH {width} x HEIGHT {height} = {points}"),
                p.to_string(),
            ));
        }
    }
    if points > MAX_POINTS {
        return Err(too_large(width, height));
    }
    let row_step = u64::from(width) * point_step;
    if u32::try_from(point_step).is_err() || u32::try_from(row_step).is_err() {
        return Err(too_large(width, height));
    }

    let viewpoint = match get("VIEWPOINT") {
        None => [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        Some(e) => {
            let mut v = [0.0; 7];
            if e.values.len() != 7 {
                return Err(err(
                    "VIEWPOINT",
                    Some(e.line),
                    "7 numbers (tx ty tz qw qx qy qz)",
                    format!("{} values", e.values.len()),
                ));
            }
            for (v, s) in v.iter_mut().zip(&e.values) {
                *v = s
                    .parse()
                    .map_err(|_| err("VIEWPOINT", Some(e.line), "a number", *s))?;
            }
            v
        }
    };

    let data_entry = get("DATA").ok_or_else(|| err("DATA", None, "a DATA line", "none"))?;
    let encoding = match one_value("DATA", data_entry)? {
        "ascii" => PcdEncoding::Ascii,
        "binary" => PcdEncoding::Binary,
        "binary_compressed" => PcdEncoding::BinaryCompressed,
        other => {
            return Err(err(
                "DATA",
                Some(data_entry.line),
                "ascii, binary or binary_compressed",
                other,
            ))
        }
    };
    // points <= 2^28 and row_step fits a u32, so this is far below u64::MAX.
    let need = points * point_step;
    let shape = vec![height as usize, width as usize];
    let data_length = |found: usize| FormatError::DataLength {
        array: format!("PCD DATA {}", one_value("DATA", data_entry).unwrap_or("")),
        shape: shape.clone(),
        dtype: format!("{point_step}-byte points"),
        expected: need,
        found: found as u64,
    };
    let data: Cow<'_, [u8]> = match encoding {
        PcdEncoding::Binary => {
            let need = usize::try_from(need)
                .ok()
                .filter(|&need| need <= data.len())
                .ok_or_else(|| data_length(data.len()))?;
            Cow::Borrowed(&data[..need])
        }
        PcdEncoding::Ascii => Cow::Owned(parse_ascii(data, data_line, &fields, points, need)?),
        PcdEncoding::BinaryCompressed => {
            Cow::Owned(unpack_compressed(data, &fields, points, need, data_length)?)
        }
    };

    Ok(PcdCloud {
        version,
        fields,
        width,
        height,
        viewpoint,
        encoding,
        point_step: point_step as u32,
        data,
    })
}

/// A `TooLarge` error for a `WIDTH x HEIGHT` (or a point size) that cannot
/// be held.
fn too_large(width: u32, height: u32) -> FormatError {
    FormatError::TooLarge {
        array: "PCD".into(),
        shape: vec![u64::from(height), u64::from(width)],
    }
}

/// The header entries by keyword (indexed like [`KEYWORDS`]), the bytes after
/// the `DATA` line, and the 1-based line number the data starts on.
#[allow(clippy::type_complexity)]
fn split_header(
    bytes: &[u8],
) -> Result<([Option<Entry<'_>>; KEYWORDS.len()], &[u8], usize), FormatError> {
    let mut entries: [Option<Entry<'_>>; KEYWORDS.len()] = Default::default();
    let mut pos = 0;
    let mut line = 0;
    loop {
        line += 1;
        if pos >= bytes.len() {
            return Err(err(
                "DATA",
                None,
                "a DATA line ending the header",
                "end of file",
            ));
        }
        let rest = &bytes[pos..];
        let end = rest.iter().position(|&b| b == b'\n');
        let raw = &rest[..end.unwrap_or(rest.len())];
        pos += end.map_or(rest.len(), |e| e + 1);
        let text = std::str::from_utf8(raw)
            .map_err(|_| err("header", Some(line), "a line of ASCII text", "binary bytes"))?;
        let text = text.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let mut words = text.split_ascii_whitespace();
        let key = words.next().unwrap_or_default();
        let Some(index) = KEYWORDS.iter().position(|k| *k == key) else {
            return Err(err(
                "header",
                Some(line),
                format!("a line starting with one of {}", KEYWORDS.join(", ")),
                format!("{:?}", truncate(key)),
            ));
        };
        if let Some(first) = &entries[index] {
            return Err(err(
                key,
                Some(line),
                format!("one {key} line"),
                format!("a second one (first on line {})", first.line),
            ));
        }
        entries[index] = Some(Entry {
            line,
            values: words.collect(),
        });
        if key == "DATA" {
            return Ok((entries, &bytes[pos..], line + 1));
        }
    }
}

/// At most 40 characters of `s`, for an error message.
fn truncate(s: &str) -> String {
    s.chars().take(40).collect()
}

/// The single value of a keyword that takes one.
fn one_value<'h>(key: &str, entry: &Entry<'h>) -> Result<&'h str, FormatError> {
    match entry.values.as_slice() {
        [v] => Ok(v),
        values => Err(err(
            key,
            Some(entry.line),
            "one value",
            format!("{} values", values.len()),
        )),
    }
}

/// A non-negative integer header value.
fn parse_int<T: std::str::FromStr>(key: &str, line: usize, s: &str) -> Result<T, FormatError> {
    s.parse().map_err(|_| {
        err(
            key,
            Some(line),
            format!(
                "a non-negative integer that fits {}",
                std::any::type_name::<T>()
            ),
            truncate(s),
        )
    })
}

/// `DATA ascii`: one line per point, `sum(COUNT)` values, packed little-endian.
fn parse_ascii(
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
fn value_label(field: &FieldDesc) -> String {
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
fn push_value(out: &mut Vec<u8>, field: &FieldDesc, token: &str) -> Option<()> {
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

/// `DATA binary_compressed`: `u32` compressed size, `u32` uncompressed size,
/// LZF data holding each field's values for all points in turn.
fn unpack_compressed(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_an_ascii_file() {
        let text = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3 7\nnan 0.5 -1 4294967295\n";
        let pcd = parse_pcd(text.as_bytes()).unwrap();
        assert_eq!(pcd.encoding, PcdEncoding::Ascii);
        assert_eq!(pcd.point_step, 16);
        let d = pcd.layout().to_vec().unwrap();
        assert_eq!(d.points, vec![[1.0, 2.0, 3.0]]);
        assert_eq!(d.stats.non_finite, 1);
        assert_eq!(&pcd.data[28..32], &u32::MAX.to_le_bytes());
    }

    #[test]
    fn lzf_literals_and_overlapping_references() {
        // "abc" literal, then a reference 3 back of length 7: "abcabcabca".
        let input = [2, b'a', b'b', b'c', (5 << 5), 2];
        assert_eq!(lzf_decompress(&input, 100).unwrap(), b"abcabcabca");
        assert!(lzf_decompress(&input, 5).is_err());
        assert!(lzf_decompress(&[0x20, 0], 100).is_err());
        assert!(lzf_decompress(&[5, 1], 100).is_err());
    }

    #[test]
    fn header_errors_name_the_keyword_and_line() {
        let e =
            parse_pcd(b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n")
                .unwrap_err();
        assert_eq!(
            e.to_string(),
            "PCD SIZE (line 3): expected 3 values, one per field, found 2 values"
        );
    }
}
