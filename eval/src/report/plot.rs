//! The PNG plot of Table 1: two bars per category (baseline, ProbeAct) with 95 % Wilson error bars.
//!
//! Drawn on a plain RGB canvas with the built-in [`font`](super::font) and encoded with the `png` crate
//! (already in the tree through mujoco-rs), instead of plotters, whose bitmap backend needs system fonts
//! (font-kit) or shipped font files to draw any label.

use std::path::Path;

use super::font;
use super::stats::wilson;
use super::success::CategoryCounts;
use crate::error::EvalError;

type Rgb = [u8; 3];
const WHITE: Rgb = [255, 255, 255];
const BLACK: Rgb = [0, 0, 0];
const GRID: Rgb = [220, 220, 220];
/// Bar colours: baseline, ProbeAct.
pub const BAR: [Rgb; 2] = [[90, 120, 170], [230, 140, 40]];

/// An RGB image.
#[derive(Debug, Clone)]
pub struct Canvas {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Row-major RGB pixels.
    pub pixels: Vec<Rgb>,
}

impl Canvas {
    fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            pixels: vec![WHITE; width * height],
        }
    }

    /// The pixel at (x, y); `None` outside.
    #[must_use]
    pub fn get(&self, x: usize, y: usize) -> Option<Rgb> {
        (x < self.width && y < self.height).then(|| self.pixels[y * self.width + x])
    }

    fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, c: Rgb) {
        for y in y0..y1.min(self.height) {
            for x in x0..x1.min(self.width) {
                self.pixels[y * self.width + x] = c;
            }
        }
    }

    fn text(&mut self, x: usize, y: usize, scale: usize, s: &str, c: Rgb) {
        for (dx, dy) in font::pixels(s, scale) {
            self.rect(x + dx, y + dy, x + dx + 1, y + dy + 1, c);
        }
    }

    /// `s` centred on `cx`, cut to `max_chars`.
    fn text_centred(
        &mut self,
        cx: usize,
        y: usize,
        scale: usize,
        s: &str,
        max_chars: usize,
        c: Rgb,
    ) {
        let s: String = s.chars().take(max_chars.max(1)).collect();
        let w = s.chars().count() * font::advance(scale);
        self.text(cx.saturating_sub(w / 2), y, scale, &s, c);
    }
}

/// Geometry shared by the drawing and the tests.
const TOP: usize = 50;
const PLOT_H: usize = 280;
const LEFT: usize = 60;
const GROUP_W: usize = 110;
const BAR_W: usize = 34;

/// Pixel row of a success fraction on the y axis.
fn y_of(frac: f64) -> usize {
    TOP + ((1.0 - frac.clamp(0.0, 1.0)) * PLOT_H as f64).round() as usize
}

/// Draws the per-category success plot (categories with n = 0 are skipped: no rate to draw).
#[must_use]
pub fn success_plot(counts: &[CategoryCounts]) -> Canvas {
    let cats: Vec<&CategoryCounts> = counts.iter().filter(|c| c.n > 0).collect();
    let width = (LEFT + 20 + GROUP_W * cats.len()).max(460);
    let mut cv = Canvas::new(width, TOP + PLOT_H + 60);
    cv.text(LEFT, 12, 2, "SUCCESS PER CATEGORY, 95% WILSON CI", BLACK);
    // Legend.
    for (i, name) in ["BASELINE", "PROBEACT"].iter().enumerate() {
        let x = LEFT + i * 120;
        cv.rect(x, 34, x + 10, 44, BAR[i]);
        cv.text(x + 14, 36, 1, name, BLACK);
    }
    let right = width - 20;
    for tick in 0..=4 {
        let y = y_of(f64::from(tick) / 4.0);
        cv.rect(LEFT, y, right, y + 1, GRID);
        let label = (tick * 25).to_string();
        cv.text(
            LEFT - 8 - label.len() * font::advance(1),
            y.saturating_sub(3),
            1,
            &label,
            BLACK,
        );
    }
    cv.rect(LEFT, TOP, LEFT + 1, TOP + PLOT_H + 1, BLACK);
    cv.rect(LEFT, TOP + PLOT_H, right, TOP + PLOT_H + 1, BLACK);
    for (g, c) in cats.iter().enumerate() {
        let gx = LEFT + 10 + g * GROUP_W;
        for (i, k) in [c.baseline, c.probeact].into_iter().enumerate() {
            let x0 = gx + 8 + i * (BAR_W + 6);
            let frac = k as f64 / c.n as f64;
            cv.rect(x0, y_of(frac), x0 + BAR_W, TOP + PLOT_H, BAR[i]);
            if let Some((lo, hi)) = wilson(k, c.n) {
                let mid = x0 + BAR_W / 2;
                let (ylo, yhi) = (y_of(lo), y_of(hi));
                cv.rect(mid, yhi, mid + 1, ylo + 1, BLACK);
                cv.rect(mid - 5, yhi, mid + 6, yhi + 1, BLACK);
                cv.rect(mid - 5, ylo, mid + 6, ylo + 1, BLACK);
            }
        }
        let cx = gx + 8 + BAR_W + 3;
        let max_chars = GROUP_W / font::advance(1);
        cv.text_centred(cx, TOP + PLOT_H + 10, 1, &c.category, max_chars, BLACK);
        cv.text_centred(
            cx,
            TOP + PLOT_H + 24,
            1,
            &format!("N={}", c.n),
            max_chars,
            BLACK,
        );
    }
    cv
}

