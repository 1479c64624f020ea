//! Sensor noise on the third-person image, LIBERO-plus's ImageNet-C variants
//! (`libero/libero/envs/env_wrapper.py`: `motion_blur`, `gaussian_blur`, `zoom_blur`, `fog`, `glass_blur`, with
//! its 10-severity tables copied below), in Rust on [`RgbImage`]s.
//!
//! Faithful to the Python except where noted: Gaussian filtering is scipy's (`truncate 4`, `mode nearest`,
//! spatial axes only) as skimage calls it, in its arithmetic order ([`gaussian`]); motion blur is ImageMagick's `MotionBlurImage` kernel (one-sided
//! Gaussian of width `2·radius + 1` along the angle, edge pixels repeated) computed directly rather than through
//! a PNG round trip; zoom blur generalises `clipped_zoom` to non-square images (crop `ceil(n/z)` per axis, linear
//! zoom with scipy's corner-aligned grid, centre trim, in float32 as LIBERO-plus computes it); fog's plasma map is `max(256, next power of two)` wide so
//! images above 256 px also work; float → u8 truncates as `astype(np.uint8)` does (motion blur rounds, as
//! ImageMagick does). LIBERO-plus draws from numpy's global RNG on every frame; here each frame's randomness comes
//! from `(seed, frame)`, so an episode replays bit for bit.

use super::noise_fog::{fog, glass_blur};
use super::rng;
use crate::error::{Result, SimError};
use crate::render::RgbImage;
use serde::{Deserialize, Serialize};

/// The five corruptions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseKind {
    /// ImageMagick motion blur at a random angle in ±45°.
    MotionBlur,
    /// Gaussian blur, σ = severity pixels.
    GaussianBlur,
    /// Average of centre zooms up to 1.11 … 1.56.
    ZoomBlur,
    /// Additive plasma-fractal fog.
    Fog,
    /// Blur, local pixel shuffling, blur.
    GlassBlur,
}

impl NoiseKind {
    /// All five, in LIBERO-plus's order (its noise ids 1–10, 11–20, … 41–50).
    pub const ALL: [NoiseKind; 5] = [
        NoiseKind::MotionBlur,
        NoiseKind::GaussianBlur,
        NoiseKind::ZoomBlur,
        NoiseKind::Fog,
        NoiseKind::GlassBlur,
    ];
}

/// A sensor-noise perturbation: kind, severity 1…10, seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorNoise {
    /// Which corruption.
    pub kind: NoiseKind,
    /// 1 (mild) … 10 (strong).
    pub severity: u8,
    /// Seed of the per-frame randomness.
    pub seed: u64,
}

/// `(radius, sigma)` of the motion blur per severity.
const MOTION: [(f64, f64); 10] = [
    (5.0, 2.0),
    (8.0, 3.0),
    (10.0, 4.0),
    (12.0, 5.0),
    (15.0, 6.0),
    (18.0, 8.0),
    (20.0, 10.0),
    (25.0, 12.0),
    (30.0, 15.0),
    (35.0, 20.0),
];
/// `np.arange(1, stop, step)` of the zoom blur per severity.
const ZOOM: [(f64, f64); 10] = [
    (1.11, 0.01),
    (1.16, 0.01),
    (1.21, 0.02),
    (1.26, 0.02),
    (1.31, 0.03),
    (1.36, 0.01),
    (1.41, 0.01),
    (1.46, 0.02),
    (1.51, 0.02),
    (1.56, 0.03),
];

impl SensorNoise {
    /// The corrupted copy of `img` for frame `frame` of an episode.
    pub fn apply(&self, img: &RgbImage, frame: u64) -> Result<RgbImage> {
        if !(1..=10).contains(&self.severity) {
            return Err(SimError::Config {
                field: "sensor_noise.severity",
                message: format!("{} is not in 1..=10", self.severity),
            });
        }
        let (w, h) = (img.width, img.height);
        if img.data.len() != w * h * 3 || w == 0 || h == 0 {
            return Err(SimError::Config {
                field: "sensor_noise.image",
                message: format!("{} bytes for a {w}×{h} RGB image", img.data.len()),
            });
        }
        let s = usize::from(self.severity - 1);
        let mut r = rng::stream(self.seed, 0x0015_E000 ^ frame.wrapping_mul(0x9E37_79B9));
        let x: Vec<f64> = img.data.iter().map(|&v| f64::from(v) / 255.0).collect();
        let data = match self.kind {
            NoiseKind::MotionBlur => {
                let (radius, sigma) = MOTION[s];
                let angle = rng::uniform(&mut r, -45.0, 45.0);
                motion_blur(&img.data, w, h, radius, sigma, angle)
            }
            NoiseKind::GaussianBlur => to_u8(&gaussian(&x, w, h, (s + 1) as f64)),
            NoiseKind::ZoomBlur => zoom_blur(&img.data, w, h, ZOOM[s]),
            NoiseKind::Fog => to_u8(&fog(&x, w, h, s, &mut r)),
            NoiseKind::GlassBlur => to_u8(&glass_blur(&x, w, h, s, &mut r)),
        };
        Ok(RgbImage {
            width: w,
            height: h,
            data,
        })
    }
}

