//! Tokens → clauses → (verb, items, prepositional phrases): the syntax, with no reference resolved yet.
//!
//! ```text
//! instruction := clause ( sep clause )*          sep := "," | "and" | "then" | "." (before a verb)
//! clause      := filler* verb [particle] item ( ("," | "and" | "then") item )* [particle]
//! item        := pronoun pp* | [quantifier] np pp* | pp+           (an item with no noun: the object is elided)
//! np          := det* word+ ( "of" det* word+ )*  ( "and" continues it only between colour/material adjectives )
//! pp          := ["not"] prep ( np | "it" | np "and" np (between) | position-word+ | nothing )
//! ```
//!
//! `and` therefore splits clauses only where a verb follows; elsewhere it joins items (`both the soup and the
//! sauce`), joins adjectives (`the yellow and white mug`), or closes `between the plate and the ramekin`. With no
//! `and`, a destination's landmark may still end before a gapped second item (`place white mug on plate chocolate
//! pudding to right`, `Cursor::gap_at`).

use crate::error::ParseError;
use crate::lexer::{COMMA, STOP};
use crate::lexicon::{
    is_determiner, is_filler, is_opener, particle_action, singular, verb_at, Action, Prep,
    PrepKind, Quantifier, VerbKind,
};
use crate::phrase::Cursor;
use crate::plan::Relation;

/// One clause: a verb and what it applies to.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Clause {
    /// Position in the instruction, from 0.
    pub index: usize,
    /// The verb as written (for error messages).
    pub verb: String,
    /// What the clause does.
    pub action: Action,
    /// The objects, each with its own prepositional phrases.
    pub items: Vec<Item>,
}

/// One object of a clause with the prepositional phrases that follow it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Item {
    /// The object.
    pub head: Head,
    /// The prepositional phrases, in order; which one is the destination is decided later, by the verb.
    pub pps: Vec<Pp>,
}

/// The object of an item.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Head {
    /// A noun phrase, normalised, meant `count` times (`both moka pots` → `["moka", "pot"]`, 2).
    Phrase { words: Vec<String>, count: usize },
    /// `it`.
    It,
    /// `them`, `they`.
    Them,
    /// No object written (`… and place on the plate`).
    Elided,
}

/// A prepositional phrase.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Pp {
    /// The preposition.
    pub prep: Prep,
    /// Its words, articles dropped (`on top of`), with a leading `not` if negated.
    pub text: Vec<String>,
    /// Whether it was negated (`not between …`): then it can only qualify, never be a destination.
    pub negated: bool,
    /// Whether a relative clause introduced it (`the bowl that is next to the ramekin`, marked `which` by the
    /// lexer): it qualifies the object before it, and is a destination only when no other phrase can be.
    pub relative: bool,
    /// What it relates to.
    pub land: Landmark,
}

impl Pp {
    /// The relation it names, when it can name a destination.
    pub fn relation(&self) -> Option<Relation> {
        match self.prep.kind {
            PrepKind::Rel(r) if !self.negated => Some(r),
            _ => None,
        }
    }
}

/// The landmark of a prepositional phrase.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Landmark {
    /// A noun phrase.
    Phrase(Vec<String>),
    /// `between A and B`.
    Pair(Vec<String>, Vec<String>),
    /// A bare position (`at the back`, `in the middle`).
    Position(Vec<String>),
    /// `it`, or nothing where a landmark was due (`put the bowl inside`).
    It,
    /// `to the right` with no `of`: the landmark is understood from context.
    Elided,
}

