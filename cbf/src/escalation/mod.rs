//! [`Escalation`]: the two-tier hierarchy of §3.4 (stateless push-back first, a persistent zone on
//! a repeat), its flush rules and its phase gate, as one-call hooks for the intervention loop.

use nalgebra::{Point3, Vector3};

use crate::zone::{all_finite, check_inputs};
use crate::{CbfConfig, CbfError, SafetyFilter, Zone};

/// What [`Escalation::record_failure`] decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// A first failure in this region: no zone, only a stateless push-back, which has been
    /// started (see [`Escalation`] for its motion). The fields restate it for logging.
    PushBack {
        /// The failure point the push-back moves away from, metres.
        from: Point3<f64>,
        /// Norm of the push-back's translational action, action units.
        speed: f64,
        /// How many control steps it lasts.
        steps: u32,
    },
    /// A repeat within `repeat_radius` of an earlier failure: a memory trap. A persistent zone of
    /// radius r_safe now sits at this failure's point, and the same push-back has been started so
    /// the end effector leaves the new zone before the filter engages.
    ZoneAdded(Zone),
}

/// The translational action [`Escalation::apply`] chose for this step, tagged with why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// A push-back step overrides the policy (whatever the phase).
    PushBack(Vector3<f64>),
    /// Pre-grasp with zones present: the policy's action through the [`SafetyFilter`].
    Filtered(Vector3<f64>),
    /// Filter bypassed (not pre-grasp, or no zones): the policy's action untouched.
    Passthrough(Vector3<f64>),
}

impl Command {
    /// The translational action to send, in action units.
    pub fn translation(&self) -> Vector3<f64> {
        match *self {
            Self::PushBack(v) | Self::Filtered(v) | Self::Passthrough(v) => v,
        }
    }
}

/// A push-back in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PushBackRun {
    from: Point3<f64>,
    remaining: u32,
    /// Fixed on the first step, from the end effector's position then.
    action: Option<Vector3<f64>>,
}

/// The hierarchical filter's memory: failure points, persistent zones, and a running push-back.
///
/// **Escalation.** [`record_failure`](Self::record_failure)`(at)` remembers `at`. If an earlier
/// failure (since the last flush) lies within `repeat_radius` of it, a zone `Zone { center: at,
/// radius: r_safe }` is added ([`Response::ZoneAdded`]); otherwise only a push-back is started
/// ([`Response::PushBack`]). Every repeat adds a zone at its own point, so a third failure in the
/// region (possible because the filter is bypassed while grasping) widens the forbidden region
/// along a drifting trap rather than being ignored. Zones leave only by a flush.
///
/// **Push-back** (both responses; "stateless" in the paper's sense: it leaves no constraint
/// behind). For `push_back_steps` control steps the translational action
/// is replaced by `push_back_speed · d` (action units; ×0.05 m per step in LIBERO). The unit
/// direction d is fixed on the push-back's first step from the end-effector position e then:
/// with o = horizontal part of (e − at) (z is up), w = min(1, ‖o‖ / r_safe),
/// d = normalise(w cos(θ) ô + sin(θ) ẑ), θ = `push_back_elevation`. So it goes up and away from
/// the failure point at θ above the horizontal once the gripper is r_safe or more to the side,
/// tilting continuously towards straight up as it sits right above the point (no horizontal
/// "away" exists there). Rotation and gripper are the caller's: opening the gripper suits an
/// empty grasp. A new failure during a push-back replaces it with a fresh one. The push-back
/// ignores zones and phase, it is an override.
///
/// **Flushes.** [`on_ee`](Self::on_ee) clears zones and the failure memory when the end effector
/// is within ρ_clear of the true target (so a failure right at the true target never grows into a
/// zone that would block it); a running push-back continues. [`on_placed`](Self::on_placed) and
/// [`flush`](Self::flush) clear everything, push-back included (the next pick begins fresh).
///
/// **Phase gate.** The filter acts only before the grasp:
/// [`active`](Self::active)`(phase_is_pre_grasp)`; [`apply`](Self::apply) does push-back, gate
/// and filter in one call.
#[derive(Debug, Clone, PartialEq)]
pub struct Escalation {
    config: CbfConfig,
    failures: Vec<Point3<f64>>,
    zones: Vec<Zone>,
    push_back: Option<PushBackRun>,
}

impl Default for Escalation {
    /// An empty escalation with [`CbfConfig::default`] (which is valid).
    fn default() -> Self {
        Self {
            config: CbfConfig::default(),
            failures: Vec::new(),
            zones: Vec::new(),
            push_back: None,
        }
    }
}

