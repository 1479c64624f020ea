//! `probeact video`: one benchmark episode as an MP4 (H.264) or animated GIF of the agentview camera with the
//! chain drawn in
//! — tracks, the target, detections, zones, the simulator's true objects and the end effector, projected
//! through the camera's pinhole model ([`camera`]) — and a text strip: step, phase, subtask, the last event,
//! ‖a_cbf − a‖, the command and the zone count ([`overlay`] has the legend).
//!
//! The episode runs through [`run_arm_observed`], the benchmark's own episode loop ([`run_arm`] is the same
//! function with a no-op observer), so the video shows exactly the episode `probeact eval` scores, and the
//! command prints the same [`EpisodeRecord`]. Rendering happens in the observer, after each step's action was
//! sent: the image shows the scene after the action, the marks what the chain saw and decided on that step
//! (one control step, 50 ms, earlier). The video's own cameras are separate from the policy's, so they change
//! nothing the policy sees; under a sensor-noise perturbation the frame is corrupted with the episode's noise
//! model (its frame index counts video frames, so the pattern is not the policy's own).
//!
//! The output's extension picks the format ([`sink::Format`]): `.mp4` is H.264 from Cisco's OpenH264 built from
//! source ([`movie`]), `.gif` the 256-colour GIF ([`animation`]). `--arm both` runs the baseline and then the
//! ProbeAct arm of the same episode and shows them side by side in one video ([`sink::side_by_side`]). A frame
//! is shown `every × 5` hundredths of a second (real time at 20 Hz control); the last frame (the final state,
//! with the outcome in the strip) is held for 2 s.
//!
//! ```sh
//! probeact video --suite libero_spatial --task 0 --init 15 --out ep.mp4        # shipped BcPolicy and probe
//! probeact video --policy expert --expert-grasp-offset 0.06,0,0 --task 0 --init 15 --arm both --out phantom.mp4
//! probeact video --manifest demo-out/manifest.json --episode 1 --arm baseline --out ep1-base.gif
//! ```
//!
//! `--rerun FILE` also (or, without `--out`, only) writes a rerun recording of the episode ([`recording`],
//! behind the `rerun` feature): every step's world state, actions, text and both cameras.
//!
//! MP4 against GIF, and the recording against both: BENCHMARKS.md (`video` section).
//!
//! ## Measured for the GIF (2026-12-13, this 2-core Intel Xeon Processor, release build, load average 8–10)
//!
//! The scripted expert with the phantom-grasp fault on libero_spatial task 0, init 15, ProbeAct arm, 450
//! steps, every step filmed at 256² (GIF 256×285, 451 frames, 18 MB):
//!
//! | render preset | wall | CPU (user) | per frame |
//! |---|---|---|---|
//! | robosuite (4× MSAA, default) | 316 s | 142 s | 654 ms rendering + drawing, 21 ms encoding |
//! | `--fast-render` | 216 s | 79 s | 417 ms rendering + drawing, 24 ms encoding |
//!
//! The episode itself takes about 6 s of that: rendering is nearly all of it. Split over a 100-step run
//! (same episode): rendering 248 ms (fast) / 395 ms (MSAA) per frame, drawing the marks and strip 0.1–0.2 ms,
//! quantising and encoding 13–14 ms. `Env::render` draws both policy cameras and the hand camera is thrown
//! away, so a one-camera render in sim-libero would about halve the frame cost. `--every 2` halves frames,
//! time and file size (baseline arm of the same episode, 290 steps, 146 frames: 80 s wall). Peak memory
//! 2.0 GB (libtorch and the GL context; `expert-eval` of the same episode: 1.4 GB).
//!
//! [`run_arm`]: crate::benchmark::run_arm

pub mod animation;
pub mod camera;
pub mod episodes;
mod film;
pub mod movie;
pub mod overlay;
pub mod quantize;
pub mod recording;
mod setup;
pub mod sink;
pub mod step;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;
use probeact_probe::{FixedProbe, Probe, TrainedProbe};
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Orientation, Preset};

