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

pub mod positive_control;

/// The shipped policy weights in the checkout this binary was compiled from (f16, see
/// `eval/weights/bc_spatial.safetensors.manifest.json`). For tests and `video`; `demo` finds the file at run
/// time ([`find_shipped`]), so a binary copied elsewhere does not reach back into its build tree.
pub const SHIPPED_WEIGHTS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/weights/bc_spatial.safetensors"
);
/// The shipped probe for those weights, in the checkout this binary was compiled from (see
/// [`SHIPPED_WEIGHTS`]).
pub const SHIPPED_PROBE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/weights/probe_spatial.safetensors"
);
/// The shipped weight file's name, under [`SHIPPED_DIR`].
pub const SHIPPED_WEIGHTS_FILE: &str = "bc_spatial.safetensors";
/// The shipped probe file's name, under [`SHIPPED_DIR`].
pub const SHIPPED_PROBE_FILE: &str = "probe_spatial.safetensors";
/// Where the shipped files live, relative to the repository root.
pub const SHIPPED_DIR: &str = "eval/weights";
/// The folder holding the shipped files, when set: then the only place `demo` looks.
pub const WEIGHTS_DIR_ENV: &str = "PROBEACT_WEIGHTS_DIR";

/// A shipped file (`name` in [`SHIPPED_DIR`]), found at run time: `$PROBEACT_WEIGHTS_DIR/name` when
/// `env_dir` (that variable's value) is given, else `A/eval/weights/name` for the nearest `A` among `cwd`
/// and its ancestors, so that `demo` works from the repository root and from any folder inside it.
///
/// # Errors
/// Every path looked at, in order, when none exists.
pub fn find_shipped(
    name: &str,
    env_dir: Option<&Path>,
    cwd: &Path,
) -> Result<PathBuf, Vec<PathBuf>> {
    let candidates: Vec<PathBuf> = match env_dir {
        Some(d) => vec![d.join(name)],
        None => cwd
            .ancestors()
            .map(|a| a.join(SHIPPED_DIR).join(name))
            .collect(),
    };
    match candidates.iter().find(|p| p.is_file()) {
        Some(p) => Ok(p.clone()),
        None => Err(candidates),
    }
}

/// [`find_shipped`] from the process's environment and current folder; the error says what it looked at
/// and names `flag`, which gives the file directly.
pub fn shipped(name: &str, flag: &str) -> Result<PathBuf, String> {
    let env_dir = std::env::var_os(WEIGHTS_DIR_ENV).map(PathBuf::from);
    let cwd = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
    find_shipped(name, env_dir.as_deref(), &cwd)
        .map_err(|looked| not_found(name, flag, env_dir.is_some(), &looked))
}

/// What [`shipped`] says when the file is nowhere.
fn not_found(name: &str, flag: &str, from_env: bool, looked: &[PathBuf]) -> String {
    let looked: Vec<String> = looked.iter().map(|p| p.display().to_string()).collect();
    let how = if from_env {
        format!("${WEIGHTS_DIR_ENV} is set, so only there")
    } else {
        format!("{SHIPPED_DIR}/ in the current folder and each folder above it")
    };
    format!(
        "no shipped {name} found ({how}): looked at {}. Run from inside the repository, set \
         {WEIGHTS_DIR_ENV} to the folder holding it, or pass {flag} FILE",
        looked.join(", ")
    )
}

