//! ROS `map_server` / `nav2_map_server` maps: a YAML metadata file plus a
//! PGM or PNG image, turned into an occupancy grid with the values and row order
//! of `nav_msgs/OccupancyGrid`.
//!
//! The YAML keys are those `nav2_map_server` reads (`loadMapYaml`):
//! `image`, `resolution`, `origin: [x, y, yaw]`, `negate` (0/1 or a bool),
//! `occupied_thresh`, `free_thresh` (all required) and `mode`
//! (`trinary`, `scale` or `raw`; default `trinary`). Other keys are ignored.
//!
//! Pixels are converted exactly as `nav2_map_server`'s `loadMapFromFile` does
//! (GraphicsMagick quantum arithmetic, emulated at 16 bits):
//!
//! * `shade` = mean of the R, G, B channels (gray images: R = G = B) on a 0..1
//!   scale; in **trinary** mode an image with an alpha channel also averages in
//!   the alpha value (opaque = 1), "to preserve existing behavior";
//! * `p` = `1 - shade` (i.e. `(255 - value) / 255`), or `shade` when `negate`;
//! * **trinary**: `p > occupied_thresh` -> 100, `p < free_thresh` -> 0, else -1;
//! * **scale**: a pixel that is not fully opaque -> -1; else as trinary, except
//!   that values in between become `rint(100 (p - free) / (occupied - free))`;
//! * **raw**: `round(255 shade)` if it lies in 0..=100, else -1 (`negate` is
//!   ignored, as in nav2).
//!
//! Row 0 of [`OccupancyMap::cells`] is the image's **bottom** row (lowest y),
//! as in `OccupancyGrid`; column 0 is the image's left column.
//!
//! A non-zero origin yaw is refused: nav2 only copies the yaw into the grid's
//! origin pose, and its consumers (costmaps, AMCL) treat grids as axis-aligned,
//! so a rotated map would be placed differently here than by the rest of the
//! navigation stack.

use std::io::Cursor;

use serde_yaml_ng::Value;

use hexnav_core::grid::{Cell, Grid};

use super::{one_line, FormatError};

/// Largest |yaw| (radians) still treated as an unrotated map.
const YAW_TOLERANCE: f64 = 1e-9;

/// How pixel values become cell values (the YAML `mode` key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapMode {
    /// Free (0), occupied (100) or unknown (-1). The default.
    #[default]
    Trinary,
    /// Free, occupied, or a 1..99 occupancy between the thresholds; any
    /// transparency means unknown.
    Scale,
    /// The pixel value itself, 0..=100; larger values are unknown.
    Raw,
}

/// The parsed map YAML.
#[derive(Debug, Clone, PartialEq)]
pub struct MapYaml {
    /// Image file name as written in the YAML (relative to the YAML's folder
    /// unless absolute).
    pub image: String,
    /// Metres per cell (finite, > 0).
    pub resolution_m: f64,
    /// World x of the lower-left corner of cell (0, 0), metres.
    pub origin_x_m: f64,
    /// World y of the lower-left corner of cell (0, 0), metres.
    pub origin_y_m: f64,
    /// Origin yaw, radians (always 0: rotated maps are refused).
    pub origin_yaw: f64,
    /// True if dark pixels are free and light ones occupied.
    pub negate: bool,
    /// Occupancy probability above which a cell is occupied (0..=1).
    pub occupied_thresh: f64,
    /// Occupancy probability below which a cell is free (0..=1, <= `occupied_thresh`).
    pub free_thresh: f64,
    /// Pixel interpretation.
    pub mode: MapMode,
}

/// An occupancy grid as `nav_msgs/OccupancyGrid` holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyMap {
    /// Metres per cell.
    pub resolution_m: f64,
    /// World x of the lower-left corner of cell (0, 0), metres.
    pub origin_x_m: f64,
    /// World y of the lower-left corner of cell (0, 0), metres.
    pub origin_y_m: f64,
    /// Origin yaw, radians (always 0, see the module docs).
    pub origin_yaw: f64,
    /// 0 = free, 100 = occupied, -1 = unknown (scale mode: also 1..99; raw
    /// mode: 0..=100). Row 0 is the lowest y (the image's bottom row); rows run
    /// along +y and columns along +x.
    pub cells: Grid<i8>,
}

