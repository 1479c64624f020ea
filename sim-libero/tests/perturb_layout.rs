//! Layout perturbations through `Env::with_perturbation`: region shifts move objects by their region's shift
//! without interpenetration, the distractor stands on the table touching nothing at t = 0, both deterministic.
//! The loops over many seeds and tasks are `#[ignore]`d (`-- --ignored`); the region-shift one prints the README
//! table.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use mujoco_rs::prelude::*;
use probeact_sim_libero::perturb::place::deepest_contact;
use probeact_sim_libero::perturb::scene::DISTRACTOR;
use probeact_sim_libero::perturb::{region_shift, LayoutPerturb, Perturbation};
use probeact_sim_libero::{DataPaths, Env, EnvConfig, Suite};

const TASK: (Suite, &str) = (Suite::Spatial, "0");

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn id(e: &Env, kind: MjtObjBase, name: &str) -> usize {
    e.model().name_to_id(kind, name).unwrap()
}

#[test]
fn region_shift_moves_objects_by_their_regions_shift() {
    let (level, seed) = (2, 4);
    let paths = DataPaths::from_env();
    let mut n = Env::new(&paths, TASK.0, TASK.1, EnvConfig::default()).unwrap();
    n.reset(3, 5).unwrap();
    let p = Perturbation::Layout(LayoutPerturb::RegionShift { level, seed });
    let mut e = Env::with_perturbation(&paths, TASK.0, TASK.1, EnvConfig::default(), &p).unwrap();
    e.reset(3, 5).unwrap();
    let q1 = bits(e.data().qpos());
    assert_eq!(q1.len(), n.data().qpos().len());
    let (o0, o1) = (n.observation().objects, e.observation().objects);
    let shifts =
        probeact_sim_libero::perturb::layout::instance_shifts(&e.problem, level, seed).unwrap();
    let mut moved = 0;
    for ((name, p0), (_, p1)) in o0.iter().zip(&o1) {
        let Some(d) = shifts.get(name) else { continue };
        let got = [p1[0] - p0[0], p1[1] - p0[1]];
        println!("{name}: shift {d:?}, moved {got:?}");
        assert!(
            (got[0] - d[0]).abs() < 1e-9 && (got[1] - d[1]).abs() < 1e-9,
            "{name}: {got:?} vs {d:?}"
        );
        assert!((p1[2] - p0[2]).abs() < 1e-9);
        moved += 1;
    }
    assert!(moved >= 3, "only {moved} objects shifted");
    let deepest = e
        .data()
        .contact()
        .iter()
        .map(|c| c.dist)
        .fold(f64::INFINITY, f64::min);
    assert!(deepest >= -1e-4, "interpenetration at t = 0: {deepest}");
    assert!(region_shift(level, seed, 0).unwrap() != [0.0, 0.0]);
    // Fixtures move with their regions too.
    for (name, pose) in e.fixture_poses() {
        if let Some(d) = shifts.get(name) {
            let p0 = n.fixture_poses()[name].pos;
            assert!(
                (pose.pos[0] - p0[0] - d[0]).abs() < 1e-12
                    && (pose.pos[1] - p0[1] - d[1]).abs() < 1e-12
            );
        }
    }
    e.reset(3, 5).unwrap();
    assert_eq!(bits(e.data().qpos()), q1, "same reset, different scene");
}

fn distractor_env(suite: Suite, task: &str, object: &str, seed: u64) -> Env {
    let p = Perturbation::Layout(LayoutPerturb::Distractor {
        object: object.into(),
        seed,
    });
    Env::with_perturbation(
        &DataPaths::from_env(),
        suite,
        task,
        EnvConfig::default(),
        &p,
    )
    .unwrap()
}

/// Resets at init `init` and checks the distractor: no contact deeper than 1e-4 m, standing on the support.
fn check_distractor(e: &mut Env, init: usize) -> [f64; 3] {
    e.reset(init, 0).unwrap();
    let body = id(e, MjtObjBase::mjOBJ_BODY, &format!("{DISTRACTOR}_main"));
    let deepest = deepest_contact(e.data(), body);
    assert!(
        deepest.is_none_or(|d| d >= -1e-4),
        "distractor contact {deepest:?}"
    );
    e.data().xpos()[body]
}

#[test]
fn distractor_is_placed_without_collisions_and_deterministically() {
    let mut a = distractor_env(TASK.0, TASK.1, "stable_hope_objects/ketchup", 9);
    let mut b = distractor_env(TASK.0, TASK.1, "stable_hope_objects/ketchup", 9);
    let nq0 = Env::new(&DataPaths::from_env(), TASK.0, TASK.1, EnvConfig::default())
        .unwrap()
        .data()
        .qpos()
        .len();
    assert_eq!(a.data().qpos().len(), nq0 + 7);
    for init in [0, 7] {
        let p = check_distractor(&mut a, init);
        assert!(p[2] > 0.85 && p[2] < 1.1, "not on the table: {p:?}");
        check_distractor(&mut b, init);
        assert_eq!(bits(a.data().qpos()), bits(b.data().qpos()));
    }
    // The distractor is not a BDDL instance: observations list the same objects.
    assert!(!a.observation().objects.iter().any(|(n, _)| n == DISTRACTOR));
    // After the wait actions it still stands (it was not placed inside or on top of anything).
    let z0 = check_distractor(&mut a, 0)[2];
    for _ in 0..10 {
        a.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]).unwrap();
    }
    let body = id(&a, MjtObjBase::mjOBJ_BODY, &format!("{DISTRACTOR}_main"));
    let z = a.data().xpos()[body][2];
    assert!((z - z0).abs() < 0.02, "distractor moved from z {z0} to {z}");
}

