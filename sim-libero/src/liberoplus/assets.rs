//! What a variant needs besides its BDDL and init file, and whether the installed data have it: the scene XML
//! a `_light_`/`_table_`/`_tb_` variant's problem class names (`envs/problems/*.py`, `"scene_xml": …`, under
//! LIBERO's asset root), the object XMLs of an `_add_`/`_level` variant's BDDL, and the `init_qpos` of the
//! `MountedPandaK` class an `_initstate_K` variant uses (`envs/robots/mounted_panda.py`).

use crate::bddl::Problem;
use crate::error::{Result, SimError};
use crate::paths::DataPaths;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What a problem class loads: its scene XML (relative to LIBERO's asset root) and floor and wall styles.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SceneNeeds {
    /// `"scene_xml"`, if the class sets one.
    pub scene_xml: Option<String>,
    /// `"floor_style"` (a key of `envs/arenas/style.py`'s `FLOOR_STYLE`).
    pub floor_style: Option<String>,
    /// `"wall_style"` (a key of `WALL_STYLE`).
    pub wall_style: Option<String>,
}

/// The scene table: problem class (lower-case) → [`SceneNeeds`], from `envs/problems/*.py`, and the style
/// tables of `envs/arenas/style.py` (floor and wall style → texture file under `textures/`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Scenes {
    /// Per problem class.
    pub classes: HashMap<String, SceneNeeds>,
    /// `FLOOR_STYLE`.
    pub floor: HashMap<String, String>,
    /// `WALL_STYLE`.
    pub wall: HashMap<String, String>,
}

fn quoted_after<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let i = line.find(key)?;
    let rest = line[i + key.len()..]
        .trim_start()
        .strip_prefix(':')?
        .trim_start()
        .strip_prefix('"')?;
    rest.split('"').next()
}

/// Reads the scene table.
pub fn problem_scenes(paths: &DataPaths) -> Result<Scenes> {
    let dir = DataPaths::require(paths.liberoplus().join("envs").join("problems"))?;
    let mut out = Scenes::default();
    let entries = std::fs::read_dir(&dir).map_err(|source| SimError::Io {
        path: dir.clone(),
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "py"))
        .collect();
    files.sort();
    for file in files {
        let text = crate::error::read_asset(&file)?;
        let mut class: Option<String> = None;
        for line in text.lines() {
            let t = line.trim_start();
            if t.starts_with('#') {
                continue;
            }
            if let Some(rest) = t.strip_prefix("class ") {
                class = rest.split('(').next().map(|c| c.trim().to_lowercase());
                continue;
            }
            let Some(c) = &class else { continue };
            let needs = out.classes.entry(c.clone()).or_default();
            for (key, slot) in [
                ("\"scene_xml\"", &mut needs.scene_xml),
                ("\"floor_style\"", &mut needs.floor_style),
                ("\"wall_style\"", &mut needs.wall_style),
            ] {
                if slot.is_none() {
                    *slot = quoted_after(t, key).map(str::to_string);
                }
            }
        }
    }
    let style = paths
        .liberoplus()
        .join("envs")
        .join("arenas")
        .join("style.py");
    let text = crate::error::read_asset(&style)?;
    let mut table = None;
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with("FLOOR_STYLE") {
            table = Some(&mut out.floor);
        } else if t.starts_with("WALL_STYLE") {
            table = Some(&mut out.wall);
        } else if t.starts_with('}') {
            table = None;
        } else if let (Some(tab), Some(k)) = (table.as_mut(), t.strip_prefix('"')) {
            if let Some((k, rest)) = k.split_once('"') {
                if let Some(v) = quoted_after(&format!("x{rest}"), "x") {
                    tab.insert(k.to_string(), v.to_string());
                }
            }
        }
    }
    Ok(out)
}

/// The problem name of a BDDL file (`(define (problem NAME)`), lower-cased.
pub fn problem_name(bddl: &Path) -> Result<String> {
    let text = crate::error::read_asset(bddl)?;
    let rest = text
        .find("(problem ")
        .map(|i| &text[i + "(problem ".len()..])
        .ok_or_else(|| SimError::Bddl {
            file: bddl.display().to_string(),
            message: "no `(problem NAME)`".into(),
        })?;
    Ok(rest
        .split(|c: char| c == ')' || c.is_whitespace())
        .next()
        .unwrap_or("")
        .to_lowercase())
}

/// What of a scene-changing variant is missing: its scene XML, floor and wall textures (`[]` when installed).
pub fn missing_scene(paths: &DataPaths, scenes: &Scenes, bddl: &Path) -> Result<Vec<String>> {
    let problem = problem_name(bddl)?;
    let Some(needs) = scenes.classes.get(&problem) else {
        return Ok(vec![format!(
            "problem class {problem} (not in envs/problems)"
        )]);
    };
    let assets = paths.libero_assets();
    let mut missing = Vec::new();
    if let Some(xml) = &needs.scene_xml {
        if !assets.join(xml).is_file() {
            missing.push(format!("scene {xml}"));
        }
    }
    for (what, style, table) in [
        ("floor", &needs.floor_style, &scenes.floor),
        ("wall", &needs.wall_style, &scenes.wall),
    ] {
        let Some(style) = style else { continue };
        match table.get(style) {
            Some(file) if assets.join("textures").join(file).is_file() => {}
            Some(file) => missing.push(format!("texture textures/{file} ({what} style {style})")),
            None => missing.push(format!("{what} style {style} (not in style.py)")),
        }
    }
    Ok(missing)
}

/// What objects of a BDDL have no installed class or XML (`[]` when all do).
pub fn missing_objects(paths: &DataPaths, bddl: &Path) -> Result<Vec<String>> {
    let problem = Problem::from_file(bddl)?;
    let mut missing = Vec::new();
    for inst in problem.objects.iter().chain(problem.placed_fixtures()) {
        match crate::catalog::object_class(paths, &inst.category, &inst.name) {
            Ok(c) if c.xml.is_file() => {}
            _ => {
                let what = format!("object {}", inst.category);
                if !missing.contains(&what) {
                    missing.push(what);
                }
            }
        }
    }
    Ok(missing)
}

/// `MountedPandaK.init_qpos` (K ≥ 1) from `envs/robots/mounted_panda.py`: the seven joint angles, radians.
pub fn robot_init_qpos(paths: &DataPaths, k: u32) -> Result<[f64; 7]> {
    let path = paths
        .liberoplus()
        .join("envs")
        .join("robots")
        .join("mounted_panda.py");
    let text = crate::error::read_asset(&path)?;
    let bad = |message: String| SimError::TaskMap {
        path: path.clone(),
        message,
    };
    let head = format!("\nclass MountedPanda{k}(MountedPanda):");
    let at = text
        .find(&head)
        .ok_or_else(|| bad(format!("no class MountedPanda{k}")))?;
    let body = &text[at + head.len()..];
    let arr = body
        .find("np.array([")
        .map(|i| &body[i + "np.array([".len()..])
        .and_then(|s| s.split(']').next())
        .ok_or_else(|| bad(format!("MountedPanda{k}: no np.array([...])")))?;
    let v: Vec<f64> = arr
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| bad(format!("MountedPanda{k}: {e}")))?;
    v.try_into().map_err(|v: Vec<f64>| {
        bad(format!(
            "MountedPanda{k}: {} joint values, expected 7",
            v.len()
        ))
    })
}
