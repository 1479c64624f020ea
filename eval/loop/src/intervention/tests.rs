#![allow(clippy::unwrap_used)]
use super::*;
use probeact_cbf::CbfConfig;
use probeact_cbf::CbfError;
use probeact_probe::FixedProbe;
use proptest::prelude::*;

/// A filter that always fails: a stand-in for an infeasible QP, to test the stop rule.
struct FailingFilter;

impl SafetyFilter for FailingFilter {
    fn filter(
        &mut self,
        _x: &Point3<f64>,
        _u: &Vector3<f64>,
        _zones: &[Zone],
    ) -> Result<Vector3<f64>, CbfError> {
        Err(CbfError::NonFinite {
            what: "stand-in failure",
            zone: None,
        })
    }
}

fn chain<F: SafetyFilter>(
    filter: F,
) -> Intervention<FixedProbe, HungarianTracker, KinematicFsm, F> {
    Intervention::new(
        FixedProbe::default(),
        HungarianTracker::default(),
        KinematicFsm::default(),
        Escalation::new(CbfConfig::default()).unwrap(),
        filter,
        Gate::UntilClose,
        1,
    )
}

fn input<'a>(ee: Point3<f64>, action: &'a Action, objects: &'a [Point3<f64>]) -> StepInput<'a> {
    StepInput {
        ee,
        gripper_width: 0.08,
        action,
        perception: Perception::Detections(objects),
        place_target: None,
        true_target: None,
    }
}

proptest! {
    /// With nothing fired the executed action is the policy's, bit for bit, even outside the box.
    #[test]
    fn untouched_until_something_fires(
        steps in prop::collection::vec((prop::array::uniform7(-1.5f64..1.5), -0.3f64..0.3, -0.3f64..0.3), 1..40)
    ) {
        let mut c = chain(ClosedForm::new(10.0).unwrap());
        let objects = [Point3::new(0.0, 0.1, 0.9)];
        for (mut a, x, y) in steps {
            a[6] = -1.0; // gripper open: no grasp, so no failure can fire
            let (out, rec) = c.step(&input(Point3::new(x, y, 1.1), &a, &objects));
            prop_assert_eq!(out.map(f64::to_bits), a.map(f64::to_bits));
            prop_assert_eq!(rec.command, CommandKind::Passthrough);
            prop_assert_eq!(rec.correction, 0.0);
        }
        prop_assert!(!c.fired());
    }
}

#[test]
fn a_failing_filter_sends_zero_translation_and_keeps_rotation_and_gripper() {
    let mut c = chain(FailingFilter);
    let trap = Point3::new(0.0, 0.0, 0.95);
    c.escalation.record_failure(trap).unwrap();
    c.escalation.record_failure(trap).unwrap();
    assert_eq!(c.escalation.zones().len(), 1);
    let a: Action = [0.0, 0.0, -1.0, 0.1, 0.2, 0.3, -1.0];
    let ee = Point3::new(0.0, 0.0, 1.1);
    let mut kinds = Vec::new();
    for _ in 0..20 {
        let (out, rec) = c.step(&input(ee, &a, &[]));
        if rec.command == CommandKind::Stopped {
            assert_eq!(&out[..3], &[0.0, 0.0, 0.0]);
            assert_eq!(&out[3..], &a[3..]);
            let fault = rec.error.as_ref().unwrap();
            assert_eq!(fault.stage, FaultStage::Filter);
            assert!(fault.to_string().contains("zero translation"));
        }
        kinds.push(rec.command);
    }
    assert_eq!(kinds[0], CommandKind::PushBack);
    assert_eq!(kinds.last(), Some(&CommandKind::Stopped), "{kinds:?}");
}

#[test]
fn filtered_actions_are_scaled_into_the_box_as_a_whole() {
    let v = into_box(Vector3::new(2.0, -1.0, 0.5));
    assert_eq!(v, Vector3::new(1.0, -0.5, 0.25));
    let w = Vector3::new(0.3, -1.0, 0.99);
    assert_eq!(into_box(w), w);
}

#[test]
fn reset_forgets_zones_push_back_and_subtasks() {
    let mut c = chain(ClosedForm::new(10.0).unwrap());
    let trap = Point3::new(0.0, 0.0, 0.95);
    c.escalation.record_failure(trap).unwrap();
    c.escalation.record_failure(trap).unwrap();
    c.reset(2);
    assert!(c.escalation.zones().is_empty());
    assert_eq!(c.escalation.push_back_remaining(), 0);
    assert_eq!(c.subtask(), 0);
    let a: Action = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0];
    let (out, rec) = c.step(&input(Point3::new(0.0, 0.0, 1.1), &a, &[]));
    assert_eq!(out, a);
    assert_eq!(rec.command, CommandKind::Passthrough);
}

