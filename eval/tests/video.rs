//! `probeact video` end to end at toy scale: the scripted expert (oracle perception), a few steps, 64×64
//! images without multisampling. The GIF must decode with one frame per rendered step plus the held last
//! frame, and the episode must be the benchmark's own (the same record as `run_arm`, bit for bit). The MP4
//! of both arms side by side must decode (the `mp4` crate's reader, OpenH264's decoder) to the same frames.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use nalgebra::Vector3;
use probeact_eval::benchmark::{run_arm, Arm, EpisodeSpec, PerceptionSource, RunConfig};
use probeact_eval::cli::eval_cmd::{PolicyArgs, PolicyKind};
use probeact_eval::cli::video::{animation, movie, overlay, run, sink, VideoArgs};
use probeact_eval::episode::episode_seed;
use probeact_eval::intervention::{from_config, InterventionConfig};
use probeact_eval::policy::expert::{ExpertConfig, ExpertFault, ScriptedExpert};
use probeact_probe::FixedProbe;
use probeact_sim_libero::{DataPaths, Env, EnvConfig, Suite};

const STEPS: usize = 8;
const INIT: usize = 15;

fn args(out: PathBuf, every: usize) -> VideoArgs {
    VideoArgs {
        policy: PolicyArgs {
            expert_grasp_offset: Some(vec![0.06, 0.0, 0.0]),
            ..PolicyArgs::new(PolicyKind::Expert)
        },
        oracle: false,
        probe: None,
        probe_layer: None,
        config: None,
        suite: "libero_spatial".into(),
        task: "0".into(),
        init: INIT,
        seed: None,
        perturbation: None,
        manifest: None,
        episode: None,
        arm: "probeact".into(),
        out: Some(out),
        rerun: None,
        size: 64,
        every,
        max_steps: Some(STEPS),
        actions_per_query: Some(1),
        fast_render: true,
        mirrored: false,
        quant_speed: 10,
        quiet: true,
    }
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("probeact-video-it-{}-{name}", std::process::id()))
}

#[test]
fn a_short_expert_episode_becomes_a_gif_of_the_benchmarks_own_episode() {
    let out = tmp("every1.gif");
    let s = run(&args(out.clone(), 1)).unwrap();
    let gif = animation::decode(&out).unwrap();
    let _ = std::fs::remove_file(&out);
    let strip = overlay::strip_height(1);
    assert_eq!((gif.width, gif.height), (64, 64 + strip));
    assert_eq!(s.size, (64, 64 + strip));
    // One frame per step, then the final state held for 2 s.
    assert_eq!(gif.frames.len(), STEPS + 1);
    assert_eq!(s.frames, STEPS + 1);
    let mut delays = vec![5u16; STEPS];
    delays.push(200);
    assert_eq!(gif.delays, delays);
    // The strip carries text: bright pixels on the dark band.
    let last = gif.frames.last().unwrap();
    let bright = (64 * 64..64 * (64 + strip))
        .filter(|i| last[i * 4] > 180 && last[i * 4 + 1] > 180)
        .count();
    assert!(bright > 30, "{bright} text pixels in the strip");
    // The marks survive the 256-colour quantisation exactly (regression: NeuQuant alone dropped the few
    // pixels of the end-effector dot and the detections in every frame).
    let count = |f: &[u8], c: [u8; 3]| f.chunks(4).filter(|p| p[..3] == c[..]).count();
    for (k, f) in gif.frames.iter().enumerate() {
        assert!(count(f, overlay::EE) > 0, "frame {k}: no end-effector dot");
        assert!(count(f, overlay::DETECTION) > 0, "frame {k}: no detection");
        assert!(count(f, overlay::TRACK_SEEN) > 0, "frame {k}: no track");
    }

    // The same episode through the benchmark's run_arm, no video: the same record, bit for bit.
    let mut env = Env::new(
        &DataPaths::from_env(),
        Suite::Spatial,
        "0",
        EnvConfig::default(),
    )
    .unwrap();
    let mut chain = from_config(FixedProbe::default(), &InterventionConfig::default(), 1).unwrap();
    let mut expert = ScriptedExpert::new(ExpertConfig {
        fault: Some(ExpertFault::GraspOffset(Vector3::new(0.06, 0.0, 0.0))),
        ..ExpertConfig::default()
    });
    let spec = EpisodeSpec {
        id: 0,
        init: INIT,
        seed: episode_seed(7, 0, INIT),
        category: "none".into(),
        level: 1,
        split: "video".into(),
    };
    let run_config = RunConfig {
        max_steps: Some(STEPS),
        perception: PerceptionSource::Oracle,
        ..RunConfig::default()
    };
    let plain = run_arm(
        &mut env,
        &mut expert,
        &mut chain,
        &spec,
        Arm::Probeact,
        &run_config,
    );
    assert_eq!(s.records.len(), 1);
    let r = &s.records[0];
    assert!(r.error.is_none(), "{:?}", r.error);
    assert_eq!((r.steps, r.seed, r.arm), (STEPS, plain.seed, Arm::Probeact));
    assert_eq!(r.events, plain.events);
    assert_eq!(
        r.final_eef.map(|p| p.map(f64::to_bits)),
        plain.final_eef.map(|p| p.map(f64::to_bits))
    );
}

