//! The frames: render the agentview camera, draw the chain's state on it, encode.

use std::time::{Duration, Instant};

use probeact_sim_libero::{Env, Orientation, RgbImage};

use super::animation::GifWriter;
use super::camera::Pinhole;
use super::overlay::{self, Marks};
use super::{CAMERA, STEP_CS};
use crate::benchmark::StepView;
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
pub(super) struct LastStep {
    pub(super) record: StepRecord,
    pub(super) truth: Vec<[f64; 3]>,
    pub(super) ee: [f64; 3],
}

/// The frame pipeline of one episode (the observer's state).
pub(super) struct Film {
    pub(super) cameras: probeact_sim_libero::Cameras,
    pub(super) size: usize,
    pub(super) orientation: Orientation,
    pub(super) gif: GifWriter,
    pub(super) every: usize,
    pub(super) last_event: Option<(usize, String)>,
    pub(super) last: Option<LastStep>,
    pub(super) error: Option<EvalError>,
    pub(super) render: Duration,
    pub(super) draw: Duration,
    pub(super) encode: Duration,
}

impl Film {
    /// Renders, draws and encodes one frame of the current scene. (`Env::render` draws both policy cameras,
    /// the hand camera unused here: sim-libero has no public one-camera render.)
    pub(super) fn frame(
        &mut self,
        env: &mut Env,
        step: usize,
        marks: &Marks<'_>,
        end: Option<&str>,
        delay: u16,
    ) -> Result<(), EvalError> {
        let t = Instant::now();
        let shot = env.render(&mut self.cameras)?.agentview;
        let shot = env
            .perturbation()
            .agentview_image(shot, self.gif.frames() as u64)?;
        self.render += t.elapsed();
        let t = Instant::now();
        let cam = Pinhole::of_camera(env.data(), CAMERA, self.size, self.size, self.orientation)?;
        let lines = overlay::strip_lines(step, marks.record, self.last_event.clone(), end);
        let img = compose(&shot, &cam, marks, &lines);
        self.draw += t.elapsed();
        let t = Instant::now();
        self.gif.push_delayed(&img, delay)?;
        self.encode += t.elapsed();
        Ok(())
    }

    /// The observer of `run_arm_observed`: every step updates the strip's state, every k-th is filmed.
    pub(super) fn observe(&mut self, env: &mut Env, v: &StepView<'_>) {
        let Some(record) = v.record else {
            return;
        };
        if let Some(e) = &record.event {
            self.last_event = Some((v.step, overlay::variant_name(e)));
        }
        let truth: Vec<[f64; 3]> = v.truth.iter().map(|p| [p.x, p.y, p.z]).collect();
        let ee: [f64; 3] = v.ee.into();
        self.last = Some(LastStep {
            record: record.clone(),
            truth: truth.clone(),
            ee,
        });
        if self.error.is_some() || !v.step.is_multiple_of(self.every) {
            return;
        }
        let marks = Marks {
            record,
            truth: &truth,
            ee: Some(ee),
        };
        let delay = STEP_CS.saturating_mul(u16::try_from(self.every).unwrap_or(u16::MAX));
        if let Err(e) = self.frame(env, v.step, &marks, None, delay) {
            self.error = Some(e);
        }
    }
}
