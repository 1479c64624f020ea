//! Clauses → steps: which prepositional phrase is the destination, what `it`/`them` and elided words refer to,
//! and when a pick clause and a place clause are one (pick, place) pair.
//!
//! Reference follows the roles things had when they were mentioned, most recent first:
//! - `it` as the object of a placing verb is what was just picked up, else the last *moved* object
//!   (`pick up the bowl and place it on the plate`);
//! - `it` as the object of open/close/turn is the last *place* or *fixture* (`put the mug in the microwave and
//!   close it` → the microwave);
//! - `it` as a landmark, or a landmark left out (`put the bowl inside`), is the last place or fixture other than
//!   the clause's own objects (`turn on the stove and put the moka pot on it` → the stove);
//! - `them` is what was just picked up, else the previous clause's objects when there were several, else the
//!   stack just built, named by its base (`stack the left bowl on the right bowl and place them in the tray` →
//!   the right bowl, which carries the other);
//! - `to the right` with no `of` takes the last place as its landmark.

use crate::context::Mention;
use crate::error::ParseError;
use crate::grammar::{Clause, Head, Item, Landmark, Pp};
use crate::lexicon::{is_part_noun, Action, PrepKind};
use crate::plan::{Relation, Step};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// Something picked, placed or pushed.
    Moved,
    /// A destination.
    Place,
    /// Something opened, closed or switched.
    Fixture,
}

#[derive(Debug, Clone)]
struct Entity {
    text: String,
    role: Role,
}

/// The state carried from clause to clause.
pub(crate) struct Discourse {
    entities: Vec<Entity>,
    /// Picked up by an earlier clause and not yet placed.
    pending: Vec<String>,
    /// When `pending` came from a placing verb with nowhere to go (`move the bowl from the stove and set it on
    /// the plate`): the error to report if no later clause places it.
    unplaced: Option<ParseError>,
    /// The objects of the previous clause.
    last_objects: Vec<String>,
    /// The target of the previous clause's last step, when it was set on something (the base of a stack).
    stack_base: Option<String>,
    steps: Vec<Step>,
    max_steps: usize,
}

fn join(words: &[String]) -> String {
    words.join(" ")
}

/// Which of an item's prepositional phrases is its destination, given the verb.
fn target_index(item: &Item, action: Action) -> Option<usize> {
    let pps = &item.pps;
    match action {
        Action::Transfer | Action::Push => {
            let placeable =
                |p: &Pp| p.relation().is_some() && !matches!(p.land, Landmark::Position(_));
            // `from its spot near the ramekin to the plate`: between a source and a phrase that says where to
            // (`to`, `into`, `onto`), a spatial phrase says where the source is.
            let from = pps.iter().position(|p| p.prep.kind == PrepKind::From);
            let sent_later = |k: usize| {
                pps[k + 1..]
                    .iter()
                    .any(|p| p.prep.directional && placeable(p) && !p.relative)
            };
            let qualifies = |k: usize| {
                pps[k].relative
                    || (from.is_some_and(|f| f < k) && !pps[k].prep.directional && sent_later(k))
            };
            (0..pps.len())
                .find(|&k| placeable(&pps[k]) && !qualifies(k))
                .or_else(|| pps.iter().position(placeable))
                .or_else(|| pps.iter().position(|p| p.relation().is_some()))
        }
        // A pick verb keeps `on the stove` as where the object is now; only `into`, `onto`, `to …` send it, and
        // not towards a bare position (`into the back` qualifies, as it would after `put`).
        Action::Acquire => pps.iter().position(|p| {
            p.prep.directional && p.relation().is_some() && !matches!(p.land, Landmark::Position(_))
        }),
        Action::Open | Action::Close | Action::TurnOn | Action::TurnOff => None,
    }
}

impl Discourse {
    /// An empty discourse that refuses plans longer than `max_steps`.
    pub(crate) fn new(max_steps: usize) -> Self {
        Discourse {
            entities: Vec::new(),
            pending: Vec::new(),
            unplaced: None,
            last_objects: Vec::new(),
            stack_base: None,
            steps: Vec::new(),
            max_steps,
        }
    }

