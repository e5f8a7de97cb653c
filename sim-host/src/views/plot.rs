//! Line charts as SVG and PNG (plotters), shared by the flight report (`report`) and the
//! diagnosis' residual plots (`diagnose --out-dir`).
//!
//! Text needs a font for its metrics (and for the PNG's pixels): the system's sans-serif as
//! fontconfig finds it (`fc-match`), else DejaVu Sans where Debian puts it. Without either
//! the error says what to install.
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// One line of a chart.
#[derive(Clone, Debug)]
pub struct Line {
    pub label: String,
    /// (x, y); non-finite points are left out.
    pub points: Vec<(f64, f64)>,
    /// Index into the palette.
    pub color: usize,
    /// Draw points as dots (sparse samples, e.g. sensor values as sent) instead of a line.
    pub dots: bool,
}

impl Line {
    pub fn new(label: impl Into<String>, color: usize, points: Vec<(f64, f64)>) -> Self {
        Line {
            label: label.into(),
            points,
            color,
            dots: false,
        }
    }
}

/// A line chart: lines, labelled vertical markers (events, phases), axis descriptions.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub lines: Vec<Line>,
    /// Vertical lines at x with a label.
    pub markers: Vec<(String, f64)>,
    /// The y range symmetric about zero (residuals).
    pub y_symmetric: bool,
    /// Pixels (PNG) or SVG units.
    pub size: (u32, u32),
}

/// The palette (plotters' RGB): truth / before in red, measured / after in blue, ...
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 70, 200),
    RGBColor(20, 150, 60),
    RGBColor(200, 130, 0),
    RGBColor(130, 40, 170),
    RGBColor(80, 80, 80),
];

const FONT_FAMILY: &str = "sans-serif";

static FONT: OnceLock<Result<(), String>> = OnceLock::new();

fn find_font_file() -> Option<std::path::PathBuf> {
    let from_fc = std::process::Command::new("fc-match")
        .args(["-f", "%{file}", "sans-serif"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|f| f.ends_with(".ttf") || f.ends_with(".otf"))
        .map(std::path::PathBuf::from);
    from_fc
        .into_iter()
        .chain(
            [
                "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                "/usr/share/fonts/TTF/DejaVuSans.ttf",
                "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            ]
            .map(std::path::PathBuf::from),
        )
        .find(|p| p.is_file())
}

/// Register the system's sans-serif font with plotters, once per process.
pub fn ensure_font() -> Result<(), String> {
    FONT.get_or_init(|| {
        let path = find_font_file().ok_or_else(|| {
            "no font for the plots' text: install fontconfig and a TrueType font (Debian: apt-get install fontconfig fonts-dejavu-core)".to_string()
        })?;
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters::style::register_font(FONT_FAMILY, style, bytes)
                .map_err(|_| format!("{}: not a usable TrueType font", path.display()))?;
        }
        Ok(())
    })
    .clone()
}

fn finite(points: &[(f64, f64)]) -> impl Iterator<Item = (f64, f64)> + '_ {
    points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
}

impl Chart {
    pub fn new(
        title: impl Into<String>,
        x_desc: impl Into<String>,
        y_desc: impl Into<String>,
    ) -> Self {
        Chart {
            title: title.into(),
            x_desc: x_desc.into(),
            y_desc: y_desc.into(),
            size: (900, 420),
            ..Default::default()
        }
    }

    pub fn line(mut self, l: Line) -> Self {
        self.lines.push(l);
        self
    }

    /// Whether any line has a finite point.
    pub fn has_data(&self) -> bool {
        self.lines
            .iter()
            .any(|l| finite(&l.points).next().is_some())
    }

    fn ranges(&self) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (x, y) in self.lines.iter().flat_map(|l| finite(&l.points)) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if self.y_symmetric {
            let m = y0.abs().max(y1.abs()).max(1e-9) * 1.1;
            (y0, y1) = (-m, m);
        } else {
            // A constant (e.g. fins that never moved) gets a range of +-10 % about it, or
            // +-1 about zero.
            let pad = if y1 - y0 > 1e-12 * y1.abs().max(y0.abs()).max(1e-300) {
                (y1 - y0) * 0.05
            } else if y1.abs() > 0.0 {
                y1.abs() * 0.1
            } else {
                1.0
            };
            (y0, y1) = (y0 - pad, y1 + pad);
        }
        if x1 - x0 < 1e-9 {
            x1 = x0 + 1e-3;
        }
        // A little room left and right, so that a line along the first or last x (a
        // vertical climb) does not hide the axis.
        let xpad = (x1 - x0) * 0.01;
        (x0, x1) = (x0 - xpad, x1 + xpad);
        (x0..x1, y0..y1)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (xr, yr) = self.ranges();
        let (y_lo, y_hi) = (yr.start, yr.end);
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, (FONT_FAMILY, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(72)
            .build_cartesian_2d(xr.clone(), yr)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_desc)
            .y_desc(&self.y_desc)
            .label_style((FONT_FAMILY, 12))
            .draw()
            .map_err(e)?;
        for (k, (name, x)) in self.markers.iter().enumerate() {
            if *x >= xr.start && *x <= xr.end {
                chart
                    .draw_series(LineSeries::new(
                        [(*x, y_lo), (*x, y_hi)],
                        BLACK.mix(0.3).stroke_width(1),
                    ))
                    .map_err(e)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        name.clone(),
                        // staggered, so that close events stay readable
                        (*x, y_hi - (y_hi - y_lo) * (0.04 + 0.06 * (k % 3) as f64)),
                        (FONT_FAMILY, 11),
                    )))
                    .map_err(e)?;
            }
        }
        for l in &self.lines {
            let color = PALETTE[l.color % PALETTE.len()];
            let series = if l.dots {
                chart.draw_series(
                    finite(&l.points).map(|p| Circle::new(p, 1, color.mix(0.7).filled())),
                )
            } else {
                chart.draw_series(LineSeries::new(
                    finite(&l.points),
                    color.mix(0.9).stroke_width(2),
                ))
            }
            .map_err(e)?;
            series.label(l.label.clone()).legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 16, y)], color.stroke_width(2))
            });
        }
        if self.lines.iter().any(|l| !l.label.is_empty()) {
            chart
                .configure_series_labels()
                .label_font((FONT_FAMILY, 12))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(e)?;
        }
        root.present().map_err(e)?;
        Ok(())
    }

    /// Write the chart as SVG.
    pub fn write_svg(&self, path: &Path) -> Result<(), String> {
        ensure_font()?;
        self.draw(SVGBackend::new(path, self.size).into_drawing_area())
            .map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Write the chart as PNG.
    pub fn write_png(&self, path: &Path) -> Result<(), String> {
        ensure_font()?;
        self.draw(BitMapBackend::new(path, self.size).into_drawing_area())
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}
