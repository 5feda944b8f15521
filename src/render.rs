//! The pictures, drawn with `plotters` in DejaVu Sans (built into the
//! binary: an installed `hexnav` needs no font on the machine) into RGB
//! images the command layer writes to PNG: plans (the map, the value map and
//! the path side by side, the paper's Fig. 3) and simulated runs from above.
//! [`crate::plot`] draws the learning curves on the same canvas.

use std::sync::OnceLock;

use image::{Rgb, RgbImage};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::core::grid::{Cell, Grid, HeightMap};

/// DejaVu Sans 2.37 (Bitstream Vera and Arev licences, in
/// `assets/DejaVuSans-LICENSE.txt` beside it).
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The font family every picture's text asks for.
pub(crate) const SANS: &str = "sans-serif";

/// A picture could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("drawing the picture: {0}")]
pub struct DrawError(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Self(e.to_string())
    }
}

/// The canvas the pictures are drawn on, in pixels from the top left.
pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A `width` x `height` white picture, drawn by `draw`.
pub(crate) fn picture(
    width: u32,
    height: u32,
    draw: impl FnOnce(&Area) -> Result<(), DrawError>,
) -> Result<RgbImage, DrawError> {
    static FONT_READ: OnceLock<bool> = OnceLock::new();
    if !*FONT_READ
        .get_or_init(|| plotters::style::register_font(SANS, FontStyle::Normal, FONT).is_ok())
    {
        return Err(DrawError("the built-in font cannot be read".into()));
    }
    let mut buffer = vec![255u8; width as usize * height as usize * 3];
    {
        let area = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        draw(&area)?;
        area.present()?;
    }
    RgbImage::from_raw(width, height, buffer)
        .ok_or_else(|| DrawError(format!("no {width} x {height} picture")))
}

/// Fills the plotting area of `chart` pixel by pixel with `colour(u, v)`,
/// `u` across from the left and `v` up from the bottom, both in `[0, 1)`.
fn raster<X: Ranged, Y: Ranged>(
    chart: &ChartContext<BitMapBackend, Cartesian2d<X, Y>>,
    colour: impl Fn(f64, f64) -> [u8; 3],
) -> Result<(), DrawError> {
    let area = chart.plotting_area().strip_coord_spec();
    let (w, h) = area.dim_in_pixel();
    let mut pixels = Vec::with_capacity(w as usize * h as usize * 3);
    for j in 0..h {
        for i in 0..w {
            let (u, v) = (
                (i as f64 + 0.5) / w as f64,
                1.0 - (j as f64 + 0.5) / h as f64,
            );
            pixels.extend(colour(u, v));
        }
    }
    let element = BitMapElement::with_owned_buffer((0, 0), (w, h), pixels)
        .ok_or_else(|| DrawError("raster size".into()))?;
    area.draw(&element)?;
    Ok(())
}

/// How a legend entry shows what it names.
#[derive(Debug, Clone, Copy)]
enum Swatch {
    Line(RGBColor),
    Dot(RGBColor),
    Block(RGBColor),
}

