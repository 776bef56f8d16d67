//! What every figure shares: the title, the axes with their ticks and labels, and the box
//! around the plotting area (the legend is in `legend.rs`).

use anyhow::{anyhow, Result};
use plotters::chart::{ChartBuilder, ChartContext, SeriesAnno};
use plotters::coord::Shift;
use plotters::element::{PathElement, Text};
use plotters::prelude::Cartesian2d;
use plotters::prelude::{DrawingArea, DrawingAreaErrorKind, DrawingBackend};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, ShapeStyle, WHITE};

use super::axis::{Axis, AxisCoord, Span};
use super::clip::{Pt, ViewBox};
use super::color::{GRID, GRID_MINOR, INK};
use super::legend::Occupied;
use super::render::{stroke, text};

/// Font sizes in pixels per em at the figure's nominal size.
pub(crate) const TITLE_EM: f64 = 20.0;
pub(crate) const LABEL_EM: f64 = 18.0;
pub(crate) const TICK_EM: f64 = 16.0;
pub(crate) const LEGEND_EM: f64 = 16.0;

const TICK_LEN: f64 = 6.0;
/// Space above the title.
const TITLE_TOP: f64 = 12.0;
const MARGIN_LEFT: f64 = 10.0;
const MARGIN_RIGHT: f64 = 32.0;
const MARGIN_BOTTOM: f64 = 8.0;

pub(crate) type Coord = Cartesian2d<AxisCoord, AxisCoord>;
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Coord>;

/// What the axes are to show.
pub(crate) struct FrameSpec<'s> {
    pub title: &'s str,
    pub x_label: &'s str,
    pub y_label: &'s str,
    /// Ranges in plot coordinates (log10 of the values on a log axis).
    pub x: Span,
    pub y: Span,
    pub log_x: bool,
    pub log_y: bool,
    /// Keep one unit as long on x as on y, shrinking the plotting area to fit.
    pub equal_aspect: bool,
    /// Draw grid lines at the ticks.
    pub grid: bool,
}

/// Drawn axes, ready for the data.
pub(crate) struct Frame<'a, DB: DrawingBackend> {
    pub chart: Chart<'a, DB>,
    /// The visible box in plot coordinates.
    pub view: ViewBox,
    /// Backend pixels per plot unit along x and y.
    pub px_per_unit: (f64, f64),
    /// Legend texts of the labelled series, in order.
    pub labels: Vec<String>,
    /// What the legend should not hide.
    pub occupied: Vec<Occupied>,
}

/// Turns plotters' drawing errors into ours.
pub(crate) fn de<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow!("{e}")
}

fn max_ticks(len_px: f64, per_tick_px: f64) -> usize {
    ((len_px / per_tick_px).floor() as usize).clamp(3, 10)
}

