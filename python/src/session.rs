//! [`Session`]: the default `Intervention` chain with an optional [`PortableProbe`] and a fixed token layout,
//! taking unchecked caller input. [`Session::check`] turns it into a [`CheckedStep`] or an [`InputError`];
//! [`Session::step`] runs the chain on a checked step and cannot fail. The Python binding checks while it
//! holds the GIL (it reads the caller's arrays) and steps with the GIL released.

use nalgebra::Point3;
use probeact_loop::intervention::{Perception, StepInput};
use probeact_loop::{
    from_config, Action, DefaultIntervention, InterventionConfig, LoopError, StepRecord,
};
use probeact_probe::{Detection, HiddenState, PortableProbe, Probe, ProbeError, TokenLayout};

use crate::input::{self, InputError};

/// The probe of a [`Session`]: a probe file, or none (the caller then passes detections).
#[derive(Debug, Clone, Default)]
pub struct MaybeProbe(pub Option<PortableProbe>);

impl Probe for MaybeProbe {
    fn predict(&self, h: &HiddenState) -> Result<Vec<Detection>, ProbeError> {
        match &self.0 {
            Some(p) => p.predict(h),
            // `Session::check` refuses a hidden state without a probe, so a step never gets here.
            None => Err(ProbeError::Config {
                field: "probe".into(),
                reason: "no probe loaded".into(),
            }),
        }
    }
}

/// This step's perception, checked.
#[derive(Debug, Clone)]
pub enum CheckedPerception {
    /// A hidden state the probe can read.
    Hidden(HiddenState),
    /// The caller's own detections, metres.
    Detections(Vec<Point3<f64>>),
    /// No new frame.
    None,
}

/// One step's input, checked: every number finite, every length right.
#[derive(Debug, Clone)]
pub struct CheckedStep {
    action: Action,
    ee: Point3<f64>,
    gripper_width: f64,
    perception: CheckedPerception,
    place_target: Option<Point3<f64>>,
    true_target: Option<Point3<f64>>,
}

/// A step's input as the caller gave it; [`Session::check`] validates it.
#[derive(Debug, Clone)]
pub struct RawStep<'a> {
    /// The policy's proposed action (7 values, LIBERO convention).
    pub action: &'a [f64],
    /// End effector, metres.
    pub ee: &'a [f64],
    /// Gripper width, metres.
    pub gripper_width: f64,
    /// A hidden state: `tokens × dim` row-major values (moved into the `HiddenState`, not copied).
    pub hidden: Option<(usize, usize, Vec<f32>)>,
    /// The caller's detections (rows of 3), metres.
    pub detections: Option<&'a [Vec<f64>]>,
    /// The subtask's placement target, metres.
    pub place_target: Option<&'a [f64]>,
    /// The subtask's true grasp target, metres (ρ_clear flush).
    pub true_target: Option<&'a [f64]>,
}

/// The ProbeAct chain for one caller: built from a config, stepped on caller input.
pub struct Session {
    chain: DefaultIntervention<MaybeProbe>,
    config: InterventionConfig,
    layout: TokenLayout,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("config", &self.config)
            .field("layout", &self.layout)
            .field("subtask", &self.chain.subtask())
            .finish_non_exhaustive()
    }
}

