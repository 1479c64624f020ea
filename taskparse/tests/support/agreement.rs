//! The agreement check between a plan and its BDDL goal, shared by the LIBERO and LIBERO-plus tests.
//!
//! Pick-place and push steps must be one-to-one with the goal's `On`/`In` atoms (object and target phrases
//! matching the atoms' names, [`super::names::matches`]); every `Open`/`Close`/`Turnon`/`Turnoff` atom must be
//! covered by a step of that kind; an articulation step with no atom must at least use the instruction's words.

use probeact_taskparse::{parse, Relation, Step};

use super::names::{consistent, matches};
use super::sexpr::{Atom, Problem};

/// Finds an injective assignment of `left` items to `right` items under `ok`, by backtracking (n ≤ 4 here).
fn assign(n_left: usize, n_right: usize, ok: &dyn Fn(usize, usize) -> bool) -> Option<Vec<usize>> {
    fn go(
        i: usize,
        n: usize,
        m: usize,
        ok: &dyn Fn(usize, usize) -> bool,
        used: &mut Vec<bool>,
        out: &mut Vec<usize>,
    ) -> bool {
        if i == n {
            return true;
        }
        for j in 0..m {
            if !used[j] && ok(i, j) {
                used[j] = true;
                out.push(j);
                if go(i + 1, n, m, ok, used, out) {
                    return true;
                }
                out.pop();
                used[j] = false;
            }
        }
        false
    }
    let mut used = vec![false; n_right];
    let mut out = Vec::new();
    go(0, n_left, n_right, ok, &mut used, &mut out).then_some(out)
}

fn articulation(step: &Step) -> Option<&'static str> {
    match step {
        Step::Open { .. } => Some("open"),
        Step::Close { .. } => Some("close"),
        Step::TurnOn { .. } => Some("turnon"),
        Step::TurnOff { .. } => Some("turnoff"),
        _ => None,
    }
}

/// How a plan's phrase is held against a goal atom's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Naming {
    /// The phrase must name the atom's object ([`matches`]): LIBERO's instructions use the assets' own words.
    Named,
    /// The phrase may describe it instead, as long as nothing in it contradicts the name ([`consistent`]):
    /// LIBERO-plus's rewordings call the basket `the woven container` and the milk `the white liquid commonly
    /// obtained from cows`, which no word list can check; the plan's shape, its directions and any scene object
    /// it does name still are.
    Described,
}

/// Checks one instruction's plan against its goal with [`Naming::Named`]; `Err` says how they disagree.
pub fn check(p: &Problem) -> Result<(), String> {
    check_with(p, Naming::Named)
}

/// Checks one instruction's plan against its goal; `Err` says how they disagree.
pub fn check_with(p: &Problem, naming: Naming) -> Result<(), String> {
    let names = |phrase: &str, relation: Option<Relation>, name: &str| match naming {
        Naming::Named => matches(phrase, relation, name),
        Naming::Described => consistent(phrase, relation, name, &p.scene),
    };
    let plan = parse(&p.language).map_err(|e| format!("parse error: {e}"))?;
    let placements: Vec<&Step> = plan.steps.iter().filter(|s| s.target().is_some()).collect();
    let mut place_atoms: Vec<&Atom> = Vec::new();
    let mut state_atoms: Vec<&Atom> = Vec::new();
    for atom in &p.goal {
        match atom.predicate.to_ascii_lowercase().as_str() {
            "on" | "in" if atom.args.len() == 2 => place_atoms.push(atom),
            "open" | "close" | "turnon" | "turnoff" if atom.args.len() == 1 => {
                state_atoms.push(atom)
            }
            _ => return Err(format!("goal atom {atom} is not one this check knows")),
        }
    }
    if placements.len() != place_atoms.len() {
        return Err(format!(
            "{} placement steps for {} On/In atoms; plan: {plan}",
            placements.len(),
            place_atoms.len()
        ));
    }
    let place_ok = |i: usize, j: usize| {
        let (target, relation) = placements[i].target().unwrap_or(("", Relation::To));
        names(placements[i].object(), None, &place_atoms[j].args[0])
            && names(target, Some(relation), &place_atoms[j].args[1])
    };
    if assign(placements.len(), place_atoms.len(), &place_ok).is_none() {
        let atoms: Vec<String> = place_atoms.iter().map(|a| a.to_string()).collect();
        return Err(format!(
            "placements [{plan}] do not name {}",
            atoms.join(" ")
        ));
    }
    let switches: Vec<&Step> = plan
        .steps
        .iter()
        .filter(|s| articulation(s).is_some())
        .collect();
    let state_ok = |i: usize, j: usize| {
        let atom = state_atoms[i];
        articulation(switches[j]) == Some(atom.predicate.to_ascii_lowercase().as_str())
            && names(switches[j].object(), None, &atom.args[0])
    };
    let Some(used) = assign(state_atoms.len(), switches.len(), &state_ok) else {
        let atoms: Vec<String> = state_atoms.iter().map(|a| a.to_string()).collect();
        return Err(format!(
            "goal {} has no matching step in [{plan}]",
            atoms.join(" ")
        ));
    };
    // A step with no atom must at least say what the instruction says.
    let words: Vec<String> = p
        .language
        .to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .map(str::to_string)
        .collect();
    for (_, step) in switches
        .iter()
        .enumerate()
        .filter(|(j, _)| !used.contains(j))
    {
        for w in step
            .object()
            .split_whitespace()
            .filter(|w| !matches!(*w, "of" | "and"))
        {
            if !words.iter().any(|x| x == w) {
                return Err(format!(
                    "step \"{step}\" has no goal atom and \"{w}\" is not in the instruction"
                ));
            }
        }
    }
    Ok(())
}
