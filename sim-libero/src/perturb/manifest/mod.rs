//! The benchmark manifest: a deterministic list of episodes (suite, task, init state, category, level, seed,
//! and the concrete [`Perturbation`]) built from a small [`ManifestConfig`], written and read as JSON.
//!
//! Seeds are drawn from a SplitMix64 counter stream on `base_seed`, skipping every seed in `exclude_seeds` (the
//! seeds of the other splits of `shared/EXPERIMENT.md`: demonstrations, probe training, tuning) and every seed
//! already used, so a manifest's seeds are unique and disjoint from the excluded ones. Within a category, the
//! m-th episode of the manifest (counting over all tasks) gets level `1 + m mod 5`; sensor noise cycles its five
//! kinds first and then severities 1…10; layout alternates region shift and distractor. The init state is drawn
//! from the episode seed (0…49).
//!
//! The file side ([`Manifest::read_json`], which refuses unknown fields and checks every episode,
//! [`Manifest::write_json`], which writes atomically, and [`Manifest::sha256_of_file`]) is in `file.rs`.

use super::background::{shipped_textures, BackgroundPerturb};
use super::layout::{shipped_objects, LayoutPerturb};
use super::noise::{NoiseKind, SensorNoise};
use super::rng::splitmix64;
use super::{CameraPerturb, Category, LightPerturb, Perturbation, RobotInitPerturb};
use crate::error::{Result, SimError};
use crate::paths::DataPaths;
use crate::suite::{suite_tasks, Suite, NUM_INIT_STATES};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

/// What to build: suites, episodes per category and task, seeds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ManifestConfig {
    /// Name written into the manifest (default `"default"`).
    pub name: String,
    /// The split of `EXPERIMENT.md` this manifest is (default `"eval"`).
    pub split: String,
    /// Suites, in order (default: libero_spatial; paper scale: the four evaluation suites).
    pub suites: Vec<Suite>,
    /// Episodes per category and task (default: 1 for each of the seven categories).
    pub episodes_per_task: BTreeMap<Category, usize>,
    /// Start of the seed stream (default 20261213).
    pub base_seed: u64,
    /// Seeds that must not appear (other splits'; default empty).
    pub exclude_seeds: BTreeSet<u64>,
    /// Init-state rows episodes draw from, `[start, end)` (default `[0, 25)`: the rows eval's built-in
    /// policy holds out; its demonstrations are drawn around rows 25–49, and EXPERIMENT.md keeps evaluation
    /// episodes out of everything trained). Use `[0, 50)` for a policy trained on neither. A manifest file
    /// without the field (written before it existed) drew from all 50 and reads as `[0, 50)`.
    #[serde(default = "all_init_states")]
    pub init_states: [usize; 2],
    /// Policy actions per episode (default [`PAPER_MAX_STEPS`], the paper's LIBERO-plus timeout, which leaves
    /// room for a retry after a failure); `None`: each suite's OpenVLA-OFT limit (220 for libero_spatial). A
    /// manifest file without the field (written before it existed) ran at the suite limits and reads as `None`.
    #[serde(default)]
    pub max_steps: Option<usize>,
}

/// The paper's episode timeout on LIBERO-plus (its Table 4: rescued episodes finish in ~197 steps on average,
/// baseline successes in ~255).
pub const PAPER_MAX_STEPS: usize = 600;

fn all_init_states() -> [usize; 2] {
    [0, NUM_INIT_STATES]
}

impl Default for ManifestConfig {
    /// The default manifest: libero_spatial × 10 tasks × (7 perturbed categories + nominal) × 1 = 80 episodes
    /// (160 runs for baseline + ProbeAct) at the paper's 600-step limit. libero_spatial is the suite the
    /// shipped policy is trained on; `paper_scale` covers all four evaluation suites.
    fn default() -> Self {
        Self {
            name: "default".into(),
            split: "eval".into(),
            suites: vec![Suite::Spatial],
            // Every perturbed category and the nominal one, so a report always shows the policy's nominal rate
            // beside the perturbed ones.
            episodes_per_task: Category::PERTURBED
                .iter()
                .chain([&Category::None])
                .map(|c| (*c, 1))
                .collect(),
            base_seed: 20_261_213,
            exclude_seeds: BTreeSet::new(),
            init_states: [0, 25],
            max_steps: Some(PAPER_MAX_STEPS),
        }
    }
}

