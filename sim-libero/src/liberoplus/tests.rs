#![allow(clippy::unwrap_used)]
use super::*;

fn installed() -> Option<DataPaths> {
    let paths = DataPaths::from_env();
    if task_map_path(&paths).is_file() {
        Some(paths)
    } else {
        eprintln!(
            "skipped: LIBERO-plus not installed at {} (./setup.sh liberoplus)",
            paths.liberoplus().display()
        );
        None
    }
}

const B: &str =
    "pick_up_the_black_bowl_between_the_plate_and_the_ramekin_and_place_it_on_the_plate";

#[test]
fn task_map_parses_and_errors_name_the_line() {
    let m = task_map::parse_task_map(
        "# c\nlibero_task_map = {\n  \"a\": [\n    \"x\",\n    'y',\n  ],\n  \"b\": [],\n}\n",
    )
    .unwrap();
    assert_eq!(m["a"], ["x", "y"]);
    assert!(m["b"].is_empty());
    let (line, msg) =
        task_map::parse_task_map("libero_task_map = {\n \"a\": [\n \"x\"\n \"y\"]}").unwrap_err();
    assert_eq!(line, 4, "{msg}");
    let (line, _) = task_map::parse_task_map("libero_task_map = {\n \"a\": [x]}").unwrap_err();
    assert_eq!(line, 2);
    assert!(task_map::parse_task_map("libero_task_map = {\"a\": []} extra").is_err());
}

#[test]
fn names_parse_into_category_parameters_and_level() {
    let p = |s: &str| parse_name(&format!("{B}{s}")).unwrap();
    let cam = p("_view_350_15_100_0_0_initstate_0");
    assert_eq!(cam.base, B);
    assert_eq!(cam.params.category(), Category::Camera);
    assert_eq!(cam.params.level(), 1); // 10°/75° · 5 = 0.67 → 1; elevation 15°/75° · 5 = 1
    assert_eq!(p("_view_75_0_100_0_0_initstate_0").params.level(), 5);
    assert_eq!(p("_view_0_0_200_0_0_initstate_0").params.level(), 5);
    assert_eq!(p("_view_0_0_100_4_356_initstate_0").params.level(), 2);
    let robot = p("_view_0_0_100_0_0_initstate_213");
    assert_eq!(robot.params.category(), Category::RobotInit);
    assert_eq!(robot.params.level(), 3);
    let noise = p("_view_0_0_100_0_0_initstate_0_noise_27");
    assert_eq!(noise.params.category(), Category::SensorNoise);
    assert_eq!(noise.params.level(), 4); // zoom blur severity 7
    let lang = p("_language_12_view_0_0_100_0_0_initstate_0");
    assert_eq!(
        lang.params,
        Params::Language {
            k: 12,
            view: View {
                azimuth: 0,
                elevation: 0,
                scale_pct: 100,
                rot_z: 0,
                rot_y: 0,
                robot_init: 0
            }
        }
    );
    assert_eq!(p("_light_7").params, Params::Light { k: 7 });
    assert_eq!(p("_table_7").params.category(), Category::Background);
    assert_eq!(p("_tb_7").params, Params::TableWall { k: 7 });
    assert_eq!(p("_add_3").params.category(), Category::Layout);
    let shift = p("_level4_sample2");
    assert_eq!(
        shift.params,
        Params::Shift {
            level: 4,
            sample: 2
        }
    );
    assert_eq!(shift.params.level(), 4);
    // a base name containing `_table_` itself
    let t =
        parse_name("pick_up_the_black_bowl_from_table_center_and_place_it_on_the_plate_table_3")
            .unwrap();
    assert_eq!(
        t.base,
        "pick_up_the_black_bowl_from_table_center_and_place_it_on_the_plate"
    );
    assert_eq!(signed_degrees(350), -10);
    for bad in [
        B.to_string(),
        format!("{B}_view_0_0_100_0_0_initstate_0"),
        format!("{B}_view_10_0_100_0_0_initstate_5"),
        format!("{B}_view_10_0_100_0_initstate_0"),
        format!("{B}_light_x"),
        format!("{B}_level9_sample1"),
        format!("{B}_foo_3"),
        "_add_3".to_string(),
    ] {
        let e = parse_name(&bad).unwrap_err();
        assert!(e.contains(&bad), "{e}");
    }
}

