//! Robot initial state: LIBERO-plus's rule (`libero/libero/envs/robots/new_init.py`)
//! `q = q_default + 0.1·k · u/‖u‖`, `u ~ N(0, I₇)`, level `k` = 1…5 (LIBERO-plus generates 100 arms per level
//! with numpy seed 42; we draw `u` from a seeded ChaCha8 stream instead, so any seed gives a fresh arm).
//!
//! Difference from LIBERO-plus, by design: there the perturbed `init_qpos` reaches the arm only through
//! robosuite's stale controller cache on the first sub-step and the null-space target; here the arm starts at
//! `q` (after the init state's objects are loaded). The largest offset, 0.5 rad, keeps every joint inside the
//! Panda's limits from the default configuration, so no clipping is needed.

use super::camera::check_level;
use super::rng;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// LIBERO's `MountedPanda.init_qpos`, radians.
pub const DEFAULT_QPOS: [f64; 7] = [
    0.0,
    -0.161_037_389,
    0.0,
    -2.444_597_47,
    0.0,
    2.226_752_2,
    std::f64::consts::FRAC_PI_4,
];

/// A robot-init perturbation: level `k` (1…5, offset norm 0.1·k rad) and the seed of the direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotInitPerturb {
    /// 1…5.
    pub level: u8,
    /// Seed of the random direction.
    pub seed: u64,
}

impl RobotInitPerturb {
    /// The arm configuration `q_default + 0.1·k·u/‖u‖` (radians).
    pub fn qpos(&self, q_default: &[f64; 7]) -> Result<[f64; 7]> {
        let k = f64::from(check_level("robot_init.level", self.level)?);
        let mut r = rng::stream(self.seed, 0x0B07_0001);
        // ‖u‖ = 0 has probability zero but would divide by zero: redraw.
        let u = loop {
            let u: [f64; 7] = std::array::from_fn(|_| rng::normal(&mut r));
            let n = u.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n > 1e-12 {
                break u.map(|x| x / n);
            }
        };
        Ok(std::array::from_fn(|i| q_default[i] + 0.1 * k * u[i]))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn offset_norm_is_exactly_point_one_k(level in 1u8..=5, seed in any::<u64>()) {
            let p = RobotInitPerturb { level, seed };
            let q = p.qpos(&DEFAULT_QPOS).unwrap();
            let n = q.iter().zip(DEFAULT_QPOS).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
            prop_assert!((n - 0.1 * f64::from(level)).abs() < 1e-12, "norm {}", n);
            prop_assert_eq!(q, p.qpos(&DEFAULT_QPOS).unwrap());
        }
    }

    #[test]
    fn seeds_give_different_arms_and_bad_levels_fail() {
        let a = RobotInitPerturb { level: 3, seed: 1 }
            .qpos(&DEFAULT_QPOS)
            .unwrap();
        let b = RobotInitPerturb { level: 3, seed: 2 }
            .qpos(&DEFAULT_QPOS)
            .unwrap();
        assert_ne!(a, b);
        assert!(RobotInitPerturb { level: 0, seed: 1 }
            .qpos(&DEFAULT_QPOS)
            .is_err());
        assert!(RobotInitPerturb { level: 6, seed: 1 }
            .qpos(&DEFAULT_QPOS)
            .is_err());
    }

    #[test]
    fn directions_are_isotropic() {
        // Mean of u/‖u‖ over many seeds ≈ 0 and each coordinate's second moment ≈ 1/7.
        let n = 4000;
        let mut m = [0.0; 7];
        let mut s = [0.0; 7];
        for seed in 0..n {
            let q = RobotInitPerturb { level: 1, seed }.qpos(&[0.0; 7]).unwrap();
            for i in 0..7 {
                m[i] += q[i] / 0.1 / n as f64;
                s[i] += (q[i] / 0.1).powi(2) / n as f64;
            }
        }
        for i in 0..7 {
            assert!(m[i].abs() < 0.03, "mean {i}: {}", m[i]);
            assert!(
                (s[i] - 1.0 / 7.0).abs() < 0.02,
                "second moment {i}: {}",
                s[i]
            );
        }
    }
}
