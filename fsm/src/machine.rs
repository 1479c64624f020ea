//! [`KinematicFsm`]: the state machine's state, the per-frame driver and the Pre-grasp phase.

use nalgebra::Point3;

use crate::obs::is_finite;
use crate::window::{Sample, Window};
use crate::{Detector, Event, FsmConfig, FsmError, KinematicObs, Phase};

/// What Grasping remembers (paper: "the target's identity, its starting position p_enter, and the starting
/// end-effector height z_enter").
#[derive(Debug, Clone, Copy)]
pub(crate) struct Grasp {
    pub target_id: u64,
    /// Where the target was last seen.
    pub target_last: Point3<f64>,
    pub p_enter: Point3<f64>,
    pub z_enter: f64,
    /// Widest gripper width since (and just before) entering: closure is measured from it.
    pub q_open_ref: f64,
    /// Running sum and count of the target's height before the fingers close: its baseline.
    pub base_sum: f64,
    pub base_n: u32,
    pub closure: Option<Closure>,
    /// Beyond this distance from the target, Grasping is left: ρ_exit, or for a closing entry from farther
    /// than ρ_enter, the entry distance plus the ρ_exit − ρ_enter hysteresis.
    pub exit_radius: f64,
}

/// The fingers began to close: the reference point of every relative measurement that follows.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Closure {
    pub frame: u64,
    /// End-effector position on the first closing frame: the grasp point.
    pub grasp_point: Point3<f64>,
    /// Lowest end-effector height since: lifts are measured from the bottom of the descent (with
    /// [`FsmConfig::lift_from_closed`](crate::FsmConfig::lift_from_closed), since the fingers stopped closing).
    pub z_e_ref: f64,
    /// Mean target height before the fingers closed.
    pub z_obj_ref: f64,
    /// Narrowest width since: reopening is measured from it.
    pub q_min: f64,
}

/// The initial grasping state recorded on Pre-grasp → Grasping (paper §3.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    /// Tracker id of the target.
    pub target_id: u64,
    /// The target's position on entry, metres.
    pub p_enter: Point3<f64>,
    /// The end-effector's height on entry, metres. Kept for inspection; lifts are measured from the lowest
    /// end-effector height after the fingers begin to close (crate docs say why).
    pub z_enter: f64,
}

/// What Transporting remembers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Hold {
    pub target_id: u64,
    pub target_last: Point3<f64>,
    /// Gripper width while holding (window mean at confirmation): q_hold.
    pub q_hold: f64,
    /// End-effector to object distance while holding (window means at confirmation).
    pub hold_gap: f64,
    /// Where the end-effector was when the gripper opened, while it stays open.
    pub release_point: Option<Point3<f64>>,
}

#[derive(Debug, Clone, Copy)]
pub(crate) enum State {
    PreGrasp,
    Grasping(Grasp),
    Transporting(Hold),
}

/// The paper's object-agnostic kinematic state machine (§3.3). See the crate docs for the transitions and
/// [`FsmConfig`] for the thresholds.
///
/// Besides the paper's rules it keeps a *blacklist* for multi-step tasks (§3.5): ids set by the caller
/// ([`set_blacklist`](Self::set_blacklist)) and, after each Placed, the placed object's id and resting place;
/// blacklisted objects are never grasp targets. And after a failure it *disarms* that target until the
/// end-effector has backed away by ρ_exit, so one failed grasp is reported once, not on every frame the
/// end-effector lingers.
#[derive(Debug, Clone)]
pub struct KinematicFsm {
    pub(crate) config: FsmConfig,
    pub(crate) state: State,
    pub(crate) frame: u64,
    pub(crate) window: Window,
    /// The last failure's target and where it was last seen, until the end-effector backs away.
    pub(crate) disarmed: Option<(u64, Point3<f64>)>,
    /// The narrowest gripper width since the last failure, while its target is disarmed
    /// ([`FsmConfig::rearm_on_reopen`]).
    pub(crate) disarmed_q_min: f64,
    blacklist: Vec<u64>,
    placed: Vec<Point3<f64>>,
    skipped_frames: u64,
    skipped_objects: u64,
}

impl KinematicFsm {
    /// A machine in `PreGrasp` with the given thresholds.
    ///
    /// # Errors
    /// [`FsmError::InvalidConfig`] if the configuration fails [`FsmConfig::validate`].
    pub fn new(config: FsmConfig) -> Result<Self, FsmError> {
        config.validate()?;
        Ok(Self {
            config,
            state: State::PreGrasp,
            frame: 0,
            window: Window::new(config.window),
            disarmed: None,
            disarmed_q_min: f64::INFINITY,
            blacklist: Vec::new(),
            placed: Vec::new(),
            skipped_frames: 0,
            skipped_objects: 0,
        })
    }

