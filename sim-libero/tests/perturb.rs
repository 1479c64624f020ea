//! `Env::with_perturbation` at scene level: each category changes what it should and nothing else, the same seed
//! gives the same scene bit for bit, and layouts do not interpenetrate at t = 0. Renders need EGL
//! (`MUJOCO_GL=egl`, as `tests/render.rs`). The loops over many seeds are `#[ignore]`d (`-- --ignored`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_sim_libero::perturb::place::deepest_contact;
use probeact_sim_libero::perturb::scene::DISTRACTOR;
use probeact_sim_libero::perturb::{
    camera_pose, paraphrase, region_shift, BackgroundPerturb, CameraPerturb, CameraPose,
    LayoutPerturb, LightPerturb, NoiseKind, Perturbation, RobotInitPerturb, SensorNoise,
};
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Preset, Suite};
use mujoco_rs::prelude::*;

const TASK: (Suite, &str) = (Suite::Spatial, "0");

fn env(p: &Perturbation) -> Env {
    Env::with_perturbation(&DataPaths::from_env(), TASK.0, TASK.1, EnvConfig::default(), p).unwrap()
}

fn small() -> CameraConfig {
    CameraConfig {
        size: 64,
        preset: Preset::Fast,
        ..CameraConfig::default()
    }
}

/// Reset at init 3, seed 5, with cameras: (qpos, qvel, agentview, eye-in-hand).
fn snapshot(e: &mut Env) -> (Vec<f64>, Vec<f64>, Vec<u8>, Vec<u8>) {
    e.enable_cameras(small()).unwrap();
    e.reset(3, 5).unwrap();
    let i = e.images().unwrap();
    (
        e.data().qpos().to_vec(),
        e.data().qvel().to_vec(),
        i.agentview.data.clone(),
        i.eye_in_hand.data.clone(),
    )
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn id(e: &Env, kind: MjtObjBase, name: &str) -> usize {
    e.model().name_to_id(kind, name).unwrap()
}

/// Mean absolute difference of two equally sized byte images.
fn mad(a: &[u8], b: &[u8]) -> f64 {
    a.iter().zip(b).map(|(x, y)| f64::from(x.abs_diff(*y))).sum::<f64>() / a.len() as f64
}

#[test]
fn nominal_is_env_new_and_instruction_is_the_bddls() {
    let paths = DataPaths::from_env();
    let mut a = Env::new(&paths, TASK.0, TASK.1, EnvConfig::default()).unwrap();
    let mut b = env(&Perturbation::None);
    let (sa, sb) = (snapshot(&mut a), snapshot(&mut b));
    assert_eq!((bits(&sa.0), bits(&sa.1), &sa.2, &sa.3), (bits(&sb.0), bits(&sb.1), &sb.2, &sb.3));
    for _ in 0..3 {
        let act = [0.3, -0.2, 0.1, 0.0, 0.05, 0.0, -1.0];
        a.step(&act).unwrap();
        b.step(&act).unwrap();
    }
    assert_eq!(bits(a.data().qpos()), bits(b.data().qpos()));
    assert_eq!(a.instruction(), a.problem.language);
    assert_eq!(b.perturbation(), &Perturbation::None);
}

#[test]
fn camera_moves_agentview_and_nothing_else() {
    let nominal = env(&Perturbation::None);
    let c = CameraPerturb { azimuth_deg: 30.0, elevation_deg: 15.0, ..CameraPerturb::default() };
    let p = Perturbation::Camera(c);
    let mut e = env(&p);
    let cam = id(&e, MjtObjBase::mjOBJ_CAMERA, "agentview");
    let before = CameraPose { pos: nominal.model().cam_pos()[cam], quat: nominal.model().cam_quat()[cam] };
    let want = camera_pose(&before, &c).unwrap();
    assert_eq!((e.model().cam_pos()[cam], e.model().cam_quat()[cam]), (want.pos, want.quat));
    for k in 0..e.model().cam_pos().len() {
        if k != cam {
            assert_eq!(e.model().cam_pos()[k], nominal.model().cam_pos()[k], "camera {k}");
        }
    }
    let mut nominal = nominal;
    let (sn, s1) = (snapshot(&mut nominal), snapshot(&mut e));
    assert_eq!((bits(&sn.0), &sn.3), (bits(&s1.0), &s1.3), "state or wrist image changed");
    assert!(mad(&sn.2, &s1.2) > 10.0, "agentview unchanged: {}", mad(&sn.2, &s1.2));
    assert_eq!(snapshot(&mut e), s1, "same reset, different scene");
}

#[test]
fn robot_init_sets_the_rule_joints_and_the_controller_holds_them() {
    let r = RobotInitPerturb { level: 3, seed: 11 };
    let q = r.qpos(&probeact_sim_libero::perturb::DEFAULT_QPOS).unwrap();
    let mut nominal = env(&Perturbation::None);
    let mut e = env(&Perturbation::RobotInit(r));
    let (sn, s1) = (snapshot(&mut nominal), snapshot(&mut e));
    let obs = e.observation();
    assert_eq!(obs.arm_qpos, q);
    let arm: Vec<usize> = (1..=7)
        .map(|j| e.model().jnt_qposadr()[id(&e, MjtObjBase::mjOBJ_JOINT, &format!("robot0_joint{j}"))] as usize)
        .collect();
    for i in 0..sn.0.len() {
        if !arm.contains(&i) {
            assert_eq!(sn.0[i].to_bits(), s1.0[i].to_bits(), "qpos {i} changed");
        }
    }
    // No-op actions: the OSC goal is the perturbed hand pose, so the hand stays (no jump back to the default).
    let ee0 = obs.eef_pos;
    for _ in 0..10 {
        e.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]).unwrap();
    }
    let ee = e.observation().eef_pos;
    let drift = ((ee[0] - ee0[0]).powi(2) + (ee[1] - ee0[1]).powi(2) + (ee[2] - ee0[2]).powi(2)).sqrt();
    println!("robot init level 3: hand drift over 10 no-op actions {drift:.4} m");
    assert!(drift < 0.02, "hand drifted {drift} m");
    assert_eq!(snapshot(&mut e), s1);
}