/// Options of `demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Episodes per category (camera, robot_init, none); 0 runs only the positive control.
    #[arg(long, default_value_t = 1)]
    pub per_category: usize,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Output directory (results.jsonl, report.md, CSVs, plot); an existing run there is resumed.
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// Probe file (hidden-state layer in `--probe-layer`; default: the shipped
    /// `eval/weights/probe_spatial.safetensors`, found in `$PROBEACT_WEIGHTS_DIR` or in the current folder or
    /// one above it; without one the chain perceives through the simulator oracle).
    #[arg(long)]
    pub probe: Option<PathBuf>,
    /// Hidden-state layer the probe reads (default: the layer the probe file records).
    #[arg(long)]
    pub probe_layer: Option<usize>,
    /// Use the simulator oracle instead of the probe.
    #[arg(long)]
    pub oracle: bool,
    /// The policy: `bc` (the shipped weights unless `--weights`, found as the shipped probe is), `expert`
    /// (the scripted expert with every grasp point shifted by `--grasp-offset`, a deliberate phantom grasp;
    /// no hidden states, so the oracle perceives) or `remote` (an OpenVLA-OFT deploy server at `--url`).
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
    /// Then the positive control: the memory-trap expert on this many fixed tuning-split episodes, both arms,
    /// with what happened said in words (`OUT/positive-control/what-happened.md`; 0 skips it).
    #[arg(long, default_value_t = 1)]
    pub positive_control: usize,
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
    // The demo's ids are its positions 0, 1, 2, … (run order); the seeds keep their manifest values.
    for (i, e) in kept.iter_mut().enumerate() {
        e.id = i;
    }
    m.episodes = kept;
    Ok(m)
}

