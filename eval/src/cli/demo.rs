//! `probeact demo`: the README's main job. A small paired comparison on the shipped weights: a few
//! libero_spatial episodes under camera and robot-init perturbations (the paper's largest gains) and nominal
//! scenes, baseline vs ProbeAct, then the report's tables. About 10 minutes on a 2-core machine.

use std::path::{Path, PathBuf};

use clap::Args;
use probeact_sim_libero::perturb::manifest::ManifestInputs;
use probeact_sim_libero::perturb::{Category, Manifest, ManifestConfig};
use probeact_sim_libero::{DataPaths, Suite};

use super::eval_cmd::{self, EvalArgs, PolicyArgs, PolicyKind};
use super::report::{self, ReportArgs};
use crate::error::EvalError;

/// The shipped policy weights (f16, see `eval/weights/bc_spatial.safetensors.manifest.json`).
pub const SHIPPED_WEIGHTS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/weights/bc_spatial.safetensors"
);
/// The shipped probe for those weights.
pub const SHIPPED_PROBE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/weights/probe_spatial.safetensors"
);

/// Options of `demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Episodes per category (camera, robot_init, none).
    #[arg(long, default_value_t = 1)]
    pub per_category: usize,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Output directory (results.jsonl, report.md, CSVs, plot); an existing run there is resumed.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Probe file (hidden-state layer in `--probe-layer`).
    #[arg(long, default_value = SHIPPED_PROBE)]
    pub probe: PathBuf,
    /// Hidden-state layer the probe reads (default: the layer the probe file records).
    #[arg(long)]
    pub probe_layer: Option<usize>,
    /// Use the simulator oracle instead of the probe.
    #[arg(long)]
    pub oracle: bool,
    /// The policy: `bc` (the shipped weights unless `--weights`), `expert` (the scripted expert with every
    /// grasp point shifted by `--grasp-offset`, a deliberate phantom grasp; no hidden states, so the oracle
    /// perceives) or `remote` (an OpenVLA-OFT deploy server at `--url`).
    #[command(flatten)]
    pub policy: PolicyArgs,
    /// Expert only: the grasp-point shift, metres (`dx,dy,dz`), unless `--expert-grasp-offset` says otherwise.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        default_value = "0.06,0,0"
    )]
    pub grasp_offset: Vec<f64>,
    /// Policy actions per episode (default: the suite's limit for `bc`; 450 for `expert`, whose faulty grasps
    /// need retries that the 220-step spatial limit does not leave room for).
    #[arg(long)]
    pub max_steps: Option<usize>,
}

/// The demo's episodes: `per_category` each of nominal, camera and robot-init on libero_spatial, the three
/// categories on different tasks (seeds from the manifest's own stream, split "demo").
pub fn demo_manifest(paths: &DataPaths, per_category: usize) -> Result<Manifest, EvalError> {
    let mut config = ManifestConfig {
        name: "demo".into(),
        split: "demo".into(),
        suites: vec![Suite::Spatial],
        ..ManifestConfig::default()
    };
    config.episodes_per_task = [Category::None, Category::Camera, Category::RobotInit]
        .into_iter()
        .map(|c| (c, 1))
        .collect();
    let inputs = ManifestInputs::from_data(paths, &config.suites)?;
    let mut m = Manifest::build(&config, &inputs)?;
    let mut kept = Vec::new();
    // Category k takes tasks k, k + 3, k + 6, ...: the three categories see different tasks.
    for (k, c) in [Category::None, Category::Camera, Category::RobotInit]
        .into_iter()
        .enumerate()
    {
        kept.extend(
            m.episodes
                .iter()
                .filter(|e| e.category == c)
                .enumerate()
                .filter(|(i, _)| i % 3 == k)
                .map(|(_, e)| e.clone())
                .take(per_category),
        );
    }
    // A manifest's ids are positions (read_json checks it); the seeds keep their manifest values.
    for (i, e) in kept.iter_mut().enumerate() {
        e.id = i;
    }
    m.episodes = kept;
    Ok(m)
}

