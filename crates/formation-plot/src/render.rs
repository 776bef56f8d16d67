//! One drawing, two files: `<stem>.svg` and `<stem>.png`.
//!
//! The figure is drawn once, on plotters' SVG backend. The PNG is that SVG rendered by resvg
//! (tiny-skia: lines, fills and text anti-aliased), with the embedded font as its only font, so
//! the two files show the same picture.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend, IntoDrawingArea, SVGBackend};
use plotters::style::{RGBColor, TextStyle};
use resvg::tiny_skia;

use super::font;

/// A length in pixels, rounded to the backend's integer grid.
pub(crate) fn px(v: f64) -> i32 {
    v.round() as i32
}

/// A line width in pixels, at least 1.
pub(crate) fn stroke(v: f64) -> u32 {
    (v.round() as u32).max(1)
}

/// Text of `em` pixels per em, in the embedded font.
pub(crate) fn text(em: f64, color: RGBColor) -> TextStyle<'static> {
    font::text_style(em, color)
}

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Size of the figure in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws the whole figure on `root`, of `size()`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// `stem` with `.ext` appended (not substituted: `fig.v2` becomes `fig.v2.svg`).
pub(crate) fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// The SVG text of what `draw` draws on a `size` pixels large area.
pub(crate) fn svg_string(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<()>,
) -> Result<String> {
    font::ensure_registered()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    Ok(svg)
}

/// Writes `<stem>.svg` and `<stem>.png`.
pub(crate) fn write_svg_png<F: Figure>(fig: &F, stem: &Path) -> Result<()> {
    let svg_path = with_ext(stem, "svg");
    let svg = svg_string(fig.size(), |root| fig.draw(root))
        .with_context(|| format!("cannot draw {}", svg_path.display()))?;
    std::fs::write(&svg_path, &svg).with_context(|| format!("cannot write {}", svg_path.display()))?;
    write_png(&svg, &with_ext(stem, "png"))
}

/// Renders `svg` at its own size and writes it to `path` as an 8-bit RGB PNG (every figure is
/// drawn on white, so an alpha channel would only add a quarter to the file).
pub(crate) fn write_png(svg: &str, path: &Path) -> Result<()> {
    let fail = |why: String| anyhow!("cannot draw {}: {why}", path.display());
    let tree = resvg::usvg::Tree::from_str(svg, &font::svg_options()).map_err(|e| fail(e.to_string()))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| fail(format!("a {} x {} image", size.width(), size.height())))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(&tree, tiny_skia::Transform::identity(), &mut pixmap.as_mut());
    // Opaque pixels: premultiplied RGBA is plain RGBA.
    let rgb: Vec<u8> = pixmap.data().chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();

    let file = std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), size.width(), size.height());
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header().with_context(|| format!("cannot write {}", path.display()))?;
    writer.write_image_data(&rgb).with_context(|| format!("cannot write {}", path.display()))?;
    writer.finish().with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    #[test]
    fn extension_is_appended() {
        let p = super::with_ext(std::path::Path::new("/tmp/fig.v2"), "svg");
        assert_eq!(p, std::path::PathBuf::from("/tmp/fig.v2.svg"));
    }
}
