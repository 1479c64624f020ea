//! Camera viewpoints, exactly as LIBERO-plus moves `agentview`
//! (`libero/libero/envs/problems/libero_*_manipulation.py`, `_setup_camera`, and the helpers
//! `rotate_around_y`, `rotate_around_z`, `scale_distance_from_pivot` in the same files):
//!
//! 1. elevation: rotate position and orientation by `−elevation` about the y axis through [`PIVOT`]
//!    (scipy `from_rotvec(radians(−deg)·ŷ)`, pre-multiplied, so positive elevation lifts the camera);
//! 2. azimuth: rotate position and orientation about the world z axis (through the origin; the pivot lies on it);
//! 3. distance: scale the pivot→camera vector;
//! 4. look jitter: orientation only, pre-multiplied by a world-z rotation of `jitter_z_deg`, then a world-y
//!    rotation of `−jitter_y_deg`.
//!
//! LIBERO-plus rounds the position and quaternion to 4 decimals after every step; we do not (it moves the camera
//! by < 0.1 mm and breaks the exact invariants tested below).
//!
//! Value sets, read from the episode names of LIBERO-plus's `libero_suite_task_map.py` (`_view_A_E_S_JZ_JY`):
//! azimuth ±1…75° (integers), elevation 0 or 15°, scale 1.00 or 1.15…2.00 (percent steps), jitter 0, ±2, …, ±10°.
//! Each camera episode changes exactly one of four things (counts over its 1,599 camera episodes): azimuth with
//! elevation 15° (549), azimuth alone (443), scale alone (313), jitter alone (294).

use super::rng;
use crate::error::{Result, SimError};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The point elevation rotates about and distance scales from, metres (world frame).
pub const PIVOT: [f64; 3] = [0.0, 0.0, 0.8];

/// A camera viewpoint change (degrees; `distance_scale` dimensionless). All zero and scale 1 = nominal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraPerturb {
    /// Rotation about the world z axis, degrees (LIBERO-plus: ±1…75).
    pub azimuth_deg: f64,
    /// Rotation about the y axis through [`PIVOT`], degrees, positive up (LIBERO-plus: 0 or 15).
    pub elevation_deg: f64,
    /// Factor on the pivot→camera distance (LIBERO-plus: 1.0 or 1.15…2.0).
    pub distance_scale: f64,
    /// Look jitter about world z, degrees (LIBERO-plus: 0, ±2…±10).
    pub jitter_z_deg: f64,
    /// Look jitter about world y, degrees (LIBERO-plus: 0, ±2…±10).
    pub jitter_y_deg: f64,
}

impl Default for CameraPerturb {
    /// The nominal camera.
    fn default() -> Self {
        Self {
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            distance_scale: 1.0,
            jitter_z_deg: 0.0,
            jitter_y_deg: 0.0,
        }
    }
}

/// A camera pose: position (m) and MuJoCo quaternion `[w, x, y, z]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPose {
    /// Position, metres.
    pub pos: [f64; 3],
    /// Orientation `[w, x, y, z]`.
    pub quat: [f64; 4],
}

impl CameraPerturb {
    /// Errors unless every field is finite and the scale positive.
    pub fn validate(&self) -> Result<()> {
        let fields = [
            ("camera.azimuth_deg", self.azimuth_deg),
            ("camera.elevation_deg", self.elevation_deg),
            ("camera.distance_scale", self.distance_scale),
            ("camera.jitter_z_deg", self.jitter_z_deg),
            ("camera.jitter_y_deg", self.jitter_y_deg),
        ];
        for (field, v) in fields {
            if !v.is_finite() {
                return Err(SimError::Config {
                    field,
                    message: format!("{v} is not finite"),
                });
            }
        }
        if self.distance_scale <= 0.0 {
            return Err(SimError::Config {
                field: "camera.distance_scale",
                message: format!("{} must be > 0", self.distance_scale),
            });
        }
        Ok(())
    }

