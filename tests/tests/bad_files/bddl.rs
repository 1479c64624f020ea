//! BDDL problem files: malformed text (truncated, unbalanced, unknown predicates, a missing section, bytes
//! that are not UTF-8, runaway nesting) and well-formed files whose scene cannot be built.

use super::{cuts, names, scratch};
use probeact_sim_libero::{find_task, DataPaths, Env, EnvConfig, Problem, SimError, Suite};
use std::path::{Path, PathBuf};

/// libero_spatial task 0, as installed.
fn original() -> (PathBuf, String) {
    let t = find_task(&DataPaths::from_env(), Suite::Spatial, "0").unwrap();
    let text = std::fs::read_to_string(&t.bddl_path).unwrap();
    (t.bddl_path, text)
}

/// Writes `text` to `dir/name` and parses it, which must fail; returns the error and the file.
fn parse_err(dir: &Path, name: &str, text: &[u8]) -> (SimError, PathBuf) {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let e = Problem::from_file(&path).expect_err(name);
    (e, path)
}

#[test]
fn the_original_parses() {
    let (path, _) = original();
    assert!(Problem::from_file(&path).is_ok());
}

#[test]
fn truncated_bddl_names_the_file_and_the_unclosed_paren() {
    let dir = scratch("bddl_truncated");
    let (_, text) = original();
    // Every cut removes at least the final ')'.
    let text = text.trim_end();
    let header = text.find("(:objects").unwrap();
    for cut in cuts(text.len(), header) {
        let (e, path) = parse_err(&dir, &format!("cut_{cut}.bddl"), &text.as_bytes()[..cut]);
        let found = if cut == 0 {
            "an empty file"
        } else {
            "end of file"
        };
        names(&e, &path, &[found]);
    }
}

#[test]
fn unbalanced_parens_name_the_file_and_the_position() {
    let dir = scratch("bddl_unbalanced");
    let (_, text) = original();
    let extra = format!("{text})\n");
    let (e, path) = parse_err(&dir, "extra_close.bddl", extra.as_bytes());
    let lines = text.lines().count();
    names(
        &e,
        &path,
        &[&format!(":{}:1:", lines + 1), "an opening '('"],
    );
    // One ')' missing in the middle: the :objects list swallows the next sections.
    let missing = text.replacen("plate_1 - plate\n  )", "plate_1 - plate\n", 1);
    assert_ne!(missing, text);
    let (e, path) = parse_err(&dir, "missing_close.bddl", missing.as_bytes());
    names(&e, &path, &["expected"]);
}

#[test]
fn an_unknown_predicate_is_named_with_its_position() {
    let dir = scratch("bddl_predicate");
    let (_, text) = original();
    let goal = text.find("(:goal").unwrap();
    let bad = format!(
        "{}{}",
        &text[..goal],
        text[goal..].replacen("(On ", "(Onn ", 1)
    );
    let (e, path) = parse_err(&dir, "onn.bddl", bad.as_bytes());
    let line = text[..goal].lines().count() + 1;
    names(
        &e,
        &path,
        &[&format!(":{line}:"), "a LIBERO predicate", "\"onn\""],
    );
    // In :init as well: LIBERO would skip the atom and leave the object unplaced.
    let bad = text.replacen("(On plate_1", "(Ontop plate_1", 1);
    let (e, path) = parse_err(&dir, "ontop.bddl", bad.as_bytes());
    names(&e, &path, &["\"ontop\""]);
}

#[test]
fn a_missing_objects_section_names_the_undeclared_object() {
    let dir = scratch("bddl_objects");
    let (_, text) = original();
    let (a, b) = (
        text.find("(:objects").unwrap(),
        text.find("(:obj_of_interest").unwrap(),
    );
    let bad = format!("{}{}", &text[..a], &text[b..]);
    let (e, path) = parse_err(&dir, "no_objects.bddl", bad.as_bytes());
    names(&e, &path, &["unknown instance", "akita_black_bowl_1"]);
    // No :goal at all.
    let g = text.find("(:goal").unwrap();
    let bad = format!("{}\n)\n", &text[..g]);
    let (e, path) = parse_err(&dir, "no_goal.bddl", bad.as_bytes());
    names(&e, &path, &["(:goal ...)"]);
}

#[test]
fn bytes_that_are_not_utf8_and_runaway_nesting() {
    let dir = scratch("bddl_bytes");
    let (_, text) = original();
    let mut bytes = text.clone().into_bytes();
    bytes[200] = 0xFF;
    let (e, path) = parse_err(&dir, "latin1.bddl", &bytes);
    assert!(matches!(e, SimError::Io { .. }), "{e:?}");
    names(&e, &path, &["UTF-8"]);
    let deep = format!("(define {}", "(".repeat(100_000));
    let (e, path) = parse_err(&dir, "deep.bddl", deep.as_bytes());
    names(&e, &path, &["nesting at most"]);
}

/// A LIBERO data folder whose libero_spatial task 0 is `bddl`; everything else links to the installed data.
fn data_with_task0(dir: &Path, bddl: &str) -> DataPaths {
    let real = DataPaths::from_env().root;
    let link = |from: PathBuf, to: PathBuf| std::os::unix::fs::symlink(from, to).unwrap();
    std::fs::create_dir_all(dir.join("libero/bddl_files/libero_spatial")).unwrap();
    for sub in ["benchmark", "init_files", "assets"] {
        link(real.join("libero").join(sub), dir.join("libero").join(sub));
    }
    link(real.join("robosuite"), dir.join("robosuite"));
    let t0 = find_task(&DataPaths::from_env(), Suite::Spatial, "0").unwrap();
    let spatial = real.join("libero/bddl_files/libero_spatial");
    for f in std::fs::read_dir(&spatial).unwrap() {
        let name = f.unwrap().file_name();
        let to = dir.join("libero/bddl_files/libero_spatial").join(&name);
        if Path::new(&name) == t0.bddl_path.file_name().unwrap() {
            std::fs::write(&to, bddl).unwrap();
        } else {
            link(spatial.join(&name), to);
        }
    }
    DataPaths::new(dir)
}

/// Well-formed files the scene cannot be built from: the error names the BDDL file (regression: it said
/// `unknown object category "…"` or `scene composition: atom (up …)` and nothing about which file).
#[test]
fn regression_scene_errors_name_the_bddl_file() {
    let (_, text) = original();
    let cases = [
        (
            "category",
            text.replacen("- akita_black_bowl\n", "- flarp_bowl\n", 1),
            vec!["flarp_bowl", "unknown object category"],
        ),
        (
            "up",
            text.replacen(
                "(And (On akita_black_bowl_1 plate_1))",
                "(And (Up akita_black_bowl_1))",
                1,
            ),
            vec!["(up akita_black_bowl_1)"],
        ),
    ];
    for (name, bddl, words) in cases {
        assert_ne!(bddl, text, "{name}");
        let dir = scratch(&format!("bddl_scene_{name}"));
        let paths = data_with_task0(&dir, &bddl);
        let bddl_path = find_task(&paths, Suite::Spatial, "0").unwrap().bddl_path;
        let e = Env::new(&paths, Suite::Spatial, "0", EnvConfig::default())
            .err()
            .expect(name);
        assert!(matches!(e, SimError::InBddl { .. }), "{name}: {e:?}");
        names(&e, &bddl_path, &words);
    }
}
