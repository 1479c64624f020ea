//! `probeact eval`: a benchmark manifest × {baseline, ProbeAct} on parallel workers, one JSONL record per
//! (episode, arm) written as it finishes; rerunning the same command resumes (see
//! [`crate::benchmark::jsonl`]).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::progress;
use super::video::episodes::EpisodeVideos;
use super::video::recording::{self, EpisodeRecordings};
use clap::Args;
use probeact_probe::{FixedProbe, Probe, TrainedProbe};
use probeact_sim_libero::perturb::{Episode, Manifest};
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Preset};

use crate::benchmark::header::{self, PolicyPrint, ProtocolPrint, RENDERER_FIELD};
use crate::benchmark::jsonl;
use crate::benchmark::liberoplus::LiberoPlusRuns;
use crate::benchmark::{
    run_arm_observed, run_pool, trace::Trace, Arm, EpisodeRecord, EpisodeSpec, Fingerprint,
    PerceptionSource, Results, ResultsHeader, RunConfig,
};
use crate::error::EvalError;
use crate::intervention::{from_config, InterventionConfig};
use crate::policy::Policy;
use crate::{checksum, output};
use probeact_sim_libero::suite::NUM_WAIT_ACTIONS;

pub use crate::policy::build::{PolicyArgs, PolicyKind};

/// `i/N`: shard i of N (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("{s:?}: expected i/N, e.g. 0/4"))?;
        let index = i.trim().parse().map_err(|e| format!("{s:?}: {e}"))?;
        let count: usize = n.trim().parse().map_err(|e| format!("{s:?}: {e}"))?;
        if count == 0 || index >= count {
            return Err(format!("{s:?}: need 0 <= i < N"));
        }
        Ok(Self { index, count })
    }
}

impl Shard {
    /// The shard from `--shard`, else from Slurm (`SLURM_ARRAY_TASK_ID` / `SLURM_ARRAY_TASK_COUNT`) or a
    /// Kubernetes Indexed Job (`JOB_COMPLETION_INDEX` with `--shard-count`), else the whole manifest.
    pub fn resolve(
        explicit: Option<Shard>,
        count_hint: Option<usize>,
    ) -> Result<Option<Shard>, EvalError> {
        if explicit.is_some() {
            return Ok(explicit);
        }
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        let parse = |k: &str, v: String| {
            v.parse::<usize>().map_err(|e| EvalError::Config {
                field: k.into(),
                reason: format!("{v:?}: {e}"),
            })
        };
        let (index, count) = if let Some(i) = var("SLURM_ARRAY_TASK_ID") {
            let n = var("SLURM_ARRAY_TASK_COUNT")
                .map(|v| parse("SLURM_ARRAY_TASK_COUNT", v))
                .transpose()?;
            (parse("SLURM_ARRAY_TASK_ID", i)?, n.or(count_hint))
        } else if let Some(i) = var("JOB_COMPLETION_INDEX") {
            (parse("JOB_COMPLETION_INDEX", i)?, count_hint)
        } else {
            return Ok(None);
        };
        let count = count.ok_or(EvalError::Config {
            field: "--shard-count".into(),
            reason: "a shard index came from the environment but no shard count did".into(),
        })?;
        format!("{index}/{count}")
            .parse()
            .map(Some)
            .map_err(|reason| EvalError::Config {
                field: "shard".into(),
                reason,
            })
    }

    /// Whether episode `id` belongs to this shard (round robin, so every shard gets every category).
    pub fn owns(&self, id: usize) -> bool {
        id % self.count == self.index
    }
}