impl ManifestConfig {
    /// LIBERO-plus's size: its 10,030 episodes are camera 1,599, robot 1,550, language 1,537, light 1,142,
    /// background 1,076, noise 1,601, layout 1,525 over 40 tasks; per task that is 40, 39, 38, 29, 27, 40, 38
    /// (rounded) = 251, i.e. 10,040 episodes.
    pub fn paper_scale() -> Self {
        let counts = [40, 39, 38, 29, 27, 40, 38];
        let mut episodes_per_task: BTreeMap<Category, usize> =
            Category::PERTURBED.iter().copied().zip(counts).collect();
        // Plus one nominal episode per task: the policy's unperturbed rate beside the perturbed ones.
        episodes_per_task.insert(Category::None, 1);
        Self {
            name: "paper_scale".into(),
            suites: Suite::EVAL.to_vec(),
            episodes_per_task,
            ..Self::default()
        }
    }
}

/// A task of the manifest's inputs.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TaskRef {
    /// The suite.
    pub suite: Suite,
    /// The task name (BDDL stem).
    pub name: String,
}

/// Everything a manifest draws from besides the config, normally read from the installed data.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ManifestInputs {
    /// Tasks, in benchmark order.
    pub tasks: Vec<TaskRef>,
    /// Paraphrased instruction per task.
    pub paraphrases: HashMap<TaskRef, String>,
    /// Texture files for backgrounds.
    pub textures: Vec<String>,
    /// Object assets (`family/name`) for distractors.
    pub objects: Vec<String>,
}

impl ManifestInputs {
    /// Reads the tasks of `suites`, their LIBERO-PRO paraphrases (a missing one is left out, so that
    /// [`Manifest::build`] names it), the shipped textures and objects.
    pub fn from_data(paths: &DataPaths, suites: &[Suite]) -> Result<Self> {
        let mut inputs = Self {
            textures: shipped_textures(paths)?,
            objects: shipped_objects(paths)?,
            ..Self::default()
        };
        for &suite in suites {
            for task in suite_tasks(paths, suite)? {
                let t = TaskRef {
                    suite,
                    name: task.name,
                };
                if let Ok(p) = super::language::paraphrase(paths, suite, &t.name) {
                    inputs.paraphrases.insert(t.clone(), p);
                }
                inputs.tasks.push(t);
            }
        }
        Ok(inputs)
    }
}

/// One benchmark episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    /// Position in the manifest.
    pub id: usize,
    /// The suite.
    pub suite: Suite,
    /// The task name.
    pub task: String,
    /// Init-state row, 0…49.
    pub init_state: usize,
    /// The category (equals `perturbation.category()`).
    pub category: Category,
    /// Level 1…5 (sensor noise: severity 1…10; language, background, distractor: 1).
    pub level: u8,
    /// The episode's seed (fixture placement and every random draw of the perturbation).
    pub seed: u64,
    /// The concrete perturbation (`none` for a LIBERO-plus variant, whose own files define it, or the
    /// rule-drawn substitute of its category when its assets are not installed).
    pub perturbation: Perturbation,
    /// The LIBERO-plus variant this episode runs (`crate::liberoplus`); absent in manifests of rule-drawn
    /// perturbations and in files written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub liberoplus: Option<crate::liberoplus::LiberoPlusEpisode>,
}

/// A benchmark manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The config it was built from.
    pub config: ManifestConfig,
    /// The episodes, in run order.
    pub episodes: Vec<Episode>,
}

