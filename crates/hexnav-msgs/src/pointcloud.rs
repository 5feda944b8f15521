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
//! own, and owning it lets every malformed layout become a [`CloudError`].
//!
//! Pure: no I/O, no clocks. Nothing here panics or overflows on any layout or
//! data; sizes are multiplied in `u64` and checked before anything is sliced,
//! and nothing is allocated from a size the data does not back.

use thiserror::Error;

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

/// Why a layout cannot be decoded.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum CloudError {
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
    /// `width * height` is beyond [`MAX_POINTS`].
    #[error(
        "point cloud: expected at most {max} points, found width {width} x height {height} = {}",
        u64::from(*.width) * u64::from(*.height)
    )]
    TooManyPoints {
        /// Points per row.
        width: u32,
        /// Rows.
        height: u32,
        /// The limit, [`MAX_POINTS`].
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

/// `FLOAT32 (7)`, or `unknown code 42`.
fn datatype_label(code: u8) -> String {
    match datatype::name(code) {
        Some(name) => format!("{name} ({code})"),
        None => format!("unknown code {code}"),
    }
}

/// What a decode delivered and what it skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DecodeStats {
    /// Points handed to the caller (all coordinates finite).
    pub points: usize,
    /// Points skipped because a coordinate was NaN or infinite.
    pub non_finite: usize,
}

/// The finite points of a cloud, in row order, and what was skipped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DecodedPoints {
    /// `[x, y, z]` in the cloud's frame, metres as sent.
    pub points: Vec<[f32; 3]>,
    /// Counts of delivered and skipped points.
    pub stats: DecodeStats,
}

/// The element type of a channel the decoder reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            datatype::INT8 => Self::I8,
            datatype::UINT8 => Self::U8,
            datatype::INT16 => Self::I16,
            datatype::UINT16 => Self::U16,
            datatype::INT32 => Self::I32,
            datatype::UINT32 => Self::U32,
            datatype::FLOAT32 => Self::F32,
            datatype::FLOAT64 => Self::F64,
            _ => return None,
        })
    }
}

/// A validated channel: its element type and byte offset inside a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Channel {
    offset: usize,
    scalar: Scalar,
}

