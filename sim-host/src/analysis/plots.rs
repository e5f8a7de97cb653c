//! The analysis pictures (SVG and PNG, in the style of the diagnosis' residual plots,
//! through [`crate::plotting`]): pole maps of a sweep, histograms and the landing ellipse.
use crate::plotting::{err, Picture, CAPTION_PX, FAMILY, LABEL_PX};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Colour of the i-th of n swept values: blue (first) to red (last).
fn ramp(i: usize, n: usize) -> RGBColor {
    let f = if n > 1 {
        i as f64 / (n - 1) as f64
    } else {
        0.0
    };
    RGBColor((40.0 + 200.0 * f) as u8, 60, (240.0 - 200.0 * f) as u8)
}

/// One swept value's poles: (value, model poles (re, im) with both members of pairs,
/// theory poles).
pub type SweptPoles = (f64, Vec<(f64, f64)>, Vec<(f64, f64)>);

/// A pole map: for each swept value its poles (filled) and the short-period theory's
/// (hollow), within a window around the slow and oscillatory poles; the poles outside are
/// named in the caption.
pub struct PoleMap {
    pub title: String,
    pub param: String,
    pub points: Vec<SweptPoles>,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub omitted: String,
}

impl Picture for PoleMap {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let caption = if self.omitted.is_empty() {
            self.title.clone()
        } else {
            format!("{} (omitted: {})", self.title, self.omitted)
        };
        let mut chart = ChartBuilder::on(root)
            .caption(caption, (FAMILY, CAPTION_PX))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(
                self.x_range.0..self.x_range.1,
                self.y_range.0..self.y_range.1,
            )
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("real part (1/s)")
            .y_desc("imaginary part (rad/s)")
            .draw()
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                [(0.0, self.y_range.0), (0.0, self.y_range.1)],
                BLACK.mix(0.4).stroke_width(1),
            ))
            .map_err(err)?;
        let n = self.points.len();
        let inside = |&(x, y): &(f64, f64)| {
            x >= self.x_range.0 && x <= self.x_range.1 && y >= self.y_range.0 && y <= self.y_range.1
        };
        for (i, (v, poles, theory)) in self.points.iter().enumerate() {
            let c = ramp(i, n);
            let s = chart
                .draw_series(
                    poles
                        .iter()
                        .filter(|p| inside(p))
                        .map(|&p| Cross::new(p, 5, c.stroke_width(2))),
                )
                .map_err(err)?;
            if i == 0 || i == n - 1 || n <= 6 {
                s.label(format!("{} = {v}", self.param))
                    .legend(move |(x, y)| Cross::new((x + 8, y), 5, c.stroke_width(2)));
            }
            chart
                .draw_series(
                    theory
                        .iter()
                        .filter(|p| inside(p))
                        .map(|&p| Circle::new(p, 6, c.stroke_width(1))),
                )
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FAMILY, LABEL_PX))
            .draw()
            .map_err(err)?;
        root.draw(&Text::new(
            "x model poles, o short-period theory",
            (80, 30),
            (FAMILY, LABEL_PX),
        ))
        .map_err(err)?;
        Ok(())
    }
}

/// A histogram of values with its mean marked.
pub struct Histogram {
    pub title: String,
    pub x_desc: String,
    pub values: Vec<f64>,
    pub bins: usize,
}

impl Picture for Histogram {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let (lo, hi) = self
            .values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, lo + 0.5)
        };
        let w = (hi - lo) / self.bins as f64;
        let mut counts = vec![0usize; self.bins];
        for &v in &self.values {
            let k = (((v - lo) / w) as usize).min(self.bins - 1);
            counts[k] += 1;
        }
        let top = counts.iter().copied().max().unwrap_or(1) as f64 * 1.1;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FAMILY, CAPTION_PX))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(lo..hi, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_desc)
            .y_desc("runs")
            .draw()
            .map_err(err)?;
        chart
            .draw_series(counts.iter().enumerate().map(|(k, &c)| {
                let x0 = lo + k as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w, c as f64)], BLUE.mix(0.5).filled())
            }))
            .map_err(err)?;
        let mean = self.values.iter().sum::<f64>() / self.values.len().max(1) as f64;
        chart
            .draw_series(LineSeries::new(
                [(mean, 0.0), (mean, top)],
                RED.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!("mean {mean:.2}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

/// Landing points (east, north from the launch site) and the dispersion ellipse.
pub struct Landing {
    pub title: String,
    pub points_en_m: Vec<(f64, f64)>,
    pub ellipse_en_m: Vec<(f64, f64)>,
    pub ellipse_label: String,
}

impl Picture for Landing {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let all = self
            .points_en_m
            .iter()
            .chain(&self.ellipse_en_m)
            .chain([&(0.0, 0.0)]);
        let r = all.fold(1.0f64, |m, &(e, n)| m.max(e.abs()).max(n.abs())) * 1.1;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FAMILY, CAPTION_PX))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(-r..r, -r..r)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("east of the launch site (m)")
            .y_desc("north (m)")
            .draw()
            .map_err(err)?;
        chart
            .draw_series(
                self.points_en_m
                    .iter()
                    .map(|&p| Circle::new(p, 2, BLUE.mix(0.4).filled())),
            )
            .map_err(err)?
            .label("landing points")
            .legend(|(x, y)| Circle::new((x + 8, y), 3, BLUE.filled()));
        chart
            .draw_series(LineSeries::new(
                self.ellipse_en_m.clone(),
                RED.stroke_width(2),
            ))
            .map_err(err)?
            .label(self.ellipse_label.clone())
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED));
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (0.0, 0.0),
                7,
                BLACK.filled(),
            )))
            .map_err(err)?
            .label("launch site")
            .legend(|(x, y)| TriangleMarker::new((x + 8, y), 5, BLACK.filled()));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        Ok(())
    }
}