/// Legend entries one under the other from `(x, y)`, 26 px apart; the y below them.
fn legend(area: &Area, (x, y): (i32, i32), entries: &[(Swatch, &str)]) -> Result<i32, DrawError> {
    let text = TextStyle::from((SANS, 15).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (k, (swatch, label)) in entries.iter().enumerate() {
        let y = y + 26 * k as i32;
        match *swatch {
            Swatch::Line(c) => area.draw(&PathElement::new(
                vec![(x, y), (x + 28, y)],
                c.stroke_width(3),
            ))?,
            Swatch::Dot(c) => {
                area.draw(&Circle::new((x + 14, y), 7, c.filled()))?;
                area.draw(&Circle::new((x + 14, y), 7, BLACK.stroke_width(1)))?;
            }
            Swatch::Block(c) => {
                area.draw(&Rectangle::new(
                    [(x + 4, y - 7), (x + 24, y + 7)],
                    c.filled(),
                ))?;
                area.draw(&Rectangle::new([(x + 4, y - 7), (x + 24, y + 7)], BLACK))?;
            }
        }
        area.draw(&Text::new(label.to_string(), (x + 38, y), &text))?;
    }
    Ok(y + 26 * entries.len() as i32)
}

/// A colour from a value in `[0, 1]` (a perceptual blue-green-yellow ramp).
fn ramp(t: f32) -> Rgb<u8> {
    const STOPS: [(f32, [f32; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    for w in STOPS.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let u = (t - t0) / (t1 - t0);
            return Rgb([0, 1, 2].map(|i| (c0[i] + u * (c1[i] - c0[i])) as u8));
        }
    }
    Rgb([253, 231, 37])
}

/// The lowest and highest of the values `valid` keeps (`(0, 1)` if none).
fn range(values: &Grid<f32>, valid: impl Fn(f32) -> bool) -> (f32, f32) {
    let kept = values.as_slice().iter().copied().filter(|&v| valid(v));
    let (lo, hi) = kept.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo <= hi {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

fn panel(values: &Grid<f32>, valid: impl Fn(f32) -> bool) -> Grid<Rgb<u8>> {
    let (lo, hi) = range(values, &valid);
    let span = if hi > lo { hi - lo } else { 1.0 };
    values.map(|&v| {
        if valid(v) {
            ramp((v - lo) / span)
        } else {
            Rgb([0, 0, 0])
        }
    })
}

/// Options for [`render_plan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Pixels per cell (at least 1).
    pub scale: u32,
    /// Draw row 0 at the bottom (maps with rows along +y), else at the top.
    pub row0_at_bottom: bool,
}

const PATH: RGBColor = RGBColor(230, 30, 30);
const START: RGBColor = RGBColor(20, 200, 20);
const GOAL: RGBColor = RGBColor(255, 0, 255);
/// Around each chart's plotting area [px].
const MARGIN: u32 = 12;
const TITLE_PX: u32 = 36;
const X_AXIS_PX: u32 = 48;
const Y_AXIS_PX: u32 = 64;

/// Draws three panels, `scale` pixels per cell, with cell axes: heights
/// (black = no ground), values (black = floor, no way to the goal), and the
/// path (red) over the map, start green, goal magenta; a legend below.
pub fn render_plan(
    map: &HeightMap,
    values: &Grid<f32>,
    floor: f32,
    path: &[Cell],
    start: Cell,
    goal: Cell,
    options: RenderOptions,
) -> Result<RgbImage, DrawError> {
    let s = options.scale.max(1);
    let inside = |c: &Cell| map.contains(*c) && values.contains(*c);
    if map.rows() == 0 || map.cols() == 0 || !path.iter().chain([&start, &goal]).all(inside) {
        return Err(DrawError("the plan does not fit its map".into()));
    }
    let heights = panel(map, f32::is_finite);
    let value = panel(values, |v| v > floor && v.is_finite());
    let mut overlay = heights.map(|c| Rgb(c.0.map(|x| (x as u32 * 2 / 5 + 150) as u8)));
    for c in path {
        overlay[*c] = Rgb(PATH.rgb().into());
    }
    let panel_w = map.cols() as u32 * s + Y_AXIS_PX + 2 * MARGIN;
    let panel_h = TITLE_PX + map.rows() as u32 * s + X_AXIS_PX + 2 * MARGIN;
    picture(3 * panel_w.max(200), panel_h + 40, |root| {
        root.fill(&WHITE)?;
        let (top, bottom) = root.split_vertically(panel_h);
        let titles = ["heights", "values to the goal", "path"];
        let marks: [&[(Cell, RGBColor)]; 3] = [&[], &[], &[(start, START), (goal, GOAL)]];
        let panels = top.split_evenly((1, 3));
        for (k, grid) in [&heights, &value, &overlay].into_iter().enumerate() {
            cell_panel(
                &panels[k],
                titles[k],
                grid,
                options.row0_at_bottom,
                marks[k],
            )?;
        }
        let entries = [
            (Swatch::Block(PATH), "path"),
            (Swatch::Dot(START), "start"),
            (Swatch::Dot(GOAL), "goal"),
            (
                Swatch::Block(NO_GROUND),
                "no ground (heights), no way to the goal (values)",
            ),
        ];
        for (k, entry) in entries.iter().enumerate() {
            legend(&bottom, (Y_AXIS_PX as i32 + 110 * k as i32, 16), &[*entry])?;
        }
        Ok(())
    })
}

/// One panel of [`render_plan`]: its title, the cells, axes in cells and
/// a dot on each marked cell.
fn cell_panel(
    area: &Area,
    title: &str,
    cells: &Grid<Rgb<u8>>,
    row0_at_bottom: bool,
    marks: &[(Cell, RGBColor)],
) -> Result<(), DrawError> {
    let (rows, cols) = (cells.rows(), cells.cols());
    let (head, body) = area.split_vertically(TITLE_PX);
    let (w, _) = head.dim_in_pixel();
    let style = TextStyle::from((SANS, 17).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
    head.draw(&Text::new(
        title.to_string(),
        (w as i32 / 2, TITLE_PX as i32 / 2),
        &style,
    ))?;
    let mut chart = ChartBuilder::on(&body)
        .margin(MARGIN)
        .x_label_area_size(X_AXIS_PX)
        .y_label_area_size(Y_AXIS_PX)
        .build_cartesian_2d(0f64..cols as f64, 0f64..rows as f64)?;
    raster(&chart, |u, v| {
        let c = ((u * cols as f64) as usize).min(cols - 1);
        let up = ((v * rows as f64) as usize).min(rows - 1);
        let r = if row0_at_bottom { up } else { rows - 1 - up };
        cells[Cell::new(r, c)].0
    })?;
    // With row 0 at the top, a height up from the bottom is `rows - row`.
    let row = |y: &f64| format!("{:.0}", if row0_at_bottom { *y } else { rows as f64 - y });
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("column")
        .y_desc("row")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&row)
        .label_style((SANS, 13))
        .axis_desc_style((SANS, 15))
        .draw()?;
    for &(cell, colour) in marks {
        let up = if row0_at_bottom {
            cell.row
        } else {
            rows - 1 - cell.row
        };
        let centre = (cell.col as f64 + 0.5, up as f64 + 0.5);
        chart.draw_series([Circle::new(centre, 6, colour.filled())])?;
        chart.draw_series([Circle::new(centre, 6, BLACK.stroke_width(1))])?;
    }
    Ok(())
}

/// A simulated run to draw from above with [`render_run`]. Points are
/// world `(x, y)` [m]; the terrain's cell `(0, 0)` has its lower-left
/// corner at `origin`, rows along +y.
#[derive(Debug, Clone, Copy)]
pub struct RunPicture<'a> {
    /// The line above the picture.
    pub title: &'a str,
    /// The terrain's heights [m] (NaN: no ground).
    pub heights: &'a HeightMap,
    /// Cell size [m].
    pub resolution_m: f64,
    /// Lower-left corner of cell `(0, 0)` [m].
    pub origin: (f64, f64),
    /// The robot's true trajectory.
    pub trajectory: &'a [(f64, f64)],
    /// The last planned path.
    pub plan: &'a [(f64, f64)],
    /// The goal.
    pub goal: (f64, f64),
}

const TRAJECTORY: RGBColor = RGBColor(220, 30, 30);
const PLAN: RGBColor = RGBColor(0, 170, 230);
const NO_GROUND: RGBColor = RGBColor(0, 0, 0);
/// Beyond the terrain.
const OUTSIDE: RGBColor = RGBColor(255, 255, 255);
/// The map's longer side and its shorter side at least [px].
const MAP_LONG_PX: u32 = 720;
const MAP_SHORT_PX: u32 = 240;
const LEGEND_PX: u32 = 250;

impl RunPicture<'_> {
    /// What the picture shows [m]: the terrain and every point drawn,
    /// widened to at most 3 : 1.
    fn view(&self) -> ((f64, f64), (f64, f64)) {
        let far = self.far_corner();
        let points = self.trajectory.iter().chain(self.plan).chain([&self.goal]);
        let (mut x, mut y) = ((self.origin.0, far.0), (self.origin.1, far.1));
        for &(px, py) in points.filter(|p| p.0.is_finite() && p.1.is_finite()) {
            (x, y) = ((x.0.min(px), x.1.max(px)), (y.0.min(py), y.1.max(py)));
        }
        let ratio = MAP_LONG_PX as f64 / MAP_SHORT_PX as f64;
        let widen = |(lo, hi): (f64, f64), to: f64| {
            let grow = (to - (hi - lo)).max(0.0) / 2.0;
            (lo - grow, hi + grow)
        };
        let (w, h) = (
            (x.1 - x.0).max(self.resolution_m),
            (y.1 - y.0).max(self.resolution_m),
        );
        (widen(x, h / ratio), widen(y, w / ratio))
    }

    /// The terrain's upper-right corner [m].
    fn far_corner(&self) -> (f64, f64) {
        let (rows, cols) = (self.heights.rows() as f64, self.heights.cols() as f64);
        (
            self.origin.0 + cols * self.resolution_m,
            self.origin.1 + rows * self.resolution_m,
        )
    }

    /// The colour of the ground at `(x, y)` with heights `lo`..`hi` [m].
    fn ground(&self, (x, y): (f64, f64), (lo, hi): (f32, f32)) -> [u8; 3] {
        let c = ((x - self.origin.0) / self.resolution_m).floor();
        let r = ((y - self.origin.1) / self.resolution_m).floor();
        let (rows, cols) = (self.heights.rows() as f64, self.heights.cols() as f64);
        if !(0.0..cols).contains(&c) || !(0.0..rows).contains(&r) {
            return OUTSIDE.rgb().into();
        }
        let h = self.heights[Cell::new(r as usize, c as usize)];
        if h.is_finite() {
            grey((h - lo) / if hi > lo { hi - lo } else { 1.0 })
        } else {
            NO_GROUND.rgb().into()
        }
    }
}

/// The ground's grey for a height from 0 (lowest) to 1 (highest).
fn grey(t: f32) -> [u8; 3] {
    [(60.0 + 160.0 * t.clamp(0.0, 1.0)) as u8; 3]
}

/// A simulated run from above, about 1000 px wide: the terrain's heights
/// (grey, black = no ground), the last plan, the true trajectory, the start
/// and the goal on axes in metres, with a legend and the heights' scale.
pub fn render_run(run: &RunPicture) -> Result<RgbImage, DrawError> {
    let ((x0, x1), (y0, y1)) = run.view();
    let long = (x1 - x0).max(y1 - y0);
    let plot = (
        ((x1 - x0) / long * MAP_LONG_PX as f64).round() as u32,
        ((y1 - y0) / long * MAP_LONG_PX as f64).round() as u32,
    );
    let map_w = plot.0 + Y_AXIS_PX + 2 * MARGIN;
    let map_h = plot.1 + X_AXIS_PX + 2 * MARGIN;
    let heights = range(run.heights, f32::is_finite);
    picture(map_w + LEGEND_PX, TITLE_PX + map_h.max(300), |root| {
        root.fill(&WHITE)?;
        let style = TextStyle::from((SANS, 20).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(
            run.title.to_string(),
            (16, TITLE_PX as i32 / 2 + 4),
            &style,
        ))?;
        let (map, side) = root.split_horizontally(map_w);
        let map = map.split_vertically(TITLE_PX).1.split_vertically(map_h).0;
        let mut chart = ChartBuilder::on(&map)
            .margin(MARGIN)
            .x_label_area_size(X_AXIS_PX)
            .y_label_area_size(Y_AXIS_PX)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        raster(&chart, |u, v| {
            run.ground((x0 + u * (x1 - x0), y0 + v * (y1 - y0)), heights)
        })?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .x_label_formatter(&metres)
            .y_label_formatter(&metres)
            .label_style((SANS, 14))
            .axis_desc_style((SANS, 16))
            .draw()?;
        let terrain = [run.origin, run.far_corner()];
        chart.draw_series([Rectangle::new(terrain, BLACK.stroke_width(1))])?;
        // Segment by segment: a thick polyline's mitred joins draw long
        // spikes where a swaying robot's trajectory turns back on itself.
        let style = TRAJECTORY.stroke_width(3);
        let segments = run
            .trajectory
            .windows(2)
            .map(|w| PathElement::new([w[0], w[1]], style));
        chart.draw_series(segments)?;
        chart.draw_series(LineSeries::new(
            run.plan.iter().copied(),
            PLAN.stroke_width(2),
        ))?;
        let starts = run.trajectory.first().map(|&p| (p, START));
        for (p, colour) in starts.into_iter().chain([(run.goal, GOAL)]) {
            chart.draw_series([Circle::new(p, 7, colour.filled())])?;
            chart.draw_series([Circle::new(p, 7, BLACK.stroke_width(1))])?;
        }
        run_legend(&side.split_vertically(TITLE_PX).1, run, heights)
    })
}

/// An axis label in metres: whole metres without decimals.
fn metres(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// [`render_run`]'s legend and the scale of the ground's heights.
fn run_legend(area: &Area, run: &RunPicture, (lo, hi): (f32, f32)) -> Result<(), DrawError> {
    let no_ground = run.heights.as_slice().iter().any(|h| !h.is_finite());
    let entries = [
        (!run.trajectory.is_empty())
            .then_some((Swatch::Line(TRAJECTORY), "robot trajectory (true)")),
        (!run.plan.is_empty()).then_some((Swatch::Line(PLAN), "last planned path")),
        (!run.trajectory.is_empty()).then_some((Swatch::Dot(START), "start")),
        Some((Swatch::Dot(GOAL), "goal")),
        no_ground.then_some((Swatch::Block(NO_GROUND), "no ground")),
    ];
    let entries: Vec<_> = entries.into_iter().flatten().collect();
    let y = legend(area, (10, MARGIN as i32 + 10), &entries)? + 6;
    let text = TextStyle::from((SANS, 15).into_font());
    area.draw(&Text::new("ground height [m]", (10, y), &text))?;
    let (x, bar, width) = (14, y + 24, 200);
    for k in 0..width {
        let c = grey(k as f32 / (width - 1) as f32);
        let colour = RGBColor(c[0], c[1], c[2]);
        area.draw(&PathElement::new(
            vec![(x + k, bar), (x + k, bar + 16)],
            colour,
        ))?;
    }
    area.draw(&Rectangle::new([(x, bar), (x + width, bar + 16)], BLACK))?;
    let below = |h: HPos| TextStyle::from((SANS, 14).into_font()).pos(Pos::new(h, VPos::Top));
    for (h, at, anchor) in [(lo, x, HPos::Left), (hi, x + width, HPos::Right)] {
        area.draw(&Text::new(format!("{h:.2}"), (at, bar + 20), below(anchor)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rgb(c: RGBColor) -> Rgb<u8> {
        Rgb(c.rgb().into())
    }

    /// Pixels darker than mid-grey in the rectangle `[x0, x1) x [y0, y1)`: text and lines.
    fn dark(img: &RgbImage, (x0, x1): (u32, u32), (y0, y1): (u32, u32)) -> usize {
        (x0..x1)
            .flat_map(|x| (y0..y1).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&v| v < 128))
            .count()
    }

    /// A 10 x 5 m floor at 0.2 m with a 1 m block and a hole of no ground;
    /// a straight walk along y = 2.5 m from x = 1 to 9 m.
    fn run_picture(run: impl FnOnce(&RunPicture) -> RgbImage) -> RgbImage {
        let mut heights = Grid::filled(25, 50, 0.0f32);
        for c in 20..25 {
            heights[Cell::new(2, c)] = 1.0;
            heights[Cell::new(22, c)] = f32::NAN;
        }
        let trajectory: Vec<_> = (0..=40).map(|i| (1.0 + 0.2 * i as f64, 2.5)).collect();
        let plan = [(9.0, 2.5), (9.0, 4.0)];
        run(&RunPicture {
            title: "a test run",
            heights: &heights,
            resolution_m: 0.2,
            origin: (0.0, 0.0),
            trajectory: &trajectory,
            plan: &plan,
            goal: (9.0, 4.0),
        })
    }

    #[test]
    fn a_run_is_drawn_to_scale_in_metres_with_a_legend() {
        let img = run_picture(|r| render_run(r).unwrap());
        // 10 x 5 m at 72 px/m, the axes around, the legend beside.
        let (left, top) = (MARGIN + Y_AXIS_PX, TITLE_PX + MARGIN);
        assert_eq!(img.width(), left + 720 + MARGIN + LEGEND_PX);
        assert_eq!(img.height(), top + 360 + X_AXIS_PX + MARGIN);
        let at = |x: f64, y: f64| {
            let px = left as f64 + x * 72.0;
            let py = (top + 360) as f64 - y * 72.0;
            *img.get_pixel(px as u32, py as u32)
        };
        // The ground: floor dark, the block light, the hole black.
        assert_eq!(at(2.0, 0.7), Rgb(grey(0.0)));
        assert_eq!(at(4.5, 0.5), Rgb(grey(1.0)));
        assert_eq!(at(4.5, 4.5), rgb(NO_GROUND));
        // The walk where it was, the plan, the start and the goal.
        for x in [2.0, 5.0, 8.0] {
            assert_eq!(at(x, 2.5), rgb(TRAJECTORY), "x = {x} m");
        }
        assert_eq!(at(9.0, 3.3), rgb(PLAN));
        assert_eq!(at(1.0, 2.5), rgb(START));
        assert_eq!(at(9.0, 4.0), rgb(GOAL));
        // Text: the title, the tick labels and the legend are drawn.
        assert!(dark(&img, (0, img.width()), (0, TITLE_PX)) > 100, "title");
        assert!(dark(&img, (0, left - 2), (top, top + 360)) > 100, "y ticks");
        // The legend's words, right of its swatches.
        let words = (img.width() - LEGEND_PX + 45, img.width());
        assert!(
            dark(&img, words, (TITLE_PX, TITLE_PX + 150)) > 300,
            "legend"
        );
    }

    #[test]
    fn a_long_narrow_run_is_widened_not_squashed() {
        let heights = Grid::filled(5, 100, 0.0f32);
        let img = render_run(&RunPicture {
            title: "narrow",
            heights: &heights,
            resolution_m: 0.1,
            origin: (-5.0, 0.0),
            trajectory: &[],
            plan: &[],
            goal: (4.0, 0.25),
        })
        .unwrap();
        // 10 x 0.5 m: shown as 10 x 3.33 m, 720 x 240 px.
        assert_eq!(img.height(), TITLE_PX + MARGIN + 240 + X_AXIS_PX + MARGIN);
        let count = |c: RGBColor| img.pixels().filter(|p| **p == rgb(c)).count();
        assert!(count(GOAL) > 50);
        assert_eq!(
            count(TRAJECTORY),
            0,
            "no trajectory, no line, no legend entry"
        );
        assert_eq!(count(START), 0);
    }

    #[test]
    fn a_plan_has_three_panels_at_its_scale_and_rows_the_right_way_up() {
        let mut map = Grid::filled(8, 10, 0.0f32);
        map[Cell::new(7, 9)] = f32::NAN;
        let values = map.map(|h| if h.is_finite() { 1.0 } else { -1.0 });
        let path = [Cell::new(0, 0), Cell::new(0, 1), Cell::new(1, 2)];
        let draw = |row0_at_bottom| {
            let options = RenderOptions {
                scale: 20,
                row0_at_bottom,
            };
            render_plan(&map, &values, 0.0, &path, path[0], path[2], options).unwrap()
        };
        let img = draw(true);
        let panel_w = 10 * 20 + Y_AXIS_PX + 2 * MARGIN;
        assert_eq!(img.width(), 3 * panel_w);
        assert_eq!(
            img.height(),
            TITLE_PX + 8 * 20 + X_AXIS_PX + 2 * MARGIN + 40
        );
        // Cell (row, col)'s centre in panel k.
        let cell = |img: &RgbImage, k: u32, row: u32, col: u32, up: bool| {
            let x = k * panel_w + MARGIN + Y_AXIS_PX + col * 20 + 10;
            let y_row = if up { 7 - row } else { row };
            *img.get_pixel(x, TITLE_PX + MARGIN + y_row * 20 + 10)
        };
        // Row 0 at the bottom: the path's second cell is red in the third panel;
        // the cell with no ground is black in the first, top right.
        assert_eq!(cell(&img, 2, 0, 1, true), rgb(PATH));
        assert_eq!(cell(&img, 0, 7, 9, true), Rgb([0, 0, 0]));
        assert_ne!(cell(&img, 0, 0, 9, true), Rgb([0, 0, 0]));
        assert_eq!(cell(&img, 2, 0, 0, true), rgb(START));
        let flipped = draw(false);
        assert_eq!(cell(&flipped, 2, 0, 1, false), rgb(PATH));
        assert_eq!(cell(&flipped, 0, 7, 9, false), Rgb([0, 0, 0]));
        assert!(dark(&img, (0, img.width()), (0, TITLE_PX)) > 100, "titles");
    }

    #[test]
    fn a_plan_off_its_map_is_an_error_not_a_panic() {
        let map = Grid::filled(4, 4, 0.0f32);
        let options = RenderOptions {
            scale: 4,
            row0_at_bottom: true,
        };
        let off = Cell::new(9, 9);
        assert!(render_plan(&map, &map, -1.0, &[off], Cell::new(0, 0), off, options).is_err());
        let empty = Grid::filled(0, 0, 0.0f32);
        let c = Cell::new(0, 0);
        assert!(render_plan(&empty, &empty, -1.0, &[], c, c, options).is_err());
    }
}