/// Splits the token stream into clauses: at sentence ends, and at `,`/`and`/`then` where a verb follows.
pub(crate) fn split_clauses(tokens: &[String]) -> Vec<Vec<String>> {
    let words: Vec<&str> = tokens.iter().map(String::as_str).collect();
    let mut clauses = Vec::new();
    let mut current: Vec<String> = Vec::new();
    let mut i = 0;
    while i < words.len() {
        let t = words[i];
        if t == STOP {
            clauses.push(std::mem::take(&mut current));
            i += 1;
            continue;
        }
        if t == COMMA || t == "and" || t == "then" {
            let mut j = i;
            while j < words.len()
                && (matches!(words[j], COMMA | "and" | "then") || is_start_filler(&words, j))
            {
                j += skip_len(&words, j);
            }
            if j < words.len() && verb_at(&words[j..]).is_some() {
                clauses.push(std::mem::take(&mut current));
                i = j;
                continue;
            }
        }
        current.push(t.to_string());
        i += 1;
    }
    clauses.push(current);
    clauses.retain(|c| !c.is_empty());
    clauses
}

fn is_start_filler(words: &[&str], i: usize) -> bool {
    is_filler(words[i])
        || is_opener(words[i])
        || crate::frame::is_leadin(words[i])
        || (words[i] == "after" && words.get(i + 1) == Some(&"that"))
}

fn skip_len(words: &[&str], i: usize) -> usize {
    if words[i] == "after" {
        2
    } else {
        1
    }
}