impl OccupancyMap {
    /// Cell value of a free cell.
    pub const FREE: i8 = 0;
    /// Cell value of an occupied cell.
    pub const OCCUPIED: i8 = 100;
    /// Cell value of an unknown cell.
    pub const UNKNOWN: i8 = -1;

    /// Number of columns (image width).
    pub fn width(&self) -> usize {
        self.cells.cols()
    }

    /// Number of rows (image height).
    pub fn height(&self) -> usize {
        self.cells.rows()
    }

    /// The cell containing world point `(x, y)` (metres), or `None` outside
    /// the map (or for non-finite coordinates). Cell edges belong to the cell
    /// above/right of them.
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<Cell> {
        let fx = ((x - self.origin_x_m) / self.resolution_m).floor();
        let fy = ((y - self.origin_y_m) / self.resolution_m).floor();
        let inside =
            fx >= 0.0 && fy >= 0.0 && fx < self.width() as f64 && fy < self.height() as f64;
        inside.then(|| Cell::new(fy as usize, fx as usize))
    }

    /// World coordinates `(x, y)` of the centre of `cell` (metres). Cells
    /// outside the grid are extrapolated.
    pub fn cell_center(&self, cell: Cell) -> (f64, f64) {
        (
            self.origin_x_m + (cell.col as f64 + 0.5) * self.resolution_m,
            self.origin_y_m + (cell.row as f64 + 0.5) * self.resolution_m,
        )
    }
}

/// Loads a map: parses `yaml_text`, asks `fetch_image` for the bytes of the
/// image it names (the name exactly as written in the YAML — resolve relative
/// names against the YAML file's folder, as map_server does), and converts it.
pub fn parse_map_server<F>(yaml_text: &str, mut fetch_image: F) -> Result<OccupancyMap, FormatError>
where
    F: FnMut(&str) -> std::io::Result<Vec<u8>>,
{
    let meta = parse_map_yaml(yaml_text)?;
    let bytes = fetch_image(&meta.image).map_err(|e| FormatError::ImageRead {
        image: meta.image.clone(),
        kind: e.kind(),
        reason: one_line(e),
    })?;
    occupancy_from_image(&meta, &bytes)
}

/// Widest or tallest map image read [pixels].
pub const MAX_IMAGE_SIDE: u32 = 20_000;

