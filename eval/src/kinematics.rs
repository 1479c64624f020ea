//! [`UrdfKinematics`]: the end-effector position and the gripper width from joint states, through a robot's
//! URDF (urdf-rs + nalgebra). This is all the intervention needs from a real arm.
//!
//! Frames: the chain runs from `base_link` to `tip_link`; [`UrdfKinematics::with_base`] places the base in
//! the world and [`UrdfKinematics::with_tool`] offsets the tip to the tool point. For robosuite 1.4's Panda in
//! LIBERO ([`UrdfKinematics::panda_robosuite`], URDF `panda.urdf` of the PyPI `example-robot-data` wheel):
//! `panda_link0` is MuJoCo's `robot0_link0` (its world pose depends on the scene's mount offset, so it is read
//! from the simulator or given by the user); the chain ends at `panda_hand`, 0.107 m along link 7 turned
//! exactly −π/4, where robosuite's `robot0_right_hand` sits at 0.1065 m turned −0.78489 rad (its rounded
//! quaternion `0.924 0 0 −0.383`): 0.5 mm and 0.49 mrad apart, so the tool transform passes through robosuite's
//! hand; and the tool is robosuite's grip site: the Panda gripper's `right_gripper` body is turned −90° about z
//! in the hand and its `eef` body (the `grip_site`) is 0.097 m along the hand's z axis — not the URDF's
//! `panda_hand_tcp` at 0.1034 m. With this alignment the two agree to floating-point precision
//! (`tests/kinematics_panda.rs`).

use crate::error::{EvalError, Found};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;

/// How a chain joint moves.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    Fixed,
    Revolute(Vector3<f64>),
    Prismatic(Vector3<f64>),
}

#[derive(Debug, Clone, PartialEq)]
struct ChainJoint {
    name: String,
    origin: Isometry3<f64>,
    motion: Motion,
    limits: (f64, f64),
}

/// Forward kinematics of one serial chain of a URDF, plus an optional two-finger gripper.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfKinematics {
    chain: Vec<ChainJoint>,
    base: Isometry3<f64>,
    tool: Isometry3<f64>,
    fingers: Option<[ChainJoint; 2]>,
    finger_gap0: f64,
}

fn urdf_err(path: &Path, message: impl Into<String>) -> EvalError {
    EvalError::Urdf {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = *p.rpy;
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(r, pi, y),
    )
}

fn chain_joint(j: &urdf_rs::Joint, path: &Path) -> Result<ChainJoint, EvalError> {
    let axis = Vector3::from(*j.axis.xyz);
    let unit = || {
        if axis.norm() > 1e-9 && axis.iter().all(|v| v.is_finite()) {
            Ok(axis.normalize())
        } else {
            Err(urdf_err(
                path,
                format!("joint {} has axis {axis:?}", j.name),
            ))
        }
    };
    let motion = match j.joint_type {
        urdf_rs::JointType::Fixed => Motion::Fixed,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Motion::Revolute(unit()?),
        urdf_rs::JointType::Prismatic => Motion::Prismatic(unit()?),
        ref other => {
            return Err(urdf_err(
                path,
                format!("joint {} of type {other:?} is not supported", j.name),
            ))
        }
    };
    Ok(ChainJoint {
        name: j.name.clone(),
        origin: pose(&j.origin),
        motion,
        limits: (j.limit.lower, j.limit.upper),
    })
}

/// The joints from `base` to `tip`, walking parent links up from the tip.
fn chain(
    robot: &urdf_rs::Robot,
    base: &str,
    tip: &str,
    path: &Path,
) -> Result<Vec<ChainJoint>, EvalError> {
    let mut out = Vec::new();
    let mut link = tip.to_string();
    while link != base {
        let j = robot
            .joints
            .iter()
            .find(|j| j.child.link == link)
            .ok_or_else(|| {
                urdf_err(
                    path,
                    format!("no joint leads to link {link} (is {base} above {tip}?)"),
                )
            })?;
        out.push(chain_joint(j, path)?);
        link = j.parent.link.clone();
        if out.len() > robot.joints.len() {
            return Err(urdf_err(path, "the joint tree has a cycle"));
        }
    }
    out.reverse();
    Ok(out)
}

impl ChainJoint {
    fn transform(&self, q: f64) -> Isometry3<f64> {
        match self.motion {
            Motion::Fixed => self.origin,
            Motion::Revolute(a) => {
                self.origin * UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(a), q)
            }
            Motion::Prismatic(a) => self.origin * Translation3::from(a * q),
        }
    }
}