/// Writes `canvas` as an 8-bit RGB PNG.
///
/// # Errors
/// [`EvalError::Io`] if the file cannot be created; [`EvalError::Format`] if encoding fails.
pub fn write_png(canvas: &Canvas, path: &Path) -> Result<(), EvalError> {
    let mut file = crate::output::AtomicFile::create(path)?;
    let fmt = |e: png::EncodingError| EvalError::Format {
        path: path.to_path_buf(),
        reason: format!("PNG encoding: {e}"),
    };
    let dim = |v: usize| {
        u32::try_from(v).map_err(|_| EvalError::Format {
            path: path.to_path_buf(),
            reason: format!("image dimension {v} exceeds u32"),
        })
    };
    let mut enc = png::Encoder::new(&mut file, dim(canvas.width)?, dim(canvas.height)?);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(fmt)?;
    let data: Vec<u8> = canvas.pixels.iter().flatten().copied().collect();
    w.write_image_data(&data).map_err(fmt)?;
    w.finish().map_err(fmt)?;
    file.commit()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn counts(category: &str, n: usize, baseline: usize, probeact: usize) -> CategoryCounts {
        CategoryCounts {
            category: category.into(),
            n,
            baseline,
            probeact,
            rescued: 0,
            broken: 0,
        }
    }

    #[test]
    fn bars_have_the_height_of_their_rate_and_the_png_decodes_to_the_canvas() {
        // Synthetic counts: baseline 5/10 (bar top at 50 %), ProbeAct 10/10 (full height), an empty category
        // (skipped) and the total.
        let cs = vec![
            counts("camera", 10, 5, 10),
            counts("empty", 0, 0, 0),
            counts("total", 10, 5, 10),
        ];
        let cv = success_plot(&cs);
        let gx = LEFT + 10;
        // Sample beside the error bar (at a quarter of the bar's width).
        let (xb, xp) = (gx + 8 + BAR_W / 4, gx + 8 + BAR_W + 6 + BAR_W / 4);
        assert_eq!(cv.get(xb, y_of(0.5) + 2), Some(BAR[0]));
        assert_eq!(cv.get(xb, y_of(0.5) - 2), Some(WHITE));
        assert_eq!(cv.get(xp, y_of(1.0) + 2), Some(BAR[1]));
        // The Wilson interval of 5/10 reaches 76.3 %: its cap is drawn there, above the bar.
        let mid = gx + 8 + BAR_W / 2;
        assert_eq!(cv.get(mid, y_of(wilson(5, 10).unwrap().1)), Some(BLACK));
        // "empty" is skipped, so "total" takes the second slot.
        assert_eq!(
            cv.get(LEFT + 10 + GROUP_W + 8 + BAR_W / 4, y_of(0.5) + 2),
            Some(BAR[0])
        );
        assert_eq!(cv.width, 460);
        let dir = std::env::temp_dir().join(format!("probeact-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.png");
        write_png(&cv, &path).unwrap();
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(
            (info.width as usize, info.height as usize),
            (cv.width, cv.height)
        );
        let flat: Vec<u8> = cv.pixels.iter().flatten().copied().collect();
        assert_eq!(&buf[..info.buffer_size()], &flat[..]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
