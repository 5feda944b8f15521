//! PointCloud2 decoding (`core::pointcloud`) and PCD reading (`formats::pcd`):
//! real files, synthetic layouts that must all decode to the same points,
//! every malformed layout's error, and property tests that no input panics.
//!
//! Expected values from outside this crate: coordinates of the real files were
//! read with NumPy (a structured dtype over the binary data section); the ASCII
//! and `binary_compressed` fixtures were written by the Python `pypcd4` 1.5.1
//! library (LZF by `python-neo-lzf` 0.3.5) from the first 20 points of the
//! VLP-16 frame; bag layouts were read with `rosbags` 0.10.11.

use std::path::PathBuf;
use std::sync::OnceLock;

use proptest::prelude::*;

use hexnav::formats::pcd::{parse_pcd, PcdEncoding};
use hexnav::formats::FormatError;
use hexnav::msgs::pointcloud::{datatype, CloudLayout, DecodeStats, FieldDesc, MAX_POINTS};
use hexnav::msgs::WireError;

fn shared_data(file: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(file);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The VLP-16 file, read once.
fn vlp16_bytes() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| shared_data(VLP16))
}

const VLP16: &str = "nebula_vlp16_1673400472138016708.pcd";
const MAP: &str = "hdl_localization_map2.pcd";

// ---------------------------------------------------------------------------
// Real PCD files

#[test]
fn vlp16_frame_decodes_with_numpy_coordinates() {
    let bytes = shared_data(VLP16);
    let pcd = parse_pcd(&bytes).unwrap();
    assert_eq!(pcd.version, "0.7");
    assert_eq!(pcd.encoding, PcdEncoding::Binary);
    assert_eq!((pcd.width, pcd.height, pcd.point_step), (14_831, 1, 32));
    let names: Vec<_> = pcd.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "x",
            "y",
            "z",
            "intensity",
            "return_type",
            "channel",
            "azimuth",
            "elevation",
            "distance",
            "time_stamp"
        ]
    );
    let offsets: Vec<_> = pcd.fields.iter().map(|f| f.offset).collect();
    assert_eq!(offsets, [0, 4, 8, 12, 13, 14, 16, 20, 24, 28]);
    assert_eq!(pcd.fields[3].datatype, datatype::UINT8);
    assert_eq!(pcd.fields[5].datatype, datatype::UINT16);
    assert_eq!(pcd.fields[9].datatype, datatype::UINT32);
    assert_eq!(pcd.viewpoint, [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    // The data section is borrowed, not copied.
    assert_eq!(pcd.data.as_ptr(), bytes[282..].as_ptr());

    let decoded = pcd.layout().to_vec().unwrap();
    assert_eq!(
        decoded.stats,
        DecodeStats {
            points: 14_831,
            non_finite: 0
        }
    );
    let p = &decoded.points;
    assert_eq!(p[0], [0.965_838_73, -0.005_225_742, 0.016_859_025]);
    assert_eq!(p[1], [1.422_026_3, -0.007_942_175_5, 0.074_526_41]);
    assert_eq!(p[100], [0.668_687_5, -0.032_353_327, 0.130_131_74]);
    assert_eq!(p[7000], [-4.371_64, -0.738_623_14, 1.187_979_5]);
    assert_eq!(p[14_830], [0.716_603_4, 0.012_758_709_5, 0.192_043_74]);
    assert_eq!(
        bounds(p),
        (
            [-8.111_181, -12.551_226, -0.707_817_2],
            [2.482_686, 8.116_337, 2.200_997_4]
        )
    );

    let mut intensities = Vec::new();
    let decoder = pcd.layout().decoder().unwrap();
    assert!(decoder.has_intensity());
    decoder
        .for_each_point_with_intensity(|_, i| intensities.push(i))
        .unwrap();
    assert_eq!(&intensities[..2], &[100.0, 23.0]);
    assert_eq!(intensities[7000], 24.0);
}

#[test]
fn map_decodes_with_numpy_coordinates_and_bounds() {
    let bytes = shared_data(MAP);
    let pcd = parse_pcd(&bytes).unwrap();
    assert_eq!((pcd.width, pcd.height, pcd.point_step), (101_080, 1, 16));
    assert_eq!(pcd.len(), 101_080);
    let decoded = pcd.layout().to_vec().unwrap();
    assert_eq!(decoded.stats.points, 101_080);
    assert_eq!(decoded.stats.non_finite, 0);
    let p = &decoded.points;
    assert_eq!(p[0], [-14.778_386, -14.173_887, -1.553_622_6]);
    assert_eq!(p[1], [-14.678_386, -14.173_887, -1.653_622_5]);
    assert_eq!(p[50_000], [6.321_614_3, 6.926_112_7, -0.853_622_56]);
    assert_eq!(p[101_079], [13.921_615, 14.226_113, 1.046_377_5]);
    let (lo, hi) = bounds(p);
    assert_eq!(lo, [-14.978_386, -14.473_887, -1.753_622_5]);
    assert_eq!(hi, [13.921_615, 14.426_113, 2.446_377_5]);
    // "About 29 m x 29 m, heights -1.75..2.45 m".
    assert!((28.5..29.5).contains(&(hi[0] - lo[0])));
    assert!((28.5..29.5).contains(&(hi[1] - lo[1])));
}

fn bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

// ---------------------------------------------------------------------------
// PCD encodings written by pypcd4 from the first 20 points of the VLP-16 frame

const VLP20_COMPRESSED_HEADER: &str = "VERSION 0.7\nFIELDS x y z intensity return_type channel azimuth elevation distance time_stamp\nSIZE 4 4 4 1 1 2 4 4 4 4\nTYPE F F F U U U F F F U\nCOUNT 1 1 1 1 1 1 1 1 1 1\nWIDTH 20\nHEIGHT 1\nVIEWPOINT 0.0 0.0 0.0 1.0 0.0 0.0 0.0\nPOINTS 20\nDATA binary_compressed\n";
const VLP20_COMPRESSED_BODY_HEX: &str = concat!(
    "36020000800200001f3541773ff504b63f892fbb3fa262333f4703333ff2e9313fc1992f3f4903343f1f5a27733f630f",
    "b83f0cedba3f83e3333ff404343fb8e42e3f1d96333fb57d353f1f3525733ff6d1b83fc4baca3f75d9313fb33cabbbe6",
    "1f02bc892e0ebca94590bb1fcdf893bb5b039bbbb7eb9cbb37e8a8bb5dce07bcefb651bc1f555dbcc709ddbb1f8238e1",
    "bb729fe2bb5eb7ecbb3956f7bb07693bbc909592bca90da3bc310413bc1ff01b8a3c4da1983deb03033e9e35b03dd6d3",
    "e23dc2550a3e952a223e3ff1403e1e55d2873c54589a3d39d6023e67b5b03de81be43d87fd073e18da253e558842601f",
    "1ff7fc9a3d4be70d3e40b6ae3d6417183429251319641b16392921131f6424243b0006e00a000f080009000a000b000c",
    "000d000e000f00e00f0f1fbd4ab13bd302b73b0073c23b2ee3cd3b449bd33b720bdf3b88c3e43bb533f03b1f35fa0e3c",
    "40d6113c578e173c6e461d3c7922203c8fda253c9bb6283cb16e2e3c1f0c4f453c22074b3c2ee34d3c449b533c59f88e",
    "3c3b5e563db57eb23da396f93d0f5c30203e6f63433e9259663eee83843ee0271f12c74b773fa245b63f6de7bb3f6bbc",
    "343f7d3f356003125939343f365e3a3f3433733fec51b83fe4a5bb601706a245363f0f2d32201300382033003b601f06",
    "8816b93f1f85cb200b1f333f50090000021b0000b42c0000543f000006510000b8620000587500000a871f000061e100",
    "0013f30000c50401006517010017290100c93a0100694d01001b5f110100a6680300467b0300f88c0300aa9e0300",
);

const VLP20_ASCII: &str = "\
# (this comment added; the rest exactly as pypcd4 1.5.1 wrote it)
VERSION 0.7
FIELDS x y z intensity return_type channel azimuth elevation distance time_stamp
SIZE 4 4 4 1 1 2 4 4 4 4
TYPE F F F U U U F F F U
COUNT 1 1 1 1 1 1 1 1 1 1
WIDTH 20
HEIGHT 1
VIEWPOINT 0.0 0.0 0.0 1.0 0.0 0.0 0.0
POINTS 20
DATA ascii
0.9658387303 -0.0052257418 0.0168590248 100 6 8 0.0054105208 0.0174524058 0.9660000205 2384
1.4220262766 -0.0079421755 0.0745264068 23 6 9 0.0055850535 0.0523359589 1.4240000248 6914
1.4623881578 -0.0086780870 0.1279446334 24 6 10 0.0059341192 0.0871557370 1.4680000544 11444
0.7007237673 -0.0044028354 0.0860397667 52 6 11 0.0062831854 0.1218693480 0.7060000300 16212
0.6992687583 -0.0045157433 0.1107556075 41 6 12 0.0064577181 0.1564344764 0.7080000043 20742
0.6949759722 -0.0047306246 0.1350927651 37 6 13 0.0068067843 0.1908089966 0.7080000043 25272
0.6859398484 -0.0047888416 0.1583655626 19 6 14 0.0069813170 0.2249510586 0.7040000558 30040
0.7031751275 -0.0051546353 0.1884202808 25 6 15 0.0073303827 0.2588190436 0.7280000448 34570
0.9498192072 -0.0082889469 0.0165797863 100 6 8 0.0087266462 0.0174524058 0.9500000477 57697
1.4379695654 -0.0127999624 0.0753637850 27 6 9 0.0089011788 0.0523359589 1.4400000572 62227
1.4603590965 -0.0135090640 0.1277703196 22 6 10 0.0092502451 0.0871557370 1.4660000801 66757
0.7026903033 -0.0067455503 0.0862834975 57 6 11 0.0095993113 0.1218693480 0.7080000043 71525
0.7032005787 -0.0068731913 0.1113813519 41 6 12 0.0097738439 0.1564344764 0.7120000124 76055
0.6831774712 -0.0069159800 0.1328030676 33 6 13 0.0101229092 0.1908089966 0.6960000396 80585
0.7015092969 -0.0072240075 0.1619647741 19 6 14 0.0102974428 0.2249510586 0.7200000286 85353
0.7089493871 -0.0075481203 0.1899731904 31 6 15 0.0106465081 0.2588190436 0.7340000272 89883
0.9497864842 -0.0114386147 0.0165797863 100 6 8 0.0120427720 0.0174524058 0.9500000477 223398
1.4439074993 -0.0178935826 0.0756778046 36 6 9 0.0123918373 0.0523359589 1.4460000992 228166
1.5838246346 -0.0199039746 0.1385776252 36 6 10 0.0125663709 0.0871557370 1.5900000334 232696
0.6947243810 -0.0089731673 0.0853085518 59 6 11 0.0129154362 0.1218693480 0.7000000477 237226
";

fn hex(s: &str) -> Vec<u8> {
    (0..s.len() / 2)
        .map(|i| u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap())
        .collect()
}

fn vlp20_compressed() -> Vec<u8> {
    let mut file = VLP20_COMPRESSED_HEADER.as_bytes().to_vec();
    file.extend(hex(VLP20_COMPRESSED_BODY_HEX));
    file
}

/// The first 20 points of the binary VLP-16 file, as stored.
fn vlp20_binary_data() -> Vec<u8> {
    vlp16_bytes()[282..282 + 20 * 32].to_vec()
}

#[test]
fn binary_compressed_unpacks_to_the_binary_bytes() {
    let file = vlp20_compressed();
    let pcd = parse_pcd(&file).unwrap();
    assert_eq!(pcd.encoding, PcdEncoding::BinaryCompressed);
    assert_eq!((pcd.width, pcd.point_step), (20, 32));
    assert_eq!(&pcd.data[..], &vlp20_binary_data()[..]);
    let d = pcd.layout().to_vec().unwrap();
    assert_eq!(d.stats.points, 20);
    assert_eq!(d.points[0], [0.965_838_73, -0.005_225_742, 0.016_859_025]);
}

#[test]
fn ascii_reads_the_same_points_and_integer_fields() {
    let pcd = parse_pcd(VLP20_ASCII.as_bytes()).unwrap();
    assert_eq!(pcd.encoding, PcdEncoding::Ascii);
    assert_eq!(pcd.point_step, 32);
    let binary = vlp20_binary_data();
    // Integer fields are exact; floats were printed with 10 decimals.
    for p in 0..20 {
        let a = &pcd.data[p * 32..p * 32 + 32];
        let b = &binary[p * 32..p * 32 + 32];
        assert_eq!(a[12..16], b[12..16], "intensity, return_type, channel");
        assert_eq!(a[28..32], b[28..32], "time_stamp");
    }
    let ascii = pcd.layout().to_vec().unwrap();
    let compressed = vlp20_compressed();
    let exact = parse_pcd(&compressed).unwrap().layout().to_vec().unwrap();
    assert_eq!(ascii.stats, exact.stats);
    for (a, b) in ascii.points.iter().zip(&exact.points) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() <= 1e-9, "{a:?} vs {b:?}");
        }
    }
}

