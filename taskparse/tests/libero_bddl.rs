//! Every LIBERO instruction, parsed and checked against its own BDDL goal.
//!
//! Needs the BDDL files that `./setup.sh libero` unpacks into `.deps/libero/bddl_files` (found through
//! `PROBEACT_DEPS`, which `.cargo/config.toml` sets, else `../.deps` beside this crate). Without them the test
//! fails: a silent pass would claim an agreement nobody measured.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod support;

use std::collections::BTreeMap;
use std::path::PathBuf;

use probeact_taskparse::parse;
use support::agreement::check;
use support::sexpr::{problem, Problem};

/// The five LIBERO suites: every file must agree unless it is a named exception.
const CORE: &[&str] = &[
    "libero_spatial",
    "libero_object",
    "libero_goal",
    "libero_10",
    "libero_90",
];
/// LIBERO-PRO's paraphrased instructions of the same tasks: held to the same standard, reported apart.
const PARAPHRASED: &[&str] = &[
    "libero_spatial_lan",
    "libero_object_lan",
    "libero_goal_lan",
    "libero_10_lan",
];
/// The other LIBERO-PRO folders change objects, layouts or goals on purpose (`_swap`, `_object`, `_task`,
/// `_with_*`, …) while keeping the instruction, so disagreement there is often by design; their agreement is
/// reported and held above this floor, which the parser met on 2026-12-13 (regressions show up as a drop).
const VARIANT_FLOOR: f64 = 0.90;

/// Files whose goal disagrees with their own instruction: `(suite, file name without .bddl, why)`.
/// The test also fails if one of these starts to agree, so the list cannot go stale.
const EXCEPTIONS: &[(&str, &str, &str)] = &[
    (
        "libero_10",
        "KITCHEN_SCENE8_put_both_moka_pots_on_the_stove",
        "the goal also needs (Turnon flat_stove_1); the instruction never says to turn the stove on",
    ),
    (
        "libero_10_lan",
        "KITCHEN_SCENE8_put_both_moka_pots_on_the_stove",
        "paraphrase of the libero_10 task above: the same unmentioned (Turnon flat_stove_1)",
    ),
    (
        "libero_90",
        "KITCHEN_SCENE8_put_the_right_moka_pot_on_the_stove",
        "the goal also needs (Turnon flat_stove_1); the instruction never says to turn the stove on",
    ),
    (
        "libero_90",
        "STUDY_SCENE3_pick_up_the_red_mug_and_place_it_to_the_right_of_the_caddy",
        "the words say `to the right compartment of the caddy` (desk_caddy_1_right_contain_region exists); the \
         goal is the table region right of the caddy (study_table_desk_caddy_right_region), as the file name says",
    ),
    (
        "libero_90",
        "STUDY_SCENE3_pick_up_the_white_mug_and_place_it_to_the_right_of_the_caddy",
        "the words say `to the right compartment of the caddy`; the goal is study_table_desk_caddy_right_region, \
         the table region right of the caddy, as the file name says",
    ),
];

fn bddl_root() -> PathBuf {
    let deps = std::env::var_os("PROBEACT_DEPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.deps"));
    let root = deps.join("libero/bddl_files");
    assert!(
        root.is_dir(),
        "LIBERO's BDDL files are not at {} — run `./setup.sh libero` from the repository root first",
        root.display()
    );
    root
}

/// `(suite, file stem, problem)` for every `.bddl` file, sorted.
fn load() -> Vec<(String, String, Problem)> {
    let root = bddl_root();
    let mut out = Vec::new();
    let mut suites: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    suites.sort();
    for suite in suites.iter().filter(|p| p.is_dir()) {
        let mut files: Vec<_> = std::fs::read_dir(suite)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for file in files
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "bddl"))
        {
            let text = std::fs::read_to_string(file).unwrap();
            let p = problem(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            // Folder names hold dots (`libero_object_temp_x0.1`): only the file loses its extension.
            let suite = suite.file_name().unwrap().to_string_lossy().into_owned();
            out.push((
                suite,
                file.file_stem().unwrap().to_string_lossy().into_owned(),
                p,
            ));
        }
    }
    assert!(
        !out.is_empty(),
        "no .bddl files under {} — run `./setup.sh libero`",
        root.display()
    );
    out
}

#[test]
fn every_libero_instruction_agrees_with_its_goal() {
    let files = load();
    let mut table: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    let mut unexpected = Vec::new();
    let mut stale = Vec::new();
    let mut variant = (0usize, 0usize);
    for (suite, stem, p) in &files {
        let verdict = check(p);
        // Whatever the goal says, a plan must read back from its own Display.
        if let Ok(plan) = parse(&p.language) {
            assert_eq!(
                parse(&plan.to_string()).as_ref(),
                Ok(&plan),
                "{suite}/{stem}: display round trip of {plan}"
            );
        }
        let entry = table.entry(suite.clone()).or_default();
        entry.1 += 1;
        entry.0 += usize::from(verdict.is_ok());
        let strict = CORE.contains(&suite.as_str()) || PARAPHRASED.contains(&suite.as_str());
        if !strict {
            variant.1 += 1;
            variant.0 += usize::from(verdict.is_ok());
            if let Err(why) = &verdict {
                println!("variant {suite}/{stem}: \"{}\": {why}", p.language);
            }
            continue;
        }
        let excepted = EXCEPTIONS.iter().any(|(s, f, _)| s == suite && f == stem);
        match (&verdict, excepted) {
            (Err(why), false) => {
                unexpected.push(format!("{suite}/{stem}: \"{}\": {why}", p.language))
            }
            (Ok(()), true) => stale.push(format!("{suite}/{stem}")),
            _ => {}
        }
    }
    println!("| suite | agree | files | rate |\n|---|---|---|---|");
    for (suite, (ok, n)) in &table {
        println!(
            "| {suite} | {ok} | {n} | {:.1} % |",
            100.0 * *ok as f64 / *n as f64
        );
    }
    for group in [CORE, PARAPHRASED] {
        let (ok, n) = group
            .iter()
            .filter_map(|s| table.get(*s))
            .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        println!("{group:?}: {ok}/{n}");
    }
    let rate = variant.0 as f64 / variant.1.max(1) as f64;
    println!(
        "other LIBERO-PRO folders: {}/{} = {:.1} %",
        variant.0,
        variant.1,
        100.0 * rate
    );
    for s in CORE.iter().chain(PARAPHRASED) {
        assert!(
            table.contains_key(*s),
            "suite {s} is missing from the BDDL folder — run `./setup.sh libero`"
        );
    }
    assert!(
        unexpected.is_empty(),
        "{} disagreements:\n{}",
        unexpected.len(),
        unexpected.join("\n")
    );
    assert!(
        stale.is_empty(),
        "named exceptions that now agree (remove them): {stale:?}"
    );
    assert!(
        rate >= VARIANT_FLOOR,
        "variant agreement {rate:.3} fell below {VARIANT_FLOOR}"
    );
}
