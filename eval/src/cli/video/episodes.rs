//! `eval --videos DIR`: an MP4 of every episode and arm, or of the failures only, filmed by the same
//! [`Film`] as `probeact video` while `eval` runs the episode (its own camera, so the policy sees nothing
//! else). Rendering is the cost (a 256² frame per control step; BENCHMARKS.md), paid for every episode even
//! when only failures are kept: whether an episode fails is known at its end.

use std::path::{Path, PathBuf};

use probeact_sim_libero::{Env, Orientation, Preset};

use super::film::Film;
use super::sink::{Format, Sink};
use super::{overlay, STEP_CS};
use crate::benchmark::{Arm, EpisodeRecord};
use crate::error::EvalError;

/// Which episodes' videos `eval --videos` keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Keep {
    /// Episodes that failed or errored.
    Failures,
    /// Every episode.
    All,
}

/// Image size of `eval`'s videos, pixels (square; the strip comes below).
pub const SIZE: usize = 256;

/// Where and which episode videos go.
#[derive(Debug, Clone)]
pub struct EpisodeVideos {
    /// The folder (`ep<id>-<arm>.mp4` inside).
    pub dir: PathBuf,
    /// Which are kept.
    pub keep: Keep,
    /// The render preset (the run's own).
    pub preset: Preset,
}

impl EpisodeVideos {
    /// The video of episode `id`'s `arm` in `dir`.
    #[must_use]
    pub fn path(dir: &Path, id: usize, arm: Arm) -> PathBuf {
        dir.join(format!("ep{id}-{}.{}", arm.name(), Format::Mp4.extension()))
    }

    /// Starts filming an episode of `env` (call [`Film::observe`] on every step, then [`finish`](Self::finish)).
    ///
    /// # Errors
    /// As [`Film::new`] and the MP4 writer's set-up.
    pub fn film(&self, env: &Env, id: usize, arm: Arm) -> Result<Film, EvalError> {
        let strip = overlay::strip_height(overlay::font_scale(SIZE));
        let sink = Sink::create(
            Format::Mp4,
            &Self::path(&self.dir, id, arm),
            SIZE,
            SIZE + strip,
            STEP_CS,
            1,
        )?;
        Film::new(env, SIZE, Orientation::Upright, self.preset, 1, sink)
    }

    /// Ends the film with the outcome frame and writes it if [`keep`](Self::keep) wants this episode;
    /// returns the file written.
    ///
    /// # Errors
    /// The film's first error, encoding and I/O errors naming the file.
    pub fn finish(
        &self,
        mut film: Film,
        env: &mut Env,
        record: &EpisodeRecord,
    ) -> Result<Option<PathBuf>, EvalError> {
        let wanted = match self.keep {
            Keep::All => true,
            Keep::Failures => !record.success || record.error.is_some(),
        };
        if !wanted {
            return Ok(None);
        }
        film.end(env, record)?;
        film.into_sink().finish()?;
        Ok(Some(Self::path(&self.dir, record.id, record.arm)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn videos_are_named_by_episode_and_arm() {
        let p = EpisodeVideos::path(Path::new("v"), 12, Arm::Probeact);
        assert_eq!(p, Path::new("v/ep12-probeact.mp4"));
        let p = EpisodeVideos::path(Path::new("v"), 3, Arm::Baseline);
        assert_eq!(p, Path::new("v/ep3-baseline.mp4"));
    }
}
