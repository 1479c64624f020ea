//! The order in which the expert works through a task's goal atoms: the order of the instruction's plan
//! (`probeact_taskparse`), not the BDDL file's. `put the black bowl in the bottom drawer and close it` has the
//! goal `(Close bottom_region) (In bowl bottom_region)`: taken in file order, the drawer would count as closed
//! before anything was done, and then be left open with the bowl in it.
//!
//! Each goal atom is matched to a plan step of its kind (`On`/`In` to a pick-place or push step, `Open` to an
//! open step, and so on) whose object phrase shares the most words with the atom's first argument; atoms are
//! then taken in the order of their steps, unmatched atoms (a goal condition the words never mention, such as
//! LIBERO's `(Turnon flat_stove_1)` in `put both moka pots on the stove`) after them in file order. Finally a
//! fixture is closed (or switched off) only after what goes into it is in ([`closes_last`]), whatever the
//! words say.

use probeact_sim_libero::Atom;
use probeact_taskparse::{Plan, Step};

/// What kind of step a goal predicate (lower case) stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Place,
    Open,
    Close,
    TurnOn,
    TurnOff,
}

fn atom_kind(predicate: &str) -> Option<Kind> {
    Some(match predicate {
        "on" | "in" => Kind::Place,
        "open" => Kind::Open,
        "close" => Kind::Close,
        "turnon" => Kind::TurnOn,
        "turnoff" => Kind::TurnOff,
        _ => return None,
    })
}

fn step_kind(step: &Step) -> Option<Kind> {
    Some(match step {
        Step::PickPlace { .. } | Step::Push { .. } => Kind::Place,
        Step::Open { .. } => Kind::Open,
        Step::Close { .. } => Kind::Close,
        Step::TurnOn { .. } => Kind::TurnOn,
        Step::TurnOff { .. } => Kind::TurnOff,
        _ => return None,
    })
}

/// The share of the phrase's content words that are words of the BDDL name (`akita_black_bowl_1` has
/// `akita`, `black`, `bowl`).
fn overlap(phrase: &str, name: &str) -> f64 {
    let name: Vec<&str> = name
        .split('_')
        .filter(|w| !w.is_empty() && !w.bytes().all(|b| b.is_ascii_digit()))
        .collect();
    let words: Vec<&str> = phrase
        .split_whitespace()
        .filter(|w| !matches!(*w, "and" | "of"))
        .collect();
    if words.is_empty() {
        return 0.0;
    }
    let hits = words.iter().filter(|w| name.contains(w)).count();
    hits as f64 / words.len() as f64
}

/// For each atom of `goal`, the index of the plan step it is matched to (see the module docs), if any.
fn matched_steps(plan: Option<&Plan>, goal: &[Atom]) -> Vec<Option<usize>> {
    let mut used = vec![false; plan.map_or(0, |p| p.steps.len())];
    let mut out = Vec::with_capacity(goal.len());
    for a in goal {
        let step = plan.and_then(|p| {
            let kind = atom_kind(&a.predicate)?;
            let arg = a.args.first()?;
            p.steps
                .iter()
                .enumerate()
                .filter(|(i, s)| !used[*i] && step_kind(s) == Some(kind))
                .map(|(i, s)| (i, overlap(s.object(), arg)))
                // The best overlap; the earliest step among equals.
                .fold(None, |best: Option<(usize, f64)>, (i, o)| match best {
                    Some((_, b)) if b >= o => best,
                    _ => Some((i, o)),
                })
                .map(|(i, _)| i)
        });
        if let Some(i) = step {
            used[i] = true;
        }
        out.push(step);
    }
    out
}

/// Indices into `goal` in the order the expert should achieve them: by `plan` when there is one (see the
/// module docs), else the file's order; then [`closes_last`] with `belongs`.
pub fn atom_order(
    plan: Option<&Plan>,
    goal: &[Atom],
    belongs: impl Fn(&str, &str) -> bool,
) -> Vec<usize> {
    let mut rank: Vec<(usize, usize)> = matched_steps(plan, goal)
        .into_iter()
        .enumerate()
        .map(|(k, step)| (step.unwrap_or(usize::MAX), k))
        .collect();
    rank.sort();
    let order: Vec<usize> = rank.into_iter().map(|(_, k)| k).collect();
    closes_last(order, goal, belongs)
}

/// For each atom of `goal`, whether the plan step it is matched to is a [`Step::Push`] (the object slides
/// there, it is not carried: `push the plate to the front of the stove`).
pub fn pushed_atoms(plan: Option<&Plan>, goal: &[Atom]) -> Vec<bool> {
    let steps = plan.map_or(&[][..], |p| p.steps.as_slice());
    matched_steps(plan, goal)
        .into_iter()
        .map(|i| {
            i.and_then(|i| steps.get(i))
                .is_some_and(|s| matches!(s, Step::Push { .. }))
        })
        .collect()
}

