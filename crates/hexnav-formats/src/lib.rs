//! Parsers for the data files the planner reads: NumPy `.npy`/`.npz`, the GPPN
//! maze datasets, the terrain height-map datasets and ROS `map_server` maps.
//!
//! Everything here works on bytes already in memory and returns values; nothing
//! opens files itself. The one exception is [`map_server::parse_map_server`], which must
//! fetch the image a map YAML names: it asks a caller-supplied closure for the
//! bytes, so the caller still decides how (and relative to what) files are read.
//!
//! No function here panics on malformed input: every problem is reported as a
//! [`FormatError`] whose one-line message says what was expected and what was
//! found.

pub mod gppn;
pub mod map_server;
pub mod npy;
pub mod npz;
pub mod pcd;
pub mod terrain_npz;

pub use gppn::{parse_gppn_npz, GppnDataset, GppnSplit};
pub use map_server::{
    occupancy_from_image, parse_map_server, parse_map_yaml, MapMode, MapYaml, OccupancyMap,
};
pub use npy::{
    height_map, read_npy, read_npy_named, write_npy_f32, write_npy_i8, NpyArray, NpyData,
};
pub use npz::{read_npz, NpzArchive};
pub use terrain_npz::{parse_terrain_npz, TerrainDataset};

/// Everything that can go wrong while parsing one of the supported formats.
///
/// Each variant carries the name of the array, archive member or YAML field it is
/// about, so callers can react programmatically; the `Display` text is a single
/// line of the form "`<where>`: expected `<what>`, found `<what>`".
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    /// The bytes are not a readable `.npy` file: bad magic, unsupported version,
    /// or a header that is truncated or cannot be parsed.
    #[error("{array}: invalid .npy header: {reason}")]
    NpyHeader {
        /// Array (or archive member) name.
        array: String,
        /// What was wrong, with the expected and found values.
        reason: String,
    },
    /// The array's element type is not one this crate reads.
    #[error(
        "{array}: unsupported dtype {dtype}; expected float32, float64, int64, int32, int8, uint8 or bool"
    )]
    UnsupportedDtype {
        /// Array name.
        array: String,
        /// The dtype as written in the header, e.g. `<c16`.
        dtype: String,
    },
    /// The shape in the header describes more elements (or bytes) than can be
    /// addressed on this machine.
    #[error("{array}: shape {shape:?} is too large to address")]
    TooLarge {
        /// Array name.
        array: String,
        /// The shape as written in the header.
        shape: Vec<u64>,
    },
    /// The data section does not hold exactly the bytes the header promises.
    #[error(
        "{array}: expected {expected} data bytes for shape {shape:?} of {dtype}, found {found}"
    )]
    DataLength {
        /// Array name.
        array: String,
        /// Shape from the header.
        shape: Vec<usize>,
        /// Element type from the header, e.g. `<f8`.
        dtype: String,
        /// Bytes the header implies.
        expected: u64,
        /// Bytes actually present.
        found: u64,
    },
    /// The data section could not be decoded (e.g. a bool byte other than 0/1).
    #[error("{array}: cannot decode data: {reason}")]
    NpyData {
        /// Array name.
        array: String,
        /// The decoder's complaint.
        reason: String,
    },
    /// The array has a readable dtype, but not one this use of it accepts.
    #[error("{array}: expected {expected}, found dtype {found}")]
    Dtype {
        /// Array name.
        array: String,
        /// What was acceptable, e.g. "an integer dtype (row, col)".
        expected: String,
        /// The dtype found, e.g. `float64`.
        found: String,
    },
    /// The array has the wrong number of dimensions or the wrong extents.
    #[error("{array}: expected {expected}, found shape {found:?}")]
    Shape {
        /// Array name.
        array: String,
        /// The expected layout, e.g. "3 dimensions (N, m, m)".
        expected: String,
        /// The shape found.
        found: Vec<usize>,
    },
    /// One element (or one map) holds a value that is not allowed.
    #[error("{array}{}: expected {expected}, found {found}", index_suffix(.index))]
    InvalidValue {
        /// Array name.
        array: String,
        /// Index of the offending element or map (empty for a scalar).
        index: Vec<usize>,
        /// What was allowed.
        expected: String,
        /// What was there.
        found: String,
    },
    /// A dataset has no samples at all.
    #[error("{dataset}: expected at least one sample, found none")]
    EmptyDataset {
        /// Which kind of dataset, e.g. "GPPN dataset".
        dataset: String,
    },
    /// The bytes are not a readable zip archive.
    #[error("invalid npz (zip) archive: {reason}")]
    Zip {
        /// The zip reader's complaint.
        reason: String,
    },
    /// One member of an `.npz` archive is unusable (bad name, encrypted, unreadable).
    #[error("npz member {member:?}: {reason}")]
    NpzMember {
        /// Member file name inside the archive.
        member: String,
        /// What was wrong.
        reason: String,
    },
    /// Two members of an `.npz` archive map to the same array name.
    #[error("npz archive: expected unique array names, found {array:?} twice")]
    DuplicateArray {
        /// The repeated array name.
        array: String,
    },
    /// A required array is not in the archive.
    #[error("missing array {array:?} ({expected}); archive holds {found:?}")]
    MissingArray {
        /// Name of the missing array.
        array: String,
        /// What the array should hold, e.g. "train mazes (N, m, m)".
        expected: String,
        /// Names of the arrays that are present.
        found: Vec<String>,
    },
    /// A map YAML file is not valid YAML or not a mapping.
    #[error("map YAML: {reason}")]
    Yaml {
        /// The parser's complaint.
        reason: String,
    },
    /// A map YAML field is missing or has a bad value.
    #[error("map YAML field '{field}': expected {expected}, found {found}")]
    YamlField {
        /// The key, e.g. `resolution`.
        field: String,
        /// What was acceptable.
        expected: String,
        /// What was there ("nothing (key missing)" if absent).
        found: String,
    },
    /// The caller's closure could not supply the map image.
    #[error("map image {image:?}: cannot read: {reason}")]
    ImageRead {
        /// The image name from the YAML.
        image: String,
        /// The I/O error's kind (e.g. `NotFound`).
        kind: std::io::ErrorKind,
        /// The I/O error's message.
        reason: String,
    },
    /// The map image bytes could not be decoded.
    #[error("map image {image:?}: cannot decode: {reason}")]
    ImageDecode {
        /// The image name from the YAML.
        image: String,
        /// The decoder's complaint.
        reason: String,
    },
    /// A PCD point-cloud file has a malformed header line or data section.
    #[error("PCD {key}{}: expected {expected}, found {found}", line_suffix(*.line))]
    Pcd {
        /// The header keyword the problem is about (`FIELDS`, `SIZE`, ...,
        /// `DATA`), or `header` for the file as a whole.
        key: String,
        /// 1-based line of the file, if the problem is on one line.
        line: Option<usize>,
        /// What was acceptable.
        expected: String,
        /// What was there.
        found: String,
    },
}

