//! The crate's one error type.

use crate::cdr::MAX_TRAILING_PADDING;
use crate::pointcloud::datatype_label;

/// Why a payload could not be decoded: its CDR, or the point-cloud layout it
/// carries. The crate's one error type.
///
/// The CDR variants name the message type the bytes were decoded as; the
/// `Display` text is one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum WireError {
    /// Fewer than the 4 bytes of the encapsulation header.
    #[error("{type_name}: {len} bytes is too short for the 4-byte CDR encapsulation header")]
    MissingHeader {
        /// The type the bytes were decoded as.
        type_name: &'static str,
        /// How many bytes there were.
        len: usize,
    },
    /// An encapsulation other than plain CDR (e.g. parameter lists or XCDR2).
    #[error(
        "{type_name}: unsupported encapsulation {:02x} {:02x}, expected 00 01 (CDR little-endian) or 00 00 (CDR big-endian)",
        id[0], id[1]
    )]
    UnsupportedEncapsulation {
        /// The type the bytes were decoded as.
        type_name: &'static str,
        /// The first two header bytes (the representation identifier).
        id: [u8; 2],
    },
    /// The body ended before the message did: truncated bytes, or a length
    /// prefix that claims more than is left.
    #[error("{type_name}: the payload ends before the message does (truncated, or a length prefix larger than the data)")]
    Truncated {
        /// The type the bytes were decoded as.
        type_name: &'static str,
    },
    /// A value that cannot be what the type says: a bool other than 0 or 1, a
    /// string that is not UTF-8, and the like.
    #[error("{type_name}: malformed CDR: {reason}")]
    Malformed {
        /// The type the bytes were decoded as.
        type_name: &'static str,
        /// What was wrong, from the CDR decoder.
        reason: String,
    },
    /// More bytes after the message than padding explains.
    #[error("{type_name}: {count} bytes left after the message (at most {MAX_TRAILING_PADDING} bytes of padding expected): the payload is probably of another type")]
    TrailingBytes {
        /// The type the bytes were decoded as.
        type_name: &'static str,
        /// How many bytes were left.
        count: usize,
    },
    // Point cloud layouts (sensor_msgs/PointCloud2).
    /// A required field is absent.
    #[error("point cloud: expected a field named '{field}', found fields {present:?}")]
    MissingField {
        /// The field looked for (`x`, `y`, `z` or `intensity`).
        field: &'static str,
        /// The names of the fields that are there.
        present: Vec<String>,
    },
    /// A field's datatype cannot be read as what it should hold.
    #[error(
        "point cloud field '{field}': expected datatype {expected}, found {}",
        datatype_label(*.datatype)
    )]
    UnsupportedDatatype {
        /// The field (`x`, `y`, `z` or `intensity`).
        field: &'static str,
        /// The datatype code in the layout.
        datatype: u8,
        /// The datatypes that are accepted, e.g. `FLOAT32 (7) or FLOAT64 (8)`.
        expected: &'static str,
    },
    /// A field holds more (or fewer) than one element.
    #[error("point cloud field '{field}': expected count 1, found {count}")]
    FieldCount {
        /// The field (`x`, `y`, `z` or `intensity`).
        field: &'static str,
        /// The count in the layout.
        count: u32,
    },
    /// A field reaches past the end of a point.
    #[error(
        "point cloud field '{field}': expected it to end within point_step {point_step}, found it ends at byte {extent}"
    )]
    PointStepTooSmall {
        /// The field (`x`, `y`, `z` or `intensity`).
        field: &'static str,
        /// Offset plus size of the field.
        extent: u64,
        /// Bytes per point in the layout.
        point_step: u32,
    },
    /// Rows are shorter than their points.
    #[error(
        "point cloud: expected row_step >= width {width} x point_step {point_step} = {}, found {row_step}",
        u64::from(*.width) * u64::from(*.point_step)
    )]
    RowStepTooSmall {
        /// Bytes per row in the layout.
        row_step: u32,
        /// Points per row.
        width: u32,
        /// Bytes per point.
        point_step: u32,
    },
    /// `width * height` is beyond [`MAX_POINTS`](crate::pointcloud::MAX_POINTS).
    #[error(
        "point cloud: expected at most {max} points, found width {width} x height {height} = {}",
        u64::from(*.width) * u64::from(*.height)
    )]
    TooManyPoints {
        /// Points per row.
        width: u32,
        /// Rows.
        height: u32,
        /// The limit, [`MAX_POINTS`](crate::pointcloud::MAX_POINTS).
        max: u64,
    },
    /// The data is shorter than the layout says.
    #[error(
        "point cloud: expected row_step {row_step} x height {height} = {expected} data bytes, found {found}"
    )]
    DataTooShort {
        /// Bytes per row.
        row_step: u32,
        /// Rows.
        height: u32,
        /// `row_step * height`.
        expected: u64,
        /// Bytes present.
        found: usize,
    },
}
