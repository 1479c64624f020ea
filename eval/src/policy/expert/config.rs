//! The expert's options, its deliberate faults and its phases.

use super::grasp::GraspConfig;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A deliberate failure, for testing failure detection and recovery.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ExpertFault {
    /// Every planned grasp point is shifted by this vector (world frame, metres): a miss or a poor grasp.
    GraspOffset(Vector3<f64>),
    /// The gripper opens mid-carry, once `at` (0…1) of the horizontal carry distance is covered; the expert
    /// then stops (no retry).
    PrematureRelease {
        /// Fraction of the carry distance after which the object is let go.
        at: f64,
    },
    /// A model of the paper's premise (the chain issue's positive control): a policy that sees the object
    /// yet is drawn to a memorised spot, and goes for what it sees once it cannot get there. See
    /// [`MemoryTrap`].
    MemoryTrap(MemoryTrap),
}

/// The memory-trap fault. At each pick the expert aims at a *memorised point*: a point at the true grasp
/// point's height, at a horizontal distance from the *object* (its position) drawn uniformly from
/// [`min_offset`, `max_offset`] in a uniformly drawn direction ([`MemoryTrap::point`]), fixed in the world for
/// the rest of the episode (a memorised spot does not follow the object). Every
/// attempt goes there, closes on nothing and re-plans there again, until it cannot make progress: when the
/// hand has come no nearer to its approach or descent waypoint by [`progress_tol`] for [`stall_actions`]
/// actions in a row while still more than 1.5 cm from it (a barrier, or anything else in the way), the expert
/// falls back to the object it sees and plans the true grasp for the rest of that pick.
///
/// Attempts are the expert's own ([`ExpertConfig::max_attempts`], 3 by default, `--expert-max-attempts` on
/// the command line): the ones spent at the memorised point count, so with 3 and a chain that makes a zone
/// after the second failure at one spot, one attempt is left for the object.
///
/// The draw is a function of [`seed`], the pick's index and the object's initial position (to the
/// millimetre), so both arms of a paired episode meet the same trap, and different scenes different ones.
///
/// [`min_offset`]: MemoryTrap::min_offset
/// [`max_offset`]: MemoryTrap::max_offset
/// [`progress_tol`]: MemoryTrap::progress_tol
/// [`stall_actions`]: MemoryTrap::stall_actions
/// [`seed`]: MemoryTrap::seed
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MemoryTrap {
    /// Seed of the draw (default 0).
    pub seed: u64,
    /// Least horizontal distance of the memorised point from the object, metres (default 0.06).
    pub min_offset: f64,
    /// Largest such distance, metres (default 0.15).
    pub max_offset: f64,
    /// Actions without progress after which the expert gives up on the memorised point (default 10: half a
    /// second at 20 Hz; an unobstructed approach gains more than a centimetre per action).
    pub stall_actions: usize,
    /// Progress, metres, that resets the stall count (default 0.003).
    pub progress_tol: f64,
}

impl Default for MemoryTrap {
    fn default() -> Self {
        Self {
            seed: 0,
            min_offset: 0.06,
            max_offset: 0.15,
            stall_actions: 10,
            progress_tol: 0.003,
        }
    }
}

impl MemoryTrap {
    /// Checks the ranges: offsets finite with 0 ≤ min ≤ max, at least one stall action, a positive tolerance.
    pub fn validate(&self) -> Result<(), String> {
        let ok = self.min_offset.is_finite()
            && self.max_offset.is_finite()
            && 0.0 <= self.min_offset
            && self.min_offset <= self.max_offset;
        if !ok {
            return Err(format!(
                "offsets must satisfy 0 <= min_offset <= max_offset, got {} and {}",
                self.min_offset, self.max_offset
            ));
        }
        if self.stall_actions == 0 {
            return Err("stall_actions must be at least 1".into());
        }
        if !(self.progress_tol > 0.0 && self.progress_tol.is_finite()) {
            return Err(format!(
                "progress_tol must be > 0, got {}",
                self.progress_tol
            ));
        }
        Ok(())
    }

    /// The memorised point for pick `pick` of an object first seen at `object` whose true grasp point is
    /// `grasp`: the object's position moved horizontally by [`MemoryTrap::offset`], at the grasp point's height.
    ///
    /// Measured from the object, not from the grasp point (control v3, 2026-12-21), as the chain issue
    /// specifies: a bowl is grasped at its rim, ~5 cm from its centre, so under v2 a point 6 cm from the grasp
    /// point could lie over the bowl itself (`results/positive-control-2026-12-20/RUN.md`, runs l and n).
    #[must_use]
    pub fn point(
        &self,
        pick: usize,
        object: &nalgebra::Point3<f64>,
        grasp: &nalgebra::Point3<f64>,
    ) -> nalgebra::Point3<f64> {
        let o = self.offset(pick, object);
        nalgebra::Point3::new(object.x + o.x, object.y + o.y, grasp.z)
    }

