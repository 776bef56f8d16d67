//! The workspace figure: obstacles, the potential's contour lines, the robots' paths and the
//! formation at a few instants, at equal scale on both axes.

use std::path::Path;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::element::{Circle, EmptyElement, PathElement, Polygon};
use plotters::prelude::{DrawingArea, DrawingBackend};
use plotters::style::{Color, ShapeStyle, WHITE};

use super::axis::Span;
use super::clip::{circle, clip_polygon, clip_polyline, thin, Pt};
use super::color::{contour_color, robot_color, Rgb, INK, OBSTACLE_EDGE, OBSTACLE_FILL};
use super::contour::Grid;
use super::frame::{de, draw_frame, FrameSpec};
use super::legend::Occupied;
use super::render::{write_svg_png, Figure, Scale};
use super::stroke::draw_lines;
use super::Series;

/// An obstacle, drawn filled grey to scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Obstacle {
    /// A disc.
    Disc {
        /// Centre.
        center: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// An axis-aligned rectangle of `size` (width, height) about `center`.
    Rect {
        /// Centre.
        center: [f64; 2],
        /// Width and height.
        size: [f64; 2],
    },
}

impl Obstacle {
    /// The outline as a polygon, empty if the obstacle is not a proper shape.
    fn outline(&self) -> Vec<Pt> {
        match *self {
            Obstacle::Disc { center, radius } if radius > 0.0 && radius.is_finite() => {
                circle(center, radius, 180)
            }
            Obstacle::Rect { center: [x, y], size: [w, h] } if w > 0.0 && h > 0.0 => {
                let (a, b) = (w / 2.0, h / 2.0);
                vec![(x - a, y - b), (x + a, y - b), (x + a, y + b), (x - a, y + b)]
            }
            _ => vec![],
        }
    }
}

/// The workspace figure. See [`workspace`].
#[derive(Clone, Copy)]
pub struct WorkspacePlot<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// x range, y range. The plot keeps a 1:1 scale (discs are round), shrinking the plotting
    /// area along one axis if the ranges differ.
    pub bounds: ([f64; 2], [f64; 2]),
    /// Drawn filled grey, to scale.
    pub obstacles: &'a [Obstacle],
    /// The navigation function's workspace boundary (centre, radius), drawn as a circle.
    pub workspace_disc: Option<([f64; 2], f64)>,
    /// Marked with a star.
    pub target: Option<[f64; 2]>,
    /// The potential, drawn as about 15 contour lines at quantiles of its values over the
    /// visible area (non-finite values are skipped).
    pub contours: Option<&'a dyn Fn(f64, f64) -> f64>,
    /// Robot trajectories (x, y), one per robot: thin lines, start marked with a circle, end
    /// with a filled circle.
    pub paths: &'a [Series],
    /// The robots' positions at a few instants, joined by `snapshot_edges` in thin black.
    pub formation_snapshots: &'a [Vec<[f64; 2]>],
    /// Pairs of robot indices into each snapshot.
    pub snapshot_edges: &'a [(usize, usize)],
    /// Label of the x axis (with its unit).
    pub x_label: &'a str,
    /// Label of the y axis (with its unit).
    pub y_label: &'a str,
}

/// Writes the workspace figure to `out_stem.svg` and `out_stem.png` (900 × 900 px).
pub fn workspace(plot: &WorkspacePlot, out_stem: &Path) -> Result<()> {
    write_svg_png(&WorkspaceFigure(plot), out_stem)
}

struct WorkspaceFigure<'p, 'a>(&'p WorkspacePlot<'a>);

/// Number of contour levels.
const LEVELS: usize = 15;
/// Grid nodes along the longer side of the plotting area for the contours.
const GRID_NODES: f64 = 181.0;

