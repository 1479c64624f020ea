//! The scripted expert's fixture skills on real libero_goal tasks: a drawer opened by its handle and the
//! stove's knob turned, each to LIBERO's own predicate.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_eval::episode::{episode_seed, run_episode, EpisodeConfig};
use probeact_eval::policy::expert::ScriptedExpert;
use probeact_sim_libero::{DataPaths, Env, EnvConfig, Suite};

fn run(task: &str, init: usize) -> (probeact_eval::EpisodeOutcome, bool) {
    let mut env = Env::new(
        &DataPaths::from_env(),
        Suite::Goal,
        task,
        EnvConfig::default(),
    )
    .unwrap();
    let mut expert = ScriptedExpert::default();
    let seed = episode_seed(7, env.task.index, init);
    let mut moved = false;
    let o = run_episode(
        &mut env,
        &mut expert,
        init,
        seed,
        &EpisodeConfig::default(),
        |r, _| moved |= r.observation.gripper_width < 0.07,
    )
    .unwrap();
    (o, moved)
}

#[test]
#[ignore = "slow: a full libero_goal episode in a debug build"]
fn the_middle_drawer_opens() {
    let (o, moved) = run("open_the_middle_drawer_of_the_cabinet", 0);
    assert!(moved, "the fingers never closed");
    assert!(o.success, "{o:?}");
}

#[test]
#[ignore = "slow: a full libero_goal episode in a debug build"]
fn the_stove_turns_on() {
    let (o, _) = run("turn_on_the_stove", 0);
    assert!(o.success, "{o:?}");
}

