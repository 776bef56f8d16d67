//! Figures of a run: the workspace with the robots' paths over the potential's contour lines,
//! and line plots of time series (formation error, condition numbers, …).
//!
//! Every figure is written twice from one drawing: `<stem>.svg` (text as `<text>`) and
//! `<stem>.png`, that SVG rendered by resvg with the DejaVu Sans font embedded in the binary (so
//! nothing is looked up on the system at run time).
//!
//! The functions are pure functions of their inputs: bad data (NaN, infinities, empty or
//! constant series, a single point, huge ranges) is skipped or padded, never a panic.

mod axis;
mod clip;
mod color;
mod contour;
pub mod field;
mod font;
mod frame;
mod legend;
mod lines;
mod render;
pub mod surface;
mod workspace;

pub use color::{robot_color, Rgb};
pub use contour::{contour_lines, ContourLevel};
pub use lines::{lines, LinePlot};
pub use workspace::{workspace, Obstacle, WorkspacePlot};

/// One labelled curve: `(x, y)` points joined in order, in one colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub color: Rgb,
    /// The points; non-finite ones break the line.
    pub points: Vec<(f64, f64)>,
}
