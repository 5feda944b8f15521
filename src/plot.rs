//! Learning curves: parsing the CSV that end-to-end training writes, the
//! per-model statistics over seeds, and the plot (mean line and min–max band
//! per model, %Error on a log axis against epochs, like the paper's Fig. 4).
//! Pure: text in, numbers and pixels out.

use std::collections::BTreeMap;

use image::{Rgb, RgbImage};

/// One run's curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Model name (`cin`, `vin`, ...).
    pub model: String,
    /// Training seed.
    pub seed: u64,
    /// Per epoch in order: (epoch, train loss, validation %Error, mazes/s).
    pub points: Vec<CurvePoint>,
}

/// One epoch of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean training loss.
    pub train_loss: f64,
    /// Validation %Error.
    pub valid_error: f64,
    /// Training throughput.
    pub mazes_per_s: f64,
}

/// Parses learning-curve CSV text (the header names the columns; `model`,
/// `seed`, `epoch`, `valid_error_pct` are required). Rows of one
/// (model, seed) form one curve, sorted by epoch.
pub fn parse_curves(text: &str) -> Result<Vec<Curve>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or("empty file")?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| {
        cols.iter()
            .position(|c| *c == name)
            .ok_or(format!("no column {name:?} in the header"))
    };
    let (mi, si, ei, vi) = (
        col("model")?,
        col("seed")?,
        col("epoch")?,
        col("valid_error_pct")?,
    );
    let (li, ti) = (col("train_loss").ok(), col("mazes_per_s").ok());
    let mut runs: BTreeMap<(String, u64), Vec<CurvePoint>> = BTreeMap::new();
    for (n, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |i: usize| {
            f.get(i)
                .copied()
                .ok_or(format!("line {}: too few fields", n + 1))
        };
        let num = |i: usize| -> Result<f64, String> {
            get(i)?
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or(format!("line {}: field {} is not a number", n + 1, i + 1))
        };
        let seed = get(si)?
            .parse::<u64>()
            .map_err(|_| format!("line {}: bad seed", n + 1))?;
        let epoch = get(ei)?
            .parse::<usize>()
            .map_err(|_| format!("line {}: bad epoch", n + 1))?;
        let point = CurvePoint {
            epoch,
            train_loss: li.map(num).transpose()?.unwrap_or(f64::NAN),
            valid_error: num(vi)?,
            mazes_per_s: ti.map(num).transpose()?.unwrap_or(f64::NAN),
        };
        runs.entry((get(mi)?.to_string(), seed))
            .or_default()
            .push(point);
    }
    if runs.is_empty() {
        return Err("no data rows".into());
    }
    Ok(runs
        .into_iter()
        .map(|((model, seed), mut points)| {
            points.sort_by_key(|p| p.epoch);
            points.dedup_by_key(|p| p.epoch);
            Curve {
                model,
                seed,
                points,
            }
        })
        .collect())
}

/// Mean, min and max over seeds of one model at every epoch all its runs have.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Model name.
    pub model: String,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Per epoch: (epoch, mean, min, max) validation %Error.
    pub epochs: Vec<(usize, f64, f64, f64)>,
    /// Mean training throughput over all epochs of all runs.
    pub mazes_per_s: f64,
}

/// The bands of every model, in order of first appearance.
pub fn bands(curves: &[Curve]) -> Vec<Band> {
    let mut order: Vec<&str> = Vec::new();
    for c in curves {
        if !order.contains(&c.model.as_str()) {
            order.push(&c.model);
        }
    }
    order
        .into_iter()
        .map(|model| {
            let runs: Vec<&Curve> = curves.iter().filter(|c| c.model == model).collect();
            let last = runs
                .iter()
                .map(|c| c.points.last().map_or(0, |p| p.epoch))
                .min()
                .unwrap_or(0);
            let mut epochs = Vec::new();
            for e in 1..=last {
                let v: Vec<f64> = runs
                    .iter()
                    .filter_map(|c| c.points.iter().find(|p| p.epoch == e))
                    .map(|p| p.valid_error)
                    .collect();
                if v.len() == runs.len() {
                    let mean = v.iter().sum::<f64>() / v.len() as f64;
                    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
                    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    epochs.push((e, mean, min, max));
                }
            }
            let t: Vec<f64> = runs
                .iter()
                .flat_map(|c| c.points.iter().map(|p| p.mazes_per_s))
                .filter(|v| v.is_finite())
                .collect();
            Band {
                model: model.to_string(),
                seeds: runs.iter().map(|c| c.seed).collect(),
                epochs,
                mazes_per_s: t.iter().sum::<f64>() / t.len().max(1) as f64,
            }
        })
        .collect()
}