    /// The thresholds in use.
    #[must_use]
    pub fn config(&self) -> &FsmConfig {
        &self.config
    }

    /// The current target's tracker id (Grasping and Transporting).
    #[must_use]
    pub fn target(&self) -> Option<u64> {
        match self.state {
            State::PreGrasp => None,
            State::Grasping(g) => Some(g.target_id),
            State::Transporting(h) => Some(h.target_id),
        }
    }

    /// What the machine recorded on entering Grasping (the paper's target id, `p_enter`, `z_enter`), while
    /// in Grasping.
    #[must_use]
    pub fn entry(&self) -> Option<Entry> {
        match self.state {
            State::Grasping(g) => Some(Entry {
                target_id: g.target_id,
                p_enter: g.p_enter,
                z_enter: g.z_enter,
            }),
            State::PreGrasp | State::Transporting(_) => None,
        }
    }

    /// Replaces the caller-set blacklist: these tracker ids are never grasp targets.
    pub fn set_blacklist(&mut self, ids: impl IntoIterator<Item = u64>) {
        self.blacklist.clear();
        self.blacklist.extend(ids);
    }

    /// Blacklisted ids (set by the caller or added by Placed).
    #[must_use]
    pub fn blacklist(&self) -> &[u64] {
        &self.blacklist
    }

    /// Resting places of objects placed so far; tracks within `placed_exclusion_radius` are not targets.
    #[must_use]
    pub fn placed_points(&self) -> &[Point3<f64>] {
        &self.placed
    }

    /// Forgets the blacklist and the placed points (keeps the phase).
    pub fn clear_blacklist(&mut self) {
        self.blacklist.clear();
        self.placed.clear();
    }

    /// Frames [`Detector::observe`] skipped since the last reset (the episode) because the end-effector or
    /// gripper width was not finite.
    #[must_use]
    pub fn skipped_frames(&self) -> u64 {
        self.skipped_frames
    }

    /// Objects [`Detector::observe`] ignored since the last reset because their position was not finite.
    #[must_use]
    pub fn skipped_objects(&self) -> u64 {
        self.skipped_objects
    }

    /// Like [`Detector::observe`], but a non-finite number anywhere in the observation is an error and
    /// leaves the machine unchanged.
    ///
    /// # Errors
    /// [`FsmError::NonFiniteObservation`] naming the first offending field.
    pub fn try_observe(&mut self, obs: &KinematicObs<'_>) -> Result<Option<Event>, FsmError> {
        let bad = |field, index| Err(FsmError::NonFiniteObservation { field, index });
        if !is_finite(&obs.ee) {
            return bad("ee", None);
        }
        if !obs.gripper_width.is_finite() {
            return bad("gripper_width", None);
        }
        if let Some(i) = obs.objects.iter().position(|o| !is_finite(&o.position)) {
            return bad("objects", Some(i));
        }
        if obs.place_target.is_some_and(|p| !is_finite(&p)) {
            return bad("place_target", None);
        }
        Ok(self.observe(obs))
    }

    fn step(&mut self, obs: &KinematicObs<'_>) -> Option<Event> {
        self.frame += 1;
        let target = self.target().and_then(|id| obs.find(id));
        self.window.push(Sample {
            frame: self.frame,
            ee: obs.ee,
            q: obs.gripper_width,
            target,
        });
        match self.state {
            State::PreGrasp => self.pre_grasp(obs),
            State::Grasping(g) => self.grasping(g, obs),
            State::Transporting(h) => self.transporting(h, obs),
        }
    }

    /// Pre-grasp → Grasping when the end-effector is within ρ_enter of an eligible object, or (closing entry,
    /// [`FsmConfig::close_enter_radius`]) when the fingers begin to close within that radius of one.
    fn pre_grasp(&mut self, obs: &KinematicObs<'_>) -> Option<Event> {
        let c = self.config;
        if let Some((id, last)) = self.disarmed {
            let last = obs.find(id).unwrap_or(last);
            self.disarmed_q_min = self.disarmed_q_min.min(obs.gripper_width);
            let reopened =
                c.rearm_on_reopen && obs.gripper_width >= self.disarmed_q_min + 2.0 * c.close_delta;
            self.disarmed = (nalgebra::distance(&obs.ee, &last) <= c.rho_exit && !reopened)
                .then_some((id, last));
        }
        let q_open_ref = self.window.max_q().unwrap_or(obs.gripper_width);
        let closing = obs.gripper_width <= q_open_ref - c.close_delta;
        let (id, p, d) = self.nearest_candidate(obs).filter(|&(_, _, d)| {
            d <= c.rho_enter
                || (closing && c.close_enter_radius > c.rho_enter && d <= c.close_enter_radius)
        })?;
        let mut grasp = self.enter(id, p, obs, q_open_ref);
        if d > c.rho_enter {
            grasp.exit_radius = d + (c.rho_exit - c.rho_enter);
        }
        // The same frame may already be a closing one (the fingers began closing just outside ρ_enter).
        self.grasping(grasp, obs)
    }