/// Clears `root`, draws the title and the axes, and returns the chart to draw the data on.
pub(crate) fn draw_frame<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    spec: &FrameSpec,
) -> Result<Frame<'a, DB>> {
    root.fill(&WHITE).map_err(de)?;
    let (w, h) = root.dim_in_pixel();
    let (w, h) = (f64::from(w), f64::from(h));

    let title_h = TITLE_TOP + TITLE_EM * 1.25 + 10.0;

    let tick_style = text(TICK_EM, INK);
    let label_style = text(LABEL_EM, INK);
    let label_dist = 2.0 * TICK_LEN;
    let x_area = label_dist + TICK_EM * 1.25 + 8.0 + LABEL_EM * 1.25 + 2.0;
    let (ml, mr, mb) = (MARGIN_LEFT, MARGIN_RIGHT, MARGIN_BOTTOM);
    let avail_h = (h - title_h - mb - x_area).max(1.0);

    // The y label area depends on the y tick labels, which depend on the plot's height, which
    // (with equal aspect) depends on the width left by the y label area: two passes settle it.
    let y_area_for = |axis: &Axis| -> Result<f64> {
        let mut widest = 0u32;
        for l in axis.labels() {
            widest = widest.max(root.estimate_text_size(l, &tick_style).map_err(de)?.0);
        }
        Ok(label_dist + 10.0 + LABEL_EM * 1.25 + 2.0 + f64::from(widest))
    };
    let (mut x, mut y) = (spec.x, spec.y);
    let mut y_axis = Axis::new(y, spec.log_y, max_ticks(avail_h, 70.0));
    let mut y_area = y_area_for(&y_axis)?;
    let mut boxed = (0.0, 0.0, 0.0, 0.0); // extra left, right, top, bottom
    let mut plot = (1.0, 1.0);
    for _ in 0..2 {
        let avail_w = (w - ml - mr - y_area).max(1.0);
        plot = (avail_w, avail_h);
        boxed = (0.0, 0.0, 0.0, 0.0);
        if spec.equal_aspect {
            (x, y) = (spec.x, spec.y);
            let upp = (x.len() / avail_w).max(y.len() / avail_h);
            let (mut bw, mut bh) = (x.len() / upp, y.len() / upp);
            // A very long, thin box would be unreadable: widen the data range instead.
            if bw < 0.25 * avail_w {
                bw = 0.25 * avail_w;
                x = widen(x, bw * upp);
            }
            if bh < 0.25 * avail_h {
                bh = 0.25 * avail_h;
                y = widen(y, bh * upp);
            }
            let (ex, ey) = ((avail_w - bw).max(0.0), (avail_h - bh).max(0.0));
            boxed = (ex / 2.0, ex - ex / 2.0, ey / 2.0, ey - ey / 2.0);
            plot = (bw, bh);
        }
        y_axis = Axis::new(y, spec.log_y, max_ticks(plot.1, 70.0));
        let wanted = y_area_for(&y_axis)?;
        if (wanted - y_area).abs() < 1.0 {
            break;
        }
        y_area = wanted;
    }
    let x_axis = Axis::new(x, spec.log_x, max_ticks(plot.0, 110.0));

    let px = |v: f64| v.round().max(0.0) as u32;
    let mut chart = ChartBuilder::on(root)
        .margin_top(px(title_h + boxed.2))
        .margin_bottom(px(mb + boxed.3))
        .margin_left(px(ml + boxed.0))
        .margin_right(px(mr + boxed.1))
        .x_label_area_size(px(x_area))
        .y_label_area_size(px(y_area))
        .build_cartesian_2d(AxisCoord(x_axis.clone()), AxisCoord(y_axis.clone()))
        .map_err(de)?;

    let mut mesh = chart.configure_mesh();
    mesh.x_labels(x_axis.ticks.len().max(1))
        .y_labels(y_axis.ticks.len().max(1))
        .bold_line_style(GRID.stroke_width(stroke(1.0)))
        .light_line_style(GRID_MINOR.stroke_width(stroke(1.0)))
        .axis_style(INK.stroke_width(stroke(1.0)))
        .label_style(tick_style.clone())
        .axis_desc_style(label_style)
        .x_desc(spec.x_label)
        .y_desc(spec.y_label)
        .set_all_tick_mark_size(px(TICK_LEN));
    if !spec.grid {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(de)?;

    // The title centred over the plotting area, as far inside the figure as it has to be.
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let title_style = text(TITLE_EM, INK).pos(Pos::new(HPos::Center, VPos::Top));
    let title_w = f64::from(root.estimate_text_size(spec.title, &title_style).map_err(de)?.0);
    let centre = f64::from(xr.start + xr.end) / 2.0;
    let centre = centre.min(w - title_w / 2.0 - ml).max(title_w / 2.0 + ml);
    let top = f64::from(yr.start) - title_h + TITLE_TOP;
    root.draw(&Text::new(spec.title.to_string(), (centre as i32, top as i32), title_style)).map_err(de)?;

    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let px_per_unit = (f64::from(pw.max(1)) / x.len(), f64::from(ph.max(1)) / y.len());
    Ok(Frame { chart, view: ViewBox { x, y }, px_per_unit, labels: vec![], occupied: vec![] })
}

/// `span` widened about its middle to length `len`.
fn widen(span: Span, len: f64) -> Span {
    let mid = 0.5 * span.lo + 0.5 * span.hi;
    Span::sanitize(mid - len / 2.0, mid + len / 2.0, (span.lo, span.hi))
}

impl<'a, DB: DrawingBackend + 'a> Frame<'a, DB> {
    /// Draws `lines` (plot coordinates, already clipped) in `style`, one polyline each, and
    /// returns the series for its legend entry.
    pub fn draw_lines<'c>(
        &'c mut self,
        lines: &[Vec<Pt>],
        style: ShapeStyle,
    ) -> Result<&'c mut SeriesAnno<'a, DB>> {
        self.chart.draw_series(lines.iter().map(|l| PathElement::new(l.clone(), style))).map_err(de)
    }

    /// The top and right sides of the box around the plotting area (plotters draws the
    /// bottom and left axes), drawn last so that the data stays inside.
    pub fn draw_box(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (xr, yr) = self.chart.plotting_area().get_pixel_range();
        let (x0, x1, y0, y1) = (xr.start - 1, xr.end, yr.start - 1, yr.end);
        let style = INK.stroke_width(stroke(1.0));
        root.draw(&PathElement::new(vec![(x0, y0), (x1, y0), (x1, y1)], style)).map_err(de)
    }
}