#[test]
fn ascii_nan_points_are_skipped_and_organised_clouds_keep_rows() {
    let text = "VERSION .7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nDATA ascii\n\
                1 2 3\nnan 0 0\n4 5 6\r\n-inf 1 1\n\n";
    let pcd = parse_pcd(text.as_bytes()).unwrap();
    assert_eq!((pcd.width, pcd.height, pcd.point_step), (2, 2, 24));
    let d = pcd.layout().to_vec().unwrap();
    assert_eq!(d.points, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    assert_eq!(d.stats.non_finite, 2);
}

// ---------------------------------------------------------------------------
// Synthetic layouts: one set of points, many encodings

/// How a coordinate is stored.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Coord {
    F32,
    F64,
}

/// One way to lay out a cloud.
#[derive(Debug, Clone)]
struct Spec {
    /// Type of x, y, z.
    types: [Coord; 3],
    /// Byte offsets of x, y, z inside a point.
    offsets: [u32; 3],
    point_step: u32,
    /// Bytes of padding at the end of each row.
    row_padding: u32,
    width: u32,
    height: u32,
    big_endian: bool,
    /// Fields listed before / after x, y, z (name, offset, datatype, count);
    /// their bytes are filled with 0xA5.
    extra_before: Vec<FieldDesc>,
    extra_after: Vec<FieldDesc>,
    /// List the coordinate fields as z, y, x.
    reversed: bool,
}

impl Spec {
    fn packed_f32(width: u32, height: u32) -> Self {
        Spec {
            types: [Coord::F32; 3],
            offsets: [0, 4, 8],
            point_step: 12,
            row_padding: 0,
            width,
            height,
            big_endian: false,
            extra_before: vec![],
            extra_after: vec![],
            reversed: false,
        }
    }
}

/// An encoded cloud that owns its fields and data.
struct Encoded {
    fields: Vec<FieldDesc>,
    data: Vec<u8>,
    spec: Spec,
}

impl Encoded {
    fn layout(&self) -> CloudLayout<'_> {
        CloudLayout {
            width: self.spec.width,
            height: self.spec.height,
            fields: &self.fields,
            is_bigendian: self.spec.big_endian,
            point_step: self.spec.point_step,
            row_step: self.row_step(),
            data: &self.data,
        }
    }

    fn row_step(&self) -> u32 {
        self.spec.width * self.spec.point_step + self.spec.row_padding
    }
}

