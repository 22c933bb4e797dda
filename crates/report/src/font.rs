//! The embedded font (DejaVu Sans, Bitstream Vera licence: `assets/fonts/LICENSE-DejaVu`).

use std::sync::OnceLock;

use plotters::style::FontStyle;

use crate::error::{ReportError, Result};

/// DejaVu Sans, embedded so figures render identically everywhere (plotters' ab_glyph text
/// backend needs a registered font even for SVG, to measure text).
pub static DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Registers [`DEJAVU_SANS`] with plotters as `sans-serif` (normal, bold, italic, oblique).
/// Idempotent and thread-safe; every rendering entry point calls it.
pub fn ensure_font() -> Result<()> {
    let ok = *REGISTERED.get_or_init(|| {
        [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ]
        .into_iter()
        .all(|style| plotters::style::register_font("sans-serif", style, DEJAVU_SANS).is_ok())
    });
    if ok { Ok(()) } else { Err(ReportError::Font) }
}
