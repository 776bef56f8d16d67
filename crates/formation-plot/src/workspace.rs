//! The workspace figure: obstacles, the potential's contour lines, the robots' paths and the
//! formation at a few instants, at equal scale on both axes.

use std::path::Path;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::element::{Circle, EmptyElement, PathElement, Polygon, Text};
use plotters::prelude::{DrawingArea, DrawingBackend};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, ShapeStyle, WHITE};

use super::axis::Span;
use super::clip::{circle, clip_polygon, clip_polyline, thin, Pt};
use super::color::{contour_color, robot_color, Rgb, INK, OBSTACLE_EDGE, OBSTACLE_FILL};
use super::contour::Grid;
use super::frame::{de, draw_frame, Frame, FrameSpec, TICK_EM};
use super::legend::Occupied;
use super::render::{px, stroke, text, write_svg_png, Figure};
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
    /// The centre, if finite.
    fn center(&self) -> Option<Pt> {
        let (Obstacle::Disc { center, .. } | Obstacle::Rect { center, .. }) = *self;
        (center[0].is_finite() && center[1].is_finite()).then_some((center[0], center[1]))
    }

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
#[derive(Clone, Copy, Default)]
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
    /// Each robot's heading (radians) at each snapshot, parallel to `formation_snapshots`
    /// (`None` for a robot without one, or empty): a wheeled robot is drawn as a small triangle
    /// pointing along its heading instead of a dot.
    pub snapshot_headings: &'a [Vec<Option<f64>>],
    /// The obstacles that move, where they are at each snapshot (parallel to
    /// `formation_snapshots`): filled the lighter the earlier, each labelled with its time.
    pub moving_obstacles: &'a [Vec<Obstacle>],
    /// The time of each snapshot (labels of `moving_obstacles`).
    pub snapshot_times: &'a [f64],
    /// A moving target's path, drawn as a thin grey line ending at `target`.
    pub target_path: &'a [(f64, f64)],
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

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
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
        let mut frame = draw_frame(root, &spec)?;
        let view = frame.view;
        let ppu = frame.px_per_unit;
        let tol = 1.0; // one pixel

        if let Some(f) = p.contours {
            let grid = Grid::sample_view(f, view, GRID_NODES);
            let levels = grid.quantile_levels(LEVELS);
            let n = levels.len();
            for (k, &level) in levels.iter().enumerate() {
                let style = contour_color(k as f64 / (n.max(2) - 1) as f64).stroke_width(stroke(1.0));
                let lines: Vec<Vec<Pt>> = grid
                    .contour(level)
                    .into_iter()
                    .flat_map(|l| clip_polyline(l, &view))
                    // Crumbs (where the level grazes the edge of the field's domain) are noise.
                    .filter(|l| l.first() == l.last() || length_px(l, ppu) >= MIN_CONTOUR_PX)
                    .map(|l| thin(l, ppu, tol))
                    .collect();
                frame.draw_lines(&lines, style)?;
            }
        }

        if let Some((c, r)) = p.workspace_disc {
            if r > 0.0 && r.is_finite() {
                let pieces = clip_polyline(circle(c, r, 360), &view);
                frame.draw_lines(&pieces, INK.stroke_width(stroke(1.2)))?;
                frame.occupied.extend(pieces.into_iter().map(|line| Occupied { line, weight: 1 }));
            }
        }

        // Moving obstacles at the snapshot times, the later the darker, under the fixed ones.
        let n_snap = p.moving_obstacles.len();
        for (k, snap) in p.moving_obstacles.iter().enumerate() {
            let u = (k + 1) as f64 / n_snap as f64;
            let fill = mix(OBSTACLE_FILL, Rgb(255, 255, 255), 0.75 * (1.0 - u));
            for o in snap {
                if !draw_obstacle(&mut frame, o, fill, 0.8, 3)? {
                    continue;
                }
                if let (Some(t), Some(c)) =
                    (p.snapshot_times.get(k), o.center().filter(|&c| view.contains(c)))
                {
                    let style = text(TICK_EM, INK).pos(Pos::new(HPos::Center, VPos::Center));
                    frame
                        .chart
                        .draw_series(std::iter::once(Text::new(format!("{t:.1} s"), c, style)))
                        .map_err(de)?;
                }
            }
        }

        for o in p.obstacles {
            draw_obstacle(&mut frame, o, OBSTACLE_FILL, 1.0, 5)?;
        }

        // Formation polygons, then the robots' positions on them.
        let edge_style = INK.stroke_width(stroke(1.0));
        let mut edges = vec![];
        for snap in p.formation_snapshots {
            for &(i, j) in p.snapshot_edges {
                let (Some(a), Some(b)) = (snap.get(i), snap.get(j)) else { continue };
                edges.extend(clip_polyline([(a[0], a[1]), (b[0], b[1])], &view));
            }
        }
        frame.draw_lines(&edges, edge_style)?;
        frame.occupied.extend(edges.into_iter().map(|line| Occupied { line, weight: 10 }));
        for (i, snap) in p.formation_snapshots.iter().enumerate() {
            for (k, q) in snap.iter().enumerate() {
                let q = (q[0], q[1]);
                if view.contains(q) {
                    let color = p.paths.get(k).map_or_else(|| robot_color(k), |s| s.color);
                    let heading = p.snapshot_headings.get(i).and_then(|h| h.get(k).copied().flatten());
                    match heading.filter(|h| h.is_finite()) {
                        Some(phi) => {
                            frame
                                .chart
                                .draw_series(std::iter::once(
                                    EmptyElement::at(q)
                                        + Polygon::new(wedge(px(8.0), phi), color.filled())
                                        + PathElement::new(
                                            closed(wedge(px(8.0), phi)),
                                            INK.stroke_width(stroke(0.6)),
                                        ),
                                ))
                                .map_err(de)?;
                        }
                        None => {
                            frame
                                .chart
                                .draw_series(std::iter::once(Circle::new(q, px(3.0), color.filled())))
                                .map_err(de)?;
                        }
                    }
                }
            }
        }

        // A moving target's path.
        let target_style = Rgb(110, 110, 110).stroke_width(stroke(1.0));
        let target_pieces: Vec<Vec<Pt>> = clip_polyline(p.target_path.iter().copied(), &view)
            .into_iter()
            .map(|l| thin(l, ppu, tol))
            .collect();
        if !target_pieces.is_empty() {
            frame
                .draw_lines(&target_pieces, target_style)?
                .label("target path")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + sample_px(), y)], target_style));
            frame.labels.push("target path".to_string());
            frame.occupied.extend(target_pieces.into_iter().map(|line| Occupied { line, weight: 5 }));
        }

        // Paths, labelled for the legend.
        let path_style = |c: Rgb| c.stroke_width(stroke(1.5));
        let sample = px(22.0);
        for series in p.paths {
            let color = series.color;
            let pieces: Vec<Vec<Pt>> = clip_polyline(series.points.iter().copied(), &view)
                .into_iter()
                .map(|l| thin(l, ppu, tol))
                .collect();
            frame
                .draw_lines(&pieces, path_style(color))?
                .label(series.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + sample, y)], path_style(color)));
            frame.labels.push(series.label.clone());
            frame.occupied.extend(pieces.into_iter().map(|line| Occupied { line, weight: 10 }));
        }
        // Start and end markers on top of every path.
        let r = px(5.0);
        let ring = stroke(1.5);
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
            let star_r = px(10.0);
            frame
                .chart
                .draw_series(std::iter::once(EmptyElement::at(t) + star(star_r, INK.filled())))
                .map_err(de)?;
            frame.occupied.push(Occupied { line: vec![t], weight: 10 });
        }

        // Legend entries for the markers.
        let none = std::iter::empty::<PathElement<(f64, f64)>>;
        let dx = px(11.0);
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
            let star_legend = px(8.0);
            frame
                .chart
                .draw_series(none())
                .map_err(de)?
                .label("target")
                .legend(move |(x, y)| EmptyElement::at((x + dx, y)) + star(star_legend, INK.filled()));
            frame.labels.push("target".to_string());
        }
        frame.draw_box(root)?;
        if frame.labels.len() > 1 {
            frame.draw_legend()?;
        }
        Ok(())
    }
}