    /// A draw at `level` 1…5 from LIBERO-plus's value sets. The kind (azimuth + 15° elevation, azimuth, scale,
    /// jitter) follows LIBERO-plus's proportions; the level bins the magnitude (our rule: LIBERO-plus's own
    /// difficulty labels come from model results, not from the parameters): |azimuth| ∈ (15(k−1), 15k]°,
    /// scale ∈ [1.15 + 0.17(k−1), 1.15 + 0.17k] (percent steps), |jitter| = 2k° on one or both axes.
    pub fn sample(level: u8, seed: u64) -> Result<Self> {
        let k = i64::from(check_level("camera level", level)?);
        let mut r = rng::stream(seed, 0xCA3E_0001);
        let sign = |r: &mut rand_chacha::ChaCha8Rng| if r.random::<bool>() { 1.0 } else { -1.0 };
        let kind = r.random_range(0..1599u32);
        let mut p = Self::default();
        if kind < 549 + 443 {
            p.azimuth_deg = sign(&mut r) * r.random_range(15 * (k - 1) + 1..=15 * k) as f64;
            if kind < 549 {
                p.elevation_deg = 15.0;
            }
        } else if kind < 549 + 443 + 313 {
            let lo = 115 + 17 * (k - 1);
            p.distance_scale = r.random_range(lo..=lo + 17) as f64 / 100.0;
        } else {
            let j = 2.0 * k as f64;
            match r.random_range(0..3u8) {
                0 => p.jitter_z_deg = sign(&mut r) * j,
                1 => p.jitter_y_deg = sign(&mut r) * j,
                _ => {
                    p.jitter_z_deg = sign(&mut r) * j;
                    p.jitter_y_deg = sign(&mut r) * j;
                }
            }
        }
        Ok(p)
    }
}

/// The perturbed camera pose from the `nominal` one (LIBERO-plus's order; see the module docs).
pub fn camera_pose(nominal: &CameraPose, p: &CameraPerturb) -> Result<CameraPose> {
    p.validate()?;
    let [w, x, y, z] = nominal.quat;
    let q = Quaternion::new(w, x, y, z);
    if !(q.norm() > 1e-9 && q.coords.iter().all(|c| c.is_finite())) {
        return Err(SimError::Config {
            field: "camera.nominal.quat",
            message: format!("{:?} is not a rotation", nominal.quat),
        });
    }
    if !nominal.pos.iter().all(|c| c.is_finite()) {
        return Err(SimError::Config {
            field: "camera.nominal.pos",
            message: format!("{:?} is not finite", nominal.pos),
        });
    }
    let mut rot = UnitQuaternion::from_quaternion(q);
    let pivot = Vector3::from(PIVOT);
    let mut pos = Vector3::from(nominal.pos);
    let about_y =
        |deg: f64| UnitQuaternion::from_axis_angle(&Vector3::y_axis(), (-deg).to_radians());
    let about_z = |deg: f64| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians());
    if p.elevation_deg != 0.0 {
        let r = about_y(p.elevation_deg);
        pos = r * (pos - pivot) + pivot;
        rot = r * rot;
    }
    let r = about_z(p.azimuth_deg);
    pos = r * pos;
    rot = r * rot;
    pos = pivot + (pos - pivot) * p.distance_scale;
    rot = about_y(p.jitter_y_deg) * about_z(p.jitter_z_deg) * rot;
    let c = rot.quaternion().coords; // nalgebra stores [x, y, z, w]
    Ok(CameraPose {
        pos: [pos.x, pos.y, pos.z],
        quat: [c[3], c[0], c[1], c[2]],
    })
}

/// `level` if it is 1…5, else a [`SimError::Config`] naming `field`.
pub(crate) fn check_level(field: &'static str, level: u8) -> Result<u8> {
    if (1..=5).contains(&level) {
        Ok(level)
    } else {
        Err(SimError::Config {
            field,
            message: format!("level {level} is not in 1..=5"),
        })
    }
}

#[cfg(test)]
mod tests;
