//! Cameras render only what is read (issue 17): over a whole episode, an image drawn when a policy query reads
//! it (every 8th step, a chunk) is byte-identical to the image drawn at that step when every step is drawn,
//! the physics is bit-identical either way, and the sensor-noise frame index keeps its meaning (observations
//! since the reset, drawn or not). Needs EGL, as `tests/render.rs`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_sim_libero::perturb::{NoiseKind, Perturbation, SensorNoise};
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Images, Preset, Suite};

const STEPS: usize = 96;
const CHUNK: usize = 8;

/// A deterministic action sequence that moves the arm about and works the gripper.
fn action(t: usize) -> [f64; 7] {
    let s = t as f64 * 0.07;
    [
        0.6 * s.sin(),
        0.5 * (1.3 * s).cos(),
        0.4 * (0.7 * s).sin() - 0.1,
        0.0,
        0.0,
        0.1 * s.cos(),
        if (t / 40).is_multiple_of(2) {
            -1.0
        } else {
            1.0
        },
    ]
}

/// Runs the episode, drawing every step (`every` = 1) or every `every`-th; returns the images drawn at the
/// query steps (multiples of `CHUNK`), the final qpos bits and how many observations were drawn.
fn episode(p: &Perturbation, every: usize) -> (Vec<Images>, Vec<u64>, u64) {
    let mut e = Env::with_perturbation(
        &DataPaths::from_env(),
        Suite::Spatial,
        "3",
        EnvConfig::default(),
        p,
    )
    .unwrap();
    e.enable_cameras(CameraConfig {
        size: 64,
        preset: Preset::Fast,
        ..CameraConfig::default()
    })
    .unwrap();
    e.reset(2, 7).unwrap();
    let mut at_queries = Vec::new();
    for t in 0..STEPS {
        if t.is_multiple_of(every) {
            let img = e.render_images().unwrap().unwrap().clone();
            if t.is_multiple_of(CHUNK) {
                at_queries.push(img);
            }
        } else {
            assert!(e.images().is_none(), "an undrawn observation has no images");
        }
        e.step(&action(t)).unwrap();
    }
    let qpos = e.data().qpos().iter().map(|v| v.to_bits()).collect();
    (at_queries, qpos, e.timing().renders)
}

#[test]
fn images_drawn_only_at_queries_equal_images_drawn_every_step() {
    for p in [
        Perturbation::None,
        Perturbation::SensorNoise(SensorNoise {
            kind: NoiseKind::Fog,
            severity: 4,
            seed: 11,
        }),
    ] {
        let (every_step, q1, n1) = episode(&p, 1);
        let (lazy, q8, n8) = episode(&p, CHUNK);
        assert_eq!(q1, q8, "{p:?}: physics does not depend on what is drawn");
        assert_eq!(every_step.len(), STEPS / CHUNK);
        assert_eq!((n1, n8), (STEPS as u64, (STEPS / CHUNK) as u64));
        for (k, (a, b)) in every_step.iter().zip(&lazy).enumerate() {
            assert!(
                a == b,
                "{p:?}: query {k} (step {}): images differ",
                k * CHUNK
            );
        }
        // Distinct queries saw distinct scenes (the arm moved), so the comparison means something.
        assert!(every_step[0].agentview != every_step[5].agentview);
    }
}