/// ` (line 4)` after a PCD keyword, or nothing.
fn line_suffix(line: Option<usize>) -> String {
    line.map(|l| format!(" (line {l})")).unwrap_or_default()
}

/// `[1, 2]` after an array name, or nothing for a scalar.
fn index_suffix(index: &[usize]) -> String {
    if index.is_empty() {
        String::new()
    } else {
        format!("{index:?}")
    }
}

/// Puts a third-party error message on one line.
pub(crate) fn one_line(message: impl std::fmt::Display) -> String {
    message
        .to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_line_and_name_the_array() {
        let e = FormatError::Shape {
            array: "arr_0".into(),
            expected: "3 dimensions (N, m, m)".into(),
            found: vec![5, 8],
        };
        assert_eq!(
            e.to_string(),
            "arr_0: expected 3 dimensions (N, m, m), found shape [5, 8]"
        );
        let e = FormatError::InvalidValue {
            array: "arr_0".into(),
            index: vec![2, 3, 4],
            expected: "0 (wall) or 1 (free)".into(),
            found: "0.5".into(),
        };
        assert_eq!(
            e.to_string(),
            "arr_0[2, 3, 4]: expected 0 (wall) or 1 (free), found 0.5"
        );
        let e = FormatError::InvalidValue {
            array: "max_climb".into(),
            index: vec![],
            expected: "a finite value > 0".into(),
            found: "-1".into(),
        };
        assert_eq!(
            e.to_string(),
            "max_climb: expected a finite value > 0, found -1"
        );
        assert_eq!(one_line("a\n  b\tc"), "a b c");
    }
}