/// Runs the demo (the report prints its Markdown) and returns that Markdown.
pub fn run(args: &DemoArgs) -> Result<String, EvalError> {
    if args.per_category == 0 {
        if args.positive_control == 0 {
            return Err(EvalError::Config {
                field: "--per-category".into(),
                reason: "0 episodes per category and --positive-control 0: nothing to run".into(),
            });
        }
        return positive_control::run(
            &positive_control::out_dir(&args.out),
            args.positive_control,
            args.jobs,
        );
    }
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
    let bc = args.policy.policy == PolicyKind::Bc;
    // Only the files this run uses are looked for: `--policy expert` needs no weights, `--oracle` no probe.
    let weights = match &args.policy.weights {
        Some(w) if bc => Some(w.clone()),
        None if bc => Some(
            shipped(SHIPPED_WEIGHTS_FILE, "--weights").map_err(|reason| EvalError::Config {
                field: "--weights".into(),
                reason,
            })?,
        ),
        _ => None,
    };
    if let Some(w) = weights.as_ref().filter(|w| !w.exists()) {
        return Err(missing(w, "weights"));
    }
    let probe = if args.oracle || expert {
        None
    } else if let Some(p) = &args.probe {
        if p.exists() {
            Some(p.clone())
        } else {
            eprintln!(
                "NOTE: no probe at {}; the chain's perception is the simulator oracle for this run",
                p.display()
            );
            None
        }
    } else {
        match shipped(SHIPPED_PROBE_FILE, "--probe") {
            Ok(p) => Some(p),
            Err(why) => {
                eprintln!(
                    "NOTE: {why}; the chain's perception is the simulator oracle for this run"
                );
                None
            }
        }
    };
    let oracle = probe.is_none();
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
            weights,
            expert_grasp_offset: (expert && args.policy.expert_memory_trap.is_none()).then(|| {
                args.policy
                    .expert_grasp_offset
                    .clone()
                    .unwrap_or_else(|| args.grasp_offset.clone())
            }),
            ..args.policy.clone()
        },
        probe,
        oracle,
        oracle_noise: None,
        no_privileged_flush: false,
        probe_layer: args.probe_layer,
        config: None,
        arms: vec!["baseline".into(), "probeact".into()],
        jobs: args.jobs,
        out: results.clone(),
        skip_done: Vec::new(),
        shard: None,
        shard_count: None,
        limit: None,
        max_steps: args.max_steps.or(expert.then_some(450)),
        actions_per_query: None,
        fast_render: false,
        trace: Some(args.out.join("traces")),
        videos: None,
        videos_of: super::video::episodes::Keep::Failures,
        rerun: None,
        rerun_of: super::video::episodes::Keep::Failures,
        liberoplus_suffixed_instruction: false,
        quiet: false,
    })?;
    let md = report::run(&ReportArgs {
        results: vec![results],
        out: args.out.clone(),
        table5: None,
        mixed_renderers: false,
        videos: None,
        oracle_results: Vec::new(),
    })?;
    if args.positive_control == 0 {
        return Ok(md);
    }
    let pc = positive_control::run(
        &positive_control::out_dir(&args.out),
        args.positive_control,
        args.jobs,
    )?;
    Ok(format!("{md}\n{pc}"))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Regression: the filtered manifest kept the ids of the full one, and `read_json` refused it ("id 3
    /// out of order") when `eval` loaded it. (`read_json` now needs ids only unique; the demo numbers its
    /// episodes 0, 1, 2, … all the same.)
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

    /// Regression: the defaults of `--weights` and `--probe` were the build tree's absolute paths, compiled
    /// in, so a binary run elsewhere read (or missed) another checkout's files. They are now found at run
    /// time: `eval/weights/` in the current folder or the nearest one above it, or `$PROBEACT_WEIGHTS_DIR`.
    #[test]
    fn regression_demo_finds_shipped_files_at_run_time_from_any_folder_of_the_repo() {
        let root = std::env::temp_dir().join(format!("probeact-demo-find-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let deep = root.join("a/b/c");
        std::fs::create_dir_all(&deep).unwrap();
        std::fs::create_dir_all(root.join(SHIPPED_DIR)).unwrap();
        let file = root.join(SHIPPED_DIR).join(SHIPPED_WEIGHTS_FILE);
        std::fs::write(&file, b"w").unwrap();
        for cwd in [root.clone(), root.join("eval"), deep.clone()] {
            assert_eq!(
                find_shipped(SHIPPED_WEIGHTS_FILE, None, &cwd).unwrap(),
                file,
                "from {}",
                cwd.display()
            );
        }
        // Not shipped: every folder from the current one up is named, and the flag.
        let looked = find_shipped(SHIPPED_PROBE_FILE, None, &deep).unwrap_err();
        assert_eq!(looked.len(), deep.ancestors().count());
        assert_eq!(looked[0], deep.join(SHIPPED_DIR).join(SHIPPED_PROBE_FILE));
        let msg = not_found(SHIPPED_PROBE_FILE, "--probe", false, &looked);
        assert!(
            msg.contains(&looked[0].display().to_string())
                && msg.contains(&looked[3].display().to_string())
                && msg.contains("--probe FILE")
                && msg.contains(WEIGHTS_DIR_ENV),
            "{msg}"
        );
        // The variable, when set, is the only place looked at.
        let elsewhere = root.join("elsewhere");
        std::fs::create_dir_all(&elsewhere).unwrap();
        assert_eq!(
            find_shipped(SHIPPED_WEIGHTS_FILE, Some(&elsewhere), &deep).unwrap_err(),
            vec![elsewhere.join(SHIPPED_WEIGHTS_FILE)]
        );
        std::fs::write(elsewhere.join(SHIPPED_WEIGHTS_FILE), b"w").unwrap();
        assert_eq!(
            find_shipped(SHIPPED_WEIGHTS_FILE, Some(&elsewhere), &deep).unwrap(),
            elsewhere.join(SHIPPED_WEIGHTS_FILE)
        );
        std::fs::remove_dir_all(&root).unwrap();
        // This checkout, from the folder cargo runs the tests in (eval/, a folder inside the repository).
        let cwd = std::env::current_dir().unwrap();
        for (name, compiled) in [
            (SHIPPED_WEIGHTS_FILE, SHIPPED_WEIGHTS),
            (SHIPPED_PROBE_FILE, SHIPPED_PROBE),
        ] {
            let found = find_shipped(name, None, &cwd).unwrap();
            assert_eq!(
                found.canonicalize().unwrap(),
                Path::new(compiled).canonicalize().unwrap()
            );
        }
    }
}
