//! Every distinct language variant of LIBERO-plus, parsed and checked against its own BDDL goal.
//!
//! LIBERO-plus rewrites each task's instruction in many ways people write them ("Please make sure …", "After
//! washing your hands pick up …", "thats", "not the top or bottom just the middle one"); its `_language_` files
//! keep the scene and goal of the task. Needs the BDDL files that `./setup.sh liberoplus` unpacks into
//! `.deps/liberoplus/bddl_files` (found through `PROBEACT_DEPS`, which `.cargo/config.toml` sets, else `../.deps`
//! beside this crate). Without them the test fails: a silent pass would claim an agreement nobody measured.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod support;

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use probeact_taskparse::parse;
use support::agreement::{check_with, Naming};
use support::sexpr::problem;

/// The four suites LIBERO-plus perturbs (and the paper's tables cover).
const SUITES: &[&str] = &[
    "libero_spatial",
    "libero_object",
    "libero_goal",
    "libero_10",
];

/// Tasks whose goal asks for more than any wording of their instruction says, as in `tests/libero_bddl.rs`:
/// `(file name prefix, the only disagreement excused, why)`. A variant that does say it (`turn on the stove and
/// put both moka pots on it`) is checked like any other; one that fails another way is not excused.
const EXCEPTIONS: &[(&str, &str, &str)] = &[(
    "KITCHEN_SCENE8_put_both_moka_pots_on_the_stove",
    "goal (Turnon flat_stove_1) has no matching step",
    "the goal also needs (Turnon flat_stove_1); the task's instruction never says to turn the stove on",
)];

/// Issue 20 asks for 98 % of the distinct variants, overall and in every suite. Measured on 2026-12-21 (fifth
/// pass): 497/498, 494/494, 487/495, 442/449; 1,920/1,936 (the denominator leaves out the 46 excused variants, see
/// the README). The target is met overall and in every suite (libero_10 at 98.4 %; it was 440/449, 97.996 %, after
/// the fourth pass). The test holds those floors, each rounded down to the per cent, and prints the gap: a rule
/// that loses variants fails here, one that gains them raises the floor by hand.
const TARGET: f64 = 0.98;
const FLOORS: &[(&str, f64)] = &[
    ("libero_spatial", 0.99),
    ("libero_object", 1.0),
    ("libero_goal", 0.98),
    ("libero_10", 0.98),
];
const FLOOR_ALL: f64 = 0.99;

fn bddl_root() -> PathBuf {
    let deps = std::env::var_os("PROBEACT_DEPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.deps"));
    let root = deps.join("liberoplus/bddl_files");
    assert!(
        root.is_dir(),
        "LIBERO-plus's BDDL files are not at {} — run `./setup.sh liberoplus` from the repository root first",
        root.display()
    );
    root
}

/// One distinct language variant: its instruction, its goal (as text, the dedup key) and a file that has it.
struct Variant {
    file: String,
    problem: support::sexpr::Problem,
}

/// The distinct `(instruction, goal)` pairs of a suite's `_language_` files, sorted by file name.
fn variants(suite: &str) -> (usize, Vec<Variant>) {
    let dir = bddl_root().join(suite);
    assert!(
        dir.is_dir(),
        "suite {suite} is missing at {} — run `./setup.sh liberoplus`",
        dir.display()
    );
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "bddl")
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().contains("_language_"))
        })
        .collect();
    files.sort();
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let p = problem(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let goal: Vec<String> = p.goal.iter().map(|a| a.to_string()).collect();
        if seen.insert((p.language.clone(), goal.join(" "))) {
            out.push(Variant {
                file: file.file_stem().unwrap().to_string_lossy().into_owned(),
                problem: p,
            });
        }
    }
    assert!(
        !out.is_empty(),
        "no _language_ .bddl files in {} — run `./setup.sh liberoplus`",
        dir.display()
    );
    (files.len(), out)
}

