//! `Env::with_perturbation` at scene level: each category changes what it should and nothing else, the same seed
//! gives the same scene bit for bit, and layouts do not interpenetrate at t = 0. Renders need EGL
//! (`MUJOCO_GL=egl`, as `tests/render.rs`). The loops over many seeds are `#[ignore]`d (`-- --ignored`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use mujoco_rs::prelude::*;
use probeact_sim_libero::perturb::{
    camera_pose, paraphrase, BackgroundPerturb, CameraPerturb, CameraPose, LightPerturb, NoiseKind,
    Perturbation, RobotInitPerturb, SensorNoise,
};
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Preset, Suite};
use std::sync::OnceLock;

const TASK: (Suite, &str) = (Suite::Spatial, "0");

fn env(p: &Perturbation) -> Env {
    Env::with_perturbation(
        &DataPaths::from_env(),
        TASK.0,
        TASK.1,
        EnvConfig::default(),
        p,
    )
    .unwrap()
}

fn small() -> CameraConfig {
    CameraConfig {
        size: 64,
        preset: Preset::Fast,
        ..CameraConfig::default()
    }
}

/// Reset at init 3, seed 5, with cameras: (qpos, qvel, agentview, eye-in-hand).
fn snapshot(e: &mut Env) -> Snapshot {
    e.enable_cameras(small()).unwrap();
    e.reset(3, 5).unwrap();
    let i = e.render_images().unwrap().unwrap().clone();
    (
        e.data().qpos().to_vec(),
        e.data().qvel().to_vec(),
        i.agentview.data.clone(),
        i.eye_in_hand.data.clone(),
    )
}

type Snapshot = (Vec<f64>, Vec<f64>, Vec<u8>, Vec<u8>);

/// What the tests compare against, from one `Env::new` (built once: every Env costs a MuJoCo compile).
struct Nominal {
    snap: Snapshot,
    cam_pos: Vec<[f64; 3]>,
    cam_quat: Vec<[f64; 4]>,
    light_diffuse: Vec<[f32; 3]>,
    language: String,
    xml: String,
    /// qpos and agentview after one zero action from the snapshot.
    after_step: (Vec<f64>, Vec<u8>),
}

fn nominal() -> &'static Nominal {
    static N: OnceLock<Nominal> = OnceLock::new();
    N.get_or_init(|| {
        let mut e = Env::new(&DataPaths::from_env(), TASK.0, TASK.1, EnvConfig::default()).unwrap();
        let snap = snapshot(&mut e);
        let m = e.model();
        let (cam_pos, cam_quat, light_diffuse) = (
            m.cam_pos().to_vec(),
            m.cam_quat().to_vec(),
            m.light_diffuse().to_vec(),
        );
        e.step(&[0.0; 7]).unwrap();
        let after_step = (
            e.data().qpos().to_vec(),
            e.render_images().unwrap().unwrap().agentview.data.clone(),
        );
        Nominal {
            snap,
            cam_pos,
            cam_quat,
            light_diffuse,
            language: e.problem.language.clone(),
            xml: e.scene.xml.clone(),
            after_step,
        }
    })
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn id(e: &Env, kind: MjtObjBase, name: &str) -> usize {
    e.model().name_to_id(kind, name).unwrap()
}

/// Mean absolute difference of two equally sized byte images.
fn mad(a: &[u8], b: &[u8]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| f64::from(x.abs_diff(*y)))
        .sum::<f64>()
        / a.len() as f64
}

#[test]
fn nominal_is_env_new_and_instruction_is_the_bddls() {
    let n = nominal();
    let mut b = env(&Perturbation::None);
    let sb = snapshot(&mut b);
    assert_eq!(
        (bits(&n.snap.0), bits(&n.snap.1), &n.snap.2, &n.snap.3),
        (bits(&sb.0), bits(&sb.1), &sb.2, &sb.3)
    );
    b.step(&[0.0; 7]).unwrap();
    assert_eq!(bits(&n.after_step.0), bits(b.data().qpos()));
    assert_eq!(b.instruction(), n.language);
    assert_eq!(b.perturbation(), &Perturbation::None);
}

#[test]
fn camera_moves_agentview_and_nothing_else() {
    let n = nominal();
    let c = CameraPerturb {
        azimuth_deg: 30.0,
        elevation_deg: 15.0,
        ..CameraPerturb::default()
    };
    let p = Perturbation::Camera(c);
    let mut e = env(&p);
    let cam = id(&e, MjtObjBase::mjOBJ_CAMERA, "agentview");
    let before = CameraPose {
        pos: n.cam_pos[cam],
        quat: n.cam_quat[cam],
    };
    let want = camera_pose(&before, &c).unwrap();
    assert_eq!(
        (e.model().cam_pos()[cam], e.model().cam_quat()[cam]),
        (want.pos, want.quat)
    );
    for k in 0..e.model().cam_pos().len() {
        if k != cam {
            assert_eq!(
                (e.model().cam_pos()[k], e.model().cam_quat()[k]),
                (n.cam_pos[k], n.cam_quat[k]),
                "camera {k}"
            );
        }
    }
    let (sn, s1) = (&n.snap, snapshot(&mut e));
    assert_eq!(
        (bits(&sn.0), &sn.3),
        (bits(&s1.0), &s1.3),
        "state or wrist image changed"
    );
    assert!(
        mad(&sn.2, &s1.2) > 10.0,
        "agentview unchanged: {}",
        mad(&sn.2, &s1.2)
    );
    assert_eq!(snapshot(&mut e), s1, "same reset, different scene");
}

