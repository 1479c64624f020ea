//! [`FsmConfig`]: every threshold of §3.3, with its unit and why its default fits the Panda in LIBERO.

use serde::{Deserialize, Serialize};

use crate::FsmError;

/// Thresholds of the state machine. Distances are metres, counts are frames (one frame = one control step,
/// 50 ms at LIBERO's 20 Hz). The paper gives no values; each default below comes from the Panda gripper and
/// robosuite 1.4's OSC controller as LIBERO configures them:
/// - OSC: each action is clipped to `[-1, 1]` and scaled by 0.05 m, so the end-effector moves at most
///   ~0.05 m per frame;
/// - gripper: two slide joints of 0…0.04 m each, width `q = j1 − j2` from 0.08 m (open) to ≈ 0.001 m (the
///   fingertip pads, 8 mm thick boxes, meet at a joint sum of 1 mm), moving 0.01 m per frame (a full stroke
///   takes 8 actions);
/// - the thinnest thing LIBERO grasps is a bowl rim: the upper wall of `akita_black_bowl`'s collision
///   model (boxes at radius 0.047 m) is 2.6 mm thick, so a rim grasp holds `q` ≈ 0.0036 m (less whatever
///   the soft pads sink in).
///
/// They are sized against this noise, which the crate's tests inject (per axis, white, per frame):
/// probe object positions σ = 5 mm, end-effector σ = 0.5 mm, gripper width σ = 0.1 mm. Height tests use
/// window means, which divide the probe's σ by √window.
///
/// All defaults are to be re-checked on the tuning split (EXPERIMENT.md) against the simulator, which
/// measures the real closed-on-nothing and rim widths; the eval config can override every field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FsmConfig {
    /// ρ_enter, metres: end-effector to object distance at which Pre-grasp becomes Grasping.
    /// Default **0.10**: the probe reports an object's body origin, and a rim or handle grasp puts the grip
    /// site up to ~0.08 m from it for LIBERO's largest grasped objects (`akita_black_bowl` is ~0.1 m across
    /// and 0.05 m tall, `bigger_akita_black_bowl` ~0.14 m across); 0.02 more absorbs probe error. It also has to cover the few-centimetre offsets of a phantom grasp, or the
    /// machine never sees the failed grasp at all.
    pub rho_enter: f64,
    /// ρ_exit, metres: leaving Grasping without an event once the end-effector is this far from the target,
    /// and re-arming a failed target once backed away this far. Default **0.15**: ρ_enter plus a 0.05 m
    /// hysteresis (one full-speed OSC step), far above the noise, so hovering at the boundary cannot flicker.
    pub rho_exit: f64,
    /// Metres: before the fingers close, the target switches to another object only if that one is closer by
    /// this margin. Default **0.02**: four probe σ of the difference of two noisy distances, so noise cannot
    /// make the target flap, while an end-effector passing one object on its way to its neighbour (~0.1 m
    /// apart in LIBERO scenes) still ends up targeting the neighbour.
    pub retarget_margin: f64,
    /// ε_limit, metres: gripper width at or below which the fingers count as closed on nothing.
    /// Default **0.002**: 1 mm above the ≈ 0.001 m of pads meeting (squeezing the soft pads only lowers
    /// that) and 1.6 mm under the ≈ 0.0036 m of the thinnest grasp (the bowl rim), each ≥ 10 gripper-width σ.
    /// It is the tightest margin here: re-measure both widths in the simulator before trusting it.
    pub eps_limit: f64,
    /// Metres: the gripper counts as closing once its width is this far below the widest width seen since
    /// entering (or in the last `window` frames before). Default **0.005**: half of one frame of finger
    /// travel, so a closure is seen on its first frame unless the object is within 5 mm of the open width;
    /// 50 gripper-width σ, so noise never fakes one. Empty-grasp and grasp-confirmation tests wait for it:
    /// an end-effector that hovers and leaves with open fingers is not a grasp attempt.
    pub close_delta: f64,
    /// Metres: largest spread (max − min) of the gripper width over the window for it to count as stabilised
    /// (required for grasp confirmation). Default **0.002**: a fifth of a frame of finger travel, so a gripper
    /// still closing is not stable, while a blocked one is (assumed to wobble < 0.5 mm; to be checked).
    pub q_stable_tol: f64,
    /// τ_lift, metres: end-effector rise (window mean, above its lowest point since the fingers began to
    /// close) that counts as a lift. Default **0.03**: 0.6 of a full-speed OSC step and 60 end-effector σ,
    /// above the sub-centimetre vertical settling we expect of the arm while the fingers close (to be
    /// checked), and small next to the lift a transport needs to clear the other objects on the table.
    pub tau_lift: f64,
    /// τ_track, metres: object rise (window mean, above its pre-closure mean) that confirms it came along.
    /// Default **0.02**: two thirds of τ_lift, allowing a held object to slip or tilt a little; ≈ 6σ of the
    /// probe noise on the difference of two means.
    pub tau_track: f64,
    /// τ_noise, metres: an object that rose at most this much while the end-effector rose τ_lift did not
    /// come along (soft empty grasp). Default **0.01**: ≈ 3σ of the same difference, and low enough under
    /// τ_track that the two tests never both hold.
    pub tau_noise: f64,
    /// Rolling-window length, frames, for every mean and spread. Default **8** (0.4 s): one full gripper
    /// stroke, and it divides the probe's σ by √8 ≈ 2.8. Decisions wait until the window holds only frames
    /// since the fingers began to close, and at least half of them saw the target.
    pub window: usize,
    /// Metres: end-effector displacement across the window above which it counts as moving (for the
    /// mid-transport drop). Default **0.01**: 0.025 m/s, 3 % of full OSC speed; ≈ 14σ of the end-effector
    /// noise. A gripper that collapses while the arm stands still waits for the arm to move.
    pub tau_move: f64,
    /// ε_release, metres: the gripper has opened once `q > q_hold + ε_release` (q_hold: the width while
    /// holding). Default **0.005**: half a frame of finger travel and 50 gripper-width σ, above the small
    /// width change we expect as a held object slips or settles (assumed < 1 mm; to be checked).
    pub eps_release: f64,
    /// Metres per frame: growth of the end-effector to object distance that counts as a diverging retreat
    /// (`‖e_t − p‖ > ‖e_{t−1} − p‖ + tau_retreat`). Default **0.002**: ≈ 3σ of the end-effector noise on the
    /// difference, and 4 % of a full-speed step. The object position `p` (its mean over the newer half of
    /// the window) is the same on both sides, so probe noise cancels.
    pub tau_retreat: f64,
    /// Metres: horizontal (xy) distance between the object at rest and the placement target within which it
    /// counts as placed. Default **0.05**: LIBERO's own `On` predicate accepts 0.03 m of xy offset, plus
    /// 0.02 m for probe error on two positions. Vertical offset is not tested: the height of a resting
    /// object's origin above its support's origin is object-specific, and the machine knows no objects.
    pub place_tol: f64,
    /// Metres: the object is at rest when the means of the older and newer halves of the window differ by
    /// at most this. Default **0.02**: ≈ 3σ of probe noise on the difference of two 4-frame means, while an
    /// object still falling or carried moves well over 0.02 m in 0.2 s.
    pub stable_tol: f64,
    /// Metres: after Placed, tracks within this radius of the placed object's resting position are not
    /// grasp targets (the paper's blacklist, robust to the tracker reset that follows Placed and renumbers
    /// the object). Default **0.05**: the object's own position jitters < 0.02 m, and distinct LIBERO objects
    /// rest farther apart, except a support directly under the object (a plate), which is never the next pick.
    pub placed_exclusion_radius: f64,
    /// Metres; 0 turns it off. *Closing entry*, an addition to the paper's ρ_enter gate: when the fingers
    /// begin to close (the width falls `close_delta` below the widest of the window) with no eligible object
    /// within ρ_enter, Pre-grasp becomes Grasping on the nearest eligible object if it is within this radius,
    /// and that Grasping is left only beyond its entry distance plus the ρ_exit − ρ_enter hysteresis. A grasp
    /// closed on empty air beside a memorised spot, farther from the object than ρ_enter, is then judged by the
    /// same hard and soft tests (gripper and end-effector kinematics only) instead of going unseen. Default
    /// **0** (off, the paper's gate) until the tuning split says otherwise (`results/` of the chain issue).
    pub close_enter_radius: f64,
    /// After a failure the target is disarmed until the end-effector backs ρ_exit away from it (one failed
    /// grasp is reported once). With this set, it is re-armed as well once the fingers have reopened by
    /// 2 × `close_delta` from their narrowest since the failure: a reopen and a new closure are a new attempt,
    /// even at the same spot. Default **false** (the backing-away rule only).
    pub rearm_on_reopen: bool,
    /// With this set, the hand's lift (the τ_lift test of the soft empty grasp and of confirmation) counts
    /// from where it was when the fingers stopped closing, not from its lowest point since they began: while
    /// the width still falls by more than `q_stable_tol / 4` (0.5 mm, the wobble of a blocked gripper) per
    /// frame, the reference follows the hand. A hand that rises while its fingers are still closing is not yet
    /// lifting anything. In the chain issue's positive control (run c, oracle perception), 8 of the ProbeAct
    /// arm's 9 false soft reports were rescue grasps; in the four false reports traced (episodes 4, 82, 118 and
    /// 127) the hand rose 2.5–2.8 cm while the fingers were still closing (regression test
    /// `regression_rise_while_closing`). Default **false** (the lowest point since closing began): on the same
    /// control it also removed most true soft reports and rescued 4 fewer (run k).
    pub lift_from_closed: bool,
    /// With this set, a soft empty grasp is reported only while the grip has not settled: over the newer half
    /// of the window the gripper width still spreads by more than `q_stable_tol` (the fingers still closing
    /// or slipping). Fingers that have stopped at a steady width above ε_limit are holding something, and
    /// with a probe whose height estimate lags a lifted object that "the object stayed" was the commonest
    /// false report: on the chain issue's tuning split (the shipped BcPolicy and probe, 80 traced baseline
    /// episodes; `results/detector-tuning-2026-12-21/`) the probe's soft reports were mostly grasps, and
    /// with the objects' true positions in its place almost none were. A gripper-internal signal only
    /// (§3.3's spirit); it changes nothing of the hard test or of confirmation. Default **false** (the
    /// paper's test).
    pub soft_requires_unsettled_grip: bool,
}

