//! Rerun recordings (`.rrd`) of episodes: `probeact video --rerun FILE` and `probeact eval --rerun DIR`.
//! Every step's end effector, tracks, detections, true objects, zones, actions before and after the filter,
//! phase, events and both camera images on a `step` timeline ([`Recording`] lists the entities), read from
//! the same per-step view as the video's frames ([`Shown`](super::step::Shown)). Open one with
//! `rerun FILE` (`pip install rerun-sdk`).
//!
//! Behind the `rerun` feature, off by default (re_sdk adds 195 crates to the build): a binary built
//! without it keeps the `--rerun` flags and answers them with [`unavailable`], before anything runs.
//!
//! `eval --rerun DIR` writes `DIR/ep<id>-<arm>.rrd`, of the failures only or of every episode
//! (`--rerun-of`, as `--videos-of`); each file is written as `<name>.partial` while its episode runs and
//! renamed when kept, so a file of that name is always a whole recording.

use std::path::{Path, PathBuf};

use probeact_sim_libero::{Env, Preset};

use super::episodes::Keep;
use crate::benchmark::{Arm, EpisodeRecord};
use crate::error::EvalError;

#[cfg(feature = "rerun")]
mod rrd;
#[cfg(feature = "rerun")]
pub use rrd::{close, open, Recording, APP};

/// The timeline every step is logged on.
pub const TIMELINE: &str = "step";

/// The image size of `eval --rerun`'s cameras, pixels (square; as `eval --videos`).
pub const SIZE: usize = super::episodes::SIZE;

/// The error for `--rerun` (named `field`) in a binary built without the `rerun` feature.
#[must_use]
pub fn unavailable(field: &str) -> EvalError {
    EvalError::Config {
        field: field.into(),
        reason: "this probeact was built without the `rerun` feature; rebuild with \
                 `cargo build --release -p probeact-eval --features rerun`"
            .into(),
    }
}

/// Where and which episode recordings go.
#[derive(Debug, Clone)]
pub struct EpisodeRecordings {
    /// The folder (`ep<id>-<arm>.rrd` inside).
    pub dir: PathBuf,
    /// Which are kept.
    pub keep: Keep,
    /// The render preset (the run's own).
    pub preset: Preset,
}

/// One episode's recording under way: the observer and the file it will become.
#[derive(Debug)]
pub struct EpisodeRecording {
    #[cfg(feature = "rerun")]
    recording: Recording,
    #[cfg(not(feature = "rerun"))]
    never: std::convert::Infallible,
    partial: PathBuf,
}

impl EpisodeRecordings {
    /// The recording of episode `id`'s `arm` in `dir`.
    #[must_use]
    pub fn path(dir: &Path, id: usize, arm: Arm) -> PathBuf {
        dir.join(format!("ep{id}-{}.rrd", arm.name()))
    }

    /// Starts recording an episode of `env` into `<path>.partial` (call [`EpisodeRecording::observe`] on
    /// every step, then [`finish`](Self::finish)).
    ///
    /// # Errors
    /// [`unavailable`] without the `rerun` feature; the file's and the cameras' errors.
    pub fn start(&self, env: &Env, id: usize, arm: Arm) -> Result<EpisodeRecording, EvalError> {
        let mut partial = Self::path(&self.dir, id, arm).into_os_string();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        #[cfg(feature = "rerun")]
        {
            let stream = open(&partial, &format!("episode {id} {}", arm.name()))?;
            let recording = Recording::new(stream, "", &partial, env, SIZE, self.preset, 1)?;
            Ok(EpisodeRecording { recording, partial })
        }
        #[cfg(not(feature = "rerun"))]
        {
            let _ = (env, partial);
            Err(unavailable("--rerun"))
        }
    }

    /// Ends the recording with the final state and the outcome; keeps the file (renamed from `.partial`)
    /// if [`keep`](Self::keep) wants this episode, else removes it. Returns the file kept.
    ///
    /// # Errors
    /// The recording's first error, flushing and I/O errors naming the file.
    pub fn finish(
        &self,
        run: EpisodeRecording,
        env: &mut Env,
        record: &EpisodeRecord,
    ) -> Result<Option<PathBuf>, EvalError> {
        let wanted = match self.keep {
            Keep::All => true,
            Keep::Failures => !record.success || record.error.is_some(),
        };
        let path = Self::path(&self.dir, record.id, record.arm);
        let io = |source| EvalError::Io {
            path: run.partial.clone(),
            source,
        };
        #[cfg(feature = "rerun")]
        {
            let mut recording = run.recording;
            let ended = if wanted {
                recording.end(env, record)
            } else {
                Ok(())
            };
            let closed = close(recording.into_stream(), &run.partial);
            if !wanted || ended.is_err() || closed.is_err() {
                std::fs::remove_file(&run.partial).map_err(io)?;
                return ended.and(closed).map(|()| None);
            }
            std::fs::rename(&run.partial, &path).map_err(io)?;
            Ok(Some(path))
        }
        #[cfg(not(feature = "rerun"))]
        {
            let _ = (env, wanted, path, io);
            match run.never {}
        }
    }
}

impl EpisodeRecording {
    /// The observer of `run_arm_observed`.
    pub fn observe(&mut self, env: &mut Env, v: &crate::benchmark::StepView<'_>) {
        #[cfg(feature = "rerun")]
        self.recording.observe(env, v);
        #[cfg(not(feature = "rerun"))]
        {
            let _ = (env, v);
            match self.never {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recordings_are_named_by_episode_and_arm() {
        let p = EpisodeRecordings::path(Path::new("r"), 12, Arm::Probeact);
        assert_eq!(p, Path::new("r/ep12-probeact.rrd"));
    }

    #[test]
    fn without_the_feature_the_error_says_how_to_build_it() {
        let e = unavailable("--rerun").to_string();
        assert!(
            e.contains("--rerun") && e.contains("--features rerun"),
            "{e}"
        );
    }
}
