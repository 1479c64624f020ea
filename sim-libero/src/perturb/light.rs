//! Light: intensity, direction, colour and shadows of the scene's `<light>`s.
//!
//! LIBERO-plus's light variants live in problem classes (`*_light_sync_modified_*`) that neither its public
//! repository nor any package registry carries, so the ranges here are ours, chosen to span "dim/bright, slanted,
//! tinted, shadowed" at five levels. LIBERO's arenas ship two or three lights with `diffuse .8 .8 .8`,
//! `dir 0 -.15 -1`, `castshadow false`; a perturbation applies to every one of them:
//!
//! | field | level k draw |
//! |---|---|
//! | `intensity_scale` (× diffuse and specular) | log-uniform in [e^(−0.25k), e^(0.25k)] (k = 5: 0.29 … 3.49) |
//! | `direction` (unit, world) | tilted from straight down by U(0, 12k)° toward a uniform azimuth |
//! | `color` (× diffuse per channel) | U(1 − 0.08k, 1) per channel (k = 5: 0.6 … 1) |
//! | `cast_shadow` | true with probability 0.1k |

use super::camera::check_level;
use super::rng;
use crate::error::{Result, SimError};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// A light perturbation (dimensionless factors; `direction` a unit vector, world frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightPerturb {
    /// Factor on every light's diffuse and specular colour.
    pub intensity_scale: f64,
    /// New direction of every light, unit vector.
    pub direction: [f64; 3],
    /// Per-channel factor on the diffuse colour, each in (0, 1].
    pub color: [f64; 3],
    /// Whether the lights cast shadows (LIBERO: false).
    pub cast_shadow: bool,
}

impl LightPerturb {
    /// A draw at `level` 1…5 from the table in the module docs.
    pub fn sample(level: u8, seed: u64) -> Result<Self> {
        let k = f64::from(check_level("light.level", level)?);
        let mut r = rng::stream(seed, 0x0116_4700);
        let intensity_scale = rng::uniform(&mut r, -0.25 * k, 0.25 * k).exp();
        let tilt = rng::uniform(&mut r, 0.0, 12.0 * k).to_radians();
        let az = rng::uniform(&mut r, 0.0, std::f64::consts::TAU);
        let direction = [tilt.sin() * az.cos(), tilt.sin() * az.sin(), -tilt.cos()];
        let color = std::array::from_fn(|_| rng::uniform(&mut r, 1.0 - 0.08 * k, 1.0));
        let cast_shadow = r.random::<f64>() < 0.1 * k;
        // Rounded to 1e-9 so that the manifest's JSON parses back to the same bits (serde_json's default float
        // parser is exact only for short decimals).
        let round = |v: f64| (v * 1e9).round() / 1e9;
        Ok(Self {
            intensity_scale: round(intensity_scale),
            direction: direction.map(round),
            color: color.map(round),
            cast_shadow,
        })
    }

    /// Errors unless the factors are finite and positive and the direction is a unit vector.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, message: String| Err(SimError::Config { field, message });
        if !(self.intensity_scale.is_finite() && self.intensity_scale > 0.0) {
            return bad(
                "light.intensity_scale",
                format!("{} must be finite and > 0", self.intensity_scale),
            );
        }
        if !self
            .color
            .iter()
            .all(|c| c.is_finite() && *c > 0.0 && *c <= 1.0)
        {
            return bad(
                "light.color",
                format!("{:?} must lie in (0, 1]", self.color),
            );
        }
        let n = self.direction.iter().map(|d| d * d).sum::<f64>().sqrt();
        if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
            return bad(
                "light.direction",
                format!("{:?} is not a unit vector", self.direction),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn draws_stay_in_documented_ranges(level in 1u8..=5, seed in any::<u64>()) {
            let p = LightPerturb::sample(level, seed).unwrap();
            let k = f64::from(level);
            p.validate().unwrap();
            prop_assert!(p.intensity_scale.ln().abs() <= 0.25 * k + 1e-8);
            let tilt = (-p.direction[2]).acos().to_degrees();
            prop_assert!(tilt <= 12.0 * k + 1e-6);
            prop_assert!(p.color.iter().all(|c| *c >= 1.0 - 0.08 * k - 1e-9));
            prop_assert_eq!(p, LightPerturb::sample(level, seed).unwrap());
        }
    }

    #[test]
    fn bad_values_are_errors() {
        let mut p = LightPerturb::sample(2, 1).unwrap();
        p.intensity_scale = f64::NAN;
        assert!(p.validate().is_err());
        let mut p = LightPerturb::sample(2, 1).unwrap();
        p.direction = [0.0, 0.0, -2.0];
        assert!(p.validate().is_err());
        assert!(LightPerturb::sample(0, 1).is_err());
    }
}