/// Options of `eval`.
#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    /// The benchmark manifest (JSON, from `probeact manifest`).
    #[arg(long)]
    pub manifest: PathBuf,
    /// The policy and its options.
    #[command(flatten)]
    pub policy: PolicyArgs,
    /// Probe file (from `train-probe`); it records the layer it was trained on, which the chain then reads.
    #[arg(long)]
    pub probe: Option<PathBuf>,
    /// Feed the chain the simulator's true object positions instead of a probe (an oracle; not the method).
    #[arg(long)]
    pub oracle: bool,
    /// Hidden-state layer the probe reads (default: the layer the probe file records; given, it must agree).
    #[arg(long)]
    pub probe_layer: Option<usize>,
    /// With `--oracle`: corrupt the true positions by Gaussian noise, σ per axis in metres, drawn anew every
    /// query from a generator seeded by the episode (a model of a probe's error; σ = median error / 1.538).
    #[arg(long, requires = "oracle", value_parser = non_negative_metres)]
    pub oracle_noise: Option<f64>,
    /// Do not give the chain the simulator's true pick object for the ρ_clear flush (the paper's §3.4 does):
    /// then there is no ρ_clear flush, and zones are cleared only by a placement or a new subtask.
    #[arg(long)]
    pub no_privileged_flush: bool,
    /// Intervention config (TOML; `probeact config --defaults` prints every key).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Arms to run, comma-separated.
    #[arg(long, default_value = "baseline,probeact", value_delimiter = ',')]
    pub arms: Vec<String>,
    /// Worker threads (each with its own environment, policy and chain).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Results file (JSONL); an existing one is resumed.
    #[arg(long)]
    pub out: PathBuf,
    /// Results files of this same run made elsewhere, e.g. on another machine with another renderer: the
    /// episodes they finished (without an error) are not run here, so a run split over machines goes on where
    /// another stopped; `merge --mixed-renderers` then joins the files. Each must be of this manifest, policy,
    /// probe, config, protocol and arms (only the renderer may differ), else nothing runs.
    #[arg(long, num_args = 1..)]
    pub skip_done: Vec<PathBuf>,
    /// Run shard i of N of the manifest (`i/N`, 0-based).
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Shard count when the index comes from `JOB_COMPLETION_INDEX` (or Slurm without a task count).
    #[arg(long)]
    pub shard_count: Option<usize>,
    /// Only the first n episodes of the manifest (after sharding).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Policy actions per episode (default: the manifest's `max_steps`, 600 in manifests made now; the suite's
    /// OpenVLA-OFT limit for a manifest that sets none).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Actions executed per policy query, in both arms (an ablation; default: the policy's whole chunk, as
    /// BcPolicy was measured and OpenVLA-OFT's LIBERO protocol runs; the probe reads each query's hidden state,
    /// the state machine and the filter act on every control step).
    #[arg(long, value_parser = super::at_least_one)]
    pub actions_per_query: Option<usize>,
    /// Render without multisampling.
    #[arg(long)]
    pub fast_render: bool,
    /// Also write a per-step trace of every episode and arm to `DIR/ep<id>-<arm>.jsonl`.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Also film episodes as MP4 (H.264, the `video` overlays) to `DIR/ep<id>-<arm>.mp4` (renders a frame per
    /// step: slow; see BENCHMARKS.md).
    #[arg(long)]
    pub videos: Option<PathBuf>,
    /// Which episodes `--videos` keeps.
    #[arg(long, value_enum, default_value = "failures", requires = "videos")]
    pub videos_of: super::video::episodes::Keep,
    /// Also write a rerun recording of episodes to `DIR/ep<id>-<arm>.rrd`: every step's end effector, tracks,
    /// detections, true objects, zones, actions before and after the filter, phase, events and both cameras
    /// (renders two images a step: slow, as `--videos`). Needs a binary built with the `rerun` feature.
    #[arg(long)]
    pub rerun: Option<PathBuf>,
    /// Which episodes `--rerun` keeps.
    #[arg(long, value_enum, default_value = "failures", requires = "rerun")]
    pub rerun_of: super::video::episodes::Keep,
    /// LIBERO-plus variants: give the policy the instruction LIBERO-plus's evaluation gives, the variant's file
    /// name with `_` → ` ` ("… view 0 0 100 0 0 initstate 5"; its issues #64/#65), not the clean one.
    #[arg(long)]
    pub liberoplus_suffixed_instruction: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalSummary {
    /// Records written by this run.
    pub written: Vec<EpisodeRecord>,
    /// Records that were already in the file.
    pub resumed: usize,
}

