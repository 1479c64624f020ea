#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;

/// 10 synthetic tasks per evaluation suite, all with paraphrases.
fn inputs() -> ManifestInputs {
    let mut i = ManifestInputs {
        textures: vec!["a.png".into(), "b.png".into(), "c.png".into()],
        objects: vec![
            "stable_hope_objects/ketchup".into(),
            "turbosquid_objects/black_book".into(),
        ],
        ..Default::default()
    };
    for suite in Suite::EVAL {
        for k in 0..10 {
            let t = TaskRef {
                suite,
                name: format!("task_{k}"),
            };
            i.paraphrases.insert(t.clone(), format!("do thing {k}"));
            i.tasks.push(t);
        }
    }
    i
}

#[test]
fn default_and_paper_scale_sizes() {
    let d = Manifest::build(&ManifestConfig::default(), &inputs()).unwrap();
    assert_eq!(d.episodes.len(), 70);
    let p = Manifest::build(&ManifestConfig::paper_scale(), &inputs()).unwrap();
    assert_eq!(p.episodes.len(), 10_040);
    // Every level of the level-bearing categories and every noise kind occurs at paper scale.
    for c in [Category::Camera, Category::RobotInit, Category::Light] {
        let levels: BTreeSet<u8> = p
            .episodes
            .iter()
            .filter(|e| e.category == c)
            .map(|e| e.level)
            .collect();
        assert_eq!(levels, (1..=5).collect(), "{c:?}");
    }
    let noise: BTreeSet<(NoiseKind, u8)> = p
        .episodes
        .iter()
        .filter_map(|e| match &e.perturbation {
            Perturbation::SensorNoise(n) => Some((n.kind, n.severity)),
            _ => None,
        })
        .collect();
    assert_eq!(noise.len(), 50);
    assert!(p.seeds().len() == p.episodes.len(), "seeds repeat");
    // Every float of the paper-scale manifest survives JSON bit for bit.
    let back: Manifest = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
    assert!(back == p, "paper-scale manifest does not round-trip");
}

#[test]
fn build_is_deterministic_and_round_trips() {
    let c = ManifestConfig::default();
    let a = Manifest::build(&c, &inputs()).unwrap();
    assert_eq!(a, Manifest::build(&c, &inputs()).unwrap());
    let dir = std::env::temp_dir().join(format!("probeact-manifest-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("m.json");
    a.write_json(&path).unwrap();
    assert_eq!(Manifest::read_json(&path).unwrap(), a);
    // A tampered file is refused with the episode named.
    let text = std::fs::read_to_string(&path).unwrap();
    let tampered = text.replacen("\"init_state\": ", "\"init_state\": 9", 1);
    std::fs::write(&path, tampered).unwrap();
    let err = Manifest::read_json(&path).unwrap_err().to_string();
    assert!(err.contains("episode 0"), "{err}");
    std::fs::write(&path, "{").unwrap();
    assert!(Manifest::read_json(&path).is_err());
    let missing = Manifest::read_json(&dir.join("absent.json"))
        .unwrap_err()
        .to_string();
    assert!(
        missing.contains("absent.json") && missing.contains("no such manifest"),
        "{missing}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_paraphrases_are_named() {
    let mut i = inputs();
    i.paraphrases.remove(&TaskRef {
        suite: Suite::Spatial,
        name: "task_3".into(),
    });
    let err = Manifest::build(&ManifestConfig::default(), &i)
        .unwrap_err()
        .to_string();
    assert!(err.contains("libero_spatial/task_3"), "{err}");
    // Without the language category the same inputs are fine.
    let mut c = ManifestConfig::default();
    c.episodes_per_task.remove(&Category::Language);
    assert_eq!(Manifest::build(&c, &i).unwrap().episodes.len(), 60);
    let c = ManifestConfig {
        suites: vec![Suite::Ninety],
        ..Default::default()
    };
    assert!(Manifest::build(&c, &i).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    #[test]
    fn seeds_avoid_the_excluded_split(base in any::<u64>(), take in 1usize..200) {
        let mut c = ManifestConfig { base_seed: base, ..Default::default() };
        let first = Manifest::build(&c, &inputs()).unwrap();
        // Exclude some seeds the unconstrained build would use, plus unrelated ones.
        c.exclude_seeds = first.seeds().into_iter().take(take).chain([1, 2, 3]).collect();
        let m = Manifest::build(&c, &inputs()).unwrap();
        prop_assert_eq!(m.episodes.len(), first.episodes.len());
        prop_assert!(m.seeds().is_disjoint(&c.exclude_seeds));
        prop_assert_eq!(m.seeds().len(), m.episodes.len());
        for e in &m.episodes {
            prop_assert_eq!(e.perturbation.category(), e.category);
            prop_assert!(e.init_state < 25, "default init_states are [0, 25)");
        }
    }
}

/// With the installed data: the default manifest builds from the real tasks (every task has a paraphrase).
#[test]
fn default_manifest_from_installed_data() {
    let paths = DataPaths::from_env();
    if !paths.task_map().exists() {
        eprintln!("skipped: LIBERO data not installed");
        return;
    }
    let i = ManifestInputs::from_data(&paths, &Suite::EVAL).unwrap();
    assert_eq!(i.tasks.len(), 40);
    let m = Manifest::build(&ManifestConfig::default(), &i).unwrap();
    assert_eq!(m.episodes.len(), 70);
}

/// Init states: the default holds out the rows the built-in policy's demonstrations are drawn around; a bad
/// range is refused; a manifest file written before the field existed reads as drawing from all 50 rows.
#[test]
fn init_states_range_is_respected_validated_and_defaults_for_old_files() {
    let i = inputs();
    let c = ManifestConfig {
        init_states: [10, 12],
        ..Default::default()
    };
    let m = Manifest::build(&c, &i).unwrap();
    assert!(m.episodes.iter().all(|e| (10..12).contains(&e.init_state)));
    assert!(m.episodes.iter().any(|e| e.init_state == 10));
    assert!(m.episodes.iter().any(|e| e.init_state == 11));
    for bad in [[5, 5], [7, 3], [0, 51]] {
        let c = ManifestConfig {
            init_states: bad,
            ..Default::default()
        };
        let e = Manifest::build(&c, &i).unwrap_err().to_string();
        assert!(e.contains("init_states"), "{e}");
    }
    let mut v = serde_json::to_value(ManifestConfig::default()).unwrap();
    v.as_object_mut().unwrap().remove("init_states");
    let old: ManifestConfig = serde_json::from_value(v).unwrap();
    assert_eq!(old.init_states, [0, NUM_INIT_STATES]);
}
