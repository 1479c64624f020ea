//! Objects layout: every BDDL region shifted (levels 1…5), or one added distractor object.
//!
//! Region shifts follow the statistics of LIBERO-plus's own shifted BDDL files (`*_levelK_sampleN.bddl` in its
//! repository, 1,840 regions per level): each region's rectangle moves rigidly (its size never changes), by
//! |Δ| with mean 1.09k cm, median 0.84k cm and maximum 3.0k cm at level k. We draw a uniform direction and
//! |Δ| = 0.03·k·u², u ~ U(0, 1) (mean 1.0k cm, median 0.75k cm, maximum 3.0k cm), independently per region.
//! (`LIBERO_NOTES.md`'s "~0.6 … 3.6 cm" is a different summary; these numbers are re-derived from the files.)
//!
//! Distractors are drawn from the object assets LIBERO ships (`stable_hope_objects`, `stable_scanned_objects`,
//! `turbosquid_objects`); placing one without collisions is the scene composer's job (see the crate README).

use super::camera::check_level;
use super::rng;
use crate::bddl::Problem;
use crate::error::{Result, SimError};
use crate::paths::DataPaths;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The asset families distractors come from (folders of `assets/`).
pub const DISTRACTOR_FAMILIES: [&str; 3] = [
    "stable_hope_objects",
    "stable_scanned_objects",
    "turbosquid_objects",
];

/// A layout perturbation.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LayoutPerturb {
    /// Every region moved rigidly in the table plane.
    RegionShift {
        /// 1…5.
        level: u8,
        /// Seed of the shifts.
        seed: u64,
    },
    /// One extra object (`family/name`, e.g. `stable_hope_objects/ketchup`) placed without collisions.
    Distractor {
        /// The object asset, `family/name`.
        object: String,
        /// Seed of its placement.
        seed: u64,
    },
}

/// The (dx, dy) shift in metres of region number `region` (BDDL `:regions` order) at `level` with `seed`;
/// each region has its own stream, so the shift does not depend on how many regions the problem has.
pub fn region_shift(level: u8, seed: u64, region: usize) -> Result<[f64; 2]> {
    let k = f64::from(check_level("layout.level", level)?);
    let mut r = rng::stream(seed, 0x1A40_0000 ^ region as u64);
    let u: f64 = r.random();
    let radius = 0.03 * k * u * u;
    let a = rng::uniform(&mut r, 0.0, std::f64::consts::TAU);
    Ok([radius * a.cos(), radius * a.sin()])
}

/// `problem` with every region rectangle moved by its [`region_shift`] (sizes, yaw ranges, goal atoms and
/// everything else unchanged). Only workspace regions carry `:ranges` in LIBERO's BDDL (regions inside objects
/// are sites), and those are exactly the ones LIBERO-plus's files move.
pub fn shift_regions(problem: &Problem, level: u8, seed: u64) -> Result<Problem> {
    let mut out = problem.clone();
    for (i, region) in out.regions.iter_mut().enumerate() {
        let [dx, dy] = region_shift(level, seed, i)?;
        for r in &mut region.ranges {
            *r = [r[0] + dx, r[1] + dy, r[2] + dx, r[3] + dy];
        }
    }
    Ok(out)
}

/// The (dx, dy) shift in metres of every instance placed by an `(On x r)` / `(In x r)` init atom: the shift of
/// region `r` when `r` is a workspace region with `:ranges` ([`region_shift`] of its index), else the shift of
/// the instance `r` names or belongs to (an object on a plate, in a drawer, on a cabinet follows it). Instances
/// with no such atom (and cycles) get no entry. This is how a shifted BDDL file moves an object whose init state
/// we cannot regenerate: rigidly with the region it was sampled in.
pub fn instance_shifts(
    problem: &Problem,
    level: u8,
    seed: u64,
) -> Result<std::collections::BTreeMap<String, [f64; 2]>> {
    let mut placed_in = std::collections::BTreeMap::new();
    for a in &problem.init {
        if matches!(a.predicate.as_str(), "on" | "in") && a.args.len() == 2 {
            placed_in.insert(a.args[0].clone(), a.args[1].clone());
        }
    }
    let mut out = std::collections::BTreeMap::new();
    for name in placed_in.keys() {
        let mut at = name.clone();
        // Follow x → its region → the region's owner, at most once per instance (a cycle is malformed BDDL).
        for _ in 0..=placed_in.len() {
            let Some(r) = placed_in.get(&at) else { break };
            if let Some((i, region)) = problem
                .regions
                .iter()
                .enumerate()
                .find(|(_, g)| &g.key == r)
            {
                if !region.ranges.is_empty() {
                    out.insert(name.clone(), region_shift(level, seed, i)?);
                    break;
                }
                at = region.target.clone();
            } else {
                at = r.clone();
            }
        }
    }
    Ok(out)
}