#[test]
fn torch_init_files_read_like_python() {
    let Some(paths) = installed() else { return };
    let root = paths.liberoplus().join("init_files");
    // Expected values decoded in python3 with zipfile + pickle (struct-unpacked raw f8 data).
    let s = load_init_file(&root.join(format!("libero_spatial/{B}.pruned_init"))).unwrap();
    assert_eq!((s.len(), s.width), (50, 92));
    let r0 = s.row(0).unwrap();
    assert_eq!(
        &r0[1..4],
        &[
            -0.00013845394136945786,
            -0.17673447526998573,
            -0.0365575974683561
        ]
    );
    assert_eq!(s.row(1).unwrap()[2], -0.15419302527457143);
    let sum: f64 = (0..s.len()).flat_map(|i| s.row(i).unwrap().to_vec()).sum();
    assert!((sum - 648.5601549859641).abs() < 1e-9, "{sum}");
    let t =
        load_init_file(&root.join(
            "libero_10/KITCHEN_SCENE3_turn_on_the_stove_and_put_the_moka_pot_on_it.pruned_init",
        ))
        .unwrap();
    assert_eq!((t.len(), t.width), (50, 47));
    assert_eq!(t.row(0).unwrap()[1], 0.030092549582710855);
    // one state, saved 1-D, read as one row (get_task_init_states' reshape(1, -1))
    let n = load_init_file(&root.join(
        "libero_newobj/libero_spatial/pick_up_the_black_bowl_on_the_stove_and_place_it_on_the_plate_add_3.pruned_init",
    ))
    .unwrap();
    assert_eq!((n.len(), n.width), (1, 105));
    assert_eq!(&n.row(0).unwrap()[1..4], &[0.0, -0.161037389, 0.0]);
    let sum: f64 = n.row(0).unwrap().iter().sum();
    assert!((sum - 15.059668727353163).abs() < 1e-12, "{sum}");
    // not a torch archive
    let bddl = paths
        .liberoplus()
        .join(format!("bddl_files/libero_spatial/{B}.bddl"));
    assert!(load_init_file(&bddl).is_err());
}

#[test]
fn robot_init_qpos_is_mounted_panda_k() {
    let Some(paths) = installed() else { return };
    let q = robot_init_qpos(&paths, 1).unwrap();
    assert_eq!(
        q,
        [
            0.02097405,
            -0.16687568,
            0.02734903,
            -2.38028663,
            -0.00988726,
            2.21686563,
            0.85208136
        ]
    );
    assert!(robot_init_qpos(&paths, 501).is_err());
}

/// Every one of the 10,030 names parses, its files exist, and the counts are LIBERO-plus's.
#[test]
fn all_variants_of_the_installed_data() {
    let Some(paths) = installed() else { return };
    let map = read_task_map(&task_map_path(&paths)).unwrap();
    let scenes = problem_scenes(&paths).unwrap();
    let mut total = 0;
    for (suite, count) in [
        (Suite::Spatial, 2402),
        (Suite::Object, 2518),
        (Suite::Goal, 2591),
        (Suite::Ten, 2519),
    ] {
        let v = variants_of(&paths, suite, &map, &scenes).unwrap();
        assert_eq!(v.len(), count, "{suite}");
        // Regression: libero_goal's `<task>_moved_levelK_sampleN` parsed to a base `<task>_moved`, no LIBERO
        // task, so eval refused any manifest holding one. Every base is a task of the suite.
        let tasks: Vec<String> = crate::suite::suite_tasks(&paths, suite)
            .unwrap()
            .into_iter()
            .map(|t| t.name)
            .collect();
        for x in &v {
            assert!(
                tasks.contains(&x.parsed.base),
                "{}: base {}",
                x.name,
                x.parsed.base
            );
        }
        total += v.len();
        let mut per: BTreeMap<Category, (usize, usize)> = BTreeMap::new();
        for x in &v {
            let e = per.entry(x.category).or_default();
            e.0 += 1;
            e.1 += usize::from(x.exact());
            assert!((1..=5).contains(&x.level));
            if !x.needs_substitute() {
                // What runs from its own files has a BDDL of a problem class this crate composes.
                crate::bddl::Problem::from_file(&x.bddl)
                    .unwrap_or_else(|err| panic!("{}: {err}", x.name));
            }
            if x.category == Category::Light {
                assert!(!x.exact(), "{} has its light scene installed?", x.name);
            }
            if matches!(
                x.category,
                Category::Camera | Category::RobotInit | Category::SensorNoise | Category::Language
            ) {
                // Their files are all in the wheel; only the random noise kinds are not LIBERO-plus's own.
                assert!(!x.needs_substitute(), "{}", x.name);
                let noise = match x.parsed.params {
                    Params::View { noise, .. } => noise,
                    _ => 0,
                };
                assert_eq!(x.exact(), unfaithful_noise(noise).is_none(), "{}", x.name);
            }
        }
        eprintln!("{suite}: (variants, exact) per category {per:?}");
        let mut missing: BTreeMap<&str, usize> = BTreeMap::new();
        for m in v.iter().flat_map(|x| &x.missing) {
            *missing
                .entry(m.split(' ').next().unwrap_or(""))
                .or_default() += 1;
        }
        eprintln!(
            "{suite}: missing kinds {missing:?}; e.g. {:?}",
            v.iter()
                .find(|x| matches!(x.parsed.params, Params::Add { .. }))
                .map(|x| &x.missing)
        );
        assert_eq!(per.len(), 7, "{suite}: all seven categories");
    }
    assert_eq!(total, 10_030);
    let spatial = variants_of(&paths, Suite::Spatial, &map, &scenes).unwrap();
    let count = |c| spatial.iter().filter(|v| v.category == c).count();
    // the libero_spatial counts: view 726 = camera + robot init, language 390, noise 351, light 292,
    // add 208 + level 177 = layout, table 140 + tb 118 = background
    assert_eq!(count(Category::Camera) + count(Category::RobotInit), 726);
    assert_eq!(count(Category::Language), 390);
    assert_eq!(count(Category::SensorNoise), 351);
    assert_eq!(count(Category::Light), 292);
    assert_eq!(count(Category::Layout), 208 + 177);
    assert_eq!(count(Category::Background), 140 + 118);
}

