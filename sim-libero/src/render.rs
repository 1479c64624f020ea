//! Offscreen RGB cameras (agentview and the hand camera) through EGL, as robosuite renders them: default
//! `MjvOption` with geom group 0 (collision) hidden, the model's own visual settings, fixed cameras.

use crate::error::{Result, SimError};
use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;
use mujoco_rs::wrappers::mj_model::traits::ModelType;
use serde::{Deserialize, Serialize};

/// Image orientation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Orientation {
    /// What OpenVLA-OFT feeds its policy: robosuite's OpenGL-order image rotated 180°, i.e. the upright image
    /// mirrored left-right (default).
    #[default]
    OpenVlaOft,
    /// The upright image (row 0 at the top), as a person would look through the camera.
    Upright,
}

/// Visual quality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Preset {
    /// The model's own settings, as robosuite renders (4× MSAA): pixel-identical to robosuite on the same GL.
    #[default]
    Robosuite,
    /// No multisampling (`offsamples = 0`): faster on software GL, edges aliased; not robosuite's images.
    Fast,
}

/// Camera options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CameraConfig {
    /// Image width and height, pixels (default 256, OpenVLA-OFT's render size; at most 640×480 without
    /// enlarging the model's offscreen buffer).
    pub size: u32,
    /// Orientation of returned images (default OpenVLA-OFT's).
    pub orientation: Orientation,
    /// Visual quality (default robosuite's).
    pub preset: Preset,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            size: 256,
            orientation: Orientation::OpenVlaOft,
            preset: Preset::Robosuite,
        }
    }
}

