//! Checks shared by the tests that look at pictures: a decoded PNG, and what a chart the
//! project draws must show (its size, a white background with ink in several colours, the
//! axes as long dark lines; the SVG's axis text and a drawn series).
#![allow(dead_code)] // each test binary uses part of this

use std::path::Path;

pub struct Png {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[u8; 3]>,
}

/// Decode a PNG (at least RGB) from bytes; `what` names it in failures.
pub fn decode_png(bytes: &[u8], what: &str) -> Png {
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut r = dec.read_info().unwrap_or_else(|e| panic!("{what}: {e}"));
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let s = info.color_type.samples();
    assert!(s >= 3, "{what}: {:?}", info.color_type);
    Png {
        width: info.width,
        height: info.height,
        rgb: buf[..info.buffer_size()]
            .chunks(s)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
    }
}

pub fn read_png(p: &Path) -> Png {
    let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    decode_png(&bytes, &p.display().to_string())
}

/// `stem` + `.ext` (not `with_extension`: a figure's name may hold a dot).
fn with_ext(stem: &Path, ext: &str) -> std::path::PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    s.into()
}

fn dark(c: [u8; 3]) -> bool {
    c.iter().all(|&v| v < 90)
}

/// The longest run of dark pixels along any row and any column.
pub fn longest_dark_runs(p: &Png) -> (usize, usize) {
    let (w, h) = (p.width as usize, p.height as usize);
    let at = |x: usize, y: usize| dark(p.rgb[y * w + x]);
    let run = |n: usize, m: usize, f: &dyn Fn(usize, usize) -> bool| {
        (0..m)
            .map(|j| {
                let (mut best, mut cur) = (0, 0);
                for i in 0..n {
                    cur = if f(i, j) { cur + 1 } else { 0 };
                    best = best.max(cur);
                }
                best
            })
            .max()
            .unwrap_or(0)
    };
    (run(w, h, &|x, y| at(x, y)), run(h, w, &|y, x| at(x, y)))
}

/// `stem.png` is a chart of `size` px: not blank (a white background with a fair share of
/// ink, a coloured data series) with both axes drawn (dark lines longer than 55 % of the
/// picture's width and 60 % of its height).
pub fn assert_chart_png(stem: &Path, size: (u32, u32)) {
    let path = with_ext(stem, "png");
    let f = path.display();
    let png = read_png(&path);
    assert_eq!((png.width, png.height), size, "{f}");
    let n = png.rgb.len() as f64;
    let count = |p: &dyn Fn(&[u8; 3]) -> bool| png.rgb.iter().filter(|c| p(c)).count() as f64;
    let white = count(&|c| c.iter().all(|&v| v > 245));
    let ink = count(&|c| c.iter().any(|&v| v < 200));
    assert!(
        white / n > 0.5,
        "{f}: background not white ({:.2})",
        white / n
    );
    assert!(ink / n > 0.005, "{f}: nearly blank ({:.4} ink)", ink / n);
    let coloured = count(&|c| {
        let (mx, mn) = (*c.iter().max().unwrap(), *c.iter().min().unwrap());
        mx as i32 - mn as i32 > 80
    });
    assert!(coloured > 100.0, "{f}: no coloured data ({coloured} px)");
    let (h_run, v_run) = longest_dark_runs(&png);
    let (min_h, min_v) = (size.0 as usize * 55 / 100, size.1 as usize * 60 / 100);
    assert!(
        h_run > min_h,
        "{f}: no x axis (longest dark row run {h_run} <= {min_h})"
    );
    assert!(
        v_run > min_v,
        "{f}: no y axis (longest dark column run {v_run} <= {min_v})"
    );
}

/// `stem.svg` is a chart: an SVG with a drawn series and axis labels.
pub fn assert_chart_svg(stem: &Path) {
    let path = with_ext(stem, "svg");
    let f = path.display();
    let svg = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{f}: {e}"));
    assert!(svg.starts_with("<svg"), "{f}");
    assert!(
        svg.contains("<polyline")
            || svg.contains("<circle")
            || svg.contains("<polygon")
            || svg.matches("<rect").count() > 5, // histogram bars besides the background
        "{f} has no data"
    );
    assert!(svg.matches("<text").count() > 8, "{f} has no axis labels");
}
