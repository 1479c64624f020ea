//! The frames: render the agentview camera, draw the chain's state on it, hand them to a [`Sink`]. The observer
//! of one episode ([`Film`]) is shared by `video` and `eval --videos`.

use std::time::{Duration, Instant};

use probeact_sim_libero::{CameraConfig, Env, Orientation, Preset, RgbImage};

use super::camera::Pinhole;
use super::overlay::{self, Marks};
use super::sink::Sink;
use super::step::{shoot, Shown};
use super::{CAMERA, HOLD_CS, STEP_CS};
use crate::benchmark::{EpisodeRecord, StepView};
use crate::error::EvalError;
use crate::intervention::StepRecord;

/// One frame: `scene` (the camera image) with the marks projected through `cam` and `lines` in a strip below.
#[must_use]
pub fn compose(scene: &RgbImage, cam: &Pinhole, marks: &Marks<'_>, lines: &[String]) -> RgbImage {
    let scale = overlay::font_scale(scene.width);
    let mut img = overlay::with_strip(scene, scale);
    overlay::draw_marks(&mut img, cam, marks);
    overlay::strip_text(&mut img, scene.height, scale, lines);
    img
}

/// The latest step, kept for the final frame (the observer does not know which step is the last).
struct LastStep {
    record: StepRecord,
    truth: Vec<[f64; 3]>,
    ee: [f64; 3],
}

/// The frame pipeline of one episode (the observer's state).
pub struct Film {
    cameras: probeact_sim_libero::Cameras,
    size: usize,
    orientation: Orientation,
    pub(super) sink: Sink,
    every: usize,
    last_event: Option<(usize, String)>,
    last: Option<LastStep>,
    pub(super) error: Option<EvalError>,
    pub(super) render: Duration,
    pub(super) draw: Duration,
    pub(super) encode: Duration,
}

impl std::fmt::Debug for Film {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Film")
            .field("size", &self.size)
            .field("frames", &self.sink.frames())
            .finish_non_exhaustive()
    }
}

impl Film {
    /// Films `env`'s agentview at `size`² (its own cameras: the policy's are untouched) into `sink`, every
    /// `every`-th control step.
    ///
    /// # Errors
    /// As `Env::cameras`.
    pub fn new(
        env: &Env,
        size: usize,
        orientation: Orientation,
        preset: Preset,
        every: usize,
        sink: Sink,
    ) -> Result<Self, EvalError> {
        let cameras = env.cameras(CameraConfig {
            size: u32::try_from(size).unwrap_or(u32::MAX),
            orientation,
            preset,
        })?;
        Ok(Self {
            cameras,
            size,
            orientation,
            sink,
            every: every.max(1),
            last_event: None,
            last: None,
            error: None,
            render: Duration::ZERO,
            draw: Duration::ZERO,
            encode: Duration::ZERO,
        })
    }

    /// After the episode: the final state with the outcome in the strip, held 2 s.
    ///
    /// # Errors
    /// The first error a frame met, or the last frame's.
    pub fn end(&mut self, env: &mut Env, record: &EpisodeRecord) -> Result<(), EvalError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if let Some(last) = self.last.take() {
            let outcome = match (&record.error, record.success) {
                (Some(_), _) => "ERROR",
                (None, true) => "SUCCESS",
                (None, false) => "FAIL",
            };
            let marks = Marks {
                record: &last.record,
                truth: &last.truth,
                ee: Some(last.ee),
            };
            self.frame(env, record.steps, &marks, Some(outcome), HOLD_CS)?;
        }
        Ok(())
    }

    /// The frames' destination, to finish or discard.
    #[must_use]
    pub fn into_sink(self) -> Sink {
        self.sink
    }

    /// Renders, draws and encodes one frame of the current scene. ([`shoot`] draws both policy cameras, the
    /// hand camera unused here: sim-libero has no public one-camera render.)
    fn frame(
        &mut self,
        env: &mut Env,
        step: usize,
        marks: &Marks<'_>,
        end: Option<&str>,
        delay: u16,
    ) -> Result<(), EvalError> {
        let t = Instant::now();
        let shot = shoot(env, &mut self.cameras, self.sink.frames() as u64)?.agentview;
        self.render += t.elapsed();
        let t = Instant::now();
        let cam = Pinhole::of_camera(env.data(), CAMERA, self.size, self.size, self.orientation)?;
        let lines = overlay::strip_lines(step, marks.record, self.last_event.clone(), end);
        let img = compose(&shot, &cam, marks, &lines);
        self.draw += t.elapsed();
        let t = Instant::now();
        self.sink.push(&img, delay)?;
        self.encode += t.elapsed();
        Ok(())
    }

    /// The observer of `run_arm_observed`: every step updates the strip's state, every k-th is filmed.
    pub fn observe(&mut self, env: &mut Env, v: &StepView<'_>) {
        let Some(shown) = Shown::of(v) else {
            return;
        };
        if let Some(e) = &shown.record.event {
            self.last_event = Some((v.step, overlay::variant_name(e)));
        }
        self.last = Some(LastStep {
            record: shown.record.clone(),
            truth: shown.truth.clone(),
            ee: shown.ee,
        });
        if self.error.is_some() || !v.step.is_multiple_of(self.every) {
            return;
        }
        let marks = shown.marks();
        let delay = STEP_CS.saturating_mul(u16::try_from(self.every).unwrap_or(u16::MAX));
        if let Err(e) = self.frame(env, v.step, &marks, None, delay) {
            self.error = Some(e);
        }
    }
}