/// A probe that always fails: a stand-in for a probe file of the wrong dimension.
struct BrokenProbe;

impl Probe for BrokenProbe {
    fn predict(
        &self,
        _h: &HiddenState,
    ) -> Result<Vec<probeact_probe::Detection>, probeact_probe::ProbeError> {
        Err(probeact_probe::ProbeError::Shape {
            what: "probe input".into(),
            expected: "512".into(),
            got: "4".into(),
        })
    }
}

#[test]
fn a_probe_error_is_recorded_as_a_frame_without_detections() {
    let mut c = Intervention::new(
        BrokenProbe,
        HungarianTracker::default(),
        KinematicFsm::default(),
        Escalation::new(CbfConfig::default()).unwrap(),
        ClosedForm::new(10.0).unwrap(),
        Gate::UntilClose,
        1,
    );
    let h = HiddenState::new(1, 4, vec![0.0; 4], probeact_probe::TokenLayout::default()).unwrap();
    let a: Action = [0.1, 0.0, -0.2, 0.0, 0.0, 0.0, -1.0];
    let (out, rec) = c.step(&StepInput {
        perception: Perception::Hidden(&h),
        ..input(Point3::new(0.0, 0.0, 1.1), &a, &[])
    });
    assert_eq!(out, a);
    assert!(rec.detections.is_empty());
    assert_eq!(rec.error.as_ref().unwrap().stage, FaultStage::Probe);
    assert!(rec
        .error
        .as_ref()
        .unwrap()
        .to_string()
        .starts_with("probe:"));
}

#[test]
fn the_probes_confidences_are_recorded_with_its_detections_and_stay_out_of_the_json() {
    let probe = FixedProbe {
        detections: vec![
            probeact_probe::Detection {
                position: Point3::new(0.1, 0.0, 0.9),
                confidence: 0.93,
            },
            probeact_probe::Detection {
                position: Point3::new(-0.1, 0.0, 0.9),
                confidence: 0.61,
            },
        ],
    };
    let mut c = Intervention::new(
        probe,
        HungarianTracker::default(),
        KinematicFsm::default(),
        Escalation::new(CbfConfig::default()).unwrap(),
        ClosedForm::new(10.0).unwrap(),
        Gate::UntilClose,
        1,
    );
    let h = HiddenState::new(1, 4, vec![0.0; 4], probeact_probe::TokenLayout::default()).unwrap();
    let a: Action = [0.0; 7];
    let (_, rec) = c.step(&StepInput {
        perception: Perception::Hidden(&h),
        ..input(Point3::new(0.0, 0.0, 1.1), &a, &[])
    });
    assert_eq!(rec.detections, vec![[0.1, 0.0, 0.9], [-0.1, 0.0, 0.9]]);
    assert_eq!(rec.confidences, vec![0.93, 0.61]);
    // Traces and the Python package's records keep their format: the field is not serialised.
    let json = serde_json::to_value(&rec).unwrap();
    assert!(json.get("confidences").is_none(), "{json}");
    // The caller's own detections (the oracle) carry no confidence.
    let objects = [Point3::new(0.1, 0.0, 0.9)];
    let (_, rec) = c.step(&input(Point3::new(0.0, 0.0, 1.1), &a, &objects));
    assert_eq!((rec.detections.len(), rec.confidences.len()), (1, 0));
}

#[test]
fn only_new_frames_feed_the_tracker() {
    let mut c = chain(ClosedForm::new(10.0).unwrap());
    let a: Action = [0.0; 7];
    let objects = [Point3::new(0.1, 0.0, 0.9), Point3::new(-0.1, 0.0, 0.9)];
    let (_, rec) = c.step(&input(Point3::new(0.0, 0.0, 1.1), &a, &objects));
    assert_eq!(rec.detections.len(), 2);
    assert_eq!(rec.tracks.iter().filter(|t| t.seen).count(), 2);
    for _ in 0..10 {
        let (_, rec) = c.step(&StepInput {
            perception: Perception::None,
            ..input(Point3::new(0.0, 0.0, 1.1), &a, &objects)
        });
        assert!(rec.detections.is_empty());
        assert_eq!(
            rec.tracks.len(),
            2,
            "no new frame: tracks are kept, not aged"
        );
    }
}
