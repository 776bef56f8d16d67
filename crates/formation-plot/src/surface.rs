//! The 3D surface of a potential over the plane (the thesis's Fig. 4-2 views), PNG only.
//!
//! Drawn with plotters' 3D chart over a disc: one filled quadrilateral per cell of a polar mesh,
//! coloured by height, the height clipped to [0, 1] (a navigation function is 1 on and beyond
//! the obstacles), painted back to front with the marked points among the cells (plotters does
//! no depth sorting), so that what is behind a peak stays hidden.

use std::path::Path;

use anyhow::{Context, Result};
use plotters::element::{Circle, PathElement, Polygon, Text};
use plotters::prelude::DrawingBackend;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, WHITE};

use super::color::{contour_color, Rgb, INK};
use super::field::PointKind;
use super::frame::{de, TICK_EM, TITLE_EM};
use super::render::{px, stroke, svg_string, text, write_png};

/// The figure. See [`surface`].
#[derive(Clone, Copy)]
pub struct SurfacePlot<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// The disc (centre, radius) the surface spans, meshed in polar coordinates so that its rim
    /// is one smooth ring (a navigation function's workspace).
    pub domain: ([f64; 2], f64),
    /// The height z(x, y), clipped to [0, 1]; NaN counts as 1.
    pub value: &'a dyn Fn(f64, f64) -> f64,
    /// Viewing angles (yaw, pitch) in radians, as plotters' 3D projection takes them.
    pub view: (f64, f64),
    /// Points marked on the surface: position, height, kind.
    pub points: &'a [([f64; 2], f64, PointKind)],
}

/// Rings and spokes of the polar mesh.
const RINGS: usize = 70;
const SPOKES: usize = 144;
/// The fraction of the disc's radius the mesh covers.
pub const RIM: f64 = 0.96;
const SIZE: (u32, u32) = (900, 760);

/// Writes the figure to `png` (900 × 760 px).
pub fn surface(plot: &SurfacePlot, png: &Path) -> Result<()> {
    let svg = svg_string(SIZE, |root| draw(plot, root))
        .with_context(|| format!("cannot draw {}", png.display()))?;
    write_png(&svg, png)
}

