//! What `collect-probe-data` runs: the episode list with its seeds (checked against the benchmark's), and
//! the `--layers` / `--poolings` lists.

use super::{CollectProbeDataArgs, SPLIT};
use crate::cli::Range;
use crate::episode::episode_seed;
use crate::error::EvalError;
use probeact_probe::Pooling;
use probeact_sim_libero::perturb::manifest::ManifestInputs;
use probeact_sim_libero::perturb::{Category, Manifest, ManifestConfig, Perturbation};
use probeact_sim_libero::suite::NUM_INIT_STATES;
use probeact_sim_libero::{suite_tasks, DataPaths, Suite};
use std::collections::BTreeSet;

/// One episode to run.
#[derive(Debug, Clone)]
pub(super) struct Job {
    pub(super) id: u64,
    pub(super) task: usize,
    pub(super) init: usize,
    pub(super) seed: u64,
    pub(super) level: u8,
    pub(super) perturbation: Perturbation,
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
pub(super) fn plan(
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
        let categories: Vec<Category> = if args.categories.is_empty() {
            Category::PERTURBED.to_vec()
        } else {
            args.categories
                .iter()
                .map(|c| {
                    serde_json::from_value::<Category>(serde_json::Value::String(c.trim().into()))
                        .ok()
                        .filter(|c| Category::PERTURBED.contains(c))
                        .ok_or_else(|| EvalError::Config {
                            field: "--categories".into(),
                            reason: format!("{c:?} is not a perturbation category"),
                        })
                })
                .collect::<Result<_, _>>()?
        };
        let per_category = (inits.len() * n).div_ceil(categories.len());
        let config = ManifestConfig {
            name: "probe-train".into(),
            split: SPLIT.into(),
            suites: vec![suite],
            episodes_per_task: categories.iter().map(|c| (*c, per_category)).collect(),
            base_seed: args.seed,
            exclude_seeds: excluded,
            // Unused: each job takes its init state from --inits, not from the manifest.
            ..ManifestConfig::default()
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::policy::build::{PolicyArgs, PolicyKind};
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

    fn args(perturbed: bool, seed: u64) -> CollectProbeDataArgs {
        CollectProbeDataArgs {
            policy: PolicyArgs {
                weights: Some("unused".into()),
                ..PolicyArgs::new(PolicyKind::Bc)
            },
            hidden_dim: 4096,
            hidden_grid: 4,
            suite: "libero_spatial".into(),
            tasks: "0,1".parse().unwrap(),
            inits: "0..3".parse().unwrap(),
            episodes_per_init: 2,
            seed,
            jobs: 1,
            out: "unused".into(),
            layers: "all".into(),
            poolings: "all".into(),
            dtype: "f16".into(),
            max_steps: None,
            perturbed,
            categories: Vec::new(),
            fast_render: true,
            shard: None,
            quiet: true,
        }
    }

    #[test]
    fn planned_episodes_cover_every_slot_with_fresh_seeds() {
        let paths = DataPaths::from_env();
        let bench = benchmark_seeds(&paths).unwrap();
        assert!(
            bench.len() > 10_000,
            "the paper-scale manifest alone has 10,040"
        );
        for perturbed in [false, true] {
            let jobs = plan(
                &args(perturbed, super::super::DEFAULT_SEED),
                Suite::Spatial,
                &paths,
            )
            .unwrap();
            assert_eq!(jobs.len(), 2 * 3 * 2);
            assert!(jobs.iter().enumerate().all(|(i, j)| j.id == i as u64));
            let seeds: BTreeSet<u64> = jobs.iter().map(|j| j.seed).collect();
            assert_eq!(seeds.len(), jobs.len());
            assert!(seeds.is_disjoint(&bench));
            for task in [0, 1] {
                for init in 0..3 {
                    let n = jobs
                        .iter()
                        .filter(|j| (j.task, j.init) == (task, init))
                        .count();
                    assert_eq!(n, 2, "task {task} init {init}");
                }
                let cats: BTreeSet<Category> = jobs
                    .iter()
                    .filter(|j| j.task == task)
                    .map(|j| j.perturbation.category())
                    .collect();
                if perturbed {
                    // Six episodes per task take six different categories in turn.
                    assert_eq!(cats.len(), 6);
                    assert!(!cats.contains(&Category::None));
                } else {
                    assert_eq!(cats.into_iter().collect::<Vec<_>>(), vec![Category::None]);
                }
            }
        }
    }

    #[test]
    fn categories_restrict_the_perturbed_plan_and_unknown_ones_are_refused() {
        let paths = DataPaths::from_env();
        let mut a = args(true, super::super::DEFAULT_SEED);
        a.categories = vec!["camera".into(), "light".into()];
        let jobs = plan(&a, Suite::Spatial, &paths).unwrap();
        assert_eq!(jobs.len(), 2 * 3 * 2);
        let cats: BTreeSet<Category> = jobs.iter().map(|j| j.perturbation.category()).collect();
        assert_eq!(
            cats,
            [Category::Camera, Category::Light].into_iter().collect()
        );
        for bad in ["warp", "none"] {
            a.categories = vec![bad.into()];
            let e = plan(&a, Suite::Spatial, &paths).unwrap_err().to_string();
            assert!(e.contains("--categories") && e.contains(bad), "{e}");
        }
    }

    #[test]
    fn a_base_seed_that_reproduces_benchmark_episodes_is_refused() {
        // bc-eval's base seed: the first episode of every (task, init) would be a benchmark episode.
        let e = plan(&args(false, 7), Suite::Spatial, &DataPaths::from_env()).unwrap_err();
        assert!(e.to_string().contains("is a benchmark seed"), "{e}");
    }

    proptest! {
        #[test]
        fn pooling_names_round_trip(grid in 1usize..64, which in 0usize..4) {
            let p = [Pooling::ImgSpatial { grid }, Pooling::ImgMean, Pooling::LastToken, Pooling::LangMean][which];
            prop_assert_eq!(parse_pooling(&p.to_string()).unwrap(), p);
        }
    }
}