/// Whether every `file` attribute of the MJCF at `xml` names an existing file (relative to its folder). Two
/// shipped assets (`basin_faucet_base`, `basin_faucet_movable`) point at their authors' home directories and
/// cannot be loaded; LIBERO never loads them on their own.
fn files_resolve(xml: &std::path::Path) -> bool {
    let Ok(root) = crate::xml::Element::from_file(xml) else {
        return false;
    };
    let folder = xml.parent().unwrap_or(std::path::Path::new("/"));
    let mut ok = true;
    root.walk(&mut |e| {
        if let Some(f) = e.get("file") {
            ok &= folder.join(f).is_file();
        }
    });
    ok
}

/// The object assets a distractor can be, as `family/name`, sorted (those whose files all exist).
pub fn shipped_objects(paths: &DataPaths) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for family in DISTRACTOR_FAMILIES {
        let dir = DataPaths::require(paths.libero_assets().join(family))?;
        let entries = std::fs::read_dir(&dir).map_err(|source| SimError::Io {
            path: dir.clone(),
            source,
        })?;
        for e in entries.filter_map(|e| e.ok()) {
            let Ok(name) = e.file_name().into_string() else {
                continue;
            };
            let xml = e.path().join(format!("{name}.xml"));
            if xml.is_file() && files_resolve(&xml) {
                out.push(format!("{family}/{name}"));
            }
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn shift_statistics_match_the_documented_rule() {
        for level in 1..=5u8 {
            let k = f64::from(level);
            let n = 5000;
            let r: Vec<f64> = (0..n)
                .map(|i| {
                    let [x, y] = region_shift(level, i, 3).unwrap();
                    x.hypot(y)
                })
                .collect();
            let mean = r.iter().sum::<f64>() / n as f64;
            assert!(
                (mean - 0.01 * k).abs() < 0.0006 * k,
                "level {level}: mean {mean}"
            );
            assert!(r.iter().all(|v| *v <= 0.03 * k + 1e-12));
        }
        assert!(region_shift(0, 1, 0).is_err() && region_shift(6, 1, 0).is_err());
    }

    proptest! {
        #[test]
        fn shifts_are_deterministic_and_per_region(level in 1u8..=5, seed in any::<u64>()) {
            prop_assert_eq!(region_shift(level, seed, 0).unwrap(), region_shift(level, seed, 0).unwrap());
            prop_assert_ne!(region_shift(level, seed, 0).unwrap(), region_shift(level, seed, 1).unwrap());
        }
    }

    #[test]
    fn shifted_problems_keep_sizes_and_goals() {
        let paths = DataPaths::from_env();
        let Ok(tasks) = crate::suite::suite_tasks(&paths, crate::suite::Suite::Spatial) else {
            eprintln!("skipped: LIBERO data not installed");
            return;
        };
        let p = Problem::from_file(&tasks[0].bddl_path).unwrap();
        let s = shift_regions(&p, 3, 11).unwrap();
        assert_eq!(
            (&s.goal, &s.objects, &s.language),
            (&p.goal, &p.objects, &p.language)
        );
        let mut moved = 0;
        for (i, (a, b)) in p.regions.iter().zip(&s.regions).enumerate() {
            let [dx, dy] = region_shift(3, 11, i).unwrap();
            for (ra, rb) in a.ranges.iter().zip(&b.ranges) {
                assert!(((rb[2] - rb[0]) - (ra[2] - ra[0])).abs() < 1e-12);
                assert!(((rb[3] - rb[1]) - (ra[3] - ra[1])).abs() < 1e-12);
                assert!((rb[0] - ra[0] - dx).abs() < 1e-12 && (rb[1] - ra[1] - dy).abs() < 1e-12);
                moved += 1;
            }
        }
        assert!(moved > 0, "no region has ranges");
        assert_eq!(shift_regions(&p, 3, 11).unwrap(), s);
    }

    #[test]
    fn shipped_objects_are_found() {
        let paths = DataPaths::from_env();
        if !paths.libero_assets().exists() {
            eprintln!("skipped: LIBERO assets not installed");
            return;
        }
        let o = shipped_objects(&paths).unwrap();
        assert!(
            o.len() > 30 && o.iter().any(|n| n == "stable_hope_objects/alphabet_soup"),
            "{o:?}"
        );
        assert!(!o.iter().any(|n| n.contains("basin_faucet_base")), "{o:?}");
    }
}
