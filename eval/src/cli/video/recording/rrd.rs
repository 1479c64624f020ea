//! The rerun recording itself (the `rerun` feature): a [`RecordingStream`] saving to an `.rrd` file, and
//! [`Recording`], the observer that logs one arm of an episode into it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use probeact_sim_libero::controller::POS_SCALE;
use probeact_sim_libero::{CameraConfig, Cameras, Env, Orientation, Preset, RgbImage};
use re_sdk::{RecordingStream, RecordingStreamBuilder};
use re_types::archetypes::{
    Arrows3D, Clear, Ellipsoids3D, Image, Points3D, Scalars, TextLog, ViewCoordinates,
};
use re_types::components::TextLogLevel;

use super::super::overlay::{self, Rgb};
use super::super::step::{shoot, Shown};
use super::TIMELINE;
use crate::benchmark::truth::Interests;
use crate::benchmark::{EpisodeRecord, StepView};
use crate::error::EvalError;

/// The application id the viewer groups our recordings under.
pub const APP: &str = "probeact";

/// A recording stream that writes `path` (created or truncated), named `name` in the viewer. The stream
/// is on whatever `RERUN` says in the environment: the file was asked for.
///
/// # Errors
/// [`EvalError::Recording`] when the file cannot be created.
pub fn open(path: &Path, name: &str) -> Result<RecordingStream, EvalError> {
    RecordingStreamBuilder::new(APP)
        .recording_name(name)
        .enabled(true)
        .save(path)
        .map_err(|e| recording_error(path, &e))
}

/// Writes everything logged to the file and closes it (drop every clone of the stream first).
///
/// # Errors
/// [`EvalError::Recording`] when the sink could not flush.
pub fn close(stream: RecordingStream, path: &Path) -> Result<(), EvalError> {
    stream
        .flush_blocking()
        .map_err(|e| recording_error(path, &e))?;
    drop(stream);
    Ok(())
}

