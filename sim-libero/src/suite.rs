//! LIBERO's suites and their tasks in benchmark order (`libero/libero/benchmark/libero_suite_task_map.py`,
//! task order index 0, which is the identity permutation), and the evaluation protocol constants.

use crate::error::{Result, SimError};
use crate::paths::DataPaths;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// No-op actions `[0,0,0,0,0,0,-1]` sent before the policy starts (OpenVLA-OFT `run_libero_eval.py`).
pub const NUM_WAIT_ACTIONS: usize = 10;
/// Init states per task used by the protocol (rows 0..50).
pub const NUM_INIT_STATES: usize = 50;
/// The no-op wait action: zero motion, gripper open.
pub const WAIT_ACTION: [f64; 7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];

/// A LIBERO suite. Serialised as its LIBERO name ([`Suite::name`], what the command line takes); the
/// variant names that files written before that carry (`"Spatial"`, …) still read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Suite {
    /// `libero_spatial`.
    #[serde(rename = "libero_spatial", alias = "Spatial")]
    Spatial,
    /// `libero_object`.
    #[serde(rename = "libero_object", alias = "Object")]
    Object,
    /// `libero_goal`.
    #[serde(rename = "libero_goal", alias = "Goal")]
    Goal,
    /// `libero_10`.
    #[serde(rename = "libero_10", alias = "Ten")]
    Ten,
    /// `libero_90`.
    #[serde(rename = "libero_90", alias = "Ninety")]
    Ninety,
}

impl Suite {
    /// The four evaluation suites.
    pub const EVAL: [Suite; 4] = [Suite::Spatial, Suite::Object, Suite::Goal, Suite::Ten];

    /// LIBERO's folder and benchmark name.
    pub fn name(self) -> &'static str {
        match self {
            Suite::Spatial => "libero_spatial",
            Suite::Object => "libero_object",
            Suite::Goal => "libero_goal",
            Suite::Ten => "libero_10",
            Suite::Ninety => "libero_90",
        }
    }

    /// Parses `libero_spatial`, `spatial`, `10`, ... .
    pub fn from_name(name: &str) -> Result<Self> {
        let n = name.to_ascii_lowercase();
        let n = n.strip_prefix("libero_").unwrap_or(&n);
        Ok(match n {
            "spatial" => Suite::Spatial,
            "object" => Suite::Object,
            "goal" => Suite::Goal,
            "10" => Suite::Ten,
            "90" => Suite::Ninety,
            _ => {
                return Err(SimError::UnknownSuite {
                    name: name.to_string(),
                })
            }
        })
    }

    /// Episode length limit in actions, excluding the wait actions (OpenVLA-OFT).
    pub fn max_steps(self) -> usize {
        match self {
            Suite::Spatial => 220,
            Suite::Object => 280,
            Suite::Goal => 300,
            Suite::Ten => 520,
            Suite::Ninety => 400,
        }
    }
}

impl std::fmt::Display for Suite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One task of a suite.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Task {
    /// The suite.
    pub suite: Suite,
    /// Index in benchmark order.
    pub index: usize,
    /// Task name (the BDDL file stem).
    pub name: String,
    /// The benchmark's instruction, derived from the file name as LIBERO does (what policies are given).
    pub language: String,
    /// The BDDL file.
    pub bddl_path: PathBuf,
    /// The init-state file (`<name>.pruned_init.npz`).
    pub init_path: PathBuf,
}

/// The tasks of `suite`, in benchmark order, read from the installed task map.
pub fn suite_tasks(paths: &DataPaths, suite: Suite) -> Result<Vec<Task>> {
    let map_path = DataPaths::require(paths.task_map())?;
    let text = crate::error::read_asset(&map_path)?;
    let names = task_map_entry(&text, suite.name()).map_err(|message| SimError::TaskMap {
        path: map_path.clone(),
        message,
    })?;
    Ok(names
        .into_iter()
        .enumerate()
        .map(|(index, name)| Task {
            suite,
            index,
            language: language_from_name(&name),
            bddl_path: paths
                .bddl_files()
                .join(suite.name())
                .join(format!("{name}.bddl")),
            init_path: paths
                .init_files()
                .join(suite.name())
                .join(format!("{name}.pruned_init.npz")),
            name,
        })
        .collect())
}

/// A task by index (`"3"`) or by name.
pub fn find_task(paths: &DataPaths, suite: Suite, task: &str) -> Result<Task> {
    let tasks = suite_tasks(paths, suite)?;
    let count = tasks.len();
    let found = match task.parse::<usize>() {
        Ok(i) => tasks.into_iter().nth(i),
        Err(_) => {
            let stem = task.strip_suffix(".bddl").unwrap_or(task);
            tasks.into_iter().find(|t| t.name == stem)
        }
    };
    found.ok_or_else(|| SimError::UnknownTask {
        suite: suite.name().to_string(),
        task: task.to_string(),
        count,
    })
}

/// LIBERO's `grab_language_from_filename`: for `KITCHEN_SCENE3_turn_on...` drop the scene prefix.
pub fn language_from_name(name: &str) -> String {
    let starts_upper = name.chars().next().is_some_and(|c| c.is_ascii_uppercase());
    let rest = if starts_upper {
        let skip = if name.contains("SCENE10") { 8 } else { 7 };
        name.find("SCENE")
            .and_then(|i| name.get(i + skip..))
            .unwrap_or("")
    } else {
        name
    };
    rest.split('_').collect::<Vec<_>>().join(" ")
}

