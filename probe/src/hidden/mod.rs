//! Hidden states (one layer's token grid) and the four poolings of §4.4.

use serde::{Deserialize, Serialize};

use crate::error::{check_finite, ProbeError};

/// Where one camera's patch tokens sit in the sequence: `rows × cols` consecutive tokens, row-major.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageTokens {
    /// Index of the first patch token.
    pub start: usize,
    /// Patch rows (16 for OpenVLA-OFT's 224² images).
    pub rows: usize,
    /// Patch columns.
    pub cols: usize,
}

impl ImageTokens {
    /// Number of tokens of this image (saturating: a layout whose product overflows is rejected by
    /// [`HiddenState::new`]).
    pub fn len(&self) -> usize {
        self.rows.saturating_mul(self.cols)
    }

    /// Whether the image has no tokens.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The layout metadata a pooling needs.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct TokenLayout {
    /// Image-token blocks, one per camera; index 0 is the front (third-person) camera the paper pools.
    pub images: Vec<ImageTokens>,
    /// First language token and how many there are (the post-image instruction tokens).
    pub language: Option<(usize, usize)>,
}

/// One layer's activations for one forward pass: `tokens × dim`, row-major, with its layout.
#[derive(Debug, Clone, PartialEq)]
pub struct HiddenState {
    tokens: usize,
    dim: usize,
    data: Vec<f32>,
    layout: TokenLayout,
    layer: Option<u32>,
}

impl HiddenState {
    /// Builds a hidden state, checking that `data` is `tokens × dim`, finite, and that the layout's ranges fit
    /// (sizes from a server reply or a file whose products overflow `usize` are errors, not panics).
    pub fn new(
        tokens: usize,
        dim: usize,
        data: Vec<f32>,
        layout: TokenLayout,
    ) -> Result<Self, ProbeError> {
        let want = tokens.checked_mul(dim).ok_or_else(|| {
            ProbeError::shape(
                "hidden state",
                format!("{tokens}×{dim} values"),
                "a size that overflows usize",
            )
        })?;
        if data.len() != want {
            return Err(ProbeError::shape(
                "hidden state",
                format!("{tokens}×{dim}"),
                data.len(),
            ));
        }
        if tokens == 0 || dim == 0 {
            return Err(ProbeError::shape(
                "hidden state",
                "at least 1×1",
                format!("{tokens}×{dim}"),
            ));
        }
        check_finite("hidden state", &data)?;
        let fits = |start: usize, len: Option<usize>| {
            len.and_then(|l| start.checked_add(l))
                .is_some_and(|end| end <= tokens)
        };
        for (i, img) in layout.images.iter().enumerate() {
            if !fits(img.start, img.rows.checked_mul(img.cols)) {
                return Err(ProbeError::shape(
                    format!("layout.images[{i}]"),
                    format!("tokens within 0..{tokens}"),
                    format!("start {} + {}×{}", img.start, img.rows, img.cols),
                ));
            }
        }
        if let Some((start, len)) = layout.language {
            if !fits(start, Some(len)) {
                return Err(ProbeError::shape(
                    "layout.language",
                    format!("tokens within 0..{tokens}"),
                    format!("start {start} + {len}"),
                ));
            }
        }
        Ok(Self {
            tokens,
            dim,
            data,
            layout,
            layer: None,
        })
    }

    /// Records which layer this came from (metadata only).
    pub fn with_layer(mut self, layer: u32) -> Self {
        self.layer = Some(layer);
        self
    }

    /// Number of tokens.
    pub fn tokens(&self) -> usize {
        self.tokens
    }

    /// Width of each token.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The row-major `tokens × dim` values.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// The layout.
    pub fn layout(&self) -> &TokenLayout {
        &self.layout
    }

    /// The layer, when known.
    pub fn layer(&self) -> Option<u32> {
        self.layer
    }

    fn token(&self, t: usize) -> &[f32] {
        &self.data[t * self.dim..(t + 1) * self.dim]
    }

    fn mean_of(&self, indices: impl Iterator<Item = usize>, out: &mut [f32]) {
        // Accumulate in f64: 256 tokens of 4096-d activations lose bits in f32 sums.
        let mut acc = vec![0.0f64; self.dim];
        let mut n = 0usize;
        for t in indices {
            for (a, v) in acc.iter_mut().zip(self.token(t)) {
                *a += f64::from(*v);
            }
            n += 1;
        }
        let inv = 1.0 / n.max(1) as f64;
        for (o, a) in out.iter_mut().zip(acc) {
            *o = (a * inv) as f32;
        }
    }
}

