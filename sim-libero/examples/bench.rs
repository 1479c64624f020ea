//! Times sim-libero against Python LIBERO (`tools/bench_side_by_side.sh` runs it next to `tools/bench_libero.py`);
//! prints one JSON line.
//!
//! Per-step mode (default): `Env::step` without rendering and with two cameras (agentview + hand) drawn after
//! every step, on one task and init state.
//!
//! Episode mode (`--episode`, issue 17): one whole episode as OpenVLA-OFT's loop runs it. The scene build
//! (`Env::new`, `enable_cameras`, then `reset`, which loads the init state) is timed on its own, first cold (the
//! process's first env: EGL contexts, meshes from disk) then warm (a second build, the one whose episode runs);
//! then `--wait` no-op actions and `--actions` actions of the deterministic chunk sequence `chunk`, the two policy
//! images read once per chunk of 8 (`render_images`, what a policy query reads), every observation synced (the
//! lazy renderer).
//!
//! ```text
//! cargo run --release -p probeact-sim-libero --example bench -- [--suite libero_spatial] [--task 0] [--init 0] [--actions 50] [--size 256]
//! cargo run --release -p probeact-sim-libero --example bench -- --episode [--actions 220] [--wait 10] [--size 128] [--fixtures F.json]
//! ```

use clap::Parser;
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Pose, Preset, Suite};
use std::collections::BTreeMap;
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

#[derive(Parser)]
// A later flag wins, so tools/bench_side_by_side.sh can append --size / --actions to the user's arguments.
#[command(args_override_self = true)]
struct Args {
    /// Suite.
    #[arg(long, default_value = "libero_spatial")]
    suite: String,
    /// Task index or name.
    #[arg(long, default_value = "0")]
    task: String,
    /// Init state.
    #[arg(long, default_value_t = 0)]
    init: usize,
    /// Actions per timed run (per-step mode, default 50); policy actions after the wait (episode mode, default
    /// 220, libero_spatial's max_steps).
    #[arg(long)]
    actions: Option<usize>,
    /// Camera size.
    #[arg(long, default_value_t = 256)]
    size: u32,
    /// Also time the `Fast` render preset (no MSAA; per-step mode).
    #[arg(long)]
    fast: bool,
    /// Timed runs per variant; the fastest is reported (per-step mode).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Episode mode (see the file's docs).
    #[arg(long)]
    episode: bool,
    /// No-op actions before the policy's first query (episode mode; OpenVLA-OFT's 10).
    #[arg(long, default_value_t = 10)]
    wait: usize,
    /// Fixture poses to use instead of sampling (episode mode): JSON `{name: {pos, quat}}`, as
    /// `tools/bench_libero.py --fixtures-out` writes them, so both sides run the very same scene.
    #[arg(long)]
    fixtures: Option<std::path::PathBuf>,
}

/// Actions per policy query (OpenVLA-OFT's chunk).
const CHUNK: usize = 8;

/// The per-step mode's action pattern, as in tools/bench_libero.py: a slow circle with the gripper toggling.
fn action(k: usize) -> [f64; 7] {
    let t = k as f64 * 0.1;
    [
        0.3 * t.sin(),
        0.3 * t.cos(),
        0.1 * (0.5 * t).sin(),
        0.0,
        0.0,
        0.05 * t.sin(),
        if (k / 20).is_multiple_of(2) {
            -1.0
        } else {
            1.0
        },
    ]
}

/// Chunk `c` of the episode mode's deterministic policy (same formula as `chunk` in tools/bench_libero.py): the
/// per-step pattern's actions `8c … 8c+7`, so the arm circles ~15 cm wide and the gripper closes and opens.
fn chunk(c: usize) -> [[f64; 7]; CHUNK] {
    std::array::from_fn(|i| action(c * CHUNK + i))
}

/// OpenVLA-OFT's no-op while objects settle.
const WAIT: [f64; 7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];

fn main() -> Res<()> {
    let args = Args::parse();
    if args.episode {
        episode(&args)
    } else {
        per_step(&args)
    }
}

/// The scene build: `Env::new`, `enable_cameras`, `reset` (init state loaded); returns the env and the three
/// parts' seconds.
fn build(args: &Args, fixtures: &Option<BTreeMap<String, Pose>>) -> Res<(Env, [f64; 3])> {
    let t = Instant::now();
    let mut env = Env::new(
        &DataPaths::from_env(),
        Suite::from_name(&args.suite)?,
        &args.task,
        EnvConfig::default(),
    )?;
    if let Some(f) = fixtures {
        env.set_fixture_poses(f.clone())?;
    }
    let new_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    env.enable_cameras(CameraConfig {
        size: args.size,
        ..CameraConfig::default()
    })?;
    let cameras_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    env.reset(args.init, 0)?;
    Ok((env, [new_s, cameras_s, t.elapsed().as_secs_f64()]))
}

