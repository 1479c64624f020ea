//! `probeact train-policy`: behaviour cloning of [`BcPolicy`](crate::policy::bc::BcPolicy) on a demonstration
//! dataset, on the CPU or CUDA, resumable; writes the weights and a manifest beside them (command, seed,
//! data, sha256, size, losses).

use crate::error::EvalError;
use crate::policy::bc::file::WeightDtype;
use crate::policy::bc::train::{train_bc, TrainLog, TrainPaths};
use crate::policy::bc::{BcConfig, BcTrainConfig, TrainDevice};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `train-policy`.
#[derive(Debug, Args)]
pub struct TrainPolicyArgs {
    /// Demonstration dataset folder (from `collect-demos`).
    #[arg(long)]
    pub data: PathBuf,
    /// Weight file to write (safetensors); its manifest goes to `<out>.manifest.json`.
    #[arg(long)]
    pub out: PathBuf,
    /// Checkpoint file (default `<out>.ckpt`).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Continue from the checkpoint (its architecture and optimisation settings are kept).
    #[arg(long)]
    pub resume: bool,
    /// cpu or cuda.
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Architecture as JSON (`BcConfig`; fields left out keep their defaults).
    #[arg(long)]
    pub model_config: Option<PathBuf>,
    /// Training options as JSON (`BcTrainConfig`); the flags below override it.
    #[arg(long)]
    pub train_config: Option<PathBuf>,
    /// Optimiser steps.
    #[arg(long)]
    pub steps: Option<usize>,
    /// Frames per batch.
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Peak learning rate.
    #[arg(long)]
    pub lr: Option<f64>,
    /// Seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Steps between log lines.
    #[arg(long)]
    pub log_every: Option<usize>,
    /// Steps between checkpoints.
    #[arg(long)]
    pub checkpoint_every: Option<usize>,
    /// libtorch threads on the CPU (default: libtorch's choice).
    #[arg(long)]
    pub threads: Option<i32>,
    /// Store the weights in f16 (half the size; for shipped files).
    #[arg(long)]
    pub f16: bool,
    /// Stop after this many steps (with a checkpoint), as if interrupted: for runs split over time-limited
    /// jobs; continue with --resume.
    #[arg(long)]
    pub stop_at: Option<usize>,
    /// Wall-clock budget, seconds (data loading included), instead of --steps: the warm-up runs first (its
    /// steps do not depend on the total), then the total is set from the measured step rate and the run
    /// continues from the warm-up's checkpoint. The manifest records the steps, so `--steps N` reproduces it.
    #[arg(long, conflicts_with_all = ["steps", "resume", "stop_at"])]
    pub time_budget_s: Option<f64>,
}

