//! Training (§4: AdamW, batch 512, cosine schedule, Eq. 1): frames → PCA → standardised targets → MLP.
//!
//! Passes over the source: one to read object positions and episodes (the split is by episode, seeded, so
//! consecutive frames of one rollout never straddle train and validation), `n_iter + 2` for the PCA (fitted
//! on the training split only), and one to project every frame. The projected set (`n × d_pca` f32, 205 MB
//! for 50,000 frames at 1024) is held on the training device; epochs run from it.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::nn::OptimizerConfig;
use tch::Tensor;

use crate::config::{ProbeConfig, TrainConfig};
use crate::dataset::FrameSource;
use crate::error::{ProbeError, TorchContext};
use crate::loss::hungarian_loss;
use crate::metrics::ProbeMetrics;
use crate::mlp::ProbeMlp;
use crate::model::TrainedProbe;
use crate::pca::Pca;
use crate::validate::{validate, Targets};

mod data;
pub(crate) use data::{project_all, read_labels};
use data::{split_three, Split, SplitRows};

/// One epoch's numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean Eq. 1 loss over the epoch's training batches (standardised coordinates, dropout on).
    pub train_loss: f64,
    /// Learning rate at the epoch's last step.
    pub lr: f64,
    /// Validation metrics, when there is a validation split.
    pub val: Option<ProbeMetrics>,
}

/// What [`train_probe`] reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Frames in the training split.
    pub train_frames: usize,
    /// Frames in the validation split.
    pub val_frames: usize,
    /// Frames in the test split ([`TrainConfig::test_fraction`]).
    #[serde(default)]
    pub test_frames: usize,
    /// The test split's metrics with the weights the probe carries, when there is a test split: scored
    /// once, after training; nothing was chosen on them.
    #[serde(default)]
    pub test: Option<ProbeMetrics>,
    /// Per-epoch history.
    pub history: Vec<EpochLog>,
    /// The epoch whose weights the probe carries (the last, or the best under early stopping).
    pub kept_epoch: usize,
    /// Seconds spent fitting the PCA and projecting all frames.
    pub pca_seconds: f64,
    /// Seconds spent in MLP epochs (training and validation).
    pub train_seconds: f64,
    /// Training samples processed per second of MLP optimisation (excluding validation).
    pub samples_per_second: f64,
}

