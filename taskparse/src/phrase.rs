//! Noun phrases, prepositional phrases and items: the part of the grammar inside one clause.

use crate::error::ParseError;
use crate::grammar::{Head, Item, Landmark, Pp};
use crate::lexer::COMMA;
use crate::lexicon::{
    ends_phrase, is_conjunction, is_coordinable_adjective, is_determiner, is_empty_particle,
    is_position_word, particle_action, prep_at, quantifier, Action, Prep, PrepKind, Quantifier,
    VerbKind,
};
use crate::plan::Relation;

/// A cursor over one clause's words.
pub(crate) struct Cursor<'a> {
    /// The clause's words, verb first.
    pub words: Vec<&'a str>,
    /// For each word, whether a determiner stood before it (determiners are not among `words`).
    pub det_before: Vec<bool>,
    /// The next word to read.
    pub at: usize,
    /// The clause index, for errors.
    pub clause: usize,
    /// The verb's kind, which decides what counts as a particle.
    pub kind: VerbKind,
    /// Inside a describing phrase (`from cocoa and milk`, `for cooking and spreading`), where a bare `and`
    /// joins words of the description rather than objects.
    pub in_modifier: bool,
    /// Reading a landmark, where a colour after the head noun starts the next, unpunctuated object (`on the left
    /// plate yellow and white mug on the right plate`) rather than coordinating adjectives.
    pub in_landmark: bool,
    /// Whether the item being read is a noun phrase written with no determiner (`place white mug on …`): in such
    /// telegraphic text a gapped second object goes without one too ([`Cursor::gap_at`]).
    pub bare_object: bool,
    /// Set when the item just read ended its destination's landmark before a gapped object (`place white mug on
    /// plate chocolate pudding to right`): the clause reads that object as its next item, with no `and` before it.
    pub gapped: bool,
}

/// The length of a noun phrase's first noun with what comes before it and the `of` phrases after it: `plate` of
/// `plate chocolate pudding`, `white plate` of `white plate pudding`, `top of cabinet` of `top of cabinet box`;
/// `None` when no word of it is a noun (all colours, materials, sizes and positions).
fn first_noun_end(words: &[String]) -> Option<usize> {
    let of = |k: usize| words.get(k).is_some_and(|w| w == "of");
    let modifier = |w: &str| is_coordinable_adjective(w) || is_position_word(w) || w == "and";
    let mut k = 0;
    loop {
        // `top of …`: a position word before `of` is the noun.
        while k < words.len() && modifier(&words[k]) && !of(k + 1) {
            k += 1;
        }
        if k >= words.len() {
            return None;
        }
        k += 1;
        if !of(k) {
            return Some(k);
        }
        k += 1;
    }
}

/// Words after which a noun phrase is a description (`the dessert made of cocoa and milk`, `the can containing
/// letters and shapes`), so that a bare `and`/`or` continues it.
fn is_modifier_marker(word: &str) -> bool {
    matches!(
        word,
        "of" | "made"
            | "used"
            | "containing"
            | "featuring"
            | "holding"
            | "filled"
            | "designed"
            | "meant"
            | "intended"
            | "labeled"
            | "labelled"
            | "shaped"
            | "colored"
            | "coloured"
            // A relative clause's verb (`the vessel that holds beverages and has a white hue`).
            | "holds"
            | "has"
            | "contains"
            | "features"
    )
}

