//! `probeact train-probe`: trains the probe (§3.2; AdamW, cosine schedule, Eq. 1 Hungarian loss, through
//! [`train_probe`]) on one (layer, pooling) channel of a `collect-probe-data` folder, or with `--sweep` on
//! every channel, writing the paper's Table 5 (R² per layer × pooling, Eq. 3) as `table5.csv` and
//! `table5.md` with one probe file per channel.
//!
//! R² is measured on a held-out split of *episodes* (the probe crate's seeded split, `--val-fraction`,
//! default 0.1): no frame of a validation episode is seen by the PCA or the MLP, and with one `--seed` every
//! channel of a sweep holds out the same episodes, so the table compares channels on the same frames. The
//! reported numbers are those of the last epoch (no early stopping, so the held-out split selects nothing).
//!
//! Sizes the data cannot support are reduced, and said so: the PCA keeps at most `min(--pca, feature dim,
//! training frames)` components (the paper's 1024 needs ≥ 1024 training frames and features), and `K` is
//! raised to the most objects any frame holds.
//!
//! A sweep does not stop at a channel it cannot fit: features identical in every frame (layer 0's last token
//! and, within one task, its language mean) are reported untrained without a fit, and a failed fit (the
//! probe crate's PCA returns `ProbeError::Rank` on data of lower rank than its component count, e.g. layer
//! 0's language mean over two instructions) is a row with the first line of the error.
//!
//! Measured (same machine and date as `collect-probe-data`'s figures): a sweep over those 28 channels of
//! 40 frames, paper MLP widths, 20 epochs, one libtorch thread: 66 s (2.5 s per channel, PCA and data
//! passes included); each probe file is ~10.6 MB (the `[2048, 1024, 512, 256]` MLP in f32). The R² of such
//! toy data (one held-out episode of another task) is negative and means nothing beyond "it runs".

mod table;

use super::probe_data::{parse_pooling, SHARD_EXT};
use crate::error::EvalError;
use clap::Args;
use probeact_probe::{
    train_probe, Dataset, DeviceChoice, MlpConfig, PcaConfig, Pooling, ProbeConfig, ProbeMetrics,
    TrainConfig, TrainReport,
};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Options of `train-probe`.
#[derive(Debug, Clone, Args)]
pub struct TrainProbeArgs {
    /// A `collect-probe-data` folder (every `*.pafr` shard in it) or one dataset file.
    #[arg(long)]
    pub data: PathBuf,
    /// The channel's layer (not with --sweep).
    #[arg(long, required_unless_present = "sweep")]
    pub layer: Option<u32>,
    /// The channel's pooling: img-spatial, img-spatial-NxN, img-mean, last, lang-mean (not with --sweep).
    #[arg(long, required_unless_present = "sweep")]
    pub pooling: Option<String>,
    /// Probe file to write (one channel).
    #[arg(long, required_unless_present = "sweep", conflicts_with = "sweep")]
    pub out: Option<PathBuf>,
    /// Train every channel of the dataset and write Table 5.
    #[arg(long, requires = "out_dir", conflicts_with_all = ["layer", "pooling"])]
    pub sweep: bool,
    /// Folder for the sweep's `table5.csv`, `table5.md` and `probe_L<l>_<pooling>.safetensors`.
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// cpu, cuda, cuda:N or auto.
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Epochs (default 200, the paper's).
    #[arg(long, default_value_t = 200)]
    pub epochs: usize,
    /// Batch size (default 512, the paper's).
    #[arg(long, default_value_t = 512)]
    pub batch_size: usize,
    /// Peak learning rate (default 1e-3).
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// PCA components, at most (default 1024, the paper's).
    #[arg(long, default_value_t = 1024)]
    pub pca: usize,
    /// MLP hidden widths, comma-separated (default the paper's 2048,1024,512,256).
    #[arg(long, default_value = "2048,1024,512,256")]
    pub hidden: String,
    /// Output slots K (default 4, the paper's; raised to the most objects in a frame).
    #[arg(long, default_value_t = 4)]
    pub slots: usize,
    /// Share of episodes held out for R² (default 0.1).
    #[arg(long, default_value_t = 0.1)]
    pub val_fraction: f64,
    /// Share of the remaining episodes held out as a test split, scored once with the kept weights and never
    /// used to choose (default 0: none, as before; the chain issue's probes use 0.1).
    #[arg(long, default_value_t = 0.0)]
    pub test_fraction: f64,
    /// Seed of the split, weights, batches and PCA.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// libtorch CPU threads (default: libtorch's choice).
    #[arg(long)]
    pub threads: Option<i32>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// One trained channel: its held-out metrics and training figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelResult {
    /// Policy layer.
    pub layer: Option<u32>,
    /// Pooling.
    pub pooling: Pooling,
    /// Feature length.
    pub dim: usize,
    /// PCA components used.
    pub pca: usize,
    /// Held-out metrics of the kept (last) epoch.
    pub val: ProbeMetrics,
    /// The training report.
    pub report: TrainReport,
    /// Where the probe was written.
    pub file: PathBuf,
}

/// One channel of a run: trained, or the reason it could not be (a constant channel, a failed fit).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// Policy layer.
    pub layer: Option<u32>,
    /// Pooling.
    pub pooling: Pooling,
    /// Feature length.
    pub dim: usize,
    /// The trained channel, or why there is none.
    pub result: Result<ChannelResult, String>,
}

