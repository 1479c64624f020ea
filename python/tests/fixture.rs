//! The recorded steps the Python tests replay (`tests/data/loop_steps.jsonl`): three closed-loop episodes of
//! the Rust loop, `probeact_loop::from_config` + `Intervention::step` as a robot stack calls them, on the
//! point-mass stand-in world of `probeact-tests` with its phantom-grasp policy. Each step's input (the
//! policy's action, end effector, gripper width, perception, targets) and output (the executed action and
//! the `StepRecord`) are one JSON line; `tests/test_parity.py` feeds the inputs to `probeact.Intervention`
//! and requires the same actions and records, bit for bit.
//!
//! This test regenerates the file and requires it byte-identical to the committed one (the Rust loop's
//! behaviour is part of what the Python tests pin). After a deliberate change to the chain:
//! `PROBEACT_WRITE_FIXTURE=1 cargo test -p probeact-py --test fixture`, and review the diff.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use probeact_loop::intervention::{Perception, StepInput};
use probeact_loop::{from_config, InterventionConfig};
use probeact_probe::{FixedProbe, HiddenState, PortableProbe, Probe, TokenLayout};
use probeact_tests::chain::to_libero;
use probeact_tests::policy::PhantomPolicy;
use probeact_tests::scenes;
use probeact_tests::world::{self, Action};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

/// The shipped probe, relative to the workspace root (the fixture names it so).
const PROBE: &str = "eval/weights/probe_spatial.safetensors";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// How the chain perceives in an episode.
#[derive(Clone, Copy)]
enum Feed {
    /// The stand-in probe's detections every `every` steps, nothing between.
    Detections { every: usize },
    /// A synthetic hidden state (1 token × the probe's width) every `every` steps, through the shipped probe.
    Hidden { every: usize },
}

