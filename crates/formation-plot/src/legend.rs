//! The legend: a white box in whichever of nine places covers the least of what was drawn
//! (matplotlib's `loc="best"`, with its order of preference).

use anyhow::Result;
use plotters::chart::SeriesLabelPosition;
use plotters::element::MultiLineText;
use plotters::prelude::DrawingBackend;
use plotters::style::{Color, WHITE};

use super::axis::Span;
use super::clip::{Pt, ViewBox};
use super::color::INK;
use super::frame::{de, Frame, LEGEND_EM};
use super::render::{px, stroke, text};

/// plotters' legend layout: the box's fixed offset from the plotting area's edge, and the
/// box's inner margin and sample width (nominal pixels).
const OFFSET_PX: f64 = 5.0;
const MARGIN: f64 = 10.0;
const SAMPLE: f64 = 30.0;

/// Something drawn that the legend should rather not hide: a polyline (or single point) in
/// plot coordinates and how much hiding it matters.
pub(crate) struct Occupied {
    pub line: Vec<Pt>,
    pub weight: usize,
}

impl<'a, DB: DrawingBackend + 'a> Frame<'a, DB> {
    /// Draws the legend of the labelled series, if any were labelled.
    pub fn draw_legend(&mut self) -> Result<()> {
        if self.labels.is_empty() {
            return Ok(());
        }
        let font = text(LEGEND_EM, INK);
        let mut text = MultiLineText::<(i32, i32), &str>::new((0, 0), &font);
        for l in &self.labels {
            text.push_line(l.as_str());
        }
        let (tw, th) = text.estimate_dimension().unwrap_or((0, 0));
        let size = (f64::from(tw) + (SAMPLE + 2.0 * MARGIN), f64::from(th) + 2.0 * MARGIN);
        let pos = self.best_place(size);
        self.chart
            .configure_series_labels()
            .position(pos)
            .margin(px(MARGIN))
            .legend_area_size(px(SAMPLE))
            .label_font(font.clone())
            .background_style(WHITE.filled())
            .border_style(INK.stroke_width(stroke(1.0)))
            .draw()
            .map_err(de)
    }

    /// The place for a legend box of `size` backend pixels that hides the least.
    fn best_place(&self, (w, h): (f64, f64)) -> SeriesLabelPosition {
        use SeriesLabelPosition::*;
        let (pw, ph) = self.chart.plotting_area().dim_in_pixel();
        let (pw, ph) = (f64::from(pw), f64::from(ph));
        let off = OFFSET_PX; // plotters does not scale it
        let places = [
            (UpperRight, pw - w - off, off),
            (UpperLeft, off, off),
            (LowerLeft, off, ph - h - off),
            (LowerRight, pw - w - off, ph - h - off),
            (MiddleRight, pw - w - off, (ph - h) / 2.0),
            (MiddleLeft, off, (ph - h) / 2.0),
            (LowerMiddle, (pw - w) / 2.0, ph - h - off),
            (UpperMiddle, (pw - w) / 2.0, off),
            (MiddleMiddle, (pw - w) / 2.0, (ph - h) / 2.0),
        ];
        let (v, (ux, uy)) = (self.view, self.px_per_unit);
        let mut best = (usize::MAX, UpperRight);
        for (pos, x, y) in places {
            // The box in plot coordinates (pixel y grows downwards).
            let b = ViewBox {
                x: Span { lo: v.x.lo + x / ux, hi: v.x.lo + (x + w) / ux },
                y: Span { lo: v.y.hi - (y + h) / uy, hi: v.y.hi - y / uy },
            };
            let cost = self.occupied.iter().map(|o| o.weight * hits(&b, &o.line)).sum::<usize>();
            if cost < best.0 {
                best = (cost, pos);
            }
            if cost == 0 {
                break;
            }
        }
        best.1
    }
}

/// How many of the line's segments (or its single point) fall in the box.
fn hits(b: &ViewBox, line: &[Pt]) -> usize {
    match line {
        [] => 0,
        [p] => usize::from(b.contains(*p)),
        _ => line.windows(2).filter(|w| b.touches(w[0], w[1])).count(),
    }
}
