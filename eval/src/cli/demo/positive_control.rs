//! The demo's positive control (the chain issue): the memory-trap expert ([`MemoryTrap`]) on fixed episodes of
//! the tuning split, baseline and ProbeAct, oracle perception, the state machine's closing entry on; then what
//! happened, in words, from the records.
//!
//! The expert is a model of the paper's premise (a policy that sees the object yet drives to a memorised spot,
//! and goes for the object once the spot is barred), not a VLA: its episodes show the chain acting on the
//! failure it was built for, not what ProbeAct buys a real policy.
//!
//! [`MemoryTrap`]: crate::policy::expert::MemoryTrap

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use probeact_fsm::Event;
use probeact_sim_libero::perturb::manifest::ManifestInputs;
use probeact_sim_libero::perturb::{Manifest, ManifestConfig};
use probeact_sim_libero::{DataPaths, Suite};

use super::super::eval_cmd::{self, EvalArgs, PolicyArgs, PolicyKind};
use crate::benchmark::{jsonl, Arm, EpisodeRecord};
use crate::error::EvalError;

/// The memory trap's seed in the demo.
pub const TRAP_SEED: u64 = 1;
/// The tuning split's seed stream (`probeact manifest --split tuning --init-states 25,50 --per-category 2
/// --nominal 2 --base-seed 20261220`, the chain issue's positive-control manifest).
pub const TUNING_BASE_SEED: u64 = 20_261_220;
/// The chain's config in the positive control: the defaults plus closing entry and re-arm on reopen.
pub const CHAIN_TOML: &str =
    "# The demo's positive control: the defaults plus the state machine's closing entry\n\
[fsm]\nclose_enter_radius = 0.20\nrearm_on_reopen = true\n";

/// The tuning split's manifest, as the chain issue's positive control draws it.
pub fn tuning_manifest(paths: &DataPaths) -> Result<Manifest, EvalError> {
    let mut config = ManifestConfig {
        split: "tuning".into(),
        suites: vec![Suite::Spatial],
        base_seed: TUNING_BASE_SEED,
        init_states: [25, 50],
        ..ManifestConfig::default()
    };
    for n in config.episodes_per_task.values_mut() {
        *n = 2;
    }
    let inputs = ManifestInputs::from_data(paths, &config.suites)?;
    Ok(Manifest::build(&config, &inputs)?)
}

/// The demo's episodes: the first tuning-split episodes (by id) whose *baseline* arm failed in the chain
/// issue's run n (control v3, `results/positive-control-2026-12-20/n-closing-entry-control-v3`). A positive
/// control shows what the chain does with a failure, so the baseline's failure is the criterion; the ProbeAct
/// arm's outcome was not looked at in choosing them.
pub const DEMO_IDS: [usize; 12] = [4, 5, 6, 10, 11, 16, 18, 19, 21, 24, 25, 26];

/// The first `n` of [`DEMO_IDS`] from the tuning manifest, renumbered 0, 1, 2, ….
///
/// # Errors
/// [`EvalError::Config`] naming `--positive-control` for more than [`DEMO_IDS`] holds; as
/// [`tuning_manifest`].
pub fn demo_episodes(paths: &DataPaths, n: usize) -> Result<Manifest, EvalError> {
    if n > DEMO_IDS.len() {
        return Err(EvalError::Config {
            field: "--positive-control".into(),
            reason: format!("at most {} episodes, got {n}", DEMO_IDS.len()),
        });
    }
    let mut m = tuning_manifest(paths)?;
    m.episodes = DEMO_IDS[..n]
        .iter()
        .map(|&id| {
            m.episodes
                .iter()
                .find(|e| e.id == id)
                .cloned()
                .ok_or_else(|| EvalError::Config {
                    field: "positive control".into(),
                    reason: format!("the tuning manifest has no episode {id}"),
                })
        })
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .enumerate()
        .map(|(i, mut e)| {
            e.id = i;
            e
        })
        .collect();
    Ok(m)
}