fn encode(points: &[[f32; 3]], spec: &Spec) -> Encoded {
    assert_eq!(points.len(), (spec.width * spec.height) as usize);
    let names = ["x", "y", "z"];
    let mut xyz: Vec<FieldDesc> = (0..3)
        .map(|k| {
            let dt = match spec.types[k] {
                Coord::F32 => datatype::FLOAT32,
                Coord::F64 => datatype::FLOAT64,
            };
            FieldDesc::new(names[k], spec.offsets[k], dt, 1)
        })
        .collect();
    if spec.reversed {
        xyz.reverse();
    }
    let mut fields = spec.extra_before.clone();
    fields.extend(xyz);
    fields.extend(spec.extra_after.iter().cloned());

    let row_step = (spec.width * spec.point_step + spec.row_padding) as usize;
    let mut data = vec![0u8; row_step * spec.height as usize];
    // Extra fields get a recognisable filler (written first, so overlaps with
    // the coordinates are overwritten by them).
    for f in spec.extra_before.iter().chain(&spec.extra_after) {
        let size = datatype::size(f.datatype).unwrap() * f.count;
        for p in 0..points.len() {
            let (r, c) = (p / spec.width as usize, p % spec.width as usize);
            let start = r * row_step + c * spec.point_step as usize + f.offset as usize;
            data[start..start + size as usize].fill(0xA5);
        }
    }
    for (p, point) in points.iter().enumerate() {
        let (r, c) = (p / spec.width as usize, p % spec.width as usize);
        let base = r * row_step + c * spec.point_step as usize;
        for ((&v, &offset), &ty) in point.iter().zip(&spec.offsets).zip(&spec.types) {
            let at = base + offset as usize;
            match (ty, spec.big_endian) {
                (Coord::F32, false) => data[at..at + 4].copy_from_slice(&v.to_le_bytes()),
                (Coord::F32, true) => data[at..at + 4].copy_from_slice(&v.to_be_bytes()),
                (Coord::F64, false) => {
                    data[at..at + 8].copy_from_slice(&f64::from(v).to_le_bytes())
                }
                (Coord::F64, true) => data[at..at + 8].copy_from_slice(&f64::from(v).to_be_bytes()),
            }
        }
    }
    // Row padding gets a filler too: a decoder that reads it sees garbage.
    for r in 0..spec.height as usize {
        let start = r * row_step + (spec.width * spec.point_step) as usize;
        data[start..(r + 1) * row_step].fill(0x7F);
    }
    Encoded {
        fields,
        data,
        spec: spec.clone(),
    }
}

/// 24 points with distinct, exactly representable coordinates.
fn sample_points() -> Vec<[f32; 3]> {
    (0..24)
        .map(|i| {
            let i = i as f32;
            [i * 0.25 - 3.0, 100.0 - i * 1.5, (i * 0.125).sin()]
        })
        .collect()
}

fn specs() -> Vec<(&'static str, Spec)> {
    vec![
        ("f32 LE packed", Spec::packed_f32(24, 1)),
        (
            "f64 BE",
            Spec {
                types: [Coord::F64; 3],
                offsets: [0, 8, 16],
                point_step: 24,
                big_endian: true,
                ..Spec::packed_f32(24, 1)
            },
        ),
        (
            "f32 BE",
            Spec {
                big_endian: true,
                ..Spec::packed_f32(24, 1)
            },
        ),
        (
            "f64 LE",
            Spec {
                types: [Coord::F64; 3],
                offsets: [0, 8, 16],
                point_step: 24,
                ..Spec::packed_f32(24, 1)
            },
        ),
        (
            "padded point_step (x at 16, point_step 48)",
            Spec {
                offsets: [16, 20, 24],
                point_step: 48,
                ..Spec::packed_f32(24, 1)
            },
        ),
        (
            "padded rows",
            Spec {
                row_padding: 13,
                ..Spec::packed_f32(6, 4)
            },
        ),
        ("organised 4 x 6", Spec::packed_f32(4, 6)),
        (
            "organised f64 BE with point and row padding",
            Spec {
                types: [Coord::F64; 3],
                offsets: [8, 16, 24],
                point_step: 40,
                row_padding: 3,
                big_endian: true,
                ..Spec::packed_f32(3, 8)
            },
        ),
        (
            "extra fields before and after (VLP-16 like)",
            Spec {
                offsets: [0, 4, 8],
                point_step: 32,
                extra_before: vec![FieldDesc::new("ring", 14, datatype::UINT16, 1)],
                extra_after: vec![
                    FieldDesc::new("intensity", 12, datatype::UINT8, 1),
                    FieldDesc::new("time", 16, datatype::FLOAT64, 1),
                    FieldDesc::new("normal", 24, datatype::FLOAT32, 2),
                ],
                ..Spec::packed_f32(24, 1)
            },
        ),
        (
            "coordinates after other data, listed z y x",
            Spec {
                offsets: [20, 24, 28],
                point_step: 32,
                extra_before: vec![FieldDesc::new("rgb", 0, datatype::UINT32, 1)],
                extra_after: vec![FieldDesc::new("label", 4, datatype::INT32, 4)],
                reversed: true,
                ..Spec::packed_f32(24, 1)
            },
        ),
        (
            "mixed f64/f32/f64 at unaligned offsets, big-endian",
            Spec {
                types: [Coord::F64, Coord::F32, Coord::F64],
                offsets: [1, 9, 13],
                point_step: 23,
                row_padding: 1,
                big_endian: true,
                ..Spec::packed_f32(12, 2)
            },
        ),
        (
            "f32 LE scattered: y, x, gap, z",
            Spec {
                offsets: [4, 0, 12],
                point_step: 20,
                ..Spec::packed_f32(24, 1)
            },
        ),
        (
            "f32 BE scattered, padded rows",
            Spec {
                offsets: [8, 0, 16],
                point_step: 20,
                row_padding: 4,
                big_endian: true,
                ..Spec::packed_f32(8, 3)
            },
        ),
        (
            "f64 LE with gaps",
            Spec {
                types: [Coord::F64; 3],
                offsets: [0, 12, 24],
                point_step: 32,
                ..Spec::packed_f32(24, 1)
            },
        ),
        (
            "mixed, little-endian, y before x",
            Spec {
                types: [Coord::F32, Coord::F64, Coord::F32],
                offsets: [8, 0, 12],
                point_step: 16,
                ..Spec::packed_f32(24, 1)
            },
        ),
    ]
}

#[test]
fn every_layout_decodes_to_the_same_points() {
    let points = sample_points();
    for (name, spec) in specs() {
        let encoded = encode(&points, &spec);
        let decoded = encoded
            .layout()
            .to_vec()
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(decoded.points, points, "{name}");
        assert_eq!(
            decoded.stats,
            DecodeStats {
                points: 24,
                non_finite: 0
            },
            "{name}"
        );
        // The callback sees the same points in the same order.
        let mut seen = Vec::new();
        let stats = encoded.layout().for_each_point(|p| seen.push(p)).unwrap();
        assert_eq!(seen, points, "{name}");
        assert_eq!(stats.points, 24, "{name}");
        let decoder = encoded.layout().decoder().unwrap();
        assert_eq!(decoder.len(), 24);
        assert_eq!(
            (decoder.width(), decoder.height()),
            (spec.width as usize, spec.height as usize)
        );
    }
}

#[test]
fn non_finite_points_are_skipped_and_counted_in_every_layout() {
    let mut points = sample_points();
    points[0][0] = f32::NAN;
    points[5][1] = f32::INFINITY;
    points[11][2] = f32::NEG_INFINITY;
    points[23] = [f32::NAN; 3];
    let finite: Vec<_> = points
        .iter()
        .copied()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    assert_eq!(finite.len(), 20);
    for (name, spec) in specs() {
        let decoded = encode(&points, &spec).layout().to_vec().unwrap();
        assert_eq!(decoded.points, finite, "{name}");
        assert_eq!(
            decoded.stats,
            DecodeStats {
                points: 20,
                non_finite: 4
            },
            "{name}"
        );
    }
}

