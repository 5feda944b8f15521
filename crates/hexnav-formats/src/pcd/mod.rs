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

mod ascii;
mod compressed;
mod header;

use ascii::*;
pub use compressed::*;
use header::*;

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

/// Parses a PCD file held in memory.
pub fn parse_pcd(bytes: &[u8]) -> Result<PcdCloud<'_>, FormatError> {
    let (header, data, data_line) = split_header(bytes)?;
    let version = match header.get("VERSION") {
        Some(e) => one_value("VERSION", e)?.to_owned(),
        None => String::new(),
    };
    let (fields, point_step) = parse_fields(&header)?;
    let (width, height) = parse_dims(&header, point_step)?;
    let viewpoint = parse_viewpoint(&header)?;
    let data_entry = header
        .get("DATA")
        .ok_or_else(|| err("DATA", None, "a DATA line", "none"))?;
    let encoding = parse_encoding(data_entry)?;
    let section = DataSection {
        stored: one_value("DATA", data_entry).unwrap_or(""),
        bytes: data,
        line: data_line,
    };
    let data = section.read(encoding, &fields, (width, height), point_step)?;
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

/// The fields of the `FIELDS`, `SIZE`, `TYPE` and `COUNT` lines, packed in
/// header order from offset 0, and the bytes per point.
fn parse_fields(header: &Header<'_>) -> Result<(Vec<FieldDesc>, u64), FormatError> {
    let names = header
        .get("FIELDS")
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
        match header.get(key) {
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
    for (i, &name) in names.values.iter().enumerate() {
        let size: u32 = parse_int("SIZE", sizes.line, sizes.values[i])?;
        let code = field_datatype(types, i, size, name)?;
        let count: u32 = match counts {
            Some(c) => parse_int("COUNT", c.line, c.values[i])?,
            None => 1,
        };
        if count == 0 {
            return Err(err(
                "COUNT",
                counts.map(|c| c.line),
                "a count >= 1",
                format!("0 for field '{name}'"),
            ));
        }
        let offset = u32::try_from(point_step).map_err(|_| too_large(0, 0))?;
        fields.push(FieldDesc::new(name, offset, code, count));
        point_step += u64::from(size) * u64::from(count);
    }
    Ok((fields, point_step))
}

/// The `PointField` datatype of field `i` (named `name`), from its `TYPE`
/// and its `SIZE`.
fn field_datatype(types: &Entry<'_>, i: usize, size: u32, name: &str) -> Result<u8, FormatError> {
    Ok(match (types.values[i], size) {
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
                format!("TYPE {t} SIZE {s} for field '{name}'"),
            ))
        }
    })
}

/// `(WIDTH, HEIGHT)` (or, for PCD 0.5, `POINTS` x 1), checked against
/// `POINTS` and against [`MAX_POINTS`], and with rows of `point_step`-byte
/// points that fit a `u32`.
fn parse_dims(header: &Header<'_>, point_step: u64) -> Result<(u32, u32), FormatError> {
    let points_entry = header.get("POINTS");
    let points_value: Option<u64> = match points_entry {
        Some(e) => Some(parse_int("POINTS", e.line, one_value("POINTS", e)?)?),
        None => None,
    };
    let (width, height): (u32, u32) = match (header.get("WIDTH"), header.get("HEIGHT")) {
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
    Ok((width, height))
}

/// The `VIEWPOINT` line's seven numbers, `0 0 0 1 0 0 0` if there is none.
fn parse_viewpoint(header: &Header<'_>) -> Result<[f64; 7], FormatError> {
    let Some(e) = header.get("VIEWPOINT") else {
        return Ok([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    };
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
    Ok(v)
}

/// The encoding the `DATA` line names.
fn parse_encoding(data_entry: &Entry<'_>) -> Result<PcdEncoding, FormatError> {
    Ok(match one_value("DATA", data_entry)? {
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
    })
}

/// The data section: what follows the `DATA` line.
struct DataSection<'a> {
    /// The `DATA` line's value, as written.
    stored: &'a str,
    /// The bytes after it.
    bytes: &'a [u8],
    /// The 1-based line number they start on.
    line: usize,
}

impl<'a> DataSection<'a> {
    /// The `width x height` points of `point_step` bytes each, unpacked
    /// from `encoding` into little-endian `fields`.
    fn read(
        &self,
        encoding: PcdEncoding,
        fields: &[FieldDesc],
        (width, height): (u32, u32),
        point_step: u64,
    ) -> Result<Cow<'a, [u8]>, FormatError> {
        let points = u64::from(width) * u64::from(height);
        // points <= 2^28 and row_step fits a u32, so this is far below u64::MAX.
        let need = points * point_step;
        let data = self.bytes;
        let shape = vec![height as usize, width as usize];
        let data_length = |found: usize| FormatError::DataLength {
            array: format!("PCD DATA {}", self.stored),
            shape: shape.clone(),
            dtype: format!("{point_step}-byte points"),
            expected: need,
            found: found as u64,
        };
        Ok(match encoding {
            PcdEncoding::Binary => {
                let need = usize::try_from(need)
                    .ok()
                    .filter(|&need| need <= data.len())
                    .ok_or_else(|| data_length(data.len()))?;
                Cow::Borrowed(&data[..need])
            }
            PcdEncoding::Ascii => Cow::Owned(parse_ascii(data, self.line, fields, points, need)?),
            PcdEncoding::BinaryCompressed => {
                Cow::Owned(unpack_compressed(data, fields, points, need, data_length)?)
            }
        })
    }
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