/// Parses and validates map YAML text.
pub fn parse_map_yaml(text: &str) -> Result<MapYaml, FormatError> {
    let doc = yaml_mapping(text)?;
    let image = match doc.get("image") {
        Some(Value::String(s)) if !s.is_empty() => s.clone(),
        other => return Err(field_err("image", "a non-empty image file name", other)),
    };
    let resolution_m = number(&doc, "resolution", "a number > 0 (metres per cell)")?;
    if !(resolution_m.is_finite() && resolution_m > 0.0) {
        return Err(field_err(
            "resolution",
            "a number > 0 (metres per cell)",
            doc.get("resolution"),
        ));
    }
    let [origin_x_m, origin_y_m, origin_yaw] = parse_origin(&doc)?;
    let negate = parse_negate(&doc)?;
    let (occupied_thresh, free_thresh) = parse_thresholds(&doc)?;
    let mode = parse_mode(&doc)?;
    check_threshold_order(mode, occupied_thresh, free_thresh)?;
    Ok(MapYaml {
        image,
        resolution_m,
        origin_x_m,
        origin_y_m,
        origin_yaw,
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

/// The YAML document, which must be a mapping.
fn yaml_mapping(text: &str) -> Result<Value, FormatError> {
    let doc: Value = serde_yaml_ng::from_str(text).map_err(|e| FormatError::Yaml {
        reason: one_line(e),
    })?;
    if !doc.is_mapping() {
        return Err(FormatError::Yaml {
            reason: format!(
                "expected a mapping of keys to values, found {}",
                describe(Some(&doc))
            ),
        });
    }
    Ok(doc)
}

/// The `origin: [x, y, yaw]` key: three finite numbers, yaw 0.
fn parse_origin(doc: &Value) -> Result<[f64; 3], FormatError> {
    let origin_expected = "a list of 3 finite numbers [x, y, yaw]";
    let origin: Vec<f64> = match doc.get("origin") {
        Some(Value::Sequence(items)) if items.len() == 3 => items
            .iter()
            .map(scalar_f64)
            .collect::<Option<Vec<f64>>>()
            .filter(|v| v.iter().all(|x| x.is_finite()))
            .ok_or_else(|| field_err("origin", origin_expected, doc.get("origin")))?,
        other => return Err(field_err("origin", origin_expected, other)),
    };
    let origin_yaw = origin[2];
    if origin_yaw.abs() > YAW_TOLERANCE {
        return Err(FormatError::YamlField {
            field: "origin".to_owned(),
            expected: "yaw 0 (rotated maps are not supported)".to_owned(),
            found: format!("yaw {origin_yaw}"),
        });
    }
    Ok([origin[0], origin[1], origin_yaw])
}

/// The `negate` key: a bool, an integer (non-zero = true), or a string of either.
fn parse_negate(doc: &Value) -> Result<bool, FormatError> {
    Ok(match doc.get("negate") {
        Some(Value::Bool(b)) => *b,
        Some(Value::Number(n)) if n.as_i64().is_some() || n.as_u64().is_some() => {
            n.as_i64() != Some(0)
        }
        Some(Value::String(s)) => match s.trim() {
            "true" | "True" | "TRUE" => true,
            "false" | "False" | "FALSE" => false,
            t => match t.parse::<i64>() {
                Ok(v) => v != 0,
                Err(_) => return Err(field_err("negate", "0, 1 or a bool", doc.get("negate"))),
            },
        },
        other => return Err(field_err("negate", "0, 1 or a bool", other)),
    })
}

/// `(occupied_thresh, free_thresh)`, each in [0, 1].
fn parse_thresholds(doc: &Value) -> Result<(f64, f64), FormatError> {
    let occupied_thresh = number(doc, "occupied_thresh", "a number in [0, 1]")?;
    let free_thresh = number(doc, "free_thresh", "a number in [0, 1]")?;
    for (field, v) in [
        ("occupied_thresh", occupied_thresh),
        ("free_thresh", free_thresh),
    ] {
        if !(0.0..=1.0).contains(&v) {
            return Err(field_err(field, "a number in [0, 1]", doc.get(field)));
        }
    }
    Ok((occupied_thresh, free_thresh))
}

/// The `mode` key (`trinary` if absent).
fn parse_mode(doc: &Value) -> Result<MapMode, FormatError> {
    Ok(match doc.get("mode") {
        None => MapMode::Trinary,
        Some(Value::String(s)) => match s.as_str() {
            "trinary" => MapMode::Trinary,
            "scale" => MapMode::Scale,
            "raw" => MapMode::Raw,
            _ => return Err(field_err("mode", "trinary, scale or raw", doc.get("mode"))),
        },
        other => return Err(field_err("mode", "trinary, scale or raw", other)),
    })
}

/// `free_thresh` at most `occupied_thresh` (strictly below in scale mode,
/// which divides by their difference).
fn check_threshold_order(
    mode: MapMode,
    occupied_thresh: f64,
    free_thresh: f64,
) -> Result<(), FormatError> {
    let strict = mode == MapMode::Scale;
    if free_thresh > occupied_thresh || (strict && free_thresh == occupied_thresh) {
        return Err(FormatError::YamlField {
            field: "free_thresh".to_owned(),
            expected: format!(
                "a value {} occupied_thresh ({occupied_thresh})",
                if strict { "below" } else { "at most" }
            ),
            found: free_thresh.to_string(),
        });
    }
    Ok(())
}

/// Decodes a PGM/PPM/PNG image and converts it to an occupancy grid following
/// the rules in `meta` (see the module docs).
pub fn occupancy_from_image(
    meta: &MapYaml,
    image_bytes: &[u8],
) -> Result<OccupancyMap, FormatError> {
    let decode_err = |reason: String| FormatError::ImageDecode {
        image: meta.image.clone(),
        reason,
    };
    let mut reader = image::ImageReader::new(Cursor::new(image_bytes))
        .with_guessed_format()
        .map_err(|e| decode_err(one_line(e)))?;
    // A map of at most 20,000 x 20,000 cells and 64 MiB decoded: a small
    // file claiming a huge image is refused before it is allocated.
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(64 << 20);
    reader.limits(limits);
    if reader.format().is_none() {
        return Err(decode_err(
            "expected a PGM, PPM or PNG image, found unrecognised data".to_owned(),
        ));
    }
    let img = reader.decode().map_err(|e| decode_err(one_line(e)))?;
    let has_alpha = img.color().has_alpha();
    // 16-bit samples, as GraphicsMagick's Q16 quantum (8-bit v becomes 257 v).
    let rgba = img.to_rgba16();
    drop(img);
    let (width, height) = (rgba.width() as usize, rgba.height() as usize);
    let mut cells = vec![OccupancyMap::UNKNOWN; width.saturating_mul(height)];
    const MAX: f64 = 65535.0;
    for (x, y, px) in rgba.enumerate_pixels() {
        let [r, g, b, a] = px.0;
        let mut sum = f64::from(r) + f64::from(g) + f64::from(b);
        let mut channels = 3.0;
        if meta.mode == MapMode::Trinary && has_alpha {
            sum += f64::from(a);
            channels = 4.0;
        }
        let shade = sum / channels / MAX;
        let occ = if meta.negate { shade } else { 1.0 - shade };
        let value = match meta.mode {
            MapMode::Trinary => threshold(meta, occ).unwrap_or(OccupancyMap::UNKNOWN),
            MapMode::Scale => {
                if a != u16::MAX {
                    OccupancyMap::UNKNOWN
                } else {
                    threshold(meta, occ).unwrap_or_else(|| {
                        let ratio =
                            (occ - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh);
                        (ratio * 100.0).round_ties_even().clamp(0.0, 100.0) as i8
                    })
                }
            }
            MapMode::Raw => {
                let v = (shade * 255.0).round();
                if (0.0..=100.0).contains(&v) {
                    v as i8
                } else {
                    OccupancyMap::UNKNOWN
                }
            }
        };
        // Flip: image row y is grid row height - 1 - y.
        let row = height - 1 - y as usize;
        if let Some(slot) = cells.get_mut(row * width + x as usize) {
            *slot = value;
        }
    }
    let cells = Grid::from_vec(height, width, cells)
        .ok_or_else(|| decode_err(format!("image of {width} x {height} pixels is too large")))?;
    Ok(OccupancyMap {
        resolution_m: meta.resolution_m,
        origin_x_m: meta.origin_x_m,
        origin_y_m: meta.origin_y_m,
        origin_yaw: meta.origin_yaw,
        cells,
    })
}

/// Occupied or free by the thresholds, `None` in between.
fn threshold(meta: &MapYaml, occ: f64) -> Option<i8> {
    if meta.occupied_thresh < occ {
        Some(OccupancyMap::OCCUPIED)
    } else if occ < meta.free_thresh {
        Some(OccupancyMap::FREE)
    } else {
        None
    }
}

/// A number (or a string holding one) as `f64`.
fn scalar_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

/// The required numeric field `field`.
fn number(doc: &Value, field: &str, expected: &str) -> Result<f64, FormatError> {
    let v = doc.get(field);
    v.and_then(scalar_f64)
        .filter(|x| !x.is_nan())
        .ok_or_else(|| field_err(field, expected, v))
}

fn field_err(field: &str, expected: &str, found: Option<&Value>) -> FormatError {
    FormatError::YamlField {
        field: field.to_owned(),
        expected: expected.to_owned(),
        found: describe(found),
    }
}

/// A short description of a YAML value for error messages.
fn describe(v: Option<&Value>) -> String {
    match v {
        None => "nothing (key missing)".to_owned(),
        Some(Value::Null) => "null".to_owned(),
        Some(Value::Bool(b)) => b.to_string(),
        Some(Value::Number(n)) => n.to_string(),
        Some(Value::String(s)) => {
            let short: String = s.chars().take(40).collect();
            format!("{short:?}")
        }
        Some(Value::Sequence(items)) => format!("a list of {} items", items.len()),
        Some(Value::Mapping(_)) => "a mapping".to_owned(),
        Some(Value::Tagged(t)) => format!("a value tagged {}", t.tag),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const YAML: &str = "image: m.pgm\nresolution: 0.5\norigin: [-1.0, 2, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

    fn pgm(width: usize, height: usize, pixels: &[u8]) -> Vec<u8> {
        let mut out = format!("P5\n{width} {height}\n255\n").into_bytes();
        out.extend_from_slice(pixels);
        out
    }

    fn png_rgba(width: u32, height: u32, pixels: &[[u8; 4]]) -> Vec<u8> {
        let raw: Vec<u8> = pixels.iter().flatten().copied().collect();
        let img = image::RgbaImage::from_raw(width, height, raw).unwrap();
        let mut out = Cursor::new(Vec::new());
        image::DynamicImage::ImageRgba8(img)
            .write_to(&mut out, image::ImageFormat::Png)
            .unwrap();
        out.into_inner()
    }

    fn png_rgb(width: u32, height: u32, pixels: &[[u8; 3]]) -> Vec<u8> {
        let raw: Vec<u8> = pixels.iter().flatten().copied().collect();
        let img = image::RgbImage::from_raw(width, height, raw).unwrap();
        let mut out = Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb8(img)
            .write_to(&mut out, image::ImageFormat::Png)
            .unwrap();
        out.into_inner()
    }

    fn load(yaml: &str, image: Vec<u8>) -> Result<OccupancyMap, FormatError> {
        parse_map_server(yaml, move |_| Ok(image.clone()))
    }

    fn rows(map: &OccupancyMap) -> Vec<Vec<i8>> {
        map.cells
            .as_slice()
            .chunks(map.width())
            .map(<[i8]>::to_vec)
            .collect()
    }

    #[test]
    fn parses_yaml() {
        let m = parse_map_yaml(YAML).unwrap();
        assert_eq!(
            m,
            MapYaml {
                image: "m.pgm".into(),
                resolution_m: 0.5,
                origin_x_m: -1.0,
                origin_y_m: 2.0,
                origin_yaw: 0.0,
                negate: false,
                occupied_thresh: 0.65,
                free_thresh: 0.196,
                mode: MapMode::Trinary,
            }
        );
        let m =
            parse_map_yaml(&format!("{YAML}mode: scale\n").replace("negate: 0", "negate: true"))
                .unwrap();
        assert!(m.negate);
        assert_eq!(m.mode, MapMode::Scale);
        let m = parse_map_yaml(&YAML.replace("negate: 0", "negate: 1")).unwrap();
        assert!(m.negate);
        let m = parse_map_yaml(&YAML.replace("resolution: 0.5", "resolution: \"0.25\"")).unwrap();
        assert_eq!(m.resolution_m, 0.25);
    }

    #[test]
    fn yaml_errors() {
        let field = |yaml: &str| match parse_map_yaml(yaml) {
            Err(FormatError::YamlField { field, .. }) => field,
            other => panic!("expected a YamlField error, got {other:?}"),
        };
        assert_eq!(
            parse_map_yaml(&YAML.replace("image: m.pgm\n", "")).unwrap_err().to_string(),
            "map YAML field 'image': expected a non-empty image file name, found nothing (key missing)"
        );
        assert_eq!(field(&YAML.replace("image: m.pgm", "image: \"\"")), "image");
        assert_eq!(field(&YAML.replace("image: m.pgm", "image: [a]")), "image");
        assert_eq!(
            parse_map_yaml(&YAML.replace("resolution: 0.5", "resolution: -0.5"))
                .unwrap_err()
                .to_string(),
            "map YAML field 'resolution': expected a number > 0 (metres per cell), found -0.5"
        );
        assert_eq!(
            field(&YAML.replace("resolution: 0.5", "resolution: abc")),
            "resolution"
        );
        assert_eq!(
            field(&YAML.replace("resolution: 0.5", "resolution: .nan")),
            "resolution"
        );
        assert_eq!(
            parse_map_yaml(&YAML.replace("[-1.0, 2, 0.0]", "[-1.0, 2]")).unwrap_err().to_string(),
            "map YAML field 'origin': expected a list of 3 finite numbers [x, y, yaw], found a list of 2 items"
        );
        assert_eq!(
            field(&YAML.replace("[-1.0, 2, 0.0]", "[a, 2, 0.0]")),
            "origin"
        );
        assert_eq!(
            field(&YAML.replace("[-1.0, 2, 0.0]", "[.inf, 2, 0.0]")),
            "origin"
        );
        assert_eq!(
            parse_map_yaml(&YAML.replace("[-1.0, 2, 0.0]", "[-1.0, 2, 0.5]")).unwrap_err().to_string(),
            "map YAML field 'origin': expected yaw 0 (rotated maps are not supported), found yaw 0.5"
        );
        assert_eq!(field(&YAML.replace("negate: 0", "negate: 0.5")), "negate");
        assert_eq!(field(&YAML.replace("negate: 0", "negate: maybe")), "negate");
        assert_eq!(field(&YAML.replace("negate: 0\n", "")), "negate");
        assert_eq!(
            field(&YAML.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5")),
            "occupied_thresh"
        );
        assert_eq!(
            field(&YAML.replace("free_thresh: 0.196\n", "")),
            "free_thresh"
        );
        assert_eq!(
            parse_map_yaml(&YAML.replace("free_thresh: 0.196", "free_thresh: 0.7")).unwrap_err().to_string(),
            "map YAML field 'free_thresh': expected a value at most occupied_thresh (0.65), found 0.7"
        );
        // Equal thresholds: fine for trinary, not for scale (division by zero).
        let eq = YAML.replace("free_thresh: 0.196", "free_thresh: 0.65");
        assert!(parse_map_yaml(&eq).is_ok());
        assert_eq!(field(&format!("{eq}mode: scale\n")), "free_thresh");
        assert_eq!(
            parse_map_yaml(&format!("{YAML}mode: Trinary\n"))
                .unwrap_err()
                .to_string(),
            "map YAML field 'mode': expected trinary, scale or raw, found \"Trinary\""
        );
        assert_eq!(field(&format!("{YAML}mode: 3\n")), "mode");
        assert!(matches!(
            parse_map_yaml("image: [unclosed"),
            Err(FormatError::Yaml { .. })
        ));
        assert_eq!(
            parse_map_yaml("- a\n- b\n").unwrap_err().to_string(),
            "map YAML: expected a mapping of keys to values, found a list of 2 items"
        );
        assert!(matches!(parse_map_yaml(""), Err(FormatError::Yaml { .. })));
        let e = parse_map_yaml("a: b: c").unwrap_err().to_string();
        assert!(!e.contains('\n'), "{e}");
    }

    #[test]
    fn trinary_pgm_is_flipped() {
        // 3 x 2 image, top row: occupied, free, unknown (205); bottom row:
        // 80 (occupied: p = 0.686), 128 (unknown: p = 0.498), 254 (free).
        let map = load(YAML, pgm(3, 2, &[0, 254, 205, 80, 128, 254])).unwrap();
        assert_eq!((map.width(), map.height()), (3, 2));
        assert_eq!(rows(&map), vec![vec![100, -1, 0], vec![100, 0, -1]]);
        assert_eq!(
            (map.resolution_m, map.origin_x_m, map.origin_y_m),
            (0.5, -1.0, 2.0)
        );
    }

    #[test]
    fn negate_inverts() {
        let yaml = YAML.replace("negate: 0", "negate: 1");
        let map = load(&yaml, pgm(3, 1, &[0, 254, 205])).unwrap();
        // p = value / 255: 0 -> 0 free, 254 -> 0.996 occupied, 205 -> 0.804 occupied.
        assert_eq!(rows(&map), vec![vec![0, 100, 100]]);
    }

    #[test]
    fn rgb_is_averaged_not_luminance() {
        // (255, 255, 0): mean shade 2/3 -> p = 1/3 -> unknown (luminance would say free).
        // (0, 0, 255): p = 2/3 -> occupied. White -> free.
        let map = load(
            YAML,
            png_rgb(3, 1, &[[255, 255, 0], [0, 0, 255], [255, 255, 255]]),
        )
        .unwrap();
        assert_eq!(rows(&map), vec![vec![-1, 100, 0]]);
    }

    #[test]
    fn alpha_in_trinary_and_scale() {
        let pixels = [
            [255, 255, 255, 255], // opaque white
            [255, 255, 255, 0],   // transparent white
            [0, 0, 0, 0],         // transparent black
            [128, 128, 128, 255], // opaque mid grey
        ];
        // Trinary averages alpha in: transparent white has shade 3/4, p = 1/4 -> unknown;
        // transparent black p = 1 -> occupied.
        let map = load(YAML, png_rgba(4, 1, &pixels)).unwrap();
        assert_eq!(rows(&map), vec![vec![0, -1, 100, -1]]);
        // Scale: any transparency is unknown; mid grey p = 0.498 ->
        // rint(100 * (0.498 - 0.196) / (0.65 - 0.196)) = 67.
        let map = load(&format!("{YAML}mode: scale\n"), png_rgba(4, 1, &pixels)).unwrap();
        assert_eq!(rows(&map), vec![vec![0, -1, -1, 67]]);
    }

    #[test]
    fn raw_mode() {
        // round(255 * shade) = value; above 100 is unknown; negate ignored.
        let yaml = format!("{YAML}mode: raw\n").replace("negate: 0", "negate: 1");
        let map = load(&yaml, pgm(4, 1, &[0, 50, 100, 101])).unwrap();
        assert_eq!(rows(&map), vec![vec![0, 50, 100, -1]]);
    }

    #[test]
    fn sixteen_bit_gray() {
        // A 16-bit PGM: 65535 = white (free), 0 = black (occupied).
        let mut bytes = b"P5\n2 1\n65535\n".to_vec();
        bytes.extend_from_slice(&[0xff, 0xff, 0x00, 0x00]);
        let map = load(YAML, bytes).unwrap();
        assert_eq!(rows(&map), vec![vec![0, 100]]);
    }

    #[test]
    fn image_errors() {
        let e = parse_map_server(YAML, |name| {
            Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{name}: no such file"),
            ))
        })
        .unwrap_err();
        assert_eq!(
            e,
            FormatError::ImageRead {
                image: "m.pgm".into(),
                kind: std::io::ErrorKind::NotFound,
                reason: "m.pgm: no such file".into()
            }
        );
        assert!(matches!(
            load(YAML, b"hello, not an image".to_vec()),
            Err(FormatError::ImageDecode { ref reason, .. }) if reason.contains("unrecognised")
        ));
        // A truncated PGM and a truncated PNG.
        assert!(matches!(
            load(YAML, pgm(3, 2, &[0, 1])),
            Err(FormatError::ImageDecode { .. })
        ));
        let png = png_rgb(2, 2, &[[0, 0, 0]; 4]);
        assert!(matches!(
            load(YAML, png[..png.len() / 2].to_vec()),
            Err(FormatError::ImageDecode { .. })
        ));
        // The YAML is checked before the image is fetched.
        let mut fetched = false;
        let _ = parse_map_server("image: x.pgm\n", |_| {
            fetched = true;
            Ok(Vec::new())
        });
        assert!(!fetched);
    }

    #[test]
    fn world_and_cell_coordinates() {
        let map = load(YAML, pgm(3, 2, &[0; 6])).unwrap();
        // Origin (-1, 2), 0.5 m cells, 3 columns x 2 rows.
        assert_eq!(map.world_to_cell(-1.0, 2.0), Some(Cell::new(0, 0)));
        assert_eq!(map.world_to_cell(-0.01, 2.99), Some(Cell::new(1, 1)));
        assert_eq!(map.world_to_cell(0.49, 2.5), Some(Cell::new(1, 2)));
        assert_eq!(map.world_to_cell(0.5, 2.5), None);
        assert_eq!(map.world_to_cell(-1.01, 2.5), None);
        assert_eq!(map.world_to_cell(0.0, 3.0), None);
        assert_eq!(map.world_to_cell(f64::NAN, 2.5), None);
        assert_eq!(map.cell_center(Cell::new(1, 2)), (0.25, 2.75));
        for k in 0..map.cells.len() {
            let c = map.cells.cell(k);
            let (x, y) = map.cell_center(c);
            assert_eq!(map.world_to_cell(x, y), Some(c));
        }
    }

    #[test]
    fn fixture_map_small() {
        let yaml = include_str!("../../../tests/fixtures/map_small.yaml");
        let pgm_bytes: &[u8] = include_bytes!("../../../tests/fixtures/map_small.pgm");
        let mut asked = Vec::new();
        let map = parse_map_server(yaml, |name| {
            asked.push(name.to_owned());
            Ok(pgm_bytes.to_vec())
        })
        .unwrap();
        assert_eq!(asked, vec!["map_small.pgm"]);
        assert_eq!((map.width(), map.height()), (20, 12));
        assert_eq!(
            (map.resolution_m, map.origin_x_m, map.origin_y_m),
            (0.05, -1.0, -0.5)
        );
        let at = |x: usize, image_y: usize| map.cells[Cell::new(11 - image_y, x)];
        for x in 0..20 {
            assert_eq!(at(x, 0), 100);
            assert_eq!(at(x, 11), 100);
        }
        // Wall at x = 10, image rows 2..=6, i.e. grid rows 5..=9.
        for row in 0..12 {
            let want = if (5..=9).contains(&row) || row == 0 || row == 11 {
                100
            } else {
                0
            };
            assert_eq!(map.cells[Cell::new(row, 10)], want, "row {row}");
        }
        // Unknown patch x 14..=16, image rows 7..=9 = grid rows 2..=4.
        for row in 2..=4 {
            for col in 14..=16 {
                assert_eq!(map.cells[Cell::new(row, col)], -1);
            }
        }
        assert_eq!(map.cells[Cell::new(5, 14)], 0);
        assert_eq!(at(3, 9), 100); // 80: p = 0.686
        assert_eq!(at(5, 4), -1); // 128: p = 0.498
        let counts = |v: i8| map.cells.as_slice().iter().filter(|&&c| c == v).count();
        assert_eq!(counts(-1), 10);
        assert_eq!(counts(100), 2 * 20 + 2 * 10 + 5 + 1);
        assert_eq!(counts(0), 240 - 10 - 66);
        // World lookup: the patch's lower-left cell (row 2, col 14).
        assert_eq!(
            map.world_to_cell(-1.0 + 0.05 * 14.5, -0.5 + 0.05 * 2.5),
            Some(Cell::new(2, 14))
        );
        let (x, y) = map.cell_center(Cell::new(0, 0));
        assert!((x + 0.975).abs() < 1e-12 && (y + 0.475).abs() < 1e-12);
    }
}
