//! `probeact manifest`: writes a deterministic benchmark manifest (JSON) for `eval`: rule-drawn perturbations
//! (`--scale`), or with `--liberoplus` LIBERO-plus's own variants, one episode per variant
//! (`probeact_sim_libero::liberoplus`; `eval` does not run those yet).

use std::path::PathBuf;

use clap::Args;
use probeact_sim_libero::perturb::manifest::ManifestInputs;
use probeact_sim_libero::perturb::{Category, Manifest, ManifestConfig};
use probeact_sim_libero::{liberoplus, DataPaths, Suite};

use crate::error::EvalError;

/// Options of `manifest`.
#[derive(Debug, Clone, Args)]
pub struct ManifestArgs {
    /// `default` (1 episode per category and task) or `paper` (LIBERO-plus's ~10k episodes).
    #[arg(long, default_value = "default")]
    pub scale: String,
    /// Suites (comma-separated; default: the scale's: libero_spatial for `default`, the four evaluation suites for
    /// `paper`).
    #[arg(long, value_delimiter = ',')]
    pub suites: Vec<String>,
    /// Episodes per task for every perturbed category (overrides the scale's counts).
    #[arg(long)]
    pub per_category: Option<usize>,
    /// Nominal (unperturbed) episodes per task (default: the scale's, 1; 0 leaves them out).
    #[arg(long)]
    pub nominal: Option<usize>,
    /// Only these categories (comma-separated names: camera, robot_init, language, light, background,
    /// sensor_noise, layout, none).
    #[arg(long, value_delimiter = ',')]
    pub categories: Vec<String>,
    /// Split name written into the manifest and every record.
    #[arg(long, default_value = "eval")]
    pub split: String,
    /// Start of the seed stream.
    #[arg(long)]
    pub base_seed: Option<u64>,
    /// Policy actions per episode, recorded in the manifest (default 600, the paper's LIBERO-plus timeout).
    #[arg(long, value_parser = super::at_least_one, conflicts_with = "suite_limit")]
    pub max_steps: Option<usize>,
    /// Use each suite's OpenVLA-OFT step limit (220 for libero_spatial) instead of 600.
    #[arg(long)]
    pub suite_limit: bool,
    /// Init-state rows episodes draw from, `START,END` (half-open; default 0,25, the rows the built-in
    /// policy holds out). The tuning split of `EXPERIMENT.md` and the chain issue's positive control use
    /// `25,50`.
    #[arg(long, value_delimiter = ',')]
    pub init_states: Option<Vec<usize>>,
    /// Output file (missing folders are created). An existing file is refused unless `--force`.
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite an existing `--out`.
    #[arg(long)]
    pub force: bool,
    /// List LIBERO-plus's own variants (`./setup.sh liberoplus`), one episode per variant, instead of drawing
    /// perturbations; `--suites` (default: the four evaluation suites), `--categories`, `--split`,
    /// `--base-seed` and the step limit apply; `--scale`, `--per-category` and `--nominal` do not.
    #[arg(long, conflicts_with_all = ["per_category", "nominal"])]
    pub liberoplus: bool,
    /// With `--liberoplus`: keep N variants, stratified by (category, level) and interleaved, so that any
    /// prefix of the manifest (a run cut short) is itself close to stratified.
    #[arg(long, requires = "liberoplus")]
    pub sample: Option<usize>,
    /// With `--sample`: the seed of the choice.
    #[arg(long, requires = "sample", default_value_t = 0)]
    pub seed: u64,
}

/// The names `--categories` takes, in LIBERO-plus's table order, then `none`.
fn category_names() -> Vec<String> {
    Category::PERTURBED
        .iter()
        .chain(&[Category::None])
        .map(|c| match serde_json::to_value(c) {
            Ok(serde_json::Value::String(s)) => s,
            _ => format!("{c:?}"),
        })
        .collect()
}

/// `--categories` as categories.
fn parse_categories(names: &[String]) -> Result<Vec<Category>, EvalError> {
    names
        .iter()
        .map(|n| {
            serde_json::from_value(serde_json::Value::String(n.trim().to_string())).map_err(|_| {
                EvalError::Config {
                    field: "--categories".into(),
                    reason: format!(
                        "unknown category {n:?} (expected {})",
                        category_names().join(", ")
                    ),
                }
            })
        })
        .collect()
}

/// `--liberoplus`: LIBERO-plus's variants of the suites and categories, sampled if asked.
fn liberoplus_manifest(args: &ManifestArgs) -> Result<Manifest, EvalError> {
    let suites: Vec<Suite> = if args.suites.is_empty() {
        Suite::EVAL.to_vec()
    } else {
        args.suites
            .iter()
            .map(|s| Suite::from_name(s.trim()))
            .collect::<Result<_, _>>()?
    };
    let categories = parse_categories(&args.categories)?;
    let sample = args
        .sample
        .map(|n| liberoplus::Sample { n, seed: args.seed });
    let base_seed = args
        .base_seed
        .unwrap_or_else(|| ManifestConfig::default().base_seed);
    let mut m = liberoplus::build_manifest(
        &DataPaths::from_env(),
        &suites,
        &categories,
        sample,
        base_seed,
    )?;
    m.config.split.clone_from(&args.split);
    if args.suite_limit {
        m.config.max_steps = None;
    } else if let Some(n) = args.max_steps {
        m.config.max_steps = Some(n);
    }
    Ok(m)
}