#[test]
#[ignore = "many seeds, three arenas: ~3 min"]
fn distractors_never_interpenetrate_over_many_seeds() {
    let paths = DataPaths::from_env();
    let objects = probeact_sim_libero::perturb::layout::shipped_objects(&paths).unwrap();
    for (suite, task) in [
        (Suite::Spatial, "0"),
        (Suite::Object, "0"),
        (Suite::Goal, "0"),
        (Suite::Ten, "0"),
        (Suite::Ten, "5"),
    ] {
        for k in 0..6u64 {
            let obj = &objects[(k as usize * 7 + 3) % objects.len()];
            let mut e = distractor_env(suite, task, obj, 100 + k);
            for init in [0, 13, 31] {
                check_distractor(&mut e, init);
            }
        }
    }
}

/// Prints what the region-shift levels give through `Env` (the figures in the crate README): mean, median and
/// largest horizontal displacement of the shifted objects at t = 0 against the nominal scene, and how often the
/// interpenetration fallback shrank the shifts.
#[test]
#[ignore = "15 tasks x 5 levels x 3 seeds: ~8 min"]
fn region_shift_displacement_per_level() {
    let paths = DataPaths::from_env();
    let mut tasks: Vec<(Suite, String)> =
        (0..10).map(|t| (Suite::Spatial, t.to_string())).collect();
    tasks.extend(
        [
            (Suite::Object, "0"),
            (Suite::Goal, "0"),
            (Suite::Ten, "0"),
            (Suite::Ten, "2"),
            (Suite::Ten, "5"),
        ]
        .map(|(s, t)| (s, t.to_string())),
    );
    let mut by_level: Vec<(Vec<f64>, usize, usize)> = vec![(Vec::new(), 0, 0); 5];
    for (suite, task) in &tasks {
        let mut n = Env::new(&paths, *suite, task, EnvConfig::default()).unwrap();
        n.reset(0, 1).unwrap();
        let o0 = n.observation().objects;
        for level in 1..=5u8 {
            for seed in [10u64, 20, 30] {
                let p = Perturbation::Layout(LayoutPerturb::RegionShift { level, seed });
                let mut e =
                    Env::with_perturbation(&paths, *suite, task, EnvConfig::default(), &p).unwrap();
                e.reset(0, 1).unwrap();
                let shifts =
                    probeact_sim_libero::perturb::layout::instance_shifts(&e.problem, level, seed)
                        .unwrap();
                let (v, episodes, shrunk) = &mut by_level[usize::from(level - 1)];
                *episodes += 1;
                let mut any_shrunk = false;
                for (name, p1) in e.observation().objects {
                    let (Some(p0), Some(d)) = (o0.get(&name), shifts.get(&name)) else {
                        continue;
                    };
                    if !e.scene.objects.iter().any(|o| o.name == name) {
                        continue;
                    }
                    let got = (p1[0] - p0[0]).hypot(p1[1] - p0[1]);
                    any_shrunk |= got < d[0].hypot(d[1]) - 1e-9;
                    v.push(got);
                }
                *shrunk += usize::from(any_shrunk);
            }
        }
    }
    println!("| level | objects | mean | median | max | episodes with shrunk shifts |");
    for (k, (v, episodes, shrunk)) in by_level.iter_mut().enumerate() {
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        println!(
            "| {} | {} | {:.2} cm | {:.2} cm | {:.2} cm | {shrunk}/{episodes} |",
            k + 1,
            v.len(),
            100.0 * mean,
            100.0 * v[v.len() / 2],
            100.0 * v[v.len() - 1]
        );
        assert!(
            mean > 0.002 * (k + 1) as f64,
            "level {}: mean {mean}",
            k + 1
        );
    }
}

#[test]
#[ignore = "every shipped object asset once: ~3 min"]
fn every_shipped_object_can_be_a_distractor() {
    let paths = DataPaths::from_env();
    let objects = probeact_sim_libero::perturb::layout::shipped_objects(&paths).unwrap();
    let mut failed = Vec::new();
    for (k, obj) in objects.iter().enumerate() {
        let p = Perturbation::Layout(LayoutPerturb::Distractor {
            object: obj.clone(),
            seed: k as u64,
        });
        let r = Env::with_perturbation(&paths, TASK.0, TASK.1, EnvConfig::default(), &p)
            .and_then(|mut e| e.reset(0, 0).map(|_| e));
        match r {
            Ok(mut e) => {
                check_distractor(&mut e, 0);
            }
            Err(err) => failed.push(format!("{obj}: {err}")),
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {}: {failed:#?}",
        failed.len(),
        objects.len()
    );
}