#[test]
fn robot_init_sets_the_rule_joints_and_the_controller_holds_them() {
    let r = RobotInitPerturb { level: 3, seed: 11 };
    let q = r.qpos(&probeact_sim_libero::perturb::DEFAULT_QPOS).unwrap();
    let n = nominal();
    let mut e = env(&Perturbation::RobotInit(r));
    let (sn, s1) = (&n.snap, snapshot(&mut e));
    let obs = e.observation();
    assert_eq!(obs.arm_qpos, q);
    let arm: Vec<usize> = (1..=7)
        .map(|j| {
            e.model().jnt_qposadr()[id(&e, MjtObjBase::mjOBJ_JOINT, &format!("robot0_joint{j}"))]
                as usize
        })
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
    let drift =
        ((ee[0] - ee0[0]).powi(2) + (ee[1] - ee0[1]).powi(2) + (ee[2] - ee0[2]).powi(2)).sqrt();
    println!("robot init level 3: hand drift over 10 no-op actions {drift:.4} m");
    assert!(drift < 0.02, "hand drifted {drift} m");
    assert_eq!(snapshot(&mut e), s1);
}

#[test]
fn language_changes_the_instruction_only() {
    let paths = DataPaths::from_env();
    let task = probeact_sim_libero::find_task(&paths, TASK.0, TASK.1).unwrap();
    let text = paraphrase(&paths, TASK.0, &task.name).unwrap();
    let mut e = env(&Perturbation::Language {
        instruction: text.clone(),
    });
    let n = nominal();
    assert_eq!(e.instruction(), text);
    assert_ne!(e.instruction(), n.language);
    assert_eq!(e.problem.language, n.language, "the goal's BDDL changed");
    assert_eq!(&snapshot(&mut e), &n.snap);
}

#[test]
fn light_sets_model_lights_and_changes_only_the_images() {
    let l = LightPerturb::sample(5, 2).unwrap();
    let n = nominal();
    let mut e = env(&Perturbation::Light(l));
    let m1 = e.model();
    assert!(!m1.light_dir().is_empty());
    for i in 0..m1.light_dir().len() {
        assert_eq!(m1.light_dir()[i], l.direction);
        assert_eq!(m1.light_castshadow()[i], l.cast_shadow);
        for c in 0..3 {
            let want = n.light_diffuse[i][c] * l.intensity_scale as f32 * l.color[c] as f32;
            assert_eq!(m1.light_diffuse()[i][c], want);
        }
    }
    let (sn, s1) = (&n.snap, snapshot(&mut e));
    assert_eq!(bits(&sn.0), bits(&s1.0));
    assert!(
        mad(&sn.2, &s1.2) > 2.0,
        "agentview unchanged: {}",
        mad(&sn.2, &s1.2)
    );
    assert_eq!(snapshot(&mut e), s1);
}

#[test]
fn background_swaps_table_and_wall_textures() {
    let b = BackgroundPerturb {
        table_texture: "dark_blue_wall.png".into(),
        wall_texture: "capriccio_sky.png".into(),
    };
    let n = nominal();
    let mut e = env(&Perturbation::Background(b));
    assert!(
        e.scene.xml.contains("textures/dark_blue_wall.png")
            && e.scene.xml.contains("textures/capriccio_sky.png")
    );
    assert!(!n.xml.contains("dark_blue_wall.png"));
    let (sn, s1) = (&n.snap, snapshot(&mut e));
    assert_eq!(bits(&sn.0), bits(&s1.0));
    assert!(
        mad(&sn.2, &s1.2) > 5.0,
        "agentview unchanged: {}",
        mad(&sn.2, &s1.2)
    );
    assert!(Env::with_perturbation(
        &DataPaths::from_env(),
        TASK.0,
        TASK.1,
        EnvConfig::default(),
        &Perturbation::Background(BackgroundPerturb {
            table_texture: "nope.png".into(),
            wall_texture: "capriccio_sky.png".into()
        })
    )
    .is_err());
}

#[test]
fn sensor_noise_corrupts_agentview_per_frame_and_leaves_the_wrist() {
    let noise = SensorNoise {
        kind: NoiseKind::Fog,
        severity: 6,
        seed: 3,
    };
    let n = nominal();
    let mut e = env(&Perturbation::SensorNoise(noise));
    let (sn, s1) = (&n.snap, snapshot(&mut e));
    assert_eq!((bits(&sn.0), &sn.3), (bits(&s1.0), &s1.3));
    assert!(mad(&sn.2, &s1.2) > 5.0, "{}", mad(&sn.2, &s1.2));
    let img = probeact_sim_libero::RgbImage {
        width: 64,
        height: 64,
        data: sn.2.clone(),
    };
    assert_eq!(
        s1.2,
        noise.apply(&img, 0).unwrap().data,
        "frame 0 is not noise(seed, 0) of the clean image"
    );
    e.step(&[0.0; 7]).unwrap();
    assert_eq!(bits(e.data().qpos()), bits(&n.after_step.0));
    let f1 = e.render_images().unwrap().unwrap().agentview.data.clone();
    let clean1 = probeact_sim_libero::RgbImage {
        width: 64,
        height: 64,
        data: n.after_step.1.clone(),
    };
    assert_eq!(f1, noise.apply(&clean1, 1).unwrap().data);
    assert_eq!(snapshot(&mut e), s1);
}