/// Builds the manifest's config from the options.
pub fn config(args: &ManifestArgs) -> Result<ManifestConfig, EvalError> {
    let mut c = match args.scale.as_str() {
        "default" => ManifestConfig::default(),
        "paper" => ManifestConfig::paper_scale(),
        other => {
            return Err(EvalError::Config {
                field: "--scale".into(),
                reason: format!("{other:?}: expected default or paper"),
            })
        }
    };
    if !args.suites.is_empty() {
        c.suites = args
            .suites
            .iter()
            .map(|s| Suite::from_name(s.trim()))
            .collect::<Result<_, _>>()?;
    }
    if let Some(n) = args.per_category {
        for (k, v) in c.episodes_per_task.iter_mut() {
            if *k != Category::None {
                *v = n;
            }
        }
    }
    if !args.categories.is_empty() {
        let keep = parse_categories(&args.categories)?;
        c.episodes_per_task.retain(|k, _| keep.contains(k));
        for k in keep {
            c.episodes_per_task
                .entry(k)
                .or_insert(args.per_category.unwrap_or(1));
        }
    }
    match args.nominal {
        Some(0) => {
            c.episodes_per_task.remove(&Category::None);
        }
        Some(n) => {
            c.episodes_per_task.insert(Category::None, n);
        }
        None => {}
    }
    c.split.clone_from(&args.split);
    if let Some(s) = args.base_seed {
        c.base_seed = s;
    }
    if args.suite_limit {
        c.max_steps = None;
    } else if let Some(n) = args.max_steps {
        c.max_steps = Some(n);
    }
    if let Some(v) = &args.init_states {
        match v.as_slice() {
            [a, b] if a < b && *b <= probeact_sim_libero::suite::NUM_INIT_STATES => {
                c.init_states = [*a, *b]
            }
            _ => {
                return Err(EvalError::Config {
                    field: "--init-states".into(),
                    reason: format!(
                        "{v:?}: expected START,END with START < END <= {}",
                        probeact_sim_libero::suite::NUM_INIT_STATES
                    ),
                })
            }
        }
    }
    Ok(c)
}

/// Runs the command: builds, writes, prints a one-line summary. An existing `--out` is an error (nothing
/// is built or written) unless `--force`: results record the manifest file's sha256, so overwriting the
/// manifest of a run in progress would orphan its records.
pub fn run(args: &ManifestArgs) -> Result<Manifest, EvalError> {
    refuse_existing(args)?;
    let m = if args.liberoplus {
        liberoplus_manifest(args)?
    } else {
        let c = config(args)?;
        let paths = DataPaths::from_env();
        let inputs = ManifestInputs::from_data(&paths, &c.suites)?;
        Manifest::build(&c, &inputs)?
    };
    let c = &m.config;
    m.write_json(&args.out)?;
    println!(
        "{}: {} episodes ({} suites, split {:?}) -> {}",
        c.name,
        m.episodes.len(),
        c.suites.len(),
        c.split,
        args.out.display()
    );
    Ok(m)
}

/// `--out` exists and `--force` is not given.
fn refuse_existing(args: &ManifestArgs) -> Result<(), EvalError> {
    if args.force || !args.out.exists() {
        return Ok(());
    }
    Err(EvalError::Config {
        field: "--out".into(),
        reason: format!(
            "{} already exists; pass --force to overwrite it, or choose another --out",
            args.out.display()
        ),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn args(out: PathBuf) -> ManifestArgs {
        ManifestArgs {
            scale: "default".into(),
            suites: Vec::new(),
            per_category: None,
            nominal: None,
            max_steps: None,
            suite_limit: false,
            init_states: None,
            categories: Vec::new(),
            split: "eval".into(),
            base_seed: None,
            out,
            force: false,
            liberoplus: false,
            sample: None,
            seed: 0,
        }
    }

    /// Regression: `manifest --out` silently replaced an existing file (the manifest of a run, whose
    /// records then named a manifest that no longer exists).
    #[test]
    fn regression_manifest_refuses_to_overwrite_out_without_force() {
        let dir =
            std::env::temp_dir().join(format!("probeact-manifest-cli-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("m.json");
        std::fs::write(&out, "keep me").unwrap();
        let e = run(&args(out.clone())).unwrap_err().to_string();
        assert!(
            e.contains(&out.display().to_string()) && e.contains("--force"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep me");
        let forced = ManifestArgs {
            force: true,
            ..args(out.clone())
        };
        assert!(refuse_existing(&forced).is_ok());
        assert!(refuse_existing(&args(dir.join("new.json"))).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Regression: an unknown `--categories` value said only "unknown category"; it now lists the names.
    #[test]
    fn regression_unknown_category_lists_the_valid_names() {
        let a = ManifestArgs {
            categories: vec!["camera".into(), "weather".into()],
            ..args(PathBuf::from("unused.json"))
        };
        let e = config(&a).unwrap_err().to_string();
        assert!(e.contains("\"weather\""), "{e}");
        for name in [
            "camera",
            "robot_init",
            "language",
            "light",
            "background",
            "sensor_noise",
            "layout",
            "none",
        ] {
            assert!(e.contains(name), "{name} missing from: {e}");
        }
        // Every listed name is accepted.
        let a = ManifestArgs {
            categories: category_names(),
            ..args(PathBuf::from("unused.json"))
        };
        assert_eq!(config(&a).unwrap().episodes_per_task.len(), 8);
    }
}