/// The string list under `"key": [ ... ]` in a Python dict literal.
fn task_map_entry(text: &str, key: &str) -> std::result::Result<Vec<String>, String> {
    let toks = py_tokens(text)?;
    let pos = toks
        .windows(3)
        .position(|w| {
            w[0] == Tok::Str(key.to_string()) && w[1] == Tok::Punct(':') && w[2] == Tok::Punct('[')
        })
        .ok_or_else(|| format!("no entry \"{key}\": [...]"))?;
    let mut out = Vec::new();
    for t in &toks[pos + 3..] {
        match t {
            Tok::Str(s) => out.push(s.clone()),
            Tok::Punct(',') => {}
            Tok::Punct(']') => return Ok(out),
            Tok::Punct(c) => return Err(format!("unexpected {c:?} in the list of {key}")),
        }
    }
    Err(format!("unterminated list for {key}"))
}

#[derive(Debug, PartialEq, Eq)]
enum Tok {
    Str(String),
    Punct(char),
}

fn py_tokens(text: &str) -> std::result::Result<Vec<Tok>, String> {
    let mut out = Vec::new();
    let mut it = text.chars().peekable();
    while let Some(c) = it.next() {
        match c {
            '#' => {
                for n in it.by_ref() {
                    if n == '\n' {
                        break;
                    }
                }
            }
            '"' | '\'' => {
                let mut s = String::new();
                loop {
                    match it.next() {
                        Some(n) if n == c => break,
                        Some('\\') => s.extend(it.next()),
                        Some(n) => s.push(n),
                        None => return Err("unterminated string".into()),
                    }
                }
                out.push(Tok::Str(s));
            }
            c if c.is_whitespace() => {}
            c if "{}[]:,=".contains(c) => out.push(Tok::Punct(c)),
            // identifiers (`libero_task_map`) are not needed
            _ => {}
        }
    }
    Ok(out)
}

/// Checks that `path` is an existing file ([`SimError::MissingAsset`] otherwise).
pub fn require_file(path: &Path) -> Result<()> {
    if path.is_file() {
        Ok(())
    } else {
        Err(SimError::MissingAsset {
            path: path.to_path_buf(),
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn parses_python_map() {
        let text = "m = {\n \"a\": [\"x\", 'y', # c\n ],\n \"libero_b\": [\"z\"]}";
        assert_eq!(task_map_entry(text, "a").unwrap(), vec!["x", "y"]);
        assert_eq!(task_map_entry(text, "libero_b").unwrap(), vec!["z"]);
        assert!(task_map_entry(text, "c").is_err());
    }

    #[test]
    fn language_like_libero() {
        assert_eq!(
            language_from_name("KITCHEN_SCENE3_turn_on_the_stove"),
            "turn on the stove"
        );
        assert_eq!(language_from_name("FLOOR_SCENE10_pick_the_x"), "pick the x");
        assert_eq!(
            language_from_name("LIVING_ROOM_SCENE2_put_both"),
            "put both"
        );
        assert_eq!(
            language_from_name("pick_up_the_black_bowl"),
            "pick up the black bowl"
        );
    }

    #[test]
    fn suite_names() {
        assert_eq!(Suite::from_name("libero_10").unwrap(), Suite::Ten);
        assert_eq!(Suite::from_name("spatial").unwrap(), Suite::Spatial);
        assert!(Suite::from_name("libero_11").is_err());
    }

    /// Regression: a manifest spelt suites `"Spatial"` where the command line and every record say
    /// `libero_spatial`. The serde form is now the LIBERO name, and the old spelling still reads.
    #[test]
    fn regression_suite_serialises_as_its_libero_name_and_reads_old_variant_names() {
        let all = [
            (Suite::Spatial, "Spatial"),
            (Suite::Object, "Object"),
            (Suite::Goal, "Goal"),
            (Suite::Ten, "Ten"),
            (Suite::Ninety, "Ninety"),
        ];
        for (s, old) in all {
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{}\"", s.name()));
            assert_eq!(serde_json::from_str::<Suite>(&json).unwrap(), s);
            assert_eq!(
                serde_json::from_str::<Suite>(&format!("\"{old}\"")).unwrap(),
                s
            );
            assert_eq!(Suite::from_name(s.name()).unwrap(), s);
        }
        // Only the exact spellings: the short forms `from_name` takes are for people, not files.
        for bad in ["\"spatial\"", "\"LIBERO_SPATIAL\"", "\"libero_11\""] {
            assert!(serde_json::from_str::<Suite>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn real_task_map_has_ten_tasks_per_eval_suite() {
        let paths = DataPaths::from_env();
        for s in Suite::EVAL {
            let tasks = suite_tasks(&paths, s).unwrap();
            assert_eq!(tasks.len(), 10, "{s}");
            for t in &tasks {
                require_file(&t.bddl_path).unwrap();
                require_file(&t.init_path).unwrap();
            }
        }
        assert_eq!(suite_tasks(&paths, Suite::Ninety).unwrap().len(), 90);
        let t = find_task(&paths, Suite::Spatial, "0").unwrap();
        assert_eq!(
            t.name,
            "pick_up_the_black_bowl_between_the_plate_and_the_ramekin_and_place_it_on_the_plate"
        );
        assert_eq!(find_task(&paths, Suite::Spatial, &t.name).unwrap().index, 0);
        let t = find_task(&paths, Suite::Ten, "5").unwrap();
        assert_eq!(
            t.language,
            "pick up the book and place it in the back compartment of the caddy"
        );
        assert!(matches!(
            find_task(&paths, Suite::Goal, "10"),
            Err(SimError::UnknownTask { count: 10, .. })
        ));
    }
}