fn recording_error(path: &Path, e: &dyn std::fmt::Display) -> EvalError {
    EvalError::Recording {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// The colour of a mark, as the video draws it.
fn rgb(c: Rgb) -> re_types::components::Color {
    re_types::components::Color::from_rgb(c[0], c[1], c[2])
}

fn f32s(p: &[f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

/// One arm of an episode, logged step by step into a [`RecordingStream`] under `root` (entity paths below).
///
/// | entity | archetype | what |
/// |---|---|---|
/// | `world/ee` | Points3D | the end effector the chain saw |
/// | `world/tracks/<id>` | Points3D | each live track, labelled with its id (yellow: the grasp target) |
/// | `world/detections` | Points3D | this step's detections, labelled with the probe's confidence |
/// | `world/true/<object>` | Points3D | the simulator's true objects of interest |
/// | `world/zones` | Ellipsoids3D | the CBF zones in force, spheres of their safety radius |
/// | `world/action/vla`, `world/action/filtered` | Arrows3D | the translation before and after the filter, from the end effector, metres commanded (action × 0.05 m) |
/// | `plot/correction` | Scalars | ‖a_cbf − a‖ |
/// | `text/phase`, `text/events` | TextLog | the state machine's phase when it changes; events, zones, flushes, faults, the outcome |
/// | `camera/agentview`, `camera/wrist` | Image | the two cameras (their own renderer: the policy's are untouched) |
///
/// Everything is on the `step` sequence timeline; the colours are the video's.
pub struct Recording {
    stream: RecordingStream,
    root: String,
    path: PathBuf,
    cameras: Cameras,
    every: usize,
    names: Vec<String>,
    live_tracks: BTreeSet<u64>,
    phase: Option<String>,
    shots: u64,
    error: Option<EvalError>,
    /// Time spent rendering the cameras.
    pub render: Duration,
    /// Time spent logging (serialising, handing to the file's writer thread).
    pub log: Duration,
}

impl std::fmt::Debug for Recording {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recording")
            .field("root", &self.root)
            .field("path", &self.path)
            .field("shots", &self.shots)
            .finish_non_exhaustive()
    }
}

impl Recording {
    /// Logs `env`'s episode into `stream` (writing `path`) under `root` (`""`, or `"baseline/"` when two
    /// arms share a file), the cameras at `size`² every `every`-th step.
    ///
    /// # Errors
    /// As `Env::cameras`; [`EvalError::Recording`] when the static scene cannot be logged.
    pub fn new(
        stream: RecordingStream,
        root: &str,
        path: &Path,
        env: &Env,
        size: usize,
        preset: Preset,
        every: usize,
    ) -> Result<Self, EvalError> {
        let cameras = env.cameras(CameraConfig {
            size: u32::try_from(size).unwrap_or(u32::MAX),
            orientation: Orientation::Upright,
            preset,
        })?;
        let r = Self {
            stream,
            root: root.to_string(),
            path: path.to_path_buf(),
            cameras,
            every: every.max(1),
            names: Interests::of(env).names(),
            live_tracks: BTreeSet::new(),
            phase: None,
            shots: 0,
            error: None,
            render: Duration::ZERO,
            log: Duration::ZERO,
        };
        let world = format!("{}world", r.root);
        r.stream
            .log_static(world, &ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(|e| recording_error(path, &e))?;
        Ok(r)
    }

    fn entity(&self, path: &str) -> String {
        format!("{}{path}", self.root)
    }

    fn log<AS: re_sdk::AsComponents + ?Sized>(
        &self,
        path: &str,
        what: &AS,
    ) -> Result<(), EvalError> {
        self.stream
            .log(self.entity(path), what)
            .map_err(|e| recording_error(&self.path, &e))
    }

    fn text(&self, path: &str, text: String, level: &str) -> Result<(), EvalError> {
        self.log(
            path,
            &TextLog::new(text).with_level(TextLogLevel::from(level)),
        )
    }

    /// The observer of `run_arm_observed`: logs the step's state; the cameras every `every`-th step.
    pub fn observe(&mut self, env: &mut Env, v: &StepView<'_>) {
        if self.error.is_some() {
            return;
        }
        let Some(shown) = Shown::of(v) else {
            return;
        };
        self.stream.set_time_sequence(TIMELINE, v.step as i64);
        let t = Instant::now();
        let logged = self.step(&shown);
        self.log += t.elapsed();
        let shot = if v.step.is_multiple_of(self.every) {
            self.cameras(env)
        } else {
            Ok(())
        };
        if let Err(e) = logged.and(shot) {
            self.error = Some(e);
        }
    }

    /// The world and the text of one step.
    fn step(&mut self, s: &Shown<'_>) -> Result<(), EvalError> {
        let r = s.record;
        self.log(
            "world/ee",
            &Points3D::new([f32s(&s.ee)])
                .with_radii([0.012])
                .with_colors([rgb(overlay::EE)]),
        )?;
        let live: BTreeSet<u64> = r.tracks.iter().map(|t| t.id).collect();
        for gone in self.live_tracks.difference(&live) {
            self.log(&format!("world/tracks/{gone}"), &Clear::flat())?;
        }
        for t in &r.tracks {
            let target = r.target == Some(t.id);
            let colour = match (target, t.seen) {
                (true, _) => overlay::TARGET,
                (false, true) => overlay::TRACK_SEEN,
                (false, false) => overlay::TRACK_COASTING,
            };
            let label = if target {
                format!("{} target", t.id)
            } else {
                t.id.to_string()
            };
            self.log(
                &format!("world/tracks/{}", t.id),
                &Points3D::new([f32s(&t.position)])
                    .with_radii([0.015])
                    .with_colors([rgb(colour)])
                    .with_labels([label]),
            )?;
        }
        self.live_tracks = live;
        let mut detections = Points3D::new(r.detections.iter().map(f32s))
            .with_radii([0.008])
            .with_colors([rgb(overlay::DETECTION)]);
        if r.confidences.len() == r.detections.len() && !r.confidences.is_empty() {
            detections = detections.with_labels(r.confidences.iter().map(|c| format!("{c:.2}")));
        }
        self.log("world/detections", &detections)?;
        for (k, p) in s.truth.iter().enumerate() {
            let name = match self.names.get(k) {
                Some(n) if self.names.len() == s.truth.len() => n.clone(),
                _ => format!("object{k}"),
            };
            self.log(
                &format!("world/true/{name}"),
                &Points3D::new([f32s(p)])
                    .with_radii([0.01])
                    .with_colors([rgb(overlay::TRUTH)])
                    .with_labels([name.clone()]),
            )?;
        }
        self.log(
            "world/zones",
            &Ellipsoids3D::from_centers_and_radii(
                r.zones.iter().map(|z| f32s(&z.center.into())),
                r.zones.iter().map(|z| z.radius as f32),
            )
            .with_colors([rgb(overlay::ZONE)])
            .with_labels(
                r.zones
                    .iter()
                    .map(|z| format!("zone r {:.1} cm", z.radius * 100.0)),
            ),
        )?;
        let metres = |a: &[f64; 3]| f32s(&a.map(|x| x * POS_SCALE));
        for (path, a, colour) in [
            ("world/action/vla", &s.proposed, overlay::TRACK_COASTING),
            ("world/action/filtered", &s.sent, overlay::TARGET),
        ] {
            self.log(
                path,
                &Arrows3D::from_vectors([metres(a)])
                    .with_origins([f32s(&s.ee)])
                    .with_colors([rgb(colour)]),
            )?;
        }
        self.log("plot/correction", &Scalars::single(r.correction))?;
        let phase = overlay::variant_name(&r.phase);
        if self.phase.as_deref() != Some(phase.as_str()) {
            self.text("text/phase", phase.clone(), TextLogLevel::INFO)?;
            self.phase = Some(phase);
        }
        if let Some(e) = &r.event {
            let level = if e.failure_location().is_some() {
                TextLogLevel::WARN
            } else {
                TextLogLevel::INFO
            };
            let detail = serde_json::to_string(e).unwrap_or_default();
            self.text(
                "text/events",
                format!("{} {detail}", overlay::variant_name(e)),
                level,
            )?;
        }
        match r.zone_added {
            Some(true) => self.text("text/events", "ZONE ADDED".into(), TextLogLevel::WARN)?,
            Some(false) => self.text("text/events", "PUSH-BACK".into(), TextLogLevel::WARN)?,
            None => {}
        }
        if r.flushed {
            self.text("text/events", "FLUSHED".into(), TextLogLevel::INFO)?;
        }
        if let Some(f) = &r.error {
            self.text(
                "text/events",
                format!("FAULT {:?}: {}", f.stage, f.message),
                TextLogLevel::ERROR,
            )?;
        }
        Ok(())
    }

    /// Renders and logs both cameras.
    fn cameras(&mut self, env: &mut Env) -> Result<(), EvalError> {
        let t = Instant::now();
        let shot = shoot(env, &mut self.cameras, self.shots)?;
        self.shots += 1;
        self.render += t.elapsed();
        let t = Instant::now();
        let image = |img: RgbImage| {
            let size = [img.width, img.height].map(|n| u32::try_from(n).unwrap_or(u32::MAX));
            Image::from_rgb24(img.data, size)
        };
        self.log("camera/agentview", &image(shot.agentview))?;
        self.log("camera/wrist", &image(shot.eye_in_hand))?;
        self.log += t.elapsed();
        Ok(())
    }

    /// After the episode: the final state's cameras and the outcome, one step after the last action.
    ///
    /// # Errors
    /// The first error a step met, or the final step's.
    pub fn end(&mut self, env: &mut Env, record: &EpisodeRecord) -> Result<(), EvalError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.stream
            .set_time_sequence(TIMELINE, i64::try_from(record.steps).unwrap_or(i64::MAX));
        self.cameras(env)?;
        let (outcome, level) = match (&record.error, record.success) {
            (Some(e), _) => (format!("ERROR {e}"), TextLogLevel::ERROR),
            (None, true) => ("SUCCESS".to_string(), TextLogLevel::INFO),
            (None, false) => ("FAIL".to_string(), TextLogLevel::WARN),
        };
        self.text(
            "text/events",
            format!(
                "END {outcome} after {} steps, {} zones",
                record.steps, record.intervention.zones_added
            ),
            level,
        )
    }

    /// The stream (to close once every arm logged into it has ended).
    #[must_use]
    pub fn into_stream(self) -> RecordingStream {
        self.stream
    }
}
