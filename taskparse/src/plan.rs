//! The output of [`crate::parse`]: an ordered plan of steps.
//!
//! Phrases are normalised: lower case, articles (`a`, `an`, `the`) dropped, punctuation trimmed, single spaces.
//! A phrase keeps the qualifiers the instruction gave it (`"black bowl next to plate"`), because those words are
//! what tells two black bowls apart; the relation to the target is a separate field so that
//! `"to the right of the plate"` does not read as `"on the plate"`.

use std::fmt;

use serde::{Deserialize, Serialize};

/// How a moved object should end up relative to its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Relation {
    /// `on`, `onto`, `upon`.
    On,
    /// `in`, `into`, `inside`, `within`.
    In,
    /// `on top of`, `on the top of`, `atop`.
    OnTop,
    /// `under`, `underneath`, `beneath`, `below`.
    Under,
    /// `to the left of`, `left of`.
    LeftOf,
    /// `to the right of`, `right of`.
    RightOf,
    /// `in front of`, `to the front of`.
    FrontOf,
    /// `behind`, `to the back of`.
    Behind,
    /// `next to`, `beside`, `near`, `by`, `close to`.
    Near,
    /// `between A and B`; the target phrase is `"a and b"`.
    Between,
    /// A bare `to` / `towards`: a destination with no finer relation.
    To,
}

impl Relation {
    /// The canonical English preposition, as [`Plan`]'s `Display` writes it (and [`crate::parse`] reads it back).
    pub fn as_str(self) -> &'static str {
        match self {
            Relation::On => "on",
            Relation::In => "in",
            Relation::OnTop => "on top of",
            Relation::Under => "under",
            Relation::LeftOf => "to the left of",
            Relation::RightOf => "to the right of",
            Relation::FrontOf => "in front of",
            Relation::Behind => "behind",
            Relation::Near => "next to",
            Relation::Between => "between",
            Relation::To => "to",
        }
    }
}

impl Relation {
    /// Whether it places by a direction (`to the left of`, `in front of`, `behind`) rather than by contact or
    /// nearness.
    pub(crate) fn is_directional(self) -> bool {
        matches!(
            self,
            Relation::LeftOf | Relation::RightOf | Relation::FrontOf | Relation::Behind
        )
    }
}

impl fmt::Display for Relation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One subtask of a [`Plan`].
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Step {
    /// Grasp `object`, carry it and release it `relation` `target` (the paper's (pick, place) pair).
    PickPlace {
        /// The object to grasp.
        object: String,
        /// Where it goes (an object, a fixture or a region of one).
        target: String,
        /// How it ends up relative to `target`.
        relation: Relation,
    },
    /// Move `object` along the table without lifting it, until it is `relation` `target`.
    Push {
        /// The object to push.
        object: String,
        /// The landmark it is pushed to.
        target: String,
        /// Where relative to `target` it ends up.
        relation: Relation,
    },
    /// Grasp and lift `object` with no placement named ("pick up the bowl").
    Pick {
        /// The object to lift.
        object: String,
    },
    /// Open an articulated fixture (drawer, microwave, cabinet door).
    Open {
        /// The fixture or its part.
        object: String,
    },
    /// Close an articulated fixture.
    Close {
        /// The fixture or its part.
        object: String,
    },
    /// Switch a device on (stove).
    TurnOn {
        /// The device.
        object: String,
    },
    /// Switch a device off.
    TurnOff {
        /// The device.
        object: String,
    },
}

impl Step {
    /// The phrase of the object the step acts on.
    pub fn object(&self) -> &str {
        match self {
            Step::PickPlace { object, .. }
            | Step::Push { object, .. }
            | Step::Pick { object }
            | Step::Open { object }
            | Step::Close { object }
            | Step::TurnOn { object }
            | Step::TurnOff { object } => object,
        }
    }

    /// The target phrase and relation of a step that moves its object somewhere.
    pub fn target(&self) -> Option<(&str, Relation)> {
        match self {
            Step::PickPlace {
                target, relation, ..
            }
            | Step::Push {
                target, relation, ..
            } => Some((target, *relation)),
            _ => None,
        }
    }
}

impl fmt::Display for Step {
    /// A clause that [`crate::parse`] reads back to the same step (pick-place is written with `pick up … and put
    /// it …` so that qualifiers of the object can never be mistaken for its target).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Step::PickPlace {
                object,
                target,
                relation,
            } => {
                write!(f, "pick up {object} and put it {relation} {target}")
            }
            Step::Push {
                object,
                target,
                relation,
            } => write!(f, "push {object} {relation} {target}"),
            Step::Pick { object } => write!(f, "pick up {object}"),
            Step::Open { object } => write!(f, "open {object}"),
            Step::Close { object } => write!(f, "close {object}"),
            Step::TurnOn { object } => write!(f, "turn on {object}"),
            Step::TurnOff { object } => write!(f, "turn off {object}"),
        }
    }
}

/// An instruction decomposed into ordered steps (§3.5 "Multi-Step Task Support").
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Plan {
    /// The steps in the order the instruction gives them.
    pub steps: Vec<Step>,
}

impl Plan {
    /// The (pick, place) subtask pairs of §3.5, in order: every [`Step::PickPlace`] as `(object, target)`.
    pub fn pick_place_pairs(&self) -> Vec<(&str, &str)> {
        self.steps
            .iter()
            .filter_map(|s| match s {
                Step::PickPlace { object, target, .. } => Some((object.as_str(), target.as_str())),
                _ => None,
            })
            .collect()
    }
}

impl fmt::Display for Plan {
    /// The steps as one canonical instruction, joined by `", then "`. `parse(&plan.to_string())` gives the plan
    /// back for every plan `parse` makes of LIBERO's instructions and for plans built from ordinary phrases
    /// (both tested); phrases whose own words read as particles or prepositions (`white back`, from `the white
    /// back of`) need not survive the trip.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, step) in self.steps.iter().enumerate() {
            if i > 0 {
                f.write_str(", then ")?;
            }
            write!(f, "{step}")?;
        }
        Ok(())
    }
}