#[test]
fn f64_beyond_f32_range_is_skipped_and_f64_rounds_to_nearest_f32() {
    let spec = Spec {
        types: [Coord::F64; 3],
        offsets: [0, 8, 16],
        point_step: 24,
        ..Spec::packed_f32(2, 1)
    };
    let mut e = encode(&[[0.0; 3], [0.0; 3]], &spec);
    e.data[0..8].copy_from_slice(&1e300f64.to_le_bytes());
    e.data[24..32].copy_from_slice(&0.1f64.to_le_bytes());
    let d = e.layout().to_vec().unwrap();
    assert_eq!(d.points, [[0.1f32, 0.0, 0.0]]);
    assert_eq!(d.stats.non_finite, 1);
}

#[test]
fn intensity_of_any_numeric_type() {
    let points = sample_points();
    let cases: [(u8, &[u8], f32); 8] = [
        (datatype::INT8, &[0xFE], -2.0),
        (datatype::UINT8, &[200], 200.0),
        (datatype::INT16, &(-300i16).to_le_bytes(), -300.0),
        (datatype::UINT16, &60_000u16.to_le_bytes(), 60_000.0),
        (datatype::INT32, &(-70_000i32).to_le_bytes(), -70_000.0),
        (datatype::UINT32, &4_000_000u32.to_le_bytes(), 4_000_000.0),
        (datatype::FLOAT32, &12.5f32.to_le_bytes(), 12.5),
        (datatype::FLOAT64, &0.25f64.to_le_bytes(), 0.25),
    ];
    for (dt, bytes, expected) in cases {
        let spec = Spec {
            point_step: 24,
            extra_after: vec![FieldDesc::new("intensity", 12, dt, 1)],
            ..Spec::packed_f32(24, 1)
        };
        let mut e = encode(&points, &spec);
        for p in 0..24 {
            e.data[p * 24 + 12..p * 24 + 12 + bytes.len()].copy_from_slice(bytes);
        }
        let mut seen = Vec::new();
        let stats = e
            .layout()
            .decoder()
            .unwrap()
            .for_each_point_with_intensity(|p, i| seen.push((p, i)))
            .unwrap();
        assert_eq!(stats.points, 24);
        assert!(seen.iter().all(|&(_, i)| i == expected), "datatype {dt}");
        assert_eq!(seen.iter().map(|s| s.0).collect::<Vec<_>>(), points);
    }
}

#[test]
fn a_bad_or_missing_intensity_only_fails_the_intensity_call() {
    let points = sample_points();
    for (fields, expected) in [
        (
            vec![],
            WireError::MissingField {
                field: "intensity",
                present: vec!["x".into(), "y".into(), "z".into()],
            },
        ),
        (
            vec![FieldDesc::new("intensity", 12, datatype::UINT8, 2)],
            WireError::FieldCount {
                field: "intensity",
                count: 2,
            },
        ),
        (
            vec![FieldDesc::new("intensity", 12, 0, 1)],
            WireError::UnsupportedDatatype {
                field: "intensity",
                datatype: 0,
                expected: "a numeric type, INT8 (1) ..= FLOAT64 (8)",
            },
        ),
        (
            vec![FieldDesc::new("intensity", 10, datatype::FLOAT32, 1)],
            WireError::PointStepTooSmall {
                field: "intensity",
                extent: 14,
                point_step: 12,
            },
        ),
    ] {
        let spec = Spec {
            extra_after: vec![],
            ..Spec::packed_f32(24, 1)
        };
        let mut e = encode(&points, &spec);
        e.fields.extend(fields);
        let decoder = e.layout().decoder().unwrap();
        assert!(!decoder.has_intensity());
        assert_eq!(decoder.to_vec().points, points);
        assert_eq!(
            decoder
                .for_each_point_with_intensity(|_, _| {})
                .unwrap_err(),
            expected
        );
    }
}

#[test]
fn empty_clouds_decode_to_nothing() {
    for (width, height) in [(0, 0), (0, 7), (7, 0)] {
        let fields = xyz_fields(datatype::FLOAT32);
        let layout = CloudLayout {
            width,
            height,
            fields: &fields,
            is_bigendian: false,
            point_step: 12,
            row_step: 12 * width,
            data: &[],
        };
        let d = layout.to_vec().unwrap();
        assert!(d.points.is_empty());
        assert_eq!(d.stats, DecodeStats::default());
        assert!(layout.decoder().unwrap().is_empty());
    }
}

#[test]
fn trailing_data_beyond_the_last_row_is_ignored() {
    let points = sample_points();
    let mut e = encode(&points, &Spec::packed_f32(24, 1));
    e.data.extend_from_slice(&[0xFF; 100]);
    assert_eq!(e.layout().to_vec().unwrap().points, points);
}

// ---------------------------------------------------------------------------
// Malformed layouts: each check has its own error

fn xyz_fields(dt: u8) -> Vec<FieldDesc> {
    let size = datatype::size(dt).unwrap_or(4);
    vec![
        FieldDesc::new("x", 0, dt, 1),
        FieldDesc::new("y", size, dt, 1),
        FieldDesc::new("z", 2 * size, dt, 1),
    ]
}

/// A 4-point f32 layout with `fields` and `data` of the right size.
fn layout_with<'a>(fields: &'a [FieldDesc], data: &'a [u8]) -> CloudLayout<'a> {
    CloudLayout {
        width: 4,
        height: 1,
        fields,
        is_bigendian: false,
        point_step: 12,
        row_step: 48,
        data,
    }
}

#[test]
fn data_shorter_than_row_step_times_height() {
    let fields = xyz_fields(datatype::FLOAT32);
    let data = vec![0u8; 2 * 50 - 1];
    let layout = CloudLayout {
        height: 2,
        row_step: 50,
        ..layout_with(&fields, &data)
    };
    let e = layout.decoder().unwrap_err();
    assert_eq!(
        e,
        WireError::DataTooShort {
            row_step: 50,
            height: 2,
            expected: 100,
            found: 99
        }
    );
    assert_eq!(
        e.to_string(),
        "point cloud: expected row_step 50 x height 2 = 100 data bytes, found 99"
    );
    // One byte more and it decodes.
    let data = vec![0u8; 100];
    let layout = CloudLayout {
        height: 2,
        row_step: 50,
        ..layout_with(&fields, &data)
    };
    assert_eq!(layout.to_vec().unwrap().stats.points, 8);
}

#[test]
fn point_step_smaller_than_a_coordinate() {
    let data = [0u8; 64];
    let fields = xyz_fields(datatype::FLOAT32);
    let layout = CloudLayout {
        point_step: 11,
        row_step: 44,
        ..layout_with(&fields, &data)
    };
    let e = layout.decoder().unwrap_err();
    assert_eq!(
        e,
        WireError::PointStepTooSmall {
            field: "z",
            extent: 12,
            point_step: 11
        }
    );
    assert_eq!(
        e.to_string(),
        "point cloud field 'z': expected it to end within point_step 11, found it ends at byte 12"
    );
    // f64 needs 8 bytes: x at 0 in a 4-byte point does not fit.
    let fields = vec![
        FieldDesc::new("x", 0, datatype::FLOAT64, 1),
        FieldDesc::new("y", 0, datatype::FLOAT32, 1),
        FieldDesc::new("z", 0, datatype::FLOAT32, 1),
    ];
    let layout = CloudLayout {
        point_step: 4,
        row_step: 16,
        ..layout_with(&fields, &data)
    };
    assert!(matches!(
        layout.decoder(),
        Err(WireError::PointStepTooSmall {
            field: "x",
            extent: 8,
            ..
        })
    ));
    // An offset near u32::MAX does not overflow.
    let fields = vec![
        FieldDesc::new("x", u32::MAX, datatype::FLOAT64, 1),
        FieldDesc::new("y", 0, datatype::FLOAT32, 1),
        FieldDesc::new("z", 0, datatype::FLOAT32, 1),
    ];
    let layout = CloudLayout {
        point_step: u32::MAX,
        row_step: u32::MAX,
        ..layout_with(&fields, &data)
    };
    assert_eq!(
        layout.decoder().unwrap_err(),
        WireError::PointStepTooSmall {
            field: "x",
            extent: u64::from(u32::MAX) + 8,
            point_step: u32::MAX
        }
    );
}