/// Runs the positive control into `out` (manifest, chain config, results) and returns its Markdown section.
pub fn run(out: &Path, n: usize, jobs: usize) -> Result<String, EvalError> {
    std::fs::create_dir_all(out).map_err(|source| EvalError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let manifest = out.join("manifest.json");
    demo_episodes(&DataPaths::from_env(), n)?.write_json(&manifest)?;
    let config = out.join("chain.toml");
    crate::output::write_atomic(&config, CHAIN_TOML.as_bytes())?;
    let results = out.join("results.jsonl");
    println!(
        "positive control: the memory-trap expert (seed {TRAP_SEED}) on {n} tuning-split episodes × \
         {{baseline, probeact}}, oracle perception, closing entry -> {}",
        out.display()
    );
    eval_cmd::run(&EvalArgs {
        manifest,
        policy: PolicyArgs {
            expert_memory_trap: Some(TRAP_SEED),
            ..PolicyArgs::new(PolicyKind::Expert)
        },
        probe: None,
        oracle: true,
        oracle_noise: None,
        no_privileged_flush: false,
        probe_layer: None,
        config: Some(config),
        arms: vec!["baseline".into(), "probeact".into()],
        jobs,
        out: results.clone(),
        skip_done: Vec::new(),
        shard: None,
        shard_count: None,
        limit: None,
        max_steps: None,
        actions_per_query: None,
        fast_render: false,
        trace: None,
        videos: None,
        videos_of: super::super::video::episodes::Keep::Failures,
        rerun: None,
        rerun_of: super::super::video::episodes::Keep::Failures,
        liberoplus_suffixed_instruction: false,
        quiet: true,
    })?;
    let records: Vec<EpisodeRecord> = jsonl::read(&results)?.records;
    let md = narrate(&records);
    println!("{md}");
    crate::output::write_atomic(&out.join("what-happened.md"), md.as_bytes())?;
    Ok(md)
}

fn kind(e: &Event) -> &'static str {
    match e {
        Event::GraspConfirmed { .. } => "grasp confirmed",
        Event::HardEmptyGrasp { .. } => "hard empty grasp (the fingers closed on nothing)",
        Event::SoftEmptyGrasp { .. } => "soft empty grasp (the hand rose, the object stayed)",
        Event::Drop { .. } => "drop",
        Event::Placed { .. } => "placed",
    }
}

fn cm(m: f64) -> String {
    format!("{:.1} cm", m * 100.0)
}

/// What happened in each pair, in words, from the records alone.
pub fn narrate(records: &[EpisodeRecord]) -> String {
    let mut md = String::from(
        "## Positive control: the chain on the failure it is built for\n\n\
         The memory-trap expert is a model of the paper's premise, not a VLA: at each pick it aims at a memorised \
         point 6–15 cm off the object (fixed in the world, drawn per episode), and goes for the object it sees \
         once it cannot make progress there. Oracle perception; the state machine's closing entry on \
         (`chain.toml`).\n\n",
    );
    let mut ids: Vec<usize> = records.iter().map(|r| r.id).collect();
    ids.sort_unstable();
    ids.dedup();
    for id in ids {
        let arm = |a: Arm| records.iter().find(|r| r.id == id && r.arm == a);
        let (Some(b), Some(p)) = (arm(Arm::Baseline), arm(Arm::Probeact)) else {
            continue;
        };
        let _ = writeln!(
            md,
            "**Episode {id}** ({}, init {}, {}):\n",
            p.task.replace('_', " "),
            p.init,
            p.category
        );
        let empty = b.attempts.iter().filter(|a| !a.lifted).count();
        let _ = writeln!(
            md,
            "- baseline: {} grasp attempt(s), {} of them closed without lifting the object; {}.",
            b.attempts.len(),
            empty,
            outcome(b)
        );
        let mut line = String::from("- ProbeAct:");
        let mut fails: Vec<[f64; 3]> = Vec::new();
        for (step, e) in &p.events {
            let _ = write!(line, " step {step}: {}", kind(e));
            if let Some(at) = e.failure_location() {
                let at = [at.x, at.y, at.z];
                let zone = p.zones.iter().find(|(c, _)| dist(c, &at) < 1e-9);
                let nearest = fails.iter().map(|f| dist(f, &at)).min_by(f64::total_cmp);
                match (zone, nearest) {
                    (Some((c, d)), near) => {
                        let _ = write!(
                            line,
                            "{}: a repeat, so a zone (r = 5 cm) at ({:.3}, {:.3}, {:.3}){} and a push-back",
                            near.map_or(String::new(), |n| format!(", {} from an earlier failure", cm(n))),
                            c[0],
                            c[1],
                            c[2],
                            d.map_or(String::new(), |d| format!(", {} from the object", cm(d)))
                        );
                    }
                    (None, Some(n)) => {
                        let _ = write!(line, ", {} from an earlier failure: a push-back", cm(n));
                    }
                    (None, None) => line.push_str(": a push-back"),
                }
                fails.push(at);
            }
            line.push(';');
        }
        let i = &p.intervention;
        let _ = write!(
            line,
            " the chain changed {} of the expert's steps ({} push-back steps, {} steps through the barrier \
             filter; largest correction {:.2} action units); {}.",
            i.changed_steps,
            i.push_back_steps,
            i.filtered_steps,
            i.correction_max,
            outcome(p)
        );
        let _ = writeln!(md, "{line}");
        let verdict = match (b.success, p.success) {
            (false, true) => "rescued",
            (true, false) => "broken",
            (true, true) => "both succeed",
            (false, false) => "both fail",
        };
        let _ = writeln!(md, "- {verdict}.\n");
    }
    md
}