impl Session {
    /// A chain from `config` for episodes of `subtasks` pick-and-place pairs, reading hidden states laid
    /// out as `layout` with `probe` (or only the caller's detections, without one).
    ///
    /// # Errors
    /// [`LoopError::Config`] when a component rejects its parameters.
    pub fn new(
        probe: Option<PortableProbe>,
        config: InterventionConfig,
        subtasks: usize,
        layout: TokenLayout,
    ) -> Result<Self, LoopError> {
        Ok(Self {
            chain: from_config(MaybeProbe(probe), &config, subtasks)?,
            config,
            layout,
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &InterventionConfig {
        &self.config
    }

    /// The probe, when one was loaded.
    pub fn probe(&self) -> Option<&PortableProbe> {
        self.chain.probe.0.as_ref()
    }

    /// The token layout hidden states are read with.
    pub fn layout(&self) -> &TokenLayout {
        &self.layout
    }

    /// The chain itself.
    pub fn chain(&self) -> &DefaultIntervention<MaybeProbe> {
        &self.chain
    }

    /// A new episode of `subtasks` pairs: every component back to its initial state.
    pub fn reset(&mut self, subtasks: usize) {
        self.chain.reset(subtasks);
    }

    /// Checks one step's input.
    ///
    /// # Errors
    /// [`InputError`] naming the first bad argument: a wrong length, a NaN or infinity, a negative gripper
    /// width, both a hidden state and detections, a hidden state without a probe or of the wrong width or
    /// layout for it.
    pub fn check(&self, raw: RawStep<'_>) -> Result<CheckedStep, InputError> {
        let perception = match (raw.hidden, raw.detections) {
            (Some(_), Some(_)) => {
                return Err(InputError::invalid(
                    "hidden, detections",
                    "pass one perception per step, not both",
                ))
            }
            (Some((tokens, dim, data)), None) => {
                let probe = self.probe().ok_or_else(|| {
                    InputError::invalid(
                        "hidden",
                        "this Intervention has no probe: load one (probe=PATH) or pass detections",
                    )
                })?;
                let h = HiddenState::new(tokens, dim, data, self.layout.clone())
                    .map_err(|e| InputError::invalid("hidden", e.to_string()))?;
                input::hidden_fits(probe, &h)?;
                CheckedPerception::Hidden(h)
            }
            (None, Some(d)) => CheckedPerception::Detections(input::points("detections", d)?),
            (None, None) => CheckedPerception::None,
        };
        let target = |what: &str, v: Option<&[f64]>| v.map(|v| input::point(what, v)).transpose();
        Ok(CheckedStep {
            action: input::vector::<7>("action", raw.action)?,
            ee: input::point("ee", raw.ee)?,
            gripper_width: input::gripper_width(raw.gripper_width)?,
            perception,
            place_target: target("place_target", raw.place_target)?,
            true_target: target("true_target", raw.true_target)?,
        })
    }

    /// One control step on checked input: the action to execute and the step's record.
    pub fn step(&mut self, s: &CheckedStep) -> (Action, StepRecord) {
        let perception = match &s.perception {
            CheckedPerception::Hidden(h) => Perception::Hidden(h),
            CheckedPerception::Detections(d) => Perception::Detections(d),
            CheckedPerception::None => Perception::None,
        };
        self.chain.step(&StepInput {
            ee: s.ee,
            gripper_width: s.gripper_width,
            action: &s.action,
            perception,
            place_target: s.place_target,
            true_target: s.true_target,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn raw<'a>(action: &'a [f64], ee: &'a [f64]) -> RawStep<'a> {
        RawStep {
            action,
            ee,
            gripper_width: 0.08,
            hidden: None,
            detections: None,
            place_target: None,
            true_target: None,
        }
    }

    #[test]
    fn bad_steps_are_errors_and_a_good_one_passes_the_action_through() {
        let s = Session::new(
            None,
            InterventionConfig::default(),
            1,
            TokenLayout::default(),
        )
        .unwrap();
        let a = [0.1, 0.2, -0.3, 0.0, 0.0, 0.0, -1.0];
        let e = s.check(raw(&a[..6], &[0.0; 3])).unwrap_err().to_string();
        assert_eq!(e, "action: expected 7 values, got 6");
        let mut r = raw(&a, &[0.0; 3]);
        r.hidden = Some((1, 4, vec![0.0; 4]));
        let e = s.check(r.clone()).unwrap_err().to_string();
        assert!(e.contains("no probe"), "{e}");
        let dets = [vec![0.0; 3]];
        r.detections = Some(&dets);
        assert!(s.check(r).unwrap_err().to_string().contains("not both"));
        let mut s = s;
        let ok = s.check(raw(&a, &[0.0, 0.0, 1.0])).unwrap();
        let (executed, record) = s.step(&ok);
        assert_eq!(executed, a);
        assert!(record.event.is_none());
    }
}
