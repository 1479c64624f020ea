//! `probeact collect-probe-data`: rollouts of a [`BcPolicy`] writing, per control step, the pooled hidden
//! states of the requested layers and poolings with the true positions of the objects of interest (§4,
//! "Probe training": hidden-state / object-position pairs from the policy's own rollouts), in the probe
//! crate's dataset format ([`probeact_probe::dataset`]).
//!
//! - **Protocol**: the benchmark's ([`crate::benchmark::RunConfig`] defaults): 10 settling no-ops, then the
//!   policy is queried every step and the first action of its chunk executed (`actions_per_query = 1`), so
//!   every executed action has the hidden state of its own forward pass. A frame pairs that hidden state
//!   with the positions in the observation the policy saw ([`Interests::positions`]: pick objects, then place
//!   targets, names stored).
//! - **Split** (`shared/EXPERIMENT.md`, split `probe-train`): episode seeds come from their own base
//!   ([`DEFAULT_SEED`], not the benchmark manifest's 20261213 nor bc-eval's 7) and are *checked* against
//!   every seed of the default and paper-scale benchmark manifests and of bc-eval's nominal episodes; a
//!   collision is an error. `--perturbed` draws LIBERO-plus perturbations through the manifest builder
//!   with that base seed and those seeds excluded, cycling the seven categories.
//! - **Output**: `DIR/shard-NNN.pafr`, one [`DatasetWriter`] file per worker (episode ids are global, so the
//!   shards form one [`probeact_probe::Dataset`]), and `DIR/meta.json` (command, seeds, split, inits, weights
//!   sha256, every episode with its shard).

use super::train_policy::sha256_file;
use super::Range;
use crate::benchmark::run_pool;
use crate::benchmark::truth::Interests;
use crate::episode::episode_seed;
use crate::error::EvalError;
use crate::policy::bc::BcPolicy;
use crate::policy::{Observation, Policy};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use probeact_probe::{Channel, DatasetHeader, DatasetWriter, FeatureDtype, HiddenState, Pooling};
use probeact_sim_libero::perturb::manifest::ManifestInputs;
use probeact_sim_libero::perturb::{Category, Manifest, ManifestConfig, Perturbation};
use probeact_sim_libero::suite::{NUM_INIT_STATES, NUM_WAIT_ACTIONS, WAIT_ACTION};
use probeact_sim_libero::{suite_tasks, CameraConfig, DataPaths, Env, EnvConfig, Preset, Suite};
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Default base seed of probe-training episodes: none of the benchmark's (manifest 20261213, bc-eval 7,
/// demonstrations 1000).
pub const DEFAULT_SEED: u64 = 424_242;
/// The split name written into every artifact.
pub const SPLIT: &str = "probe-train";
/// Shard file extension.
pub const SHARD_EXT: &str = "pafr";

