//! [`Track`] and the [`Tracker`] trait.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

/// One object with a persistent identity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Identity, unique over the tracker's lifetime (never reused, not even after [`Tracker::reset`]).
    pub id: u64,
    /// Latest position estimate, metres (the matched detection, or its smoothed value; unchanged while
    /// coasting).
    pub position: Point3<f64>,
    /// Frames this track has been matched, counting the one that spawned it.
    pub hits: u32,
    /// Consecutive frames this track has gone unmatched (0 = seen this frame).
    pub misses: u32,
    /// Index, in this frame's detection slice, of the detection matched to this track; `None` while coasting.
    pub detection: Option<usize>,
}

impl Track {
    /// Whether this frame's detections included this object. A coasting track's position is stale; consumers
    /// that reason about motion (the state machine) should use only seen tracks.
    #[must_use]
    pub fn is_seen(&self) -> bool {
        self.misses == 0
    }
}

/// Gives permutation-invariant per-frame detections persistent identities (paper §3.2).
pub trait Tracker {
    /// Consumes one frame of detections and returns every live track, sorted by id: those matched this
    /// frame, those coasting through a dropout, and those spawned by unmatched detections.
    fn update(&mut self, detections: &[Point3<f64>]) -> &[Track];
    /// The tracks as of the last [`update`](Tracker::update), sorted by id.
    fn tracks(&self) -> &[Track];
    /// A new sub-task within the episode: forgets every track, but an id held before (say, in the state
    /// machine's blacklist of placed objects) never names another object after it.
    fn clear_tracks(&mut self);
    /// A new episode: forgets every track and restarts the ids, so an episode's ids do not depend on what
    /// ran before it.
    fn reset(&mut self);
}

impl<T: Tracker + ?Sized> Tracker for Box<T> {
    fn update(&mut self, detections: &[Point3<f64>]) -> &[Track] {
        (**self).update(detections)
    }

    fn tracks(&self) -> &[Track] {
        (**self).tracks()
    }

    fn clear_tracks(&mut self) {
        (**self).clear_tracks();
    }

    fn reset(&mut self) {
        (**self).reset();
    }
}