#[test]
fn row_step_smaller_than_width_times_point_step() {
    let data = [0u8; 64];
    let fields = xyz_fields(datatype::FLOAT32);
    let layout = CloudLayout {
        row_step: 47,
        ..layout_with(&fields, &data)
    };
    let e = layout.decoder().unwrap_err();
    assert_eq!(
        e,
        WireError::RowStepTooSmall {
            row_step: 47,
            width: 4,
            point_step: 12
        }
    );
    assert_eq!(
        e.to_string(),
        "point cloud: expected row_step >= width 4 x point_step 12 = 48, found 47"
    );
    // width x point_step beyond u32 does not overflow.
    let layout = CloudLayout {
        width: u32::MAX,
        point_step: u32::MAX,
        row_step: u32::MAX,
        ..layout_with(&fields, &data)
    };
    assert!(matches!(
        layout.decoder(),
        Err(WireError::RowStepTooSmall { .. })
    ));
}

#[test]
fn missing_coordinates() {
    let data = [0u8; 48];
    for missing in ["x", "y", "z"] {
        let fields: Vec<_> = xyz_fields(datatype::FLOAT32)
            .into_iter()
            .map(|mut f| {
                if f.name == missing {
                    f.name = "X".into();
                }
                f
            })
            .collect();
        let e = layout_with(&fields, &data).decoder().unwrap_err();
        let WireError::MissingField { field, present } = &e else {
            panic!("{e:?}");
        };
        assert_eq!(*field, missing);
        assert_eq!(present.len(), 3);
        assert!(e
            .to_string()
            .starts_with(&format!("point cloud: expected a field named '{missing}'")));
    }
    let e = layout_with(&[], &data).decoder().unwrap_err();
    assert_eq!(
        e.to_string(),
        "point cloud: expected a field named 'x', found fields []"
    );
}

#[test]
fn unsupported_coordinate_datatypes() {
    let data = [0u8; 4 * 24];
    for dt in [
        0,
        datatype::INT8,
        datatype::UINT8,
        datatype::INT16,
        datatype::UINT16,
        datatype::INT32,
        datatype::UINT32,
        9,
        255,
    ] {
        let mut fields = xyz_fields(datatype::FLOAT32);
        fields[1].datatype = dt;
        let e = layout_with(&fields, &data).decoder().unwrap_err();
        assert_eq!(
            e,
            WireError::UnsupportedDatatype {
                field: "y",
                datatype: dt,
                expected: "FLOAT32 (7) or FLOAT64 (8)"
            }
        );
        let label = match datatype::name(dt) {
            Some(n) => format!("{n} ({dt})"),
            None => format!("unknown code {dt}"),
        };
        assert_eq!(
            e.to_string(),
            format!(
                "point cloud field 'y': expected datatype FLOAT32 (7) or FLOAT64 (8), found {label}"
            )
        );
    }
}

#[test]
fn coordinate_count_other_than_one() {
    let data = [0u8; 4 * 24];
    for count in [0, 2, 3, u32::MAX] {
        let mut fields = xyz_fields(datatype::FLOAT32);
        fields[2].count = count;
        let e = layout_with(&fields, &data).decoder().unwrap_err();
        assert_eq!(e, WireError::FieldCount { field: "z", count });
        assert_eq!(
            e.to_string(),
            format!("point cloud field 'z': expected count 1, found {count}")
        );
    }
}

#[test]
fn absurd_point_counts_are_refused_before_reading() {
    let fields = xyz_fields(datatype::FLOAT32);
    // 2^16 x 2^16 = 2^32 points, a consistent row_step, 48 bytes of data.
    let data = [0u8; 48];
    let layout = CloudLayout {
        width: 1 << 16,
        height: 1 << 16,
        row_step: 12 << 16,
        ..layout_with(&fields, &data)
    };
    let e = layout.decoder().unwrap_err();
    assert_eq!(
        e,
        WireError::TooManyPoints {
            width: 1 << 16,
            height: 1 << 16,
            max: MAX_POINTS
        }
    );
    assert_eq!(
        e.to_string(),
        "point cloud: expected at most 268435456 points, found width 65536 x height 65536 = 4294967296"
    );
    // Billions of rows of a plausible width: row_step x height overflows u32
    // but not the check.
    let layout = CloudLayout {
        width: 1,
        height: u32::MAX,
        row_step: u32::MAX,
        ..layout_with(&fields, &data)
    };
    assert!(matches!(
        layout.decoder(),
        Err(WireError::TooManyPoints { .. })
    ));
    // Under the cap, the data length decides.
    let layout = CloudLayout {
        width: 1 << 14,
        height: 1 << 14,
        row_step: 12 << 14,
        ..layout_with(&fields, &data)
    };
    assert_eq!(
        layout.decoder().unwrap_err(),
        WireError::DataTooShort {
            row_step: 12 << 14,
            height: 1 << 14,
            expected: 12 << 28,
            found: 48
        }
    );
}

#[test]
fn first_field_of_a_name_wins() {
    let points = sample_points();
    let mut e = encode(&points, &Spec::packed_f32(24, 1));
    // A second "x" (bad datatype) after the real one is ignored.
    e.fields.push(FieldDesc::new("x", 0, 42, 9));
    assert_eq!(e.layout().to_vec().unwrap().points, points);
}

// ---------------------------------------------------------------------------
// Property tests: random layouts round-trip, random bytes never panic

fn arb_spec() -> impl Strategy<Value = Spec> {
    (
        prop::array::uniform3(prop_oneof![Just(Coord::F32), Just(Coord::F64)]),
        prop::array::uniform3(0u32..24),
        0u32..16,
        0u32..9,
        1u32..7,
        1u32..5,
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            |(types, gaps, tail, row_padding, width, height, big_endian, reversed)| {
                // Lay x, y, z out in order with random gaps, then pad.
                let mut offsets = [0u32; 3];
                let mut at = 0;
                for k in 0..3 {
                    at += gaps[k];
                    offsets[k] = at;
                    at += if types[k] == Coord::F32 { 4 } else { 8 };
                }
                Spec {
                    types,
                    offsets,
                    point_step: at + tail,
                    row_padding,
                    width,
                    height,
                    big_endian,
                    extra_before: vec![],
                    extra_after: vec![],
                    reversed,
                }
            },
        )
}

fn arb_field() -> impl Strategy<Value = FieldDesc> {
    (
        prop_oneof![
            1 => Just("x"),
            1 => Just("y"),
            1 => Just("z"),
            12 => Just("intensity"),
            12 => Just("rgb")
        ],
        prop_oneof![0u32..40, any::<u32>()],
        prop_oneof![0u8..10, any::<u8>()],
        prop_oneof![Just(1u32), 0u32..4, any::<u32>()],
    )
        .prop_map(|(name, offset, dt, count)| FieldDesc::new(name, offset, dt, count))
}

/// A coordinate field that is usually valid (FLOAT32/FLOAT64, count 1, a
/// small offset) and sometimes anything, or absent.
fn arb_coordinate(name: &'static str) -> impl Strategy<Value = Option<FieldDesc>> {
    let valid = (
        0u32..24,
        prop_oneof![Just(datatype::FLOAT32), Just(datatype::FLOAT64)],
    )
        .prop_map(move |(offset, dt)| FieldDesc::new(name, offset, dt, 1));
    let any_field = arb_field().prop_map(move |mut f| {
        f.name = name.into();
        f
    });
    prop_oneof![
        40 => valid.prop_map(Some),
        1 => any_field.prop_map(Some),
        1 => Just(None),
    ]
}

