//! What every picture shares (plotters): the font, the chart style of the diagnosis'
//! residual plots, and writing one drawing as SVG and PNG.
//!
//! Text is laid out with a TrueType font read at run time (plotters' pure-Rust `ab_glyph`
//! backend, no C libraries): `$SIM_HOST_FONT` if set, else DejaVu Sans or Liberation Sans
//! from `/usr/share/fonts` (Debian: `fonts-dejavu-core`). Without one, pictures fail with an
//! error that says so; the CSV files are written first.
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// The font family the charts use.
pub const FAMILY: &str = "sans-serif";
/// Caption and label sizes of the charts (the residual plots' style).
pub const CAPTION_PX: u32 = 18;
pub const LABEL_PX: u32 = 11;

const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Register the chart font once; the error names where it looked.
pub fn ensure_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let env = std::env::var("SIM_HOST_FONT").ok();
        let paths: Vec<&str> = env
            .as_deref()
            .into_iter()
            .chain(FONT_CANDIDATES.iter().copied())
            .collect();
        for p in &paths {
            if let Ok(bytes) = std::fs::read(p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font(FAMILY, FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(format!(
            "no TrueType font for the pictures (looked at $SIM_HOST_FONT and {}); install \
             fonts-dejavu-core or set SIM_HOST_FONT=FILE.ttf",
            FONT_CANDIDATES.join(", ")
        ))
    })
    .clone()
}

/// A picture drawn the same way on any plotters backend.
pub trait Picture {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Draw `pic` into `stem.svg` and `stem.png` (`size` in px); returns the files written.
pub fn svg_and_png(
    stem: &Path,
    size: (u32, u32),
    pic: &impl Picture,
) -> Result<Vec<String>, String> {
    ensure_font()?;
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        pic.draw(&root)
            .map_err(|e| format!("{}: {e}", svg.display()))?;
        root.present()
            .map_err(|e| format!("{}: {e}", svg.display()))?;
    }
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        pic.draw(&root)
            .map_err(|e| format!("{}: {e}", png.display()))?;
        root.present()
            .map_err(|e| format!("{}: {e}", png.display()))?;
    }
    Ok(vec![svg.display().to_string(), png.display().to_string()])
}

/// An error of a drawing as text.
pub fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}
