//! A benchmark manifest of LIBERO-plus's own variants: one [`Episode`] per variant, `task` its base LIBERO
//! task, `perturbation` `none` (the variant's own files define it) or, for a variant whose assets no registry
//! ships, the rule-drawn substitute of its category ([`substitute`]), `liberoplus` naming the variant and
//! whether it runs exactly ([`LiberoPlusEpisode`]), `init_state` [`crate::env::INIT_ROW`] (0: LIBERO-plus's
//! `initial_states[episode_idx]` with one trial per variant). `--sample N` keeps N variants stratified by
//! (category, level): each stratum gets its share of N by largest remainder, and within it the variants with
//! the smallest SplitMix64 keys of (seed, name) — deterministic in the seed, independent of the others.

use super::{parse_name, variants_of, Params, Variant};
use crate::error::{Result, SimError};
use crate::paths::DataPaths;
use crate::perturb::background::shipped_textures;
use crate::perturb::layout::shipped_objects;
use crate::perturb::rng::splitmix64;
use crate::perturb::{
    BackgroundPerturb, Category, Episode, LayoutPerturb, LightPerturb, Manifest, ManifestConfig,
    Perturbation,
};
use crate::suite::Suite;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The LIBERO-plus side of a manifest episode.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiberoPlusEpisode {
    /// The variant's name in LIBERO-plus's task map.
    pub variant: String,
    /// Whether every asset it needs is installed; `false` runs need a substitute and are reported apart.
    pub exact: bool,
    /// What is missing when not exact.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing: Vec<String>,
}

impl LiberoPlusEpisode {
    /// Checks the variant's name against the episode's task, category and level (`Err`: field, message).
    pub fn check(
        &self,
        task: &str,
        category: Category,
        level: u8,
    ) -> std::result::Result<(), (&'static str, String)> {
        let parsed = parse_name(&self.variant).map_err(|m| ("liberoplus.variant", m))?;
        if parsed.base != task {
            return Err((
                "task",
                format!(
                    "{task} but variant {} perturbs {}",
                    self.variant, parsed.base
                ),
            ));
        }
        if parsed.params.category() != category {
            return Err((
                "category",
                format!(
                    "{category:?} but variant {} is {:?}",
                    self.variant,
                    parsed.params.category()
                ),
            ));
        }
        if parsed.params.level() != level {
            return Err((
                "level",
                format!(
                    "{level} but variant {} is level {}",
                    self.variant,
                    parsed.params.level()
                ),
            ));
        }
        if self.exact != self.missing.is_empty() {
            return Err((
                "liberoplus.exact",
                format!("exact {} with missing {:?}", self.exact, self.missing),
            ));
        }
        Ok(())
    }
}

/// `--sample N --seed S`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sample {
    /// How many variants to keep.
    pub n: usize,
    /// The seed of the choice.
    pub seed: u64,
}

fn name_key(seed: u64, name: &str) -> u64 {
    // FNV-1a of the name, mixed with the seed.
    let h = name.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    splitmix64(h ^ splitmix64(seed))
}

/// The stratified sample of `variants`, interleaved: every prefix is itself close to stratified.
pub fn stratified(variants: Vec<Variant>, sample: Sample) -> Vec<Variant> {
    let total = variants.len();
    if sample.n >= total {
        return variants;
    }
    let mut strata: BTreeMap<(Category, u8), Vec<usize>> = BTreeMap::new();
    for (i, v) in variants.iter().enumerate() {
        strata.entry((v.category, v.level)).or_default().push(i);
    }
    let mut alloc: Vec<(usize, usize, (Category, u8))> = strata
        .iter()
        .map(|(k, idx)| {
            let exact = sample.n * idx.len();
            (exact / total, exact % total, *k)
        })
        .collect();
    let mut left = sample.n - alloc.iter().map(|a| a.0).sum::<usize>();
    let mut order: Vec<usize> = (0..alloc.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(alloc[i].1));
    for i in order {
        if left == 0 {
            break;
        }
        alloc[i].0 += 1;
        left -= 1;
    }
    // Each chosen variant's place: the j-th of a stratum's n sits at (j + ½)/n of the way through the sample,
    // so every prefix holds each stratum near its proportional share: a run cut short, or P shards `id % P`
    // progressing together (they cover a prefix), is still a stratified sample. A single shard need not be:
    // a stratum spaced ~P apart can alias onto a few residues. Within a stratum the order is the seeded name
    // order that chose them.
    let mut place: Vec<Option<(f64, usize)>> = vec![None; total];
    for (rank, (n, _, k)) in alloc.into_iter().enumerate() {
        let mut idx = strata[&k].clone();
        idx.sort_by_key(|&i| name_key(sample.seed, &variants[i].name));
        for (j, &i) in idx.iter().take(n).enumerate() {
            place[i] = Some(((j as f64 + 0.5) / n as f64, rank));
        }
    }
    let mut chosen: Vec<((f64, usize), Variant)> = variants
        .into_iter()
        .zip(place)
        .filter_map(|(v, p)| p.map(|p| (p, v)))
        .collect();
    chosen.sort_by(|a, b| a.0 .0.total_cmp(&b.0 .0).then(a.0 .1.cmp(&b.0 .1)));
    chosen.into_iter().map(|(_, v)| v).collect()
}