impl Manifest {
    /// Builds the manifest; errors name the tasks a category cannot serve (no paraphrase, no textures, no
    /// objects) and a suite with no tasks in `inputs`.
    pub fn build(config: &ManifestConfig, inputs: &ManifestInputs) -> Result<Self> {
        let wants = |c: Category| config.episodes_per_task.get(&c).copied().unwrap_or(0) > 0;
        let tasks: Vec<&TaskRef> = config
            .suites
            .iter()
            .flat_map(|s| inputs.tasks.iter().filter(move |t| t.suite == *s))
            .collect();
        for s in &config.suites {
            if !tasks.iter().any(|t| t.suite == *s) {
                return Err(SimError::Config {
                    field: "manifest.suites",
                    message: format!("no tasks of {s} in the inputs"),
                });
            }
        }
        if wants(Category::Language) {
            let missing: Vec<String> = tasks
                .iter()
                .filter(|t| !inputs.paraphrases.contains_key(*t))
                .map(|t| format!("{}/{}", t.suite, t.name))
                .collect();
            if !missing.is_empty() {
                return Err(SimError::Config {
                    field: "manifest.language",
                    message: format!("no paraphrase for {}", missing.join(", ")),
                });
            }
        }
        let empty = |field, what: &str| SimError::Config {
            field,
            message: format!("no {what} to draw from"),
        };
        if wants(Category::Background) && inputs.textures.is_empty() {
            return Err(empty("manifest.background", "textures"));
        }
        if wants(Category::Layout) && inputs.objects.is_empty() {
            return Err(empty("manifest.layout", "distractor objects"));
        }
        let [lo, hi] = config.init_states;
        if lo >= hi || hi > NUM_INIT_STATES {
            return Err(SimError::Config {
                field: "manifest.init_states",
                message: format!(
                    "[{lo}, {hi}) is not a non-empty range within [0, {NUM_INIT_STATES})"
                ),
            });
        }
        let mut seeds = SeedStream::new(config);
        let mut per_category: BTreeMap<Category, usize> = BTreeMap::new();
        let mut episodes = Vec::new();
        for t in &tasks {
            for (&category, &count) in &config.episodes_per_task {
                for _ in 0..count {
                    let m = per_category.entry(category).or_insert(0);
                    let seed = seeds.next_seed();
                    let (level, perturbation) = draw(category, *m, seed, t, inputs)?;
                    *m += 1;
                    episodes.push(Episode {
                        id: episodes.len(),
                        suite: t.suite,
                        task: t.name.clone(),
                        init_state: lo + (splitmix64(seed ^ 0x1417) % (hi - lo) as u64) as usize,
                        category,
                        level,
                        seed,
                        perturbation,
                        liberoplus: None,
                    });
                }
            }
        }
        Ok(Self {
            config: config.clone(),
            episodes,
        })
    }

    /// The seeds the manifest uses (to exclude them from other splits).
    pub fn seeds(&self) -> BTreeSet<u64> {
        self.episodes.iter().map(|e| e.seed).collect()
    }
}

/// SplitMix64 counter stream skipping excluded and already used seeds.
struct SeedStream<'a> {
    next: u64,
    exclude: &'a BTreeSet<u64>,
    used: HashSet<u64>,
}

impl<'a> SeedStream<'a> {
    fn new(config: &'a ManifestConfig) -> Self {
        Self {
            next: config.base_seed,
            exclude: &config.exclude_seeds,
            used: HashSet::new(),
        }
    }

    fn next_seed(&mut self) -> u64 {
        loop {
            let s = splitmix64(self.next);
            self.next = self.next.wrapping_add(1);
            if !self.exclude.contains(&s) && self.used.insert(s) {
                return s;
            }
        }
    }
}

/// Level and concrete perturbation of the `m`-th episode of `category` (see the module docs).
fn draw(
    category: Category,
    m: usize,
    seed: u64,
    task: &TaskRef,
    inputs: &ManifestInputs,
) -> Result<(u8, Perturbation)> {
    let level = 1 + (m % 5) as u8;
    Ok(match category {
        Category::None => (1, Perturbation::None),
        Category::Camera => (
            level,
            Perturbation::Camera(CameraPerturb::sample(level, seed)?),
        ),
        Category::RobotInit => (
            level,
            Perturbation::RobotInit(RobotInitPerturb { level, seed }),
        ),
        Category::Language => {
            let instruction =
                inputs
                    .paraphrases
                    .get(task)
                    .cloned()
                    .ok_or_else(|| SimError::Config {
                        field: "manifest.language",
                        message: format!("no paraphrase for {}/{}", task.suite, task.name),
                    })?;
            (1, Perturbation::Language { instruction })
        }
        Category::Light => (
            level,
            Perturbation::Light(LightPerturb::sample(level, seed)?),
        ),
        Category::Background => (
            1,
            Perturbation::Background(BackgroundPerturb::sample(&inputs.textures, seed)?),
        ),
        Category::SensorNoise => {
            let severity = 1 + ((m / 5) % 10) as u8;
            let kind = NoiseKind::ALL[m % 5];
            (
                severity,
                Perturbation::SensorNoise(SensorNoise {
                    kind,
                    severity,
                    seed,
                }),
            )
        }
        Category::Layout if m.is_multiple_of(2) => {
            let level = 1 + ((m / 2) % 5) as u8;
            (
                level,
                Perturbation::Layout(LayoutPerturb::RegionShift { level, seed }),
            )
        }
        Category::Layout => {
            let i = (splitmix64(seed ^ 0xD157) % inputs.objects.len().max(1) as u64) as usize;
            let object = inputs
                .objects
                .get(i)
                .cloned()
                .ok_or_else(|| SimError::Config {
                    field: "manifest.layout",
                    message: "no distractor objects to draw from".into(),
                })?;
            (
                1,
                Perturbation::Layout(LayoutPerturb::Distractor { object, seed }),
            )
        }
    })
}

mod file;

#[cfg(test)]
mod tests;
