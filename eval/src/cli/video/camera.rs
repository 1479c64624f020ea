//! Pinhole projection of world points into a MuJoCo camera image, matching what sim-libero's renderer draws.
//!
//! MuJoCo's camera frame has x to the right, y up, and looks along −z; `cam_xmat` (row-major) is the
//! camera-to-world rotation, so its columns are those axes in world coordinates. A perspective camera with
//! vertical field of view `fovy` on a square viewport has the same focal length on both axes:
//! `f = (H / 2) / tan(fovy / 2)` pixels. The renderer returns the upright image (row 0 at the top; mujoco-rs
//! flips OpenGL's bottom-up rows), so a point at camera coordinates `(x, y, z)`, `z < 0`, lands at
//! `u = W/2 + f·x/(−z)`, `v = H/2 − f·y/(−z)`. [`Orientation::OpenVlaOft`] images are the upright image
//! mirrored left-right (`render.rs`), so there `u ↦ W − u`.
//!
//! Pixel coordinates are continuous: pixel `(i, j)` (column, row) covers `[i, i+1) × [j, j+1)`, so the optical
//! axis maps to `(W/2, H/2)`, the corner shared by the four centre pixels of an even-sized image.

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::traits::ModelType;
use nalgebra::{Matrix3, Point3, Vector3};
use probeact_sim_libero::Orientation;

use crate::error::EvalError;

/// Points closer than this in front of the camera (metres along the optical axis) are not projected.
const NEAR: f64 = 1e-6;

/// A perspective camera and the image it renders into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Optical centre, metres, world frame.
    pub position: Point3<f64>,
    /// Camera-to-world rotation (columns: the camera's right, up and backward axes in world coordinates).
    pub rotation: Matrix3<f64>,
    /// Vertical field of view, degrees.
    pub fovy_deg: f64,
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// How the image is oriented (as sim-libero's `CameraConfig::orientation`).
    pub orientation: Orientation,
}

impl Pinhole {
    /// A camera, checked: finite pose, `rotation` orthonormal with determinant +1 (within 1e-6),
    /// `0 < fovy_deg < 180`, a non-empty image.
    ///
    /// # Errors
    /// [`EvalError::Config`] naming the offending value.
    pub fn new(
        position: Point3<f64>,
        rotation: Matrix3<f64>,
        fovy_deg: f64,
        width: usize,
        height: usize,
        orientation: Orientation,
    ) -> Result<Self, EvalError> {
        let bad = |field: &str, reason: String| EvalError::Config {
            field: field.into(),
            reason,
        };
        if !position.iter().all(|v| v.is_finite()) {
            return Err(bad(
                "camera position",
                format!("{position:?} is not finite"),
            ));
        }
        let ortho = (rotation.transpose() * rotation - Matrix3::identity()).amax();
        if !ortho.is_finite() || ortho > 1e-6 || (rotation.determinant() - 1.0).abs() > 1e-6 {
            return Err(bad(
                "camera rotation",
                format!(
                    "not a rotation (‖RᵀR − I‖∞ = {ortho:e}, det {})",
                    rotation.determinant()
                ),
            ));
        }
        if !(fovy_deg > 0.0 && fovy_deg < 180.0) {
            return Err(bad(
                "camera fovy",
                format!("{fovy_deg} not in (0, 180) degrees"),
            ));
        }
        if width == 0 || height == 0 {
            return Err(bad("image size", format!("{width}×{height}")));
        }
        Ok(Self {
            position,
            rotation,
            fovy_deg,
            width,
            height,
            orientation,
        })
    }

