//! The replay page of `formation view`: one self-contained HTML file (vanilla JavaScript on a
//! canvas, no network, no external script) that plays a run back.
//!
//! The page's data is the JSON object `RUN` ([`PageData`]):
//! - `data`: every number of `trajectory.csv`, exact (base64 of little-endian f64, column-major
//!   in the CSV's column order: `t`, `x, y, vx, vy` per robot, formation error, rcond with NaN
//!   for an empty cell, then the headings if the file has them; a moving target's columns are
//!   left out, `world` carries the target). The readout shows the row nearest the cursor from
//!   these; only the trails are drawn from every k-th row.
//! - `world`: target and obstacles as keyframes ([`super::Keyframe`]: from time `t` on), from
//!   [`super::world_at`] at every row and kept where they change; `edges` with their scheduled
//!   lengths as knots (`c(t)` linear between, held outside), for the edge colours.
//! - `contours`: the potential's contour lines at t = 0, as the workspace figure draws them.
//! - `failure`: `{t, message}` of a run that did not complete (marked on both plots).
//! - `links`: `null` today. The hook for runs of the real-time mode: an array of
//!   [`LinkEvent`]s `{t, from, to, kind}` (robot indices; `kind` e.g. "late" or "stale"); the
//!   page ticks them on the error plot and draws a formation edge dashed at the rows within one
//!   `dt` of an event on its link.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
use formation_core::formation::Schedule;
use formation_core::Vec2;
use formation_plot::{contour_lines, robot_color, Rgb};
use serde::Serialize;

use super::{world, Keyframe, RunData};

const TEMPLATE: &str = include_str!("view.html");
const PLACEHOLDER: &str = "/*RUN_JSON*/null";

/// Contour levels and grid nodes of the background (as the workspace figure).
const LEVELS: usize = 15;
const GRID_NODES: usize = 181;

/// The page's `RUN` object; see the module documentation.
#[derive(Debug, Serialize)]
pub struct PageData {
    /// Scenario name.
    pub name: String,
    /// Method.
    pub method: String,
    /// `completed`, `failed` or `terminated`.
    pub status: String,
    /// The run folder.
    pub source: String,
    /// Step size, s.
    pub dt: f64,
    /// Rows of the trajectory.
    pub rows: usize,
    /// Robots in index order.
    pub robots: Vec<RobotInfo>,
    /// Whether `data` has heading columns.
    pub headings: bool,
    /// The CSV's numbers (see the module documentation).
    pub data: String,
    /// Plot bounds `{x: [lo, hi], y: [lo, hi]}`.
    pub bounds: Bounds,
    /// The navigation function's workspace disc.
    pub workspace: Option<Disc>,
    /// Target and obstacles over time.
    pub world: Vec<Keyframe>,
    /// Contour lines of the potential.
    pub contours: Vec<Contour>,
    /// Formation edges.
    pub edges: Vec<EdgeInfo>,
    /// Why and when the run stopped.
    pub failure: Option<Failure>,
    /// Late or stale links (real-time runs); `None` otherwise.
    pub links: Option<Vec<LinkEvent>>,
}

/// A robot's name and colour.
#[derive(Debug, Serialize)]
pub struct RobotInfo {
    /// Name.
    pub name: String,
    /// CSS colour (as in the figures: A green, B red, C blue, …).
    pub color: String,
}

/// Plot bounds.
#[derive(Debug, Serialize)]
pub struct Bounds {
    /// x range.
    pub x: [f64; 2],
    /// y range.
    pub y: [f64; 2],
}

/// A disc.
#[derive(Debug, Serialize)]
pub struct Disc {
    /// Centre.
    pub center: [f64; 2],
    /// Radius.
    pub radius: f64,
}

/// One contour level.
#[derive(Debug, Serialize)]
pub struct Contour {
    /// CSS colour.
    pub color: String,
    /// Polylines (single precision: the lines are drawn, not read).
    pub lines: Vec<Vec<[f32; 2]>>,
}

/// A formation edge and its scheduled length.
#[derive(Debug, Serialize)]
pub struct EdgeInfo {
    /// One end (robot index).
    pub i: usize,
    /// The other end.
    pub j: usize,
    /// `(t, c)` knots: `c(t)` linear between them, held before the first and after the last.
    pub knots: Vec<[f64; 2]>,
}

/// Why a run stopped.
#[derive(Debug, Serialize)]
pub struct Failure {
    /// When.
    pub t: f64,
    /// Why.
    pub message: String,
}

/// A late or stale message on a link of a real-time run (the hook; nothing writes it yet).
#[derive(Debug, Clone, Serialize)]
pub struct LinkEvent {
    /// When.
    pub t: f64,
    /// Sending robot (index).
    pub from: usize,
    /// Receiving robot (index).
    pub to: usize,
    /// What happened (`late`, `stale`, …).
    pub kind: String,
}