/// Fills obstacle `o`, clipped to the view, in `fill` and outlines it `edge` nominal pixels wide
/// (legend placement avoids it with `weight`); false if none of it is in view.
fn draw_obstacle<'a, DB: DrawingBackend + 'a>(
    frame: &mut Frame<'a, DB>,
    o: &Obstacle,
    fill: Rgb,
    edge: f64,
    weight: usize,
) -> Result<bool> {
    let poly = clip_polygon(&o.outline(), &frame.view);
    if poly.is_empty() {
        return Ok(false);
    }
    frame.chart.draw_series(std::iter::once(Polygon::new(poly.clone(), fill.filled()))).map_err(de)?;
    let mut ring = poly;
    ring.push(ring[0]);
    let ring = vec![ring];
    frame.draw_lines(&ring, OBSTACLE_EDGE.stroke_width(stroke(edge)))?;
    frame.occupied.extend(ring.into_iter().map(|line| Occupied { line, weight }));
    Ok(true)
}

/// Open contour pieces shorter than this (nominal pixels) are not drawn.
const MIN_CONTOUR_PX: f64 = 15.0;

/// Length of a polyline in backend pixels.
fn length_px(l: &[Pt], (ux, uy): (f64, f64)) -> f64 {
    l.windows(2).map(|w| ((w[1].0 - w[0].0) * ux).hypot((w[1].1 - w[0].1) * uy)).sum()
}

/// Length of a legend's line sample, in backend pixels.
fn sample_px() -> i32 {
    px(22.0)
}

/// `a` moved towards `b` by the fraction `f`.
fn mix(a: Rgb, b: Rgb, f: f64) -> Rgb {
    let m = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * f.clamp(0.0, 1.0)).round() as u8;
    Rgb(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

/// The corners of a triangle of size `r` pixels about the origin pointing along `phi` (radians,
/// counter-clockwise from +x on a plot of equal scales; pixel y grows downwards): a wheeled
/// robot's heading.
fn wedge(r: i32, phi: f64) -> Vec<(i32, i32)> {
    let r = f64::from(r.max(1));
    [(1.6, 0.0), (1.0, 2.5), (1.0, -2.5)]
        .iter()
        .map(|&(len, da): &(f64, f64)| {
            let a = phi + da;
            ((r * len * a.cos()).round() as i32, (-r * len * a.sin()).round() as i32)
        })
        .collect()
}

/// `pts` with its first point repeated at the end.
fn closed(mut pts: Vec<(i32, i32)>) -> Vec<(i32, i32)> {
    if let Some(&p) = pts.first() {
        pts.push(p);
    }
    pts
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
