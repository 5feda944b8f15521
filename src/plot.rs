//! Learning curves: reading the CSV that end-to-end training writes, the
//! per-model statistics over seeds, and the plot (mean line and min–max band
//! per model, %Error on a log axis against epochs, like the paper's Fig. 4).
//! Pure: text in, numbers and pixels out.

use std::collections::BTreeMap;

use image::RgbImage;
use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::coord::types::RangedCoordusize;
use plotters::prelude::*;

use crate::render::{self, DrawError, SANS};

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

/// One row of a learning-curve CSV, by column name (others are ignored).
#[derive(Debug, serde::Deserialize)]
struct Row {
    model: String,
    seed: u64,
    epoch: usize,
    valid_error_pct: f64,
    train_loss: Option<f64>,
    mazes_per_s: Option<f64>,
}

/// The largest epoch a curve may have (the plot walks every epoch up to the
/// last).
const MAX_EPOCH: usize = 100_000;

/// Columns a learning-curve CSV must have.
const REQUIRED: [&str; 4] = ["model", "seed", "epoch", "valid_error_pct"];

/// Parses learning-curve CSV text (the header names the columns; `model`,
/// `seed`, `epoch`, `valid_error_pct` are required). Rows of one
/// (model, seed) form one curve, sorted by epoch. Errors name the line.
pub fn parse_curves(text: &str) -> Result<Vec<Curve>, String> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| csv_error(&e, None))?.clone();
    if header.is_empty() {
        return Err("empty file".into());
    }
    if let Some(name) = REQUIRED.iter().find(|n| !header.iter().any(|c| c == **n)) {
        return Err(format!("no column {name:?} in the header"));
    }
    let mut runs: BTreeMap<(String, u64), Vec<CurvePoint>> = BTreeMap::new();
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(&e, Some(&header)))?;
        let line = record.position().map_or(0, csv::Position::line);
        let row: Row = record
            .deserialize(Some(&header))
            .map_err(|e| csv_error(&e, Some(&header)))?;
        let finite = |name: &str, v: f64| {
            v.is_finite()
                .then_some(v)
                .ok_or(format!("line {line}: {name} {v} is not a finite number"))
        };
        let optional = |name: &str, v: Option<f64>| v.map_or(Ok(f64::NAN), |v| finite(name, v));
        if row.epoch > MAX_EPOCH {
            return Err(format!(
                "line {line}: epoch {} is beyond {MAX_EPOCH}",
                row.epoch
            ));
        }
        let point = CurvePoint {
            epoch: row.epoch,
            train_loss: optional("train_loss", row.train_loss)?,
            valid_error: finite("valid_error_pct", row.valid_error_pct)?,
            mazes_per_s: optional("mazes_per_s", row.mazes_per_s)?,
        };
        runs.entry((row.model, row.seed)).or_default().push(point);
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

/// A CSV error in words: which line, which column, what is wrong.
fn csv_error(e: &csv::Error, header: Option<&csv::StringRecord>) -> String {
    let line = e
        .position()
        .map_or(String::new(), |p| format!("line {}: ", p.line()));
    match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => {
            let column = err.field().and_then(|i| header?.get(i as usize));
            format!("{line}bad {}: {}", column.unwrap_or("field"), err.kind())
        }
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{line}{len} fields where the header has {expected_len}"),
        csv::ErrorKind::Utf8 { err, .. } => format!("{line}not UTF-8 text ({err})"),
        _ => format!("{line}{e}"),
    }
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

const PALETTE: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
];
const WIDTH: u32 = 960;
const HEIGHT: u32 = 600;
/// The log axis spans 0.1% to 100%; lower values sit on its floor.
const ERROR_MIN: f64 = 0.1;
const ERROR_MAX: f64 = 100.0;

/// The learning-curve chart: epochs across, %Error up on a log axis.
type CurveChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<RangedCoordusize, WithKeyPoints<LogCoord<f64>>>,
>;

/// The %Error axis: labelled at 1, 2 and 5 of every decade, lines at the rest.
fn error_axis() -> WithKeyPoints<LogCoord<f64>> {
    let decades = [0.1, 1.0, 10.0];
    let at = |ks: &'static [f64]| {
        decades
            .iter()
            .flat_map(move |d| ks.iter().map(move |k| k * d))
    };
    let mut labelled: Vec<f64> = at(&[1.0, 2.0, 5.0]).collect();
    labelled.push(ERROR_MAX);
    (ERROR_MIN..ERROR_MAX)
        .log_scale()
        .with_key_points(labelled)
        .with_light_points(at(&[3.0, 4.0, 6.0, 7.0, 8.0, 9.0]))
}

