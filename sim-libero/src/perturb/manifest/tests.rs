#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;
use std::path::Path;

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
    // 10 tasks × (7 perturbed categories + nominal), at the paper's 600 steps.
    assert_eq!(d.episodes.len(), 80);
    assert_eq!(d.config.max_steps, Some(PAPER_MAX_STEPS));
    assert_eq!(
        d.episodes
            .iter()
            .filter(|e| e.category == Category::None)
            .count(),
        10
    );
    let p = Manifest::build(&ManifestConfig::paper_scale(), &inputs()).unwrap();
    assert_eq!(p.episodes.len(), 10_040 + 40);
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
    assert_eq!(Manifest::build(&c, &i).unwrap().episodes.len(), 70);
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
    assert_eq!(m.episodes.len(), 80);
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

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("probeact-manifest-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The default manifest of the synthetic inputs as JSON.
fn default_json() -> serde_json::Value {
    // The seven perturbed categories only, so episode 0 is a camera one.
    let mut c = ManifestConfig::default();
    c.episodes_per_task.remove(&Category::None);
    serde_json::to_value(Manifest::build(&c, &inputs()).unwrap()).unwrap()
}

/// The index of the first episode of `v` that `pred` accepts.
fn first(v: &serde_json::Value, pred: impl Fn(&serde_json::Value) -> bool) -> usize {
    v["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .position(pred)
        .unwrap()
}

fn write_value(dir: &Path, name: &str, v: &serde_json::Value) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string_pretty(v).unwrap()).unwrap();
    p
}

/// A change to a manifest's JSON at an episode index.
type Edit = fn(&mut serde_json::Value, usize);

