//! The navigation-function figure of `formation field`: contour lines of φ over the sphere
//! world (workspace circle, obstacle discs), the target, the robots, and every critical point
//! marked by its kind.

use std::path::Path;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::element::{Circle, EmptyElement, PathElement, Polygon};
use plotters::prelude::{DrawingArea, DrawingBackend};
use plotters::style::Color;

use super::axis::Span;
use super::clip::{circle, clip_polygon, clip_polyline, thin, Pt};
use super::color::{contour_color, robot_color, Rgb, INK, OBSTACLE_EDGE, OBSTACLE_FILL};
use super::contour::Grid;
use super::frame::{de, draw_frame, FrameSpec};
use super::legend::Occupied;
use super::render::{px, stroke, write_svg_png, Figure};

/// What a marked critical point is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointKind {
    /// The target: the minimum φ = 0 a navigation function must have (a star).
    Target,
    /// A minimum that is not the target (a red disc): φ is not a navigation function.
    SpuriousMinimum,
    /// A saddle (a blue cross).
    Saddle,
    /// An interior maximum (a magenta triangle).
    Maximum,
    /// A degenerate critical point (an orange diamond).
    Degenerate,
}

impl PointKind {
    const ALL: [PointKind; 5] = [
        PointKind::Target,
        PointKind::SpuriousMinimum,
        PointKind::Saddle,
        PointKind::Maximum,
        PointKind::Degenerate,
    ];

    fn label(self) -> &'static str {
        match self {
            PointKind::Target => "target (minimum)",
            PointKind::SpuriousMinimum => "spurious minimum",
            PointKind::Saddle => "saddle",
            PointKind::Maximum => "maximum",
            PointKind::Degenerate => "degenerate",
        }
    }
}

const SPURIOUS: Rgb = Rgb(220, 0, 0);
const SADDLE: Rgb = Rgb(0, 70, 200);
const MAXIMUM: Rgb = Rgb(190, 0, 190);
const DEGENERATE: Rgb = Rgb(240, 130, 0);

/// The figure. See [`field`].
#[derive(Clone, Copy)]
pub struct FieldPlot<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// x range, y range (kept at 1:1 scale).
    pub bounds: ([f64; 2], [f64; 2]),
    /// The workspace circle (centre, radius).
    pub workspace: ([f64; 2], f64),
    /// Obstacle discs (centre, radius), filled grey.
    pub obstacles: &'a [([f64; 2], f64)],
    /// The function whose level sets are drawn: φ or any increasing function of it (the same
    /// curves; an increasing map such as logit φ spreads the quantile levels over φ's extremes).
    /// About 18 contour lines at quantiles of its values over the free space.
    pub value: &'a dyn Fn(f64, f64) -> f64,
    /// The critical points to mark (the target among them, as [`PointKind::Target`]).
    pub critical: &'a [([f64; 2], PointKind)],
    /// Robots' initial positions, with their names.
    pub robots: &'a [(String, [f64; 2])],
}

/// Writes the figure to `out_stem.svg` and `out_stem.png` (900 × 900 px).
pub fn field(plot: &FieldPlot, out_stem: &Path) -> Result<()> {
    write_svg_png(&FieldFigure(plot), out_stem)
}

struct FieldFigure<'p, 'a>(&'p FieldPlot<'a>);

const LEVELS: usize = 18;
const GRID_NODES: f64 = 241.0;