impl Escalation {
    /// An empty escalation; the config is validated.
    pub fn new(config: CbfConfig) -> Result<Self, CbfError> {
        config.validate()?;
        Ok(Self {
            config,
            failures: Vec::new(),
            zones: Vec::new(),
            push_back: None,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &CbfConfig {
        &self.config
    }

    /// Records a failure at `at` (metres) and escalates; see the type's docs.
    pub fn record_failure(&mut self, at: Point3<f64>) -> Result<Response, CbfError> {
        if !all_finite(&at.coords) {
            return Err(CbfError::NonFinite {
                what: "failure point",
                zone: None,
            });
        }
        let repeat = self
            .failures
            .iter()
            .any(|p| (p - at).norm() <= self.config.repeat_radius);
        let response = if repeat {
            let zone = Zone::new(at, self.config.r_safe)?;
            self.zones.push(zone);
            Response::ZoneAdded(zone)
        } else {
            Response::PushBack {
                from: at,
                speed: self.config.push_back_speed,
                steps: self.config.push_back_steps,
            }
        };
        self.failures.push(at);
        self.push_back = Some(PushBackRun {
            from: at,
            remaining: self.config.push_back_steps,
            action: None,
        });
        Ok(response)
    }

    /// The persistent zones, oldest first.
    pub fn zones(&self) -> &[Zone] {
        &self.zones
    }

    /// Failure points remembered since the last flush, oldest first.
    pub fn failures(&self) -> &[Point3<f64>] {
        &self.failures
    }

    /// Push-back steps still to run (0 when none is running).
    pub fn push_back_remaining(&self) -> u32 {
        self.push_back.map_or(0, |p| p.remaining)
    }

    /// Clears zones, failure memory and any running push-back.
    pub fn flush(&mut self) {
        self.zones.clear();
        self.failures.clear();
        self.push_back = None;
    }

    /// The Placed event: everything is cleared, as the paper does between subtasks.
    pub fn on_placed(&mut self) {
        self.flush();
    }

    /// Per-step ρ_clear rule: when `true_target` is known and ‖ee − target‖ ≤ ρ_clear, zones and
    /// failure memory are cleared (a running push-back is not). Returns whether anything was
    /// cleared.
    pub fn on_ee(
        &mut self,
        ee: &Point3<f64>,
        true_target: Option<Point3<f64>>,
    ) -> Result<bool, CbfError> {
        if !all_finite(&ee.coords) {
            return Err(CbfError::NonFinite {
                what: "end-effector position",
                zone: None,
            });
        }
        let Some(target) = true_target else {
            return Ok(false);
        };
        if !all_finite(&target.coords) {
            return Err(CbfError::NonFinite {
                what: "true target",
                zone: None,
            });
        }
        let near = (ee - target).norm() <= self.config.rho_clear;
        let had = !self.zones.is_empty() || !self.failures.is_empty();
        if near {
            self.zones.clear();
            self.failures.clear();
        }
        Ok(near && had)
    }

    /// Whether the filter acts this step: only in the pre-grasp phase, and only with zones.
    pub fn active(&self, phase_is_pre_grasp: bool) -> bool {
        phase_is_pre_grasp && !self.zones.is_empty()
    }

    /// One control step: a push-back step if one is running, else `filter` on `u` when
    /// [`active`](Self::active), else `u` untouched. `ee` in metres, `u` in action units.
    ///
    /// On `Err` the caller must not send `u`. A zero translation satisfies every zone's condition
    /// whenever `ee` is outside all zones, and the QP can be infeasible only with `ee` inside one,
    /// so stopping (or a fresh push-back via [`record_failure`](Self::record_failure)) is the
    /// safe fallback.
    pub fn apply<F: SafetyFilter + ?Sized>(
        &mut self,
        filter: &mut F,
        ee: &Point3<f64>,
        u: &Vector3<f64>,
        phase_is_pre_grasp: bool,
    ) -> Result<Command, CbfError> {
        check_inputs(ee, u, &[])?;
        if let Some(run) = self.push_back.as_mut() {
            let action = *run
                .action
                .get_or_insert_with(|| push_back_action(&self.config, &run.from, ee));
            run.remaining = run.remaining.saturating_sub(1);
            if run.remaining == 0 {
                self.push_back = None;
            }
            return Ok(Command::PushBack(action));
        }
        if self.active(phase_is_pre_grasp) {
            return Ok(Command::Filtered(filter.filter(ee, u, &self.zones)?));
        }
        Ok(Command::Passthrough(*u))
    }
}

/// The push-back action for failure point `from` and end effector `ee` (see [`Escalation`]).
fn push_back_action(config: &CbfConfig, from: &Point3<f64>, ee: &Point3<f64>) -> Vector3<f64> {
    let offset = ee - from;
    let horizontal = Vector3::new(offset.x, offset.y, 0.0);
    let dist = horizontal.norm();
    let (sin, cos) = config.push_back_elevation.sin_cos();
    let mut dir = Vector3::new(0.0, 0.0, sin);
    if dist > 0.0 {
        let w = (dist / config.r_safe).min(1.0);
        dir += horizontal * (w * cos / dist);
    }
    let norm = dir.norm();
    // Elevation 0 right above the failure point leaves no direction at all: go up.
    let dir = if norm > 1e-12 {
        dir / norm
    } else {
        Vector3::z()
    };
    dir * config.push_back_speed
}

#[cfg(test)]
mod tests;
