//! `probeact collect-probe-data`: rollouts of a [`BcPolicy`] writing, per control step, the pooled hidden
//! states of the requested layers and poolings with the true positions of the objects of interest (§4,
//! "Probe training": hidden-state / object-position pairs from the policy's own rollouts), in the probe
//! crate's dataset format ([`probeact_probe::dataset`]).
//!
//! - **Protocol**: the benchmark's ([`crate::benchmark::RunConfig`] defaults): 10 settling no-ops, then the
//!   policy is queried every step and the first action of its chunk executed (`actions_per_query = 1`), so
//!   every executed action has the hidden state of its own forward pass. A frame pairs that hidden state
//!   with the positions in the observation the policy saw ([`Interests::positions`](crate::benchmark::truth::Interests::positions): pick objects, then place
//!   targets, names stored).
//! - **Split** (`shared/EXPERIMENT.md`, split `probe-train`): episode seeds come from their own base
//!   ([`DEFAULT_SEED`], not the benchmark manifest's 20261213 nor bc-eval's 7) and are *checked* against
//!   every seed of the default and paper-scale benchmark manifests and of bc-eval's nominal episodes; a
//!   collision is an error. `--perturbed` draws LIBERO-plus perturbations through the manifest builder
//!   with that base seed and those seeds excluded, cycling the seven categories.
//! - **Output**: `DIR/shard-NNN.pafr`, one [`DatasetWriter`] file per worker (episode ids are global, so the
//!   shards form one [`probeact_probe::Dataset`]), and `DIR/meta.json` (command, seeds, split, inits, weights
//!   sha256, every episode with its shard).
//!
//! Measured (Intel Xeon, 2 shared cores under load average 3.5–7 from other jobs, 2026-12-13, release
//! build): the default BcPolicy architecture (128², dim 192, 6 layers), all 7 layers × 4 poolings = 28
//! channels in f16, robosuite rendering, 2 workers, libero_spatial tasks 0 and 1, 20 steps each: 40 frames
//! in 36.2 s wall (1.1 frames/s, environment construction and the 10 settling steps included), 51.3 KB per
//! frame (2.6 GB per 50,000 frames; the paper-default channel alone, 16 × 192 f16, is 6 KB). Perturbed
//! episodes rebuild their scene each time (~10 s each in a debug build here).

mod plan;
mod rollout;

pub use plan::{benchmark_seeds, parse_layers, parse_pooling, parse_poolings};

use super::train_policy::sha256_file;
use super::Range;
use crate::benchmark::run_pool;
use crate::error::EvalError;
use crate::policy::bc::BcPolicy;
use crate::policy::build::{PolicyArgs, PolicyKind};
use clap::Args;
use plan::{plan, Job};
use probeact_probe::{Channel, DatasetHeader, DatasetWriter, FeatureDtype, Pooling};
use probeact_sim_libero::perturb::Category;
use probeact_sim_libero::{CameraConfig, DataPaths, Preset, Suite};
use rollout::{episode, Ctx, Worker};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Default base seed of probe-training episodes: none of the benchmark's (manifest 20261213, bc-eval 7,
/// demonstrations 1000).
pub const DEFAULT_SEED: u64 = 424_242;
/// The split name written into every artifact.
pub const SPLIT: &str = "probe-train";
/// The largest layer index `--layers` may name for a remote policy (OpenVLA-OFT's 7B has 32).
const REMOTE_MAX_LAYER: u32 = 256;

/// The shape of a policy's hidden states, for the dataset's channels and the cameras.
struct HiddenShape {
    /// The largest layer index.
    layers: u32,
    /// Cells per side of the image patch grid.
    grid: usize,
    /// Token width.
    dim: usize,
    /// Camera resolution.
    image_size: u32,
}

/// Shard file extension.
pub const SHARD_EXT: &str = "pafr";

