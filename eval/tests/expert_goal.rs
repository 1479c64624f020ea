//! The scripted expert's fixture skills on real libero_goal tasks: a drawer opened by its handle and the
//! stove's knob turned, each to LIBERO's own predicate; the plate pushed to the front of the stove.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_eval::episode::{episode_seed, run_episode, EpisodeConfig};
use probeact_eval::policy::expert::ScriptedExpert;
use probeact_sim_libero::{DataPaths, Env, EnvConfig, Suite};

fn run(task: &str, init: usize) -> (probeact_eval::EpisodeOutcome, bool) {
    run_in(Suite::Goal, task, init)
}

fn run_in(suite: Suite, task: &str, init: usize) -> (probeact_eval::EpisodeOutcome, bool) {
    let mut env = Env::new(&DataPaths::from_env(), suite, task, EnvConfig::default()).unwrap();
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
fn the_middle_drawer_opens() {
    let (o, moved) = run("open_the_middle_drawer_of_the_cabinet", 0);
    assert!(moved, "the fingers never closed");
    assert!(o.success, "{o:?}");
}

#[test]
fn the_stove_turns_on() {
    let (o, _) = run("turn_on_the_stove", 0);
    assert!(o.success, "{o:?}");
}

/// `Push the plate to the front of the stove`: the plan's push step is a push skill, not a pick (the plate
/// fits neither between the fingers nor as a rim), and the plate slides into the region.
#[test]
fn the_plate_is_pushed_to_the_front_of_the_stove() {
    use probeact_eval::policy::expert::scene::{skills_for, Skill};
    let env = Env::new(
        &DataPaths::from_env(),
        Suite::Goal,
        "push_the_plate_to_the_front_of_the_stove",
        EnvConfig::default(),
    )
    .unwrap();
    let skills = skills_for(&env, &env.goal_atoms()).unwrap();
    let [Skill::Push { object, site, atom }] = skills.as_slice() else {
        panic!("{skills:?}");
    };
    assert_eq!(
        (object.as_str(), site.as_str(), *atom),
        ("plate_1", "main_table_stove_front_region", 0)
    );
    let (o, _) = run("push_the_plate_to_the_front_of_the_stove", 0);
    assert!(o.success, "{o:?}");
}

#[test]
fn a_drawer_region_goal_opens_the_drawer_first() {
    use probeact_eval::policy::expert::fixture::JointGoal;
    use probeact_eval::policy::expert::scene::{skills_for, Skill};
    let paths = DataPaths::from_env();
    let env = Env::new(
        &paths,
        Suite::Goal,
        "open_the_top_drawer_and_put_the_bowl_inside",
        EnvConfig::default(),
    )
    .unwrap();
    let skills = skills_for(&env, &env.goal_atoms()).unwrap();
    let [Skill::Articulate(open), Skill::PickPlace { object, atom, .. }] = skills.as_slice() else {
        panic!("{skills:?}");
    };
    assert_eq!(open.goal, JointGoal::Open);
    let site = env.scene.site("wooden_cabinet_1_top_region").unwrap();
    assert_eq!(site.joints, vec![open.joint.clone()]);
    assert_eq!((object.as_str(), *atom), ("akita_black_bowl_1", 0));
    // On init 0 the bowl stands where the open drawer would overhang it: it is pushed clear first.
    let mut env = env;
    env.reset(0, episode_seed(7, env.task.index, 0)).unwrap();
    let skills = skills_for(&env, &env.goal_atoms()).unwrap();
    let [Skill::Clear { object, drawer }, Skill::Articulate(open), Skill::PickPlace { .. }] =
        skills.as_slice()
    else {
        panic!("{skills:?}");
    };
    assert_eq!(object, "akita_black_bowl_1");
    assert_eq!(drawer, open);
    // The stove's knob: one joint, turned on.
    let env = Env::new(
        &paths,
        Suite::Goal,
        "turn_on_the_stove",
        EnvConfig::default(),
    )
    .unwrap();
    let skills = skills_for(&env, &env.goal_atoms()).unwrap();
    let [Skill::Articulate(knob)] = skills.as_slice() else {
        panic!("{skills:?}");
    };
    assert_eq!(knob.goal, JointGoal::TurnOn);
    assert_eq!(knob.category, "flat_stove");
}

/// libero_goal task 3 (2026-12-21): the open top drawer overhung the bowl and every rim grasp met it (0/50).
/// The bowl is now pushed out from under the drawer's sweep before the drawer opens, and goes in.
#[test]
fn regression_the_bowl_under_the_top_drawer_is_cleared_and_goes_in() {
    let (o, _) = run("open_the_top_drawer_and_put_the_bowl_inside", 0);
    assert!(o.success, "{o:?}");
}

/// libero_10 task 3 init 28 (2026-12-21): the bottom drawer starts open and the bowl stands beside it; the
/// clear skill pushed the bowl for nothing, and the push shut then never got in front of the handle (520
/// actions). A drawer open already will not sweep anything: no clearing before it.
#[test]
fn regression_no_clearing_for_a_drawer_open_already() {
    use probeact_eval::policy::expert::scene::{skills_for, Skill};
    let mut env = Env::new(
        &DataPaths::from_env(),
        Suite::Ten,
        "KITCHEN_SCENE4_put_the_black_bowl_in_the_bottom_drawer_of_the_cabinet_and_close_it",
        EnvConfig::default(),
    )
    .unwrap();
    env.reset(28, episode_seed(7, env.task.index, 28)).unwrap();
    let skills = skills_for(&env, &env.goal_atoms()).unwrap();
    assert!(
        !skills.iter().any(|s| matches!(s, Skill::Clear { .. })),
        "{skills:?}"
    );
    assert!(matches!(skills[0], Skill::Articulate(_)), "{skills:?}");
}

/// libero_10 task 2 (2026-12-21): the moka pot, 8 cm across with a solid core, got only odd rim grasps (on its
/// spout or beside its handle) that did not lift it; init 4 ran out of its 520 actions. It is now taken by
/// its handle and put on the stove.
#[test]
fn regression_the_moka_pot_is_taken_by_its_handle() {
    let (o, moved) = run_in(
        Suite::Ten,
        "KITCHEN_SCENE3_turn_on_the_stove_and_put_the_moka_pot_on_it",
        4,
    );
    assert!(moved);
    assert!(o.success, "{o:?}");
}

/// libero_10's two-step tasks follow the instruction's plan, not the BDDL goal's order: the drawer that the
/// bowl goes into is opened, filled, then pushed shut (`Close` is the goal's first atom); the stove is
/// turned on before the moka pot goes on it.
#[test]
fn two_step_tasks_follow_the_plan() {
    use probeact_eval::policy::expert::fixture::JointGoal;
    use probeact_eval::policy::expert::scene::{skills_for, Skill};
    let paths = DataPaths::from_env();
    let env = Env::new(
        &paths,
        Suite::Ten,
        "KITCHEN_SCENE4_put_the_black_bowl_in_the_bottom_drawer_of_the_cabinet_and_close_it",
        EnvConfig::default(),
    )
    .unwrap();
    let goal = env.goal_atoms();
    assert_eq!(goal[0].predicate, "close", "{goal:?}");
    let skills = skills_for(&env, &goal).unwrap();
    let [Skill::Articulate(open), Skill::PickPlace { object, atom, .. }, Skill::Articulate(close)] =
        skills.as_slice()
    else {
        panic!("{skills:?}");
    };
    assert_eq!((open.goal, close.goal), (JointGoal::Open, JointGoal::Close));
    assert_eq!(open.joint, close.joint);
    assert_eq!((object.as_str(), *atom), ("akita_black_bowl_1", 1));
    let env = Env::new(
        &paths,
        Suite::Ten,
        "KITCHEN_SCENE3_turn_on_the_stove_and_put_the_moka_pot_on_it",
        EnvConfig::default(),
    )
    .unwrap();
    let skills = skills_for(&env, &env.goal_atoms()).unwrap();
    let [Skill::Articulate(knob), Skill::PickPlace { object, .. }] = skills.as_slice() else {
        panic!("{skills:?}");
    };
    assert_eq!(knob.goal, JointGoal::TurnOn);
    assert_eq!(object, "moka_pot_1");
}
