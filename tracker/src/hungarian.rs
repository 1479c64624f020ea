//! [`HungarianTracker`]: online Hungarian matching over the time axis with a spatial gate (paper §3.2).

use nalgebra::Point3;

use crate::assignment::{to_micrometres, Assigner};
use crate::{Track, Tracker, TrackerConfig, TrackerError};

/// The paper's tracker. Each frame: match detections to live tracks by minimum total Euclidean displacement
/// within the gate ([`TrackerConfig::gate`]), spawn a fresh id for every unmatched detection, count a miss for
/// every unmatched track and drop tracks that missed more than [`TrackerConfig::max_misses`] frames.
///
/// Ids start at 0 and only increase within an episode: [`Tracker::clear_tracks`] (a new sub-task) forgets
/// the tracks but not the counter, so an id held before (say, in the state machine's blacklist) can never
/// name a different object after it; [`Tracker::reset`] (a new episode) restarts the counter at 0, so an
/// episode's ids are the same whatever ran before it.
/// Ids of detections spawned in the same frame are assigned in lexicographic order of their coordinates,
/// so they do not depend on the order of the detection slice either.
///
/// Non-finite detections (a NaN from a broken probe) are skipped by [`Tracker::update`] and counted in
/// [`HungarianTracker::skipped_detections`]; [`HungarianTracker::try_update`] rejects them instead.
#[derive(Debug, Clone)]
pub struct HungarianTracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u64,
    skipped: u64,
    assigner: Assigner,
    // Scratch, kept to avoid allocating per frame: finite detection indices, and which of them got matched.
    valid: Vec<usize>,
    taken: Vec<bool>,
    spawn: Vec<usize>,
}

impl HungarianTracker {
    /// A tracker with the given configuration.
    ///
    /// # Errors
    /// [`TrackerError::InvalidConfig`] if the configuration fails [`TrackerConfig::validate`].
    pub fn new(config: TrackerConfig) -> Result<Self, TrackerError> {
        config.validate()?;
        Ok(Self {
            config,
            tracks: Vec::new(),
            next_id: 0,
            skipped: 0,
            assigner: Assigner::default(),
            valid: Vec::new(),
            taken: Vec::new(),
            spawn: Vec::new(),
        })
    }

    /// The configuration in use.
    #[must_use]
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Non-finite detections skipped by [`Tracker::update`] since the last [`Tracker::reset`] (the episode).
    #[must_use]
    pub fn skipped_detections(&self) -> u64 {
        self.skipped
    }

    /// The id the next spawned track will get.
    #[must_use]
    pub fn next_id(&self) -> u64 {
        self.next_id
    }

