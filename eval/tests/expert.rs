//! The scripted expert and the episode runner on real LIBERO tasks: a nominal success per suite, the two
//! deliberate faults turning it into a failure, and the runner's protocol with a constant policy.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Vector3;
use probeact_eval::episode::{episode_seed, run_episode, EpisodeConfig};
use probeact_eval::libero::observation;
use probeact_eval::policy::expert::{ExpertConfig, ExpertFault, Phase, ScriptedExpert};
use probeact_eval::policy::ConstantPolicy;
use probeact_eval::policy::Policy;
use probeact_eval::PolicyError;
use probeact_sim_libero::{DataPaths, Env, EnvConfig, Suite};

fn env(suite: Suite, task: usize) -> Env {
    Env::new(
        &DataPaths::from_env(),
        suite,
        &task.to_string(),
        EnvConfig::default(),
    )
    .unwrap()
}

fn run(env: &mut Env, expert: &mut ScriptedExpert, init: usize) -> probeact_eval::EpisodeOutcome {
    let seed = episode_seed(7, env.task.index, init);
    run_episode(
        env,
        expert,
        init,
        seed,
        &EpisodeConfig::default(),
        |_, _| {},
    )
    .unwrap()
}

#[test]
fn nominal_spatial_and_object_episodes_succeed() {
    let mut e = env(Suite::Spatial, 0);
    let mut expert = ScriptedExpert::default();
    let o = run(&mut e, &mut expert, 0);
    assert!(o.success, "{o:?}");
    assert!(o.steps < 220 && o.queries == o.steps, "{o:?}");
    let mut e = env(Suite::Object, 2);
    let o = run(&mut e, &mut expert, 1);
    assert!(o.success, "{o:?}");
}

#[test]
fn premature_release_drops_the_object() {
    let mut e = env(Suite::Spatial, 0);
    let mut expert = ScriptedExpert::new(ExpertConfig {
        fault: Some(ExpertFault::PrematureRelease { at: 0.3 }),
        ..ExpertConfig::default()
    });
    let (mut lifted, mut released) = (false, false);
    let (mut highest_held, mut lowest_after_release) = (f64::NEG_INFINITY, f64::INFINITY);
    let seed = episode_seed(7, 0, 0);
    let o = run_episode(
        &mut e,
        &mut expert,
        0,
        seed,
        &EpisodeConfig::default(),
        |r, _| {
            let z = r.observation.objects["akita_black_bowl_1"][2];
            lifted |= z > 0.93;
            released |= lifted && r.observation.gripper_width > 0.05;
            if released {
                lowest_after_release = lowest_after_release.min(z);
            } else {
                highest_held = highest_held.max(z);
            }
        },
    )
    .unwrap();
    assert!(released, "the bowl was never lifted and let go");
    assert!(!o.success, "{o:?}");
    assert_eq!(o.steps, 220);
    assert_eq!(expert.phase(), Phase::Done);
    // The bowl fell from where it was carried, at least 2 cm (down to the table or onto whatever was below).
    assert!(
        lowest_after_release < highest_held - 0.02,
        "{highest_held} → {lowest_after_release}"
    );
}

#[test]
fn grasp_offset_misses() {
    let mut e = env(Suite::Spatial, 0);
    // 5 cm too high: the pads close above the rim, every attempt.
    let mut expert = ScriptedExpert::new(ExpertConfig {
        fault: Some(ExpertFault::GraspOffset(Vector3::new(0.0, 0.0, 0.05))),
        ..ExpertConfig::default()
    });
    let o = run(&mut e, &mut expert, 0);
    assert!(!o.success, "{o:?}");
    assert_eq!(expert.phase(), Phase::Done);
    let bowl = e.observation().objects["akita_black_bowl_1"];
    assert!(bowl[2] < 0.91, "the bowl was never lifted: {bowl:?}");
}

#[test]
fn expert_needs_privileged_state() {
    let mut e = env(Suite::Spatial, 0);
    let r = e.reset(0, 0).unwrap();
    let obs = observation(&r.observation, e.images(), "x");
    let err = ScriptedExpert::default().act(&obs).unwrap_err();
    assert!(matches!(err, PolicyError::MissingInput { .. }), "{err}");
}

#[test]
fn runner_follows_the_protocol() {
    let mut e = env(Suite::Spatial, 1);
    // Three zero actions per query: 220 policy actions take 74 queries, and nothing is achieved.
    let mut p = ConstantPolicy {
        chunk: vec![[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]; 3],
    };
    let mut seen = 0;
    let o = run_episode(&mut e, &mut p, 0, 1, &EpisodeConfig::default(), |r, out| {
        seen += 1;
        assert_eq!(out.actions.len(), 3);
        // Steps count the wait actions too.
        assert_eq!(r.step, 10 + seen);
    })
    .unwrap();
    assert_eq!((o.success, o.steps, o.queries), (false, 220, 74));
    let mut empty = ConstantPolicy { chunk: vec![] };
    assert!(run_episode(
        &mut e,
        &mut empty,
        0,
        1,
        &EpisodeConfig::default(),
        |_, _| {}
    )
    .is_err());
}