fn episode(args: &Args) -> Res<()> {
    let n = args.actions.unwrap_or(220);
    let fixtures: Option<BTreeMap<String, Pose>> = match &args.fixtures {
        Some(p) => Some(serde_json::from_str(&std::fs::read_to_string(p)?)?),
        None => None,
    };
    let t = Instant::now();
    drop(build(args, &fixtures)?);
    let build_first_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (mut env, [new_s, cameras_s, reset_s]) = build(args, &fixtures)?;
    let build_s = t.elapsed().as_secs_f64();
    let before = env.timing();

    let mut read_sums = Vec::new();
    let mut read_s = Vec::new();
    let t = Instant::now();
    for _ in 0..args.wait {
        env.step(&WAIT)?;
    }
    let mut last = None;
    for c in 0..n.div_ceil(CHUNK) {
        // A policy query reads both images of the current observation.
        let r = Instant::now();
        let im = env.render_images()?.ok_or("cameras are enabled")?;
        let sum: u64 = [&im.agentview, &im.eye_in_hand]
            .iter()
            .map(|img| {
                img.data
                    .iter()
                    .step_by(97)
                    .map(|v| u64::from(*v))
                    .sum::<u64>()
            })
            .sum();
        read_sums.push(sum);
        read_s.push(r.elapsed().as_secs_f64());
        for a in chunk(c).iter().take(n - c * CHUNK) {
            last = Some(env.step(a)?);
        }
    }
    let episode_s = t.elapsed().as_secs_f64();
    let tm = env.timing();
    let obs = last
        .map(|r| r.observation)
        .unwrap_or_else(|| env.observation());
    let steps = args.wait + n;
    let line = serde_json::json!({
        "impl": "rust", "mode": "episode", "suite": args.suite, "task": args.task, "init": args.init,
        "size": args.size, "wait": args.wait, "actions": n, "steps": steps, "reads": read_s.len(),
        "read_first_s": read_s.first(), "read_median_s": median(&read_s),
        "build_first_s": build_first_s, "build_s": build_s,
        "build_split": {"env_new_s": new_s, "enable_cameras_s": cameras_s, "reset_s": reset_s},
        "episode_s": episode_s,
        "ms_per_action": episode_s / steps as f64 * 1e3,
        "physics_s": tm.physics_s - before.physics_s, "sync_s": tm.sync_s - before.sync_s,
        "render_s": tm.render_s - before.render_s, "renders": tm.renders - before.renders,
        "fixtures_given": fixtures.is_some(),
        "final_eef": obs.eef_pos, "final_arm_qpos": obs.arm_qpos, "read_checksums": read_sums,
    });
    println!("{line}");
    Ok(())
}

fn median(v: &[f64]) -> Option<f64> {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

fn per_step(args: &Args) -> Res<()> {
    let actions = args.actions.unwrap_or(50);
    let paths = DataPaths::from_env();
    let mut env = Env::new(
        &paths,
        Suite::from_name(&args.suite)?,
        &args.task,
        EnvConfig::default(),
    )?;
    env.reset(args.init, 0)?;
    let mut cams = env.cameras(CameraConfig {
        size: args.size,
        ..CameraConfig::default()
    })?;
    // Warm-up (page in the arena, build GL resources).
    for k in 0..5 {
        env.step(&action(k))?;
        env.render(&mut cams)?;
    }
    let mut checksum = 0u64;
    let mut run = |env: &mut Env, cams: Option<&mut probeact_sim_libero::Cameras>| -> Res<f64> {
        let mut best = f64::INFINITY;
        let mut cams = cams;
        for _ in 0..args.repeats.max(1) {
            env.reset(args.init, 0)?;
            let t = Instant::now();
            for k in 0..actions {
                env.step(&action(k))?;
                if let Some(c) = cams.as_deref_mut() {
                    let im = env.render(c)?;
                    checksum = checksum
                        .wrapping_add(u64::from(im.agentview.data[im.agentview.data.len() / 2]));
                }
            }
            best = best.min(t.elapsed().as_secs_f64() / actions as f64 * 1e3);
        }
        Ok(best)
    };
    let no_render = run(&mut env, None)?;
    let with_render = run(&mut env, Some(&mut cams))?;
    let fast_ms = if args.fast {
        let mut fast = env.cameras(CameraConfig {
            size: args.size,
            preset: Preset::Fast,
            ..CameraConfig::default()
        })?;
        Some(run(&mut env, Some(&mut fast))?)
    } else {
        None
    };
    let line = serde_json::json!({
        "impl": "rust", "suite": args.suite, "task": args.task, "init": args.init, "actions": actions,
        "size": args.size, "step_ms": no_render, "step_render_ms": with_render,
        "step_render_fast_ms": fast_ms, "checksum": checksum,
    });
    println!("{line}");
    Ok(())
}