/// Options of `collect-probe-data`.
#[derive(Debug, Clone, Args)]
pub struct CollectProbeDataArgs {
    /// The policy whose hidden states are collected: `bc` (`--weights`, required) or `remote` (an OpenVLA-OFT
    /// deploy server at `--url` returning hidden states; give `--layers` as the layer(s) it returns and
    /// `--hidden-dim`, `--hidden-grid` as their size).
    #[command(flatten)]
    pub policy: PolicyArgs,
    /// `remote`: the width of the server's hidden states (OpenVLA-OFT's LLaMA-2 7B: 4096).
    #[arg(long, default_value_t = 4096)]
    pub hidden_dim: usize,
    /// `remote`: cells per side of the server's pooled patch grid (`server.py --hidden_grid`, default 4).
    #[arg(long, default_value_t = 4)]
    pub hidden_grid: usize,
    /// Suite.
    #[arg(long)]
    pub suite: String,
    /// Task indices.
    #[arg(long, default_value = "0..10")]
    pub tasks: Range,
    /// Init-state indices.
    #[arg(long, default_value = "0..50")]
    pub inits: Range,
    /// Episodes per (task, init state), each with its own seed.
    #[arg(long, default_value_t = 1)]
    pub episodes_per_init: usize,
    /// Base seed (default 424242, disjoint from the benchmark's; checked).
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// Worker threads, each with its own environment, policy copy and shard file.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// With --perturbed, only these categories (comma-separated: camera, robot_init, language, light,
    /// background, sensor_noise, layout; default all seven). Background and layout open extra asset files.
    #[arg(long, value_delimiter = ',', requires = "perturbed")]
    pub categories: Vec<String>,
    /// Collect only shard i of N of the episode plan (`i/N`, round robin on the episode id; ids stay global,
    /// so the shard files of every i, put in one folder, form one dataset). For one process per GPU context.
    #[arg(long)]
    pub shard: Option<super::eval_cmd::Shard>,
    /// Output folder (created; must not hold shards already).
    #[arg(long)]
    pub out: PathBuf,
    /// Layers: `all` or indices (`0..=6`, `2,4`); 0 is the embedded input.
    #[arg(long, default_value = "all")]
    pub layers: String,
    /// Poolings: `all` or a comma list of img-spatial (4×4), img-spatial-NxN, img-mean, last, lang-mean.
    #[arg(long, default_value = "all")]
    pub poolings: String,
    /// Storage precision of the features: f16 or f32.
    #[arg(long, default_value = "f16")]
    pub dtype: String,
    /// Policy actions per episode (default: the suite's limit).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Draw a LIBERO-plus perturbation per episode (the seven categories in turn) instead of nominal scenes.
    #[arg(long)]
    pub perturbed: bool,
    /// Render without multisampling (use what the demonstrations used).
    #[arg(long)]
    pub fast_render: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// One collected episode, as listed in `meta.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeEpisode {
    /// Episode id in the dataset (global over shards).
    pub id: u64,
    /// Task index.
    pub task: usize,
    /// Init-state row.
    pub init: usize,
    /// Episode seed.
    pub seed: u64,
    /// Perturbation category (`none` when nominal).
    pub category: Category,
    /// Its level (0 when nominal).
    pub level: u8,
    /// The shard file holding its frames.
    pub shard: String,
    /// Policy actions executed (= frames written).
    pub steps: usize,
    /// The goal held.
    pub success: bool,
}

/// What [`run`] reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CollectSummary {
    /// Episodes, in id order.
    pub episodes: Vec<ProbeEpisode>,
    /// Frames written.
    pub frames: usize,
    /// Bytes of all shards.
    pub bytes: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Shard files.
    pub shards: Vec<PathBuf>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> EvalError + '_ {
    move |source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Runs the collection, writes `meta.json`, prints the summary.