use self::setup::{cfg, target};
use self::sink::{Format, Sink};
use super::demo::{shipped, SHIPPED_PROBE_FILE, SHIPPED_WEIGHTS_FILE};
use super::eval_cmd::{arms, resolve_probe_layer, PolicyArgs, PolicyKind};
use crate::benchmark::{run_arm_observed, Arm, EpisodeRecord, PerceptionSource, RunConfig};
use crate::episode::episode_seed;
use crate::error::EvalError;
use crate::intervention::{from_config, InterventionConfig};

pub use self::film::{compose, Film};

/// The camera the video shows.
pub const CAMERA: &str = "agentview";
/// Hundredths of a second per control step (20 Hz).
const STEP_CS: u16 = 5;
/// How long the last frame is held, hundredths of a second.
const HOLD_CS: u16 = 200;

/// Options of `video`.
#[derive(Debug, Clone, Args)]
pub struct VideoArgs {
    /// The policy (`bc`: the shipped weights unless `--weights`; `expert`: no hidden states, so the oracle
    /// perceives; `remote`: a deploy server at `--url`).
    #[command(flatten)]
    pub policy: PolicyArgs,
    /// Feed the chain the simulator's true object positions instead of the probe.
    #[arg(long)]
    pub oracle: bool,
    /// Probe file (default: the shipped probe; without it the oracle perceives, with a note).
    #[arg(long, conflicts_with = "oracle")]
    pub probe: Option<PathBuf>,
    /// Hidden-state layer the probe reads (default: the layer the probe file records).
    #[arg(long)]
    pub probe_layer: Option<usize>,
    /// Intervention config (TOML; `probeact config --defaults`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Suite (ignored with --manifest).
    #[arg(long, default_value = "libero_spatial")]
    pub suite: String,
    /// Task index or name (ignored with --manifest).
    #[arg(long, default_value = "0")]
    pub task: String,
    /// Init-state row (ignored with --manifest).
    #[arg(long, default_value_t = 0)]
    pub init: usize,
    /// Episode seed (default: the protocol's `episode_seed(7, task, init)`; ignored with --manifest).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Perturbation as JSON (`{"category": "camera", ...}`) or `@FILE`; default the nominal scene.
    #[arg(long, conflicts_with = "manifest")]
    pub perturbation: Option<String>,
    /// Take suite, task, init, seed and perturbation from this manifest's `--episode`.
    #[arg(long, requires = "episode")]
    pub manifest: Option<PathBuf>,
    /// Manifest episode id.
    #[arg(long, requires = "manifest")]
    pub episode: Option<usize>,
    /// The arm: `probeact` (the chain's actions executed), `baseline` (the chain watches), or `both` (baseline
    /// left, ProbeAct right, in one video).
    #[arg(long, default_value = "probeact")]
    pub arm: String,
    /// Output video: `.mp4` (H.264) or `.gif`.
    #[arg(long, required_unless_present = "rerun")]
    pub out: Option<PathBuf>,
    /// Also, or instead of the video, a rerun recording of every step (`.rrd`; open it with `rerun FILE`
    /// from `pip install rerun-sdk`). Needs a binary built with the `rerun` feature. With `--arm both`,
    /// both arms in one file, under `baseline/` and `probeact/`.
    #[arg(long)]
    pub rerun: Option<PathBuf>,
    /// Image size, pixels (square; 1..=480, 16..=480 for MP4).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// Render every k-th control step (the last state is always shown).
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// Policy actions at most (default: the suite's limit for `bc`, 450 for `expert`, as `demo`).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Actions executed per policy query (an ablation; default, as `eval`: the policy's whole chunk).
    #[arg(long, value_parser = super::at_least_one)]
    pub actions_per_query: Option<usize>,
    /// Render without multisampling (faster on software GL; the policy's own cameras too).
    #[arg(long)]
    pub fast_render: bool,
    /// Show the image as OpenVLA-OFT's policy sees it (mirrored left-right) instead of upright.
    #[arg(long)]
    pub mirrored: bool,
    /// GIF colour quantiser speed, 1 (best) … 30 (fastest).
    #[arg(long, default_value_t = animation::DEFAULT_QUANT_SPEED)]
    pub quant_speed: i32,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct VideoSummary {
    /// The episode's benchmark records, one per arm filmed (baseline first with `--arm both`).
    pub records: Vec<EpisodeRecord>,
    /// Frames written.
    pub frames: usize,
    /// Video width and height, pixels (the image plus the text strip; two panels side by side with `both`).
    pub size: (usize, usize),
    /// Time spent rendering the frames (MuJoCo, software GL here).
    pub render: Duration,
    /// Time spent drawing the marks and the strip.
    pub draw: Duration,
    /// Time spent encoding them (GIF: quantising too; side by side: composing the pairs too).
    pub encode: Duration,
    /// Time spent rendering the rerun recording's cameras; zero without `--rerun`.
    pub recording_render: Duration,
    /// Time spent logging the recording (serialising, handing to its writer, closing the file).
    pub recording_log: Duration,
    /// The part of render + draw + encode spent inside the episodes (all of it but a side-by-side's encoding).
    pub in_episode: Duration,
    /// Wall time of the whole command.
    pub wall: Duration,
}

/// Runs the command: writes the video and returns the episode's records and the timings.
pub fn run(args: &VideoArgs) -> Result<VideoSummary, EvalError> {
    let t0 = Instant::now();
    if args.every == 0 {
        return Err(cfg("--every", "must be at least 1"));
    }
    let format = match &args.out {
        Some(out) => Some(Format::of_path(out, "--out")?),
        None if args.rerun.is_none() => {
            return Err(cfg(
                "--out",
                "a video (--out), a recording (--rerun), or both",
            ))
        }
        None => None,
    };
    if args.rerun.is_some() && !cfg!(feature = "rerun") {
        return Err(recording::unavailable("--rerun"));
    }
    let size = args.size as usize;
    let smallest = if format == Some(Format::Mp4) { 16 } else { 1 };
    if !(smallest..=480).contains(&size) {
        let of = args.out.as_ref().map(|o| format!(" for {}", o.display()));
        return Err(cfg(
            "--size",
            format!("{size} not in {smallest}..=480{}", of.unwrap_or_default()),
        ));
    }
    let filmed = if args.arm == "both" {
        vec![Arm::Baseline, Arm::Probeact]
    } else {
        match arms(std::slice::from_ref(&args.arm))?.as_slice() {
            [a] => vec![*a],
            _ => return Err(cfg("--arm", "one arm: baseline, probeact or both")),
        }
    };
    let expert = args.policy.policy == PolicyKind::Expert;
    // The shipped files are found at run time (as `demo` finds them), never at a path compiled in.
    let shipped_probe = shipped(SHIPPED_PROBE_FILE, "--probe");
    let probe_path = match (&args.probe, &shipped_probe) {
        (Some(p), _) => p.clone(),
        (None, Ok(p)) => p.clone(),
        (None, Err(_)) => PathBuf::new(),
    };
    let oracle = args.oracle || expert || (args.probe.is_none() && shipped_probe.is_err());
    if oracle && !args.oracle && !expert {
        if let Err(why) = &shipped_probe {
            eprintln!("NOTE: {why}; the chain's perception is the simulator oracle");
        }
    }
    if expert && args.probe.is_some() {
        return Err(cfg(
            "--probe",
            "the scripted expert has no hidden states: leave --probe out",
        ));
    }
    let config = match &args.config {
        Some(p) => InterventionConfig::load(p)?,
        None => InterventionConfig::default(),
    };
    let mut target = target(args)?;
    let default_weights = match args.policy.policy {
        PolicyKind::Bc if args.policy.weights.is_none() => Some(
            shipped(SHIPPED_WEIGHTS_FILE, "--weights")
                .map_err(|reason| cfg("--weights", reason))?,
        ),
        _ => None,
    };
    let built = args
        .policy
        .build(default_weights.as_deref(), oracle.then(Vec::new))?;
    let (mut pol, policy_size) = (built.policy, built.image_size);
    let probe: Box<dyn Probe> = if oracle {
        Box::new(FixedProbe::default())
    } else {
        crate::checksum::verify_or_warn(&probe_path, "probe file")?;
        Box::new(TrainedProbe::load(&probe_path, tch::Device::Cpu)?)
    };
    let mut chain = from_config(probe, &config, 1)?;
    let preset = if args.fast_render {
        Preset::Fast
    } else {
        Preset::Robosuite
    };
    let paths = DataPaths::from_env();
    let orientation = if args.mirrored {
        Orientation::OpenVlaOft
    } else {
        Orientation::Upright
    };
    let strip = overlay::strip_height(overlay::font_scale(size));
    for file in args.out.iter().chain(&args.rerun) {
        if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| EvalError::Io {
                path: dir.to_path_buf(),
                source,
            })?;
        }
    }
    let max_steps = args.max_steps.or(expert.then_some(450));
    let run = RunConfig {
        max_steps,
        actions_per_query: args.actions_per_query,
        probe_layer: if oracle {
            args.probe_layer.unwrap_or(0)
        } else {
            resolve_probe_layer(&probe_path, args.probe_layer)?
        },
        perception: if oracle {
            PerceptionSource::Oracle
        } else {
            PerceptionSource::Probe
        },
        // The ρ_clear flush target as in `eval` (RunConfig's default).
        ..RunConfig::default()
    };
    let file_sink = |width: usize| match (format, &args.out) {
        (Some(format), Some(out)) => {
            Sink::create(format, out, width, size + strip, STEP_CS, args.quant_speed).map(Some)
        }
        _ => Ok(None),
    };
    #[cfg(feature = "rerun")]
    let stream = match &args.rerun {
        Some(path) => Some(recording::open(path, &format!("video {}", args.arm))?),
        None => None,
    };
    let (mut records, mut kept) = (Vec::new(), Vec::new());
    let (mut render, mut draw, mut encode) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    let mut in_episode = Duration::ZERO;
    #[cfg_attr(not(feature = "rerun"), allow(unused_mut))]
    let (mut rec_render, mut rec_log) = (Duration::ZERO, Duration::ZERO);
    for &arm in &filmed {
        // A fresh scene per arm, as `eval` builds one per episode and arm.
        let mut env = Env::with_perturbation(
            &paths,
            target.suite,
            &target.task,
            EnvConfig::default(),
            &target.perturbation,
        )?;
        if args.manifest.is_none() {
            target.spec.seed = args
                .seed
                .unwrap_or_else(|| episode_seed(7, env.task.index, args.init));
        }
        if let Some(size) = policy_size {
            env.enable_cameras(CameraConfig {
                size,
                preset,
                ..CameraConfig::default()
            })?;
        }
        let sink = match format {
            Some(_) if filmed.len() > 1 => Some(Sink::Memory(Vec::new())),
            _ => file_sink(size)?,
        };
        let mut film = match sink {
            Some(sink) => Some(Film::new(
                &env,
                size,
                orientation,
                preset,
                args.every,
                sink,
            )?),
            None => None,
        };
        #[cfg(feature = "rerun")]
        let mut rec = match (&stream, &args.rerun) {
            (Some(stream), Some(path)) => {
                let root = if filmed.len() > 1 {
                    format!("{}/", arm.name())
                } else {
                    String::new()
                };
                Some(recording::Recording::new(
                    stream.clone(),
                    &root,
                    path,
                    &env,
                    size,
                    preset,
                    args.every,
                )?)
            }
            _ => None,
        };
        let bar = super::progress(
            max_steps.unwrap_or_else(|| target.suite.max_steps()),
            "steps",
            args.quiet,
        );
        let record = run_arm_observed(
            &mut env,
            pol.as_mut(),
            &mut chain,
            &target.spec,
            arm,
            &run,
            &mut |env, v| {
                if let Some(f) = film.as_mut() {
                    f.observe(env, v);
                }
                #[cfg(feature = "rerun")]
                if let Some(r) = rec.as_mut() {
                    r.observe(env, v);
                }
                bar.inc(1);
            },
        );
        bar.finish_and_clear();
        if let Some(mut film) = film {
            film.end(&mut env, &record)?;
            (render, draw, encode) = (render + film.render, draw + film.draw, encode + film.encode);
            in_episode += film.render + film.draw + film.encode;
            kept.push(film.into_sink());
        }
        #[cfg(feature = "rerun")]
        if let Some(mut r) = rec {
            in_episode += r.render + r.log;
            r.end(&mut env, &record)?;
            (rec_render, rec_log) = (rec_render + r.render, rec_log + r.log);
        }
        records.push(record);
    }
    #[cfg(feature = "rerun")]
    if let (Some(stream), Some(path)) = (stream, &args.rerun) {
        let t = Instant::now();
        recording::close(stream, path)?;
        rec_log += t.elapsed();
    }
    let (frames, width) = match kept.as_mut_slice() {
        [Sink::Memory(left), Sink::Memory(right)] => {
            let t = Instant::now();
            let mut n = 0;
            // Memory sinks are made only for a video file, so there is one.
            if let Some(mut out) = file_sink(2 * size + sink::GAP)? {
                sink::side_by_side(left, right, ["BASELINE", "PROBEACT"], &mut out)?;
                n = out.finish()?;
            }
            encode += t.elapsed();
            (n, 2 * size + sink::GAP)
        }
        _ => {
            let t = Instant::now();
            let n = kept.pop().map_or(Ok(0), Sink::finish)?;
            encode += t.elapsed();
            (n, size)
        }
    };
    let summary = VideoSummary {
        records,
        frames,
        size: (width, size + strip),
        render,
        draw,
        encode,
        recording_render: rec_render,
        recording_log: rec_log,
        in_episode,
        wall: t0.elapsed(),
    };
    print!("{}", report(&summary, args));
    Ok(summary)
}

