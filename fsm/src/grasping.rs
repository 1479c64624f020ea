//! The Grasping phase: grasp verification by kinematic synchronisation and the two empty-grasp failures.

use crate::machine::{Closure, Grasp, Hold, KinematicFsm, State};
use crate::{Event, KinematicObs};

impl KinematicFsm {
    /// One frame of Grasping, in this order: follow the target, track the closure, then test hard empty,
    /// soft empty and confirmation, and finally leaving without an event.
    pub(crate) fn grasping(&mut self, mut g: Grasp, obs: &KinematicObs<'_>) -> Option<Event> {
        let c = self.config;
        let seen = obs.find(g.target_id);
        if let Some(p) = seen {
            g.target_last = p;
        }
        let q = obs.gripper_width;
        match g.closure.as_mut() {
            None => {
                // Until the fingers close, follow the end-effector to a clearly nearer object: on its way to
                // one object it may pass within ρ_enter of a neighbour first.
                let here = nalgebra::distance(&obs.ee, &g.target_last);
                if let Some((id, p, d)) = self.nearest_candidate(obs) {
                    if id != g.target_id && d <= c.rho_enter && d + c.retarget_margin < here {
                        g = self.enter(id, p, obs, g.q_open_ref);
                    }
                }
                if let Some(p) = obs.find(g.target_id) {
                    g.base_sum += p.z;
                    g.base_n += 1;
                }
                g.q_open_ref = g.q_open_ref.max(q);
                if q <= g.q_open_ref - c.close_delta {
                    let z_obj_ref = if g.base_n > 0 {
                        g.base_sum / f64::from(g.base_n)
                    } else {
                        g.target_last.z
                    };
                    g.closure = Some(Closure {
                        frame: self.frame,
                        grasp_point: obs.ee,
                        z_e_ref: obs.ee.z,
                        z_obj_ref,
                        q_min: q,
                    });
                }
            }
            Some(cl) => {
                let closing = q < cl.q_min - c.q_stable_tol / 4.0;
                cl.z_e_ref = if c.lift_from_closed && closing {
                    obs.ee.z
                } else {
                    cl.z_e_ref.min(obs.ee.z)
                };
                cl.q_min = cl.q_min.min(q);
                if q >= cl.q_min + c.close_delta {
                    // Reopened without lifting: a new attempt, with a fresh baseline.
                    g.closure = None;
                    g.q_open_ref = q;
                    g.base_sum = seen.map_or(0.0, |p| p.z);
                    g.base_n = u32::from(seen.is_some());
                }
            }
        }

        if let Some(cl) = g.closure {
            if q <= c.eps_limit {
                self.fail(g.target_id, g.target_last);
                return Some(Event::HardEmptyGrasp {
                    at: cl.grasp_point,
                    target_id: g.target_id,
                    target_at: g.p_enter,
                    ee: obs.ee,
                });
            }
            if let Some(event) = self.lift_decision(&g, &cl, obs) {
                return Some(event);
            }
        }

        if nalgebra::distance(&obs.ee, &g.target_last) > g.exit_radius {
            if let Some(cl) = g
                .closure
                .filter(|cl| obs.ee.z - cl.z_e_ref > c.tau_lift && self.soft_allowed())
            {
                // Lifted out of ρ_exit before the window filled: the target stayed behind, so it was not
                // acquired (a held object would have kept the distance small).
                self.fail(g.target_id, g.target_last);
                return Some(Event::SoftEmptyGrasp {
                    at: cl.grasp_point,
                    target_id: g.target_id,
                    target_at: g.p_enter,
                    ee: obs.ee,
                });
            }
            // Moved away without closing, or sideways: no verdict on this target.
            self.state = State::PreGrasp;
            return None;
        }
        self.state = State::Grasping(g);
        None
    }

    /// Whether a soft empty grasp may be reported now: always, unless
    /// [`FsmConfig::soft_requires_unsettled_grip`](crate::FsmConfig::soft_requires_unsettled_grip) is set and
    /// the fingers have settled at a steady width.
    fn soft_allowed(&self) -> bool {
        let c = self.config;
        !c.soft_requires_unsettled_grip || !self.window.newer_half_q_settled(c.q_stable_tol)
    }

    /// Soft empty grasp or grasp confirmation, once the window holds only frames since the fingers began to
    /// close and at least half of them saw the target.
    fn lift_decision(&mut self, g: &Grasp, cl: &Closure, obs: &KinematicObs<'_>) -> Option<Event> {
        let c = self.config;
        if !self.window.full_since(cl.frame) {
            return None;
        }
        let (obj, n) = self.window.mean_target()?;
        let ee_z = self.window.mean_ee_z()?;
        if n < c.min_samples() {
            return None;
        }
        // Both rises are window means, so both lag the same way during a lift and stay comparable.
        let dz_e = ee_z - cl.z_e_ref;
        let dz_obj = obj.z - cl.z_obj_ref;
        if dz_e <= c.tau_lift {
            return None;
        }
        // "The object stayed": over the whole window *and* over its newer half. An object slipping in the
        // fingers before the grip holds rises late; the whole-window mean alone read such a lift as an
        // empty grasp (regression test `regression_rim_slip`, from a LIBERO rim grasp).
        let recent_dz_obj = self
            .window
            .newer_half_target_z()
            .map_or(dz_obj, |z| z - cl.z_obj_ref);
        if dz_obj <= c.tau_noise && recent_dz_obj <= c.tau_noise && self.soft_allowed() {
            self.fail(g.target_id, g.target_last);
            return Some(Event::SoftEmptyGrasp {
                at: cl.grasp_point,
                target_id: g.target_id,
                target_at: g.p_enter,
                ee: obs.ee,
            });
        }
        let (q_lo, q_hi) = self.window.q_range()?;
        if dz_obj > c.tau_track && q_lo > c.eps_limit && q_hi - q_lo <= c.q_stable_tol {
            let mean_ee = self
                .window
                .iter()
                .fold(nalgebra::Vector3::zeros(), |a, s| a + s.ee.coords)
                / self.window.iter().count() as f64;
            let q_hold =
                self.window.iter().map(|s| s.q).sum::<f64>() / self.window.iter().count() as f64;
            self.state = State::Transporting(Hold {
                target_id: g.target_id,
                target_last: g.target_last,
                q_hold,
                hold_gap: (mean_ee - obj.coords).norm(),
                release_point: None,
            });
            return Some(Event::GraspConfirmed {
                target_id: g.target_id,
                at: obj,
                grasp_point: cl.grasp_point,
            });
        }
        None
    }
}