/// `order` with every `Close`/`TurnOff` atom of a fixture moved after the last `On`/`In` atom whose place is
/// that fixture or one of its regions (`belongs(place, fixture)`), keeping the order otherwise.
pub fn closes_last(
    order: Vec<usize>,
    goal: &[Atom],
    belongs: impl Fn(&str, &str) -> bool,
) -> Vec<usize> {
    let mut out = order;
    let closing = |a: &Atom| matches!(atom_kind(&a.predicate), Some(Kind::Close | Kind::TurnOff));
    let mut i = 0;
    // Each pass moves at most one atom later; a bound keeps the loop finite on any input.
    let mut moves = 0;
    while i < out.len() && moves <= goal.len() * goal.len() {
        let a = &goal[out[i]];
        let fixture = a.args.first().filter(|_| closing(a));
        let last_fill = fixture.and_then(|f| {
            out.iter().rposition(|&k| {
                let b = &goal[k];
                atom_kind(&b.predicate) == Some(Kind::Place)
                    && b.args.get(1).is_some_and(|p| p == f || belongs(p, f))
            })
        });
        match last_fill {
            Some(j) if j > i => {
                let k = out.remove(i);
                out.insert(j, k);
                moves += 1;
            }
            _ => i += 1,
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn atom(p: &str, args: &[&str]) -> Atom {
        Atom {
            predicate: p.into(),
            args: args.iter().map(|s| s.to_string()).collect(),
        }
    }

    fn region_of(place: &str, fixture: &str) -> bool {
        place.starts_with(&format!("{fixture}_"))
    }

    #[test]
    fn the_drawer_is_closed_after_the_bowl_is_in() {
        let goal = [
            atom("close", &["white_cabinet_1_bottom_region"]),
            atom(
                "in",
                &["akita_black_bowl_1", "white_cabinet_1_bottom_region"],
            ),
        ];
        let plan = probeact_taskparse::parse(
            "put the black bowl in the bottom drawer of the cabinet and close it",
        )
        .unwrap();
        assert_eq!(atom_order(Some(&plan), &goal, region_of), [1, 0]);
        // Without a plan the file's order, corrected: nothing is closed before it is filled.
        assert_eq!(atom_order(None, &goal, region_of), [1, 0]);
    }

    #[test]
    fn the_stove_is_turned_on_first_when_the_words_say_so() {
        let goal = [
            atom("turnon", &["flat_stove_1"]),
            atom("on", &["moka_pot_1", "flat_stove_1_cook_region"]),
        ];
        let plan = probeact_taskparse::parse("put the moka pot on the stove and turn it on");
        // Whatever the parser makes of the pronoun, a plan with both kinds orders by the plan.
        if let Ok(plan) = plan {
            if plan.steps.len() == 2 {
                assert_eq!(atom_order(Some(&plan), &goal, region_of), [1, 0]);
            }
        }
        let plan =
            probeact_taskparse::parse("turn on the stove and put the moka pot on it").unwrap();
        assert_eq!(atom_order(Some(&plan), &goal, region_of), [0, 1]);
        // A stove is turned on, not closed: nothing moves it after the pot.
        assert_eq!(atom_order(None, &goal, region_of), [0, 1]);
    }

    #[test]
    fn an_unmentioned_atom_comes_last_and_objects_match_by_words() {
        let goal = [
            atom("on", &["moka_pot_1", "flat_stove_1_cook_region"]),
            atom("turnon", &["flat_stove_1"]),
            atom("on", &["moka_pot_2", "flat_stove_1_cook_region"]),
        ];
        let plan = probeact_taskparse::parse("put both moka pots on the stove").unwrap();
        assert_eq!(atom_order(Some(&plan), &goal, region_of), [0, 2, 1]);
        let goal = [
            atom("on", &["chocolate_pudding_1", "table_plate_right_region"]),
            atom("on", &["porcelain_mug_1", "plate_1"]),
        ];
        let plan = probeact_taskparse::parse(
            "put the white mug on the plate and put the chocolate pudding to the right of the plate",
        )
        .unwrap();
        assert_eq!(atom_order(Some(&plan), &goal, region_of), [1, 0]);
    }

    #[test]
    fn the_microwave_is_closed_after_the_mug_is_in() {
        let goal = [
            atom("close", &["microwave_1"]),
            atom("in", &["white_yellow_mug_1", "microwave_1_heating_region"]),
        ];
        assert_eq!(atom_order(None, &goal, region_of), [1, 0]);
        // Closing something nothing goes into stays where it is.
        let goal = [
            atom("close", &["microwave_1"]),
            atom("in", &["white_yellow_mug_1", "basket_1_contain_region"]),
        ];
        assert_eq!(atom_order(None, &goal, region_of), [0, 1]);
        assert_eq!(atom_order(None, &[], region_of), Vec::<usize>::new());
    }

    #[test]
    fn a_push_step_marks_its_atom_pushed() {
        let goal = [atom("on", &["plate_1", "main_table_stove_front_region"])];
        let plan = probeact_taskparse::parse("Push the plate to the front of the stove").unwrap();
        assert_eq!(pushed_atoms(Some(&plan), &goal), [true]);
        let plan = probeact_taskparse::parse("put the plate on the stove").unwrap();
        assert_eq!(pushed_atoms(Some(&plan), &goal), [false]);
        assert_eq!(pushed_atoms(None, &goal), [false]);
        // Of two atoms only the one the push step names.
        let goal = [
            atom("on", &["akita_black_bowl_1", "plate_1"]),
            atom("on", &["plate_1", "main_table_stove_front_region"]),
        ];
        let plan = probeact_taskparse::parse(
            "put the black bowl on the plate and push the plate to the front of the stove",
        )
        .unwrap();
        assert_eq!(pushed_atoms(Some(&plan), &goal), [false, true]);
    }
}