impl<'a> Cursor<'a> {
    pub(crate) fn peek(&self) -> Option<&'a str> {
        self.words.get(self.at).copied()
    }

    pub(crate) fn rest(&self) -> &[&'a str] {
        self.words.get(self.at..).unwrap_or(&[])
    }

    pub(crate) fn ends_phrase_after(&self, n: usize) -> bool {
        ends_phrase(&self.words, self.at + n) || self.words.get(self.at + n) == Some(&COMMA)
    }

    pub(crate) fn skip_determiners(&mut self) {
        while self.peek().is_some_and(is_determiner) {
            self.at += 1;
        }
    }

    /// A particle that ends the verb phrase here: one that changes the verb, or an empty one (`up`). A run of
    /// particles counts when the phrase ends after the run (`pick the plate back up`).
    pub(crate) fn particle_here(&self) -> Option<Option<Action>> {
        let is_particle = |w: &str| particle_action(self.kind, w).is_some() || is_empty_particle(w);
        let w = self.peek().filter(|w| is_particle(w))?;
        let mut n = 1;
        while self.words.get(self.at + n).is_some_and(|w| is_particle(w)) {
            n += 1;
        }
        if !self.ends_phrase_after(n) {
            return None;
        }
        Some(particle_action(self.kind, w))
    }

    /// Whether the lexer's relative mark stands here: `which` right before a preposition.
    pub(crate) fn relative_here(&self) -> bool {
        self.peek() == Some("which") && prep_at(self.rest().get(1..).unwrap_or(&[])).is_some()
    }

    /// `np := det* word+ ("of" det* word+)*`, with adjective coordination.
    pub(crate) fn noun_phrase(&mut self) -> Vec<String> {
        self.skip_determiners();
        let mut words: Vec<String> = Vec::new();
        while let Some(w) = self.peek() {
            if (w == "and" && self.adjective_coordination(&words))
                || (matches!(w, "and" | "or") && self.description_coordination(&words, w))
            {
                words.push(w.to_string());
                self.at += 1;
                continue;
            }
            if w == COMMA || is_conjunction(w) || matches!(w, "it" | "them" | "they" | "not") {
                break;
            }
            if w == "of" {
                if words.is_empty() {
                    break;
                }
                words.push(w.to_string());
                self.at += 1;
                self.skip_determiners();
                continue;
            }
            if prep_at(self.rest()).is_some()
                || self.relative_here()
                || (!words.is_empty() && self.particle_here().is_some())
            {
                break;
            }
            self.at += 1;
            if !is_determiner(w) {
                words.push(w.to_string());
            }
        }
        while words.last().is_some_and(|w| w == "of" || w == "and") {
            words.pop();
        }
        words
    }

    /// `made of cocoa and milk`, `soup or cereal`: a bare word after the conjunction continues a description;
    /// a determiner, pronoun, quantifier, verb or preposition after it starts something else.
    fn description_coordination(&self, so_far: &[String], conj: &str) -> bool {
        let Some(next) = self.words.get(self.at + 1).copied() else {
            return false;
        };
        let bare = next != COMMA
            && !is_determiner(next)
            && !self.det_before.get(self.at + 1).copied().unwrap_or(false)
            && !crate::lexicon::is_possessive_or_determiner(next)
            && quantifier(next).is_none()
            && !matches!(next, "it" | "them" | "they" | "not")
            && !is_conjunction(next)
            // `for displaying or storing items`: a gerund after `or` still describes.
            && (crate::lexicon::verb_at(&self.words[self.at + 1..]).is_none()
                || (conj == "or" && next.ends_with("ing")))
            && prep_at(&self.words[self.at + 1..]).is_none();
        let describing =
            conj == "or" || self.in_modifier || so_far.iter().any(|w| is_modifier_marker(w));
        !so_far.is_empty() && bare && describing
    }

    /// `yellow and white mug`, `that pretty yellow and white mug`: the word before `and` is a coordinable
    /// adjective, so is the word after it, and a head noun follows.
    fn adjective_coordination(&self, so_far: &[String]) -> bool {
        let next = self.words.get(self.at + 1).copied().unwrap_or("");
        let after = self.words.get(self.at + 2).copied().unwrap_or(COMMA);
        let adjectives = if self.in_landmark {
            so_far
                .iter()
                .all(|w| w == "and" || is_coordinable_adjective(w))
        } else {
            so_far.last().is_some_and(|w| is_coordinable_adjective(w))
        };
        !so_far.is_empty()
            && adjectives
            && is_coordinable_adjective(next)
            && after != COMMA
            && !ends_phrase(&self.words, self.at + 2)
    }

    /// Whether the noun phrase starting `n` words ahead has a singular head (its last word before `of` or the
    /// end of the phrase does not look plural).
    fn singular_head_after(&self, n: usize) -> bool {
        let mut k = self.at + n;
        let start = k;
        while k < self.words.len() && !self.ends_phrase_after(k - self.at) && self.words[k] != "of"
        {
            k += 1;
        }
        k > start && crate::lexicon::singular(self.words[k - 1]) == self.words[k - 1]
    }

    /// Zero or more prepositional phrases.
    pub(crate) fn prep_phrases(&mut self) -> Vec<Pp> {
        let mut pps = Vec::new();
        loop {
            match self.particle_here() {
                // `put the bowl back on the plate`: an empty particle, and the phrases go on after it.
                Some(None) => {
                    self.at += 1;
                    continue;
                }
                // `turn the stove on`: the clause takes the particle.
                Some(Some(_)) => break,
                None => {}
            }
            // `the bowl which next to the ramekin`: the lexer's mark of a reduced relative clause.
            let relative = self.relative_here();
            if relative {
                self.at += 1;
            }
            let negated = self.peek() == Some("not") && prep_at(&self.rest()[1..]).is_some();
            let start = self.at;
            if negated {
                self.at += 1;
            }
            let Some(prep) = prep_at(self.rest()) else {
                self.at = start - usize::from(relative);
                break;
            };
            let text: Vec<String> = self.words[start..self.at + prep.len]
                .iter()
                .filter(|w| !is_determiner(w))
                .map(|w| w.to_string())
                .collect();
            self.at += prep.len;
            // `used on burgers and fries`: after a describing participle even a spatial phrase describes.
            let after_marker = start > 0
                && is_modifier_marker(self.words[start - 1])
                && self.words[start - 1] != "of";
            let describing = !matches!(prep.kind, PrepKind::Rel(_)) || after_marker;
            let outer = self.in_modifier;
            self.in_modifier = outer || describing;
            let land_start = self.at;
            let mut land = self.landmark(prep);
            self.in_modifier = outer;
            // The item's first spatial phrase, at the top of a placing clause: where its landmark may end before a
            // gapped second object.
            let earlier_place = pps.iter().any(|p: &Pp| p.relation().is_some());
            let destination =
                !(relative || negated || describing || outer || self.in_landmark || earlier_place);
            if let (true, Landmark::Phrase(words)) = (destination, &mut land) {
                if let Some(k) = self.gap_at(prep, land_start, words) {
                    words.truncate(k);
                    self.at = land_start + k;
                    self.gapped = true;
                }
            }
            pps.push(Pp {
                prep,
                text,
                negated,
                relative,
                land,
            });
            if self.gapped {
                break;
            }
        }
        pps
    }

    /// Gapping with no punctuation: `place white mug on plate chocolate pudding to right`, `the mug goes on the
    /// plate the pudding to the right of it`. A placing verb's destination landmark (`words`, read from
    /// `self.words[start..]`) that runs on into a second noun phrase, followed by a direction whose landmark is
    /// left to context (`to right`, `to the right of it`, `to its right`), is two placements with one verb: the
    /// landmark, and the second object placed by the direction, which names the landmark just said. Returns where
    /// the landmark ends, as a length of `words`.
    ///
    /// Where the second object starts: at a determiner inside the run (`plate the pudding`); with none, and only
    /// when the placed object has no determiner either (`white mug`, so the text drops them), after the
    /// landmark's first noun (its first word that is no colour, material, size or position word, and the `of`
    /// phrases after it: `plate`, `top of cabinet`), when at least two words follow it. No noun lexicon says where
    /// a compound ends, so the landmark stays whole with a determiner before the object and none in the run (`put
    /// the mug on the kitchen table to the right`) and with one word after its first noun (`place mug on kitchen
    /// table to right`), and a run of one noun (`on the plate to the right`) is always one landmark, the direction
    /// its qualifier.
    fn gap_at(&self, prep: Prep, start: usize, words: &[String]) -> Option<usize> {
        let placing = matches!(
            self.kind,
            VerbKind::Fixed(Action::Transfer) | VerbKind::Slide
        );
        let spatial = matches!(prep.kind, PrepKind::Rel(r) if r != Relation::Between);
        // The direction after the landmark, with its own landmark understood (`to right`) or `it`.
        let rest = self.words.get(start + words.len()..).unwrap_or(&[]);
        let direction = prep_at(rest).filter(|p| {
            matches!(p.kind, PrepKind::Rel(r) if r.is_directional())
                && (p.elided || matches!(rest.get(p.len).copied(), Some("it" | "them")))
        });
        // `words` ends where the cursor does (no trailing `of`/`and` was dropped), so the direction follows it.
        if !placing || !spatial || direction.is_none() || self.at != start + words.len() {
            return None;
        }
        let modifier = |w: &str| is_coordinable_adjective(w) || is_position_word(w) || w == "and";
        let det_at = (1..words.len()).find(|&k| {
            self.det_before.get(start + k).copied().unwrap_or(false)
                && !matches!(words[k - 1].as_str(), "of" | "and")
                && !matches!(words[k].as_str(), "of" | "and")
        });
        // Without a determiner, a one-word tail is the head of a compound landmark (`kitchen table`, `cabinet top`:
        // English compounds end in their head), not an object of its own.
        let k = det_at.or_else(|| {
            self.bare_object
                .then(|| first_noun_end(words))
                .flatten()
                .filter(|&k| words.len() >= k + 2)
        })?;
        // Both halves name a thing: a word that is no modifier, no `of`, and (for the object) no part of a side.
        let names = |ws: &[String]| {
            ws.iter()
                .any(|w| !modifier(w) && w != "of" && !crate::lexicon::is_side_noun(w))
        };
        (k < words.len() && names(&words[..k]) && names(&words[k..])).then_some(k)
    }

    fn landmark(&mut self, prep: Prep) -> Landmark {
        if prep.elided {
            return Landmark::Elided;
        }
        if let Some("it" | "them") = self.peek() {
            self.at += 1;
            return Landmark::It;
        }
        // `from next to the ramekin`: a source given by where it is; the inner phrase is the landmark.
        if prep.kind == PrepKind::From {
            if let Some(inner) = prep_at(self.rest()).filter(|p| matches!(p.kind, PrepKind::Rel(_)))
            {
                let mut words: Vec<String> = self.rest()[..inner.len]
                    .iter()
                    .filter(|w| !is_determiner(w))
                    .map(|w| w.to_string())
                    .collect();
                self.at += inner.len;
                let np = self.noun_phrase();
                if !np.is_empty() {
                    words.extend(np);
                    return Landmark::Phrase(words);
                }
            }
        }
        // A bare position: det* position-word+ then the end of the phrase.
        let mut j = self.at;
        while self.words.get(j).is_some_and(|w| is_determiner(w)) {
            j += 1;
        }
        let mut k = j;
        while self.words.get(k).is_some_and(|w| is_position_word(w)) {
            k += 1;
        }
        if k > j && (ends_phrase(&self.words, k) || self.words.get(k) == Some(&COMMA)) {
            let words = self.words[j..k].iter().map(|w| w.to_string()).collect();
            self.at = k;
            return Landmark::Position(words);
        }
        let outer_landmark = self.in_landmark;
        self.in_landmark = true;
        let first = self.noun_phrase();
        self.in_landmark = outer_landmark;
        if first.is_empty() {
            return Landmark::It;
        }
        if prep.kind == PrepKind::Rel(Relation::Between) {
            let save = self.at;
            // `between the dish used for serving food and the ramekin`: the first landmark's describing phrases
            // come before the `and`.
            let mut first = first.clone();
            let outer = self.in_modifier;
            self.in_modifier = true;
            // One describing preposition and a bare noun phrase at a time (no nested phrases, so nothing here
            // is parsed twice when the `and` never comes).
            while self.peek() != Some("and") {
                let Some(p) = prep_at(self.rest()).filter(|p| !matches!(p.kind, PrepKind::Rel(_)))
                else {
                    break;
                };
                let text: Vec<String> =
                    self.rest()[..p.len].iter().map(|w| w.to_string()).collect();
                self.at += p.len;
                let words = self.noun_phrase();
                if words.is_empty() {
                    break;
                }
                if p.kind != PrepKind::Purpose {
                    first.extend(text);
                    first.extend(words);
                }
            }
            self.in_modifier = outer;
            if self.peek() == Some("and") {
                self.at += 1;
                let second = self.noun_phrase();
                if !second.is_empty() {
                    return Landmark::Pair(first, second);
                }
            }
            self.at = save;
        }
        Landmark::Phrase(first)
    }

    /// `item := pronoun pp* | [quantifier] np pp* | pp+`; returns the item and the quantifier it carried.
    pub(crate) fn item(&mut self) -> Result<(Item, Option<Quantifier>), ParseError> {
        self.skip_determiners();
        self.gapped = false;
        self.bare_object = self.peek().is_some_and(|w| {
            !matches!(w, "it" | "them" | "they")
                && prep_at(self.rest()).is_none()
                && !self.det_before.get(self.at).copied().unwrap_or(false)
        });
        let mut quant = None;
        let head = match self.peek() {
            None => Head::Elided,
            Some("it") => {
                self.at += 1;
                Head::It
            }
            Some("them" | "they") => {
                self.at += 1;
                Head::Them
            }
            Some(_) if prep_at(self.rest()).is_some() => Head::Elided,
            Some(w) => {
                // `all the cream cheese`: `all` of one thing (a singular head) is that thing, once.
                let all_of_one = w == "all" && self.singular_head_after(1);
                if let Some(q) = quantifier(w).filter(|_| !all_of_one) {
                    if q == Quantifier::Unbounded || q == Quantifier::Count(0) {
                        return Err(ParseError::UnsupportedQuantity {
                            clause: self.clause,
                            word: w.to_string(),
                        });
                    }
                    // A count only before a noun (`one bowl`), not as a noun itself, and only once:
                    // `one two …` is a name, not two counts.
                    let next_is_count = self
                        .words
                        .get(self.at + 1)
                        .is_some_and(|n| quantifier(n).is_some());
                    if !self.ends_phrase_after(1) && !next_is_count {
                        quant = Some(q);
                        self.at += 1;
                        if self.peek() == Some("of") {
                            self.at += 1;
                        }
                    }
                }
                if all_of_one {
                    self.at += 1;
                }
                let words = self.noun_phrase();
                if words.is_empty() {
                    Head::Elided
                } else {
                    Head::Phrase { words, count: 1 }
                }
            }
        };
        let pps = self.prep_phrases();
        Ok((Item { head, pps }, quant))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grammar::{parse_clause, Clause};
    use crate::{parse, Step};

    fn words(s: &str) -> Vec<String> {
        s.split(' ').map(String::from).collect()
    }

    fn clause(s: &str) -> Clause {
        let tokens = crate::lexer::tokenize(s);
        match parse_clause(0, &tokens, crate::MAX_STEPS) {
            Ok(Some(c)) => c,
            other => panic!("{s:?}: {other:?}"),
        }
    }

    /// Each item's head and its destination phrase's landmark, as text.
    fn items(s: &str) -> Vec<(String, String)> {
        clause(s)
            .items
            .iter()
            .map(|i| {
                let head = match &i.head {
                    Head::Phrase { words, .. } => words.join(" "),
                    other => format!("{other:?}"),
                };
                let land = match i.pps.first().map(|p| &p.land) {
                    Some(Landmark::Phrase(w)) => w.join(" "),
                    Some(other) => format!("{other:?}"),
                    None => String::new(),
                };
                (head, land)
            })
            .collect()
    }

    fn pair(head: &str, land: &str) -> (String, String) {
        (head.to_string(), land.to_string())
    }

    #[test]
    fn a_landmark_first_noun_ends_after_its_modifiers_and_of_phrases() {
        assert_eq!(first_noun_end(&words("plate chocolate pudding")), Some(1));
        assert_eq!(
            first_noun_end(&words("white plate chocolate pudding")),
            Some(2)
        );
        assert_eq!(first_noun_end(&words("left plate yellow mug")), Some(2));
        assert_eq!(first_noun_end(&words("top of cabinet box")), Some(3));
        assert_eq!(first_noun_end(&words("yellow and white")), None);
    }

    #[test]
    fn a_landmark_running_into_a_gapped_object_ends_before_it() {
        // Telegraphic text: no determiner before the object, none before the second one.
        assert_eq!(
            items("place white mug on plate chocolate pudding to right"),
            [
                pair("white mug", "plate"),
                pair("chocolate pudding", "Elided")
            ]
        );
        // A determiner inside the run marks where the second object starts, whatever the first object had.
        assert_eq!(
            items("put the mug on the plate the pudding to the right of it"),
            [pair("mug", "plate"), pair("pudding", "It")]
        );
        assert_eq!(
            items("put the mug on the white plate the pudding to its right"),
            [pair("mug", "white plate"), pair("pudding", "It")]
        );
    }

    #[test]
    fn a_landmark_with_no_sign_of_a_second_object_stays_whole() {
        // One noun: the direction qualifies the landmark.
        assert_eq!(
            items("put the mug on the plate to the right"),
            [pair("mug", "plate")]
        );
        // A determiner before the object and none in the run: the run is one compound.
        assert_eq!(
            items("put the mug on the kitchen table chocolate pudding to the right"),
            [pair("mug", "kitchen table chocolate pudding")]
        );
        // One word after the first noun is the head of a compound, not an object.
        assert_eq!(
            items("place mug on kitchen table to right"),
            [pair("mug", "kitchen table")]
        );
        // A direction with a landmark of its own, a non-placing verb, a position word after the noun.
        assert_eq!(
            items("place mug on plate chocolate pudding to the right of the bowl"),
            [pair("mug", "plate chocolate pudding")]
        );
        assert_eq!(
            items("pick up white mug on plate chocolate pudding to right").len(),
            1
        );
        assert_eq!(
            items("place mug on plate left side to right"),
            [pair("mug", "plate left side")]
        );
    }

    #[test]
    fn a_gapped_object_is_placed_by_the_same_verb_beside_the_landmark() {
        let pp = |object: &str, target: &str, relation| Step::PickPlace {
            object: object.into(),
            target: target.into(),
            relation,
        };
        assert_eq!(
            parse("place white mug on plate chocolate pudding to right").map(|p| p.steps),
            Ok(vec![
                pp("white mug", "plate", Relation::On),
                pp("chocolate pudding", "plate", Relation::RightOf)
            ])
        );
        // A stated goal reads the same once it is its command.
        assert_eq!(
            parse("white mug goes on the plate chocolate pudding to the right of it")
                .map(|p| p.steps),
            Ok(vec![
                pp("white mug", "plate", Relation::On),
                pp("chocolate pudding", "plate", Relation::RightOf)
            ])
        );
        // `both` still counts the first object: the gapped one is not coordinated with it.
        assert_eq!(
            parse("put both bowls on plate chocolate pudding to right").map(|p| p.steps.len()),
            Ok(3)
        );
        // Whatever follows the gapped placement goes on as before.
        assert_eq!(
            parse("put the mug on the plate the pudding to its left and close the drawer")
                .map(|p| p.steps.len()),
            Ok(3)
        );
    }
}