/// Trains a probe on every frame of `source`, with `config` defining the probe and `train` the run.
pub fn train_probe(
    source: &mut dyn FrameSource,
    config: &ProbeConfig,
    train: &TrainConfig,
) -> Result<(TrainedProbe, TrainReport), ProbeError> {
    config.validate()?;
    train.validate()?;
    let device = train.device.device()?;
    let k = config.mlp.slots;
    let t0 = Instant::now();

    let labels = read_labels(source, k)?;
    let split = split_three(
        &labels.episodes,
        train.val_fraction,
        train.test_fraction,
        train.seed,
    );
    let of = |want: Split| -> Vec<i64> {
        (0..labels.len())
            .filter(|&i| split[i] == want)
            .map(|i| i as i64)
            .collect()
    };
    let (train_idx, val_idx, test_idx) = (of(Split::Train), of(Split::Val), of(Split::Test));
    if train_idx.is_empty() {
        return Err(ProbeError::Empty {
            what: "training split (every episode went to validation or test)".into(),
        });
    }

    // The PCA has its own seed (`config.pca.seed`), recorded with the probe.
    let pca = Pca::fit(
        &mut SplitRows {
            source,
            keep: split.iter().map(|&v| v == Split::Train).collect(),
        },
        &config.pca,
        device,
    )?;
    let input_scale = {
        let var = pca.explained_variance();
        let mean_var = var.iter().sum::<f64>() / var.len() as f64;
        if mean_var > 0.0 {
            1.0 / mean_var.sqrt()
        } else {
            1.0
        }
    };
    let reduced = project_all(source, &pca, input_scale, labels.len())?;
    let target = labels.scaling(&train_idx);
    let all = labels.tensors(&target, device)?;
    let pca_seconds = t0.elapsed().as_secs_f64();

    let pick = |idx: &[i64]| -> Result<(Tensor, Targets), ProbeError> {
        let i = Tensor::from_slice(idx)
            .f_to_device(device)
            .ctx("split index")?;
        Ok((reduced.f_index_select(0, &i).ctx("split")?, all.select(&i)?))
    };
    let (x_train, y_train) = pick(&train_idx)?;
    let val = if val_idx.is_empty() {
        None
    } else {
        Some(pick(&val_idx)?)
    };

    tch::manual_seed(train.seed as i64);
    let mut mlp = ProbeMlp::new(config.pca.n_components, &config.mlp, device)?;
    let mut opt = tch::nn::AdamW {
        wd: train.weight_decay,
        ..Default::default()
    }
    .build(mlp.var_store(), train.lr)
    .ctx("AdamW")?;
    let n_train = train_idx.len();
    let steps_per_epoch = n_train.div_ceil(train.batch_size);
    let total_steps = steps_per_epoch * train.epochs;
    let mut rng = ChaCha8Rng::seed_from_u64(train.seed ^ 0x5eed_ba7c);
    let mut order: Vec<i64> = (0..n_train as i64).collect();
    let bar = train.progress_bar.then(|| {
        let b = ProgressBar::new(train.epochs as u64);
        if let Ok(style) =
            ProgressStyle::with_template("{bar:30} {pos}/{len} epochs {elapsed_precise} {msg}")
        {
            b.set_style(style);
        }
        b
    });

    let (mut history, mut step, mut optim_secs) = (Vec::new(), 0usize, 0.0f64);
    let (mut best, mut best_epoch, mut snapshot, mut stale) =
        (f64::NEG_INFINITY, 0usize, None, 0usize);
    let t_train = Instant::now();
    for epoch in 1..=train.epochs {
        let t_epoch = Instant::now();
        order.shuffle(&mut rng);
        let mut loss_sum = 0.0;
        for batch in order.chunks(train.batch_size) {
            let lr = train.lr_at(step, total_steps);
            opt.set_lr(lr);
            let i = Tensor::from_slice(batch)
                .f_to_device(device)
                .ctx("batch index")?;
            let xb = x_train.f_index_select(0, &i).ctx("batch")?;
            let yb = y_train.select(&i)?;
            let out = mlp.forward(&xb, true)?;
            let hl = hungarian_loss(
                &out.positions,
                &out.logits,
                &yb.positions,
                &yb.mask,
                train.beta,
            )?;
            opt.zero_grad();
            hl.loss.f_backward().ctx("backward")?;
            opt.step();
            let l = hl.loss.f_double_value(&[]).ctx("loss")?;
            if !l.is_finite() {
                return Err(ProbeError::NonFinite {
                    what: format!("training loss at epoch {epoch}, step {step}"),
                    index: 0,
                });
            }
            loss_sum += l * batch.len() as f64;
            step += 1;
        }
        optim_secs += t_epoch.elapsed().as_secs_f64();
        let val_metrics = match &val {
            Some((xv, yv)) => Some(validate(
                &mlp,
                xv,
                yv,
                &target,
                train.beta,
                config.confidence_threshold,
            )?),
            None => None,
        };
        let log = EpochLog {
            epoch,
            train_loss: loss_sum / n_train as f64,
            lr: train.lr_at(step, total_steps),
            val: val_metrics,
        };
        history.push(log);
        report_epoch(bar.as_ref(), train, &log);
        if let (Some(patience), Some(m)) = (train.early_stopping_patience, val_metrics) {
            if m.r_squared > best {
                (best, best_epoch, stale) = (m.r_squared, epoch, 0);
                snapshot = Some(mlp.snapshot()?);
            } else {
                stale += 1;
                if stale > patience {
                    break;
                }
            }
        }
    }
    if let Some(b) = &bar {
        b.finish();
    }
    let kept_epoch = match &snapshot {
        Some(s) => {
            mlp.restore(s)?;
            best_epoch
        }
        None => history.len(),
    };
    let test = if test_idx.is_empty() {
        None
    } else {
        let (xt, yt) = pick(&test_idx)?;
        Some(validate(
            &mlp,
            &xt,
            &yt,
            &target,
            train.beta,
            config.confidence_threshold,
        )?)
    };
    let report = TrainReport {
        train_frames: n_train,
        val_frames: val_idx.len(),
        test_frames: test_idx.len(),
        test,
        kept_epoch,
        pca_seconds,
        train_seconds: t_train.elapsed().as_secs_f64(),
        samples_per_second: (n_train * history.len()) as f64 / optim_secs.max(1e-9),
        history,
    };
    let probe = TrainedProbe::from_parts(config.clone(), pca, input_scale, target, mlp)?;
    Ok((probe, report))
}

fn report_epoch(bar: Option<&ProgressBar>, train: &TrainConfig, log: &EpochLog) {
    let val = log.val.map_or(String::new(), |m| {
        format!(
            " val R² {:.4} median {:.2} cm P {:.3} R {:.3}",
            m.r_squared, m.median_error_cm, m.precision, m.recall
        )
    });
    let line = format!(
        "epoch {} loss {:.5} lr {:.2e}{val}",
        log.epoch, log.train_loss, log.lr
    );
    match bar {
        Some(b) => {
            b.set_message(line);
            b.inc(1);
        }
        None if train.log_every > 0
            && (log.epoch.is_multiple_of(train.log_every) || log.epoch == train.epochs) =>
        {
            eprintln!("{line}");
        }
        None => {}
    }
}