    /// Registers what a dropped preamble talked about, as earlier mentions: its things as moved objects that a
    /// later `it` may name, its places as places, and a coordinated group of things as what `them` names.
    pub(crate) fn context(&mut self, mentions: &[Mention]) {
        for m in mentions {
            let role = if m.place { Role::Place } else { Role::Moved };
            self.mention(&join(&m.words), role);
        }
        if let Some(last) = mentions.iter().rev().find(|m| !m.place) {
            let group: Vec<String> = mentions
                .iter()
                .filter(|m| !m.place && m.group == last.group)
                .map(|m| join(&m.words))
                .collect();
            if group.len() > 1 {
                self.last_objects = group;
            }
        }
    }

    /// The finished steps, with anything still held emitted as a pick.
    pub(crate) fn finish(mut self) -> Result<Vec<Step>, ParseError> {
        self.flush_pending()?;
        Ok(self.steps)
    }

    fn push(&mut self, step: Step) -> Result<(), ParseError> {
        if self.steps.len() >= self.max_steps {
            return Err(ParseError::TooManySteps {
                count: self.steps.len() + 1,
                max: self.max_steps,
            });
        }
        self.steps.push(step);
        Ok(())
    }

    fn flush_pending(&mut self) -> Result<(), ParseError> {
        if let Some(e) = self.unplaced.take() {
            return Err(e);
        }
        for object in std::mem::take(&mut self.pending) {
            self.push(Step::Pick { object })?;
        }
        Ok(())
    }

    /// What is held, for a placing clause to place.
    fn take_pending(&mut self) -> Vec<String> {
        self.unplaced = None;
        std::mem::take(&mut self.pending)
    }

    fn mention(&mut self, text: &str, role: Role) {
        self.entities.push(Entity {
            text: text.to_string(),
            role,
        });
    }

    /// The most recent entity with one of `roles` (any role if empty) that is not among `own`.
    fn recent(&self, roles: &[Role], own: &[String]) -> Option<String> {
        self.entities
            .iter()
            .rev()
            .find(|e| (roles.is_empty() || roles.contains(&e.role)) && !own.contains(&e.text))
            .map(|e| e.text.clone())
    }

    /// `it` (or a missing landmark) in a prepositional phrase.
    fn landmark_referent(
        &self,
        own: &[String],
        clause: usize,
        pronoun: &str,
    ) -> Result<String, ParseError> {
        // `put the bowl on the plate next to it`: with nothing else to name, `it` is the clause's own object.
        self.recent(&[Role::Place, Role::Fixture], own)
            .or_else(|| self.recent(&[], own))
            .or_else(|| own.last().cloned())
            .ok_or_else(|| ParseError::UnresolvedPronoun {
                clause,
                pronoun: pronoun.to_string(),
            })
    }

    fn landmark_text(&self, pp: &Pp, own: &[String], clause: usize) -> Result<String, ParseError> {
        Ok(match &pp.land {
            Landmark::Phrase(w) | Landmark::Position(w) => join(w),
            Landmark::Pair(a, b) => format!("{} and {}", join(a), join(b)),
            Landmark::It => self.landmark_referent(own, clause, &pp.text.join(" "))?,
            Landmark::Elided => self
                .recent(&[Role::Place], own)
                .or_else(|| self.recent(&[], own))
                .ok_or_else(|| ParseError::UnresolvedPronoun {
                    clause,
                    pronoun: pp.text.join(" "),
                })?,
        })
    }

    /// `base` followed by its qualifying prepositional phrases.
    fn qualified(
        &self,
        base: String,
        quals: &[Pp],
        own: &[String],
        clause: usize,
    ) -> Result<String, ParseError> {
        let mut text = base;
        // `the dish used for eating`: without its purpose, `used` qualifies nothing.
        if quals
            .first()
            .is_some_and(|p| p.prep.kind == PrepKind::Purpose)
        {
            while let Some((head, last)) = text.rsplit_once(' ') {
                if !matches!(last, "used" | "designed" | "meant" | "intended" | "made") {
                    break;
                }
                text = head.to_string();
            }
        }
        // A purpose (`for me`, `for carrying items`) names no place; the phrase is the same without it.
        for pp in quals.iter().filter(|p| p.prep.kind != PrepKind::Purpose) {
            text.push(' ');
            text.push_str(&pp.text.join(" "));
            // `… to the right` as a qualifier names no landmark, and needs none.
            if pp.land != Landmark::Elided {
                text.push(' ');
                text.push_str(&self.landmark_text(pp, own, clause)?);
            }
            // A referent that names a phrase holding an earlier referent grows with every clause; no phrase
            // longer than the longest instruction is meant.
            if text.len() > crate::MAX_INPUT_BYTES {
                return Err(ParseError::TooLong {
                    len: text.len(),
                    max: crate::MAX_INPUT_BYTES,
                });
            }
        }
        Ok(text)
    }