pub fn run(args: &CollectProbeDataArgs) -> Result<CollectSummary, EvalError> {
    let t0 = Instant::now();
    let suite = Suite::from_name(&args.suite)?;
    if args.episodes_per_init == 0 {
        return Err(EvalError::Config {
            field: "--episodes-per-init".into(),
            reason: "must be at least 1".into(),
        });
    }
    let dtype = match args.dtype.as_str() {
        "f16" => FeatureDtype::F16,
        "f32" => FeatureDtype::F32,
        other => {
            return Err(EvalError::Config {
                field: "--dtype".into(),
                reason: format!("`{other}` is not f16 or f32"),
            })
        }
    };
    // What the hidden states look like: BcPolicy's from its file, a server's from the flags.
    let (shape, policy_meta) = match args.policy.policy {
        PolicyKind::Bc => {
            let weights = args.policy.weights_or(None)?;
            crate::checksum::verify_or_warn(&weights, "weight file")?;
            let (probe, header) = BcPolicy::load(&weights, tch::Device::Cpu)?;
            let c = probe.config().clone();
            let (sha, weight_bytes) = sha256_file(&weights)?;
            let meta = serde_json::json!({
                "policy": "bc",
                "weights": weights.display().to_string(),
                "weights_sha256": sha,
                "weights_bytes": weight_bytes,
                "weights_meta": header.meta,
                "policy_config": c,
            });
            (
                HiddenShape {
                    layers: c.layers as u32,
                    grid: c.grid,
                    dim: c.dim,
                    image_size: c.image_size as u32,
                },
                meta,
            )
        }
        PolicyKind::Remote => {
            if args.layers.trim() == "all" {
                return Err(EvalError::Config {
                    field: "--layers".into(),
                    reason: "--policy remote: give the layer(s) the server returns (server.py --hidden_layer)".into(),
                });
            }
            let remote = args.policy.remote_config()?;
            let meta = serde_json::json!({
                "policy": "remote",
                "url": remote.url,
                "hidden_dim": args.hidden_dim,
                "hidden_grid": args.hidden_grid,
                "image_size": args.policy.image_size,
            });
            (
                HiddenShape {
                    layers: REMOTE_MAX_LAYER,
                    grid: args.hidden_grid,
                    dim: args.hidden_dim,
                    image_size: args.policy.image_size,
                },
                meta,
            )
        }
        PolicyKind::Expert => {
            return Err(EvalError::Config {
                field: "--policy".into(),
                reason: "the scripted expert has no hidden states: use bc or remote".into(),
            })
        }
    };
    let layers = parse_layers(&args.layers, shape.layers)?;
    let poolings = parse_poolings(&args.poolings)?;
    if let Some(g) = poolings.iter().find_map(|p| match p {
        Pooling::ImgSpatial { grid } if *grid > shape.grid => Some(*grid),
        _ => None,
    }) {
        return Err(EvalError::Config {
            field: "--poolings".into(),
            reason: format!(
                "grid {g} exceeds the policy's {0}×{0} patch grid",
                shape.grid
            ),
        });
    }
    let channels: Vec<Channel> = layers
        .iter()
        .flat_map(|&l| {
            poolings.iter().map(move |&pooling| Channel {
                layer: Some(l),
                pooling,
                dim: pooling.output_dim(shape.dim),
            })
        })
        .collect();
    let paths = DataPaths::from_env();
    let mut jobs = plan(args, suite, &paths)?;
    if let Some(sh) = args.shard {
        jobs.retain(|j| sh.owns(j.id as usize));
    }
    // Sharded runs name their files (and meta) by shard, so that the folders of all shards can be joined.
    let tag = args.shard.map_or(String::new(), |sh| {
        format!("s{:03}of{:03}-", sh.index, sh.count)
    });

    let meta_path = args.out.join(format!("{tag}meta.json"));
    if meta_path.exists() {
        return Err(EvalError::Config {
            field: "--out".into(),
            reason: format!(
                "{} already holds a probe dataset; choose another folder",
                args.out.display()
            ),
        });
    }
    std::fs::create_dir_all(&args.out).map_err(io_err(&args.out))?;
    let provenance = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "split": SPLIT,
        "suite": suite.name(),
        "tasks": args.tasks.values(),
        "shard": args.shard.map(|sh| format!("{}/{}", sh.index, sh.count)),
        "inits": args.inits.values(),
        "episodes_per_init": args.episodes_per_init,
        "base_seed": args.seed,
        "seeds": "episode_seed(base, task, init) ^ (k << 48) when nominal; the manifest builder's stream on base when perturbed; checked disjoint from the default and paper-scale benchmark manifests and bc-eval (base 7)",
        "perturbed": args.perturbed,
        "categories": args.categories,
        "protocol": "10 no-op actions, then query every step and execute the first action (actions_per_query = 1)",
        "policy": policy_meta,
        "max_steps": args.max_steps.unwrap_or_else(|| suite.max_steps()),
        "render": if args.fast_render { "fast" } else { "robosuite" },
    });
    let dataset_header = DatasetHeader::new(dtype, channels.clone(), provenance.clone());
    let cams = CameraConfig {
        size: shape.image_size,
        preset: if args.fast_render {
            Preset::Fast
        } else {
            Preset::Robosuite
        },
        ..CameraConfig::default()
    };
    let ctx = Ctx {
        paths: &paths,
        suite,
        cams,
        max_steps: args.max_steps,
    };
    let workers = args.jobs.clamp(1, jobs.len().max(1));
    tch::set_num_threads(1);
    let bar = super::progress(jobs.len(), "episodes", args.quiet);
    let next_shard = AtomicUsize::new(0);
    let shards: Vec<PathBuf> = (0..workers)
        .map(|i| args.out.join(format!("{tag}shard-{i:03}.{SHARD_EXT}")))
        .collect();
    let mut episodes = Vec::new();
    let mut frames = 0usize;
    run_pool(
        jobs,
        workers,
        || {
            let i = next_shard.fetch_add(1, Ordering::SeqCst);
            let path = &shards[i.min(shards.len() - 1)];
            let built = args.policy.build(None, Some(layers.clone()))?;
            Ok(Worker {
                env: None,
                policy: built.policy,
                writer: DatasetWriter::create(path, dataset_header.clone())?,
                shard: path
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            })
        },
        |w, job: Job| episode(w, &job, &ctx),
        |r| {
            let e = r?;
            frames += e.steps;
            bar.inc(1);
            episodes.push(e);
            let ok = episodes.iter().filter(|e| e.success).count();
            bar.set_message(format!("{frames} frames, success {ok}/{}", episodes.len()));
            Ok(())
        },
    )?;
    bar.finish_and_clear();
    episodes.sort_by_key(|e| e.id);
    let shards: Vec<PathBuf> = shards.into_iter().filter(|p| p.exists()).collect();
    let mut bytes = 0;
    for p in &shards {
        bytes += std::fs::metadata(p).map_err(io_err(p))?.len();
    }
    let summary = CollectSummary {
        seconds: t0.elapsed().as_secs_f64(),
        frames,
        bytes,
        shards,
        episodes,
    };
    let mut meta = provenance;
    meta["channels"] = serde_json::to_value(&channels).unwrap_or_default();
    meta["dtype"] = serde_json::to_value(dtype).unwrap_or_default();
    meta["summary"] = serde_json::to_value(&summary).unwrap_or_default();
    let text = serde_json::to_string_pretty(&meta).unwrap_or_default();
    std::fs::write(&meta_path, text).map_err(io_err(&meta_path))?;
    let ok = summary.episodes.iter().filter(|e| e.success).count();
    println!(
        "{}: {} episodes ({ok} successes), {} frames × {} channels, {:.1} MB in {} shards, {:.1} s ({:.1} frames/s)",
        args.out.display(),
        summary.episodes.len(),
        summary.frames,
        channels.len(),
        summary.bytes as f64 / 1e6,
        summary.shards.len(),
        summary.seconds,
        summary.frames as f64 / summary.seconds.max(1e-9),
    );
    Ok(summary)
}