impl UrdfKinematics {
    /// The chain `base_link → tip_link` of the URDF text `urdf` (`path` names it in errors).
    pub fn from_urdf_str(
        urdf: &str,
        path: &Path,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Self, EvalError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| urdf_err(path, e.to_string()))?;
        Ok(Self {
            chain: chain(&robot, base_link, tip_link, path)?,
            base: Isometry3::identity(),
            tool: Isometry3::identity(),
            fingers: None,
            finger_gap0: 0.0,
        })
    }

    /// As [`UrdfKinematics::from_urdf_str`], reading the file.
    pub fn from_file(path: &Path, base_link: &str, tip_link: &str) -> Result<Self, EvalError> {
        let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_urdf_str(&text, path, base_link, tip_link)
    }

    /// Adds a two-finger gripper: the prismatic joints whose child links are `fingers`, both children of the
    /// chain's tip link. The width is the distance between the finger links less that at zero opening.
    pub fn with_fingers(
        mut self,
        urdf: &str,
        path: &Path,
        fingers: [&str; 2],
    ) -> Result<Self, EvalError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| urdf_err(path, e.to_string()))?;
        let joint = |link: &str| -> Result<ChainJoint, EvalError> {
            let j = robot
                .joints
                .iter()
                .find(|j| j.child.link == link)
                .ok_or_else(|| urdf_err(path, format!("no joint leads to finger link {link}")))?;
            let cj = chain_joint(j, path)?;
            match cj.motion {
                Motion::Prismatic(_) => Ok(cj),
                _ => Err(urdf_err(
                    path,
                    format!("finger joint {} is not prismatic", j.name),
                )),
            }
        };
        let f = [joint(fingers[0])?, joint(fingers[1])?];
        self.finger_gap0 = (f[0].transform(0.0).translation.vector
            - f[1].transform(0.0).translation.vector)
            .norm();
        self.fingers = Some(f);
        Ok(self)
    }

    /// Places the chain's base in the world.
    pub fn with_base(mut self, world_from_base: Isometry3<f64>) -> Self {
        self.base = world_from_base;
        self
    }

    /// Offsets the tool point from the tip link.
    pub fn with_tool(mut self, tip_from_tool: Isometry3<f64>) -> Self {
        self.tool = tip_from_tool;
        self
    }

    /// robosuite 1.4's Panda as LIBERO mounts it, from `example-robot-data`'s `panda.urdf`: the chain
    /// `panda_link0 → panda_hand`, the tool at robosuite's grip site, fingers `panda_leftfinger` /
    /// `panda_rightfinger`. The base (MuJoCo's `robot0_link0`) is at the origin until [`Self::with_base`].
    pub fn panda_robosuite(urdf_path: &Path) -> Result<Self, EvalError> {
        let text = std::fs::read_to_string(urdf_path).map_err(|source| EvalError::Io {
            path: urdf_path.to_path_buf(),
            source,
        })?;
        // The URDF's hand frame (0.107 m along link 7, turned exactly −π/4) and robosuite's `right_hand`
        // (`pos="0 0 0.1065" quat="0.924 0 0 -0.383"`, i.e. −0.78489 rad) differ by 0.5 mm and 0.49 mrad;
        // the tool transform goes through robosuite's hand so the tool point is MuJoCo's grip site exactly.
        let urdf_hand = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.107),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_4),
        );
        let robosuite_hand = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.1065),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(0.924, 0.0, 0.0, -0.383)),
        );
        // Panda gripper: `right_gripper` turned −90° about z (quat 0.707107 0 0 −0.707107), `eef` 0.097 m along z.
        // The literals are robosuite's XML values, which MuJoCo normalises as nalgebra does here.
        #[allow(clippy::approx_constant)]
        let grip_site = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.097),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                0.707107, 0.0, 0.0, -0.707107,
            )),
        );
        let grip_site = urdf_hand.inverse() * robosuite_hand * grip_site;
        Self::from_urdf_str(&text, urdf_path, "panda_link0", "panda_hand")?
            .with_tool(grip_site)
            .with_fingers(&text, urdf_path, ["panda_leftfinger", "panda_rightfinger"])
    }

    /// Names of the moving joints of the chain, in the order [`Self::forward`] takes their positions.
    pub fn joint_names(&self) -> Vec<&str> {
        self.chain
            .iter()
            .filter(|j| j.motion != Motion::Fixed)
            .map(|j| j.name.as_str())
            .collect()
    }

    /// Lower and upper limits of the moving joints, as the URDF gives them.
    pub fn joint_limits(&self) -> Vec<(f64, f64)> {
        self.chain
            .iter()
            .filter(|j| j.motion != Motion::Fixed)
            .map(|j| j.limits)
            .collect()
    }

    /// World pose of the tool for joint positions `q` (radians / metres, one per moving joint).
    pub fn forward(&self, q: &[f64]) -> Result<Isometry3<f64>, EvalError> {
        let n = self.joint_names().len();
        if q.len() != n {
            return Err(EvalError::Shape {
                what: "joint positions".into(),
                expected: format!("{n} values ({})", self.joint_names().join(", ")),
                got: Found::Count(q.len()),
            });
        }
        crate::error::check_finite("joint positions", q)?;
        let mut it = q.iter();
        let mut t = self.base;
        for j in &self.chain {
            let v = if j.motion == Motion::Fixed {
                0.0
            } else {
                it.next().copied().unwrap_or(0.0)
            };
            t *= j.transform(v);
        }
        Ok(t * self.tool)
    }

    /// World position of the tool point.
    pub fn ee_position(&self, q: &[f64]) -> Result<Point3<f64>, EvalError> {
        Ok(self.forward(q)?.transform_point(&Point3::origin()))
    }

    /// The gripper opening for finger joint positions `fingers` (URDF convention), metres.
    pub fn gripper_width(&self, fingers: [f64; 2]) -> Result<f64, EvalError> {
        let f = self.fingers.as_ref().ok_or_else(|| EvalError::Config {
            field: "fingers".into(),
            reason: "this kinematics has no gripper (UrdfKinematics::with_fingers)".into(),
        })?;
        crate::error::check_finite("finger positions", &fingers)?;
        let a = f[0].transform(fingers[0]).translation.vector;
        let b = f[1].transform(fingers[1]).translation.vector;
        Ok((a - b).norm() - self.finger_gap0)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    const TWO_LINK: &str = r#"<robot name="r">
      <link name="base"/><link name="a"/><link name="b"/><link name="l"/><link name="r"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
        <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <joint name="fl" type="prismatic"><parent link="b"/><child link="l"/>
        <origin xyz="0 0.01 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
      <joint name="fr" type="prismatic"><parent link="b"/><child link="r"/>
        <origin xyz="0 -0.01 0" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
    </robot>"#;

    fn planar() -> UrdfKinematics {
        let p = Path::new("<two-link>");
        UrdfKinematics::from_urdf_str(TWO_LINK, p, "base", "b")
            .unwrap()
            .with_tool(Isometry3::translation(0.2, 0.0, 0.0))
            .with_fingers(TWO_LINK, p, ["l", "r"])
            .unwrap()
    }

    proptest! {
        /// A planar two-link arm: the tool is where trigonometry puts it.
        #[test]
        fn planar_arm_matches_closed_form(a in -3.0f64..3.0, b in -3.0f64..3.0) {
            let p = planar().ee_position(&[a, b]).unwrap();
            let x = 0.3 * a.cos() + 0.2 * (a + b).cos();
            let y = 0.3 * a.sin() + 0.2 * (a + b).sin();
            prop_assert!((p - Point3::new(x, y, 0.5)).norm() < 1e-12);
        }

        /// The width is the sum of the two finger strokes, zero when both are closed.
        #[test]
        fn width_is_the_stroke_sum(l in 0.0f64..0.04, r in 0.0f64..0.04) {
            prop_assert!((planar().gripper_width([l, r]).unwrap() - (l + r)).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let k = planar();
        assert_eq!(k.joint_names(), vec!["j1", "j2"]);
        assert!(matches!(
            k.ee_position(&[0.0]),
            Err(EvalError::Shape { .. })
        ));
        assert!(matches!(
            k.ee_position(&[0.0, f64::NAN]),
            Err(EvalError::NonFinite { index: 1, .. })
        ));
        let p = Path::new("<two-link>");
        assert!(UrdfKinematics::from_urdf_str(TWO_LINK, p, "b", "base").is_err());
        assert!(UrdfKinematics::from_urdf_str("<robot", p, "base", "b").is_err());
        assert!(UrdfKinematics::from_urdf_str(TWO_LINK, p, "base", "b")
            .unwrap()
            .gripper_width([0.0, 0.0])
            .is_err());
    }
}