fn css(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

impl PageData {
    /// The page data of a run.
    pub fn new(run: &RunData) -> PageData {
        let (sc, tr) = (&run.scenario, &run.trajectory);
        // The moving obstacles wherever they go during the run (every 100th row and the last).
        let moving: Vec<formation_plot::Obstacle> =
            tr.t.iter()
                .step_by(100)
                .chain(tr.t.last())
                .flat_map(|&t| crate::figures::moving_obstacles(sc, t))
                .collect();
        let ([x0, x1], [y0, y1]) = crate::figures::bounds(sc, &[tr], &moving);
        let field = &sc.problem.field;
        let potential = |x: f64, y: f64| {
            let q = Vec2::new(x, y);
            if field.is_free(q) {
                formation_core::field::Potential::value(field, q)
            } else {
                f64::NAN
            }
        };
        let contours = contour_lines(&potential, [x0, x1], [y0, y1], GRID_NODES, LEVELS)
            .into_iter()
            .map(|c| Contour {
                color: css(c.color),
                lines: c
                    .lines
                    .into_iter()
                    .map(|l| l.into_iter().map(|(x, y)| [x as f32, y as f32]).collect())
                    .collect(),
            })
            .collect();
        let (_, disc) = crate::figures::obstacles(sc);
        PageData {
            name: sc.name().to_string(),
            method: run.summary.method.name().to_string(),
            status: format!("{:?}", run.summary.status).to_lowercase(),
            source: run.dir.display().to_string(),
            dt: run.summary.dt,
            rows: tr.t.len(),
            robots: tr
                .names
                .iter()
                .enumerate()
                .map(|(k, name)| RobotInfo { name: name.clone(), color: css(robot_color(k)) })
                .collect(),
            headings: !tr.heading.is_empty(),
            data: base64(&columns(tr)),
            bounds: Bounds { x: [x0, x1], y: [y0, y1] },
            workspace: disc.map(|(center, radius)| Disc { center, radius }),
            world: world::keyframes(sc, &tr.t),
            contours,
            edges: sc
                .problem
                .formation
                .edges()
                .iter()
                .map(|e| EdgeInfo {
                    i: e.i,
                    j: e.j,
                    knots: match &e.length {
                        Schedule::Constant(c) => vec![[0.0, *c]],
                        Schedule::PiecewiseLinear(k) => k.iter().map(|&(t, c)| [t, c]).collect(),
                    },
                })
                .collect(),
            failure: run.failure_time().map(|t| Failure {
                t,
                message: run.summary.error.as_ref().map_or_else(|| "stopped".into(), |e| e.message.clone()),
            }),
            links: None,
        }
    }
}

/// The CSV's numbers, column-major, little-endian f64 bytes.
fn columns(tr: &formation_runfiles::Trajectory) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 * tr.t.len() * (3 + 5 * tr.names.len()));
    let mut put = |it: &mut dyn Iterator<Item = f64>| {
        for v in it {
            out.extend_from_slice(&v.to_le_bytes());
        }
    };
    put(&mut tr.t.iter().copied());
    for r in 0..tr.names.len() {
        put(&mut tr.pos[r].iter().map(|p| p[0]));
        put(&mut tr.pos[r].iter().map(|p| p[1]));
        put(&mut tr.vel[r].iter().map(|v| v[0]));
        put(&mut tr.vel[r].iter().map(|v| v[1]));
    }
    put(&mut tr.formation_error.iter().copied());
    put(&mut tr.rcond.iter().map(|r| r.unwrap_or(f64::NAN)));
    for h in &tr.heading {
        put(&mut h.iter().copied());
    }
    out
}

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let v = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                s.push(ABC[((v >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Writes the page of `data` to `out`.
pub fn write_page(data: &PageData, out: &mut dyn Write) -> Result<()> {
    let json = serde_json::to_string(data).context("cannot encode the run for the page")?;
    // Nothing in the JSON may close the script element.
    let json = json.replace("</", "<\\/");
    let (head, tail) = TEMPLATE.split_once(PLACEHOLDER).context("the page template has no placeholder")?;
    out.write_all(head.as_bytes())?;
    out.write_all(json.as_bytes())?;
    out.write_all(tail.as_bytes())?;
    Ok(())
}

/// `formation view`: writes the replay page of the run in `dir` to `html` (atomically).
pub fn view(dir: &Path, scenario: Option<&Path>, html: &Path) -> Result<()> {
    let run = RunData::load(dir, scenario)?;
    let data = PageData::new(&run);
    super::write_atomically(html, |out| {
        write_page(&data, out).with_context(|| format!("cannot write {}", html.display()))
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_matches_the_standard() {
        assert_eq!(super::base64(b""), "");
        assert_eq!(super::base64(b"f"), "Zg==");
        assert_eq!(super::base64(b"fo"), "Zm8=");
        assert_eq!(super::base64(b"foo"), "Zm9v");
        assert_eq!(super::base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(super::base64(&[0xff, 0xfe, 0x00, 0x80]), "//4AgA==");
    }
}