/// The hidden-state layer the probe in `path` reads: the layer its file records (`train-probe` writes it),
/// checked against `flag` (`--probe-layer`) when both are given. A probe fed another layer's hidden state
/// would run without complaint (every layer has the same width) and predict garbage, so a disagreement is an
/// error; a file without a recorded layer needs the flag.
pub fn resolve_probe_layer(path: &Path, flag: Option<usize>) -> Result<usize, EvalError> {
    checksum::verify_or_warn(path, "probe file")?;
    let probe = TrainedProbe::load(path, tch::Device::Cpu)?;
    let recorded = probe.config().layer.map(|l| l as usize);
    match (recorded, flag) {
        (Some(l), None) => Ok(l),
        (None, Some(f)) => Ok(f),
        (Some(l), Some(f)) if l == f => Ok(l),
        (Some(l), Some(f)) => Err(EvalError::Config {
            field: "--probe-layer".into(),
            reason: format!(
                "{} was trained on layer {l}, but --probe-layer says {f} (leave the flag out to use the probe's own)",
                path.display()
            ),
        }),
        (None, None) => Err(EvalError::Config {
            field: "--probe-layer".into(),
            reason: format!("{} records no layer: give --probe-layer", path.display()),
        }),
    }
}

/// Parses `--arms`.
pub fn arms(names: &[String]) -> Result<Vec<Arm>, EvalError> {
    names
        .iter()
        .map(|n| match n.trim() {
            "baseline" => Ok(Arm::Baseline),
            "probeact" => Ok(Arm::Probeact),
            other => Err(EvalError::Config {
                field: "--arms".into(),
                reason: format!("unknown arm {other:?} (baseline, probeact)"),
            }),
        })
        .collect()
}

/// The jobs this invocation owns: manifest order, both arms of an episode together.
pub fn jobs(
    manifest: &Manifest,
    arms: &[Arm],
    shard: Option<Shard>,
    limit: Option<usize>,
    done: &BTreeSet<(usize, Arm)>,
) -> Vec<(Episode, Arm)> {
    manifest
        .episodes
        .iter()
        .filter(|e| shard.is_none_or(|s| s.owns(e.id)))
        .take(limit.unwrap_or(usize::MAX))
        .flat_map(|e| arms.iter().map(move |&a| (e.clone(), a)))
        .filter(|(e, a)| !done.contains(&(e.id, *a)))
        .collect()
}

/// BcPolicy's weights when `--weights` is not given: the shipped file, found at run time as `demo` finds it
/// (`eval/weights/` in the current folder or one above it, or `$PROBEACT_WEIGHTS_DIR`).
fn default_weights(args: &EvalArgs) -> Option<PathBuf> {
    match (args.policy.policy, &args.policy.weights) {
        (PolicyKind::Bc, None) => {
            super::demo::shipped(super::demo::SHIPPED_WEIGHTS_FILE, "--weights").ok()
        }
        _ => None,
    }
}

/// The sha256s of the weight file (BcPolicy) and the probe file (probe perception), each verified against
/// the manifest beside it first ([`checksum::verify_or_warn`]).
fn checked_files(
    args: &EvalArgs,
    perception: PerceptionSource,
) -> Result<(Option<String>, Option<String>), EvalError> {
    let weights = match args.policy.policy {
        PolicyKind::Bc => Some(checksum::verify_or_warn(
            &args.policy.weights_or(default_weights(args).as_deref())?,
            "weight file",
        )?),
        _ => None,
    };
    let probe = match (&args.probe, perception) {
        (Some(p), PerceptionSource::Probe) => Some(checksum::verify_or_warn(p, "probe file")?),
        _ => None,
    };
    Ok((weights, probe))
}