fn read_json<T: serde::de::DeserializeOwned + Default>(
    p: Option<&Path>,
    field: &str,
) -> Result<T, EvalError> {
    let Some(p) = p else { return Ok(T::default()) };
    let text = std::fs::read_to_string(p).map_err(|source| EvalError::Io {
        path: p.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| EvalError::Config {
        field: field.into(),
        reason: format!("{}: {e}", p.display()),
    })
}

/// sha256 (hex) and size of a file.
pub fn sha256_file(p: &Path) -> Result<(String, u64), EvalError> {
    let size = std::fs::metadata(p)
        .map_err(|source| EvalError::Io {
            path: p.to_path_buf(),
            source,
        })?
        .len();
    Ok((crate::checksum::sha256_file(p)?, size))
}

/// Runs the training and writes the weights and the manifest.
pub fn run(args: &TrainPolicyArgs) -> Result<(), EvalError> {
    let model: BcConfig = read_json(args.model_config.as_deref(), "model_config")?;
    let mut train: BcTrainConfig = read_json(args.train_config.as_deref(), "train_config")?;
    train.device = match args.device.as_str() {
        "cpu" => TrainDevice::Cpu,
        "cuda" => TrainDevice::Cuda,
        other => {
            return Err(EvalError::Config {
                field: "device".into(),
                reason: format!("{other:?} is not cpu or cuda"),
            })
        }
    };
    if let Some(n) = args.threads {
        tch::set_num_threads(n);
    }
    macro_rules! set {
        ($($f:ident),*) => { $(if let Some(v) = args.$f { train.$f = v; })* };
    }
    set!(steps, batch_size, lr, seed, log_every, checkpoint_every);
    let ckpt = args
        .checkpoint
        .clone()
        .unwrap_or_else(|| args.out.with_extension("ckpt"));
    let log = |l: &TrainLog| {
        let val = l
            .val_l1
            .map_or(String::new(), |v| format!("  val L1 {v:.4}"));
        println!(
            "step {:>7}  L1 {:.4}{val}  lr {:.2e}  {:.0} frames/s",
            l.step, l.train_l1, l.lr, l.frames_per_s
        );
    };
    let mut resume = args.resume;
    if let Some(budget) = args.time_budget_s {
        let t0 = Instant::now();
        let warm = train.warmup_steps.max(1);
        let first = BcTrainConfig {
            steps: warm,
            ..train.clone()
        };
        let paths = TrainPaths {
            checkpoint: Some(&ckpt),
            resume: None,
            stop_at: None,
        };
        let (_, r) = train_bc(&args.data, &model, &first, &paths, log)?;
        let rate = warm as f64 / r.train_seconds.max(1e-9);
        // What is left once the data are loaded again, with 5 % to spare for logging and the final save.
        let left = (budget - t0.elapsed().as_secs_f64() - r.load_seconds) * 0.95;
        train.steps = warm + (rate * left).max(0.0) as usize;
        println!(
            "time budget {budget:.0} s: {rate:.1} steps/s after the warm-up, {} steps in all",
            train.steps
        );
        resume = true;
    }
    let paths = TrainPaths {
        checkpoint: Some(&ckpt),
        resume: resume.then_some(ckpt.as_path()),
        stop_at: args.stop_at,
    };
    let (policy, report) = train_bc(&args.data, &model, &train, &paths, log)?;
    let dtype = if args.f16 {
        WeightDtype::F16
    } else {
        WeightDtype::F32
    };
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let last = report.history.last().cloned();
    let meta = serde_json::json!({
        "command": command,
        "seed": train.seed,
        "data": args.data.display().to_string(),
        "data_fingerprint": report.data_fingerprint,
        "steps": last.as_ref().map(|l| l.step),
        "train_l1": last.as_ref().map(|l| l.train_l1),
        "val_l1": last.as_ref().and_then(|l| l.val_l1),
    });
    crate::output::save_atomic(&args.out, |tmp| policy.save(tmp, dtype, meta.clone()))?;
    let (sha256, size) = sha256_file(&args.out)?;
    let manifest = serde_json::json!({
        "file": args.out.file_name().map(|n| n.to_string_lossy().into_owned()),
        "sha256": sha256,
        "size_bytes": size,
        "weights": dtype,
        "command": command,
        "seed": train.seed,
        "data": { "path": args.data.display().to_string(), "fingerprint": report.data_fingerprint,
                  "episodes": { "train": report.episodes.0, "val": report.episodes.1 },
                  "frames": { "train": report.frames.0, "val": report.frames.1 } },
        "model": policy.config(),
        "parameters": report.parameters,
        "train": train,
        "load_seconds": report.load_seconds,
        "train_seconds": report.train_seconds,
        "history": report.history,
    });
    let mp = crate::checksum::manifest_path(&args.out);
    let text = serde_json::to_string_pretty(&manifest).unwrap_or_default();
    crate::output::write_atomic(&mp, (text + "\n").as_bytes())?;
    println!(
        "{}: {size} bytes, sha256 {sha256}; manifest {}",
        args.out.display(),
        mp.display()
    );
    Ok(())
}