/// An RGB image, row-major, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `height * width * 3` bytes.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// Mean absolute difference per channel value against `other` (same size), 0-255 scale.
    pub fn mean_abs_diff(&self, other: &RgbImage) -> Option<f64> {
        (self.width == other.width && self.height == other.height).then(|| {
            let s: u64 = self
                .data
                .iter()
                .zip(&other.data)
                .map(|(a, b)| u64::from(a.abs_diff(*b)))
                .sum();
            s as f64 / self.data.len().max(1) as f64
        })
    }

    /// Standard deviation of the values (0 for a blank image).
    pub fn std_dev(&self) -> f64 {
        let n = self.data.len().max(1) as f64;
        let mean = self.data.iter().map(|v| f64::from(*v)).sum::<f64>() / n;
        (self
            .data
            .iter()
            .map(|v| (f64::from(*v) - mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    }
}

/// The two policy cameras.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Images {
    /// `agentview`.
    pub agentview: RgbImage,
    /// `robot0_eye_in_hand`.
    pub eye_in_hand: RgbImage,
}

/// The two policy cameras, each with its own offscreen renderer and scene, bound to one model layout.
///
/// Rendering is split in two so that an observation can be taken without drawing it:
/// [`sync`](Cameras::sync) copies the current state into both scenes (`mjv_updateScene`: cheap, CPU), and
/// [`draw`](Cameras::draw) rasterises and reads back the synced scenes (the expensive part; on software GL
/// nearly all of a step's time). An image drawn later is byte-identical to one drawn at sync time, because the
/// scene holds everything the draw reads.
pub struct Cameras {
    agentview: MjRenderer,
    eye_in_hand: MjRenderer,
    config: CameraConfig,
    synced: bool,
}

fn render_err(e: impl std::fmt::Debug) -> SimError {
    SimError::Render {
        message: format!("{e:?}"),
    }
}

impl Cameras {
    /// The options these cameras were made with.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Creates the EGL contexts and the scenes for `model`.
    pub fn new(model: &MjModel, config: CameraConfig) -> Result<Self> {
        if config.size == 0 || config.size > 480 {
            return Err(SimError::Config {
                field: "size",
                message: format!(
                    "{} not in 1..=480 (the model's offscreen buffer is 640x480)",
                    config.size
                ),
            });
        }
        let camera = |name: &str| {
            model
                .name_to_id(MjtObjBase::mjOBJ_CAMERA, name)
                .ok_or_else(|| SimError::UnknownName {
                    kind: "camera",
                    name: name.into(),
                })
        };
        let (agentview, eye_in_hand) = (camera("agentview")?, camera("robot0_eye_in_hand")?);
        // The GL context takes its buffer settings from the model it is built from; the scene only needs the
        // same layout, so a copy with other visual settings can render the physics model's data.
        let mut render_model = model.clone();
        if config.preset == Preset::Fast {
            render_model.vis_mut().quality.offsamples = 0;
        }
        let mut opts = MjvOption::default();
        // robosuite hides collision geoms in its offscreen renders (environments/base.py).
        opts.geomgroup[0] = 0;
        let renderer = |cam: usize| {
            MjRenderer::builder()
                .width(config.size)
                .height(config.size)
                .rgb(true)
                .depth(false)
                .num_visual_user_geom(0)
                .opts(opts.clone())
                .camera(MjvCamera::new_fixed(cam))
                .build(&render_model)
                .map_err(render_err)
        };
        Ok(Self {
            agentview: renderer(agentview)?,
            eye_in_hand: renderer(eye_in_hand)?,
            config,
            synced: false,
        })
    }

    /// Renders both cameras for the current state of `data` ([`sync`](Self::sync) then [`draw`](Self::draw)).
    pub fn render<M: ModelType>(&mut self, data: &mut MjData<M>) -> Result<Images> {
        self.sync(data)?;
        self.draw()
    }

    /// Copies the current state of `data` into both cameras' scenes, to be drawn by [`draw`](Self::draw).
    pub fn sync<M: ModelType>(&mut self, data: &mut MjData<M>) -> Result<()> {
        self.agentview.sync_data(data).map_err(render_err)?;
        self.eye_in_hand.sync_data(data).map_err(render_err)?;
        self.synced = true;
        Ok(())
    }

    /// Draws both cameras' scenes as of the last [`sync`](Self::sync).
    ///
    /// # Errors
    /// [`SimError::Render`] before any sync, or when GL fails.
    pub fn draw(&mut self) -> Result<Images> {
        if !self.synced {
            return Err(SimError::Render {
                message: "draw before any sync: nothing to draw".into(),
            });
        }
        let (size, orientation) = (self.config.size as usize, self.config.orientation);
        Ok(Images {
            agentview: draw_one(&mut self.agentview, size, orientation)?,
            eye_in_hand: draw_one(&mut self.eye_in_hand, size, orientation)?,
        })
    }
}

fn draw_one(renderer: &mut MjRenderer, n: usize, orientation: Orientation) -> Result<RgbImage> {
    renderer.render().map_err(render_err)?;
    let px = renderer.rgb_flat().ok_or_else(|| SimError::Render {
        message: "RGB rendering is off".into(),
    })?;
    let mut data_out = px.to_vec();
    if orientation == Orientation::OpenVlaOft {
        // The renderer returns the upright image; OFT's 180°-rotated robosuite image is its mirror image.
        for row in data_out.chunks_exact_mut(n * 3) {
            let mut px: Vec<[u8; 3]> = row.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            px.reverse();
            for (dst, src) in row.chunks_exact_mut(3).zip(px) {
                dst.copy_from_slice(&src);
            }
        }
    }
    Ok(RgbImage {
        width: n,
        height: n,
        data: data_out,
    })
}

/// Writes an RGB image as PNG.
pub fn write_png(path: &std::path::Path, img: &RgbImage) -> Result<()> {
    use mujoco_rs::renderer::png;
    let io = |e: std::io::Error| SimError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut enc = png::Encoder::new(
        std::io::BufWriter::new(file),
        img.width as u32,
        img.height as u32,
    );
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(render_err)?;
    w.write_image_data(&img.data).map_err(render_err)
}

/// Reads an 8-bit RGB (or RGBA, alpha dropped) PNG.
pub fn read_png(path: &std::path::Path) -> Result<RgbImage> {
    use mujoco_rs::renderer::png;
    let file = std::fs::File::open(path).map_err(|e| SimError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(render_err)?;
    let mut buf = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader.next_frame(&mut buf).map_err(render_err)?;
    let (w, h) = (info.width as usize, info.height as usize);
    let data = match info.color_type {
        png::ColorType::Rgb => buf[..w * h * 3].to_vec(),
        png::ColorType::Rgba => buf[..w * h * 4]
            .chunks_exact(4)
            .flat_map(|c| [c[0], c[1], c[2]])
            .collect(),
        other => {
            return Err(SimError::Render {
                message: format!("{}: unsupported PNG colour type {other:?}", path.display()),
            })
        }
    };
    Ok(RgbImage {
        width: w,
        height: h,
        data,
    })
}