/// Options of `collect-probe-data`.
#[derive(Debug, Clone, Args)]
pub struct CollectProbeDataArgs {
    /// BcPolicy weight file.
    #[arg(long)]
    pub weights: PathBuf,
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

#[derive(Debug, Clone)]
struct Job {
    id: u64,
    task: usize,
    init: usize,
    seed: u64,
    level: u8,
    perturbation: Perturbation,
}

/// Parses `all` (→ `0..=max`) or a [`Range`] of layer indices, each at most `max`.
pub fn parse_layers(s: &str, max: u32) -> Result<Vec<u32>, EvalError> {
    if s.trim() == "all" {
        return Ok((0..=max).collect());
    }
    let r: Range = s.parse().map_err(|reason| EvalError::Config {
        field: "--layers".into(),
        reason,
    })?;
    let mut out: Vec<u32> = Vec::new();
    for v in r.values() {
        let l = u32::try_from(v).ok().filter(|l| *l <= max);
        let l = l.ok_or_else(|| EvalError::Config {
            field: "--layers".into(),
            reason: format!("layer {v} does not exist (the policy has 0..={max})"),
        })?;
        if !out.contains(&l) {
            out.push(l);
        }
    }
    Ok(out)
}

/// Parses one pooling name: `img-spatial` (4×4, the paper's), `img-spatial-NxN`, `img-mean`, `last`,
/// `lang-mean` (the names of [`Pooling`]'s `Display`).
pub fn parse_pooling(s: &str) -> Result<Pooling, EvalError> {
    let s = s.trim();
    let bad = || EvalError::Config {
        field: "pooling".into(),
        reason: format!("`{s}` is not img-spatial, img-spatial-NxN, img-mean, last or lang-mean"),
    };
    Ok(match s {
        "img-spatial" => Pooling::ImgSpatial { grid: 4 },
        "img-mean" => Pooling::ImgMean,
        "last" => Pooling::LastToken,
        "lang-mean" => Pooling::LangMean,
        _ => {
            let (a, b) = s
                .strip_prefix("img-spatial-")
                .and_then(|g| g.split_once('x'))
                .ok_or_else(bad)?;
            let grid: usize = a.parse().map_err(|_| bad())?;
            if b.parse::<usize>().ok() != Some(grid) || grid == 0 {
                return Err(bad());
            }
            Pooling::ImgSpatial { grid }
        }
    })
}

/// Parses `all` (the four poolings of Table 5) or a comma list of [`parse_pooling`] names.
pub fn parse_poolings(s: &str) -> Result<Vec<Pooling>, EvalError> {
    if s.trim() == "all" {
        return Ok(vec![
            Pooling::ImgSpatial { grid: 4 },
            Pooling::ImgMean,
            Pooling::LastToken,
            Pooling::LangMean,
        ]);
    }
    let mut out = Vec::new();
    for p in s.split(',').filter(|p| !p.trim().is_empty()) {
        let p = parse_pooling(p)?;
        if !out.contains(&p) {
            out.push(p);
        }
    }
    if out.is_empty() {
        return Err(EvalError::Config {
            field: "--poolings".into(),
            reason: format!("{s:?} names no pooling"),
        });
    }
    Ok(out)
}

/// The seeds of every benchmark episode this build would run: the default and paper-scale manifests of
/// the four evaluation suites, and bc-eval's nominal episodes (base 7, every task and init state).
pub fn benchmark_seeds(paths: &DataPaths) -> Result<BTreeSet<u64>, EvalError> {
    let inputs = ManifestInputs::from_data(paths, &Suite::EVAL)?;
    let mut seeds = BTreeSet::new();
    for config in [ManifestConfig::default(), ManifestConfig::paper_scale()] {
        seeds.extend(
            Manifest::build(&config, &inputs)?
                .episodes
                .iter()
                .map(|e| e.seed),
        );
    }
    // libero_90 has the most tasks (90).
    for task in 0..100 {
        seeds.extend((0..NUM_INIT_STATES).map(|i| episode_seed(7, task, i)));
    }
    Ok(seeds)
}

/// The episodes to run, init-major (a run cut short covers every task about equally), ids in order.
fn plan(
    args: &CollectProbeDataArgs,
    suite: Suite,
    paths: &DataPaths,
) -> Result<Vec<Job>, EvalError> {
    let (tasks, inits, n) = (
        args.tasks.values(),
        args.inits.values(),
        args.episodes_per_init,
    );
    if let Some(i) = inits.iter().find(|i| **i >= NUM_INIT_STATES) {
        return Err(EvalError::Config {
            field: "--inits".into(),
            reason: format!("init state {i} is not in 0..{NUM_INIT_STATES}"),
        });
    }
    let excluded = benchmark_seeds(paths)?;
    let mut slots = Vec::new(); // (rank j within the task, task, seed, level, perturbation)
    if args.perturbed {
        let names: Vec<String> = suite_tasks(paths, suite)?
            .into_iter()
            .map(|t| t.name)
            .collect();
        let mut inputs = ManifestInputs::from_data(paths, &[suite])?;
        let wanted: Vec<&String> = tasks.iter().filter_map(|t| names.get(*t)).collect();
        inputs.tasks.retain(|t| wanted.contains(&&t.name));
        let per_category = (inits.len() * n).div_ceil(Category::PERTURBED.len());
        let config = ManifestConfig {
            name: "probe-train".into(),
            split: SPLIT.into(),
            suites: vec![suite],
            episodes_per_task: Category::PERTURBED
                .iter()
                .map(|c| (*c, per_category))
                .collect(),
            base_seed: args.seed,
            exclude_seeds: excluded,
        };
        let manifest = Manifest::build(&config, &inputs)?;
        for &task in &tasks {
            let name = names.get(task).ok_or_else(|| EvalError::Config {
                field: "--tasks".into(),
                reason: format!("{suite} has {} tasks, no task {task}", names.len()),
            })?;
            // Categories in turn: the r-th episode of each category, then the (r+1)-th, ...
            let mut eps: Vec<_> = manifest
                .episodes
                .iter()
                .filter(|e| &e.task == name)
                .collect();
            let mut rank = std::collections::HashMap::new();
            let mut keyed: Vec<_> = eps
                .drain(..)
                .map(|e| {
                    let r = rank.entry(e.category).or_insert(0usize);
                    *r += 1;
                    ((*r, e.category), e)
                })
                .collect();
            keyed.sort_by_key(|(k, _)| *k);
            for (j, (_, e)) in keyed.into_iter().take(inits.len() * n).enumerate() {
                slots.push((j, task, e.seed, e.level, e.perturbation.clone()));
            }
        }
    } else {
        for &task in &tasks {
            for j in 0..inits.len() * n {
                let seed = episode_seed(args.seed, task, inits[j / n]) ^ (((j % n) as u64) << 48);
                if excluded.contains(&seed) {
                    return Err(EvalError::Config {
                        field: "--seed".into(),
                        reason: format!(
                            "episode seed {seed} (task {task}) is a benchmark seed; choose another base"
                        ),
                    });
                }
                slots.push((j, task, seed, 0, Perturbation::None));
            }
        }
    }
    slots.sort_by_key(|s| (s.0, s.1));
    let unique: BTreeSet<u64> = slots.iter().map(|s| s.2).collect();
    if unique.len() != slots.len() {
        return Err(EvalError::Config {
            field: "--episodes-per-init".into(),
            reason: "two episodes share a seed".into(),
        });
    }
    Ok(slots
        .into_iter()
        .enumerate()
        .map(|(id, (j, task, seed, level, perturbation))| Job {
            id: id as u64,
            task,
            init: inits[j / n],
            seed,
            level,
            perturbation,
        })
        .collect())
}

/// One worker: its environment (kept across nominal episodes of one task), policy and shard.
struct Worker {
    env: Option<Env>,
    policy: BcPolicy,
    writer: DatasetWriter,
    shard: String,
}

/// Runs one episode under the benchmark's protocol, one frame per policy query.
fn episode(w: &mut Worker, job: &Job, ctx: &Ctx<'_>) -> Result<ProbeEpisode, EvalError> {
    let fresh = !matches!(job.perturbation, Perturbation::None)
        || w.env.as_ref().is_none_or(|e| e.task.index != job.task);
    if fresh {
        w.env = None; // one scene in memory at a time
        let mut e = Env::with_perturbation(
            ctx.paths,
            ctx.suite,
            &job.task.to_string(),
            EnvConfig::default(),
            &job.perturbation,
        )?;
        e.enable_cameras(ctx.cams.clone())?;
        w.env = Some(e);
    }
    let env = w.env.as_mut().ok_or(EvalError::Config {
        field: "task".into(),
        reason: "no environment".into(),
    })?;
    let max_steps = ctx.max_steps.unwrap_or_else(|| ctx.suite.max_steps());
    w.policy.reset();
    let mut last = env.reset(job.init, job.seed)?;
    for _ in 0..NUM_WAIT_ACTIONS {
        last = env.step(&WAIT_ACTION)?;
    }
    let interests = Interests::of(env);
    let names = interests.names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let instruction = env.instruction().to_string();
    let (mut steps, mut success) = (0usize, false);
    while steps < max_steps {
        let out = {
            let obs = Observation::from_env(env, &last.observation).unprivileged();
            w.policy.act(&obs, &instruction)?
        };
        let positions = interests.positions(env, &last.observation)?;
        let hidden: Vec<&HiddenState> = out.hidden.iter().collect();
        let step = u32::try_from(steps).unwrap_or(u32::MAX);
        w.writer
            .write_hidden(job.id, step, &positions, Some(&names), &hidden)?;
        let a = out.actions.first().ok_or(EvalError::Shape {
            what: "policy output".into(),
            expected: "at least one action".into(),
            got: "0".into(),
        })?;
        last = env.step(a)?;
        steps += 1;
        if last.success {
            success = true;
            break;
        }
    }
    w.writer.flush()?;
    Ok(ProbeEpisode {
        id: job.id,
        task: job.task,
        init: job.init,
        seed: job.seed,
        category: job.perturbation.category(),
        level: job.level,
        shard: w.shard.clone(),
        steps,
        success,
    })
}

/// What every worker shares.
struct Ctx<'a> {
    paths: &'a DataPaths,
    suite: Suite,
    cams: CameraConfig,
    max_steps: Option<usize>,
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
    let (probe, header) = BcPolicy::load(&args.weights, tch::Device::Cpu)?;
    let policy_config = probe.config().clone();
    drop(probe);
    let layers = parse_layers(&args.layers, policy_config.layers as u32)?;
    let poolings = parse_poolings(&args.poolings)?;
    if let Some(g) = poolings.iter().find_map(|p| match p {
        Pooling::ImgSpatial { grid } if *grid > policy_config.grid => Some(*grid),
        _ => None,
    }) {
        return Err(EvalError::Config {
            field: "--poolings".into(),
            reason: format!(
                "grid {g} exceeds the policy's {0}×{0} patch grid",
                policy_config.grid
            ),
        });
    }
    let channels: Vec<Channel> = layers
        .iter()
        .flat_map(|&l| {
            poolings.iter().map(move |&pooling| Channel {
                layer: Some(l),
                pooling,
                dim: pooling.output_dim(policy_config.dim),
            })
        })
        .collect();
    let (sha, weight_bytes) = sha256_file(&args.weights)?;
    let paths = DataPaths::from_env();
    let jobs = plan(args, suite, &paths)?;

