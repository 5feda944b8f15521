//! The PCD header: keyword lines in order, each value checked, with the
//! line number in every error.

use super::*;

/// The header keywords, in the order PCL writes them.
pub(super) const KEYWORDS: [&str; 10] = [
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
pub(super) fn err(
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
pub(super) struct Entry<'h> {
    pub(super) line: usize,
    pub(super) values: Vec<&'h str>,
}

/// A `TooLarge` error for a `WIDTH x HEIGHT` (or a point size) that cannot
/// be held.
pub(super) fn too_large(width: u32, height: u32) -> FormatError {
    FormatError::TooLarge {
        array: "PCD".into(),
        shape: vec![u64::from(height), u64::from(width)],
    }
}

/// The header's lines by keyword, each keyword at most once.
#[derive(Debug, Clone)]
pub(super) struct Header<'h> {
    /// Indexed like [`KEYWORDS`].
    entries: [Option<Entry<'h>>; KEYWORDS.len()],
}

impl<'h> Header<'h> {
    /// The line of keyword `key`, if the header has one.
    pub(super) fn get(&self, key: &str) -> Option<&Entry<'h>> {
        KEYWORDS
            .iter()
            .position(|k| *k == key)
            .and_then(|i| self.entries[i].as_ref())
    }
}

/// The header, the bytes after the `DATA` line, and the 1-based line number
/// the data starts on.
pub(super) fn split_header(bytes: &[u8]) -> Result<(Header<'_>, &[u8], usize), FormatError> {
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
            return Ok((Header { entries }, &bytes[pos..], line + 1));
        }
    }
}

/// At most 40 characters of `s`, for an error message.
pub(super) fn truncate(s: &str) -> String {
    s.chars().take(40).collect()
}

/// The single value of a keyword that takes one.
pub(super) fn one_value<'h>(key: &str, entry: &Entry<'h>) -> Result<&'h str, FormatError> {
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
pub(super) fn parse_int<T: std::str::FromStr>(
    key: &str,
    line: usize,
    s: &str,
) -> Result<T, FormatError> {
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