impl Figure for FieldFigure<'_, '_> {
    fn size(&self) -> (u32, u32) {
        (900, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let p = self.0;
        let ([x0, x1], [y0, y1]) = p.bounds;
        let spec = FrameSpec {
            title: p.title,
            x_label: "x [m]",
            y_label: "y [m]",
            x: Span::sanitize(x0, x1, (-1.0, 1.0)),
            y: Span::sanitize(y0, y1, (-1.0, 1.0)),
            log_x: false,
            log_y: false,
            equal_aspect: true,
            grid: false,
        };
        let mut frame = draw_frame(root, &spec)?;
        let view = frame.view;
        let ppu = frame.px_per_unit;

        // Contours on the free space only (φ ≡ 1 elsewhere would take the quantiles).
        let (wc, wr) = p.workspace;
        let free = |x: f64, y: f64| {
            let inside = (x - wc[0]).hypot(y - wc[1]) < wr;
            let clear = p.obstacles.iter().all(|(c, r)| (x - c[0]).hypot(y - c[1]) > *r);
            if inside && clear {
                (p.value)(x, y)
            } else {
                f64::NAN
            }
        };
        let grid = Grid::sample_view(&free, view, GRID_NODES);
        let levels = grid.quantile_levels(LEVELS);
        let n = levels.len();
        for (k, &level) in levels.iter().enumerate() {
            let style = contour_color(k as f64 / (n.max(2) - 1) as f64).stroke_width(stroke(1.0));
            let lines: Vec<Vec<Pt>> = grid
                .contour(level)
                .into_iter()
                .flat_map(|l| clip_polyline(l, &view))
                .map(|l| thin(l, ppu, 1.0))
                .collect();
            frame.draw_lines(&lines, style)?;
        }

        if wr > 0.0 && wr.is_finite() {
            let pieces = clip_polyline(circle(wc, wr, 360), &view);
            frame.draw_lines(&pieces, INK.stroke_width(stroke(1.5)))?;
            frame.occupied.extend(pieces.into_iter().map(|line| Occupied { line, weight: 1 }));
        }
        for &(c, r) in p.obstacles {
            let poly = clip_polygon(&circle(c, r, 120), &view);
            if poly.is_empty() {
                continue;
            }
            frame.chart.draw_series([Polygon::new(poly.clone(), OBSTACLE_FILL.filled())]).map_err(de)?;
            let mut ring = poly;
            ring.push(ring[0]);
            let ring = vec![ring];
            frame.draw_lines(&ring, OBSTACLE_EDGE.stroke_width(stroke(1.0)))?;
            frame.occupied.extend(ring.into_iter().map(|line| Occupied { line, weight: 5 }));
        }

        // Robots, labelled for the legend.
        let r = px(5.0);
        for (k, (name, q)) in p.robots.iter().enumerate() {
            let color = robot_color(k);
            let q = (q[0], q[1]);
            let dots = view.contains(q).then(|| Circle::new(q, r, color.filled()));
            frame
                .chart
                .draw_series(dots)
                .map_err(de)?
                .label(format!("robot {name}"))
                .legend(move |(x, y)| Circle::new((x + px(11.0), y), r, color.filled()));
            frame.labels.push(format!("robot {name}"));
            frame.occupied.push(Occupied { line: vec![q], weight: 10 });
        }

        // Critical points on top, one legend entry per kind present.
        for kind in PointKind::ALL {
            if !p.critical.iter().any(|(_, k)| *k == kind) {
                continue;
            }
            let at: Vec<Pt> = p
                .critical
                .iter()
                .filter(|(_, k)| *k == kind)
                .map(|(q, _)| (q[0], q[1]))
                .filter(|&q| view.contains(q))
                .collect();
            let (shape, fill, edge) = marker(kind);
            let pieces = move || {
                let mut ring = shape.clone();
                ring.push(shape[0]);
                (
                    Polygon::new(shape.clone(), fill.filled()),
                    PathElement::new(ring, edge.stroke_width(stroke(1.0))),
                )
            };
            let series = frame
                .chart
                .draw_series(at.iter().map(|&q| {
                    let (a, b) = pieces();
                    EmptyElement::at(q) + a + b
                }))
                .map_err(de)?;
            let dx = px(11.0);
            series.label(kind.label()).legend(move |(x, y)| {
                let (a, b) = pieces();
                EmptyElement::at((x + dx, y)) + a + b
            });
            frame.labels.push(kind.label().to_string());
            frame.occupied.extend(at.into_iter().map(|q| Occupied { line: vec![q], weight: 20 }));
        }

        frame.draw_box(root)?;
        frame.draw_legend()?;
        Ok(())
    }
}

/// A marker's outline (pixel offsets about its point), fill and edge colours.
fn marker(kind: PointKind) -> (Vec<(i32, i32)>, Rgb, Rgb) {
    let poly = |r: f64, pts: &[(f64, f64)]| -> Vec<(i32, i32)> {
        pts.iter().map(|&(x, y)| ((x * r).round() as i32, (y * r).round() as i32)).collect()
    };
    let regular = |n: usize, r: f64, phase: f64, inner: Option<f64>| -> Vec<(f64, f64)> {
        let m = if inner.is_some() { 2 * n } else { n };
        (0..m)
            .map(|k| {
                let a = phase + std::f64::consts::TAU * k as f64 / m as f64;
                let rr = if k % 2 == 1 { inner.unwrap_or(r) } else { r };
                (rr * a.cos(), rr * a.sin())
            })
            .collect()
    };
    let up = -std::f64::consts::FRAC_PI_2;
    match kind {
        PointKind::Target => (poly(11.0, &regular(5, 1.0, up, Some(0.45))), INK, WHITE_RGB),
        PointKind::SpuriousMinimum => (poly(7.5, &regular(24, 1.0, 0.0, None)), SPURIOUS, INK),
        PointKind::Saddle => {
            // A diagonal cross of arms w wide.
            let (a, w) = (1.0, 0.3);
            let cross = [
                (0.0, -w),
                (a - w, -a),
                (a, -a + w),
                (w, 0.0),
                (a, a - w),
                (a - w, a),
                (0.0, w),
                (-a + w, a),
                (-a, a - w),
                (-w, 0.0),
                (-a, -a + w),
                (-a + w, -a),
            ];
            (poly(7.5, &cross), SADDLE, WHITE_RGB)
        }
        PointKind::Maximum => (poly(8.5, &regular(3, 1.0, up, None)), MAXIMUM, INK),
        PointKind::Degenerate => (poly(8.0, &regular(4, 1.0, up, None)), DEGENERATE, INK),
    }
}

const WHITE_RGB: Rgb = Rgb(255, 255, 255);
