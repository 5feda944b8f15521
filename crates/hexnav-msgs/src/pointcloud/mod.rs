//! Decoding the points of a `sensor_msgs/PointCloud2`: x, y and z (and, if
//! asked, an `intensity` channel) out of the message's byte blob.
//!
//! A cloud is described by a borrowed [`CloudLayout`]: the ROS fields
//! (`width`, `height`, `fields`, `is_bigendian`, `point_step`, `row_step`,
//! `data`) without owning any of them. [`CloudLayout::decoder`] checks the
//! layout once against the data — every channel inside a point, every row
//! inside the data, no size that overflows — and returns a [`CloudDecoder`]
//! whose loops then cannot fail: [`CloudDecoder::for_each_point`] hands each
//! finite point to a closure without allocating, skips points with a NaN or
//! infinite coordinate and counts them in [`DecodeStats`].
//!
//! What is accepted: x, y and z as `FLOAT32` or `FLOAT64` (each on its own, so
//! mixed clouds decode too) at any offsets, any `point_step` and `row_step`
//! (padding inside a point and at the end of a row), organised (`height > 1`)
//! or unordered clouds, either byte order; other fields are ignored.
//! `FLOAT64` coordinates are rounded to `f32`; one beyond `f32`'s range
//! becomes infinite and is skipped like a NaN.
//!
//! Speed: the decode loop is generic over how a point's coordinates are
//! read, and the common layouts get their own instance — x, y and z adjacent
//! (`FLOAT32` or `FLOAT64`, either byte order: one bounds check a point, hoisted
//! out of the loop), and `FLOAT32` little-endian at any offsets; anything else
//! (mixed types, scattered fields) goes through a per-channel match. Rows
//! without padding are decoded as one run. Non-finite points are found with
//! one compare (`x*0 + y*0 + z*0 == 0`). Measured: 500+ M points/s for 32-byte
//! VLP-16 points on one core (`benches/raster.rs`).
//!
//! Why not `ros_pointcloud2`: its `PointCloud2Msg` is not the wire layout (the
//! message would have to be converted first), it does not check a field's
//! `datatype` against the type it reads (an `f32` read from a `u8` field gives
//! garbage), and its iterator is an order of magnitude slower than a direct
//! offset decoder. Reading three floats at known offsets is short enough to
//! own, and owning it lets every malformed layout become a [`WireError`].
//!
//! Pure: no I/O, no clocks. Nothing here panics or overflows on any layout or
//! data; sizes are multiplied in `u64` and checked before anything is sliced,
//! and nothing is allocated from a size the data does not back.

use crate::WireError;

mod decode;

pub use decode::*;

/// `sensor_msgs/PointField` datatype codes (the wire type's constants) and
/// their sizes.
pub mod datatype {
    use crate::sensor_msgs::PointField;

    /// `int8`.
    pub const INT8: u8 = PointField::INT8;
    /// `uint8`.
    pub const UINT8: u8 = PointField::UINT8;
    /// `int16`.
    pub const INT16: u8 = PointField::INT16;
    /// `uint16`.
    pub const UINT16: u8 = PointField::UINT16;
    /// `int32`.
    pub const INT32: u8 = PointField::INT32;
    /// `uint32`.
    pub const UINT32: u8 = PointField::UINT32;
    /// `float32`.
    pub const FLOAT32: u8 = PointField::FLOAT32;
    /// `float64`.
    pub const FLOAT64: u8 = PointField::FLOAT64;

    /// Bytes per element of a datatype; `None` for an unknown code.
    pub fn size(code: u8) -> Option<u32> {
        match code {
            INT8 | UINT8 => Some(1),
            INT16 | UINT16 => Some(2),
            INT32 | UINT32 | FLOAT32 => Some(4),
            FLOAT64 => Some(8),
            _ => None,
        }
    }

    /// The ROS constant's name, e.g. `"FLOAT32"`; `None` for an unknown code.
    pub fn name(code: u8) -> Option<&'static str> {
        Some(match code {
            INT8 => "INT8",
            UINT8 => "UINT8",
            INT16 => "INT16",
            UINT16 => "UINT16",
            INT32 => "INT32",
            UINT32 => "UINT32",
            FLOAT32 => "FLOAT32",
            FLOAT64 => "FLOAT64",
            _ => return None,
        })
    }
}

/// Most points a layout may describe (2^28, about 268 million: far beyond
/// any lidar frame, small enough that a point buffer fits in memory).
pub const MAX_POINTS: u64 = 1 << 28;

/// Read access to one `sensor_msgs/PointField`, so that a layout can borrow
/// the fields of any message struct without copying them.
pub trait FieldView {
    /// Channel name, e.g. `x` or `intensity`.
    fn name(&self) -> &str;
    /// Byte offset of the channel from the start of a point.
    fn offset(&self) -> u32;
    /// Element type: one of the [`datatype`] codes (or anything, if malformed).
    fn datatype(&self) -> u8;
    /// Number of elements in the channel.
    fn count(&self) -> u32;
}