/// Every shard of `data` (a folder, sorted by name) or `data` itself.
pub fn dataset_files(data: &Path) -> Result<Vec<PathBuf>, EvalError> {
    if data.is_file() {
        return Ok(vec![data.to_path_buf()]);
    }
    let io = |source| EvalError::Io {
        path: data.to_path_buf(),
        source,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(data)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == SHARD_EXT))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(EvalError::Config {
            field: "--data".into(),
            reason: format!(
                "{} holds no *.{SHARD_EXT} shards (run collect-probe-data)",
                data.display()
            ),
        });
    }
    Ok(files)
}

/// What one pass over the dataset tells before training.
struct Census {
    frames_per_episode: BTreeMap<u64, usize>,
    most_objects: usize,
    /// Per channel: whether any frame's features differ from the first frame's.
    varies: Vec<bool>,
}

/// One pass decoding every channel: frames per episode, the most objects in a frame, and which channels
/// are constant (layer 0's last token is a learned query embedding, the same in every frame: no PCA or
/// probe can be fitted to it, and it carries no information about the scene).
fn census(ds: &Dataset) -> Result<Census, EvalError> {
    let n = ds.header().channels.len();
    let all: Vec<usize> = (0..n).collect();
    let (mut per, mut most) = (BTreeMap::new(), 0usize);
    let (mut first, mut varies): (Option<Vec<Vec<f32>>>, Vec<bool>) = (None, vec![false; n]);
    ds.for_each_frame(&all, &mut |f| {
        *per.entry(f.episode).or_insert(0) += 1;
        most = most.max(f.positions.len());
        match &first {
            None => first = Some(f.features.to_vec()),
            Some(first) => {
                for (c, v) in varies.iter_mut().enumerate() {
                    *v = *v || f.features[c] != first[c];
                }
            }
        }
        Ok(())
    })?;
    Ok(Census {
        frames_per_episode: per,
        most_objects: most,
        varies,
    })
}

/// Fewest training frames any episode split can leave: the probe crate holds out `round(fraction · E)`
/// episodes (at least 1 and at most `E − 1` when `E ≥ 2`), so at worst the largest ones.
pub fn min_train_frames(frames_per_episode: &[usize], fraction: f64) -> usize {
    let e = frames_per_episode.len();
    let mut val = (fraction * e as f64).round() as usize;
    if fraction > 0.0 && e >= 2 {
        val = val.clamp(1, e - 1);
    }
    let mut sizes = frames_per_episode.to_vec();
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    sizes[val.min(e)..].iter().sum()
}

fn parse_hidden(s: &str) -> Result<Vec<usize>, EvalError> {
    s.split(',')
        .filter(|w| !w.trim().is_empty())
        .map(|w| {
            w.trim()
                .parse::<usize>()
                .ok()
                .filter(|v| *v > 0)
                .ok_or_else(|| EvalError::Config {
                    field: "--hidden".into(),
                    reason: format!("`{w}` is not a positive width"),
                })
        })
        .collect()
}

/// File name of a channel's probe in a sweep: `probe_L<l>_<pooling>.safetensors`.
pub fn probe_file_name(layer: Option<u32>, pooling: Pooling) -> String {
    format!("probe_L{}_{pooling}.safetensors", layer_name(layer))
}