    /// The horizontal offset of the memorised point from an object first seen at `object`, for pick `pick`.
    pub fn offset(&self, pick: usize, object: &nalgebra::Point3<f64>) -> Vector3<f64> {
        use rand::{Rng, SeedableRng};
        let mm = |v: f64| (v * 1000.0).round() as i64 as u64;
        let mut h = probeact_sim_libero::perturb::rng::splitmix64(self.seed);
        for v in [pick as u64, mm(object.x), mm(object.y), mm(object.z)] {
            h = probeact_sim_libero::perturb::rng::splitmix64(h ^ v);
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(h);
        let r = rng.random_range(self.min_offset..=self.max_offset);
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        Vector3::new(r * a.cos(), r * a.sin(), 0.0)
    }
}

/// Expert options (metres, actions).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ExpertConfig {
    /// Grasp geometry.
    pub grasp: GraspConfig,
    /// Height of the pre-grasp point above the grasp (default 0.08: the fingertips, 1 cm below the grip site,
    /// then clear a bowl's rim, itself 1.5 cm above a rim grasp, by 5.5 cm).
    pub approach_height: f64,
    /// Margin between the held object's bottom and anything under its carry path (default 0.04).
    pub carry_clearance: f64,
    /// Height of the object's bottom above the target surface when it is let go (default 0.01).
    pub release_gap: f64,
    /// Least actions spent closing; then closing ends when the fingers stop, or after twice as many (default 8: a
    /// full stroke of the command takes 8).
    pub close_steps: usize,
    /// Least actions spent opening, as [`ExpertConfig::close_steps`] (default 6: the object is free well before
    /// the stroke ends).
    pub open_steps: usize,
    /// Position tolerance of a waypoint (default 0.008).
    pub pos_tol: f64,
    /// Position tolerance at the grasp point (default 0.004).
    pub fine_tol: f64,
    /// Wrist yaw tolerance before descending, radians (default 0.05).
    pub yaw_tol: f64,
    /// Largest action component near objects (descend, lower; default 0.5 = 2.5 cm goal steps).
    pub slow: f64,
    /// Grasp attempts per object (default 3).
    pub max_attempts: usize,
    /// Actions after which a phase that has not converged moves on anyway (default 40).
    pub phase_timeout: usize,
    /// Height of the retreat above the release point (default 0.08).
    pub retreat_height: f64,
    /// A deliberate failure (default none).
    pub fault: Option<ExpertFault>,
}

impl Default for ExpertConfig {
    fn default() -> Self {
        Self {
            grasp: GraspConfig::default(),
            approach_height: 0.08,
            carry_clearance: 0.04,
            release_gap: 0.01,
            close_steps: 8,
            open_steps: 6,
            pos_tol: 0.008,
            fine_tol: 0.004,
            yaw_tol: 0.05,
            slow: 0.5,
            max_attempts: 3,
            phase_timeout: 40,
            retreat_height: 0.08,
            fault: None,
        }
    }
}

/// Where in a skill the expert is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Choose the grasp.
    Plan,
    /// To the pre-grasp point, turning the wrist.
    Approach,
    /// Down to the grasp point.
    Descend,
    /// Fingers closing.
    Close,
    /// Straight up to the carry height; in a fixture skill, pulling, pushing or turning while holding on.
    Lift,
    /// Horizontally until the object is over the target.
    Carry,
    /// Down until the object is just above the target surface.
    Lower,
    /// Fingers opening.
    Release,
    /// Up and away.
    Retreat,
    /// After a failed grasp or a drop: open and rise, then plan again.
    Recover,
    /// Nothing left to do.
    Done,
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn memory_trap_offsets_are_horizontal_in_range_and_fixed_by_seed_pick_and_scene() {
        let t = MemoryTrap::default();
        let at = Point3::new(0.1, -0.05, 0.9);
        let mut seen = Vec::new();
        for seed in 0..200 {
            let trap = MemoryTrap { seed, ..t };
            let o = trap.offset(0, &at);
            assert_eq!(o.z, 0.0);
            let r = o.norm();
            assert!((0.06..=0.15).contains(&r), "seed {seed}: {r} m");
            assert_eq!(o, trap.offset(0, &at), "the same draw for the same episode");
            assert_ne!(o, trap.offset(1, &at), "another pick, another point");
            assert_ne!(
                o,
                trap.offset(0, &Point3::new(0.1, -0.04, 0.9)),
                "another scene"
            );
            seen.push(o.y.atan2(o.x));
        }
        // Directions cover the circle: every quadrant is drawn.
        for q in 0..4 {
            let lo = -std::f64::consts::PI + f64::from(q) * std::f64::consts::FRAC_PI_2;
            assert!(seen
                .iter()
                .any(|a| (lo..lo + std::f64::consts::FRAC_PI_2).contains(a)));
        }
    }

    /// Regression (control v2): the point was the grasp point moved 6–15 cm, so with a bowl's rim grasp
    /// 5 cm from its centre an offset back across the bowl left the point 1 cm from the bowl's centre.
    #[test]
    fn regression_the_memorised_point_keeps_its_distance_from_the_object_not_the_grasp_point() {
        let object = Point3::new(0.10, -0.14, 1.06);
        for seed in 0..500 {
            let trap = MemoryTrap {
                seed,
                ..MemoryTrap::default()
            };
            let o = trap.offset(0, &object);
            // The rim grasp on the side the offset points away from: the worst case of the old rule.
            let grasp = object - o.normalize() * 0.05 + Vector3::z() * 0.05;
            let p = trap.point(0, &object, &grasp);
            let d = (p.xy() - object.xy()).norm();
            assert!(
                (0.06 - 1e-12..=0.15 + 1e-12).contains(&d),
                "seed {seed}: {d} m"
            );
            assert!((p.z - grasp.z).abs() < 1e-15, "at the grasp point's height");
            let old = (grasp + o).xy();
            assert!(
                (old - object.xy()).norm() < 0.10 + 1e-9,
                "the old rule's point was within 1-10 cm"
            );
        }
    }

    #[test]
    fn memory_trap_validation_names_the_bad_value() {
        let bad = MemoryTrap {
            min_offset: 0.2,
            max_offset: 0.1,
            ..MemoryTrap::default()
        };
        assert!(bad.validate().unwrap_err().contains("min_offset"));
        let bad = MemoryTrap {
            stall_actions: 0,
            ..MemoryTrap::default()
        };
        assert!(bad.validate().unwrap_err().contains("stall_actions"));
        assert!(MemoryTrap::default().validate().is_ok());
    }
}