/// The (episode, arm) pairs that the `--skip-done` files finished without an error.
///
/// # Errors
/// A file that cannot be read, has no header, or is of another run than `header` (a difference other than
/// the renderer), or whose records do not belong to `manifest`.
fn done_elsewhere(
    files: &[PathBuf],
    header: &ResultsHeader,
    manifest: &Manifest,
) -> Result<BTreeSet<(usize, Arm)>, EvalError> {
    let mut done = BTreeSet::new();
    for p in files {
        let file = jsonl::read::<EpisodeRecord>(p)?;
        let Some(h) = &file.header else {
            return Err(EvalError::Config {
                field: "--skip-done".into(),
                reason: format!(
                    "{} has no results header, so nothing shows it is a result of this run; nothing was run",
                    p.display()
                ),
            });
        };
        let fields = h.fingerprint.diff(&header.fingerprint, &[RENDERER_FIELD]);
        if !fields.is_empty() {
            return Err(EvalError::Config {
                field: "--skip-done".into(),
                reason: format!(
                    "{} is a result of another run ({}); nothing was run",
                    p.display(),
                    fields.join("; ")
                ),
            });
        }
        check_records(&file.records, manifest, p)?;
        done.extend(
            file.records
                .iter()
                .filter(|r| r.error.is_none())
                .map(EpisodeRecord::key),
        );
    }
    Ok(done)
}

/// The fingerprint of this invocation's run (see [`crate::benchmark::header`]).
#[allow(clippy::too_many_arguments)]
fn fingerprint(
    args: &EvalArgs,
    manifest_sha256: String,
    (weights_sha256, probe_sha256): (Option<String>, Option<String>),
    config: &InterventionConfig,
    perception: PerceptionSource,
    probe_layer: usize,
    arms: &[Arm],
    run: &RunConfig,
    image_size: Option<u32>,
) -> Result<Fingerprint, EvalError> {
    let url = match args.policy.policy {
        PolicyKind::Remote => Some(args.policy.remote_config()?.url),
        _ => None,
    };
    let renderer = match image_size {
        Some(_) => format!(
            "egl/{}/{}",
            header::egl_vendor(),
            if args.fast_render {
                "Fast"
            } else {
                "Robosuite"
            }
        ),
        None => "none".into(),
    };
    Ok(Fingerprint {
        manifest_sha256,
        policy: PolicyPrint {
            kind: format!("{:?}", args.policy.policy).to_lowercase(),
            weights_sha256,
            url,
            image_size,
            expert_grasp_offset: match args.policy.policy {
                PolicyKind::Expert => args.policy.expert_grasp_offset.clone(),
                _ => None,
            },
            expert_memory_trap: match args.policy.policy {
                PolicyKind::Expert => args.policy.expert_memory_trap,
                _ => None,
            },
            expert_max_attempts: match args.policy.policy {
                PolicyKind::Expert => args.policy.expert_max_attempts.filter(|&n| {
                    usize::from(n) != crate::policy::expert::ExpertConfig::default().max_attempts
                }),
                _ => None,
            },
        },
        probe_sha256,
        probe_layer: (perception == PerceptionSource::Probe).then_some(probe_layer),
        perception,
        oracle_noise_m: run.oracle_noise_m,
        intervention: serde_json::to_value(config).map_err(|e| EvalError::Config {
            field: "--config".into(),
            reason: format!("cannot record the config: {e}"),
        })?,
        protocol: ProtocolPrint {
            actions_per_query: run.actions_per_query,
            wait_actions: NUM_WAIT_ACTIONS,
            max_steps: run.max_steps,
            privileged_flush_target: run.privileged_flush_target,
            liberoplus_instruction: None,
        },
        arms: arms.to_vec(),
        renderer,
        mujoco: header::mujoco_version(),
        libtorch: header::libtorch_version(),
    })
}

/// `--oracle-noise`: a finite σ ≥ 0, metres.
fn non_negative_metres(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(v) => Err(format!("{v} is not a finite number >= 0")),
        Err(e) => Err(format!("{s:?}: {e}")),
    }
}

/// Checks the options that have no meaning at zero.
fn check_counts(args: &EvalArgs) -> Result<(), EvalError> {
    if args.jobs == 0 {
        return Err(EvalError::Config {
            field: "--jobs".into(),
            reason: "0 workers would run nothing: give at least 1".into(),
        });
    }
    if args.max_steps == Some(0) {
        return Err(EvalError::Config {
            field: "--max-steps".into(),
            reason: "0 policy actions would record every episode as a failure: give at least 1 (or leave it out for the suite's limit)".into(),
        });
    }
    Ok(())
}