/// The comparison as JSON: per model the final %Error (mean, min, max,
/// spread) and throughput; for `cin` against `vin`, whether CIN's mean (and
/// its worst seed, against VIN's best) is lower at every epoch from the 5th.
pub fn compare(curves: &[Curve]) -> serde_json::Value {
    let bands = bands(curves);
    let mut models = serde_json::Map::new();
    for b in &bands {
        let last = b.epochs.last();
        models.insert(
            b.model.clone(),
            serde_json::json!({
                "seeds": b.seeds,
                "epochs": b.epochs.len(),
                "final_error_mean": last.map(|e| e.1),
                "final_error_min": last.map(|e| e.2),
                "final_error_max": last.map(|e| e.3),
                "final_error_spread": last.map(|e| e.3 - e.2),
                "mazes_per_s": b.mazes_per_s,
                "error_mean_per_epoch": b.epochs.iter().map(|e| e.1).collect::<Vec<_>>(),
            }),
        );
    }
    if let Some(verdict) = cin_below_vin(&bands) {
        models.insert("cin_vs_vin".into(), verdict);
    }
    serde_json::Value::Object(models)
}

fn cin_below_vin(bands: &[Band]) -> Option<serde_json::Value> {
    let cin = bands.iter().find(|b| b.model == "cin")?;
    let vin = bands.iter().find(|b| b.model == "vin")?;
    let pairs: Vec<_> = cin
        .epochs
        .iter()
        .filter(|e| e.0 >= 5)
        .filter_map(|c| vin.epochs.iter().find(|v| v.0 == c.0).map(|v| (c, v)))
        .collect();
    let mean_below = !pairs.is_empty() && pairs.iter().all(|(c, v)| c.1 < v.1);
    let band_below = !pairs.is_empty() && pairs.iter().all(|(c, v)| c.3 < v.2);
    let spread = |b: &Band| b.epochs.last().map(|e| e.3 - e.2);
    Some(serde_json::json!({
        "epochs_compared": pairs.len(),
        "mean_below_from_epoch_5": mean_below,
        "worst_cin_below_best_vin_from_epoch_5": band_below,
        "cin_spread_smaller": matches!((spread(cin), spread(vin)), (Some(c), Some(v)) if c < v),
    }))
}

/// A markdown table of the comparison.
pub fn markdown_table(curves: &[Curve]) -> String {
    let bands = bands(curves);
    let mut out = String::from(
        "| model | seeds | epochs | %Error at epoch 5 (mean) | final %Error mean | min | max | spread | mazes/s |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for b in &bands {
        let at5 = b.epochs.iter().find(|e| e.0 == 5).map(|e| e.1);
        let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
        let last = b.epochs.last();
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} |\n",
            b.model,
            b.seeds.len(),
            b.epochs.len(),
            fmt(at5),
            fmt(last.map(|e| e.1)),
            fmt(last.map(|e| e.2)),
            fmt(last.map(|e| e.3)),
            fmt(last.map(|e| e.3 - e.2)),
            b.mazes_per_s
        ));
    }
    if let Some(v) = cin_below_vin(&bands) {
        let yes = |k: &str| {
            if v[k].as_bool() == Some(true) {
                "yes"
            } else {
                "no"
            }
        };
        out.push_str(&format!(
            "\nCIN below VIN at every epoch from the 5th: mean {}, worst CIN seed below best VIN seed {}; CIN's final spread smaller: {}\n",
            yes("mean_below_from_epoch_5"),
            yes("worst_cin_below_best_vin_from_epoch_5"),
            yes("cin_spread_smaller")
        ));
    }
    out
}

const PALETTE: [[u8; 3]; 4] = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40]];
const WIDTH: u32 = 960;
const HEIGHT: u32 = 600;
const LEFT: i32 = 90;
const RIGHT: i32 = 30;
const TOP: i32 = 50;
const BOTTOM: i32 = 70;
/// The log axis spans 0.1% to 100%; lower values sit on its floor.
const LOG_MIN: f64 = -1.0;
const LOG_MAX: f64 = 2.0;

