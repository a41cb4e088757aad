//! The embedded font, registered with plotters once per process under the family `sans-serif`.

use std::sync::Once;

static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Register the embedded DejaVu Sans for every style of `sans-serif` (idempotent).
pub(crate) fn ensure() {
    REGISTER.call_once(|| {
        use plotters::style::FontStyle;
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            // The font is a valid TrueType file checked in with the crate; a failure here is a build defect.
            if plotters::style::register_font("sans-serif", style, FONT).is_err() {
                panic!("the embedded DejaVuSans.ttf is not a valid font");
            }
        }
    });
}