/// Draws every model's mean line and min–max band over seeds: validation
/// %Error (log axis, 0.1–100%) against epochs, 960 x 600, with a legend.
pub fn learning_curves_png(curves: &[Curve], title: &str) -> Result<RgbImage, DrawError> {
    let bands = bands(curves);
    let last_epoch = bands
        .iter()
        .flat_map(|b| b.epochs.last().map(|e| e.0))
        .max()
        .unwrap_or(1)
        .max(2);
    render::picture(WIDTH, HEIGHT, |root| {
        root.fill(&WHITE)?;
        let mut chart = framed(root, title).build_cartesian_2d(1..last_epoch, error_axis())?;
        chart
            .configure_mesh()
            .x_desc("epoch")
            .y_desc("validation %Error (log scale)")
            .x_labels(last_epoch.min(16))
            .y_label_formatter(&|v| {
                if *v < 0.95 {
                    format!("{v:.1}%")
                } else {
                    format!("{v:.0}%")
                }
            })
            .label_style((SANS, 15))
            .axis_desc_style((SANS, 17))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()?;
        for (i, band) in bands.iter().enumerate() {
            draw_band(&mut chart, band, PALETTE[i % PALETTE.len()])?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((SANS, 15))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(150, 150, 150))
            .draw()?;
        Ok(())
    })
}

/// The plots' frame: the title, margins and room for the axis labels.
fn framed<'a, 'b, 'c>(
    root: &'a render::Area<'c>,
    title: &'b str,
) -> ChartBuilder<'a, 'b, BitMapBackend<'c>> {
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(title, (SANS, 24))
        .margin(20)
        .x_label_area_size(55)
        .y_label_area_size(80);
    builder
}

/// One measured series (`(x, y)` points in order) as a line with a dot per
/// point, 960 x 600: for figures over time (the soak's memory).
pub fn series_png(
    points: &[(f64, f64)],
    title: &str,
    x_desc: &str,
    y_desc: &str,
) -> Result<RgbImage, DrawError> {
    let finite: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let x_max = finite.iter().map(|p| p.0).fold(1.0, f64::max);
    let y_max = finite.iter().map(|p| p.1).fold(1.0, f64::max) * 1.1;
    render::picture(WIDTH, HEIGHT, |root| {
        root.fill(&WHITE)?;
        let mut chart = framed(root, title).build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style((SANS, 15))
            .axis_desc_style((SANS, 17))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()?;
        let colour = PALETTE[0];
        chart.draw_series(LineSeries::new(finite, colour.stroke_width(2)).point_size(2))?;
        Ok(())
    })
}

/// One model: its min–max band (translucent, so overlaps show), then its
/// mean line with a dot per epoch, named in the legend.
fn draw_band<'a, 'b: 'a>(
    chart: &mut CurveChart<'a, 'b>,
    band: &Band,
    colour: RGBColor,
) -> Result<(), DrawError> {
    let clamp = |v: f64| v.clamp(ERROR_MIN, ERROR_MAX);
    let upper = band.epochs.iter().map(|e| (e.0, clamp(e.3)));
    let lower = band.epochs.iter().rev().map(|e| (e.0, clamp(e.2)));
    let outline: Vec<_> = upper.chain(lower).collect();
    chart.draw_series([Polygon::new(outline, colour.mix(0.2).filled())])?;
    let mean = band.epochs.iter().map(|e| (e.0, clamp(e.1)));
    let seeds = band.seeds.len();
    let label = format!(
        "{}: mean, min–max over {seeds} seed{}",
        band.model,
        if seeds == 1 { "" } else { "s" }
    );
    chart
        .draw_series(LineSeries::new(mean, colour.stroke_width(2)).point_size(3))?
        .label(label)
        .legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + Rectangle::new([(0, -7), (24, 7)], colour.mix(0.2).filled())
                + PathElement::new(vec![(0, 0), (24, 0)], colour.stroke_width(2))
        });
    Ok(())
}
#[cfg(test)]
mod tests {
    use super::*;