impl Default for FsmConfig {
    fn default() -> Self {
        Self {
            rho_enter: 0.10,
            rho_exit: 0.15,
            retarget_margin: 0.02,
            eps_limit: 0.002,
            close_delta: 0.005,
            q_stable_tol: 0.002,
            tau_lift: 0.03,
            tau_track: 0.02,
            tau_noise: 0.01,
            window: 8,
            tau_move: 0.01,
            eps_release: 0.005,
            tau_retreat: 0.002,
            place_tol: 0.05,
            stable_tol: 0.02,
            placed_exclusion_radius: 0.05,
            close_enter_radius: 0.0,
            rearm_on_reopen: false,
            lift_from_closed: false,
            soft_requires_unsettled_grip: false,
        }
    }
}

impl FsmConfig {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`FsmError::InvalidConfig`] naming the first bad field: every length must be finite and positive
    /// (`eps_limit`, `retarget_margin` and `placed_exclusion_radius` may be 0), `rho_exit ≥ rho_enter`,
    /// `tau_noise < tau_track` (else an object could be both still and lifted), and `2 ≤ window ≤ 1024`.
    pub fn validate(&self) -> Result<(), FsmError> {
        let positive = [
            ("rho_enter", self.rho_enter),
            ("rho_exit", self.rho_exit),
            ("close_delta", self.close_delta),
            ("q_stable_tol", self.q_stable_tol),
            ("tau_lift", self.tau_lift),
            ("tau_track", self.tau_track),
            ("tau_noise", self.tau_noise),
            ("tau_move", self.tau_move),
            ("eps_release", self.eps_release),
            ("tau_retreat", self.tau_retreat),
            ("place_tol", self.place_tol),
            ("stable_tol", self.stable_tol),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(FsmError::InvalidConfig {
                    field,
                    value,
                    reason: "must be finite and > 0 (metres)",
                });
            }
        }
        let non_negative = [
            ("eps_limit", self.eps_limit),
            ("retarget_margin", self.retarget_margin),
            ("placed_exclusion_radius", self.placed_exclusion_radius),
            ("close_enter_radius", self.close_enter_radius),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(FsmError::InvalidConfig {
                    field,
                    value,
                    reason: "must be finite and ≥ 0 (metres)",
                });
            }
        }
        if self.rho_exit < self.rho_enter {
            return Err(FsmError::InvalidConfig {
                field: "rho_exit",
                value: self.rho_exit,
                reason: "must be ≥ rho_enter (hysteresis)",
            });
        }
        if self.tau_noise >= self.tau_track {
            return Err(FsmError::InvalidConfig {
                field: "tau_noise",
                value: self.tau_noise,
                reason: "must be < tau_track, or one object rise is both 'still' and 'lifted'",
            });
        }
        if !(2..=1024).contains(&self.window) {
            return Err(FsmError::InvalidConfig {
                field: "window",
                value: self.window as f64,
                reason: "must be between 2 and 1024 frames",
            });
        }
        Ok(())
    }

    /// Fewest target sightings in a window for a decision that reads the target's motion.
    pub(crate) fn min_samples(&self) -> usize {
        self.window.div_ceil(2)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn default_is_valid_and_round_trips_through_json() {
        let c = FsmConfig::default();
        c.validate().unwrap();
        let back: FsmConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        let partial: FsmConfig = serde_json::from_str(r#"{"rho_enter": 0.12}"#).unwrap();
        assert_eq!((partial.rho_enter, partial.window), (0.12, 8));
        assert!(serde_json::from_str::<FsmConfig>(r#"{"rho_entre": 0.12}"#).is_err());
    }

    #[test]
    fn bad_fields_are_named() {
        let d = FsmConfig::default();
        for (c, field) in [
            (
                FsmConfig {
                    tau_lift: f64::NAN,
                    ..d
                },
                "tau_lift",
            ),
            (
                FsmConfig {
                    rho_enter: 0.0,
                    ..d
                },
                "rho_enter",
            ),
            (
                FsmConfig {
                    eps_limit: -1e-3,
                    ..d
                },
                "eps_limit",
            ),
            (
                FsmConfig {
                    rho_exit: 0.05,
                    ..d
                },
                "rho_exit",
            ),
            (
                FsmConfig {
                    tau_noise: 0.02,
                    ..d
                },
                "tau_noise",
            ),
            (FsmConfig { window: 1, ..d }, "window"),
        ] {
            match c.validate() {
                Err(FsmError::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
                other => panic!("expected InvalidConfig for {field}, got {other:?}"),
            }
        }
    }
}