/// One channel of a point: an owned `sensor_msgs/PointField`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDesc {
    /// Channel name, e.g. `x` or `intensity`.
    pub name: String,
    /// Byte offset of the channel from the start of a point.
    pub offset: u32,
    /// Element type: one of the [`datatype`] codes.
    pub datatype: u8,
    /// Number of elements in the channel.
    pub count: u32,
}

impl FieldDesc {
    /// A field from its four parts.
    pub fn new(name: impl Into<String>, offset: u32, datatype: u8, count: u32) -> Self {
        Self {
            name: name.into(),
            offset,
            datatype,
            count,
        }
    }
}

impl FieldView for FieldDesc {
    fn name(&self) -> &str {
        &self.name
    }
    fn offset(&self) -> u32 {
        self.offset
    }
    fn datatype(&self) -> u8 {
        self.datatype
    }
    fn count(&self) -> u32 {
        self.count
    }
}

/// A borrowed view of a `sensor_msgs/PointCloud2`'s layout and data: the
/// message's fields with their ROS names, unchecked.
#[derive(Debug, Clone, Copy)]
pub struct CloudLayout<'a, F = FieldDesc> {
    /// Points per row (all points of an unordered cloud).
    pub width: u32,
    /// Rows (1 for an unordered cloud).
    pub height: u32,
    /// The channels of a point.
    pub fields: &'a [F],
    /// True if multi-byte values are big-endian.
    pub is_bigendian: bool,
    /// Bytes from one point to the next within a row.
    pub point_step: u32,
    /// Bytes from one row to the next (at least `width * point_step`).
    pub row_step: u32,
    /// The points: at least `row_step * height` bytes.
    pub data: &'a [u8],
}

/// `FLOAT32 (7)`, or `unknown code 42`.
pub(crate) fn datatype_label(code: u8) -> String {
    match datatype::name(code) {
        Some(name) => format!("{name} ({code})"),
        None => format!("unknown code {code}"),
    }
}

/// Names and positions of the coordinate channels.
const XYZ: [&str; 3] = ["x", "y", "z"];
/// The coordinate datatypes accepted.
const XYZ_TYPES: &str = "FLOAT32 (7) or FLOAT64 (8)";
/// The intensity datatypes accepted.
const INTENSITY_TYPES: &str = "a numeric type, INT8 (1) ..= FLOAT64 (8)";

impl<'a, F: FieldView> CloudLayout<'a, F> {
    /// Checks the layout against its data and returns a decoder for it.
    ///
    /// Checks, in order: x, y and z are present (the first field of each
    /// name counts), each has count 1 and datatype `FLOAT32` or `FLOAT64`,
    /// each ends within `point_step`; `row_step >= width * point_step`;
    /// `width * height <= MAX_POINTS`; `data.len() >= row_step * height`.
    /// An `intensity` field is optional: whether it is readable is recorded
    /// for [`CloudDecoder::for_each_point_with_intensity`].
    ///
    /// Costs a scan of the fields; allocates only for a missing field's error
    /// (which lists the fields present: for a cloud without `intensity`, once
    /// per call).
    pub fn decoder(&self) -> Result<CloudDecoder<'a>, WireError> {
        let mut xyz = [Channel {
            offset: 0,
            scalar: Scalar::F32,
        }; 3];
        for (channel, name) in xyz.iter_mut().zip(XYZ) {
            *channel = self.channel(name, XYZ_TYPES, |s| matches!(s, Scalar::F32 | Scalar::F64))?;
        }
        let intensity = self.channel("intensity", INTENSITY_TYPES, |_| true);

