//! Simulator ground truth the chain never sees: the objects of interest (what the probe is trained to find
//! and the oracle reports), and the grasp-attempt scoring of [`super::record::GraspAttempt`].

use nalgebra::Point3;
use probeact_fsm::Event;
use probeact_sim_libero::Env;

use super::record::GraspAttempt;
use crate::error::EvalError;
use crate::policy::expert::scene::site;

/// Where a goal's second argument lives.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Place {
    Instance(String),
    Site(String),
}

/// The (pick object, place target) pairs of a task's goal, in BDDL order: what the probe must locate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Interests {
    pairs: Vec<(String, Option<Place>)>,
}

impl Interests {
    /// Reads the goal atoms of `env`'s task. An atom whose first argument is not an object (a fixture state
    /// such as `Open drawer`) contributes nothing.
    pub fn of(env: &Env) -> Self {
        let mut pairs = Vec::new();
        for a in env.goal_atoms() {
            let Some(obj) = a.args.first() else { continue };
            if !env.problem.is_object(obj) {
                continue;
            }
            let place = a.args.get(1).and_then(|p| {
                if env.scene.instance(p).is_some() {
                    Some(Place::Instance(p.clone()))
                } else if env.scene.site(p).is_some() {
                    Some(Place::Site(p.clone()))
                } else {
                    None
                }
            });
            pairs.push((obj.clone(), place));
        }
        Self { pairs }
    }

    /// Number of pick objects.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Whether the goal names no object to pick.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Names of every object of interest, pick objects first, then the place targets, without repeats.
    pub fn names(&self) -> Vec<String> {
        let mut out: Vec<String> = self.pairs.iter().map(|p| p.0.clone()).collect();
        for (_, place) in &self.pairs {
            let n = match place {
                Some(Place::Instance(n) | Place::Site(n)) => n,
                None => continue,
            };
            if !out.contains(n) {
                out.push(n.clone());
            }
        }
        out
    }

    /// The true position of subtask `i`'s pick object now.
    pub fn pick(&self, obs: &probeact_sim_libero::Observation, i: usize) -> Option<Point3<f64>> {
        let name = &self.pairs.get(i)?.0;
        obs.objects.get(name).map(|p| Point3::from(*p))
    }

    /// The true positions of every object of interest (order of [`names`](Self::names)).
    ///
    /// # Errors
    /// [`EvalError::Unsupported`] if a named site is missing from the model.
    pub fn positions(
        &self,
        env: &Env,
        obs: &probeact_sim_libero::Observation,
    ) -> Result<Vec<Point3<f64>>, EvalError> {
        let mut out = Vec::new();
        for name in self.names() {
            if let Some(p) = obs.objects.get(&name) {
                out.push(Point3::from(*p));
            } else {
                out.push(site(env, &name)?.pos);
            }
        }
        Ok(out)
    }
}

/// Scores grasp attempts from the per-step close command, the pick object's true height, the end
/// effector's height and the chain's events.
#[derive(Debug, Clone, Default)]
pub struct AttemptScorer {
    open: Option<Open>,
    done: Vec<GraspAttempt>,
}

#[derive(Debug, Clone)]
struct Open {
    step: usize,
    obj_z0: f64,
    obj_z_max: f64,
    ee_z0: f64,
    ee_z_max: f64,
    empty_at: Option<usize>,
    grasp: bool,
}

/// Rise that counts as lifted, metres (the state machine's τ_lift).
pub const LIFT_M: f64 = 0.03;

impl AttemptScorer {
    /// One control step: `close` is the executed gripper command, heights after the step, `event` the chain's.
    pub fn step(
        &mut self,
        step: usize,
        close: bool,
        obj_z: Option<f64>,
        ee_z: f64,
        event: Option<&Event>,
    ) {
        match (&mut self.open, close) {
            (None, true) => {
                let z = obj_z.unwrap_or(f64::NAN);
                self.open = Some(Open {
                    step,
                    obj_z0: z,
                    obj_z_max: z,
                    ee_z0: ee_z,
                    ee_z_max: ee_z,
                    empty_at: None,
                    grasp: false,
                });
            }
            (Some(_), false) => self.finish(step),
            _ => {}
        }
        if let Some(o) = &mut self.open {
            if let Some(z) = obj_z {
                o.obj_z_max = o.obj_z_max.max(z);
            }
            o.ee_z_max = o.ee_z_max.max(ee_z);
            match event {
                Some(Event::HardEmptyGrasp { .. } | Event::SoftEmptyGrasp { .. }) => {
                    o.empty_at.get_or_insert(step);
                }
                Some(Event::GraspConfirmed { .. }) => o.grasp = true,
                _ => {}
            }
        }
    }

    /// Closes the attempt in progress at `end`.
    pub fn finish(&mut self, end: usize) {
        if let Some(o) = self.open.take() {
            self.done.push(GraspAttempt {
                step: o.step,
                end,
                lifted: o.obj_z_max - o.obj_z0 >= LIFT_M,
                ee_lifted: o.ee_z_max - o.ee_z0 >= LIFT_M,
                detected_empty: o.empty_at.is_some(),
                detected_grasp: o.grasp,
                detect_delay: o.empty_at.map(|s| s - o.step),
            });
        }
    }

    /// Every attempt, the open one closed at `end`.
    pub fn into_attempts(mut self, end: usize) -> Vec<GraspAttempt> {
        self.finish(end);
        self.done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_close_with_a_lift_is_scored_empty_and_a_carry_is_lifted() {
        let mut s = AttemptScorer::default();
        // Attempt 1: close at step 2, the arm rises 5 cm, the object stays: empty.
        for k in 0..10 {
            let ee = 1.0 + if k > 3 { 0.05 } else { 0.0 };
            s.step(k, (2..8).contains(&k), Some(0.9), ee, None);
        }
        // Attempt 2: close at step 10, both rise.
        for k in 10..20 {
            let up = if k > 12 { 0.05 } else { 0.0 };
            s.step(k, true, Some(0.9 + up), 1.0 + up, None);
        }
        let a = s.into_attempts(20);
        assert_eq!(a.len(), 2);
        assert!(!a[0].lifted && a[0].ee_lifted && a[0].step == 2 && a[0].end == 8);
        assert!(a[1].lifted && a[1].end == 20);
    }
}
