//! An animated GIF written frame by frame (the `gif` crate). Each frame gets its own 256-colour palette:
//! reserved colours (the overlay's) exact, NeuQuant for the rest ([`super::quantize`]). GIF because MP4 needs
//! an H.264 encoder (ffmpeg), which this machine does not have.

use std::fs::File;
use std::path::{Path, PathBuf};

use probeact_sim_libero::RgbImage;

use super::overlay::Rgb;
use super::quantize::quantize;
use crate::error::{EvalError, Found};
use crate::output::AtomicFile;

/// NeuQuant speed (1 best … 30 fastest); the `gif` crate's suggested compromise.
pub const DEFAULT_QUANT_SPEED: i32 = 10;

/// A GIF being written to a file (looping forever).
pub struct GifWriter {
    encoder: gif::Encoder<AtomicFile>,
    path: PathBuf,
    width: usize,
    height: usize,
    delay_cs: u16,
    speed: i32,
    reserved: Vec<Rgb>,
    frames: usize,
}

impl std::fmt::Debug for GifWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GifWriter")
            .field("path", &self.path)
            .field("size", &(self.width, self.height))
            .field("frames", &self.frames)
            .finish_non_exhaustive()
    }
}

fn encoding(path: &Path, e: gif::EncodingError) -> EvalError {
    match e {
        gif::EncodingError::Io(source) => EvalError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => EvalError::Format {
            path: path.to_path_buf(),
            reason: format!("GIF encoding: {other}"),
        },
    }
}

impl GifWriter {
    /// Creates `path` for frames of `width × height` pixels shown `delay_cs` hundredths of a second each,
    /// quantised at NeuQuant `speed`.
    ///
    /// # Errors
    /// [`EvalError::Config`] for a size outside 1..=65535, a zero delay or a speed outside 1..=30;
    /// [`EvalError::Io`] if the file cannot be created.
    pub fn create(
        path: &Path,
        width: usize,
        height: usize,
        delay_cs: u16,
        speed: i32,
    ) -> Result<Self, EvalError> {
        let cfg = |field: &str, reason: String| EvalError::Config {
            field: field.into(),
            reason,
        };
        let (w, h) = match (u16::try_from(width), u16::try_from(height)) {
            (Ok(w), Ok(h)) if w > 0 && h > 0 => (w, h),
            _ => {
                return Err(cfg(
                    "gif size",
                    format!("{width}×{height} not in 1..=65535"),
                ))
            }
        };
        if delay_cs == 0 {
            return Err(cfg("gif delay", "0 (viewers would pick their own)".into()));
        }
        if !(1..=30).contains(&speed) {
            return Err(cfg("gif quantiser speed", format!("{speed} not in 1..=30")));
        }
        // Written under a temporary name and renamed by `finish`: an interrupted video leaves nothing.
        let file = AtomicFile::create(path)?;
        let mut encoder = gif::Encoder::new(file, w, h, &[]).map_err(|e| encoding(path, e))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| encoding(path, e))?;
        Ok(Self {
            encoder,
            path: path.to_path_buf(),
            width,
            height,
            delay_cs,
            speed,
            reserved: Vec::new(),
            frames: 0,
        })
    }

    /// Colours every frame keeps exactly (at most [`super::quantize::MAX_RESERVED`]; the overlay's).
    #[must_use]
    pub fn with_reserved(mut self, colours: &[Rgb]) -> Self {
        self.reserved = colours.to_vec();
        self
    }

    /// Appends a frame shown for the writer's delay.
    ///
    /// # Errors
    /// [`EvalError::Shape`] if `img` is not the writer's size; encoding and I/O errors naming the file.
    pub fn push(&mut self, img: &RgbImage) -> Result<(), EvalError> {
        self.push_delayed(img, self.delay_cs)
    }

    /// Appends a frame shown for `delay_cs` hundredths of a second (0 is taken as the writer's delay).
    ///
    /// # Errors
    /// As [`push`](Self::push).
    pub fn push_delayed(&mut self, img: &RgbImage, delay_cs: u16) -> Result<(), EvalError> {
        if (img.width, img.height) != (self.width, self.height)
            || img.data.len() != img.width * img.height * 3
        {
            return Err(EvalError::Shape {
                what: format!("GIF frame {} of {}", self.frames, self.path.display()),
                expected: format!("{}×{}×3 bytes", self.width, self.height),
                got: Found::Image {
                    width: img.width,
                    height: img.height,
                    bytes: Some(img.data.len()),
                },
            });
        }
        // Sizes were checked against u16 in `create`.
        let ix = quantize(&img.data, &self.reserved, self.speed);
        let mut frame = gif::Frame::from_palette_pixels(
            self.width as u16,
            self.height as u16,
            ix.indices,
            ix.palette,
            None,
        );
        frame.delay = if delay_cs == 0 {
            self.delay_cs
        } else {
            delay_cs
        };
        self.encoder
            .write_frame(&frame)
            .map_err(|e| encoding(&self.path, e))?;
        self.frames += 1;
        Ok(())
    }

    /// Frames written so far.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Writes the trailer and flushes; returns the number of frames.
    ///
    /// # Errors
    /// Encoding and I/O errors naming the file.
    pub fn finish(self) -> Result<usize, EvalError> {
        let path = self.path;
        let w = self.encoder.into_inner().map_err(|e| encoding(&path, e))?;
        w.commit()?;
        Ok(self.frames)
    }
}