/// Trains one channel (`index` into the dataset's channels) and writes its probe to `out`.
fn train_channel(
    args: &TrainProbeArgs,
    ds: &Dataset,
    index: usize,
    (min_train, slots): (usize, usize),
    out: &Path,
) -> Result<ChannelResult, EvalError> {
    let ch = ds.header().channels[index];
    let pca = args.pca.min(ch.dim).min(min_train).max(1);
    let config = ProbeConfig {
        layer: ch.layer,
        pooling: ch.pooling,
        pca: PcaConfig {
            n_components: pca,
            seed: args.seed,
            ..PcaConfig::default()
        },
        mlp: MlpConfig {
            hidden: parse_hidden(&args.hidden)?,
            slots,
            ..MlpConfig::default()
        },
        ..ProbeConfig::default()
    };
    let device: DeviceChoice = args.device.parse()?;
    let train = TrainConfig {
        epochs: args.epochs,
        batch_size: args.batch_size,
        lr: args.lr,
        lr_min: TrainConfig::default().lr_min.min(args.lr),
        seed: args.seed,
        device,
        val_fraction: args.val_fraction,
        test_fraction: args.test_fraction,
        progress_bar: !args.quiet,
        log_every: 0,
        ..TrainConfig::default()
    };
    let (probe, report) = train_probe(&mut ds.channel(index)?, &config, &train)?;
    let val = report
        .history
        .get(report.kept_epoch.saturating_sub(1))
        .and_then(|e| e.val)
        .ok_or_else(|| EvalError::Config {
            field: "--val-fraction".into(),
            reason: format!(
                "no held-out episodes ({} training frames, {} validation): need ≥ 2 episodes and a fraction > 0",
                report.train_frames, report.val_frames
            ),
        })?;
    let meta = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "data": args.data.display().to_string(),
        "dataset_meta": ds.header().meta,
        "channel": ch,
        "held_out": {"split": "episodes", "val_fraction": args.val_fraction,
                     "test_fraction": args.test_fraction, "seed": args.seed},
        "val": val,
        "test": report.test,
        "train_frames": report.train_frames,
        "val_frames": report.val_frames,
        "test_frames": report.test_frames,
        "epochs": report.history.len(),
    });
    crate::output::save_atomic(out, |tmp| Ok(probe.save(tmp, meta.clone())?))?;
    // The checksum every loader verifies (crate::checksum), with what made the file.
    let (sha256, size) = super::train_policy::sha256_file(out)?;
    let manifest = serde_json::json!({
        "file": out.file_name().map(|n| n.to_string_lossy().into_owned()),
        "sha256": sha256,
        "size_bytes": size,
        "channel": ch,
        "command": meta["command"],
        "seed": args.seed,
        "data": meta["data"],
        "held_out": meta["held_out"],
        "val": meta["val"],
        "test": meta["test"],
    });
    let text = serde_json::to_string_pretty(&manifest).unwrap_or_default() + "\n";
    crate::output::write_atomic(&crate::checksum::manifest_path(out), text.as_bytes())?;
    Ok(ChannelResult {
        layer: ch.layer,
        pooling: ch.pooling,
        dim: ch.dim,
        pca,
        val,
        report,
        file: out.to_path_buf(),
    })
}

