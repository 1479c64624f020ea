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
