//! The checked decoder: what a layout check produced, and the loops over the
//! points (generic over how a point's coordinates are read).

use super::*;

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
pub(super) enum Scalar {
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
    pub(super) fn from_code(code: u8) -> Option<Self> {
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
pub(super) struct Channel {
    pub(super) offset: usize,
    pub(super) scalar: Scalar,
}

/// A layout that has passed every check: decoding it cannot fail.
///
/// Made by [`CloudLayout::decoder`]; borrows the data, allocates nothing.
#[derive(Debug, Clone)]
pub struct CloudDecoder<'a> {
    pub(super) data: &'a [u8],
    pub(super) width: usize,
    pub(super) height: usize,
    pub(super) point_step: usize,
    pub(super) row_step: usize,
    pub(super) big_endian: bool,
    pub(super) xyz: [Channel; 3],
    /// The `intensity` channel, or why it cannot be read (it is optional, so
    /// a bad one only matters to [`CloudDecoder::for_each_point_with_intensity`]).
    pub(super) intensity: Result<Channel, WireError>,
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
    ) -> Result<DecodeStats, WireError> {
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
    pub(super) fn runs(&self) -> impl Iterator<Item = &'a [u8]> {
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
    pub(super) fn stats(&self, non_finite: usize) -> DecodeStats {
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
pub(super) fn decode_run(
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
pub(super) fn adjacent_f32(point: &[u8], offset: usize, from: impl Fn([u8; 4]) -> f32) -> [f32; 3] {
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
pub(super) fn adjacent_f64(point: &[u8], offset: usize, from: impl Fn([u8; 8]) -> f64) -> [f32; 3] {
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
pub(super) fn bytes<const N: usize>(point: &[u8], offset: usize) -> Option<&[u8; N]> {
    point.get(offset..).and_then(<[u8]>::first_chunk::<N>)
}

#[inline(always)]
pub(super) fn f32_le(point: &[u8], offset: usize) -> f32 {
    bytes(point, offset).map_or(f32::NAN, |b| f32::from_le_bytes(*b))
}

/// One channel of any numeric type, as `f32`.
#[inline(always)]
pub(super) fn read(point: &[u8], channel: Channel, big_endian: bool) -> f32 {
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
