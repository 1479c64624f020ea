#![allow(clippy::unwrap_used)]
use super::*;
use crate::paths::DataPaths;
use crate::suite::{suite_tasks, Suite};

const MINI: &str = "(define (problem LIBERO_Tabletop_Manipulation)
  (:domain robosuite)
  (:language Put the Bowl on the plate)
  (:regions
    (plate_region (:target main_table) (:ranges ((0.05 0.19 0.07 0.21))) (:yaw_rotation ((0 0) (1.5 2.5))))
    (top_region (:target cab_1))
  )
  (:fixtures main_table - table cab_1 - wooden_cabinet)
  (:objects b_1 b_2 - bowl p_1 - plate)
  (:obj_of_interest b_1 p_1)
  (:init (On p_1 main_table_plate_region) (Open cab_1_top_region))
  (:goal (And (On b_1 p_1) (Close cab_1_top_region)))
)";

#[test]
fn parses_a_small_problem() {
    let p = Problem::parse(MINI, "mini").unwrap();
    assert_eq!(p.class, ProblemClass::Tabletop);
    assert_eq!(p.language, "put the bowl on the plate");
    let objs: Vec<_> = p
        .objects
        .iter()
        .map(|o| (o.name.as_str(), o.category.as_str()))
        .collect();
    assert_eq!(
        objs,
        vec![("b_1", "bowl"), ("b_2", "bowl"), ("p_1", "plate")]
    );
    assert_eq!(p.placed_fixtures().count(), 1);
    let r = p.region("main_table_plate_region").unwrap();
    assert_eq!(r.ranges, vec![[0.05, 0.19, 0.07, 0.21]]);
    assert_eq!(
        r.yaw_rotation,
        [1.5, 2.5],
        "the last yaw pair wins, as in LIBERO"
    );
    assert_eq!(r.rgba, [0.0, 0.0, 1.0, 0.0]);
    assert_eq!(p.region("cab_1_top_region").unwrap().target, "cab_1");
    assert_eq!(p.goal.len(), 2);
    assert_eq!(p.goal[1].to_string(), "(close cab_1_top_region)");
    assert_eq!(p.init[1].predicate, "open");
}

#[test]
fn repeated_category_replaces_the_earlier_group() {
    let text = MINI.replace(
        "(:objects b_1 b_2 - bowl p_1 - plate)",
        "(:objects b_1 - bowl p_1 - plate b_2 - bowl)",
    );
    let p = Problem::parse(&text, "m").unwrap_err();
    // b_1 disappears (LIBERO's dict semantics), so the goal naming it is an error.
    assert!(p.to_string().contains("\"b_1\""), "{p}");
}

fn err(text: &str) -> String {
    Problem::parse(text, "bad.bddl").unwrap_err().to_string()
}

#[test]
fn malformed_files_give_positions_and_expectations() {
    let e = err(&MINI.replace("(:goal (And", "(:goal (And ("));
    assert!(e.starts_with("bad.bddl:"), "{e}");
    assert!(e.contains("expected"), "{e}");
    let e = err(&MINI.replace("(0.05 0.19 0.07 0.21)", "(0.05 0.19 0.07)"));
    assert!(
        e.starts_with("bad.bddl:5:") && e.contains("4 numbers"),
        "{e}"
    );
    let e = err(&MINI.replace("0.19 0.07", "abc 0.07"));
    assert!(e.contains("a number") && e.contains("\"abc\""), "{e}");
    let e = err(&MINI.replace("(:target main_table)", "(:target)"));
    assert!(e.contains("(:target NAME)"), "{e}");
    let e = err(&MINI.replace("LIBERO_Tabletop_Manipulation", "Some_Other_Problem"));
    assert!(e.contains("unknown problem class"), "{e}");
    let e = err(&MINI.replace("(:domain robosuite)", "(:domain igibson)"));
    assert!(e.contains("(:domain robosuite)"), "{e}");
    let e = err(&MINI.replace("(:language", "(:lang"));
    assert!(e.contains("known section"), "{e}");
    let e = err(&MINI.replace("(On b_1 p_1)", "(On b_1)"));
    assert!(e.contains("2 argument(s) for on"), "{e}");
    let e = err(&MINI.replace("(On b_1 p_1)", "(On b_1 nothing_here)"));
    assert!(e.contains("nothing_here"), "{e}");
    let e = err(&MINI.replace("- plate)", "- )"));
    assert!(e.contains("category"), "{e}");
    let e = err("(define (problem x)");
    assert!(e.contains("end of file"), "{e}");
    assert!(err("").contains("empty"));
}

/// Regression: a predicate outside LIBERO's table (a typo such as `Onn`) parsed, and surfaced only when the
/// scene was built, without the file. It is a syntax error at the predicate, listing the known ones.
#[test]
fn regression_unknown_predicate_is_a_syntax_error() {
    let e = err(&MINI.replace("(On b_1 p_1)", "(Onn b_1 p_1)"));
    assert!(
        e.starts_with("bad.bddl:12:16: expected a LIBERO predicate (on, in, "),
        "{e}"
    );
    assert!(e.ends_with("found \"onn\""), "{e}");
    let e = err(&MINI.replace("(Open cab_1_top_region)", "(Opened cab_1_top_region)"));
    assert!(e.contains("\"opened\""), "{e}");
    // LIBERO's predicates this crate cannot evaluate still parse; the scene builder names them.
    assert!(Problem::parse(&MINI.replace("(On b_1 p_1)", "(Up b_1)"), "m").is_ok());
}

#[test]
fn all_eval_suite_files_parse() {
    let paths = DataPaths::from_env();
    for suite in [
        Suite::Spatial,
        Suite::Object,
        Suite::Goal,
        Suite::Ten,
        Suite::Ninety,
    ] {
        for t in suite_tasks(&paths, suite).unwrap() {
            let p = Problem::from_file(&t.bddl_path).unwrap();
            assert!(!p.goal.is_empty(), "{}", t.name);
            assert!(!p.objects.is_empty(), "{}", t.name);
            for g in &p.goal {
                assert!(
                    ["on", "in", "open", "close", "turnon", "turnoff"]
                        .contains(&g.predicate.as_str()),
                    "{g}"
                );
            }
        }
    }
    // Spatial task 0, checked against LIBERO's parse of the same file.
    let t = &suite_tasks(&paths, Suite::Spatial).unwrap()[0];
    let p = Problem::from_file(&t.bddl_path).unwrap();
    let names: Vec<_> = p.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "akita_black_bowl_1",
            "akita_black_bowl_2",
            "cookies_1",
            "glazed_rim_porcelain_ramekin_1",
            "plate_1"
        ]
    );
    assert_eq!(
        p.region("main_table_cabinet_region").unwrap().yaw_rotation,
        [2.6613777765410678, 2.7242096296128633]
    );
    assert_eq!(p.obj_of_interest, ["akita_black_bowl_1", "plate_1"]);
}
