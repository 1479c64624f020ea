//! Unit tests of the escalation hierarchy, flush rules, phase gate and push-back motion.

use super::*;
use crate::ClosedForm;

fn esc() -> Escalation {
    match Escalation::new(CbfConfig::default()) {
        Ok(e) => e,
        Err(e) => panic!("default config must be valid: {e}"),
    }
}

fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(x, y, z)
}

/// Runs the push-back to completion, returning its per-step actions.
fn drain_push_back(e: &mut Escalation, ee: Point3<f64>) -> Result<Vec<Vector3<f64>>, CbfError> {
    let mut f = ClosedForm::new(10.0)?;
    let mut out = Vec::new();
    while e.push_back_remaining() > 0 {
        match e.apply(&mut f, &ee, &Vector3::zeros(), true)? {
            Command::PushBack(v) => out.push(v),
            other => panic!("expected a push-back step, got {other:?}"),
        }
    }
    Ok(out)
}

#[test]
fn default_is_the_default_config() {
    assert_eq!(Escalation::default(), esc());
}

#[test]
fn first_failure_pushes_back_and_adds_no_zone() -> Result<(), CbfError> {
    let mut e = esc();
    let r = e.record_failure(p(0.5, 0.1, 0.9))?;
    assert_eq!(
        r,
        Response::PushBack {
            from: p(0.5, 0.1, 0.9),
            speed: 0.5,
            steps: 6
        }
    );
    assert!(e.zones().is_empty());
    assert_eq!(e.push_back_remaining(), 6);
    Ok(())
}

#[test]
fn repeat_within_radius_adds_zone_at_the_new_point() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.5, 0.1, 0.9))?;
    // 4 cm away: within the 5 cm repeat radius.
    let r = e.record_failure(p(0.54, 0.1, 0.9))?;
    let zone = Zone::new(p(0.54, 0.1, 0.9), 0.05)?;
    assert_eq!(r, Response::ZoneAdded(zone));
    assert_eq!(e.zones(), &[zone]);
    // The exit push-back is armed too.
    assert_eq!(e.push_back_remaining(), 6);
    Ok(())
}

#[test]
fn failure_elsewhere_is_another_first_failure() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.5, 0.1, 0.9))?;
    let r = e.record_failure(p(0.5, 0.2, 0.9))?; // 10 cm away
    assert!(matches!(r, Response::PushBack { .. }));
    assert!(e.zones().is_empty());
    assert_eq!(e.failures().len(), 2);
    Ok(())
}

#[test]
fn third_failure_in_region_adds_a_second_zone() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.5, 0.1, 0.9))?;
    e.record_failure(p(0.52, 0.1, 0.9))?;
    let r = e.record_failure(p(0.56, 0.1, 0.9))?; // 4 cm from the second
    assert!(matches!(r, Response::ZoneAdded(z) if z.center == p(0.56, 0.1, 0.9)));
    assert_eq!(e.zones().len(), 2);
    Ok(())
}

#[test]
fn flush_and_placed_clear_everything() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.5, 0.1, 0.9))?;
    e.record_failure(p(0.5, 0.1, 0.9))?;
    e.flush();
    assert!(e.zones().is_empty() && e.failures().is_empty());
    assert_eq!(e.push_back_remaining(), 0);
    // After a flush the same point is a first failure again.
    assert!(matches!(
        e.record_failure(p(0.5, 0.1, 0.9))?,
        Response::PushBack { .. }
    ));
    e.record_failure(p(0.5, 0.1, 0.9))?;
    e.on_placed();
    assert!(e.zones().is_empty() && e.failures().is_empty());
    assert_eq!(e.push_back_remaining(), 0);
    Ok(())
}

#[test]
fn on_ee_flushes_only_within_rho_clear_of_a_known_target() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.5, 0.1, 0.9))?;
    e.record_failure(p(0.5, 0.1, 0.9))?;
    let target = p(0.3, -0.1, 0.9);
    // No target known: nothing happens.
    assert!(!e.on_ee(&target, None)?);
    // 5 cm from the target: outside ρ_clear = 4 cm.
    assert!(!e.on_ee(&p(0.35, -0.1, 0.9), Some(target))?);
    assert_eq!(e.zones().len(), 1);
    // 3 cm: flushed, but the running push-back survives.
    assert!(e.on_ee(&p(0.33, -0.1, 0.9), Some(target))?);
    assert!(e.zones().is_empty() && e.failures().is_empty());
    assert_eq!(e.push_back_remaining(), 6);
    // Nothing left to clear.
    assert!(!e.on_ee(&p(0.33, -0.1, 0.9), Some(target))?);
    Ok(())
}

#[test]
fn phase_gate_bypasses_the_filter_outside_pre_grasp() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.0, 0.0, 0.0))?;
    e.record_failure(p(0.0, 0.0, 0.0))?;
    drain_push_back(&mut e, p(0.0, 0.0, 0.2))?;
    assert!(e.active(true) && !e.active(false));
    let mut f = ClosedForm::new(10.0)?;
    let ee = p(0.1, 0.0, 0.0);
    let u = Vector3::new(-1.0, 0.0, 0.0); // straight at the zone
    assert_eq!(e.apply(&mut f, &ee, &u, false)?, Command::Passthrough(u));
    let Command::Filtered(v) = e.apply(&mut f, &ee, &u, true)? else {
        panic!("pre-grasp with a zone must filter");
    };
    assert!((v - Vector3::new(-0.375, 0.0, 0.0)).norm() < 1e-12);
    // No zones: the gate is closed even before the grasp.
    e.flush();
    assert!(!e.active(true));
    assert_eq!(e.apply(&mut f, &ee, &u, true)?, Command::Passthrough(u));
    Ok(())
}