/// Checks every record against the manifest's episode of the same id: a record of another manifest (or
/// another episode under the same id) is an error naming `path`.
///
/// # Errors
/// [`EvalError::Format`] naming the file, the record's key and the field that differs.
pub fn check_records(
    records: &[EpisodeRecord],
    manifest: &Manifest,
    path: &Path,
) -> Result<(), EvalError> {
    let by_id: std::collections::HashMap<usize, &Episode> =
        manifest.episodes.iter().map(|e| (e.id, e)).collect();
    for r in records {
        let bad = |what: String| EvalError::Format {
            path: path.to_path_buf(),
            reason: format!(
                "the record of episode {} ({}) {what}: it is not a record of this manifest",
                r.id,
                r.arm.name()
            ),
        };
        let Some(e) = by_id.get(&r.id) else {
            return Err(bad("has an id the manifest does not list".into()));
        };
        let mine = [
            ("suite", r.suite.clone(), e.suite.name().to_string()),
            ("task", r.task.clone(), e.task.clone()),
            ("init", r.init.to_string(), e.init_state.to_string()),
            ("category", r.category.clone(), category_name(e.category)),
            ("level", r.level.to_string(), e.level.to_string()),
            ("seed", r.seed.to_string(), e.seed.to_string()),
        ];
        if let Some((field, got, want)) = mine.iter().find(|(_, a, b)| a != b) {
            return Err(bad(format!(
                "has {field} {got:?} where the manifest has {want:?}"
            )));
        }
    }
    Ok(())
}

/// The errors of `records` grouped by message, most frequent first: `  N × message` per line.
pub fn errors_by_cause(records: &[EpisodeRecord]) -> String {
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for e in records.iter().filter_map(|r| r.error.as_deref()) {
        *counts.entry(e).or_default() += 1;
    }
    let mut v: Vec<(&str, usize)> = counts.into_iter().collect();
    v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    v.iter().map(|(m, n)| format!("  {n} × {m}\n")).collect()
}