/// Runs the demo (the report prints its Markdown) and returns that Markdown.
pub fn run(args: &DemoArgs) -> Result<String, EvalError> {
    let missing = |p: &Path, what: &str| {
        EvalError::Config {
        field: what.into(),
        reason: format!(
            "{} does not exist (a clean checkout ships it under eval/weights/; pass another with --{what})",
            p.display()
        ),
    }
    };
    let expert = args.policy.policy == PolicyKind::Expert;
    let weights = args.policy.weights_or(Some(Path::new(SHIPPED_WEIGHTS)))?;
    if args.policy.policy == PolicyKind::Bc && !weights.exists() {
        return Err(missing(&weights, "weights"));
    }
    let oracle = args.oracle || expert || !args.probe.exists();
    if oracle && !args.oracle && !expert {
        eprintln!(
            "NOTE: no probe at {}; the chain's perception is the simulator oracle for this run",
            args.probe.display()
        );
    }
    std::fs::create_dir_all(&args.out).map_err(|source| EvalError::Io {
        path: args.out.clone(),
        source,
    })?;
    let manifest_path = args.out.join("manifest.json");
    let m = demo_manifest(&DataPaths::from_env(), args.per_category)?;
    m.write_json(&manifest_path)?;
    println!(
        "demo ({}): {} libero_spatial episodes × {{baseline, probeact}} on {} workers -> {}",
        if expert {
            "scripted expert with a phantom-grasp fault, oracle perception"
        } else if args.policy.policy == PolicyKind::Remote {
            if oracle {
                "remote policy, oracle perception"
            } else {
                "remote policy, probe on its hidden states"
            }
        } else if oracle {
            "BcPolicy, oracle perception"
        } else {
            "BcPolicy, probe on its hidden states"
        },
        m.episodes.len(),
        args.jobs,
        args.out.display()
    );
    let results = args.out.join("results.jsonl");
    eval_cmd::run(&EvalArgs {
        manifest: manifest_path,
        policy: PolicyArgs {
            weights: (args.policy.policy == PolicyKind::Bc).then_some(weights),
            expert_grasp_offset: expert.then(|| {
                args.policy
                    .expert_grasp_offset
                    .clone()
                    .unwrap_or_else(|| args.grasp_offset.clone())
            }),
            ..args.policy.clone()
        },
        probe: (!oracle).then(|| args.probe.clone()),
        oracle,
        probe_layer: args.probe_layer,
        config: None,
        arms: vec!["baseline".into(), "probeact".into()],
        jobs: args.jobs,
        out: results.clone(),
        shard: None,
        shard_count: None,
        limit: None,
        max_steps: args.max_steps.or(expert.then_some(450)),
        actions_per_query: 1,
        fast_render: false,
        trace: Some(args.out.join("traces")),
        quiet: false,
    })?;
    let md = report::run(&ReportArgs {
        results: vec![results],
        out: args.out.clone(),
        table5: None,
    })?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Regression: the filtered manifest kept the ids of the full one, and `read_json` refused it ("id 3
    /// out of order") when `eval` loaded it.
    #[test]
    fn the_demo_manifest_reads_back_with_three_categories_on_different_tasks() {
        let m = demo_manifest(&DataPaths::from_env(), 2).unwrap();
        assert_eq!(m.episodes.len(), 6);
        let p = std::env::temp_dir().join(format!(
            "probeact-demo-manifest-{}.json",
            std::process::id()
        ));
        m.write_json(&p).unwrap();
        let back = Manifest::read_json(&p).unwrap();
        let _ = std::fs::remove_file(&p);
        assert_eq!(back, m);
        let tasks = |c: Category| -> Vec<String> {
            m.episodes
                .iter()
                .filter(|e| e.category == c)
                .map(|e| e.task.clone())
                .collect()
        };
        let (a, b) = (tasks(Category::None), tasks(Category::Camera));
        assert!(a.iter().all(|t| !b.contains(t)), "{a:?} {b:?}");
    }
}