/// `np.clip(x, 0, 1) * 255` then `astype(np.uint8)` (truncation).
pub(crate) fn to_u8(x: &[f64]) -> Vec<u8> {
    x.iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0) as u8)
        .collect()
}

/// numpy's `sum` of a contiguous float64 array (`pairwise_sum` in `loops_utils.h`: a plain loop below 8
/// values, 8 accumulators up to 128, halves above), so a kernel normalises to the same bits.
pub(crate) fn numpy_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        return a.iter().fold(0.0, |s, v| s + v);
    }
    if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&a[..8]);
        let mut i = 8;
        while i < n - n % 8 {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for v in &a[i..] {
            res += v;
        }
        return res;
    }
    let n2 = n / 2;
    let n2 = n2 - n2 % 8;
    numpy_sum(&a[..n2]) + numpy_sum(&a[n2..])
}

/// scipy `gaussian_filter` over the two spatial axes of an interleaved RGB float image (`truncate = 4`,
/// `mode = 'nearest'`), as skimage's `gaussian(..., channel_axis=-1)` calls it, in scipy's arithmetic:
/// `_gaussian_kernel1d` (`exp(-0.5 / σ² · x²)` normalised by numpy's sum), rows (axis 0) first, then
/// columns, each output `x₀·w₀ + Σ_{j=r..1} (x₋ⱼ + xⱼ)·wⱼ` (`NI_Correlate1D`'s symmetric branch). Byte-exact
/// against LIBERO-plus's output except where numpy's SIMD `exp` is 1 ulp off the correctly rounded value
/// that libm (used here) gives (see `tests/liberoplus_parity.rs`).
pub(crate) fn gaussian(x: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    let radius = (4.0 * sigma + 0.5) as usize;
    let c = -0.5 / (sigma * sigma);
    let r = radius as isize;
    let phi: Vec<f64> = (-r..=r).map(|i| (c * (i * i) as f64).exp()).collect();
    let sum = numpy_sum(&phi);
    // k[j] = weight at offset j from the centre (symmetric).
    let k: Vec<f64> = phi[radius..].iter().map(|v| v / sum).collect();
    let pass = |src: &[f64], n: usize, at: &dyn Fn(usize, usize) -> usize, lines: usize| {
        let mut out = vec![0.0; src.len()];
        let clamp = |i: isize| i.clamp(0, n as isize - 1) as usize;
        for line in 0..lines {
            for c in 0..3 {
                for i in 0..n {
                    let v = |p: usize| src[at(line, p) * 3 + c];
                    let mut acc = v(i) * k[0];
                    for j in (1..=radius).rev() {
                        let j = j as isize;
                        acc +=
                            (v(clamp(i as isize - j)) + v(clamp(i as isize + j))) * k[j as usize];
                    }
                    out[at(line, i) * 3 + c] = acc;
                }
            }
        }
        out
    };
    // Axis 0: along y for each column x; then axis 1: along x for each row y.
    let tmp = pass(x, h, &|col, y| y * w + col, w);
    pass(&tmp, w, &|row, xx| row * w + xx, h)
}