/// Runs `train-probe`: one row per channel asked for. With `--sweep` a channel that cannot be trained (constant
/// features, a failed fit) is a row saying why and the sweep goes on; a single channel's failure is an `Err`.
pub fn run(args: &TrainProbeArgs) -> Result<Vec<SweepRow>, EvalError> {
    if let Some(t) = args.threads {
        tch::set_num_threads(t);
    }
    let ds = Dataset::open(&dataset_files(&args.data)?)?;
    let census = census(&ds)?;
    let sizes: Vec<usize> = census.frames_per_episode.values().copied().collect();
    if sizes.len() < 2 {
        return Err(EvalError::Config {
            field: "--data".into(),
            reason: format!("{} episode(s): a held-out R² needs at least 2", sizes.len()),
        });
    }
    let min_train = min_train_frames(&sizes, args.val_fraction);
    let slots = args.slots.max(census.most_objects);
    if slots > args.slots {
        eprintln!(
            "K raised from {} to {slots}: a frame holds {} objects",
            args.slots, census.most_objects
        );
    }
    let channels = &ds.header().channels;
    let picked: Vec<(usize, PathBuf)> = match (&args.out_dir, args.sweep) {
        (Some(dir), true) => {
            std::fs::create_dir_all(dir).map_err(|source| EvalError::Io {
                path: dir.clone(),
                source,
            })?;
            (0..channels.len())
                .map(|i| {
                    (
                        i,
                        dir.join(probe_file_name(channels[i].layer, channels[i].pooling)),
                    )
                })
                .collect()
        }
        _ => vec![(
            pick_channel(args, &ds)?,
            args.out.clone().unwrap_or_default(),
        )],
    };
    let mut rows = Vec::new();
    for (n, (i, out)) in picked.iter().enumerate() {
        let c = channels[*i];
        let name = format!("layer {} {}", layer_name(c.layer), c.pooling);
        if !args.quiet {
            eprintln!("[{}/{}] {name} ({} features)", n + 1, picked.len(), c.dim);
        }
        let result = if census.varies[*i] {
            train_channel(args, &ds, *i, (min_train, slots), out)
        } else {
            Err(EvalError::Config {
                field: name.clone(),
                reason: CONSTANT.into(),
            })
        };
        let result = match result {
            Ok(r) => {
                println!(
                    "{name}: held-out R² {:.4}, median error {:.2} cm ({} val frames) → {}",
                    r.val.r_squared,
                    r.val.median_error_cm,
                    r.report.val_frames,
                    r.file.display()
                );
                Ok(r)
            }
            Err(e) if args.sweep => {
                // libtorch messages carry a C++ backtrace after the first line.
                let why = e.to_string().lines().next().unwrap_or_default().to_string();
                println!("{name}: not trained: {why}");
                Err(why)
            }
            Err(e) => return Err(e),
        };
        rows.push(SweepRow {
            layer: c.layer,
            pooling: c.pooling,
            dim: c.dim,
            result,
        });
        // Rewritten after every channel, so a sweep stopped by a time limit leaves the rows it finished.
        if let (true, Some(dir)) = (args.sweep, &args.out_dir) {
            for (name, text) in [
                ("table5.csv", table::csv(&rows)),
                ("table5.md", table::markdown(&rows)),
            ] {
                crate::output::write_atomic(&dir.join(name), text.as_bytes())?;
            }
        }
    }
    if args.sweep {
        print!("{}", table::markdown(&rows));
    }
    Ok(rows)
}

/// Why a constant channel is not trained.
pub const CONSTANT: &str = "features are the same in every frame (no information about the scene)";

/// `8`, or `-` for a policy without numbered layers.
pub fn layer_name(layer: Option<u32>) -> String {
    layer.map_or("-".into(), |l| l.to_string())
}

/// The channel index of `--layer`/`--pooling`, or an error listing the dataset's channels.
fn pick_channel(args: &TrainProbeArgs, ds: &Dataset) -> Result<usize, EvalError> {
    let pooling = parse_pooling(args.pooling.as_deref().unwrap_or_default())?;
    ds.header()
        .channel_index(args.layer, pooling)
        .ok_or_else(|| {
            let have: Vec<String> = ds
                .header()
                .channels
                .iter()
                .map(|c| format!("L{} {}", layer_name(c.layer), c.pooling))
                .collect();
            EvalError::Config {
                field: "--layer/--pooling".into(),
                reason: format!(
                    "the dataset has no channel L{} {pooling}; it has {}",
                    layer_name(args.layer),
                    have.join(", ")
                ),
            }
        })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn hidden_widths() {
        assert_eq!(parse_hidden("16, 8").unwrap(), vec![16, 8]);
        assert!(parse_hidden("16,0").is_err());
        assert!(parse_hidden("a").is_err());
    }

    #[test]
    fn file_names_name_the_channel() {
        assert_eq!(
            probe_file_name(Some(8), Pooling::ImgSpatial { grid: 4 }),
            "probe_L8_img-spatial-4x4.safetensors"
        );
        assert_eq!(
            probe_file_name(None, Pooling::LastToken),
            "probe_L-_last.safetensors"
        );
    }

    proptest! {
        /// The PCA bound never exceeds the training frames of any split that holds out the same number of
        /// episodes.
        #[test]
        fn min_train_frames_is_a_lower_bound(
            sizes in proptest::collection::vec(1usize..50, 2..12),
            fraction in 0.01f64..0.9,
            pick in proptest::collection::vec(any::<prop::sample::Index>(), 12),
        ) {
            let e = sizes.len();
            let val = ((fraction * e as f64).round() as usize).clamp(1, e - 1);
            let mut idx: Vec<usize> = (0..e).collect();
            for (k, p) in pick.iter().enumerate().take(e) {
                idx.swap(k, p.index(e));
            }
            let held: usize = idx[..val].iter().map(|&i| sizes[i]).sum();
            let train = sizes.iter().sum::<usize>() - held;
            prop_assert!(min_train_frames(&sizes, fraction) <= train);
        }
    }
}
