//! `eval` on LIBERO-plus's own variants (issue 18): which environment each episode of a `manifest
//! --liberoplus` runs in, and what its record says about it.
//!
//! - An exact variant, or one whose files are all installed but whose randomness is drawn here (sensor noise
//!   of the random kinds): [`Env::liberoplus`], LIBERO-plus's rules (BDDL, init file row
//!   [`probeact_sim_libero::env::INIT_ROW`], camera recipe, `MountedPandaK` reset, noise).
//! - A variant whose assets no registry ships (light scenes, table textures, new objects): the manifest's
//!   rule-drawn substitute through [`Env::with_perturbation`] on the base task, with the variant's instruction.
//!
//! Every record carries a [`LiberoPlusRecord`]: the variant, `exact`, whether a substitute ran, the instruction
//! form, and the report row (exact episodes in their category's row, the others in rows of their own). The
//! instruction form is in the fingerprint's protocol, so a run is not resumed with the other form.

use std::collections::BTreeMap;
use std::path::Path;

use probeact_sim_libero::env::Instruction;
use probeact_sim_libero::liberoplus::{
    problem_scenes, read_task_map, task_map_path, variant_named, Variant,
};
use probeact_sim_libero::perturb::{Episode, Manifest, Perturbation};
use probeact_sim_libero::{DataPaths, Env, EnvConfig};

use super::record::LiberoPlusRecord;
use super::ResultsHeader;
use crate::error::EvalError;

/// The LIBERO-plus episodes of a manifest, resolved against the installed data.
#[derive(Debug, Clone, Default)]
pub struct LiberoPlusRuns {
    /// Manifest id → its variant.
    variants: BTreeMap<usize, Variant>,
    /// The instruction form.
    instruction: Instruction,
}

impl LiberoPlusRuns {
    /// Resolves every LIBERO-plus episode of `manifest` (read from `path`): its variant must be in the
    /// installed task map with its files, and the manifest's `exact` must still be true of the installed data
    /// (assets installed since the manifest was built would otherwise run an episode other than it says).
    pub fn resolve(manifest: &Manifest, path: &Path, suffixed: bool) -> Result<Self, EvalError> {
        let instruction = if suffixed {
            Instruction::Suffixed
        } else {
            Instruction::Clean
        };
        let mut out = Self {
            variants: BTreeMap::new(),
            instruction,
        };
        let episodes: Vec<&Episode> = manifest
            .episodes
            .iter()
            .filter(|e| e.liberoplus.is_some())
            .collect();
        if episodes.is_empty() {
            return Ok(out);
        }
        let paths = DataPaths::from_env();
        let map = read_task_map(&task_map_path(&paths))?;
        let scenes = problem_scenes(&paths)?;
        for e in episodes {
            let Some(lp) = &e.liberoplus else { continue };
            let bad = |reason: String| EvalError::Config {
                field: "--manifest".into(),
                reason: format!(
                    "{}: episode {} ({}): {reason}",
                    path.display(),
                    e.id,
                    lp.variant
                ),
            };
            let v = variant_named(&paths, e.suite, &lp.variant, &map, &scenes)
                .map_err(|err| bad(err.to_string()))?;
            if v.exact() != lp.exact {
                return Err(bad(format!(
                    "the manifest says exact {} but the installed data make it {} ({:?}); rebuild the manifest",
                    lp.exact,
                    v.exact(),
                    v.missing.iter().chain(&v.unfaithful).collect::<Vec<_>>()
                )));
            }
            if v.needs_substitute() == (e.perturbation == Perturbation::None) {
                return Err(bad(if v.needs_substitute() {
                    format!(
                        "its assets are missing ({}) but the manifest gives no substitute",
                        v.missing.join(", ")
                    )
                } else {
                    "it runs from its own files, yet the manifest gives a substitute".into()
                }));
            }
            out.variants.insert(e.id, v);
        }
        Ok(out)
    }

    /// Whether the manifest has LIBERO-plus episodes.
    pub fn is_empty(&self) -> bool {
        self.variants.is_empty()
    }

    /// The header with the instruction form in its fingerprint's protocol (unchanged without LIBERO-plus
    /// episodes, so other runs' fingerprints stay as they were).
    pub fn stamp(&self, mut header: ResultsHeader) -> ResultsHeader {
        if !self.is_empty() {
            header.fingerprint.protocol.liberoplus_instruction = Some(self.instruction);
        }
        header
    }

    /// The environment of episode `ep`, when it is a LIBERO-plus variant (`None`: run it as any episode).
    pub fn env(&self, paths: &DataPaths, ep: &Episode) -> Result<Option<Env>, EvalError> {
        let Some(v) = self.variants.get(&ep.id) else {
            return Ok(None);
        };
        if !v.needs_substitute() {
            let env = Env::liberoplus(paths, v, EnvConfig::default(), self.instruction, ep.seed)?;
            return Ok(Some(env));
        }
        let mut env = Env::with_perturbation(
            paths,
            ep.suite,
            &ep.task,
            EnvConfig::default(),
            &ep.perturbation,
        )?;
        let text = match self.instruction {
            Instruction::Clean => env.task.language.clone(),
            Instruction::Suffixed => v
                .filename_instruction()
                .unwrap_or_else(|| env.task.language.clone()),
        };
        env.set_liberoplus_instruction(&v.name, text);
        Ok(Some(env))
    }

    /// The record's LIBERO-plus part for episode `ep` (`None` for other episodes).
    pub fn record(&self, ep: &Episode) -> Option<LiberoPlusRecord> {
        let lp = ep.liberoplus.as_ref()?;
        let substitute = self.variants.get(&ep.id)?.needs_substitute();
        Some(LiberoPlusRecord::new(
            lp,
            &crate::cli::eval_cmd::category_name(ep.category),
            substitute,
            self.instruction,
        ))
    }
}
