//! Charts of an evaluation (`objsearch eval --plots DIR`), drawn with
//! plotters into PNG files:
//!
//! - `sr.png`: success rate per world and method, with the 95% Wilson score
//!   interval (`z = 1.96`; it stays inside [0, 1] and is honest at SR near 1,
//!   where the normal interval collapses);
//! - `actions.png`: the distribution of actions (primitives) per method over
//!   the pairwise joint episodes with the reference method (BBUMS when it was
//!   evaluated, else the first method): for each method, the episodes both it
//!   and the reference solved; boxes are the quartiles, whiskers the most
//!   extreme values within 1.5 IQR, dots the rest;
//! - `spl.png`: mean SPL per world and method.

use crate::eval::EvalResult;
use crate::io::files::FileError;
use crate::io::png::{encode_png, PngError};
use crate::viz::text::{ensure_font, TextError, FAMILY};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

/// Chart size, pixels.
pub const SIZE: (u32, u32) = (900, 480);

/// Method colours, in table order (repeating).
const PALETTE: [RGBColor; 8] = [
    RGBColor(120, 120, 120),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// One bar: its value and, optionally, its interval.
type Bar = (f64, Option<(f64, f64)>);

/// Why the charts were not written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No font for the labels.
    #[error(transparent)]
    Text(#[from] TextError),
    /// plotters refused to draw.
    #[error("drawing {chart}: {reason}")]
    Draw {
        /// The chart.
        chart: &'static str,
        /// plotters' reason.
        reason: String,
    },
    /// The PNG could not be written.
    #[error(transparent)]
    Png(#[from] PngError),
    /// The folder could not be made.
    #[error(transparent)]
    File(#[from] FileError),
}

/// The 95% Wilson score interval of `successes` out of `n`.
pub fn wilson(successes: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (z, n) = (1.96f64, n as f64);
    let p = successes as f64 / n;
    let d = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / d;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Quartiles `(q1, median, q3)` of sorted `v` (linear interpolation).
pub fn quartiles(v: &[f64]) -> (f64, f64, f64) {
    let at = |q: f64| {
        if v.is_empty() {
            return 0.0;
        }
        let x = q * (v.len() - 1) as f64;
        let (i, f) = (x.floor() as usize, x - x.floor());
        v[i] + (v[(i + 1).min(v.len() - 1)] - v[i]) * f
    };
    (at(0.25), at(0.5), at(0.75))
}

/// The file names of the charts, in the order [`draw_plots`] returns them.
pub const PLOT_FILES: [&str; 3] = ["sr.png", "spl.png", "actions.png"];

/// Draw the three charts: `(file name, PNG bytes)` in [`PLOT_FILES`] order.
/// The caller writes them (`objsearch eval --plots DIR` through its claimed
/// outputs), so a chart that fails to draw writes nothing.
pub fn draw_plots(r: &EvalResult) -> Result<Vec<(&'static str, Vec<u8>)>, PlotError> {
    ensure_font()?;
    let worlds: Vec<String> = r.worlds.iter().map(|w| short(&w.name)).collect();
    let methods: Vec<String> = r
        .worlds
        .first()
        .map(|w| w.methods.iter().map(|m| m.method.clone()).collect())
        .unwrap_or_default();
    // SR with intervals, and SPL, per (world, method).
    let mut sr = Vec::new();
    let mut spl = Vec::new();
    for w in &r.worlds {
        sr.push(
            w.methods
                .iter()
                .map(|m| (m.sr, Some(wilson(m.successes, m.episodes))))
                .collect::<Vec<_>>(),
        );
        spl.push(w.methods.iter().map(|m| (m.spl, None)).collect::<Vec<_>>());
    }
    let sr = bars(
        "Success rate (95% Wilson interval)",
        "SR",
        &worlds,
        &methods,
        &sr,
        1.0,
    )?;
    let spl = bars("SPL", "SPL", &worlds, &methods, &spl, 1.0)?;
    let actions = boxes(r, &worlds, &methods)?;
    let [a, b, c] = PLOT_FILES;
    Ok(vec![(a, sr), (b, spl), (c, actions)])
}

/// A ROS map's YAML path as its file stem; built-in names as they are.
fn short(name: &str) -> String {
    Path::new(name)
        .file_stem()
        .map_or(name.to_string(), |s| s.to_string_lossy().into_owned())
}

fn draw_err(chart: &'static str) -> impl Fn(String) -> PlotError {
    move |reason| PlotError::Draw { chart, reason }
}

/// A chart's drawing area: worlds along x, a value along y.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// What differs between the charts' frames.
struct Frame<'a> {
    /// The chart, in a drawing error.
    name: &'static str,
    /// The caption, and its font size.
    title: &'a str,
    title_size: u32,
    /// The y axis: its name, the width of its labels, its range.
    y_desc: &'a str,
    y_label_area: u32,
    y: Range<f64>,
}

/// Draw a chart as PNG bytes: the caption, one x group per world (its name
/// under the middle), the y axis, what `series` draws (each series labelled
/// for the legend), and the legend in the upper right.
fn chart(
    frame: &Frame<'_>,
    worlds: &[String],
    series: impl FnOnce(&mut Chart<'_, '_>) -> Result<(), PlotError>,
) -> Result<Vec<u8>, PlotError> {
    let e = draw_err(frame.name);
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(frame.title, (FAMILY, frame.title_size))
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(frame.y_label_area)
            .build_cartesian_2d(0.0..worlds.len() as f64, frame.y.clone())
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(worlds.len() * 2 + 1)
            .x_label_formatter(&|x| label_at(worlds, *x))
            .y_desc(frame.y_desc)
            .label_style((FAMILY, 14))
            .draw()
            .map_err(|x| e(x.to_string()))?;
        series(&mut chart)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()
            .map_err(|x| e(x.to_string()))?;
        root.present().map_err(|x| e(x.to_string()))?;
    }
    encode(&buf)
}

/// A method's legend entry: a square of its colour.
fn swatch(colour: RGBColor) -> impl Fn((i32, i32)) -> Rectangle<(i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
}

/// Grouped bars: one group per world, one bar per method, with optional
/// intervals.
fn bars(
    title: &str,
    y_desc: &str,
    worlds: &[String],
    methods: &[String],
    values: &[Vec<Bar>],
    y_max: f64,
) -> Result<Vec<u8>, PlotError> {
    let frame = Frame {
        name: "bars",
        title,
        title_size: 20,
        y_desc,
        y_label_area: 50,
        // Headroom above the bars for the legend.
        y: 0.0..y_max * 1.3,
    };
    chart(&frame, worlds, |chart| {
        let e = draw_err("bars");
        let nm = methods.len().max(1) as f64;
        let bw = 0.8 / nm;
        for (mi, m) in methods.iter().enumerate() {
            let colour = PALETTE[mi % PALETTE.len()];
            let rects = values.iter().enumerate().filter_map(|(wi, row)| {
                let (v, _) = *row.get(mi)?;
                let x0 = wi as f64 + 0.1 + mi as f64 * bw;
                Some(Rectangle::new(
                    [(x0, 0.0), (x0 + bw * 0.9, v)],
                    colour.filled(),
                ))
            });
            chart
                .draw_series(rects)
                .map_err(|x| e(x.to_string()))?
                .label(m.as_str())
                .legend(swatch(colour));
            let whiskers = values.iter().enumerate().filter_map(|(wi, row)| {
                let (_, iv) = *row.get(mi)?;
                let (lo, hi) = iv?;
                let xc = wi as f64 + 0.1 + mi as f64 * bw + bw * 0.45;
                Some(PathElement::new(
                    vec![(xc, lo), (xc, hi)],
                    BLACK.stroke_width(2),
                ))
            });
            chart.draw_series(whiskers).map_err(|x| e(x.to_string()))?;
        }
        Ok(())
    })
}

/// The world name under the middle of its group (`x = i + 0.5`).
fn label_at(worlds: &[String], x: f64) -> String {
    let i = x.floor();
    if (x - i - 0.5).abs() < 1e-6 {
        worlds.get(i as usize).cloned().unwrap_or_default()
    } else {
        String::new()
    }
}

/// Per world and method: the sorted actions over the episodes both it and
/// method `reference` solved (paired by episode index); and the largest
/// (at least 1).
fn joint_actions(
    r: &EvalResult,
    worlds: usize,
    methods: usize,
    reference: usize,
) -> (Vec<Vec<Vec<f64>>>, f64) {
    let mut data: Vec<Vec<Vec<f64>>> = Vec::new();
    let mut top = 1.0f64;
    for wi in 0..worlds {
        let of = |mi: usize| {
            let mut v: Vec<_> = r
                .episodes
                .iter()
                .filter(|(w, m, _, _)| *w == wi && *m == mi)
                .collect();
            v.sort_by_key(|x| x.2);
            v
        };
        let refs = of(reference);
        let mut row = Vec::new();
        for mi in 0..methods {
            let mut v: Vec<f64> = of(mi)
                .iter()
                .zip(&refs)
                .filter(|(a, b)| a.3.success() && b.3.success())
                .map(|(a, _)| a.3.primitives as f64)
                .collect();
            v.sort_by(f64::total_cmp);
            top = top.max(v.last().copied().unwrap_or(0.0));
            row.push(v);
        }
        data.push(row);
    }
    (data, top)
}

/// One box of sorted, non-empty `v` from `x0`, `bw` wide in all: the
/// quartiles' box and the median, whiskers to the most extreme values
/// within 1.5 IQR, dots for the rest.
fn box_shapes<'b>(
    v: &[f64],
    x0: f64,
    bw: f64,
    colour: RGBColor,
) -> Vec<DynElement<'static, BitMapBackend<'b>, (f64, f64)>> {
    let (x1, xc) = (x0 + bw * 0.8, x0 + bw * 0.4);
    let (q1, med, q3) = quartiles(v);
    let iqr = q3 - q1;
    let lo = v
        .iter()
        .copied()
        .find(|&x| x >= q1 - 1.5 * iqr)
        .unwrap_or(q1);
    let hi = v
        .iter()
        .rev()
        .copied()
        .find(|&x| x <= q3 + 1.5 * iqr)
        .unwrap_or(q3);
    let mut shapes = vec![
        Rectangle::new([(x0, q1), (x1, q3)], colour.mix(0.35).filled()).into_dyn(),
        Rectangle::new([(x0, q1), (x1, q3)], colour.stroke_width(2)).into_dyn(),
        PathElement::new(vec![(x0, med), (x1, med)], BLACK.stroke_width(2)).into_dyn(),
        PathElement::new(vec![(xc, q3), (xc, hi)], colour.stroke_width(1)).into_dyn(),
        PathElement::new(vec![(xc, q1), (xc, lo)], colour.stroke_width(1)).into_dyn(),
    ];
    for &x in v.iter().filter(|&&x| x < lo || x > hi) {
        shapes.push(Circle::new((xc, x), 2, colour.filled()).into_dyn());
    }
    shapes
}

/// Box plots of actions over the pairwise joint episodes with the reference.
fn boxes(r: &EvalResult, worlds: &[String], methods: &[String]) -> Result<Vec<u8>, PlotError> {
    let reference = methods.iter().position(|m| m == "bbums").unwrap_or(0);
    let (data, top) = joint_actions(r, worlds.len(), methods.len(), reference);
    let title = format!(
        "Actions over the episodes each method and {} both solved",
        methods
            .get(reference)
            .map_or("the first method", String::as_str)
    );
    let frame = Frame {
        name: "actions",
        title: &title,
        title_size: 18,
        y_desc: "primitives",
        y_label_area: 60,
        y: 0.0..top * 1.05,
    };
    chart(&frame, worlds, |chart| {
        let e = draw_err("actions");
        let bw = 0.8 / methods.len().max(1) as f64;
        for (mi, m) in methods.iter().enumerate() {
            let colour = PALETTE[mi % PALETTE.len()];
            let mut shapes = Vec::new();
            for (wi, row) in data.iter().enumerate() {
                if !row[mi].is_empty() {
                    let x0 = wi as f64 + 0.1 + mi as f64 * bw;
                    shapes.extend(box_shapes(&row[mi], x0, bw, colour));
                }
            }
            chart
                .draw_series(shapes)
                .map_err(|x| e(x.to_string()))?
                .label(m.as_str())
                .legend(swatch(colour));
        }
        Ok(())
    })
}

fn encode(buf: &[u8]) -> Result<Vec<u8>, PlotError> {
    let px: Vec<[u8; 3]> = buf.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    Ok(encode_png(
        Path::new("chart"),
        SIZE.0 as usize,
        SIZE.1 as usize,
        &px,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_contains_the_rate_and_stays_in_the_unit_interval() {
        let (lo, hi) = wilson(95, 100);
        assert!(lo < 0.95 && 0.95 < hi && hi < 1.0, "{lo} {hi}");
        // Known value: 95 of 100 -> [0.888, 0.978] (Wilson 1927; z = 1.96).
        assert!(
            (lo - 0.8883).abs() < 1e-3 && (hi - 0.9785).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(100, 100);
        assert!(
            (hi - 1.0).abs() < 1e-9 && lo > 0.95 && lo < 0.97,
            "{lo} {hi}"
        );
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }

    #[test]
    fn quartiles_interpolate() {
        assert_eq!(quartiles(&[1.0, 2.0, 3.0, 4.0, 5.0]), (2.0, 3.0, 4.0));
        assert_eq!(quartiles(&[1.0, 2.0, 3.0, 4.0]), (1.75, 2.5, 3.25));
    }
}