    /// The camera `name` of `data`'s model in its current pose (`cam_xpos`, `cam_xmat`, after a forward pass
    /// or step), rendering a `width × height` image.
    ///
    /// # Errors
    /// [`EvalError::Config`] if there is no such camera; [`EvalError::Unsupported`] for an orthographic camera
    /// or one given by sensor intrinsics (robosuite's cameras are neither).
    pub fn of_camera<M: ModelType>(
        data: &MjData<M>,
        name: &str,
        width: usize,
        height: usize,
        orientation: Orientation,
    ) -> Result<Self, EvalError> {
        let model = data.model();
        let id = model
            .name_to_id(MjtObjBase::mjOBJ_CAMERA, name)
            .ok_or_else(|| EvalError::Config {
                field: "camera".into(),
                reason: format!("the model has no camera {name:?}"),
            })?;
        let unsupported = |what: &str| EvalError::Unsupported {
            policy: "video overlay",
            what: format!("camera {name:?}: {what}"),
        };
        if model.cam_projection()[id] != MjtProjection::mjPROJ_PERSPECTIVE {
            return Err(unsupported("orthographic projection"));
        }
        if model.cam_sensorsize()[id].iter().any(|s| *s != 0.0) {
            return Err(unsupported("sensor-size intrinsics instead of fovy"));
        }
        let p = data.cam_xpos()[id];
        let r = Matrix3::from_row_slice(&data.cam_xmat()[id]);
        Self::new(
            Point3::new(p[0], p[1], p[2]),
            r,
            model.cam_fovy()[id],
            width,
            height,
            orientation,
        )
    }

    /// Focal length, pixels.
    #[must_use]
    pub fn focal_px(&self) -> f64 {
        self.height as f64 / 2.0 / (self.fovy_deg.to_radians() / 2.0).tan()
    }

    /// `p` in camera coordinates (x right, y up, the camera looking along −z), metres.
    #[must_use]
    pub fn to_camera(&self, p: &Point3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * (p - self.position)
    }

    /// Distance of `p` in front of the camera along its optical axis, metres (negative behind it).
    #[must_use]
    pub fn depth(&self, p: &Point3<f64>) -> f64 {
        -self.to_camera(p).z
    }

    /// Where `p` appears in the image: continuous `(column, row)` pixel coordinates (see the module docs),
    /// possibly outside the image; `None` for a point not in front of the camera or not finite.
    #[must_use]
    pub fn project(&self, p: &Point3<f64>) -> Option<[f64; 2]> {
        let c = self.to_camera(p);
        let depth = -c.z;
        if depth.is_nan() || depth <= NEAR || !c.x.is_finite() || !c.y.is_finite() {
            return None;
        }
        let f = self.focal_px();
        let u = self.width as f64 / 2.0 + f * c.x / depth;
        let v = self.height as f64 / 2.0 - f * c.y / depth;
        let u = match self.orientation {
            Orientation::Upright => u,
            Orientation::OpenVlaOft => self.width as f64 - u,
        };
        Some([u, v])
    }

