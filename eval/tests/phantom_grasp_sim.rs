//! The ProbeAct chain on a real LIBERO scene: the scripted expert forced into a phantom grasp (every grasp
//! point shifted 6 cm, so it closes beside the bowl and returns to the same spot on every retry).
//! Perception is the simulator oracle (the expert has no hidden states); both arms run the same episode.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Vector3;
use probeact_eval::benchmark::{
    run_arm, Arm, EpisodeRecord, EpisodeSpec, PerceptionSource, RunConfig,
};
use probeact_eval::episode::{episode_seed, run_episode, EpisodeConfig};
use probeact_eval::intervention::{from_config, InterventionConfig};
use probeact_eval::policy::expert::{ExpertConfig, ExpertFault, ScriptedExpert};
use probeact_probe::FixedProbe;
use probeact_sim_libero::{DataPaths, Env, EnvConfig, Suite};

const MAX_STEPS: usize = 200;

fn expert() -> ScriptedExpert {
    ScriptedExpert::new(ExpertConfig {
        fault: Some(ExpertFault::GraspOffset(Vector3::new(0.06, 0.0, 0.0))),
        ..ExpertConfig::default()
    })
}

fn arm(arm: Arm) -> EpisodeRecord {
    let mut env = Env::new(
        &DataPaths::from_env(),
        Suite::Spatial,
        "0",
        EnvConfig::default(),
    )
    .unwrap();
    let mut chain = from_config(FixedProbe::default(), &InterventionConfig::default(), 1).unwrap();
    let spec = EpisodeSpec {
        id: 0,
        init: 15,
        seed: episode_seed(7, 0, 15),
        category: "none".into(),
        level: 1,
        split: "test".into(),
    };
    let run = RunConfig {
        max_steps: Some(MAX_STEPS),
        perception: PerceptionSource::Oracle,
        ..RunConfig::default()
    };
    run_arm(&mut env, &mut expert(), &mut chain, &spec, arm, &run)
}

#[test]
fn a_phantom_grasp_is_detected_pushed_back_and_the_retry_grasps_while_the_baseline_misses_again() {
    let base = arm(Arm::Baseline);
    let pa = arm(Arm::Probeact);
    for r in [&base, &pa] {
        assert!(r.error.is_none(), "{:?}", r.error);
        let first = r.attempts.first().expect("the expert closes at least once");
        assert!(
            first.ee_lifted && !first.lifted,
            "the first close is empty: {first:?}"
        );
        assert!(
            first.detected_empty,
            "and the state machine says so: {first:?}"
        );
    }
    // The baseline goes back to the trap: its second attempt is empty too.
    let b2 = base.attempts.get(1).expect("baseline retries");
    assert!(!b2.lifted, "{b2:?}");
    // ProbeAct pushed back (6 steps of the tier-1 response), and the retry came up with the bowl.
    assert!(
        pa.intervention.push_back_steps >= 6,
        "{:?}",
        pa.intervention
    );
    assert!(
        pa.attempts.iter().skip(1).any(|a| a.lifted),
        "{:?}",
        pa.attempts
    );
    assert!(pa
        .events
        .iter()
        .any(|(_, e)| matches!(e, probeact_fsm::Event::GraspConfirmed { .. })));
}

#[test]
fn the_baseline_arm_executes_the_policys_actions_bit_for_bit() {
    // The same episode without any chain: identical length and outcome (a single changed action would
    // change the whole trajectory of a contact-rich scene), and the chain's passive records exist.
    let base = arm(Arm::Baseline);
    let mut env = Env::new(
        &DataPaths::from_env(),
        Suite::Spatial,
        "0",
        EnvConfig::default(),
    )
    .unwrap();
    let mut eef = Vec::new();
    let plain = run_episode(
        &mut env,
        &mut expert(),
        15,
        episode_seed(7, 0, 15),
        &EpisodeConfig {
            max_steps: Some(MAX_STEPS),
            ..EpisodeConfig::default()
        },
        |s, _| eef.push(s.observation.eef_pos),
    )
    .unwrap();
    assert_eq!((plain.steps, plain.success), (base.steps, base.success));
    assert!(
        !base.events.is_empty(),
        "the passive chain saw the empty grasps"
    );
    let final_eef = eef.last().copied().unwrap();
    assert_eq!(
        Some(final_eef.map(f64::to_bits)),
        base.final_eef.map(|p| p.map(f64::to_bits))
    );
}