/// A decoded GIF: size, per-frame delays (hundredths of a second) and RGBA pixels, for tests and checks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Decoded {
    /// Logical screen width, pixels.
    pub width: usize,
    /// Logical screen height, pixels.
    pub height: usize,
    /// Each frame's delay.
    pub delays: Vec<u16>,
    /// Each frame's RGBA pixels.
    pub frames: Vec<Vec<u8>>,
}

/// Reads a GIF back.
///
/// # Errors
/// [`EvalError::Io`] / [`EvalError::Format`] naming the file.
pub fn decode(path: &Path) -> Result<Decoded, EvalError> {
    let file = File::open(path).map_err(|source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |e: gif::DecodingError| EvalError::Format {
        path: path.to_path_buf(),
        reason: format!("GIF: {e}"),
    };
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts.read_info(std::io::BufReader::new(file)).map_err(bad)?;
    let (width, height) = (usize::from(d.width()), usize::from(d.height()));
    let (mut delays, mut frames) = (Vec::new(), Vec::new());
    while let Some(f) = d.read_next_frame().map_err(bad)? {
        delays.push(f.delay);
        frames.push(f.buffer.to_vec());
    }
    Ok(Decoded {
        width,
        height,
        delays,
        frames,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("probeact-video-{}-{name}", std::process::id()))
    }

    fn gradient(w: usize, h: usize, t: u8) -> RgbImage {
        let mut data = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                data.extend([(x * 255 / w) as u8, (y * 255 / h) as u8, t]);
            }
        }
        RgbImage {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn frames_decode_back_with_their_size_count_delay_and_colours() {
        let p = tmp("roundtrip.gif");
        let mut g = GifWriter::create(&p, 40, 30, 5, DEFAULT_QUANT_SPEED).unwrap();
        let imgs: Vec<_> = (0..3).map(|k| gradient(40, 30, 80 * k as u8)).collect();
        for i in &imgs {
            g.push(i).unwrap();
        }
        assert_eq!(g.finish().unwrap(), 3);
        let d = decode(&p).unwrap();
        let _ = std::fs::remove_file(&p);
        assert_eq!(
            (d.width, d.height, d.delays.clone()),
            (40, 30, vec![5, 5, 5])
        );
        assert_eq!(d.frames.len(), 3);
        // Mean absolute error per channel value between an image and a decoded frame.
        let err = |img: &RgbImage, f: &[u8]| {
            img.data
                .chunks(3)
                .zip(f.chunks(4))
                .map(|(a, b)| (0..3).map(|c| f64::from(a[c].abs_diff(b[c]))).sum::<f64>())
                .sum::<f64>()
                / (img.data.len() as f64)
        };
        for (k, (img, f)) in imgs.iter().zip(&d.frames).enumerate() {
            assert_eq!(f.len(), 40 * 30 * 4);
            // Quantised to 256 colours (a smooth 1200-colour gradient: ~9 levels per value) — far closer to its
            // own image than to the next one (blue differs by 80).
            let own = err(img, f);
            assert!(own < 12.0, "frame {k}: mean abs error {own}");
            let other = err(&imgs[(k + 1) % 3], f);
            assert!(other > own + 15.0, "frame {k}: {own} vs {other}");
        }
    }

    #[test]
    fn bad_sizes_speeds_and_frames_are_errors() {
        let p = tmp("bad.gif");
        assert!(GifWriter::create(&p, 0, 10, 5, 10).is_err());
        assert!(GifWriter::create(&p, 70_000, 10, 5, 10).is_err());
        assert!(GifWriter::create(&p, 10, 10, 0, 10).is_err());
        assert!(GifWriter::create(&p, 10, 10, 5, 31).is_err());
        let mut g = GifWriter::create(&p, 10, 10, 5, 10).unwrap();
        assert!(matches!(
            g.push(&gradient(10, 9, 0)),
            Err(EvalError::Shape { .. })
        ));
        let mut short = gradient(10, 10, 0);
        short.data.pop();
        assert!(g.push(&short).is_err());
        assert_eq!(g.frames(), 0);
        drop(g);
        let _ = std::fs::remove_file(&p);
        // A folder that cannot be created (below a regular file).
        let blocker =
            std::env::temp_dir().join(format!("probeact-gif-blocker-{}", std::process::id()));
        std::fs::write(&blocker, "x").unwrap();
        let missing = blocker.join("x.gif");
        assert!(matches!(
            GifWriter::create(&missing, 10, 10, 5, 10),
            Err(EvalError::Io { .. })
        ));
        assert!(decode(&missing).is_err());
    }
}