/// Runs the command.
///
/// # Errors
/// Bad options and inputs before any episode runs (nothing is written then); [`EvalError::OtherRun`] for an
/// `--out` of another run; [`EvalError::EpisodesErrored`] after every record is written when an episode
/// errored.
pub fn run(args: &EvalArgs) -> Result<EvalSummary, EvalError> {
    check_counts(args)?;
    if args.rerun.is_some() && !cfg!(feature = "rerun") {
        return Err(recording::unavailable("--rerun"));
    }
    let manifest = Manifest::read_json(&args.manifest)?;
    // LIBERO-plus's own variants, resolved against the installed data before anything runs.
    let liberoplus = LiberoPlusRuns::resolve(
        &manifest,
        &args.manifest,
        args.liberoplus_suffixed_instruction,
    )?;
    // A task the installed data lacks is an error naming the manifest now, not an errored record per episode.
    manifest.check_tasks(&DataPaths::from_env(), &args.manifest)?;
    let manifest_sha256 = checksum::sha256_file(&args.manifest)?;
    let arms = arms(&args.arms)?;
    let config = match &args.config {
        Some(p) => InterventionConfig::load(p)?,
        None => InterventionConfig::default(),
    };
    let perception = match (args.oracle, &args.probe, args.policy.policy) {
        (true, _, _) => PerceptionSource::Oracle,
        (false, Some(_), PolicyKind::Bc | PolicyKind::Remote) => PerceptionSource::Probe,
        (false, None, _) => {
            return Err(EvalError::Config {
                field: "--probe".into(),
                reason: "give a probe file (train-probe) or --oracle".into(),
            })
        }
        (false, Some(_), PolicyKind::Expert) => {
            return Err(EvalError::Config {
                field: "--probe".into(),
                reason: "the scripted expert has no hidden states: use --oracle".into(),
            })
        }
    };
    // Checksums before anything is loaded from the files.
    let files = checked_files(args, perception)?;
    let probe_layer = match (&args.probe, perception) {
        (Some(p), PerceptionSource::Probe) => resolve_probe_layer(p, args.probe_layer)?,
        _ => args.probe_layer.unwrap_or(0),
    };
    let shard = Shard::resolve(args.shard, args.shard_count)?;
    // BcPolicy returns only the layer the probe reads (copying out all seven cost ~7 ms of a ~50 ms query);
    // the loop finds it by its recorded layer.
    let bc_probe = args.policy.policy == PolicyKind::Bc && perception == PerceptionSource::Probe;
    let hidden_layers = match (perception, bc_probe) {
        (PerceptionSource::Oracle, _) => Some(Vec::new()),
        (_, true) => Some(vec![u32::try_from(probe_layer).map_err(|_| {
            EvalError::Config {
                field: "--probe-layer".into(),
                reason: format!("{probe_layer} is not a layer index"),
            }
        })?]),
        _ => None,
    };
    let run_config = RunConfig {
        max_steps: args.max_steps.or(manifest.config.max_steps),
        actions_per_query: args.actions_per_query,
        probe_layer,
        perception,
        privileged_flush_target: !args.no_privileged_flush,
        oracle_noise_m: args.oracle_noise,
    };
    // One policy built here, before anything is written: a bad weight file or remote config fails now.
    let image_size = Worker::new(args, &config, 1, hidden_layers.clone())?.image_size;
    let header = ResultsHeader {
        probeact_results: header::RESULTS_FORMAT,
        manifest: args.manifest.display().to_string(),
        fingerprint: fingerprint(
            args,
            manifest_sha256,
            files,
            &config,
            perception,
            probe_layer,
            &arms,
            &run_config,
            image_size,
        )?,
        code: header::code_version(),
        renderers: Vec::new(),
    };
    let header = liberoplus.stamp(header);
    if let Some(dir) = &args.trace {
        output::check_writable_dir(dir)?;
    }
    let videos = args.videos.as_ref().map(|dir| EpisodeVideos {
        dir: dir.clone(),
        keep: args.videos_of,
        preset: if args.fast_render {
            Preset::Fast
        } else {
            Preset::Robosuite
        },
    });
    if let Some(dir) = &args.videos {
        output::check_writable_dir(dir)?;
    }
    let recordings = args.rerun.as_ref().map(|dir| EpisodeRecordings {
        dir: dir.clone(),
        keep: args.rerun_of,
        preset: if args.fast_render {
            Preset::Fast
        } else {
            Preset::Robosuite
        },
    });
    if let Some(dir) = &args.rerun {
        output::check_writable_dir(dir)?;
    }
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        output::check_writable_dir(dir)?;
    }
    // Before the results file is opened: a refused --skip-done file leaves nothing new.
    let elsewhere = done_elsewhere(&args.skip_done, &header, &manifest)?;
    let opened = Results::open_run(&args.out, &header, |r: &EpisodeRecord| r.error.is_none())?;
    let (mut results, old) = (opened.results, opened.records);
    check_records(&old, &manifest, &args.out)?;
    if opened.repaired_bytes > 0 {
        eprintln!(
            "{}: dropped a torn last line ({} bytes: a record cut off by a kill; its episode reruns)",
            args.out.display(),
            opened.repaired_bytes
        );
    }
    if !opened.retried.is_empty() {
        eprintln!(
            "{}: retrying {} errored episode(s):\n{}",
            args.out.display(),
            opened.retried.len(),
            errors_by_cause(&opened.retried)
        );
    }
    if let Some(code) = &opened.other_code {
        eprintln!(
            "warning: {} was written by {code}, this is {}; the run's fingerprint matches, so it is resumed",
            args.out.display(),
            header.code
        );
    }
    let mut done: BTreeSet<(usize, Arm)> = old.iter().map(EpisodeRecord::key).collect();
    if !args.skip_done.is_empty() {
        eprintln!(
            "skipping {} (episode, arm) pairs finished in {}",
            elsewhere.len(),
            args.skip_done
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    done.extend(elsewhere);
    let todo = jobs(&manifest, &arms, shard, args.limit, &done);
    let paths = DataPaths::from_env();
    crate::interrupt::install()?;
    crate::interrupt::set_hint(format!(
        "every finished record is in {}; rerun the same command to resume",
        args.out.display()
    ));
    let bar = progress(todo.len(), "episodes", args.quiet);
    tch::set_num_threads(1);
    let mut written = Vec::new();
    let split = manifest.config.split.clone();
    let subtasks = 1;
    let renderer = header.fingerprint.renderer.clone();
    let machine = crate::benchmark::machine::this_machine();
    let others = crate::benchmark::machine::elsewhere(&old, &machine);
    if !others.is_empty() {
        eprintln!(
            "warning: {} holds records of another machine ({}); this one is {machine}. The same episodes \
             were seen to give other records on another CPU: compare per machine (every record says which)",
            args.out.display(),
            others
                .iter()
                .map(|(m, n)| format!("{n} on {m}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let r = run_pool(
        todo,
        args.jobs,
        || Worker::new(args, &config, subtasks, hidden_layers.clone()),
        |w, (ep, arm)| {
            let mut rec = w.episode(
                &paths,
                &ep,
                arm,
                &split,
                &run_config,
                args.fast_render,
                args.trace.as_deref(),
                &liberoplus,
                videos.as_ref(),
                recordings.as_ref(),
            );
            rec.renderer = Some(renderer.clone());
            rec.machine = Some(machine.clone());
            rec
        },
        |rec: EpisodeRecord| {
            results.append(&rec)?;
            bar.inc(1);
            bar.set_message(format!(
                "{} #{} {}",
                rec.arm.name(),
                rec.id,
                if rec.success { "ok" } else { "fail" }
            ));
            written.push(rec);
            Ok(())
        },
    );
    bar.finish_and_clear();
    r?;
    print!("{}", summary(&written, old.len(), results.path()));
    let errored: Vec<EpisodeRecord> = written
        .iter()
        .filter(|r| r.error.is_some())
        .cloned()
        .collect();
    if !errored.is_empty() {
        return Err(EvalError::EpisodesErrored {
            path: args.out.clone(),
            errored: errored.len(),
            total: written.len(),
            summary: errors_by_cause(&errored),
        });
    }
    Ok(EvalSummary {
        written,
        resumed: old.len(),
    })
}

/// The one-paragraph summary printed at the end.
pub fn summary(written: &[EpisodeRecord], resumed: usize, out: &Path) -> String {
    let mut s = format!(
        "{} records written to {} ({} were already there)\n",
        written.len(),
        out.display(),
        resumed
    );
    for arm in [Arm::Baseline, Arm::Probeact] {
        let r: Vec<_> = written.iter().filter(|r| r.arm == arm).collect();
        if r.is_empty() {
            continue;
        }
        let ok = r.iter().filter(|r| r.success).count();
        let err = r.iter().filter(|r| r.error.is_some()).count();
        s += &format!(
            "  {:<9} success {ok}/{} ({err} errored)\n",
            arm.name(),
            r.len()
        );
    }
    s
}

type Chain = crate::intervention::DefaultIntervention<Box<dyn Probe>>;

struct Worker {
    policy: Box<dyn Policy>,
    chain: Chain,
    image_size: Option<u32>,
}

impl Worker {
    /// `hidden`: the BcPolicy layers its queries return (`None`: its default).
    fn new(
        args: &EvalArgs,
        config: &InterventionConfig,
        subtasks: usize,
        hidden: Option<Vec<u32>>,
    ) -> Result<Self, EvalError> {
        let built = args
            .policy
            .build(default_weights(args).as_deref(), hidden)?;
        let probe: Box<dyn Probe> = match (&args.probe, args.oracle) {
            (Some(p), false) => Box::new(TrainedProbe::load(p, tch::Device::Cpu)?),
            _ => Box::new(FixedProbe::default()),
        };
        Ok(Self {
            policy: built.policy,
            chain: from_config(probe, config, subtasks)?,
            image_size: built.image_size,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn episode(
        &mut self,
        paths: &DataPaths,
        ep: &Episode,
        arm: Arm,
        split: &str,
        run: &RunConfig,
        fast_render: bool,
        trace: Option<&Path>,
        liberoplus: &LiberoPlusRuns,
        videos: Option<&EpisodeVideos>,
        recordings: Option<&EpisodeRecordings>,
    ) -> EpisodeRecord {
        let spec = EpisodeSpec {
            id: ep.id,
            init: ep.init_state,
            seed: ep.seed,
            category: category_name(ep.category),
            level: ep.level,
            split: split.to_string(),
        };
        let built_at = std::time::Instant::now();
        let env = (|| -> Result<Env, EvalError> {
            let mut env = match liberoplus.env(paths, ep)? {
                Some(env) => env,
                None => Env::with_perturbation(
                    paths,
                    ep.suite,
                    &ep.task,
                    EnvConfig::default(),
                    &ep.perturbation,
                )?,
            };
            if let Some(size) = self.image_size {
                env.enable_cameras(CameraConfig {
                    size,
                    preset: if fast_render {
                        Preset::Fast
                    } else {
                        Preset::Robosuite
                    },
                    ..CameraConfig::default()
                })?;
            }
            Ok(env)
        })();
        let build_s = built_at.elapsed().as_secs_f64();
        let mut rec = match env {
            Ok(mut env) => {
                let mut lines = Trace::default();
                // A video that cannot be made is said on stderr; the episode's result stands.
                let mut film = videos.and_then(|v| {
                    v.film(&env, ep.id, arm)
                        .map_err(|e| eprintln!("episode {} {arm:?}: no video: {e}", ep.id))
                        .ok()
                });
                let mut recording = recordings.and_then(|r| {
                    r.start(&env, ep.id, arm)
                        .map_err(|e| eprintln!("episode {} {arm:?}: no recording: {e}", ep.id))
                        .ok()
                });
                let mut rec = run_arm_observed(
                    &mut env,
                    self.policy.as_mut(),
                    &mut self.chain,
                    &spec,
                    arm,
                    run,
                    &mut |env, v| {
                        if trace.is_some() {
                            lines.push(env, v);
                        }
                        if let Some(f) = film.as_mut() {
                            f.observe(env, v);
                        }
                        if let Some(r) = recording.as_mut() {
                            r.observe(env, v);
                        }
                    },
                );
                if let (Some(v), Some(f)) = (videos, film) {
                    if let Err(e) = v.finish(f, &mut env, &rec) {
                        eprintln!("episode {} {arm:?}: video not written: {e}", ep.id);
                    }
                }
                if let (Some(r), Some(run)) = (recordings, recording) {
                    if let Err(e) = r.finish(run, &mut env, &rec) {
                        eprintln!("episode {} {arm:?}: recording not written: {e}", ep.id);
                    }
                }
                let io_at = std::time::Instant::now();
                if let Some(dir) = trace {
                    // A trace that cannot be written is said on stderr; the episode's result stands.
                    let r = std::fs::create_dir_all(dir)
                        .map_err(|source| EvalError::Io {
                            path: dir.to_path_buf(),
                            source,
                        })
                        .and_then(|()| lines.write(&Trace::path(dir, ep.id, arm)));
                    if let Err(e) = r {
                        eprintln!("episode {} {arm:?}: trace not written: {e}", ep.id);
                    }
                }
                if let Some(t) = rec.timing.as_mut() {
                    t.build_s = build_s;
                    t.io_s = io_at.elapsed().as_secs_f64();
                }
                rec
            }
            Err(e) => EpisodeRecord::errored(
                &spec,
                arm,
                ep.suite.name(),
                &ep.task,
                run.perception,
                e.to_string(),
            ),
        };
        rec.liberoplus = liberoplus.record(ep);
        rec
    }
}

/// The category's name as manifests and tables write it (`robot_init`, `sensor_noise`, ...).
pub fn category_name(c: probeact_sim_libero::perturb::Category) -> String {
    serde_json::to_value(c)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{c:?}"))
}