    /// Starts (or restarts, on a target switch) Grasping on object `id` at `p`.
    pub(crate) fn enter(
        &mut self,
        id: u64,
        p: Point3<f64>,
        obs: &KinematicObs<'_>,
        q_open_ref: f64,
    ) -> Grasp {
        if let Some(latest) = self.window.latest_mut() {
            latest.target = Some(p);
        }
        Grasp {
            target_id: id,
            target_last: p,
            p_enter: p,
            z_enter: obs.ee.z,
            q_open_ref,
            base_sum: 0.0,
            base_n: 0,
            closure: None,
            exit_radius: self.config.rho_exit,
        }
    }

    /// The nearest object that may become a target: (id, position, distance to the end-effector).
    pub(crate) fn nearest_candidate(
        &self,
        obs: &KinematicObs<'_>,
    ) -> Option<(u64, Point3<f64>, f64)> {
        obs.objects
            .iter()
            .filter(|o| is_finite(&o.position))
            .filter(|o| !self.blacklist.contains(&o.id))
            .filter(|o| self.disarmed.is_none_or(|(id, _)| id != o.id))
            .filter(|o| {
                let r = self.config.placed_exclusion_radius;
                self.placed
                    .iter()
                    .all(|p| nalgebra::distance(p, &o.position) > r)
            })
            .map(|o| (o.id, o.position, nalgebra::distance(&obs.ee, &o.position)))
            .min_by(|a, b| a.2.total_cmp(&b.2))
    }

    /// After a failure: back to Pre-grasp, with the target disarmed until the end-effector backs away.
    pub(crate) fn fail(&mut self, target_id: u64, target_last: Point3<f64>) {
        self.state = State::PreGrasp;
        self.disarmed = Some((target_id, target_last));
        self.disarmed_q_min = f64::INFINITY;
    }

    /// After Placed: back to Pre-grasp, with the object's id and resting place blacklisted.
    pub(crate) fn placed(&mut self, target_id: u64, at: Point3<f64>) {
        self.state = State::PreGrasp;
        if !self.blacklist.contains(&target_id) {
            self.blacklist.push(target_id);
        }
        self.placed.push(at);
    }
}

impl Default for KinematicFsm {
    /// A machine with [`FsmConfig::default`], which always validates.
    fn default() -> Self {
        let config = FsmConfig::default();
        Self {
            config,
            state: State::PreGrasp,
            frame: 0,
            window: Window::new(config.window),
            disarmed: None,
            disarmed_q_min: f64::INFINITY,
            blacklist: Vec::new(),
            placed: Vec::new(),
            skipped_frames: 0,
            skipped_objects: 0,
        }
    }
}

impl Detector for KinematicFsm {
    fn observe(&mut self, obs: &KinematicObs<'_>) -> Option<Event> {
        if !is_finite(&obs.ee) || !obs.gripper_width.is_finite() {
            self.skipped_frames += 1;
            return None;
        }
        self.skipped_objects += obs
            .objects
            .iter()
            .filter(|o| !is_finite(&o.position))
            .count() as u64;
        // A non-finite placement target is as good as an unknown one.
        let place_target = obs.place_target.filter(is_finite);
        self.step(&KinematicObs {
            place_target,
            ..*obs
        })
    }

    fn phase(&self) -> Phase {
        match self.state {
            State::PreGrasp => Phase::PreGrasp,
            State::Grasping(_) => Phase::Grasping,
            State::Transporting(_) => Phase::Transporting,
        }
    }

    fn target(&self) -> Option<u64> {
        KinematicFsm::target(self)
    }

    fn set_blacklist(&mut self, ids: &[u64]) {
        KinematicFsm::set_blacklist(self, ids.iter().copied());
    }

    fn reset(&mut self) {
        // A new episode: nothing carries over, not even the blacklist.
        self.state = State::PreGrasp;
        self.frame = 0;
        self.window.clear();
        self.disarmed = None;
        self.disarmed_q_min = f64::INFINITY;
        self.clear_blacklist();
        self.skipped_frames = 0;
        self.skipped_objects = 0;
    }
}