/// One episode: the chain from `config_toml` (and the probe for `Feed::Hidden`) in closed loop with the
/// stand-in world for `budget` steps; returns its JSON lines.
fn episode(name: &str, config_toml: &str, seed: u64, feed: Feed, budget: usize) -> Vec<String> {
    let config = InterventionConfig::from_toml(config_toml, name).unwrap();
    let probe = match feed {
        Feed::Hidden { .. } => Some(PortableProbe::load(root().join(PROBE)).unwrap()),
        Feed::Detections { .. } => None,
    };
    let scene = scenes::phantom(seed, 0.06);
    // A detections episode never asks its probe; `FixedProbe` stands in.
    let chain_probe: Box<dyn Probe> = match &probe {
        Some(p) => Box::new(p.clone()),
        None => Box::new(FixedProbe::default()),
    };
    let mut chain = from_config(chain_probe, &config, scene.subtasks.len()).unwrap();
    let mut world = scene.world.clone();
    let mut policy = PhantomPolicy::new(&world, scene.subtasks.clone());
    let mut stand_in = world::Probe::new(scene.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut detected = Vec::new();
    let mut lines = vec![json!({"episode": {
        "name": name,
        "config_toml": config_toml,
        "probe": probe.as_ref().map(|_| PROBE),
        "subtasks": scene.subtasks.len(),
    }})
    .to_string()];
    for t in 0..budget {
        if policy.is_done() {
            break;
        }
        let action = to_libero(&policy.act(&world));
        stand_in.detect(&world, &mut detected);
        let points: Vec<Point3<f64>> = detected.iter().map(|d| d.1).collect();
        let hidden = match (feed, &probe) {
            (Feed::Hidden { every }, Some(p)) if t % every == 0 => {
                // Multiples of 2⁻¹⁰: exact in f32, f64 and their shortest decimal form alike.
                let data: Vec<f32> = (0..p.feature_dim())
                    .map(|_| rng.random_range(-2048i32..2048) as f32 / 1024.0)
                    .collect();
                Some(HiddenState::new(1, data.len(), data, TokenLayout::default()).unwrap())
            }
            _ => None,
        };
        let perception = match (feed, &hidden) {
            (Feed::Hidden { .. }, Some(h)) => Perception::Hidden(h),
            (Feed::Detections { every }, _) if t % every == 0 => Perception::Detections(&points),
            _ => Perception::None,
        };
        let task = scene.subtasks.get(chain.subtask());
        let place_target = task.map(|s| s.place);
        let true_target = task
            .and_then(|s| world.objects.get(s.object))
            .map(|o| o.position);
        let input = StepInput {
            ee: world.ee,
            gripper_width: world.width,
            action: &action,
            perception,
            place_target,
            true_target,
        };
        let (executed, record) = chain.step(&input);
        let xyz = |p: Point3<f64>| [p.x, p.y, p.z];
        let mut step_in = json!({
            "action": action,
            "ee": xyz(world.ee),
            "gripper_width": world.width,
            "place_target": place_target.map(xyz),
            "true_target": true_target.map(xyz),
        });
        match perception {
            Perception::Hidden(h) => {
                step_in["hidden"] = json!({"tokens": h.tokens(), "dim": h.dim(), "data": h.data()})
            }
            Perception::Detections(d) => {
                step_in["detections"] = d.iter().map(|p| xyz(*p)).collect::<Vec<_>>().into()
            }
            Perception::None => {}
        }
        lines.push(
            json!({"step": {"t": t, "input": step_in, "action": executed, "record": record}})
                .to_string(),
        );
        world.step(&Action {
            translation: Vector3::new(executed[0], executed[1], executed[2]),
            close: executed[6] > 0.0,
        });
    }
    lines
}

fn fixture() -> String {
    let mut lines = Vec::new();
    lines.extend(episode(
        "phantom_closed_form_detections",
        "",
        1,
        Feed::Detections { every: 1 },
        400,
    ));
    lines.extend(episode(
        "phantom_qp_chunked_detections",
        "[intervention]\nfilter = \"qp\"\n",
        3,
        Feed::Detections { every: 8 },
        400,
    ));
    lines.extend(episode(
        "shipped_probe_hidden_states",
        "[intervention]\ngate = \"phase\"\n",
        2,
        Feed::Hidden { every: 8 },
        160,
    ));
    lines.join("\n") + "\n"
}

#[test]
fn the_recorded_steps_are_what_the_rust_loop_does() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/loop_steps.jsonl");
    let text = fixture();
    // The episodes must show the chain doing something: failures, zones, filtered and pushed-back steps.
    let records: Vec<Value> = text
        .lines()
        .filter_map(|l| {
            serde_json::from_str::<Value>(l)
                .unwrap()
                .get("step")
                .cloned()
        })
        .map(|s| s["record"].clone())
        .collect();
    let count = |f: &dyn Fn(&Value) -> bool| records.iter().filter(|r| f(r)).count();
    assert!(count(&|r| r["zone_added"] == json!(true)) >= 2, "zones");
    assert!(
        count(&|r| r["zone_added"] == json!(false)) >= 2,
        "push-backs"
    );
    assert!(count(&|r| r["command"] == "filtered" && r["correction"].as_f64() > Some(0.0)) > 0);
    assert!(count(&|r| r["command"] == "push_back") > 0);
    assert!(
        count(&|r| r["event"].get("Placed").is_some()) >= 1,
        "a placement"
    );
    // The probe episode's hidden states reach the tracker as the probe's detections.
    assert!(text.contains("\"hidden\""));
    assert!(count(&|r| r["detections"].as_array().is_some_and(|d| !d.is_empty())) > 100);
    if std::env::var_os("PROBEACT_WRITE_FIXTURE").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &text).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == text,
        "{} differs from what the Rust loop does now ({} vs {} bytes); after a deliberate change to the \
         chain run `PROBEACT_WRITE_FIXTURE=1 cargo test -p probeact-py --test fixture` and review the diff",
        path.display(),
        committed.len(),
        text.len()
    );
}