/// Fields that often hold a decodable x, y and z, among other fields, in any
/// order.
fn arb_fields() -> impl Strategy<Value = Vec<FieldDesc>> {
    (
        arb_coordinate("x"),
        arb_coordinate("y"),
        arb_coordinate("z"),
        prop::collection::vec(arb_field(), 0..5),
    )
        .prop_flat_map(|(x, y, z, extra)| {
            let mut fields = extra;
            fields.extend([x, y, z].into_iter().flatten());
            Just(fields).prop_shuffle()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_valid_layouts_round_trip(
        spec in arb_spec(),
        seed in prop::collection::vec(-1.0e6f32..1.0e6, 3 * 6 * 4),
    ) {
        let n = (spec.width * spec.height) as usize;
        let points: Vec<[f32; 3]> = (0..n).map(|i| [seed[3 * i], seed[3 * i + 1], seed[3 * i + 2]]).collect();
        let e = encode(&points, &spec);
        let d = e.layout().to_vec().unwrap();
        prop_assert_eq!(d.points, points);
        prop_assert_eq!(d.stats.non_finite, 0);
    }

    #[test]
    fn random_layouts_and_bytes_never_panic(
        fields in arb_fields(),
        width in prop_oneof![8 => 0u32..20, 1 => any::<u32>()],
        height in prop_oneof![8 => 0u32..5, 1 => any::<u32>()],
        steps in prop_oneof![
            // Mostly consistent: point_step covers the fields (plus a tail),
            // row_step covers the row (plus padding), data about fits.
            6 => (0u32..8, 0u32..8, -2i64..3).prop_map(Some),
            1 => Just(None),
        ],
        raw_steps in (prop_oneof![0u32..48, any::<u32>()], prop_oneof![0u32..512, any::<u32>()]),
        big_endian in any::<bool>(),
        mut data in prop::collection::vec(any::<u8>(), 0..1024),
    ) {
        let (point_step, row_step) = match steps {
            Some((tail, padding, slack)) => {
                let extent = fields
                    .iter()
                    .filter(|f| f.offset < 64)
                    .map(|f| u64::from(f.offset) + u64::from(datatype::size(f.datatype).unwrap_or(0)))
                    .max()
                    .unwrap_or(0);
                let point_step = u32::try_from(extent + u64::from(tail)).unwrap_or(u32::MAX);
                let row_step = u32::try_from(u64::from(width) * u64::from(point_step) + u64::from(padding)).unwrap_or(u32::MAX);
                let len = u64::from(row_step) * u64::from(height);
                if len < 1 << 16 {
                    data.resize(usize::try_from(len as i64 + slack).unwrap_or(0), 0x3F);
                }
                (point_step, row_step)
            }
            None => raw_steps,
        };
        let layout = CloudLayout { width, height, fields: &fields, is_bigendian: big_endian, point_step, row_step, data: &data };
        if let Ok(decoder) = layout.decoder() {
            let d = decoder.to_vec();
            prop_assert_eq!(d.stats.points + d.stats.non_finite, decoder.len());
            prop_assert_eq!(d.points.len(), d.stats.points);
            prop_assert!(d.points.iter().all(|p| p.iter().all(|c| c.is_finite())));
            // The specialised loops agree with the generic per-channel one.
            let mut generic = Vec::new();
            if let Ok(stats) = decoder.for_each_point_with_intensity(|p, _| generic.push(p)) {
                prop_assert_eq!(stats, d.stats);
                prop_assert_eq!(generic, d.points);
            }
        }
    }

    #[test]
    fn pcd_parser_never_panics_on_mutated_headers(
        edits in prop::collection::vec((0usize..400, any::<u8>()), 0..6),
        cut in 0usize..1200,
        pick in 0usize..3,
    ) {
        let mut file = match pick {
            0 => vlp20_compressed(),
            1 => VLP20_ASCII.as_bytes().to_vec(),
            _ => vlp16_bytes()[..1000].to_vec(),
        };
        for (at, b) in edits {
            if let Some(slot) = file.get_mut(at) {
                *slot = b;
            }
        }
        file.truncate(cut.max(1));
        if let Ok(pcd) = parse_pcd(&file) {
            let _ = pcd.layout().to_vec();
        }
    }

    #[test]
    fn pcd_parser_never_panics_on_random_bytes(
        header in prop::sample::select(vec![
            "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 1\nDATA binary\n",
            "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 1\nDATA binary_compressed\n",
            "FIELDS x y z i\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 2\nWIDTH 3\nDATA ascii\n",
            "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nDATA binary_compressed\n",
        ]),
        body in prop::collection::vec(any::<u8>(), 0..256),
    ) {
        let mut file = header.as_bytes().to_vec();
        file.extend(body);
        if let Ok(pcd) = parse_pcd(&file) {
            let _ = pcd.layout().to_vec();
        }
    }
}

// ---------------------------------------------------------------------------
// PCD errors

fn pcd_err(text: &str) -> FormatError {
    parse_pcd(text.as_bytes()).unwrap_err()
}

const XYZ_HEADER: &str = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\n";

#[test]
fn pcd_binary_data_shorter_than_the_header_says() {
    let mut file = format!("{XYZ_HEADER}DATA binary\n").into_bytes();
    file.extend([0u8; 23]);
    let e = parse_pcd(&file).unwrap_err();
    assert_eq!(
        e,
        FormatError::DataLength {
            array: "PCD DATA binary".into(),
            shape: vec![1, 2],
            dtype: "12-byte points".into(),
            expected: 24,
            found: 23
        }
    );
    assert_eq!(
        e.to_string(),
        "PCD DATA binary: expected 24 data bytes for shape [1, 2] of 12-byte points, found 23"
    );
    file.push(0);
    assert_eq!(parse_pcd(&file).unwrap().len(), 2);
}

#[test]
fn pcd_header_errors() {
    let cases: &[(String, &str)] = &[
        (
            XYZ_HEADER.to_string(),
            "PCD DATA: expected a DATA line ending the header, found end of file",
        ),
        (
            format!("{XYZ_HEADER}DATA binary_lz4\n"),
            "PCD DATA (line 10): expected ascii, binary or binary_compressed, found binary_lz4",
        ),
        (
            XYZ_HEADER.replace("POINTS 2", "POINTS 3") + "DATA ascii\n",
            "PCD POINTS (line 9): expected WIDTH 2 x HEIGHT 1 = 2, found 3",
        ),
        (
            XYZ_HEADER.replace("SIZE 4 4 4", "SIZE 4 4 8").replace("TYPE F F F", "TYPE F F I") + "DATA ascii\n",
            "PCD TYPE (line 4): expected I or U with SIZE 1, 2 or 4, or F with SIZE 4 or 8, found TYPE I SIZE 8 for field 'z'",
        ),
        (
            XYZ_HEADER.replace("SIZE 4 4 4", "SIZE 4 4 8").replace("TYPE F F F", "TYPE F F U") + "DATA ascii\n",
            "PCD TYPE (line 4): expected I or U with SIZE 1, 2 or 4, or F with SIZE 4 or 8, found TYPE U SIZE 8 for field 'z'",
        ),
        (
            XYZ_HEADER.replace("SIZE 4 4 4", "SIZE 4 4 2") + "DATA ascii\n",
            "PCD TYPE (line 4): expected I or U with SIZE 1, 2 or 4, or F with SIZE 4 or 8, found TYPE F SIZE 2 for field 'z'",
        ),
        (
            XYZ_HEADER.replace("COUNT 1 1 1", "COUNT 1 1") + "DATA ascii\n",
            "PCD COUNT (line 5): expected 3 values, one per field, found 2 values",
        ),
        (
            XYZ_HEADER.replace("COUNT 1 1 1", "COUNT 1 0 1") + "DATA ascii\n",
            "PCD COUNT (line 5): expected a count >= 1, found 0 for field 'y'",
        ),
        (
            XYZ_HEADER.replace("WIDTH 2", "WIDTH -2") + "DATA ascii\n",
            "PCD WIDTH (line 6): expected a non-negative integer that fits u32, found -2",
        ),
        (
            XYZ_HEADER.replace("VIEWPOINT 0 0 0 1 0 0 0", "VIEWPOINT 0 0 0 1") + "DATA ascii\n",
            "PCD VIEWPOINT (line 8): expected 7 numbers (tx ty tz qw qx qy qz), found 4 values",
        ),
        (
            XYZ_HEADER.replace("HEIGHT 1", "HEIGHT 1\nWIDTH 2") + "DATA ascii\n",
            "PCD WIDTH (line 8): expected one WIDTH line, found a second one (first on line 6)",
        ),
        (
            XYZ_HEADER.replace("HEIGHT 1", "DEPTH 1") + "DATA ascii\n",
            "PCD header (line 7): expected a line starting with one of VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS, DATA, found \"DEPTH\"",
        ),
        (
            "FIELDS\nSIZE\nTYPE\nWIDTH 0\nDATA ascii\n".to_string(),
            "PCD FIELDS: expected a FIELDS line naming at least one field, found none",
        ),
        (
            "FIELDS x y z\nTYPE F F F\nWIDTH 0\nDATA ascii\n".to_string(),
            "PCD SIZE: expected a SIZE line, found none",
        ),
        (
            "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDATA ascii\n".to_string(),
            "PCD WIDTH: expected a WIDTH or POINTS line, found neither",
        ),
    ];
    for (text, message) in cases {
        let e = pcd_err(text);
        assert!(matches!(e, FormatError::Pcd { .. }), "{e:?}");
        assert_eq!(e.to_string(), *message);
    }
    // Not text at all.
    let e = parse_pcd(&[0xFF, 0xFE, b'\n']).unwrap_err();
    assert_eq!(
        e.to_string(),
        "PCD header (line 1): expected a line of ASCII text, found binary bytes"
    );
}

#[test]
fn pcd_point_counts_beyond_the_limit_are_refused_before_allocating() {
    let text = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 65536\nHEIGHT 65536\nDATA binary\n";
    assert!(matches!(pcd_err(text), FormatError::TooLarge { .. }));
    // Under the point cap but a row of more than 4 GiB.
    let text =
        "FIELDS x y z big\nSIZE 4 4 4 8\nTYPE F F F F\nCOUNT 1 1 1 100000000\nWIDTH 100\nDATA binary\n";
    assert!(matches!(pcd_err(text), FormatError::TooLarge { .. }));
    // An ASCII header promising far more points than its text holds.
    let text = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000000\nDATA ascii\n1 2 3\n";
    assert_eq!(
        pcd_err(text).to_string(),
        "PCD DATA (line 6): expected 100000000 points of 3 values, found 6 bytes of text"
    );
}

#[test]
fn pcd_ascii_data_errors() {
    let header = format!("{XYZ_HEADER}DATA ascii\n");
    let cases = [
        (
            "1 2 3\n4 5\n",
            "PCD DATA (line 12): expected 3 values, found fewer",
        ),
        (
            "1 2 3\n4 5 6 7\n",
            "PCD DATA (line 12): expected 3 values, found more",
        ),
        ("1 2 3\n", "PCD DATA: expected 2 point lines, found 1"),
        (
            "1 2 3\n4 5 6\n7 8 9\n",
            "PCD DATA (line 13): expected 2 point lines, found more",
        ),
        (
            "1 2 3\n4 five 6\n",
            "PCD DATA (line 12): expected a number (FLOAT32) for field 'y', found five",
        ),
    ];
    for (body, message) in cases {
        assert_eq!(pcd_err(&format!("{header}{body}")).to_string(), message);
    }
    let header = "FIELDS i\nSIZE 1\nTYPE U\nWIDTH 1\nDATA ascii\n";
    assert_eq!(
        pcd_err(&format!("{header}256\n")).to_string(),
        "PCD DATA (line 6): expected a non-negative integer (UINT8) for field 'i', found 256"
    );
    let header = "FIELDS i\nSIZE 2\nTYPE I\nWIDTH 1\nDATA ascii\n";
    assert_eq!(
        pcd_err(&format!("{header}-40000\n")).to_string(),
        "PCD DATA (line 6): expected an integer (INT16) for field 'i', found -40000"
    );
}

#[test]
fn pcd_compressed_data_errors() {
    let good = vlp20_compressed();
    let body_at = VLP20_COMPRESSED_HEADER.len();
    // Wrong uncompressed size.
    let mut file = good.clone();
    file[body_at + 4..body_at + 8].copy_from_slice(&641u32.to_le_bytes());
    assert_eq!(
        parse_pcd(&file).unwrap_err().to_string(),
        "PCD DATA: expected an uncompressed size of 640 bytes (points x point size), found 641"
    );
    // Truncated compressed data.
    let file = &good[..good.len() - 1];
    assert_eq!(
        parse_pcd(file).unwrap_err().to_string(),
        "PCD DATA: expected 566 bytes of compressed data, found 565"
    );
    // Sizes cut short.
    let file = &good[..body_at + 5];
    assert_eq!(
        parse_pcd(file).unwrap_err().to_string(),
        "PCD DATA: expected 8 bytes of compressed and uncompressed sizes, found 5 bytes"
    );
    // A back reference before the start of the output.
    let mut file = good.clone();
    file[body_at + 8] = 0xE0;
    let e = parse_pcd(&file).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("PCD DATA: expected valid LZF data, found a back reference"),
        "{e}"
    );
    // Decompresses to fewer bytes than promised.
    let mut file = VLP20_COMPRESSED_HEADER.as_bytes().to_vec();
    file.extend(2u32.to_le_bytes());
    file.extend(640u32.to_le_bytes());
    file.extend([0, 7]);
    assert!(matches!(
        parse_pcd(&file).unwrap_err(),
        FormatError::DataLength {
            expected: 640,
            found: 1,
            ..
        }
    ));
}

// ---------------------------------------------------------------------------
// Clouds in the shared bags.
//
// The bag reader (src/bag/) is being written alongside this decoder, so these
// tests reproduce the clouds' layouts and contents from facts extracted with
// Python `rosbags` 0.10.11 (`AnyReader`, first message of each topic unless
// noted). The VLP-16 and map clouds in the derived bag hold data byte-identical
// to the PCD files' data sections (checked in Python), so the PCD bytes stand
// in for the bag payload here.
//
// TODO(lead, once src/bag/ lands): read each topic below from the bag, build a
// `CloudLayout` from the `PointCloud2` and assert, per topic, that the layout
// equals `BagCloud::fields`/`point_step`/`row_step`/`width`/`height`, and:
// - derived_realclouds_rosbags_mcap /velodyne_points: 1 message, frame
//   `velodyne`, stamp 1673400472.188016708; decodes to the same 14,831 points as
//   the PCD (`vlp16_frame_decodes_with_numpy_coordinates`), is_dense true;
//   point 7415 = [-4.5684576, -0.28902367, 1.0568202], intensity 69.
// - derived_realclouds_rosbags_mcap /map_cloud: 1 message, frame `map`, stamp
//   1673400472.138016708; the 101,080 map points and bounds
//   (`map_decodes_with_numpy_coordinates_and_bounds`); intensity all 0.0.
// - sick /cloud: 89 messages, frame `cloud`, 541 points each (48,149 in all), no
//   non-finite point, z == 0.0 and intensity == 0.0 in every point of every
//   message; first message: point 0 = [-0.02969833, -0.029698642, 0],
//   point 270 = [1.337, -2.1392163e-06, 0], point 540 = [-0.021920128,
//   0.021920493, 0]; x in [-0.28445223, 1.4102795], y in [-2.8677318,
//   1.2759323]; over all messages x in [-0.28886235, 2.2441568], y in
//   [-3.0888321, 1.2830915]; 2,345 points at exactly (0, 0, 0).
// - sick /cloud_radar_rawtarget: 139 messages, frame `radar`, 8 points (104
//   messages) or 7 (35), 1,077 in all, z == 0 everywhere; first message as in
//   `RADAR_RAWTARGET_FIRST` below.
// - sick /cloud_radar_track: 108 messages, frame `radar`, 6 points each (648),
//   z == 0 everywhere; first message as in `RADAR_TRACK_FIRST` below.

/// One PointCloud2 topic of the shared bags, as `rosbags` reads it.
struct BagCloud {
    bag: &'static str,
    topic: &'static str,
    messages: usize,
    width: u32,
    height: u32,
    point_step: u32,
    row_step: u32,
    /// (name, offset, datatype, count)
    fields: &'static [(&'static str, u32, u8, u32)],
}