/// A layout that has passed every check: decoding it cannot fail.
///
/// Made by [`CloudLayout::decoder`]; borrows the data, allocates nothing.
#[derive(Debug, Clone)]
pub struct CloudDecoder<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    point_step: usize,
    row_step: usize,
    big_endian: bool,
    xyz: [Channel; 3],
    /// The `intensity` channel, or why it cannot be read (it is optional, so
    /// a bad one only matters to [`CloudDecoder::for_each_point_with_intensity`]).
    intensity: Result<Channel, CloudError>,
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
    pub fn decoder(&self) -> Result<CloudDecoder<'a>, CloudError> {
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
            return Err(CloudError::RowStepTooSmall {
                row_step: self.row_step,
                width: self.width,
                point_step: self.point_step,
            });
        }
        if width * height > MAX_POINTS {
            return Err(CloudError::TooManyPoints {
                width: self.width,
                height: self.height,
                max: MAX_POINTS,
            });
        }
        let expected = row_step * height;
        let short = CloudError::DataTooShort {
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
    pub fn for_each_point(&self, f: impl FnMut([f32; 3])) -> Result<DecodeStats, CloudError> {
        Ok(self.decoder()?.for_each_point(f))
    }

    /// Decodes the finite points into a vector; see [`CloudDecoder::to_vec`].
    pub fn to_vec(&self) -> Result<DecodedPoints, CloudError> {
        Ok(self.decoder()?.to_vec())
    }

    /// The first field called `name`, checked: count 1, a datatype `accept`s,
    /// inside a point.
    fn channel(
        &self,
        name: &'static str,
        expected: &'static str,
        accept: impl Fn(Scalar) -> bool,
    ) -> Result<Channel, CloudError> {
        let field = self
            .fields
            .iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| CloudError::MissingField {
                field: name,
                present: self.fields.iter().map(|f| f.name().to_owned()).collect(),
            })?;
        if field.count() != 1 {
            return Err(CloudError::FieldCount {
                field: name,
                count: field.count(),
            });
        }
        let unsupported = CloudError::UnsupportedDatatype {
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
            return Err(CloudError::PointStepTooSmall {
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

impl<'a> CloudDecoder<'a> {
    /// Points per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// All points in the layout, `width * height`, finite or not.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// True if the layout holds no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True if the cloud has a readable `intensity` field.
    pub fn has_intensity(&self) -> bool {
        self.intensity.is_ok()
    }

    /// Hands each point whose x, y and z are all finite to `f`, in row
    /// order, and counts the points skipped. Allocates nothing.
    pub fn for_each_point(&self, mut f: impl FnMut([f32; 3])) -> DecodeStats {
        let [x, y, z] = self.xyz;
        let (ox, oy, oz) = (x.offset, y.offset, z.offset);
        let step = self.point_step;
        let mut non_finite = 0;
        // x, y, z one after another (PCL's and every lidar driver's layout):
        // one bounds check a point instead of three.
        let adjacent = |size| oy == ox + size && oz == oy + size;
        macro_rules! decode {
            ($xyz:expr) => {
                for run in self.runs() {
                    non_finite += decode_run(run, step, $xyz, |p, _| f(p));
                }
            };
        }
        match ([x.scalar, y.scalar, z.scalar], self.big_endian) {
            ([Scalar::F32, Scalar::F32, Scalar::F32], false) if adjacent(4) => {
                decode!(move |p| adjacent_f32(p, ox, f32::from_le_bytes))
            }
            ([Scalar::F32, Scalar::F32, Scalar::F32], true) if adjacent(4) => {
                decode!(move |p| adjacent_f32(p, ox, f32::from_be_bytes))
            }
            ([Scalar::F64, Scalar::F64, Scalar::F64], false) if adjacent(8) => {
                decode!(move |p| adjacent_f64(p, ox, f64::from_le_bytes))
            }
            ([Scalar::F64, Scalar::F64, Scalar::F64], true) if adjacent(8) => {
                decode!(move |p| adjacent_f64(p, ox, f64::from_be_bytes))
            }
            ([Scalar::F32, Scalar::F32, Scalar::F32], false) => {
                decode!(move |p| [f32_le(p, ox), f32_le(p, oy), f32_le(p, oz)])
            }
            (_, big_endian) => decode!(move |p| [
                read(p, x, big_endian),
                read(p, y, big_endian),
                read(p, z, big_endian)
            ]),
        }
        self.stats(non_finite)
    }

    /// Like [`CloudDecoder::for_each_point`], with each point's `intensity`
    /// (any numeric datatype, converted to `f32`; a non-finite intensity is
    /// passed on as it is).
    ///
    /// Fails if the cloud has no `intensity` field, or one that is not a
    /// single numeric element inside the point.
    pub fn for_each_point_with_intensity(
        &self,
        mut f: impl FnMut([f32; 3], f32),
    ) -> Result<DecodeStats, CloudError> {
        let intensity = self.intensity.clone()?;
        let [x, y, z] = self.xyz;
        let big_endian = self.big_endian;
        let mut non_finite = 0;
        for run in self.runs() {
            non_finite += decode_run(
                run,
                self.point_step,
                move |p| {
                    [
                        read(p, x, big_endian),
                        read(p, y, big_endian),
                        read(p, z, big_endian),
                    ]
                },
                |xyz, p| f(xyz, read(p, intensity, big_endian)),
            );
        }
        Ok(self.stats(non_finite))
    }

    /// The finite points in row order, and what was skipped.
    pub fn to_vec(&self) -> DecodedPoints {
        // len() <= MAX_POINTS and <= data.len() / 4 (every point holds its
        // coordinates), so the capacity is backed by the input.
        let mut points = Vec::with_capacity(self.len());
        let stats = self.for_each_point(|p| points.push(p));
        DecodedPoints { points, stats }
    }

    /// The points' bytes in runs of whole points: one run if rows have no
    /// padding, else one a row.
    fn runs(&self) -> impl Iterator<Item = &'a [u8]> {
        // row_step >= row_bytes > 0 and row_step * height <= data.len() (or
        // the cloud is empty and everything is 0), so the slices are there.
        let row_bytes = self.width * self.point_step;
        let (run, count) = if self.row_step == row_bytes {
            (row_bytes * self.height, usize::from(!self.is_empty()))
        } else {
            (row_bytes, self.height)
        };
        let data = self.data;
        let step = self.row_step.max(1);
        (0..count).map(move |i| {
            data.get(i * step..)
                .and_then(|d| d.get(..run))
                .unwrap_or_default()
        })
    }

    /// The stats of a decode that skipped `non_finite` points.
    fn stats(&self, non_finite: usize) -> DecodeStats {
        DecodeStats {
            points: self.len() - non_finite,
            non_finite,
        }
    }
}

/// The one decode loop, over a run of `point_step`-byte points: `xyz` reads
/// a point's coordinates from its bytes, `f` receives each finite point with
/// its bytes. Returns the number of points skipped as non-finite.
#[inline(always)]
fn decode_run(
    points: &[u8],
    point_step: usize,
    xyz: impl Fn(&[u8]) -> [f32; 3],
    mut f: impl FnMut([f32; 3], &[u8]),
) -> usize {
    let mut non_finite = 0;
    for point in points.chunks_exact(point_step) {
        let p = xyz(point);
        // x * 0 is 0 for finite x and NaN for NaN or ±inf, so the sum is 0
        // exactly when all three are finite: one compare.
        if p[0] * 0.0 + p[1] * 0.0 + p[2] * 0.0 == 0.0 {
            f(p, point);
        } else {
            non_finite += 1;
        }
    }
    non_finite
}

/// Three adjacent `f32`s at `offset`.
#[inline(always)]
fn adjacent_f32(point: &[u8], offset: usize, from: impl Fn([u8; 4]) -> f32) -> [f32; 3] {
    match bytes::<12>(point, offset) {
        Some(&[x0, x1, x2, x3, y0, y1, y2, y3, z0, z1, z2, z3]) => [
            from([x0, x1, x2, x3]),
            from([y0, y1, y2, y3]),
            from([z0, z1, z2, z3]),
        ],
        None => [f32::NAN; 3],
    }
}

/// Three adjacent `f64`s at `offset`, rounded to `f32`.
#[inline(always)]
fn adjacent_f64(point: &[u8], offset: usize, from: impl Fn([u8; 8]) -> f64) -> [f32; 3] {
    match bytes::<24>(point, offset) {
        Some(b) => {
            // Constant indices into a 24-byte array: no checks remain.
            let at = |i: usize| bytes::<8>(b, i).map_or(f32::NAN, |v| from(*v) as f32);
            [at(0), at(8), at(16)]
        }
        None => [f32::NAN; 3],
    }
}

/// `N` bytes at `offset`; `None` only if the layout checks were wrong, in
/// which case the value reads as NaN and the point is skipped.
#[inline(always)]
fn bytes<const N: usize>(point: &[u8], offset: usize) -> Option<&[u8; N]> {
    point.get(offset..).and_then(<[u8]>::first_chunk::<N>)
}

#[inline(always)]
fn f32_le(point: &[u8], offset: usize) -> f32 {
    bytes(point, offset).map_or(f32::NAN, |b| f32::from_le_bytes(*b))
}

/// One channel of any numeric type, as `f32`.
#[inline(always)]
fn read(point: &[u8], channel: Channel, big_endian: bool) -> f32 {
    let o = channel.offset;
    macro_rules! num {
        ($t:ty) => {
            bytes(point, o).map_or(f32::NAN, |b| {
                if big_endian {
                    <$t>::from_be_bytes(*b) as f32
                } else {
                    <$t>::from_le_bytes(*b) as f32
                }
            })
        };
    }
    match channel.scalar {
        Scalar::I8 => num!(i8),
        Scalar::U8 => num!(u8),
        Scalar::I16 => num!(i16),
        Scalar::U16 => num!(u16),
        Scalar::I32 => num!(i32),
        Scalar::U32 => num!(u32),
        Scalar::F32 => num!(f32),
        Scalar::F64 => num!(f64),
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
        let e = CloudError::UnsupportedDatatype {
            field: "x",
            datatype: 2,
            expected: XYZ_TYPES,
        };
        assert_eq!(
            e.to_string(),
            "point cloud field 'x': expected datatype FLOAT32 (7) or FLOAT64 (8), found UINT8 (2)"
        );
        let e = CloudError::RowStepTooSmall {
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