    /// Like [`Tracker::update`], but a non-finite detection is an error and leaves the tracker unchanged.
    ///
    /// # Errors
    /// [`TrackerError::NonFiniteDetection`] naming the first detection with a NaN or infinite coordinate.
    pub fn try_update(&mut self, detections: &[Point3<f64>]) -> Result<&[Track], TrackerError> {
        if let Some((index, p)) = detections.iter().enumerate().find(|(_, p)| !is_finite(p)) {
            return Err(TrackerError::NonFiniteDetection {
                index,
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
        Ok(self.update(detections))
    }

    fn step(&mut self, detections: &[Point3<f64>]) {
        self.valid.clear();
        self.valid
            .extend((0..detections.len()).filter(|&i| is_finite(&detections[i])));
        self.skipped += (detections.len() - self.valid.len()) as u64;

        let config = self.config;
        let (tracks, valid) = (&self.tracks, &self.valid);
        let matches = self.assigner.assign(tracks.len(), valid.len(), |r, c| {
            let track = &tracks[r];
            let d = nalgebra::distance(&track.position, &detections[valid[c]]);
            (d <= config.gate_for(track.misses)).then(|| to_micrometres(d))
        });

        self.taken.clear();
        self.taken.resize(self.valid.len(), false);
        for (track, m) in self.tracks.iter_mut().zip(matches) {
            match *m {
                Some(c) => {
                    self.taken[c] = true;
                    let det = detections[self.valid[c]];
                    let s = config.smoothing;
                    track.position =
                        Point3::from(track.position.coords * s + det.coords * (1.0 - s));
                    track.hits = track.hits.saturating_add(1);
                    track.misses = 0;
                    track.detection = Some(self.valid[c]);
                }
                None => {
                    track.misses = track.misses.saturating_add(1);
                    track.detection = None;
                }
            }
        }
        self.tracks.retain(|t| t.misses <= config.max_misses);

        self.spawn.clear();
        self.spawn.extend(
            self.valid
                .iter()
                .zip(&self.taken)
                .filter(|(_, &t)| !t)
                .map(|(&i, _)| i),
        );
        // Coordinate order, not slice order, so first-frame ids are permutation invariant too.
        self.spawn.sort_by(|&a, &b| {
            let (p, q) = (&detections[a], &detections[b]);
            p.x.total_cmp(&q.x)
                .then(p.y.total_cmp(&q.y))
                .then(p.z.total_cmp(&q.z))
                .then(a.cmp(&b))
        });
        for &i in &self.spawn {
            self.tracks.push(Track {
                id: self.next_id,
                position: detections[i],
                hits: 1,
                misses: 0,
                detection: Some(i),
            });
            // 2^64 spawns are out of reach; saturating keeps this panic-free regardless.
            self.next_id = self.next_id.saturating_add(1);
        }
    }
}

impl Default for HungarianTracker {
    /// A tracker with [`TrackerConfig::default`], which always validates.
    fn default() -> Self {
        Self {
            config: TrackerConfig::default(),
            tracks: Vec::new(),
            next_id: 0,
            skipped: 0,
            assigner: Assigner::default(),
            valid: Vec::new(),
            taken: Vec::new(),
            spawn: Vec::new(),
        }
    }
}

impl Tracker for HungarianTracker {
    fn update(&mut self, detections: &[Point3<f64>]) -> &[Track] {
        self.step(detections);
        &self.tracks
    }

    fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    fn clear_tracks(&mut self) {
        // The id counter survives on purpose: ids are never reused within an episode (see the type's docs).
        self.tracks.clear();
    }

    fn reset(&mut self) {
        self.tracks.clear();
        self.next_id = 0;
        self.skipped = 0;
    }
}

fn is_finite(p: &Point3<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.z.is_finite()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    fn ids(tracks: &[Track]) -> Vec<u64> {
        tracks.iter().map(|t| t.id).collect()
    }

    #[test]
    fn spawns_matches_and_drops_after_max_misses() {
        let mut t = HungarianTracker::default();
        let a = p(0.0, 0.0, 0.9);
        let b = p(0.2, 0.0, 0.9);
        assert_eq!(ids(t.update(&[a, b])), vec![0, 1]);
        // b vanishes: it coasts for max_misses = 3 frames at its last position, then is dropped.
        for miss in 1..=3 {
            let tr = t.update(&[a]);
            assert_eq!(ids(tr), vec![0, 1]);
            assert_eq!(
                (tr[1].misses, tr[1].detection, tr[1].position),
                (miss, None, b)
            );
        }
        assert_eq!(ids(t.update(&[a])), vec![0]);
        assert_eq!(t.tracks()[0].hits, 5);
    }

    #[test]
    fn dropout_of_two_frames_keeps_the_id_even_while_carried_at_full_speed() {
        // 0.05 m per frame (OSC maximum); after 2 missed frames the object is 0.15 m away, inside 3 × gate.
        let mut t = HungarianTracker::default();
        t.update(&[p(0.0, 0.0, 1.0)]);
        t.update(&[]);
        t.update(&[]);
        let tr = t.update(&[p(0.15, 0.0, 1.0)]);
        assert_eq!((ids(tr), tr[0].misses), (vec![0], 0));
    }

    #[test]
    fn clear_tracks_forgets_tracks_but_never_reuses_ids() {
        let mut t = HungarianTracker::default();
        t.update(&[p(0.0, 0.0, 0.9), p(0.3, 0.0, 0.9)]);
        t.clear_tracks();
        assert!(t.tracks().is_empty());
        assert_eq!(ids(t.update(&[p(0.0, 0.0, 0.9)])), vec![2]);
    }

    /// Regression (issue 16): track ids carried over from the previous episode a worker ran, so a resumed
    /// episode recorded `target_id` 0 where the uninterrupted run recorded 2.
    #[test]
    fn regression_reset_restarts_ids_so_an_episode_does_not_depend_on_its_predecessor() {
        let frames = [
            vec![p(0.0, 0.0, 0.9), p(0.3, 0.0, 0.9)],
            vec![p(0.01, 0.0, 0.9)],
        ];
        let run = |t: &mut HungarianTracker| -> Vec<Vec<u64>> {
            t.reset();
            frames.iter().map(|f| ids(t.update(f))).collect()
        };
        let alone = run(&mut HungarianTracker::default());
        let mut t = HungarianTracker::default();
        t.update(&[p(1.0, 1.0, 1.0), p(2.0, 2.0, 2.0), p(3.0, 3.0, 3.0)]);
        assert_eq!(run(&mut t), alone);
    }

    #[test]
    fn non_finite_detections_are_skipped_by_update_and_rejected_by_try_update() {
        let mut t = HungarianTracker::default();
        let tr = t.update(&[
            p(f64::NAN, 0.0, 0.0),
            p(0.1, 0.2, 0.9),
            p(0.0, f64::INFINITY, 0.0),
        ]);
        assert_eq!((tr.len(), tr[0].detection), (1, Some(1)));
        assert_eq!(t.skipped_detections(), 2);
        let before = t.tracks().to_vec();
        let err = t
            .try_update(&[p(0.1, 0.2, 0.9), p(0.0, 0.0, f64::NAN)])
            .unwrap_err();
        assert!(
            matches!(err, TrackerError::NonFiniteDetection { index: 1, .. }),
            "{err}"
        );
        assert_eq!(t.tracks(), &before[..]);
    }

    #[test]
    fn smoothing_blends_matched_positions() {
        let config = TrackerConfig {
            smoothing: 0.5,
            ..Default::default()
        };
        let mut t = HungarianTracker::new(config).unwrap();
        t.update(&[p(0.0, 0.0, 0.0)]);
        let tr = t.update(&[p(0.02, 0.0, 0.0)]);
        assert!((tr[0].position.x - 0.01).abs() < 1e-12);
    }

    #[test]
    fn invalid_config_is_refused() {
        let bad = TrackerConfig {
            gate: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            HungarianTracker::new(bad),
            Err(TrackerError::InvalidConfig { field: "gate", .. })
        ));
    }

    #[test]
    fn boxed_tracker_delegates() {
        let mut t: Box<dyn Tracker> = Box::new(HungarianTracker::default());
        assert_eq!(t.update(&[p(0.0, 0.0, 0.0)]).len(), 1);
        t.reset();
        assert!(t.tracks().is_empty());
    }
}