/// Parses one clause's tokens; `None` when it holds nothing but fillers and commas (`please.`).
pub(crate) fn parse_clause(
    index: usize,
    tokens: &[String],
    max_count: usize,
) -> Result<Option<Clause>, ParseError> {
    let mut words: Vec<&str> = tokens.iter().map(String::as_str).collect();
    // `the bowl or the mug` offers a choice; an `or` inside a description (`used for soup or cereal`) does not.
    let choice = words.windows(2).any(|w| {
        w[0] == "or"
            && (crate::lexicon::is_possessive_or_determiner(w[1])
                || matches!(w[1], "it" | "them")
                || crate::lexicon::quantifier(w[1]).is_some())
    });
    if choice || words.last() == Some(&"or") {
        return Err(ParseError::Disjunction { clause: index });
    }
    let mut start = 0;
    while start < words.len() && (is_start_filler(&words, start) || words[start] == COMMA) {
        start += skip_len(&words, start);
    }
    words.drain(..start.min(words.len()));
    // Fillers and determiners carry nothing for the plan wherever they sit; dropping them before parsing, rather
    // than skipping them on the way, keeps `the top a open` and `top open` the same phrase.
    // Which words had a determiner before them: `made of cocoa and milk` continues a description, `the can of
    // soup and the package of cheese` names two things.
    let mut det_before = Vec::with_capacity(words.len());
    let mut after_det = false;
    words.retain(|w| {
        let det = is_determiner(w);
        let keep = !is_filler(w) && !det;
        if keep {
            det_before.push(after_det);
            after_det = false;
        } else if det {
            after_det = true;
        }
        keep
    });
    if words.iter().all(|w| *w == COMMA) {
        return Ok(None);
    }
    let first = words.first().copied().unwrap_or("");
    let (kind, verb_len) = verb_at(&words).ok_or_else(|| ParseError::UnknownVerb {
        clause: index,
        word: first.to_string(),
    })?;
    let verb = words[..verb_len].join(" ");
    let mut cur = Cursor {
        words,
        det_before,
        at: verb_len,
        clause: index,
        kind,
        in_modifier: false,
        in_landmark: false,
        bare_object: false,
        gapped: false,
    };
    let mut particle: Option<Action> = None;
    if let Some(a) = cur.peek().and_then(|w| particle_action(kind, w)) {
        particle = Some(a);
        cur.at += 1;
    }
    let mut items = Vec::new();
    let mut quants = Vec::new();
    // Items read after a gapped landmark (`… on plate chocolate pudding to right`): no `and` joined them.
    let mut gapped = 0;
    loop {
        let (item, quant) = cur.item()?;
        items.push(item);
        quants.push(quant);
        // `place white mug on plate chocolate pudding to right`: the landmark ended before a gapped object, which
        // is the next item, placed by the same verb.
        if cur.gapped {
            gapped += 1;
            continue;
        }
        while let Some(p) = cur.particle_here() {
            particle = particle.or(p);
            cur.at += 1;
        }
        let before = cur.at;
        while cur
            .peek()
            .is_some_and(|w| w == COMMA || w == "and" || w == "then")
        {
            cur.at += 1;
        }
        if cur.peek().is_none() {
            break;
        }
        // `take the bowl off the stove and onto the plate`: a phrase after `and` goes on with the same object.
        if cur.at > before && crate::lexicon::prep_at(cur.rest()).is_some() {
            let more = cur.prep_phrases();
            if !more.is_empty() {
                if let Some(last) = items.last_mut() {
                    last.pps.extend(more);
                }
                while let Some(p) = cur.particle_here() {
                    particle = particle.or(p);
                    cur.at += 1;
                }
                if cur.peek().is_none() {
                    break;
                }
                continue;
            }
        }
        if cur.at == before {
            let words = cur.rest().join(" ");
            return Err(ParseError::TrailingWords {
                clause: index,
                words,
            });
        }
    }
    let action = match (kind, particle) {
        (VerbKind::Fixed(a), _) => a,
        // `slide the upper drawer and place the dish within`, `pull the drawer`: drawing a thing with nowhere to
        // send it opens it (a push still needs its destination).
        (VerbKind::Slide, None)
            if matches!(
                verb.as_str(),
                "slide" | "sliding" | "pull" | "pulling" | "drag"
            ) && items
                .iter()
                .all(|i| i.pps.iter().all(|p| p.relation().is_none())) =>
        {
            Action::Open
        }
        (VerbKind::Slide, p) => p.unwrap_or(Action::Push),
        // `secure it in the basket` places it; `secure the door`, with nowhere to put it, fastens it shut.
        (VerbKind::Secure, Some(a)) => a,
        // `secure the entryway to this compartment`: a `to` phrase says what the door leads to, not where it goes.
        (VerbKind::Secure, None)
            if items.iter().any(|i| {
                i.pps
                    .iter()
                    .any(|p| p.relation().is_some_and(|r| r != Relation::To))
            }) =>
        {
            Action::Transfer
        }
        (VerbKind::Secure, None) => Action::Close,
        (VerbKind::OnOff, Some(a)) => a,
        (VerbKind::OnOff, None) => {
            return Err(ParseError::MissingParticle {
                clause: index,
                verb,
                expected: "\"on\" or \"off\"",
            })
        }
    };
    apply_quantities(&mut items, &quants, gapped, max_count)?;
    Ok(Some(Clause {
        index,
        verb,
        action,
        items,
    }))
}

/// `both A and B` → one of each; `both moka pots` → two `moka pot`; `three bowls` → three `bowl`. `gapped` items
/// (placed beside a landmark, not joined by `and`) coordinate nothing: `put both bowls on plate chocolate pudding to
/// right` still moves two bowls.
fn apply_quantities(
    items: &mut [Item],
    quants: &[Option<Quantifier>],
    gapped: usize,
    max_count: usize,
) -> Result<(), ParseError> {
    let coordinated = items.len() > 1 + gapped;
    for (item, quant) in items.iter_mut().zip(quants) {
        let n = match quant {
            Some(Quantifier::Both) if coordinated => 1,
            Some(Quantifier::Both) => 2,
            Some(Quantifier::Count(n)) => *n,
            _ => 1,
        };
        if n > max_count {
            return Err(ParseError::TooManySteps {
                count: n,
                max: max_count,
            });
        }
        if let Head::Phrase { words, count } = &mut item.head {
            *count = n;
            if n > 1 {
                let head = words.iter().position(|w| w == "of").unwrap_or(words.len());
                if let Some(w) = head.checked_sub(1).and_then(|h| words.get_mut(h)) {
                    *w = singular(w);
                }
            }
        }
    }
    Ok(())
}