    if args.out.join("meta.json").exists() {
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
        "inits": args.inits.values(),
        "episodes_per_init": args.episodes_per_init,
        "base_seed": args.seed,
        "seeds": "episode_seed(base, task, init) ^ (k << 48) when nominal; the manifest builder's stream on base when perturbed; checked disjoint from the default and paper-scale benchmark manifests and bc-eval (base 7)",
        "perturbed": args.perturbed,
        "protocol": "10 no-op actions, then query every step and execute the first action (actions_per_query = 1)",
        "weights": args.weights.display().to_string(),
        "weights_sha256": sha,
        "weights_bytes": weight_bytes,
        "weights_meta": header.meta,
        "policy_config": policy_config,
        "max_steps": args.max_steps.unwrap_or_else(|| suite.max_steps()),
        "render": if args.fast_render { "fast" } else { "robosuite" },
    });
    let dataset_header = DatasetHeader::new(dtype, channels.clone(), provenance.clone());
    let cams = CameraConfig {
        size: policy_config.image_size as u32,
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
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(jobs.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} episodes {elapsed_precise} (eta {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let next_shard = AtomicUsize::new(0);
    let shards: Vec<PathBuf> = (0..workers)
        .map(|i| args.out.join(format!("shard-{i:03}.{SHARD_EXT}")))
        .collect();
    let mut episodes = Vec::new();
    let mut frames = 0usize;
    run_pool(
        jobs,
        workers,
        || {
            let i = next_shard.fetch_add(1, Ordering::SeqCst);
            let path = &shards[i.min(shards.len() - 1)];
            let (mut policy, _) = BcPolicy::load(&args.weights, tch::Device::Cpu)?;
            policy.set_hidden_layers(layers.clone())?;
            Ok(Worker {
                env: None,
                policy,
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
    let meta_path = args.out.join("meta.json");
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn layer_lists() {
        assert_eq!(parse_layers("all", 2).unwrap(), vec![0, 1, 2]);
        assert_eq!(parse_layers("2,0,2", 6).unwrap(), vec![2, 0]);
        assert_eq!(parse_layers("1..=3", 6).unwrap(), vec![1, 2, 3]);
        assert!(parse_layers("7", 6).is_err());
        assert!(parse_layers("x", 6).is_err());
    }

    #[test]
    fn pooling_lists() {
        assert_eq!(parse_poolings("all").unwrap().len(), 4);
        assert_eq!(
            parse_poolings("img-spatial,last,img-spatial-4x4").unwrap(),
            vec![Pooling::ImgSpatial { grid: 4 }, Pooling::LastToken]
        );
        for bad in [
            "",
            "mean",
            "img-spatial-4x3",
            "img-spatial-0x0",
            "img-spatial-x",
        ] {
            assert!(parse_poolings(bad).is_err(), "{bad}");
        }
    }

    proptest! {
        #[test]
        fn pooling_names_round_trip(grid in 1usize..64, which in 0usize..4) {
            let p = [Pooling::ImgSpatial { grid }, Pooling::ImgMean, Pooling::LastToken, Pooling::LangMean][which];
            prop_assert_eq!(parse_pooling(&p.to_string()).unwrap(), p);
        }
    }
}