/// How a token grid becomes one feature vector (§4.4, Table 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Pooling {
    /// Front-camera patch tokens averaged into a `grid × grid` layout (adaptive bins, as
    /// `adaptive_avg_pool2d`), concatenated cell by cell, row-major: `grid² · dim` features. The paper's
    /// default is `grid = 4` (16×16 → 4×4, 16 · 4096 = 65,536 features).
    ImgSpatial {
        /// Cells per side.
        grid: usize,
    },
    /// The mean of all front-camera patch tokens: `dim` features.
    ImgMean,
    /// The activation of the sequence's final token: `dim` features.
    LastToken,
    /// The mean of the post-image language tokens: `dim` features.
    LangMean,
}

impl Default for Pooling {
    /// The paper's choice: `ImgSpatial { grid: 4 }`.
    fn default() -> Self {
        Pooling::ImgSpatial { grid: 4 }
    }
}

impl std::fmt::Display for Pooling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Pooling::ImgSpatial { grid } => write!(f, "img-spatial-{grid}x{grid}"),
            Pooling::ImgMean => f.write_str("img-mean"),
            Pooling::LastToken => f.write_str("last"),
            Pooling::LangMean => f.write_str("lang-mean"),
        }
    }
}

impl Pooling {
    /// Length of the pooled vector for tokens of width `dim` (saturating: a grid that large fits no hidden
    /// state, and [`Pooling::pool`] rejects it).
    pub fn output_dim(&self, dim: usize) -> usize {
        match self {
            Pooling::ImgSpatial { grid } => grid.saturating_mul(*grid).saturating_mul(dim),
            _ => dim,
        }
    }

    /// Pools `h` into a new vector of [`Pooling::output_dim`] values.
    pub fn pool(&self, h: &HiddenState) -> Result<Vec<f32>, ProbeError> {
        // The grid is checked against the layout before the output is allocated (a grid from a corrupt
        // file would otherwise ask for an impossible allocation).
        if let Pooling::ImgSpatial { grid } = *self {
            self.spatial_image(h, grid)?;
        }
        let mut out = vec![0.0; self.output_dim(h.dim)];
        self.pool_into(h, &mut out)?;
        Ok(out)
    }

    fn layout_err(&self, reason: &str) -> ProbeError {
        ProbeError::Layout {
            pooling: self.to_string(),
            reason: reason.to_string(),
        }
    }

    /// The front camera's tokens, which a `grid × grid` pooling must fit.
    fn spatial_image<'h>(
        &self,
        h: &'h HiddenState,
        grid: usize,
    ) -> Result<&'h ImageTokens, ProbeError> {
        let img = h
            .layout
            .images
            .first()
            .ok_or_else(|| self.layout_err("no image tokens"))?;
        if grid == 0 || grid > img.rows || grid > img.cols {
            return Err(self.layout_err(&format!(
                "grid {grid} must be in 1..={} for a {}×{} patch grid",
                img.rows.min(img.cols),
                img.rows,
                img.cols
            )));
        }
        Ok(img)
    }

    /// Pools `h` into `out`, which must hold [`Pooling::output_dim`] values.
    pub fn pool_into(&self, h: &HiddenState, out: &mut [f32]) -> Result<(), ProbeError> {
        let want = self.output_dim(h.dim);
        if out.len() != want {
            return Err(ProbeError::shape(format!("{self} output"), want, out.len()));
        }
        let layout_err = |reason: &str| self.layout_err(reason);
        match *self {
            Pooling::ImgSpatial { grid } => {
                let img = self.spatial_image(h, grid)?;
                for (cell, chunk) in out.chunks_mut(h.dim).enumerate() {
                    let (gr, gc) = (cell / grid, cell % grid);
                    let (r0, r1) = bin(gr, grid, img.rows);
                    let (c0, c1) = bin(gc, grid, img.cols);
                    let idx =
                        (r0..r1).flat_map(|r| (c0..c1).map(move |c| img.start + r * img.cols + c));
                    h.mean_of(idx, chunk);
                }
            }
            Pooling::ImgMean => {
                let img = h
                    .layout
                    .images
                    .first()
                    .ok_or_else(|| layout_err("no image tokens"))?;
                if img.is_empty() {
                    return Err(layout_err("front camera has no tokens"));
                }
                h.mean_of(img.start..img.start + img.len(), out);
            }
            Pooling::LastToken => out.copy_from_slice(h.token(h.tokens - 1)),
            Pooling::LangMean => match h.layout.language {
                Some((start, len)) if len > 0 => h.mean_of(start..start + len, out),
                _ => return Err(layout_err("no language tokens")),
            },
        }
        Ok(())
    }
}

/// The half-open bin `[floor(i·n/g), ceil((i+1)·n/g))`, as `adaptive_avg_pool2d` cuts it.
fn bin(i: usize, g: usize, n: usize) -> (usize, usize) {
    ((i * n) / g, ((i + 1) * n).div_ceil(g))
}

#[cfg(test)]
mod tests;
