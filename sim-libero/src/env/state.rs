//! Reading the state: the observation and the controller's view of the arm.

use super::{mat2quat, Env, Observation};
use crate::controller::{ArmState, Jac, M7, V7};
use nalgebra::{Matrix3, Vector3};

impl Env {
    /// The current observation.
    pub fn observation(&self) -> Observation {
        let d = &self.data;
        let eef_pos = d.site_xpos()[self.ids.grip_site];
        let eef_quat = mat2quat(&d.site_xmat()[self.ids.grip_site]);
        let hand_quat = d.xquat()[self.ids.hand_body];
        let arm_qpos = self.ids.arm_qpos.map(|a| d.qpos()[a]);
        let finger_qpos = self.ids.finger_qpos.map(|a| d.qpos()[a]);
        let proprio = self.proprio;
        let objects = self
            .ids
            .instance_bodies
            .iter()
            .map(|(n, b)| (n.clone(), d.xpos()[*b]))
            .collect();
        Observation {
            proprio,
            eef_pos,
            eef_quat,
            hand_quat,
            arm_qpos,
            finger_qpos,
            gripper_width: finger_qpos[0] - finger_qpos[1],
            objects,
        }
    }

    pub(crate) fn arm_state(&self) -> ArmState {
        let d = &self.data;
        let nv = d.qvel().len();
        let (jp_full, jr_full) = d.jac_site(true, true, self.ids.grip_site);
        let mut full_m = vec![0.0; nv * nv];
        // The buffer is sized nv², so this cannot fail.
        let _ = d.full_m(&mut full_m);
        let qvel = d.qvel();
        let dofs = self.ids.arm_dof;
        let jp = Jac::from_fn(|r, c| jp_full[r * nv + dofs[c]]);
        let jr = Jac::from_fn(|r, c| jr_full[r * nv + dofs[c]]);
        let lin = |j: &[f64], r: usize| (0..nv).map(|k| j[r * nv + k] * qvel[k]).sum::<f64>();
        let x = d.site_xmat()[self.ids.grip_site];
        ArmState {
            ee_pos: Vector3::from(d.site_xpos()[self.ids.grip_site]),
            ee_ori: Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]),
            ee_vel: Vector3::new(lin(&jp_full, 0), lin(&jp_full, 1), lin(&jp_full, 2)),
            ee_angvel: Vector3::new(lin(&jr_full, 0), lin(&jr_full, 1), lin(&jr_full, 2)),
            q: V7::from_fn(|i, _| d.qpos()[self.ids.arm_qpos[i]]),
            qd: V7::from_fn(|i, _| qvel[dofs[i]]),
            jp,
            jr,
            mass: M7::from_fn(|r, c| full_m[dofs[r] * nv + dofs[c]]),
        }
    }
}