        let width = u64::from(self.width);
        let height = u64::from(self.height);
        let point_step = u64::from(self.point_step);
        let row_step = u64::from(self.row_step);
        if row_step < width * point_step {
            return Err(WireError::RowStepTooSmall {
                row_step: self.row_step,
                width: self.width,
                point_step: self.point_step,
            });
        }
        if width * height > MAX_POINTS {
            return Err(WireError::TooManyPoints {
                width: self.width,
                height: self.height,
                max: MAX_POINTS,
            });
        }
        let expected = row_step * height;
        let short = WireError::DataTooShort {
            row_step: self.row_step,
            height: self.height,
            expected,
            found: self.data.len(),
        };
        if expected > self.data.len() as u64 {
            return Err(short);
        }
        if width * height == 0 {
            // Nothing will be read, so no size needs to fit a usize.
            return Ok(CloudDecoder {
                data: self.data,
                width: 0,
                height: 0,
                point_step: 0,
                row_step: 0,
                big_endian: self.is_bigendian,
                xyz,
                intensity,
            });
        }
        // Every size below is at most `data.len()` (point_step <= row_step <=
        // row_step * height), so it fits a usize; the conversions cannot
        // fail, but they are checked rather than cast.
        let size = |v: u64| usize::try_from(v).map_err(|_| short.clone());
        Ok(CloudDecoder {
            data: self.data,
            width: size(width)?,
            height: size(height)?,
            point_step: size(point_step)?,
            row_step: size(row_step)?,
            big_endian: self.is_bigendian,
            xyz,
            intensity,
        })
    }

    /// Decodes and hands each finite point to `f`; see
    /// [`CloudDecoder::for_each_point`].
    pub fn for_each_point(&self, f: impl FnMut([f32; 3])) -> Result<DecodeStats, WireError> {
        Ok(self.decoder()?.for_each_point(f))
    }

    /// Decodes the finite points into a vector; see [`CloudDecoder::to_vec`].
    pub fn to_vec(&self) -> Result<DecodedPoints, WireError> {
        Ok(self.decoder()?.to_vec())
    }

    /// The first field called `name`, checked: count 1, a datatype `accept`s,
    /// inside a point.
    fn channel(
        &self,
        name: &'static str,
        expected: &'static str,
        accept: impl Fn(Scalar) -> bool,
    ) -> Result<Channel, WireError> {
        let field = self
            .fields
            .iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| WireError::MissingField {
                field: name,
                present: self.fields.iter().map(|f| f.name().to_owned()).collect(),
            })?;
        if field.count() != 1 {
            return Err(WireError::FieldCount {
                field: name,
                count: field.count(),
            });
        }
        let unsupported = WireError::UnsupportedDatatype {
            field: name,
            datatype: field.datatype(),
            expected,
        };
        let scalar = Scalar::from_code(field.datatype()).ok_or(unsupported.clone())?;
        if !accept(scalar) {
            return Err(unsupported);
        }
        let size = datatype::size(field.datatype()).unwrap_or(8);
        let extent = u64::from(field.offset()) + u64::from(size);
        if extent > u64::from(self.point_step) {
            return Err(WireError::PointStepTooSmall {
                field: name,
                extent,
                point_step: self.point_step,
            });
        }
        Ok(Channel {
            // offset < point_step <= u32::MAX; a usize is at least 32 bits on
            // every target this crate builds for.
            offset: field.offset() as usize,
            scalar,
        })
    }
}

impl FieldView for crate::sensor_msgs::PointField {
    fn name(&self) -> &str {
        &self.name
    }
    fn offset(&self) -> u32 {
        self.offset
    }
    fn datatype(&self) -> u8 {
        self.datatype
    }
    fn count(&self) -> u32 {
        self.count
    }
}

impl<'a> CloudLayout<'a, crate::sensor_msgs::PointField> {
    /// The layout of a wire `PointCloud2`, borrowing its fields and data.
    pub fn of(msg: &'a crate::sensor_msgs::PointCloud2) -> Self {
        Self {
            width: msg.width,
            height: msg.height,
            fields: &msg.fields,
            is_bigendian: msg.is_bigendian,
            point_step: msg.point_step,
            row_step: msg.row_step,
            data: &msg.data,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn xyz_f32(point_step: u32) -> Vec<FieldDesc> {
        vec![
            FieldDesc::new("x", 0, datatype::FLOAT32, 1),
            FieldDesc::new("y", 4, datatype::FLOAT32, 1),
            FieldDesc::new("z", 8, datatype::FLOAT32, 1),
            FieldDesc::new("intensity", point_step - 1, datatype::UINT8, 1),
        ]
    }

    #[test]
    fn decodes_two_points_and_skips_nan() {
        let fields = xyz_f32(16);
        let mut data = Vec::new();
        for (p, i) in [
            ([1.0f32, 2.0, 3.0], 7u8),
            ([f32::NAN, 0.0, 0.0], 8),
            ([-4.0, 5.5, 0.25], 9),
        ] {
            for c in p {
                data.extend_from_slice(&c.to_le_bytes());
            }
            data.extend_from_slice(&[0, 0, 0, i]);
        }
        let layout = CloudLayout {
            width: 3,
            height: 1,
            fields: &fields,
            is_bigendian: false,
            point_step: 16,
            row_step: 48,
            data: &data,
        };
        let d = layout.to_vec().unwrap();
        assert_eq!(d.points, vec![[1.0, 2.0, 3.0], [-4.0, 5.5, 0.25]]);
        assert_eq!(
            d.stats,
            DecodeStats {
                points: 2,
                non_finite: 1
            }
        );
        let mut seen = Vec::new();
        let stats = layout
            .decoder()
            .unwrap()
            .for_each_point_with_intensity(|p, i| seen.push((p[0], i)))
            .unwrap();
        assert_eq!(stats.points, 2);
        assert_eq!(seen, vec![(1.0, 7.0), (-4.0, 9.0)]);
    }

    #[test]
    fn messages_name_the_field_and_the_numbers() {
        let e = WireError::UnsupportedDatatype {
            field: "x",
            datatype: 2,
            expected: XYZ_TYPES,
        };
        assert_eq!(
            e.to_string(),
            "point cloud field 'x': expected datatype FLOAT32 (7) or FLOAT64 (8), found UINT8 (2)"
        );
        let e = WireError::RowStepTooSmall {
            row_step: 10,
            width: 2,
            point_step: 16,
        };
        assert_eq!(
            e.to_string(),
            "point cloud: expected row_step >= width 2 x point_step 16 = 32, found 10"
        );
    }
}
