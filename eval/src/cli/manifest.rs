//! `probeact manifest`: writes a deterministic benchmark manifest (JSON) for `eval`.

use std::path::PathBuf;

use clap::Args;
use probeact_sim_libero::perturb::manifest::ManifestInputs;
use probeact_sim_libero::perturb::{Category, Manifest, ManifestConfig};
use probeact_sim_libero::{DataPaths, Suite};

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
    /// Nominal (unperturbed) episodes per task to add.
    #[arg(long, default_value_t = 0)]
    pub nominal: usize,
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
    /// Output file.
    #[arg(long)]
    pub out: PathBuf,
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
        for v in c.episodes_per_task.values_mut() {
            *v = n;
        }
    }
    if !args.categories.is_empty() {
        let keep: Vec<Category> = args
            .categories
            .iter()
            .map(|n| {
                serde_json::from_value(serde_json::Value::String(n.trim().to_string())).map_err(
                    |_| EvalError::Config {
                        field: "--categories".into(),
                        reason: format!("unknown category {n:?}"),
                    },
                )
            })
            .collect::<Result<_, _>>()?;
        c.episodes_per_task.retain(|k, _| keep.contains(k));
        for k in keep {
            c.episodes_per_task
                .entry(k)
                .or_insert(args.per_category.unwrap_or(1));
        }
    }
    if args.nominal > 0 {
        c.episodes_per_task.insert(Category::None, args.nominal);
    }
    c.split.clone_from(&args.split);
    if let Some(s) = args.base_seed {
        c.base_seed = s;
    }
    Ok(c)
}

/// Runs the command: builds, writes, prints a one-line summary.
pub fn run(args: &ManifestArgs) -> Result<Manifest, EvalError> {
    let c = config(args)?;
    let paths = DataPaths::from_env();
    let inputs = ManifestInputs::from_data(&paths, &c.suites)?;
    let m = Manifest::build(&c, &inputs)?;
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