#[test]
fn language_changes_the_instruction_only() {
    let paths = DataPaths::from_env();
    let task = probeact_sim_libero::find_task(&paths, TASK.0, TASK.1).unwrap();
    let text = paraphrase(&paths, TASK.0, &task.name).unwrap();
    let mut e = env(&Perturbation::Language { instruction: text.clone() });
    let mut nominal = env(&Perturbation::None);
    assert_eq!(e.instruction(), text);
    assert_ne!(e.instruction(), nominal.instruction());
    assert_eq!(e.problem.language, nominal.problem.language, "the goal's BDDL changed");
    assert_eq!(snapshot(&mut e), snapshot(&mut nominal));
}

#[test]
fn light_sets_model_lights_and_changes_only_the_images() {
    let l = LightPerturb::sample(5, 2).unwrap();
    let mut nominal = env(&Perturbation::None);
    let mut e = env(&Perturbation::Light(l));
    let (m0, m1) = (nominal.model(), e.model());
    assert!(!m1.light_dir().is_empty());
    for i in 0..m1.light_dir().len() {
        assert_eq!(m1.light_dir()[i], l.direction);
        assert_eq!(m1.light_castshadow()[i], l.cast_shadow);
        for c in 0..3 {
            let want = m0.light_diffuse()[i][c] * l.intensity_scale as f32 * l.color[c] as f32;
            assert_eq!(m1.light_diffuse()[i][c], want);
        }
    }
    let (sn, s1) = (snapshot(&mut nominal), snapshot(&mut e));
    assert_eq!(bits(&sn.0), bits(&s1.0));
    assert!(mad(&sn.2, &s1.2) > 2.0, "agentview unchanged: {}", mad(&sn.2, &s1.2));
    assert_eq!(snapshot(&mut e), s1);
}

#[test]
fn background_swaps_table_and_wall_textures() {
    let b = BackgroundPerturb { table_texture: "dark_blue_wall.png".into(), wall_texture: "capriccio_sky.png".into() };
    let mut nominal = env(&Perturbation::None);
    let mut e = env(&Perturbation::Background(b));
    assert!(e.scene.xml.contains("textures/dark_blue_wall.png") && e.scene.xml.contains("textures/capriccio_sky.png"));
    assert!(!nominal.scene.xml.contains("dark_blue_wall.png"));
    let tex = id(&e, MjtObjBase::mjOBJ_TEXTURE, "tex-table");
    assert_eq!(e.model().tex_adr().len(), nominal.model().tex_adr().len());
    let _ = tex;
    let (sn, s1) = (snapshot(&mut nominal), snapshot(&mut e));
    assert_eq!(bits(&sn.0), bits(&s1.0));
    assert!(mad(&sn.2, &s1.2) > 5.0, "agentview unchanged: {}", mad(&sn.2, &s1.2));
    assert!(Env::with_perturbation(
        &DataPaths::from_env(),
        TASK.0,
        TASK.1,
        EnvConfig::default(),
        &Perturbation::Background(BackgroundPerturb { table_texture: "nope.png".into(), wall_texture: "capriccio_sky.png".into() })
    )
    .is_err());
}