const F32: u8 = datatype::FLOAT32;

const BAG_CLOUDS: &[BagCloud] = &[
    BagCloud {
        bag: "derived_realclouds_rosbags_mcap",
        topic: "/velodyne_points",
        messages: 1,
        width: 14_831,
        height: 1,
        point_step: 32,
        row_step: 474_592,
        fields: &[
            ("x", 0, F32, 1),
            ("y", 4, F32, 1),
            ("z", 8, F32, 1),
            ("intensity", 12, datatype::UINT8, 1),
            ("return_type", 13, datatype::UINT8, 1),
            ("channel", 14, datatype::UINT16, 1),
            ("azimuth", 16, F32, 1),
            ("elevation", 20, F32, 1),
            ("distance", 24, F32, 1),
            ("time_stamp", 28, datatype::UINT32, 1),
        ],
    },
    BagCloud {
        bag: "derived_realclouds_rosbags_mcap",
        topic: "/map_cloud",
        messages: 1,
        width: 101_080,
        height: 1,
        point_step: 16,
        row_step: 1_617_280,
        fields: &[
            ("x", 0, F32, 1),
            ("y", 4, F32, 1),
            ("z", 8, F32, 1),
            ("intensity", 12, F32, 1),
        ],
    },
    BagCloud {
        bag: "sick_rms_lms_converted_ros2_mcap",
        topic: "/cloud",
        messages: 89,
        width: 541,
        height: 1,
        point_step: 16,
        row_step: 8_656,
        fields: &[
            ("x", 0, F32, 1),
            ("y", 4, F32, 1),
            ("z", 8, F32, 1),
            ("intensity", 12, F32, 1),
        ],
    },
    BagCloud {
        bag: "sick_rms_lms_converted_ros2_mcap",
        topic: "/cloud_radar_rawtarget",
        messages: 139,
        width: 8,
        height: 1,
        point_step: 20,
        row_step: 160,
        fields: &[
            ("x", 0, F32, 1),
            ("y", 4, F32, 1),
            ("z", 8, F32, 1),
            ("vrad", 12, F32, 1),
            ("amplitude", 16, F32, 1),
        ],
    },
    BagCloud {
        bag: "sick_rms_lms_converted_ros2_mcap",
        topic: "/cloud_radar_track",
        messages: 108,
        width: 6,
        height: 1,
        point_step: 32,
        row_step: 192,
        fields: &[
            ("x", 0, F32, 1),
            ("y", 4, F32, 1),
            ("z", 8, F32, 1),
            ("vx", 12, F32, 1),
            ("vy", 16, F32, 1),
            ("vz", 20, F32, 1),
            ("objLen", 24, F32, 1),
            ("objId", 28, F32, 1),
        ],
    },
];