    const CSV: &str = "model,seed,epoch,train_loss,valid_error_pct,train_seconds,mazes_per_s\n\
        cin,1,1,1.0,10.0,1.0,100\ncin,1,2,0.5,2.0,1.0,100\n\
        cin,2,1,1.0,20.0,1.0,100\ncin,2,2,0.5,4.0,1.0,100\n\
        vin,1,1,1.0,50.0,1.0,50\nvin,1,2,0.9,40.0,1.0,50\n";

    #[test]
    fn a_series_is_drawn_and_bad_points_are_left_out() {
        let img = series_png(
            &[(0.0, 100.0), (1.0, f64::NAN), (2.0, 120.0)],
            "t",
            "x",
            "y",
        )
        .unwrap();
        assert_eq!((img.width(), img.height()), (WIDTH, HEIGHT));
        let blue = img
            .pixels()
            .filter(|p| p.0 == [PALETTE[0].0, PALETTE[0].1, PALETTE[0].2]);
        assert!(blue.count() > 100, "the line is drawn");
        assert!(series_png(&[], "t", "x", "y").is_ok());
    }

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
    fn quoted_fields_extra_columns_and_crlf_are_read() {
        let text = "\"model\",seed,epoch,valid_error_pct,note\r\n\"cin\",1,1,5.0,\"a, b\"\r\n";
        let curves = parse_curves(text).unwrap();
        assert_eq!(curves[0].model, "cin");
        assert_eq!(curves[0].points[0].valid_error, 5.0);
        assert!(
            curves[0].points[0].train_loss.is_nan(),
            "no train_loss column"
        );
    }

    #[test]
    fn bad_csv_is_an_error_naming_the_line_not_a_panic() {
        let err = |text: &str| parse_curves(text).unwrap_err();
        assert_eq!(err(""), "empty file");
        assert_eq!(
            err("model,seed\ncin,1\n"),
            "no column \"epoch\" in the header"
        );
        let head = "model,seed,epoch,valid_error_pct\n";
        assert_eq!(err(head), "no data rows");
        let e = err(&format!("{head}cin,1,1,2\ncin,x,2,2\n"));
        assert!(e.starts_with("line 3: bad seed"), "{e}");
        let e = err(&format!("{head}cin,1,1\n"));
        assert_eq!(e, "line 2: 3 fields where the header has 4");
        let e = err(&format!("{head}cin,1,1,nan\n"));
        assert!(e.starts_with("line 2: valid_error_pct"), "{e}");
        let e = err("model,seed,epoch,valid_error_pct,mazes_per_s\ncin,1,1,2,fast\n");
        assert!(e.starts_with("line 2: bad mazes_per_s"), "{e}");
        let e = err(&format!("{head}cin,1,-1,2\n"));
        assert!(e.starts_with("line 2: bad epoch"), "{e}");
        let e = err(&format!("{head}cin,1,1000000000000000000,2\n"));
        assert_eq!(e, "line 2: epoch 1000000000000000000 is beyond 100000");
    }

    #[test]
    fn plot_is_a_readable_png_with_each_model_in_its_colour() {
        let curves = parse_curves(CSV).unwrap();
        let img = learning_curves_png(&curves, "validation %Error of the test runs").unwrap();
        assert_eq!(img.dimensions(), (WIDTH, HEIGHT));
        let has = |c: RGBColor| img.pixels().any(|p| p.0 == [c.0, c.1, c.2]);
        assert!(has(PALETTE[0]) && has(PALETTE[1]));
        assert!(!has(PALETTE[2]));
        // CIN's band: its colour 20% over white, over a good area.
        let light = PALETTE[0].mix(0.2);
        let over_white = [light.0, light.1, light.2].map(|c| 255.0 * 0.8 + c as f64 * 0.2);
        let band = img
            .pixels()
            .filter(|p| (0..3).all(|k| (p.0[k] as f64 - over_white[k]).abs() < 3.0))
            .count();
        assert!(band > 5_000, "{band} band pixels");
        // Text is drawn: the title, the %Error ticks, the legend.
        let dark = |xs: std::ops::Range<u32>, ys: std::ops::Range<u32>| {
            xs.flat_map(|x| ys.clone().map(move |y| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&v| v < 128))
                .count()
        };
        assert!(dark(0..WIDTH, 0..50) > 200, "title");
        assert!(dark(0..95, 60..HEIGHT - 80) > 200, "y ticks and label");
        assert!(dark(WIDTH - 320..WIDTH - 20, 60..120) > 200, "legend");
        // And it survives PNG.
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        assert_eq!(image::load_from_memory(&png).unwrap().to_rgb8(), img);
    }
}