impl Figure for WorkspaceFigure<'_, '_> {
    fn size(&self) -> (u32, u32) {
        (900, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: Scale) -> Result<()> {
        let p = self.0;
        let ([x0, x1], [y0, y1]) = p.bounds;
        let spec = FrameSpec {
            title: p.title,
            x_label: p.x_label,
            y_label: p.y_label,
            x: Span::sanitize(x0, x1, (-1.0, 1.0)),
            y: Span::sanitize(y0, y1, (-1.0, 1.0)),
            log_x: false,
            log_y: false,
            equal_aspect: true,
            grid: false,
        };
        let mut frame = draw_frame(root, &spec, s)?;
        let view = frame.view;
        let ppu = frame.px_per_unit;
        let tol = s.k; // one nominal pixel

        if let Some(f) = p.contours {
            let grid = Grid::sample_view(f, view, GRID_NODES);
            let levels = grid.quantile_levels(LEVELS);
            let n = levels.len();
            for (k, &level) in levels.iter().enumerate() {
                let style = contour_color(k as f64 / (n.max(2) - 1) as f64).stroke_width(s.stroke(1.0));
                let lines: Vec<Vec<Pt>> = grid
                    .contour(level)
                    .into_iter()
                    .flat_map(|l| clip_polyline(l, &view))
                    // Crumbs (where the level grazes the edge of the field's domain) are noise.
                    .filter(|l| l.first() == l.last() || length_px(l, ppu) >= MIN_CONTOUR_PX * s.k)
                    .map(|l| thin(l, ppu, tol))
                    .collect();
                draw_lines(root, &mut frame, &lines, style, s)?;
            }
        }

        if let Some((c, r)) = p.workspace_disc {
            if r > 0.0 && r.is_finite() {
                let pieces = clip_polyline(circle(c, r, 360), &view);
                draw_lines(root, &mut frame, &pieces, INK.stroke_width(s.stroke(1.2)), s)?;
                frame.occupied.extend(pieces.into_iter().map(|line| Occupied { line, weight: 1 }));
            }
        }

        for o in p.obstacles {
            let poly = clip_polygon(&o.outline(), &view);
            if poly.is_empty() {
                continue;
            }
            frame
                .chart
                .draw_series(std::iter::once(Polygon::new(poly.clone(), OBSTACLE_FILL.filled())))
                .map_err(de)?;
            let mut ring = poly;
            ring.push(ring[0]);
            let ring = vec![ring];
            draw_lines(root, &mut frame, &ring, OBSTACLE_EDGE.stroke_width(s.stroke(1.0)), s)?;
            frame.occupied.extend(ring.into_iter().map(|line| Occupied { line, weight: 5 }));
        }

        // Formation polygons, then the robots' positions on them.
        let edge_style = INK.stroke_width(s.stroke(1.0));
        let mut edges = vec![];
        for snap in p.formation_snapshots {
            for &(i, j) in p.snapshot_edges {
                let (Some(a), Some(b)) = (snap.get(i), snap.get(j)) else { continue };
                edges.extend(clip_polyline([(a[0], a[1]), (b[0], b[1])], &view));
            }
        }
        draw_lines(root, &mut frame, &edges, edge_style, s)?;
        frame.occupied.extend(edges.into_iter().map(|line| Occupied { line, weight: 10 }));
        for snap in p.formation_snapshots {
            for (k, q) in snap.iter().enumerate() {
                let q = (q[0], q[1]);
                if view.contains(q) {
                    let color = p.paths.get(k).map_or_else(|| robot_color(k), |s| s.color);
                    frame
                        .chart
                        .draw_series(std::iter::once(Circle::new(q, s.px(3.0), color.filled())))
                        .map_err(de)?;
                }
            }
        }

        // Paths, labelled for the legend.
        let path_style = |c: Rgb| c.stroke_width(s.stroke(1.5));
        let sample = s.px(22.0);
        for series in p.paths {
            let color = series.color;
            let pieces: Vec<Vec<Pt>> = clip_polyline(series.points.iter().copied(), &view)
                .into_iter()
                .map(|l| thin(l, ppu, tol))
                .collect();
            draw_lines(root, &mut frame, &pieces, path_style(color), s)?
                .label(series.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + sample, y)], path_style(color)));
            frame.labels.push(series.label.clone());
            frame.occupied.extend(pieces.into_iter().map(|line| Occupied { line, weight: 10 }));
        }
        // Start and end markers on top of every path.
        let r = s.px(5.0);
        let ring = s.stroke(1.5);
        for series in p.paths {
            let finite = |q: &Pt| q.0.is_finite() && q.1.is_finite();
            if let Some(first) = series.points.iter().copied().find(finite).filter(|&q| view.contains(q)) {
                frame
                    .chart
                    .draw_series([
                        Circle::new(first, r, WHITE.filled()),
                        Circle::new(first, r, series.color.stroke_width(ring)),
                    ])
                    .map_err(de)?;
            }
            if let Some(last) = series.points.iter().rev().copied().find(finite).filter(|&q| view.contains(q))
            {
                frame
                    .chart
                    .draw_series(std::iter::once(Circle::new(last, r, series.color.filled())))
                    .map_err(de)?;
            }
        }

        if let Some(t) = p.target.map(|t| (t[0], t[1])).filter(|&t| view.contains(t)) {
            let star_r = s.px(10.0);
            frame
                .chart
                .draw_series(std::iter::once(EmptyElement::at(t) + star(star_r, INK.filled())))
                .map_err(de)?;
            frame.occupied.push(Occupied { line: vec![t], weight: 10 });
        }

        // Legend entries for the markers.
        let none = std::iter::empty::<PathElement<(f64, f64)>>;
        let dx = s.px(11.0);
        if !p.paths.is_empty() {
            frame.chart.draw_series(none()).map_err(de)?.label("start").legend(move |(x, y)| {
                EmptyElement::at((x + dx, y))
                    + Circle::new((0, 0), r, WHITE.filled())
                    + Circle::new((0, 0), r, INK.stroke_width(ring))
            });
            frame
                .chart
                .draw_series(none())
                .map_err(de)?
                .label("end")
                .legend(move |(x, y)| Circle::new((x + dx, y), r, INK.filled()));
            frame.labels.extend(["start".to_string(), "end".to_string()]);
            if !p.formation_snapshots.is_empty() && !p.snapshot_edges.is_empty() {
                frame
                    .chart
                    .draw_series(none())
                    .map_err(de)?
                    .label("formation")
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + sample, y)], edge_style));
                frame.labels.push("formation".to_string());
            }
        }
        if p.target.is_some() {
            let star_legend = s.px(8.0);
            frame
                .chart
                .draw_series(none())
                .map_err(de)?
                .label("target")
                .legend(move |(x, y)| EmptyElement::at((x + dx, y)) + star(star_legend, INK.filled()));
            frame.labels.push("target".to_string());
        }
        frame.draw_box(root, s)?;
        if frame.labels.len() > 1 {
            frame.draw_legend(s)?;
        }
        Ok(())
    }
}

/// Open contour pieces shorter than this (nominal pixels) are not drawn.
const MIN_CONTOUR_PX: f64 = 15.0;

/// Length of a polyline in backend pixels.
fn length_px(l: &[Pt], (ux, uy): (f64, f64)) -> f64 {
    l.windows(2).map(|w| ((w[1].0 - w[0].0) * ux).hypot((w[1].1 - w[0].1) * uy)).sum()
}

/// A five-pointed star of outer radius `r` pixels about the origin.
fn star(r: i32, style: ShapeStyle) -> Polygon<(i32, i32)> {
    let r = f64::from(r.max(1));
    let pts = (0..10)
        .map(|k| {
            let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * f64::from(k) / 5.0;
            let rr = if k % 2 == 0 { r } else { r * 0.45 };
            ((rr * a.cos()).round() as i32, (rr * a.sin()).round() as i32)
        })
        .collect::<Vec<_>>();
    Polygon::new(pts, style)
}
