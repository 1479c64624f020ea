//! Text configuration: the intervention TOML (`probeact config --check FILE` and `probeact eval --config FILE`
//! both read it through `InterventionConfig::load`) and the benchmark manifest JSON.

use super::{names, scratch};
use probeact_eval::intervention::InterventionConfig;
use probeact_sim_libero::perturb::manifest::ManifestInputs;
use probeact_sim_libero::perturb::{Manifest, ManifestConfig};
use probeact_sim_libero::{DataPaths, Suite};
use std::path::Path;

fn config_err(dir: &Path, name: &str, text: &[u8]) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let e = InterventionConfig::load(&path).expect_err(name);
    names(&e, &path, &[])
}

#[test]
fn unknown_keys_name_the_file_and_the_key() {
    let dir = scratch("config_keys");
    for (name, text, key) in [
        ("section.toml", "[cfb]\nr_safe = 0.05\n", "cfb"),
        ("key.toml", "[cbf]\nr_sfae = 0.05\n", "r_sfae"),
        (
            "loop.toml",
            "[intervention]\ngate = \"phase\"\nfliter = \"qp\"\n",
            "fliter",
        ),
        ("top.toml", "gate = 0.25\n", "gate"),
    ] {
        let msg = config_err(&dir, name, text.as_bytes());
        assert!(
            msg.contains(key) && msg.contains("unknown"),
            "{name}: {msg}"
        );
    }
}

#[test]
fn out_of_range_values_name_the_file_and_the_section() {
    let dir = scratch("config_ranges");
    for (name, text, section) in [
        ("negative.toml", "[cbf]\nr_safe = -0.05\n", "cbf"),
        ("nan.toml", "[cbf]\nr_safe = nan\n", "cbf"),
        ("inf_gate.toml", "[tracker]\ngate = inf\n", "tracker"),
        ("zero_gate.toml", "[tracker]\ngate = 0.0\n", "tracker"),
        ("fsm.toml", "[fsm]\nrho_enter = -1.0\n", "fsm"),
    ] {
        let msg = config_err(&dir, name, text.as_bytes());
        assert!(msg.contains(section), "{name}: {msg}");
    }
}

#[test]
fn wrong_types_syntax_and_bytes_name_the_file() {
    let dir = scratch("config_syntax");
    let msg = config_err(&dir, "type.toml", b"[cbf]\nr_safe = \"five cm\"\n");
    assert!(msg.contains("r_safe") || msg.contains("line 2"), "{msg}");
    let msg = config_err(&dir, "enum.toml", b"[intervention]\ngate = \"sometimes\"\n");
    assert!(msg.contains("sometimes"), "{msg}");
    let msg = config_err(&dir, "syntax.toml", b"[cbf\nr_safe = 0.05\n");
    assert!(msg.contains("line 1"), "{msg}");
    let msg = config_err(&dir, "bytes.toml", b"[cbf]\nr_safe = 0.05 # \xff\n");
    assert!(msg.contains("UTF-8"), "{msg}");
    let missing = dir.join("none.toml");
    names(
        &InterventionConfig::load(&missing).unwrap_err(),
        &missing,
        &["No such file"],
    );
}

/// The default manifest (libero_spatial, 70 episodes) as JSON.
fn manifest_json() -> serde_json::Value {
    let inputs = ManifestInputs::from_data(&DataPaths::from_env(), &[Suite::Spatial]).unwrap();
    let m = Manifest::build(&ManifestConfig::default(), &inputs).unwrap();
    serde_json::to_value(&m).unwrap()
}

fn write(dir: &Path, name: &str, v: &serde_json::Value) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string_pretty(v).unwrap()).unwrap();
    p
}

#[test]
fn manifests_with_an_unknown_suite_or_bad_values_name_the_file() {
    let dir = scratch("manifest_values");
    let good = manifest_json();
    let mut v = good.clone();
    v["episodes"][3]["suite"] = "libero_fancy".into();
    let p = write(&dir, "suite.json", &v);
    names(
        &Manifest::read_json(&p).unwrap_err(),
        &p,
        &["libero_fancy", "line"],
    );
    let mut v = good.clone();
    v["episodes"][3]["init_state"] = 77.into();
    let p = write(&dir, "init.json", &v);
    names(
        &Manifest::read_json(&p).unwrap_err(),
        &p,
        &["episode 3", "init state 77"],
    );
    let mut v = good.clone();
    v["episodes"][5]["seed"] = v["episodes"][4]["seed"].clone();
    let p = write(&dir, "seed.json", &v);
    names(
        &Manifest::read_json(&p).unwrap_err(),
        &p,
        &["episode 5", "repeated"],
    );
    let text = serde_json::to_string(&good).unwrap();
    let p = dir.join("cut.json");
    std::fs::write(&p, &text[..text.len() / 2]).unwrap();
    names(&Manifest::read_json(&p).unwrap_err(), &p, &["EOF"]);
    let p = dir.join("absent.json");
    names(
        &Manifest::read_json(&p).unwrap_err(),
        &p,
        &["no such manifest file"],
    );
}

/// A task the installed data lacks: the file itself is consistent, so `read_json` takes it, and
/// `check_tasks` names the file, the episode and the task before anything runs.
#[test]
fn a_manifest_naming_a_missing_task_is_caught_before_the_run() {
    let dir = scratch("manifest_task");
    let mut v = manifest_json();
    v["episodes"][2]["task"] = "put_the_bowl_on_the_moon".into();
    let p = write(&dir, "task.json", &v);
    let m = Manifest::read_json(&p).unwrap();
    let e = m.check_tasks(&DataPaths::from_env(), &p).unwrap_err();
    names(
        &e,
        &p,
        &[
            "episode 2",
            "put_the_bowl_on_the_moon",
            "libero_spatial",
            "10 tasks",
        ],
    );
    v["episodes"][2]["task"] = "12".into();
    let p = write(&dir, "index.json", &v);
    let e = Manifest::read_json(&p)
        .unwrap()
        .check_tasks(&DataPaths::from_env(), &p)
        .unwrap_err();
    names(&e, &p, &["episode 2", "\"12\""]);
    let good = write(&dir, "good.json", &manifest_json());
    assert!(Manifest::read_json(&good)
        .unwrap()
        .check_tasks(&DataPaths::from_env(), &good)
        .is_ok());
}
