//! The one font every figure uses, embedded in the binary and registered with plotters once.
//!
//! plotters' `ab_glyph` feature never looks at the system's fonts: it measures text with the
//! font registered here, and the SVG names the family `sans-serif` in its `<text>` elements.
//! resvg draws the PNG from that SVG with the same font as its only one, under that name
//! ([`svg_options`]), so text is laid out as it was measured. DejaVu Sans, Bitstream Vera
//! licence: see `assets/fonts/LICENSE`.

use std::sync::{Arc, OnceLock};

use anyhow::{bail, Result};
use plotters::style::{Color, FontStyle, RGBColor, TextStyle};

static DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The family name the font is registered under, and that the SVG files name.
pub(crate) const FAMILY: &str = "sans-serif";

/// plotters' font "size" is 1.24 × the em size in pixels (its SVG backend divides by 1.24).
const PLOTTERS_SIZE_PER_EM: f64 = 1.24;

/// Registers the embedded font with plotters the first time it is called.
pub(crate) fn ensure_registered() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok());
    if !ok {
        bail!("the embedded font DejaVu Sans could not be loaded");
    }
    Ok(())
}

/// A text style of the embedded font, `em_px` pixels per em.
pub(crate) fn text_style(em_px: f64, color: RGBColor) -> TextStyle<'static> {
    let mut style = TextStyle::from((FAMILY, em_px.max(1.0) * PLOTTERS_SIZE_PER_EM));
    style.color = color.to_backend_color();
    style
}

/// resvg's options for our SVG files: the embedded font is its only font, and every generic
/// family (the SVG names `sans-serif`) and the default family resolve to it.
pub(crate) fn svg_options() -> resvg::usvg::Options<'static> {
    let mut db = resvg::usvg::fontdb::Database::new();
    db.load_font_source(resvg::usvg::fontdb::Source::Binary(Arc::new(DEJAVU_SANS)));
    let name = db.faces().next().and_then(|f| f.families.first()).map(|(n, _)| n.clone());
    let name = name.unwrap_or_else(|| "DejaVu Sans".into());
    db.set_sans_serif_family(name.clone());
    db.set_serif_family(name.clone());
    db.set_monospace_family(name.clone());
    resvg::usvg::Options { fontdb: Arc::new(db), font_family: name, ..Default::default() }
}