#[test]
fn sensor_noise_corrupts_agentview_per_frame_and_leaves_the_wrist() {
    let n = SensorNoise { kind: NoiseKind::Fog, severity: 6, seed: 3 };
    let mut nominal = env(&Perturbation::None);
    let mut e = env(&Perturbation::SensorNoise(n));
    let (sn, s1) = (snapshot(&mut nominal), snapshot(&mut e));
    assert_eq!((bits(&sn.0), &sn.3), (bits(&s1.0), &s1.3));
    assert!(mad(&sn.2, &s1.2) > 5.0, "{}", mad(&sn.2, &s1.2));
    let img = probeact_sim_libero::RgbImage { width: 64, height: 64, data: sn.2.clone() };
    assert_eq!(s1.2, n.apply(&img, 0).unwrap().data, "frame 0 is not noise(seed, 0) of the clean image");
    e.step(&[0.0; 7]).unwrap();
    let f1 = e.images().unwrap().agentview.data.clone();
    nominal.step(&[0.0; 7]).unwrap();
    let clean1 = probeact_sim_libero::RgbImage { width: 64, height: 64, data: nominal.images().unwrap().agentview.data.clone() };
    assert_eq!(f1, n.apply(&clean1, 1).unwrap().data);
    assert_eq!(snapshot(&mut e), s1);
}

#[test]
fn region_shift_moves_objects_by_their_regions_shift() {
    let (level, seed) = (2, 4);
    let mut nominal = env(&Perturbation::None);
    let mut e = env(&Perturbation::Layout(LayoutPerturb::RegionShift { level, seed }));
    let (sn, s1) = (snapshot(&mut nominal), snapshot(&mut e));
    assert_eq!(sn.3.len(), s1.3.len());
    let (o0, o1) = (nominal.observation().objects, e.observation().objects);
    let shifts = probeact_sim_libero::perturb::layout::instance_shifts(&e.problem, level, seed).unwrap();
    let mut moved = 0;
    for ((name, p0), (_, p1)) in o0.iter().zip(&o1) {
        let Some(d) = shifts.get(name) else { continue };
        let got = [p1[0] - p0[0], p1[1] - p0[1]];
        println!("{name}: shift {d:?}, moved {got:?}");
        assert!((got[0] - d[0]).abs() < 1e-9 && (got[1] - d[1]).abs() < 1e-9, "{name}: {got:?} vs {d:?}");
        assert!((p1[2] - p0[2]).abs() < 1e-9);
        moved += 1;
    }
    assert!(moved >= 3, "only {moved} objects shifted");
    assert!(region_shift(level, seed, 0).unwrap() != [0.0, 0.0]);
    assert_eq!(snapshot(&mut e), s1);
}

fn distractor_env(suite: Suite, task: &str, object: &str, seed: u64) -> Env {
    let p = Perturbation::Layout(LayoutPerturb::Distractor { object: object.into(), seed });
    Env::with_perturbation(&DataPaths::from_env(), suite, task, EnvConfig::default(), &p).unwrap()
}

/// Resets at init `init` and checks the distractor: no contact deeper than 1e-4 m, standing on the support.
fn check_distractor(e: &mut Env, init: usize) -> [f64; 3] {
    e.reset(init, 0).unwrap();
    let body = id(e, MjtObjBase::mjOBJ_BODY, &format!("{DISTRACTOR}_main"));
    let deepest = deepest_contact(e.data(), body);
    assert!(deepest.is_none_or(|d| d >= -1e-4), "distractor contact {deepest:?}");
    e.data().xpos()[body]
}

#[test]
fn distractor_is_placed_without_collisions_and_deterministically() {
    let mut a = distractor_env(TASK.0, TASK.1, "stable_hope_objects/ketchup", 9);
    let mut b = distractor_env(TASK.0, TASK.1, "stable_hope_objects/ketchup", 9);
    let nq0 = Env::new(&DataPaths::from_env(), TASK.0, TASK.1, EnvConfig::default()).unwrap().data().qpos().len();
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
    for (suite, task) in [(Suite::Spatial, "0"), (Suite::Object, "0"), (Suite::Goal, "0"), (Suite::Ten, "0"), (Suite::Ten, "5")] {
        for k in 0..6u64 {
            let obj = &objects[(k as usize * 7 + 3) % objects.len()];
            let mut e = distractor_env(suite, task, obj, 100 + k);
            for init in [0, 13, 31] {
                check_distractor(&mut e, init);
            }
        }
    }
}
