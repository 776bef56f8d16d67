//! Line plots of series against a common x axis, either axis optionally logarithmic.

use std::path::Path;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::element::{Circle, PathElement};
use plotters::prelude::{DrawingArea, DrawingBackend};
use plotters::style::Color;

use super::axis::Span;
use super::clip::{clip_polyline, thin, Pt};
use super::color::Rgb;
use super::frame::{de, draw_frame, FrameSpec};
use super::legend::Occupied;
use super::render::{px, stroke, write_svg_png, Figure};
use super::Series;

/// A line plot. See [`lines`].
#[derive(Debug, Clone, Copy)]
pub struct LinePlot<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// Label of the x axis (with its unit).
    pub x_label: &'a str,
    /// Label of the y axis (with its unit).
    pub y_label: &'a str,
    /// The curves, drawn in order with a legend.
    pub series: &'a [Series],
    /// Logarithmic x axis (non-positive x values are skipped).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive y values are skipped).
    pub log_y: bool,
}

/// Writes the line plot to `out_stem.svg` and `out_stem.png` (1000 × 600 px). A legend in the
/// emptiest corner names the series when there is more than one; a series with nothing left
/// to draw is named there as such.
pub fn lines(plot: &LinePlot, out_stem: &Path) -> Result<()> {
    write_svg_png(&LineFigure(plot), out_stem)
}

struct LineFigure<'p, 'a>(&'p LinePlot<'a>);

/// A series in plot coordinates: log10 on log axes, NaN where a point cannot be drawn.
struct Prepared {
    points: Vec<Pt>,
    drawable: usize,
    finite: usize,
}

fn prepare(series: &Series, log_x: bool, log_y: bool) -> Prepared {
    let axis = |v: f64, log: bool| -> f64 {
        if !v.is_finite() {
            f64::NAN
        } else if log {
            if v > 0.0 {
                v.log10()
            } else {
                f64::NAN
            }
        } else {
            v
        }
    };
    let finite = series.points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()).count();
    let points: Vec<Pt> = series.points.iter().map(|&(x, y)| (axis(x, log_x), axis(y, log_y))).collect();
    let drawable = points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()).count();
    Prepared { points, drawable, finite }
}

impl Figure for LineFigure<'_, '_> {
    fn size(&self) -> (u32, u32) {
        (1000, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let p = self.0;
        let prepared: Vec<Prepared> = p.series.iter().map(|se| prepare(se, p.log_x, p.log_y)).collect();
        let all =
            || prepared.iter().flat_map(|q| q.points.iter()).filter(|q| q.0.is_finite() && q.1.is_finite());
        let range = |vals: Option<(f64, f64)>| match vals {
            Some((lo, hi)) => Span::sanitize(lo, hi, (0.0, 1.0)).padded(0.04),
            None => Span { lo: 0.0, hi: 1.0 },
        };
        let spec = FrameSpec {
            title: p.title,
            x_label: p.x_label,
            y_label: p.y_label,
            x: range(Span::of(all().map(|q| q.0))),
            y: range(Span::of(all().map(|q| q.1))),
            log_x: p.log_x,
            log_y: p.log_y,
            equal_aspect: false,
            grid: true,
        };
        let mut frame = draw_frame(root, &spec)?;
        let view = frame.view;
        let ppu = frame.px_per_unit;
        let style = |c: Rgb| c.stroke_width(stroke(2.0));
        let sample = px(22.0);
        for (series, prep) in p.series.iter().zip(&prepared) {
            let color = series.color;
            let pieces: Vec<Vec<Pt>> = clip_polyline(prep.points.iter().copied(), &view)
                .into_iter()
                .map(|l| thin(l, ppu, 1.0))
                .collect();
            let label = if prep.drawable > 0 {
                series.label.clone()
            } else if prep.finite > 0 && (p.log_x || p.log_y) {
                format!("{} (no positive values)", series.label)
            } else {
                format!("{} (no data)", series.label)
            };
            frame
                .draw_lines(&pieces, style(color))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + sample, y)], style(color)));
            frame.labels.push(label);
            frame.occupied.extend(pieces.into_iter().map(|line| Occupied { line, weight: 1 }));
            // A point with no drawable neighbour would be invisible as a line: mark it.
            let ok = |i: usize| prep.points.get(i).is_some_and(|q| q.0.is_finite() && q.1.is_finite());
            let lonely: Vec<Pt> = (0..prep.points.len())
                .filter(|&i| ok(i) && !(i > 0 && ok(i - 1)) && !ok(i + 1))
                .map(|i| prep.points[i])
                .filter(|&q| view.contains(q))
                .collect();
            frame
                .chart
                .draw_series(lonely.iter().map(|&q| Circle::new(q, px(3.5), color.filled())))
                .map_err(de)?;
            frame.occupied.extend(lonely.into_iter().map(|q| Occupied { line: vec![q], weight: 1 }));
        }
        frame.draw_box(root)?;
        if p.series.len() > 1 {
            frame.draw_legend()?;
        }
        Ok(())
    }
}