#[test]
fn every_kth_step_is_rendered_and_shown_k_times_as_long() {
    let out = tmp("every3.gif");
    let s = run(&args(out.clone(), 3)).unwrap();
    let gif = animation::decode(&out).unwrap();
    let _ = std::fs::remove_file(&out);
    // Steps 0, 3 and 6 of 8, then the final state.
    assert_eq!(gif.delays, vec![15, 15, 15, 200]);
    assert_eq!(s.frames, 4);
    // Frames differ: the arm moves and the strip's step counter changes.
    assert_ne!(gif.frames[0], gif.frames[1]);
}

#[test]
fn both_arms_side_by_side_become_an_mp4_that_decodes_to_the_gifs_frames() {
    let (gif_out, mp4_out) = (tmp("both.gif"), tmp("both.mp4"));
    let both = |out: PathBuf| VideoArgs {
        arm: "both".into(),
        ..args(out, 1)
    };
    let g = run(&both(gif_out.clone())).unwrap();
    let m = run(&both(mp4_out.clone())).unwrap();
    let gif = animation::decode(&gif_out).unwrap();
    let mp4 = movie::decode(&mp4_out).unwrap();
    let _ = (
        std::fs::remove_file(&gif_out),
        std::fs::remove_file(&mp4_out),
    );
    let arms: Vec<Arm> = m.records.iter().map(|r| r.arm).collect();
    assert_eq!(arms, vec![Arm::Baseline, Arm::Probeact]);
    let strip = overlay::strip_height(1);
    let (w, h) = (2 * 64 + sink::GAP, 64 + strip);
    assert_eq!(m.size, (w, h));
    assert_eq!((gif.width, gif.height), (w, h));
    // The same episodes: the same number of frames and durations in both formats (H.264 pads to even sizes).
    assert_eq!((mp4.width, mp4.height), (w + w % 2, h + h % 2));
    let mut delays = vec![5u16; STEPS];
    delays.push(200);
    assert_eq!(gif.delays, delays);
    assert_eq!(
        mp4.durations,
        delays.iter().map(|d| u32::from(*d)).collect::<Vec<_>>()
    );
    assert_eq!((g.frames, m.frames), (STEPS + 1, STEPS + 1));
    // Each MP4 frame is the GIF's frame up to lossy coding (256 colours vs H.264 at ~0.8 bit a pixel).
    for (k, (gf, mf)) in gif.frames.iter().zip(&mp4.frames).enumerate() {
        let mut err = 0.0;
        for y in 0..h {
            for x in 0..w {
                for c in 0..3 {
                    err += f64::from(
                        gf[(y * w + x) * 4 + c].abs_diff(mf[(y * mp4.width + x) * 3 + c]),
                    );
                }
            }
        }
        let mae = err / (w * h * 3) as f64;
        assert!(mae < 8.0, "frame {k}: mean abs difference {mae}");
    }
    // The end-effector dot (magenta) is drawn in both panels of the GIF's last frame.
    let last = gif.frames.last().unwrap();
    let magenta = |x0: usize, x1: usize| {
        (0..64)
            .flat_map(|y| (x0..x1).map(move |x| (y * w + x) * 4))
            .filter(|i| last[*i..*i + 3] == overlay::EE[..])
            .count()
    };
    assert!(magenta(0, 64) > 0 && magenta(64 + sink::GAP, w) > 0);
}