/// Draws every model's mean line and min–max band over seeds: validation
/// %Error (log axis, 0.1–100%) against epochs.
pub fn learning_curves_png(curves: &[Curve], title: &str) -> RgbImage {
    let mut img = RgbImage::from_pixel(WIDTH, HEIGHT, Rgb([255, 255, 255]));
    let bands = bands(curves);
    let last_epoch = bands
        .iter()
        .flat_map(|b| b.epochs.last().map(|e| e.0))
        .max()
        .unwrap_or(1)
        .max(2);
    let (x0, x1) = (LEFT, WIDTH as i32 - RIGHT);
    let (y0, y1) = (TOP, HEIGHT as i32 - BOTTOM);
    let px = |epoch: f64| x0 as f64 + (epoch - 1.0) / (last_epoch as f64 - 1.0) * (x1 - x0) as f64;
    let py = |err: f64| {
        let l = err.max(10f64.powf(LOG_MIN)).log10().clamp(LOG_MIN, LOG_MAX);
        y1 as f64 - (l - LOG_MIN) / (LOG_MAX - LOG_MIN) * (y1 - y0) as f64
    };
    // Grid and ticks.
    let grid = Rgb([225, 225, 225]);
    let ink = Rgb([40, 40, 40]);
    for decade in [0.1, 1.0, 10.0, 100.0] {
        let y = py(decade).round() as i32;
        hline(&mut img, x0, x1, y, grid);
        let label = if decade < 1.0 {
            "0.1".to_string()
        } else {
            format!("{decade:.0}")
        };
        text(&mut img, x0 - 10 - text_width(&label), y - 7, &label, ink);
        for k in 2..10 {
            let y = py(decade * k as f64).round() as i32;
            if decade < 100.0 {
                hline(&mut img, x0 - 4, x0, y, ink);
            }
        }
    }
    let step = if last_epoch > 30 { 10 } else { 5 };
    let mut e = 1;
    while e <= last_epoch {
        let x = px(e as f64).round() as i32;
        vline(&mut img, x, y0, y1, grid);
        let label = e.to_string();
        text(&mut img, x - text_width(&label) / 2, y1 + 10, &label, ink);
        e = if e == 1 { step } else { e + step };
        if e > last_epoch && e - step != last_epoch && e < last_epoch + step {
            e = last_epoch;
        }
    }
    // Bands, then means on top.
    for (i, b) in bands.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        let light = Rgb([
            ((c[0] as u16 + 3 * 255) / 4) as u8,
            ((c[1] as u16 + 3 * 255) / 4) as u8,
            ((c[2] as u16 + 3 * 255) / 4) as u8,
        ]);
        for w in b.epochs.windows(2) {
            let (a, z) = (w[0], w[1]);
            let (xa, xz) = (px(a.0 as f64), px(z.0 as f64));
            for x in xa.round() as i32..=xz.round() as i32 {
                let t = ((x as f64 - xa) / (xz - xa)).clamp(0.0, 1.0);
                let lo = py(a.2 + t * (z.2 - a.2));
                let hi = py(a.3 + t * (z.3 - a.3));
                for y in hi.round() as i32..=lo.round() as i32 {
                    blend(&mut img, x, y, light);
                }
            }
        }
    }
    for (i, b) in bands.iter().enumerate() {
        let c = Rgb(PALETTE[i % PALETTE.len()]);
        for w in b.epochs.windows(2) {
            line(
                &mut img,
                (px(w[0].0 as f64), py(w[0].1)),
                (px(w[1].0 as f64), py(w[1].1)),
                c,
            );
        }
        // Legend.
        let ly = y0 + 12 + 22 * i as i32;
        for y in ly..ly + 12 {
            hline(&mut img, x1 - 420, x1 - 396, y, c);
        }
        let label = format!("{} MEAN, MIN-MAX OF {} SEEDS", b.model, b.seeds.len());
        text(&mut img, x1 - 388, ly - 1, &label, ink);
    }
    // Axes and labels.
    hline(&mut img, x0, x1, y1, ink);
    vline(&mut img, x0, y0, y1, ink);
    text(
        &mut img,
        (x0 + x1) / 2 - text_width("EPOCH") / 2,
        y1 + 36,
        "EPOCH",
        ink,
    );
    text(&mut img, 8, y0 - 30, "%ERROR (LOG)", ink);
    text(
        &mut img,
        (x0 + x1) / 2 - text_width(title) / 2,
        14,
        title,
        ink,
    );
    img
}

