//! Compose-time parts of a perturbation: edits of the composed MJCF before it is compiled.
//!
//! - Background: the table's and the walls' `<texture file>` point at another PNG of `assets/textures/`. Which
//!   texture is "the table" depends on the arena: `tex-table` (tabletop, kitchen), `tex-living_room_table`
//!   (living room), `tex-desk` (study); the floor arena has no table, so its floor (`texplane`) takes the table's
//!   texture. The walls are `tex-wall` everywhere.
//! - Distractor: one object asset appended as the last body of the worldbody with a free joint, so its 7 qpos
//!   and 6 dofs come after everything else and the init states (which do not know it) still fill the prefix.
//!   It is not a BDDL instance: no predicate, goal or observation mentions it.

use super::BackgroundPerturb;
use crate::bddl::ProblemClass;
use crate::catalog::{Family, ObjectClass};
use crate::compose::{mjcf, object, Scene, SceneInstance};
use crate::error::{Result, SimError};
use crate::paths::DataPaths;
use crate::xml::Element;
use std::path::Path;

/// BDDL-like instance name of the distractor (its bodies are `distractor_main`, joint `distractor_joint0`).
pub const DISTRACTOR: &str = "distractor";

/// The texture names `(table, wall)` a background perturbation replaces in `class`'s arena.
pub fn background_textures(class: ProblemClass) -> (&'static str, &'static str) {
    let table = match class {
        ProblemClass::Tabletop | ProblemClass::Kitchen => "tex-table",
        ProblemClass::LivingRoom => "tex-living_room_table",
        ProblemClass::Study => "tex-desk",
        ProblemClass::Floor => "texplane",
    };
    (table, "tex-wall")
}

/// The shipped texture file `name` (a bare file name inside `assets/textures/`), checked to exist.
fn texture_file(paths: &DataPaths, name: &str) -> Result<String> {
    if name.is_empty() || name.contains('/') || name.contains('\\') || name.starts_with('.') {
        return Err(SimError::Config {
            field: "background.texture",
            message: format!("{name:?} is not a file name inside assets/textures/"),
        });
    }
    let p = DataPaths::require(paths.libero_assets().join("textures").join(name))?;
    Ok(p.display().to_string())
}

/// Swaps the table and wall textures of the composed document `root`.
pub fn swap_background(
    root: &mut Element,
    paths: &DataPaths,
    class: ProblemClass,
    b: &BackgroundPerturb,
) -> Result<()> {
    let (table, wall) = background_textures(class);
    for (tex, file) in [(table, &b.table_texture), (wall, &b.wall_texture)] {
        let file = texture_file(paths, file)?;
        let asset = root.child_mut("asset").ok_or_else(|| SimError::Compose {
            message: "composed scene has no <asset>".into(),
        })?;
        let t = asset
            .children
            .iter_mut()
            .find(|a| a.tag == "texture" && a.get("name") == Some(tex))
            .ok_or_else(|| SimError::Compose {
                message: format!("arena has no texture {tex}"),
            })?;
        t.set("file", file);
    }
    Ok(())
}

/// The object class of a shipped asset `family/name` (see [`super::layout::shipped_objects`]).
pub fn distractor_class(paths: &DataPaths, object: &str) -> Result<ObjectClass> {
    let bad = |message: String| SimError::Config {
        field: "layout.object",
        message,
    };
    let (family, name) = object
        .split_once('/')
        .ok_or_else(|| bad(format!("{object:?} is not family/name")))?;
    let fam = match family {
        "stable_hope_objects" => Family::Hope,
        "stable_scanned_objects" => Family::Scanned,
        "turbosquid_objects" => Family::Turbosquid,
        _ => return Err(bad(format!("{family:?} is not a distractor family"))),
    };
    if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
        return Err(bad(format!("{name:?} is not an asset name")));
    }
    let xml = DataPaths::require(
        paths
            .libero_assets()
            .join(family)
            .join(name)
            .join(format!("{name}.xml")),
    )?;
    Ok(ObjectClass {
        category: name.to_string(),
        family: fam,
        xml,
        free_joint: true,
    })
}

/// Appends the distractor `object` (`family/name`) to the composed document `root`; returns its instance.
pub fn add_distractor(
    root: &mut Element,
    paths: &DataPaths,
    scene: &Scene,
    object: &str,
) -> Result<SceneInstance> {
    if scene.instance(DISTRACTOR).is_some() {
        return Err(SimError::Compose {
            message: format!("the scene already has an instance named {DISTRACTOR}"),
        });
    }
    let class = distractor_class(paths, object)?;
    let m = object::build(&class, DISTRACTOR, true, &[])?;
    let missing = |what: &str| SimError::Compose {
        message: format!("composed scene has no <{what}>"),
    };
    let assets = root.child_mut("asset").ok_or_else(|| missing("asset"))?;
    mjcf::merge_assets(&mut assets.children, m.assets);
    let wb = root
        .child_mut("worldbody")
        .ok_or_else(|| missing("worldbody"))?;
    wb.children.push(m.body);
    Ok(SceneInstance {
        name: DISTRACTOR.into(),
        category: class.category,
        root_body: format!("{DISTRACTOR}_main"),
        joints: m.joints,
        bottom_z: m.bottom_z,
    })
}

/// Parses the composed text of `scene` for editing.
pub fn parse_scene(scene: &Scene) -> Result<Element> {
    Element::parse(&scene.xml, Path::new("<composed scene>"))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn bad_names_are_config_errors() {
        let paths = DataPaths::from_env();
        for o in [
            "ketchup",
            "articulated_objects/microwave",
            "stable_hope_objects/../x",
        ] {
            assert!(
                matches!(
                    distractor_class(&paths, o),
                    Err(SimError::Config { .. } | SimError::MissingAsset { .. })
                ),
                "{o}"
            );
        }
        for t in ["../x.png", "", "a/b.png"] {
            assert!(matches!(
                texture_file(&paths, t),
                Err(SimError::Config { .. })
            ));
        }
    }
}