#[test]
fn manifest_lists_samples_and_reads_back() {
    let Some(paths) = installed() else { return };
    let all = build_manifest(&paths, &[Suite::Spatial], &[], None, 7).unwrap();
    assert_eq!(all.episodes.len(), 2402);
    let dir = std::env::temp_dir().join(format!("liberoplus-manifest-{}", std::process::id()));
    let file = dir.join("m.json");
    all.write_json(&file).unwrap();
    assert_eq!(crate::perturb::Manifest::read_json(&file).unwrap(), all);
    let s = Sample { n: 240, seed: 3 };
    let a = build_manifest(&paths, &[Suite::Spatial], &[], Some(s), 7).unwrap();
    let b = build_manifest(&paths, &[Suite::Spatial], &[], Some(s), 7).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.episodes.len(), 240);
    let c = build_manifest(
        &paths,
        &[Suite::Spatial],
        &[],
        Some(Sample { n: 240, seed: 4 }),
        7,
    )
    .unwrap();
    assert_ne!(a, c);
    // stratified: each (category, level) within one of its proportional share
    let mut full: BTreeMap<(Category, u8), usize> = BTreeMap::new();
    for e in &all.episodes {
        *full.entry((e.category, e.level)).or_default() += 1;
    }
    let mut got: BTreeMap<(Category, u8), usize> = BTreeMap::new();
    for e in &a.episodes {
        *got.entry((e.category, e.level)).or_default() += 1;
    }
    for (k, n) in &full {
        let share = 240.0 * *n as f64 / 2402.0;
        let g = got.get(k).copied().unwrap_or(0) as f64;
        assert!((g - share).abs() < 1.0 + 1e-9, "{k:?}: {g} vs {share}");
    }
    // interleaved: every prefix holds each stratum within 1.5 of its share of the prefix (a run cut short, or
    // P shards `id % P` that progress together, which cover a prefix, is still stratified)
    let share_of = |eps: &[&crate::perturb::Episode]| {
        let mut got: BTreeMap<(Category, u8), f64> = BTreeMap::new();
        for e in eps {
            *got.entry((e.category, e.level)).or_default() += 1.0;
        }
        got
    };
    for m in (10..=240).step_by(10) {
        let prefix: Vec<&crate::perturb::Episode> = a.episodes.iter().take(m).collect();
        let got = share_of(&prefix);
        for (k, n) in &full {
            let share = m as f64 * 240.0 * *n as f64 / 2402.0 / 240.0;
            let g = got.get(k).copied().unwrap_or(0.0);
            assert!((g - share).abs() < 1.5, "prefix {m}, {k:?}: {g} vs {share}");
        }
    }
    let cams = build_manifest(&paths, &[Suite::Spatial], &[Category::Camera], None, 7).unwrap();
    assert!(cams
        .episodes
        .iter()
        .all(|e| e.category == Category::Camera && e.liberoplus.as_ref().unwrap().exact));
    // a tampered level is refused
    let mut bad = cams.clone();
    bad.episodes[0].level = if bad.episodes[0].level == 1 { 2 } else { 1 };
    bad.write_json(&file).unwrap();
    let e = crate::perturb::Manifest::read_json(&file)
        .unwrap_err()
        .to_string();
    assert!(e.contains("level"), "{e}");
    // a LIBERO-plus episode carries no rule-drawn perturbation
    let mut bad = cams.clone();
    bad.episodes[0].perturbation = crate::perturb::Perturbation::Language {
        instruction: "x".into(),
    };
    bad.write_json(&file).unwrap();
    let e = crate::perturb::Manifest::read_json(&file)
        .unwrap_err()
        .to_string();
    assert!(e.contains("must be none"), "{e}");
    // a variant whose name is not the episode's task
    let mut bad = cams.clone();
    bad.episodes[0].task = "open_the_top_drawer_of_the_cabinet".into();
    bad.write_json(&file).unwrap();
    let e = crate::perturb::Manifest::read_json(&file)
        .unwrap_err()
        .to_string();
    assert!(e.contains("perturbs"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

use std::collections::BTreeMap;