/// The lines printed at the end.
#[must_use]
pub fn report(s: &VideoSummary, args: &VideoArgs) -> String {
    let mut t = String::new();
    if let Some(out) = &args.out {
        t += &format!(
            "{} frames ({}×{}) -> {}\n",
            s.frames,
            s.size.0,
            s.size.1,
            out.display()
        );
    }
    if let Some(rrd) = &args.rerun {
        t += &format!(
            "rerun recording -> {} ({:.1} s rendering its cameras, {:.1} s logging; open: rerun {})\n",
            rrd.display(),
            s.recording_render.as_secs_f64(),
            s.recording_log.as_secs_f64(),
            rrd.display()
        );
    }
    for r in &s.records {
        t += &format!(
            "{} {} init {} seed {} ({}), {} arm: {} in {} steps, {} events, {} zones{}\n",
            r.suite,
            r.task,
            r.init,
            r.seed,
            r.category,
            r.arm.name(),
            if r.success { "success" } else { "failure" },
            r.steps,
            r.events.len(),
            r.intervention.zones_added,
            r.error
                .as_ref()
                .map(|e| format!(" (error: {e})"))
                .unwrap_or_default(),
        );
        if !r.events.is_empty() {
            let ev: Vec<String> = r
                .events
                .iter()
                .map(|(step, e)| format!("{step} {}", overlay::variant_name(e).to_lowercase()))
                .collect();
            t += &format!("  events: {}\n", ev.join(", "));
        }
    }
    let per = |d: Duration| d.as_secs_f64() * 1e3 / s.frames.max(1) as f64;
    let frames = s.render + s.draw + s.encode;
    let episodes: f64 = s.records.iter().map(|r| r.wall_s).sum();
    t += &format!(
        "wall {:.1} s: episodes {:.1} s without the frames; frames {:.1} ms each ({:.1} rendering, {:.1} drawing, {:.1} encoding)\n",
        s.wall.as_secs_f64(),
        (episodes - s.in_episode.as_secs_f64()).max(0.0),
        per(frames),
        per(s.render),
        per(s.draw),
        per(s.encode)
    );
    t
}

#[cfg(test)]
mod tests;