impl BagCloud {
    fn field_descs(&self) -> Vec<FieldDesc> {
        self.fields
            .iter()
            .map(|&(n, o, d, c)| FieldDesc::new(n, o, d, c))
            .collect()
    }

    fn layout<'a>(&self, fields: &'a [FieldDesc], data: &'a [u8]) -> CloudLayout<'a> {
        CloudLayout {
            width: self.width,
            height: self.height,
            fields,
            is_bigendian: false,
            point_step: self.point_step,
            row_step: self.row_step,
            data,
        }
    }

    fn get(topic: &str) -> &'static BagCloud {
        BAG_CLOUDS.iter().find(|c| c.topic == topic).unwrap()
    }
}

/// The first `/cloud_radar_rawtarget` message's data (160 bytes): all zero but
/// point 0, x = 1.0 and amplitude = 21.0.
fn radar_rawtarget_first() -> Vec<u8> {
    let mut data = vec![0u8; 160];
    data[0..4].copy_from_slice(&1.0f32.to_le_bytes()); // 00 00 80 3f
    data[16..20].copy_from_slice(&21.0f32.to_le_bytes()); // 00 00 a8 41
    data
}

/// The first `/cloud_radar_track` message's data (192 bytes): all zero but
/// point 0, x = 4.784, objLen = 0.5, objId = 52.0.
fn radar_track_first() -> Vec<u8> {
    let mut data = vec![0u8; 192];
    data[0..4].copy_from_slice(&[0x88, 0x16, 0x99, 0x40]); // 4.7840004
    data[24..28].copy_from_slice(&0.5f32.to_le_bytes());
    data[28..32].copy_from_slice(&52.0f32.to_le_bytes());
    data
}

#[test]
fn every_bag_layout_is_accepted_and_counts_its_points() {
    for cloud in BAG_CLOUDS {
        let fields = cloud.field_descs();
        let data = vec![0u8; (cloud.row_step * cloud.height) as usize];
        let d = cloud.layout(&fields, &data).to_vec().unwrap();
        assert_eq!(
            d.stats.points,
            (cloud.width * cloud.height) as usize,
            "{} {}",
            cloud.bag,
            cloud.topic
        );
        assert!(cloud.messages >= 1);
        assert_eq!(
            cloud
                .layout(&fields, &data)
                .decoder()
                .unwrap()
                .has_intensity(),
            cloud.fields.iter().any(|f| f.0 == "intensity")
        );
    }
}

#[test]
fn velodyne_points_native_layout_reads_the_vlp16_bytes() {
    let cloud = BagCloud::get("/velodyne_points");
    let fields = cloud.field_descs();
    let bytes = shared_data(VLP16);
    let layout = cloud.layout(&fields, &bytes[282..]);
    let decoder = layout.decoder().unwrap();
    let mut seen = Vec::new();
    let stats = decoder
        .for_each_point_with_intensity(|p, i| seen.push((p, i)))
        .unwrap();
    assert_eq!(stats.points, 14_831);
    assert_eq!(
        seen[7415],
        ([-4.568_457_6, -0.289_023_67, 1.056_820_2], 69.0)
    );
    // The same layout the PCD header gives.
    assert_eq!(parse_pcd(&bytes).unwrap().fields, fields);
}

#[test]
fn map_cloud_layout_reads_the_map_bytes() {
    let cloud = BagCloud::get("/map_cloud");
    let fields = cloud.field_descs();
    let bytes = shared_data(MAP);
    let d = cloud.layout(&fields, &bytes[190..]).to_vec().unwrap();
    assert_eq!(d.stats.points, 101_080);
    assert_eq!(d.points[50_540], [8.221_614, -1.873_887_3, -0.853_622_56]);
}

#[test]
fn radar_clouds_first_messages() {
    let cloud = BagCloud::get("/cloud_radar_rawtarget");
    let fields = cloud.field_descs();
    let data = radar_rawtarget_first();
    let d = cloud.layout(&fields, &data).to_vec().unwrap();
    assert_eq!(d.stats.points, 8);
    assert_eq!(d.points[0], [1.0, 0.0, 0.0]);
    assert!(d.points[1..].iter().all(|p| *p == [0.0; 3]));

    let cloud = BagCloud::get("/cloud_radar_track");
    let fields = cloud.field_descs();
    let data = radar_track_first();
    let d = cloud.layout(&fields, &data).to_vec().unwrap();
    assert_eq!(d.stats.points, 6);
    assert_eq!(d.points[0], [4.784_000_4, 0.0, 0.0]);
    assert!(d.points[1..].iter().all(|p| *p == [0.0; 3]));
}