    /// What `it` names as the object of a clause doing `action`.
    fn it_object(&self, action: Action, clause: usize) -> Result<String, ParseError> {
        let found = match action {
            Action::Open | Action::Close | Action::TurnOn | Action::TurnOff => {
                self.recent(&[Role::Place, Role::Fixture], &[])
            }
            _ => self.recent(&[Role::Moved], &[]),
        };
        found
            .or_else(|| self.recent(&[], &[]))
            .ok_or_else(|| ParseError::UnresolvedPronoun {
                clause,
                pronoun: "it".to_string(),
            })
    }

    /// The object phrases of one item (several for `both moka pots`, `them`, or a multi-object pick).
    fn objects(
        &mut self,
        item: &Item,
        c: &Clause,
        quals: &[Pp],
    ) -> Result<Vec<String>, ParseError> {
        let placing = matches!(c.action, Action::Transfer | Action::Push);
        let articulating = !placing && c.action != Action::Acquire;
        let base: Vec<String> = match &item.head {
            Head::Phrase { words, count } => {
                let mut text = join(words);
                let bare_part = words.len() == 1 && is_part_noun(&words[0]) && quals.is_empty();
                if articulating && bare_part {
                    // `close the door` after `put the mug in the microwave`: the microwave's door.
                    if let Some(owner) = self.recent(&[Role::Place, Role::Fixture], &[]) {
                        text = format!("{text} of {owner}");
                    }
                }
                vec![text; *count]
            }
            Head::It if placing && !self.pending.is_empty() => self.take_pending(),
            Head::It => vec![self.it_object(c.action, c.index)?],
            Head::Them if placing && !self.pending.is_empty() => self.take_pending(),
            Head::Them if self.last_objects.len() > 1 => self.last_objects.clone(),
            Head::Them if placing && self.stack_base.is_some() => {
                self.stack_base.clone().into_iter().collect()
            }
            Head::Them => vec![self.it_object(c.action, c.index)?],
            Head::Elided if placing && !self.pending.is_empty() => self.take_pending(),
            // `… so open it and put inside`: an object left out of a placing verb is the thing last moved or
            // talked about, as `it` would be.
            Head::Elided if placing && self.recent(&[Role::Moved], &[]).is_some() => {
                vec![self.it_object(c.action, c.index)?]
            }
            Head::Elided => {
                return Err(ParseError::MissingObject {
                    clause: c.index,
                    verb: c.verb.clone(),
                })
            }
        };
        base.into_iter()
            .map(|b| self.qualified(b, quals, &[], c.index))
            .collect()
    }