/// The first words of a disagreement, to group failures by kind in the printout.
fn kind(why: &str) -> String {
    match why.strip_prefix("parse error: ") {
        Some(e) => {
            let e = e.split_once(": ").map_or(e, |(_, rest)| rest);
            // The quoted words differ from file to file; the message around them is the kind.
            let unquoted: String = e.split('"').step_by(2).collect::<Vec<_>>().join("…");
            format!("parse error: {unquoted}")
        }
        None if why.contains("placement steps for") => "wrong number of placements".into(),
        None if why.starts_with("placements") => "placements name other things".into(),
        None => "articulation disagrees".into(),
    }
}

#[test]
fn every_liberoplus_language_variant_agrees_with_its_goal() {
    let mut rows = Vec::new();
    let mut kinds: BTreeMap<String, usize> = BTreeMap::new();
    let mut round_trip = Vec::new();
    for suite in SUITES {
        let (n_files, variants) = variants(suite);
        let (mut ok, mut named, mut parsed, mut excepted) = (0, 0, 0, 0);
        for v in &variants {
            let p = &v.problem;
            // Whatever the goal says, a plan must read back from its own Display.
            if let Ok(plan) = parse(&p.language) {
                parsed += 1;
                let back = parse(&plan.to_string());
                if back.as_ref() != Ok(&plan) {
                    round_trip.push(format!(
                        "{suite}/{}: \"{}\" → {plan:?} → \"{plan}\" → {back:?}",
                        v.file, p.language
                    ));
                }
            }
            named += usize::from(check_with(p, Naming::Named).is_ok());
            match check_with(p, Naming::Described) {
                Ok(()) => ok += 1,
                Err(why)
                    if EXCEPTIONS.iter().any(|(task, excused, _)| {
                        v.file.starts_with(task) && why.starts_with(excused)
                    }) =>
                {
                    excepted += 1
                }
                Err(why) => {
                    println!("{suite}/{}: \"{}\": {why}", v.file, p.language);
                    *kinds.entry(kind(&why)).or_default() += 1;
                }
            }
        }
        rows.push((
            *suite,
            n_files,
            variants.len() - excepted,
            excepted,
            parsed,
            ok,
            named,
        ));
    }
    println!("\nfailures by kind:");
    for (k, n) in &kinds {
        println!("  {n:4}  {k}");
    }
    println!(
        "\n| suite | `_language_` files | distinct (instruction, goal), exceptions aside | named exceptions | parsed | agree | rate | name the goal's objects |\n\
         |---|---|---|---|---|---|---|---|"
    );
    let (mut files, mut total, mut excused, mut parsed, mut agree, mut named) = (0, 0, 0, 0, 0, 0);
    let pct = |a: usize, n: usize| 100.0 * a as f64 / n as f64;
    for (suite, n_files, n, ex, read, ok, by_name) in &rows {
        println!(
            "| {suite} | {n_files} | {n} | {ex} | {read} | {ok} | {:.1} % | {by_name} ({:.1} %) |",
            pct(*ok, *n),
            pct(*by_name, *n)
        );
        files += n_files;
        excused += ex;
        parsed += read;
        total += n;
        agree += ok;
        named += by_name;
    }
    let overall = agree as f64 / total as f64;
    println!(
        "| **all four** | {files} | {total} | {excused} | {parsed} | {agree} | {:.1} % | {named} ({:.1} %) |",
        100.0 * overall,
        pct(named, total)
    );
    assert!(
        round_trip.is_empty(),
        "{} plans do not read back from their Display:\n{}",
        round_trip.len(),
        round_trip.join("\n")
    );
    println!(
        "issue 20's target, {:.0} % in every suite: {}",
        100.0 * TARGET,
        if rows.iter().all(|r| r.5 as f64 / r.2 as f64 >= TARGET) {
            "met"
        } else {
            "not met"
        }
    );
    for (suite, _, n, _, _, ok, _) in &rows {
        let rate = *ok as f64 / *n as f64;
        let floor = FLOORS
            .iter()
            .find(|(s, _)| s == suite)
            .map_or(TARGET, |f| f.1);
        assert!(
            rate >= floor,
            "{suite}: {ok}/{n} = {rate:.3} agree, below the floor {floor}"
        );
    }
    assert!(
        overall >= FLOOR_ALL,
        "all four suites: {agree}/{total} = {overall:.3} agree, below the floor {FLOOR_ALL}"
    );
}