#[test]
fn push_back_goes_straight_up_above_the_failure_point() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.5, 0.1, 0.9))?;
    let steps = drain_push_back(&mut e, p(0.5, 0.1, 0.95))?;
    assert_eq!(steps.len(), 6);
    for v in steps {
        assert!((v - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-12);
    }
    Ok(())
}

#[test]
fn push_back_is_up_and_away_at_the_elevation_when_offset() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.5, 0.1, 0.9))?;
    // 10 cm in −y of the failure point (≥ r_safe): 45° up, away along −y, speed 0.5.
    let steps = drain_push_back(&mut e, p(0.5, 0.0, 0.9))?;
    let h = 0.5 * std::f64::consts::FRAC_1_SQRT_2;
    for v in &steps {
        assert!((v - Vector3::new(0.0, -h, h)).norm() < 1e-12);
    }
    // Half of r_safe to the side: w = 0.5, steeper than 45°.
    let mut e = esc();
    e.record_failure(p(0.5, 0.1, 0.9))?;
    let v = drain_push_back(&mut e, p(0.525, 0.1, 0.9))?[0];
    assert!((v.norm() - 0.5).abs() < 1e-12);
    assert!(v.x > 0.0 && v.z > v.x && v.y.abs() < 1e-15);
    assert!((v.x / v.z - 0.5).abs() < 1e-12);
    Ok(())
}

#[test]
fn push_back_direction_is_fixed_on_its_first_step() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.0, 0.0, 0.0))?;
    let mut f = ClosedForm::new(10.0)?;
    let first = e.apply(&mut f, &p(0.0, -0.1, 0.0), &Vector3::zeros(), true)?;
    let later = e.apply(&mut f, &p(0.3, 0.3, 0.3), &Vector3::zeros(), true)?;
    assert_eq!(first, later);
    Ok(())
}

#[test]
fn new_failure_replaces_a_running_push_back() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.0, 0.0, 0.0))?;
    let mut f = ClosedForm::new(10.0)?;
    e.apply(&mut f, &p(0.0, 0.0, 0.1), &Vector3::zeros(), true)?;
    assert_eq!(e.push_back_remaining(), 5);
    e.record_failure(p(1.0, 0.0, 0.0))?;
    assert_eq!(e.push_back_remaining(), 6);
    Ok(())
}

#[test]
fn after_push_back_the_policy_acts_again() -> Result<(), CbfError> {
    let mut e = esc();
    e.record_failure(p(0.0, 0.0, 0.0))?;
    drain_push_back(&mut e, p(0.0, 0.0, 0.1))?;
    let mut f = ClosedForm::new(10.0)?;
    let u = Vector3::new(0.1, 0.2, 0.3);
    assert_eq!(
        e.apply(&mut f, &p(0.0, 0.0, 0.1), &u, true)?,
        Command::Passthrough(u)
    );
    Ok(())
}

#[test]
fn bad_inputs_are_errors() -> Result<(), CbfError> {
    let mut e = esc();
    let nan = p(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        e.record_failure(nan),
        Err(CbfError::NonFinite { .. })
    ));
    assert!(e.failures().is_empty());
    assert!(e.on_ee(&nan, None).is_err());
    assert!(e.on_ee(&p(0.0, 0.0, 0.0), Some(nan)).is_err());
    let mut f = ClosedForm::new(10.0)?;
    let bad_u = Vector3::new(0.0, f64::INFINITY, 0.0);
    assert!(e.apply(&mut f, &p(0.0, 0.0, 0.0), &bad_u, true).is_err());
    let bad = CbfConfig {
        r_safe: 0.0,
        ..CbfConfig::default()
    };
    assert!(Escalation::new(bad).is_err());
    Ok(())
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    fn near_point() -> impl Strategy<Value = Point3<f64>> {
        // A 20 cm cube: repeats (≤ 5 cm) are common but not universal.
        (0.0..0.2f64, 0.0..0.2f64, 0.0..0.2f64).prop_map(|(x, y, z)| Point3::new(x, y, z))
    }

    proptest! {
        /// A zone appears exactly for failures with an earlier one within the repeat radius,
        /// centred on the new failure; every push-back has the configured speed and rises.
        #[test]
        fn zones_are_exactly_the_repeats(
            points in prop::collection::vec(near_point(), 1..12),
            ee in near_point(),
        ) {
            let mut e = esc();
            let mut f = ClosedForm::new(10.0).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let mut expected = Vec::new();
            for (k, &at) in points.iter().enumerate() {
                let repeat = points[..k].iter().any(|p| (p - at).norm() <= 0.05);
                let r = e.record_failure(at).map_err(|e| TestCaseError::fail(e.to_string()))?;
                if repeat {
                    expected.push(Zone { center: at, radius: 0.05 });
                    prop_assert_eq!(r, Response::ZoneAdded(Zone { center: at, radius: 0.05 }));
                } else {
                    let is_push_back = matches!(r, Response::PushBack { .. });
                    prop_assert!(is_push_back, "expected a push-back, got {:?}", r);
                }
                let cmd = e
                    .apply(&mut f, &ee, &Vector3::zeros(), true)
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                let Command::PushBack(v) = cmd else {
                    return Err(TestCaseError::fail("a failure must start a push-back"));
                };
                prop_assert!((v.norm() - 0.5).abs() < 1e-12);
                prop_assert!(v.z >= 0.5 * std::f64::consts::FRAC_1_SQRT_2 - 1e-12);
            }
            prop_assert_eq!(e.zones(), &expected[..]);
            e.flush();
            prop_assert!(e.zones().is_empty() && e.failures().is_empty());
        }
    }
}