    /// Turns one parsed clause into steps.
    pub(crate) fn clause(&mut self, c: &Clause) -> Result<(), ParseError> {
        let placing = matches!(c.action, Action::Transfer | Action::Push);
        let takes_pending = placing
            && c.items
                .first()
                .is_some_and(|i| matches!(i.head, Head::It | Head::Them | Head::Elided));
        if !takes_pending {
            self.flush_pending()?;
        }
        let role = match c.action {
            Action::Transfer | Action::Push | Action::Acquire => Role::Moved,
            _ => Role::Fixture,
        };
        // Pass 1: objects, with the qualifiers that precede each item's destination.
        let mut per_item: Vec<(Vec<String>, Option<usize>)> = Vec::new();
        for item in &c.items {
            let ti = target_index(item, c.action);
            let quals = &item.pps[..ti.unwrap_or(item.pps.len())];
            let objects = self.objects(item, c, quals)?;
            for o in &objects {
                self.mention(o, role);
            }
            per_item.push((objects, ti));
        }
        let own: Vec<String> = per_item
            .iter()
            .flat_map(|(o, _)| o.iter().cloned())
            .collect();
        // Pass 2: destinations, each registered before the next item's is resolved (`… and the pudding to the
        // right` takes the plate just named).
        let mut targets: Vec<Option<(String, Relation)>> = Vec::new();
        for (item, (_, ti)) in c.items.iter().zip(&per_item) {
            let target = match ti {
                Some(i) => {
                    let pp = &item.pps[*i];
                    let land = self.landmark_text(pp, &own, c.index)?;
                    let text = self.qualified(land, &item.pps[i + 1..], &own, c.index)?;
                    self.mention(&text, Role::Place);
                    pp.relation().map(|r| (text, r))
                }
                None => None,
            };
            targets.push(target);
        }
        // `The basket is almost ready just add the box and the butter`: to add is to put into something, and with
        // none named it is the container last talked about.
        let adding = matches!(c.verb.as_str(), "add" | "adding");
        if adding && c.action == Action::Transfer && targets.iter().all(Option::is_none) {
            if let Some(t) = self
                .recent(&[Role::Place], &own)
                .or_else(|| self.recent(&[], &own))
            {
                self.mention(&t, Role::Place);
                if let Some(last) = targets.last_mut() {
                    *last = Some((t, Relation::In));
                }
            }
        }
        // `Place the bottle on the rack. Its important to store it properly`: a placing verb on `it` with nowhere to
        // go, right after `it` was placed, says again what was just done.
        let again = c.action == Action::Transfer
            && targets.iter().all(Option::is_none)
            && c.items.iter().all(|i| i.head == Head::It)
            && self.pending.is_empty()
            && matches!(self.steps.last(), Some(Step::PickPlace { object, .. })
                if own.iter().all(|o| o == object));
        if again {
            return Ok(());
        }
        self.emit(c, per_item.into_iter().map(|(o, _)| o).collect(), targets)
    }

    fn emit(
        &mut self,
        c: &Clause,
        objects: Vec<Vec<String>>,
        targets: Vec<Option<(String, Relation)>>,
    ) -> Result<(), ParseError> {
        // Gapping: `put A and B in the basket` gives A the destination written after B.
        let resolved: Vec<Option<(String, Relation)>> = (0..targets.len())
            .map(|i| targets[i..].iter().find_map(Clone::clone))
            .collect();
        let any_target = resolved.iter().any(Option::is_some);
        let mut last_step_target = None;
        for (objs, target) in objects.iter().zip(resolved) {
            for object in objs {
                let step = match (c.action, &target) {
                    (Action::Transfer, Some((t, r))) | (Action::Acquire, Some((t, r))) => {
                        last_step_target = Some((t.clone(), *r));
                        Step::PickPlace {
                            object: object.clone(),
                            target: t.clone(),
                            relation: *r,
                        }
                    }
                    (Action::Push, Some((t, r))) => {
                        last_step_target = Some((t.clone(), *r));
                        Step::Push {
                            object: object.clone(),
                            target: t.clone(),
                            relation: *r,
                        }
                    }
                    (Action::Acquire, None) if !any_target => {
                        self.pending.push(object.clone());
                        continue;
                    }
                    // `move the bowl from the stove and set it on the plate`: a placing verb with nowhere to go
                    // holds its object like a pick, for a later `place it …` to place; with none, the error.
                    (Action::Transfer, None) if !any_target => {
                        self.pending.push(object.clone());
                        self.unplaced.get_or_insert(ParseError::MissingTarget {
                            clause: c.index,
                            verb: c.verb.clone(),
                            object: object.clone(),
                        });
                        continue;
                    }
                    (Action::Transfer | Action::Push | Action::Acquire, None) => {
                        return Err(ParseError::MissingTarget {
                            clause: c.index,
                            verb: c.verb.clone(),
                            object: object.clone(),
                        })
                    }
                    (Action::Open, _) => Step::Open {
                        object: object.clone(),
                    },
                    (Action::Close, _) => Step::Close {
                        object: object.clone(),
                    },
                    (Action::TurnOn, _) => Step::TurnOn {
                        object: object.clone(),
                    },
                    (Action::TurnOff, _) => Step::TurnOff {
                        object: object.clone(),
                    },
                };
                self.push(step)?;
            }
        }
        self.stack_base = match last_step_target {
            Some((t, Relation::On | Relation::OnTop)) => Some(t),
            _ => None,
        };
        self.last_objects = objects.into_iter().flatten().collect();
        Ok(())
    }
}