    /// The image radius, pixels, of a sphere of `radius` metres centred at `centre` (the pinhole scale at the
    /// centre's depth, `f·r/depth`: exact for a sphere on the optical axis, a slight underestimate off axis);
    /// `None` where [`project`](Self::project) is.
    #[must_use]
    pub fn radius_px(&self, centre: &Point3<f64>, radius: f64) -> Option<f64> {
        let depth = self.depth(centre);
        (depth > NEAR && radius.is_finite()).then(|| self.focal_px() * radius.abs() / depth)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    /// A camera at (0.5, −0.3, 1.2) looking at the origin, upright or mirrored.
    fn cam(orientation: Orientation, w: usize, h: usize) -> Pinhole {
        let position = Point3::new(0.5, -0.3, 1.2);
        let back = (position - Point3::origin()).normalize();
        let right = Vector3::z().cross(&back).normalize();
        let up = back.cross(&right);
        let r = Matrix3::from_columns(&[right, up, back]);
        Pinhole::new(position, r, 45.0, w, h, orientation).unwrap()
    }

    #[test]
    fn the_optical_axis_maps_to_the_image_centre_in_both_orientations() {
        for o in [Orientation::Upright, Orientation::OpenVlaOft] {
            let c = cam(o, 256, 256);
            let [u, v] = c.project(&Point3::origin()).unwrap();
            assert!(
                (u - 128.0).abs() < 1e-9 && (v - 128.0).abs() < 1e-9,
                "{u} {v}"
            );
        }
    }

    #[test]
    fn the_edge_of_the_field_of_view_is_the_edge_of_the_image() {
        // A point fovy/2 above the axis at depth d sits d·tan(fovy/2) up: row 0. The mirror keeps rows.
        let c = cam(Orientation::Upright, 200, 200);
        let d = 1.0;
        let up = c.rotation.column(1).into_owned();
        let fwd = -c.rotation.column(2).into_owned();
        let right = c.rotation.column(0).into_owned();
        let t = (22.5f64).to_radians().tan();
        let top = c.position + fwd * d + up * (d * t);
        let [u, v] = c.project(&top).unwrap();
        assert!((u - 100.0).abs() < 1e-9 && v.abs() < 1e-9, "{u} {v}");
        // Right in the world is right in the upright image and left in the mirrored one.
        let p = c.position + fwd * d + right * (d * t / 2.0);
        assert!((c.project(&p).unwrap()[0] - 150.0).abs() < 1e-9);
        let m = Pinhole {
            orientation: Orientation::OpenVlaOft,
            ..c
        };
        assert!((m.project(&p).unwrap()[0] - 50.0).abs() < 1e-9);
    }

    #[test]
    fn points_behind_the_camera_or_not_finite_do_not_project() {
        let c = cam(Orientation::Upright, 64, 64);
        let behind = c.position + c.rotation.column(2).into_owned();
        assert!(c.project(&behind).is_none());
        assert!(c.project(&c.position).is_none());
        assert!(c.project(&Point3::new(f64::NAN, 0.0, 0.0)).is_none());
        assert!(c.radius_px(&behind, 0.1).is_none());
    }

    #[test]
    fn bad_cameras_are_errors() {
        let ok = cam(Orientation::Upright, 8, 8);
        let n = |p, r, f, w| Pinhole::new(p, r, f, w, 8, Orientation::Upright);
        assert!(n(Point3::new(f64::NAN, 0.0, 0.0), ok.rotation, 45.0, 8).is_err());
        assert!(n(ok.position, ok.rotation * 2.0, 45.0, 8).is_err());
        assert!(
            n(ok.position, -ok.rotation, 45.0, 8).is_err(),
            "a reflection"
        );
        assert!(n(ok.position, ok.rotation, 0.0, 8).is_err());
        assert!(n(ok.position, ok.rotation, 180.0, 8).is_err());
        assert!(n(ok.position, ok.rotation, f64::NAN, 8).is_err());
        assert!(n(ok.position, ok.rotation, 45.0, 0).is_err());
    }

    proptest! {
        /// Every point on a ray through the optical centre projects to one pixel, and the radius of a sphere
        /// scales as 1/depth.
        #[test]
        fn a_ray_projects_to_one_pixel_and_radii_shrink_with_depth(
            x in -0.3f64..0.3, y in -0.3f64..0.3, z in -0.3f64..0.3, k in 1.1f64..4.0,
            mirrored in any::<bool>(),
        ) {
            let o = if mirrored { Orientation::OpenVlaOft } else { Orientation::Upright };
            let c = cam(o, 128, 128);
            let p = Point3::new(x, y, z);
            let q = c.position + (p - c.position) * k;
            let (a, b) = (c.project(&p).unwrap(), c.project(&q).unwrap());
            prop_assert!((a[0] - b[0]).abs() < 1e-7 && (a[1] - b[1]).abs() < 1e-7);
            let (ra, rb) = (c.radius_px(&p, 0.05).unwrap(), c.radius_px(&q, 0.05).unwrap());
            prop_assert!((ra / rb - k).abs() < 1e-9);
        }

        /// Mirroring maps column u to W − u and keeps the row.
        #[test]
        fn the_oft_image_is_the_upright_one_mirrored(x in -0.3f64..0.3, y in -0.3f64..0.3) {
            let (a, b) = (cam(Orientation::Upright, 96, 96), cam(Orientation::OpenVlaOft, 96, 96));
            let p = Point3::new(x, y, 0.05);
            let (pa, pb) = (a.project(&p).unwrap(), b.project(&p).unwrap());
            prop_assert!((pa[0] + pb[0] - 96.0).abs() < 1e-9 && (pa[1] - pb[1]).abs() < 1e-12);
        }
    }
}