/// Regression: unknown fields were accepted anywhere in a manifest (a misspelt `base_sed`, a stray
/// `levle`), so the file ran something other than what its author wrote. Each is now refused with the file
/// and the field named.
#[test]
fn regression_manifest_refuses_unknown_fields() {
    let dir = scratch("unknown");
    let good = default_json();
    let camera = first(&good, |e| e["category"] == "camera");
    let edits: [(&str, Edit); 5] = [
        ("comment", |v, _| v["comment"] = "x".into()),
        ("base_sed", |v, _| v["config"]["base_sed"] = 7.into()),
        ("levle", |v, i| v["episodes"][i]["levle"] = 2.into()),
        ("azimuth", |v, i| {
            v["episodes"][i]["perturbation"]["azimuth"] = 3.0.into();
        }),
        // serde lets the unit variant of an internally tagged enum ignore fields; `Perturbation` does not.
        ("level", |v, i| {
            v["episodes"][i]["category"] = "none".into();
            v["episodes"][i]["level"] = 1.into();
            v["episodes"][i]["perturbation"] = serde_json::json!({"category": "none", "level": 2});
        }),
    ];
    for (field, edit) in edits {
        let mut v = good.clone();
        edit(&mut v, camera);
        let p = write_value(&dir, &format!("{field}.json"), &v);
        let e = Manifest::read_json(&p).unwrap_err().to_string();
        assert!(
            e.contains(&p.display().to_string()) && e.contains(&format!("unknown field `{field}`")),
            "{e}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Regression: `level: 200` (or a level the category never draws, or one that disagrees with the
/// perturbation's own) was accepted and went into every record. `read_json` names the file, the episode and
/// the field.
#[test]
fn regression_manifest_refuses_levels_the_category_does_not_draw() {
    let dir = scratch("levels");
    let good = default_json();
    let at = |c: &str| first(&good, |e| e["category"] == c);
    let distractor = first(&good, |e| e["perturbation"]["kind"] == "distractor");
    let cases: Vec<(usize, &str, serde_json::Value, &str)> = vec![
        (at("camera"), "level", 200.into(), "200 is not in 1..=5"),
        (at("light"), "level", 0.into(), "0 is not in 1..=5"),
        (at("language"), "level", 2.into(), "2 is not in 1..=1"),
        (at("background"), "level", 3.into(), "3 is not in 1..=1"),
        (distractor, "level", 2.into(), "2 is not in 1..=1"),
        (
            at("sensor_noise"),
            "level",
            11.into(),
            "11 is not in 1..=10",
        ),
        // In range, but not the perturbation's own level or severity.
        (
            at("robot_init"),
            "level",
            4.into(),
            "the perturbation's level is 1",
        ),
        (
            at("sensor_noise"),
            "level",
            2.into(),
            "the perturbation's severity is 1",
        ),
    ];
    for (i, field, value, says) in cases {
        let mut v = good.clone();
        v["episodes"][i][field] = value;
        let p = write_value(&dir, &format!("level-{i}.json"), &v);
        let e = Manifest::read_json(&p).unwrap_err();
        match &e {
            SimError::ManifestEpisode {
                path,
                id,
                entry,
                field: f,
                message,
                ..
            } => {
                assert_eq!((path, *id, *entry, f.as_str()), (&p, i, i, "level"), "{e}");
                assert!(message.contains(says), "{e}");
            }
            other => panic!("expected ManifestEpisode, got {other}"),
        }
        let text = e.to_string();
        assert!(
            text.contains(&format!("episode {i}")) && text.contains("field level"),
            "{text}"
        );
    }
    // The top of each range reads: severity 10 with its perturbation, a robot-init level 5 with its own.
    let mut v = good.clone();
    let n = at("sensor_noise");
    v["episodes"][n]["level"] = 10.into();
    v["episodes"][n]["perturbation"]["severity"] = 10.into();
    let r = at("robot_init");
    v["episodes"][r]["level"] = 5.into();
    v["episodes"][r]["perturbation"]["level"] = 5.into();
    let p = write_value(&dir, "top.json", &v);
    let m = Manifest::read_json(&p).unwrap();
    assert_eq!((m.episodes[n].level, m.episodes[r].level), (10, 5));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Ids, seeds, init states and the config's init-state range: each bad value names the episode and field.
/// A subset of a manifest keeps its ids, in any order: ids need only be unique.
#[test]
fn read_json_names_the_episode_and_field_of_bad_ids_seeds_and_init_states_and_takes_subsets() {
    let dir = scratch("fields");
    let good = default_json();
    let robot = first(&good, |e| e["category"] == "robot_init");
    let mut v = good.clone();
    v["episodes"][4]["id"] = 3.into();
    // (manifest, the bad episode's id, its entry, field, what the message says)
    let cases: Vec<(serde_json::Value, usize, usize, &str, &str)> = vec![
        (v, 3, 4, "id", "3 repeated (entry 3 has it too)"),
        (
            {
                let mut v = good.clone();
                v["episodes"][5]["seed"] = v["episodes"][2]["seed"].clone();
                v
            },
            5,
            5,
            "seed",
            "repeated (episode 2 has it too)",
        ),
        (
            {
                let mut v = good.clone();
                v["config"]["exclude_seeds"] = vec![v["episodes"][6]["seed"].clone()].into();
                v
            },
            6,
            6,
            "seed",
            "exclude_seeds",
        ),
        (
            {
                let mut v = good.clone();
                v["episodes"][1]["init_state"] = 30.into();
                v
            },
            1,
            1,
            "init_state",
            "init state 30 outside the manifest's init_states [0, 25)",
        ),
        (
            {
                let mut v = good.clone();
                v["episodes"][0]["category"] = "light".into();
                v
            },
            0,
            0,
            "category",
            "Light but a Camera perturbation",
        ),
        (
            {
                let mut v = good.clone();
                v["episodes"][robot]["perturbation"]["level"] = 9.into();
                v["episodes"][robot]["level"] = 9.into();
                v
            },
            robot,
            robot,
            "perturbation.robot_init.level",
            "9",
        ),
    ];
    for (k, (v, id, entry, field, says)) in cases.into_iter().enumerate() {
        let p = write_value(&dir, &format!("case-{k}.json"), &v);
        match Manifest::read_json(&p).unwrap_err() {
            SimError::ManifestEpisode {
                path,
                id: i,
                entry: n,
                field: f,
                message,
                ..
            } => {
                assert_eq!((path, i, n, f.as_str()), (p, id, entry, field), "{message}");
                assert!(message.contains(says), "{message}");
            }
            other => panic!("case {k}: expected ManifestEpisode, got {other}"),
        }
    }
    let mut v = good.clone();
    let eps = v["episodes"].as_array().unwrap().clone();
    v["episodes"] = vec![eps[9].clone(), eps[2].clone(), eps[40].clone()].into();
    let p = write_value(&dir, "subset.json", &v);
    let ids: Vec<usize> = Manifest::read_json(&p)
        .unwrap()
        .episodes
        .iter()
        .map(|e| e.id)
        .collect();
    assert_eq!(ids, [9, 2, 40]);
    let mut v = good.clone();
    v["config"]["init_states"] = serde_json::json!([20, 10]);
    let p = write_value(&dir, "range.json", &v);
    let e = Manifest::read_json(&p).unwrap_err().to_string();
    assert!(
        e.contains(&p.display().to_string()) && e.contains("config.init_states"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Regression: a manifest spelt suites as the Rust variant (`"Spatial"`); it now writes LIBERO's names,
/// and a file written before (old names, no `init_states`) still reads, to the same manifest.
#[test]
fn regression_manifest_writes_libero_suite_names_and_reads_old_ones() {
    let dir = scratch("suites");
    let m = Manifest::build(&ManifestConfig::paper_scale(), &inputs()).unwrap();
    let p = dir.join("m.json");
    m.write_json(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    for s in Suite::EVAL {
        assert!(
            text.contains(&format!("\"suite\": \"{}\"", s.name())),
            "{s}"
        );
    }
    assert!(!text.contains("\"Spatial\""));
    let old = text
        .replace("\"libero_spatial\"", "\"Spatial\"")
        .replace("\"libero_object\"", "\"Object\"")
        .replace("\"libero_goal\"", "\"Goal\"")
        .replace("\"libero_10\"", "\"Ten\"");
    std::fs::write(&p, old).unwrap();
    assert_eq!(Manifest::read_json(&p).unwrap(), m);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The manifests of the committed runs (`results/*/manifest.json`, old suite names, some without
/// `init_states`) still pass every check of `read_json`.
#[test]
fn committed_result_manifests_still_read() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../results");
    let mut read = 0;
    for entry in std::fs::read_dir(&results).unwrap() {
        let p = entry.unwrap().path().join("manifest.json");
        if p.is_file() {
            let m = Manifest::read_json(&p).unwrap();
            assert!(!m.episodes.is_empty(), "{}", p.display());
            read += 1;
        }
    }
    assert!(
        read >= 4,
        "only {read} manifests under {}",
        results.display()
    );
}

/// Regression: `write_json` wrote in place (a crash left half a file), refused a missing folder, and said
/// "cannot read" for a file it failed to write. It now writes a temporary file and renames it, creates
/// missing folders, ends with a newline, and a failure says "cannot write <path>" and leaves no
/// temporary file.
#[test]
fn regression_write_json_is_atomic_creates_folders_and_says_cannot_write() {
    let dir = scratch("write");
    let m = Manifest::build(&ManifestConfig::default(), &inputs()).unwrap();
    let p = dir.join("missing/dir/m.json");
    m.write_json(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.ends_with("}\n"), "no trailing newline");
    assert_eq!(Manifest::read_json(&p).unwrap(), m);
    // Overwriting replaces the file whole.
    let small = Manifest {
        episodes: m.episodes[..2].to_vec(),
        ..m.clone()
    };
    small.write_json(&p).unwrap();
    assert_eq!(Manifest::read_json(&p).unwrap(), small);
    let leftovers = |d: &Path| -> Vec<String> {
        std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect()
    };
    assert_eq!(leftovers(p.parent().unwrap()), Vec::<String>::new());
    // A folder where the file should go: the rename fails after the temporary file was written.
    let blocked = dir.join("blocked.json");
    std::fs::create_dir_all(blocked.join("inside")).unwrap();
    let e = m.write_json(&blocked).unwrap_err();
    assert!(matches!(e, SimError::Write { .. }), "{e:?}");
    let text = e.to_string();
    assert!(
        text.starts_with(&format!("cannot write {}", blocked.display())),
        "{text}"
    );
    assert_eq!(leftovers(&dir), Vec::<String>::new());
    // A file where a folder should go: creating the parent fails, also "cannot write".
    let under_file = p.join("m.json");
    let text = m.write_json(&under_file).unwrap_err().to_string();
    assert!(
        text.starts_with(&format!("cannot write {}", under_file.display())),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sha256_of_file_is_the_lowercase_hex_of_its_bytes() {
    let dir = scratch("sha");
    let p = dir.join("abc");
    std::fs::write(&p, b"abc").unwrap();
    assert_eq!(
        Manifest::sha256_of_file(&p).unwrap(),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    std::fs::write(&p, b"").unwrap();
    assert_eq!(
        Manifest::sha256_of_file(&p).unwrap(),
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    );
    // A written manifest: the same manifest gives the same identity, another manifest another one.
    let m = Manifest::build(&ManifestConfig::default(), &inputs()).unwrap();
    let (a, b) = (dir.join("a.json"), dir.join("b.json"));
    m.write_json(&a).unwrap();
    m.write_json(&b).unwrap();
    let sha = Manifest::sha256_of_file(&a).unwrap();
    assert_eq!(sha.len(), 64);
    assert!(sha
        .bytes()
        .all(|c| c.is_ascii_digit() || (b'a'..=b'f').contains(&c)));
    assert_eq!(sha, Manifest::sha256_of_file(&b).unwrap());
    let other = ManifestConfig {
        base_seed: 1,
        ..Default::default()
    };
    Manifest::build(&other, &inputs())
        .unwrap()
        .write_json(&b)
        .unwrap();
    assert_ne!(sha, Manifest::sha256_of_file(&b).unwrap());
    let e = Manifest::sha256_of_file(&dir.join("absent")).unwrap_err();
    assert!(matches!(e, SimError::Io { .. }), "{e:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
