//! BDDL problem files as LIBERO reads them (`libero/libero/envs/bddl_utils.py::robosuite_parse_problem`).

use crate::error::Result;
use crate::sexpr;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The five LIBERO problem classes (the arena and robot mount follow from it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ProblemClass {
    /// `libero_tabletop_manipulation` (spatial, goal).
    Tabletop,
    /// `libero_floor_manipulation` (object).
    Floor,
    /// `libero_kitchen_tabletop_manipulation` (10, 90).
    Kitchen,
    /// `libero_living_room_tabletop_manipulation` (10, 90).
    LivingRoom,
    /// `libero_study_tabletop_manipulation` (10, 90).
    Study,
}

impl ProblemClass {
    /// Maps the BDDL problem name (lower-cased) to the class.
    pub fn from_problem_name(name: &str) -> Option<Self> {
        Some(match name {
            "libero_tabletop_manipulation" => Self::Tabletop,
            "libero_floor_manipulation" => Self::Floor,
            "libero_kitchen_tabletop_manipulation" => Self::Kitchen,
            "libero_living_room_tabletop_manipulation" => Self::LivingRoom,
            "libero_study_tabletop_manipulation" => Self::Study,
            _ => return None,
        })
    }

    /// The workspace name: regions whose key contains it become table sites.
    pub fn workspace_name(self) -> &'static str {
        match self {
            Self::Tabletop => "main_table",
            Self::Floor => "floor",
            Self::Kitchen => "kitchen_table",
            Self::LivingRoom => "living_room_table",
            Self::Study => "study_table",
        }
    }
}

/// The predicates LIBERO's `VALIDATE_PREDICATE_FN_DICT` knows (`envs/predicates/__init__.py`). LIBERO asserts
/// a goal's predicate is one of them; the parser rejects any other name in `:init` or `:goal` (a typo would
/// otherwise surface only when the scene is built). Which of these this crate can evaluate is checked when
/// the goal is compiled against a scene ([`crate::predicates`]).
pub const LIBERO_PREDICATES: [&str; 10] = [
    "on",
    "in",
    "open",
    "close",
    "turnon",
    "turnoff",
    "up",
    "true",
    "false",
    "printjointstate",
];

/// One BDDL object or fixture instance.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Instance {
    /// Instance name, e.g. `akita_black_bowl_1` (the MJCF prefix).
    pub name: String,
    /// Category, e.g. `akita_black_bowl` (selects the object class and XML).
    pub category: String,
}

/// A `:regions` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// The key LIBERO stores it under: `<target>_<region>`.
    pub key: String,
    /// The region's own name.
    pub name: String,
    /// What it belongs to: the workspace or an object/fixture instance.
    pub target: String,
    /// `(x_min, y_min, x_max, y_max)` rectangles, metres, relative to the workspace offset.
    pub ranges: Vec<[f64; 4]>,
    /// `(yaw_min, yaw_max)`, radians.
    pub yaw_rotation: [f64; 2],
    /// Site colour.
    pub rgba: [f64; 4],
}

/// A predicate atom of `:init` or `:goal`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Atom {
    /// Predicate, lower-cased (`on`, `in`, `open`, `close`, `turnon`, `turnoff`, ...).
    pub predicate: String,
    /// Arguments (instance names or region keys).
    pub args: Vec<String>,
}

impl std::fmt::Display for Atom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}", self.predicate)?;
        for a in &self.args {
            write!(f, " {a}")?;
        }
        write!(f, ")")
    }
}

/// A parsed BDDL problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Problem {
    /// The problem name as written (lower-cased).
    pub problem_name: String,
    /// The problem class.
    pub class: ProblemClass,
    /// The `:language` instruction: lower-cased words joined by one space, as LIBERO's parser gives it.
    pub language: String,
    /// Movable objects in LIBERO's order (category groups in first-appearance order).
    pub objects: Vec<Instance>,
    /// Fixtures in LIBERO's order, including the workspace entry (e.g. `main_table - table`).
    pub fixtures: Vec<Instance>,
    /// Regions in file order.
    pub regions: Vec<Region>,
    /// `:obj_of_interest`.
    pub obj_of_interest: Vec<String>,
    /// `:init` atoms.
    pub init: Vec<Atom>,
    /// `:goal` atoms (the conjunction's members).
    pub goal: Vec<Atom>,
}

impl Problem {
    /// Reads and parses a BDDL file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = crate::error::read_asset(path)?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses BDDL text; `file` names the source in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self> {
        let root = sexpr::parse(text, file)?;
        parse::Parser { file }.problem(&root)
    }

    /// The region stored under `key`, if any.
    pub fn region(&self, key: &str) -> Option<&Region> {
        self.regions.iter().find(|r| r.key == key)
    }

    /// Fixtures that become bodies (the workspace entry is skipped, as LIBERO does for category `table` etc.).
    pub fn placed_fixtures(&self) -> impl Iterator<Item = &Instance> {
        let ws = self.class.workspace_name();
        self.fixtures.iter().filter(move |f| f.name != ws)
    }

    /// Whether `name` is a movable object instance.
    pub fn is_object(&self, name: &str) -> bool {
        self.objects.iter().any(|o| o.name == name)
    }

    /// Whether `name` is a (placed) fixture instance.
    pub fn is_fixture(&self, name: &str) -> bool {
        self.placed_fixtures().any(|o| o.name == name)
    }
}

mod parse;

#[cfg(test)]
mod tests;