fn outcome(r: &EpisodeRecord) -> String {
    match (&r.error, r.success) {
        (Some(e), _) => format!("errored ({e})"),
        (None, true) => format!("success at step {}", r.steps),
        (None, false) => format!("failed at the {}-step limit", r.steps),
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Where the demo writes the positive control, under its `--out`.
pub fn out_dir(demo_out: &Path) -> PathBuf {
    demo_out.join("positive-control")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::benchmark::{EpisodeSpec, PerceptionSource};
    use nalgebra::Point3;

    fn rec(arm: Arm, success: bool) -> EpisodeRecord {
        let spec = EpisodeSpec {
            id: 0,
            init: 44,
            seed: 1,
            category: "none".into(),
            level: 1,
            split: "tuning".into(),
        };
        EpisodeRecord {
            success,
            steps: if success { 286 } else { 600 },
            ..EpisodeRecord::empty(
                &spec,
                arm,
                "libero_spatial",
                "pick_up_x",
                PerceptionSource::Oracle,
            )
        }
    }

    #[test]
    fn the_narrative_names_each_failure_the_zone_it_made_and_the_verdict() {
        let b = rec(Arm::Baseline, false);
        let mut p = rec(Arm::Probeact, true);
        let fail = |x: f64| Event::HardEmptyGrasp {
            at: Point3::new(x, 0.0, 0.9),
            target_id: 0,
            target_at: Point3::new(0.2, 0.0, 0.9),
            ee: Point3::new(x, 0.0, 0.95),
        };
        p.events = vec![(60, fail(0.0)), (110, fail(0.02))];
        p.zones = vec![([0.02, 0.0, 0.9], Some(0.18))];
        p.intervention.changed_steps = 40;
        p.intervention.push_back_steps = 12;
        p.intervention.filtered_steps = 80;
        let md = narrate(&[b, p]);
        assert!(md.contains("step 60: hard empty grasp"), "{md}");
        assert!(md.contains("step 110: hard empty grasp"), "{md}");
        assert!(
            md.contains("2.0 cm from an earlier failure: a repeat, so a zone"),
            "{md}"
        );
        assert!(md.contains("18.0 cm from the object"), "{md}");
        assert!(
            md.contains("changed 40 of the expert's steps (12 push-back steps, 80 steps through"),
            "{md}"
        );
        assert!(md.contains("failed at the 600-step limit"), "{md}");
        assert!(md.contains("- rescued."), "{md}");
    }

    #[test]
    fn demo_episodes_are_the_listed_tuning_episodes_renumbered_and_too_many_is_an_error() {
        let paths = DataPaths::from_env();
        let e = demo_episodes(&paths, DEMO_IDS.len() + 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--positive-control") && e.contains("at most 12"),
            "{e}"
        );
        let all = tuning_manifest(&paths).unwrap();
        let m = demo_episodes(&paths, 3).unwrap();
        assert_eq!(m.episodes.len(), 3);
        for (i, e) in m.episodes.iter().enumerate() {
            let src = all.episodes.iter().find(|x| x.id == DEMO_IDS[i]).unwrap();
            assert_eq!(e.id, i);
            assert_eq!(
                (e.seed, e.init_state, e.category),
                (src.seed, src.init_state, src.category)
            );
        }
    }
}