fn draw<DB: DrawingBackend>(
    p: &SurfacePlot,
    root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
) -> Result<()> {
    root.fill(&WHITE).map_err(de)?;
    let (c, r0) = p.domain;
    let r0 = if r0 > 0.0 && r0.is_finite() { r0 } else { 1.0 };
    let (x0, x1, y0, y1) = (c[0] - r0, c[0] + r0, c[1] - r0, c[1] + r0);
    let (w, _) = root.dim_in_pixel();
    let title_style = text(TITLE_EM, INK).pos(Pos::new(HPos::Center, VPos::Top));
    root.draw(&Text::new(p.title.to_string(), (w as i32 / 2, px(12.0)), title_style)).map_err(de)?;
    let area = root.margin(px(50.0), px(10.0), px(10.0), px(10.0));
    let mut chart = plotters::chart::ChartBuilder::on(&area)
        .margin(px(10.0))
        .build_cartesian_3d(x0..x1, 0.0..1.0, y0..y1)
        .map_err(de)?;
    chart.with_projection(|mut pb| {
        (pb.yaw, pb.pitch) = p.view;
        pb.scale = 0.8;
        pb.into_matrix()
    });
    let label = text(TICK_EM, INK);
    chart
        .configure_axes()
        .label_style(label)
        .light_grid_style(Rgb(235, 235, 235).stroke_width(stroke(1.0)))
        .bold_grid_style(Rgb(205, 205, 205).stroke_width(stroke(1.0)))
        .axis_panel_style(Rgb(248, 248, 248).filled())
        .max_light_lines(1)
        .x_labels(6)
        .y_labels(6)
        .z_labels(6)
        .tick_size(px(6.0))
        .x_formatter(&|v| format!("x {v}"))
        .y_formatter(&|v| format!("{v:.1}"))
        .z_formatter(&|v| format!("y {v}"))
        .draw()
        .map_err(de)?;

    let z = |x: f64, y: f64| {
        let v = (p.value)(x, y);
        if v.is_nan() {
            1.0
        } else {
            v.clamp(0.0, 1.0)
        }
    };
    // φ climbs to 1 within a few per cent of the rim all around: that wall would hide the
    // inside from any side, so the mesh stops at RIM of the radius.
    let (nr, na) = (RINGS, SPOKES);
    let node = |k: usize, m: usize| {
        let rho = RIM * r0 * k as f64 / nr as f64;
        let a = std::f64::consts::TAU * (m % na) as f64 / na as f64;
        let (x, y) = (c[0] + rho * a.cos(), c[1] + rho * a.sin());
        (x, z(x, y), y)
    };
    let nodes: Vec<(f64, f64, f64)> =
        (0..=nr).flat_map(|k| (0..na).map(move |m| (k, m))).map(|(k, m)| node(k, m)).collect();
    let at = |k: usize, m: usize| nodes[k * na + m % na];
    let mut items: Vec<(i32, Item)> = Vec::with_capacity(nr * na + p.points.len());
    let depth = |x: f64, v: f64, y: f64| chart.as_coord_spec().projected_depth(&x, &v, &y);
    for k in 0..nr {
        for m in 0..na {
            let quad = [at(k, m), at(k, m + 1), at(k + 1, m + 1), at(k + 1, m)];
            let mean = quad.iter().map(|q| q.1).sum::<f64>() / 4.0;
            let (cx, cy) =
                (quad.iter().map(|q| q.0).sum::<f64>() / 4.0, quad.iter().map(|q| q.2).sum::<f64>() / 4.0);
            items.push((depth(cx, mean, cy), Item::Cell { ij: (k, m), quad, mean }));
        }
    }
    // A marker is painted after the cells around it and before the cells in front of it.
    let spread = items.iter().map(|c| c.0).max().unwrap_or(0) - items.iter().map(|c| c.0).min().unwrap_or(0);
    let bias = 2 * spread / nr as i32;
    for &(q, v, kind) in p.points {
        if q[0] >= x0 && q[0] <= x1 && q[1] >= y0 && q[1] <= y1 {
            let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 1.0 };
            items.push((depth(q[0], v, q[1]) - bias, Item::Marker { at: (q[0], v, q[1]), kind }));
        }
    }
    // Back to front (plotters' depth grows away from the viewer), each cell with its share of
    // the mesh lines so that hidden lines stay hidden.
    items.sort_by_key(|c| std::cmp::Reverse(c.0));
    let edge = Rgb(40, 40, 40).mix(0.3).stroke_width(stroke(1.0));
    let (ring_every, spoke_every) = (nr / 10, na / 24);
    for (_, item) in &items {
        match *item {
            Item::Cell { ij: (k, m), quad, mean } => {
                let color = contour_color(mean);
                chart.draw_series([Polygon::new(quad.to_vec(), color.filled())]).map_err(de)?;
                // The cell's edge in its own colour: anti-aliased fills of abutting cells each
                // leave their shared edge half covered, which shows as a light hairline.
                let ring = vec![quad[0], quad[1], quad[2], quad[3], quad[0]];
                chart.draw_series([PathElement::new(ring, color.stroke_width(1))]).map_err(de)?;
                let mut lines = vec![];
                if m % spoke_every == 0 {
                    lines.push(vec![quad[0], quad[3]]);
                }
                if k % ring_every == 0 && k > 0 {
                    lines.push(vec![quad[0], quad[1]]);
                }
                if k + 1 == nr {
                    lines.push(vec![quad[3], quad[2]]);
                }
                chart.draw_series(lines.into_iter().map(|l| PathElement::new(l, edge))).map_err(de)?;
            }
            Item::Marker { at, kind } => {
                let color = match kind {
                    PointKind::Target => INK,
                    PointKind::SpuriousMinimum => Rgb(220, 0, 0),
                    PointKind::Saddle => Rgb(0, 70, 200),
                    PointKind::Maximum => Rgb(190, 0, 190),
                    PointKind::Degenerate => Rgb(240, 130, 0),
                };
                let r = px(if kind == PointKind::Saddle { 5.0 } else { 7.0 });
                chart
                    .draw_series([
                        Circle::new(at, r + px(1.5), WHITE.filled()),
                        Circle::new(at, r, color.filled()),
                    ])
                    .map_err(de)?;
            }
        }
    }
    Ok(())
}

/// What is painted, in depth order.
enum Item {
    Cell { ij: (usize, usize), quad: [(f64, f64, f64); 4], mean: f64 },
    Marker { at: (f64, f64, f64), kind: PointKind },
}