/// The manifest of LIBERO-plus's variants of `suites` in `categories` (empty: all seven), optionally sampled.
pub fn build_manifest(
    paths: &DataPaths,
    suites: &[Suite],
    categories: &[Category],
    sample: Option<Sample>,
    base_seed: u64,
) -> Result<Manifest> {
    let map = super::read_task_map(&DataPaths::require(super::task_map_path(paths))?)?;
    let scenes = super::problem_scenes(paths)?;
    let mut all = Vec::new();
    for &suite in suites {
        all.extend(
            variants_of(paths, suite, &map, &scenes)?
                .into_iter()
                .filter(|v| categories.is_empty() || categories.contains(&v.category)),
        );
    }
    if all.is_empty() {
        return Err(SimError::Config {
            field: "manifest.liberoplus",
            message: "no LIBERO-plus variants in these suites and categories".into(),
        });
    }
    let chosen = match sample {
        Some(s) => stratified(all, s),
        None => all,
    };
    let config = ManifestConfig {
        name: "liberoplus".into(),
        split: "eval".into(),
        suites: suites.to_vec(),
        episodes_per_task: BTreeMap::new(),
        base_seed,
        ..ManifestConfig::default()
    };
    let mut pools = Pools::default();
    let episodes = chosen
        .into_iter()
        .enumerate()
        .map(|(id, v)| {
            // splitmix64 is a bijection, so distinct ids give distinct seeds.
            let seed = splitmix64(base_seed.wrapping_add(id as u64));
            let perturbation = if v.needs_substitute() {
                substitute(paths, &mut pools, &v, seed)?
            } else {
                Perturbation::None
            };
            Ok(Episode {
                id,
                suite: v.suite,
                task: v.parsed.base.clone(),
                init_state: crate::env::INIT_ROW,
                category: v.category,
                level: v.level,
                seed,
                perturbation,
                liberoplus: Some(LiberoPlusEpisode {
                    exact: v.exact(),
                    missing: v.missing.iter().chain(&v.unfaithful).cloned().collect(),
                    variant: v.name,
                }),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Manifest { config, episodes })
}

/// The shipped textures and objects substitutes draw from, read once when first needed.
#[derive(Default)]
struct Pools {
    textures: Option<Vec<String>>,
    objects: Option<Vec<String>>,
}

/// The rule-drawn stand-in for a variant whose assets are not installed, from `seed` (the rules of the
/// rule-drawn manifests, `crate::perturb`): light → [`LightPerturb::sample`] at level `1 + splitmix64(seed) mod
/// 5` (LIBERO-plus's light variants carry no size); table / table-and-wall → [`BackgroundPerturb::sample`]
/// over the shipped textures; `_add_` → a distractor drawn from the shipped objects; `_level` with a missing
/// object → the region shift of its level. Errors for a category that never needs one.
fn substitute(
    paths: &DataPaths,
    pools: &mut Pools,
    v: &Variant,
    seed: u64,
) -> Result<Perturbation> {
    Ok(match v.parsed.params {
        Params::Light { .. } => Perturbation::Light(LightPerturb::sample(
            1 + (splitmix64(seed) % 5) as u8,
            seed,
        )?),
        Params::Table { .. } | Params::TableWall { .. } => {
            if pools.textures.is_none() {
                pools.textures = Some(shipped_textures(paths)?);
            }
            let t = pools.textures.as_deref().unwrap_or_default();
            Perturbation::Background(BackgroundPerturb::sample(t, seed)?)
        }
        Params::Add { .. } => {
            if pools.objects.is_none() {
                pools.objects = Some(shipped_objects(paths)?);
            }
            let objects = pools.objects.as_deref().unwrap_or_default();
            let i = (splitmix64(seed ^ 0xD157) % objects.len().max(1) as u64) as usize;
            let object = objects.get(i).cloned().ok_or_else(|| SimError::Config {
                field: "manifest.liberoplus",
                message: "no shipped objects to draw a distractor from".into(),
            })?;
            Perturbation::Layout(LayoutPerturb::Distractor { object, seed })
        }
        Params::Shift { level, .. } => Perturbation::Layout(LayoutPerturb::RegionShift {
            level: level.clamp(1, 5) as u8,
            seed,
        }),
        Params::View { .. } | Params::Language { .. } => {
            return Err(SimError::Config {
                field: "manifest.liberoplus",
                message: format!(
                    "{}: its files are all in the wheel, yet reported missing: {}",
                    v.name,
                    v.missing.join(", ")
                ),
            })
        }
    })
}