fn put(img: &mut RgbImage, x: i32, y: i32, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// Paints a band pixel unless a darker band is already there (overlaps stay visible).
fn blend(img: &mut RgbImage, x: i32, y: i32, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        let p = img.get_pixel_mut(x as u32, y as u32);
        for k in 0..3 {
            p.0[k] = ((p.0[k] as u16 * c.0[k] as u16) / 255) as u8;
        }
    }
}

fn hline(img: &mut RgbImage, xa: i32, xb: i32, y: i32, c: Rgb<u8>) {
    for x in xa..=xb {
        put(img, x, y, c);
    }
}

fn vline(img: &mut RgbImage, x: i32, ya: i32, yb: i32, c: Rgb<u8>) {
    for y in ya..=yb {
        put(img, x, y, c);
    }
}

/// A 3-pixel-wide line.
fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        for dx in -1..=1 {
            for dy in -1..=1 {
                put(img, x.round() as i32 + dx, y.round() as i32 + dy, c);
            }
        }
    }
}

/// Glyph scale: 5 x 7 glyphs drawn at 2 x.
const SCALE: i32 = 2;

fn text_width(s: &str) -> i32 {
    s.chars().count() as i32 * 6 * SCALE
}

/// Draws `s` (upper-cased) with its top-left at (x, y).
fn text(img: &mut RgbImage, x: i32, y: i32, s: &str, c: Rgb<u8>) {
    for (i, ch) in s.chars().enumerate() {
        let rows = glyph(ch.to_ascii_uppercase());
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..5 {
                if bits >> (4 - col) & 1 == 1 {
                    for sy in 0..SCALE {
                        for sx in 0..SCALE {
                            put(
                                img,
                                x + i as i32 * 6 * SCALE + col * SCALE + sx,
                                y + r as i32 * SCALE + sy,
                                c,
                            );
                        }
                    }
                }
            }
        }
    }
}

/// The classic 5 x 7 bitmap font: digits, capitals and a little punctuation.
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        ',' => [0, 0, 0, 0, 0x0C, 0x04, 0x08],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        ':' => [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '/' => [0, 0x01, 0x02, 0x04, 0x08, 0x10, 0],
        '=' => [0, 0, 0x1F, 0, 0x1F, 0, 0],
        _ => [0; 7],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CSV: &str = "model,seed,epoch,train_loss,valid_error_pct,train_seconds,mazes_per_s\n\
        cin,1,1,1.0,10.0,1.0,100\ncin,1,2,0.5,2.0,1.0,100\n\
        cin,2,1,1.0,20.0,1.0,100\ncin,2,2,0.5,4.0,1.0,100\n\
        vin,1,1,1.0,50.0,1.0,50\nvin,1,2,0.9,40.0,1.0,50\n";

    #[test]
    fn bands_are_mean_min_max_over_seeds() {
        let curves = parse_curves(CSV).unwrap();
        assert_eq!(curves.len(), 3);
        let b = bands(&curves);
        assert_eq!(b[0].model, "cin");
        assert_eq!(b[0].epochs, vec![(1, 15.0, 10.0, 20.0), (2, 3.0, 2.0, 4.0)]);
        assert_eq!(
            b[1].epochs,
            vec![(1, 50.0, 50.0, 50.0), (2, 40.0, 40.0, 40.0)]
        );
        assert!((b[1].mazes_per_s - 50.0).abs() < 1e-9);
        let json = compare(&curves);
        assert_eq!(json["cin"]["final_error_spread"], 2.0);
    }

    #[test]
    fn bad_csv_is_an_error_not_a_panic() {
        assert!(parse_curves("").is_err());
        assert!(parse_curves("model,seed\ncin,1\n").is_err());
        assert!(parse_curves("model,seed,epoch,valid_error_pct\ncin,x,1,2\n").is_err());
        assert!(parse_curves("model,seed,epoch,valid_error_pct\ncin,1,1\n").is_err());
        assert!(parse_curves("model,seed,epoch,valid_error_pct\ncin,1,1,nan\n").is_err());
    }

    #[test]
    fn plot_draws_each_model_in_its_colour() {
        let curves = parse_curves(CSV).unwrap();
        let img = learning_curves_png(&curves, "test");
        let has = |c: [u8; 3]| img.pixels().any(|p| p.0 == c);
        assert!(has(PALETTE[0]) && has(PALETTE[1]));
        assert!(!has(PALETTE[2]));
    }
}