/// ImageMagick `MotionBlurImage(radius, sigma, angle)` on u8 RGB (effect.c): kernel width `2·ceil(radius)+1`,
/// weights `exp(−i²/2σ²)` normalised, taps at `i·(cos a, sin a)` rounded, edge pixels repeated.
fn motion_blur(px: &[u8], w: usize, h: usize, radius: f64, sigma: f64, angle_deg: f64) -> Vec<u8> {
    let width = 2 * radius.ceil() as usize + 1;
    let k: Vec<f64> = (0..width)
        .map(|i| (-((i * i) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f64 = k.iter().sum();
    let (sa, ca) = angle_deg.to_radians().sin_cos();
    let taps: Vec<(isize, isize, f64)> = (0..width)
        .map(|i| {
            let i = i as f64;
            (
                (i * ca - 0.5).ceil() as isize,
                (i * sa - 0.5).ceil() as isize,
                k[i as usize] / sum,
            )
        })
        .collect();
    let mut out = vec![0u8; px.len()];
    for yy in 0..h {
        for xx in 0..w {
            for c in 0..3 {
                let mut acc = 0.0;
                for &(dx, dy, kv) in &taps {
                    let sx = (xx as isize + dx).clamp(0, w as isize - 1) as usize;
                    let sy = (yy as isize + dy).clamp(0, h as isize - 1) as usize;
                    acc += kv * f64::from(px[(sy * w + sx) * 3 + c]);
                }
                out[(yy * w + xx) * 3 + c] = acc.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    out
}

/// `(x + Σ_z clipped_zoom(x, z)) / (n + 1)` over `z` in `np.arange(1, stop, step)`, in float32 as
/// LIBERO-plus computes it (`x.astype(np.float32)`; scipy's `zoom` interpolates in double and stores float32;
/// the sum, the division and `· 255` stay float32).
fn zoom_blur(img: &[u8], w: usize, h: usize, (stop, step): (f64, f64)) -> Vec<u8> {
    // numpy's arange: length ceil((stop − start)/step); values start + i·(start + step − start).
    let n = ((stop - 1.0) / step).ceil() as usize;
    let delta = (1.0 + step) - 1.0;
    let x: Vec<f32> = img.iter().map(|&v| (f64::from(v) / 255.0) as f32).collect();
    let mut out = vec![0.0f32; x.len()];
    for i in 0..n {
        let z = 1.0 + i as f64 * delta;
        if z == 1.0 {
            // scipy returns the input for a zoom of 1 (and clipped_zoom then crops nothing).
            out.iter_mut().zip(&x).for_each(|(o, v)| *o += v);
            continue;
        }
        let ys = zoom_axis(h, z);
        let xs = zoom_axis(w, z);
        for (oy, &(y0, y1, ty)) in ys.iter().enumerate() {
            for (ox, &(x0, x1, tx)) in xs.iter().enumerate() {
                for c in 0..3 {
                    let at = |yy: usize, xx: usize| f64::from(x[(yy * w + xx) * 3 + c]);
                    let v = at(y0, x0) * (1.0 - ty) * (1.0 - tx)
                        + at(y0, x1) * (1.0 - ty) * tx
                        + at(y1, x0) * ty * (1.0 - tx)
                        + at(y1, x1) * ty * tx;
                    out[(oy * w + ox) * 3 + c] += v as f32;
                }
            }
        }
    }
    let div = (n + 1) as f32;
    x.iter()
        .zip(&out)
        .map(|(a, b)| (((a + b) / div).clamp(0.0, 1.0) * 255.0) as u8)
        .collect()
}

/// For each output index along an axis of length `len`: the two source indices and the weight of the second,
/// of `clipped_zoom` (centre crop `ceil(len/z)`, scipy `zoom(order=1)` to `round(crop·z)` with the coordinate
/// `j · ((crop − 1)/(out − 1))`, centre trim to `len`).
fn zoom_axis(len: usize, z: f64) -> Vec<(usize, usize, f64)> {
    let crop = ((len as f64 / z).ceil() as usize).clamp(1, len);
    let top = (len - crop) / 2;
    let zoomed = (round_half_even(crop as f64 * z) as usize).max(1);
    let ratio = if zoomed > 1 {
        (crop - 1) as f64 / (zoomed - 1) as f64
    } else {
        1.0
    };
    let trim = zoomed.saturating_sub(len) / 2;
    (0..len)
        .map(|o| {
            let j = (o + trim).min(zoomed - 1);
            let src = j as f64 * ratio;
            let i0 = (src.floor() as usize).min(crop - 1);
            let i1 = (i0 + 1).min(crop - 1);
            (top + i0, top + i1, src - i0 as f64)
        })
        .collect()
}

/// Python's `round` of a float to an integer (ties to even).
fn round_half_even(v: f64) -> f64 {
    let r = v.round();
    if (v - v.trunc()).abs() == 0.5 && r % 2.0 != 0.0 {
        r - v.signum()
    } else {
        r
    }
}

#[cfg(test)]
mod tests;
