//! The things a dropped preamble talks about, kept as antecedents for the command after it.
//!
//! `The ketchup belongs with the condiments please pick it up`: the plan drops `The ketchup belongs with the
//! condiments` (nothing in it is a command), but the `it` of `pick it up` is the ketchup. This module reads the
//! noun phrases of such a stretch without a verb lexicon, from the closed-class words around them, and says which
//! of them may be what a later `it` or `them` names:
//! - a phrase starts after a determiner, a preposition or the start, and runs over open-class words up to a
//!   closed-class one (pronoun, auxiliary, modal, conjunction, preposition, adverb), a verb the parser knows, or
//!   a word that can only be a verb where it stands: right after a pronoun or an auxiliary (`we need`, `cant
//!   reach`, `to organize`), an `-ed`/`-ing` form not after a determiner (`I noticed`, `After washing`), or a
//!   third-person `-s` form right after a singular noun (`the bowl needs`, `the butter melts`);
//! - a phrase is an antecedent for a moved object when it is the subject or object of the stretch, singular
//!   (`it` cannot be `the condiments`), and not an event noun (`needs relocation`); the predicate of a copula
//!   (`is part of our list`, `looks empty`) is not a new thing, and the object of a non-spatial preposition
//!   (`for our meal`, `with the condiments`, `as your next task`) is not one either, unless the preposition is
//!   a verb's particle (`calls for the bowl`);
//! - the landmark of a spatial preposition (`belongs in the basket`, `closer to the heat`) is a place, which a
//!   later `inside` or `open it` may name but a moved `it` does not; a spatial phrase right after a noun phrase
//!   qualifies it (`the black bowl on the cookie box`) and stays part of it.

use crate::lexer::COMMA;
use crate::lexicon::{
    is_conjunction, is_copula, is_filler, is_opener, is_possessive_or_determiner, is_subordinator,
    prep_at, quantifier, singular, verb_at, PrepKind,
};

/// A noun phrase of a dropped stretch of words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Mention {
    /// Its words, determiners dropped, qualifiers kept (`black bowl on cookie box`).
    pub words: Vec<String>,
    /// Whether it is where something is or goes (the landmark of a spatial preposition) rather than a thing.
    pub place: bool,
    /// Phrases joined by `and` share a group (`the alphabet soup and cream cheese box`), which `them` names.
    pub group: usize,
}

/// Pronouns, auxiliaries, modals and other closed-class words that never sit inside a noun phrase.
fn is_closed(word: &str) -> bool {
    matches!(
        word,
        "i" | "me"
            | "we"
            | "us"
            | "you"
            | "he"
            | "him"
            | "she"
            | "it"
            | "they"
            | "them"
            | "mine"
            | "ours"
            | "yours"
            | "am"
            | "was"
            | "were"
            | "been"
            | "being"
            | "will"
            | "would"
            | "can"
            | "could"
            | "should"
            | "shall"
            | "may"
            | "might"
            | "must"
            | "do"
            | "does"
            | "did"
            | "has"
            | "have"
            | "had"
            | "not"
            | "no"
            | "yes"
            | "dont"
            | "to"
            | "there"
            | "here"
            | "very"
            | "too"
            | "quite"
            | "really"
            | "still"
            | "already"
            | "today"
            | "yesterday"
            | "tomorrow"
            | "tonight"
            | "soon"
            | "later"
            | "let"
            | "what"
            | "which"
            | "who"
            | "one"
            | "ones"
            | "hey"
            | "hi"
            | "hello"
            | "thanks"
    ) || is_copula(word)
        || is_conjunction(word)
        || is_subordinator(word)
        || is_filler(word)
        || is_opener(word)
        || crate::frame::is_leadin(word)
        || word == COMMA
}

/// Words after which the next word is a verb (`we need`, `cant reach`, `to organize`, `will love`).
fn verb_follows(word: &str) -> bool {
    matches!(
        word,
        "i" | "we"
            | "you"
            | "they"
            | "will"
            | "would"
            | "can"
            | "could"
            | "should"
            | "may"
            | "might"
            | "must"
            | "not"
            | "to"
            | "dont"
            | "do"
            | "does"
            | "did"
            | "let"
    )
}

/// A copula-like verb whose complement describes its subject (`is ready`, `looks empty`, `seems stuck`).
fn is_linking(word: &str) -> bool {
    is_copula(word)
        || matches!(
            word,
            "am" | "was"
                | "were"
                | "looks"
                | "look"
                | "looking"
                | "appears"
                | "seems"
                | "seem"
                | "gets"
                | "getting"
                | "becomes"
                | "feels"
        )
}

/// Degree, time and manner adverbs that may stand between a linking verb and its complement.
fn is_adverb(word: &str) -> bool {
    matches!(
        word,
        "too" | "very" | "quite" | "really" | "still" | "already" | "so" | "not" | "now" | "just"
    ) || is_filler(word)
        || (word.len() > 4 && word.ends_with("ly"))
}

/// A noun that names an event or a state, not a thing (`relocation`, `adjustment`).
fn is_event_noun(word: &str) -> bool {
    word.len() > 5 && (word.ends_with("tion") || word.ends_with("sion") || word.ends_with("ment"))
}

fn looks_plural(word: &str) -> bool {
    singular(word) != word
}

/// Whether `words[i]` can only be a verb where it stands.
fn verb_here(words: &[&str], i: usize) -> bool {
    let w = words[i];
    let prev = i.checked_sub(1).map(|j| words[j]);
    if prev.is_some_and(is_possessive_or_determiner) {
        return false;
    }
    if prev.is_some_and(verb_follows) {
        return true;
    }
    let after_prep = i > 0 && prep_at(&words[i - 1..]).is_some_and(|p| p.len == 1);
    if verb_at(&words[i..]).is_some() && !after_prep {
        return true;
    }
    let long = w.len() > 4;
    if long && (w.ends_with("ed") || w.ends_with("ly")) {
        return true;
    }
    if long && w.ends_with("ing") && !after_prep {
        return true;
    }
    // `the bowl needs`, `the butter melts`: an `-s` form right after a singular noun.
    let after_noun = prev.is_some_and(|p| !is_closed(p) && !looks_plural(p) && !after_prep);
    after_noun && looks_plural(w)
}

/// The noun phrases of `words` (a preamble), in order.
pub(crate) fn mentions(words: &[&str]) -> Vec<Mention> {
    let mut out: Vec<Mention> = Vec::new();
    let mut group = 0;
    let mut i = 0;
    // What the word before the phrase being read was: a linking verb makes the phrase a predicate.
    let mut after_link = false;
    // The preposition the phrase being read is the landmark of, and whether that preposition qualifies the phrase
    // just read.
    let mut prep: Option<(PrepKind, bool)> = None;
    // Whether the last thing read was a noun phrase (so a preposition now qualifies it, an `and` joins another).
    let mut last_np: Option<usize> = None;
    let mut joined = false;
    let mut prep_text: Vec<String> = Vec::new();
    let mut between_open = false;
    while i < words.len() {
        let w = words[i];
        // `to organize`, `to be moved`: an infinitive, not a place.
        let infinitive = w == "to"
            && words.get(i + 1).is_some_and(|n| {
                !is_possessive_or_determiner(n) && prep_at(&words[i + 1..]).is_none()
            });
        if let Some(p) = prep_at(&words[i..]).filter(|_| !infinitive) {
            // `the bowl on the box` qualifies the bowl; `the plate at the front of the stove` more likely says
            // where it should be, so a directional relation names a place of its own.
            let qualifies =
                last_np.is_some() && matches!(p.kind, PrepKind::Rel(r) if !r.is_directional());
            prep_text = words[i..i + p.len]
                .iter()
                .filter(|w| !is_possessive_or_determiner(w))
                .map(|w| w.to_string())
                .collect();
            between_open = p.kind == PrepKind::Rel(crate::plan::Relation::Between);
            prep = Some((p.kind, qualifies));
            i += p.len;
            continue;
        }
        // `between the plate and the ramekin`: the `and` closes the pair, inside the qualifier.
        if w == "and" && between_open {
            between_open = false;
            // The pair's second landmark: inside the qualifier when the pair qualifies a thing, else a place of
            // its own (`the bowl is between the plate and ramekin`).
            let qualifying = last_np.and_then(|k| out.get(k)).is_some_and(|m| !m.place);
            if qualifying {
                if let Some(m) = last_np.and_then(|k| out.get_mut(k)) {
                    m.words.push(w.to_string());
                }
            }
            prep = Some((PrepKind::Rel(crate::plan::Relation::Between), qualifying));
            i += 1;
            continue;
        }
        if w == "and" && last_np.is_some() {
            joined = true;
            i += 1;
            continue;
        }
        if is_possessive_or_determiner(w) {
            i += 1;
            continue;
        }
        if is_closed(w) || verb_here(words, i) {
            // `is too far back`, `is still out`: adverbs keep the predicate going.
            after_link = is_linking(w) || (after_link && is_adverb(w));
            prep = None;
            last_np = None;
            joined = false;
            i += 1;
            continue;
        }
        // A noun phrase: open-class words, with `of` phrases.
        let start = i;
        let mut np: Vec<String> = Vec::new();
        while i < words.len() {
            let w = words[i];
            if w == "of" && !np.is_empty() {
                np.push(w.to_string());
                i += 1;
                while words.get(i).is_some_and(|w| is_possessive_or_determiner(w)) {
                    i += 1;
                }
                continue;
            }
            if is_closed(w)
                || is_possessive_or_determiner(w)
                || prep_at(&words[i..]).is_some()
                || (i > start && verb_here(words, i))
            {
                break;
            }
            np.push(w.to_string());
            i += 1;
        }
        while np.last().is_some_and(|w| w == "of") {
            np.pop();
        }
        // `the 2018 merlot`, `two bowls`: a leading number counts or dates the thing; a later `it` names the thing.
        while np.len() > 1 && quantifier(&np[0]).is_some() {
            np.remove(0);
        }
        if np.is_empty() {
            // Nothing but `of`: no phrase, and the word is passed.
            i = i.max(start + 1);
            prep = None;
            last_np = None;
            continue;
        }
        let head = np
            .iter()
            .position(|w| w == "of")
            .map_or(np.last(), |h| h.checked_sub(1).and_then(|h| np.get(h)))
            .cloned()
            .unwrap_or_default();
        match prep.take() {
            // A qualifier's landmark is part of the phrase it qualifies.
            Some((_, true)) => {
                if let Some(m) = last_np.and_then(|k| out.get_mut(k)) {
                    m.words.append(&mut prep_text);
                    m.words.extend(np);
                }
                continue;
            }
            Some((PrepKind::Rel(_), false)) => {
                group += 1;
                out.push(Mention {
                    words: np,
                    place: true,
                    group,
                });
                last_np = Some(out.len() - 1);
            }
            // `for our meal`, `with the condiments`, `as your next task`: no thing the command acts on.
            Some((kind, false))
                if !matches!(kind, PrepKind::Purpose | PrepKind::With)
                    || !particle_object(words, start) =>
            {
                last_np = None;
            }
            _ if after_link || is_event_noun(&head) || looks_plural(&head) => {
                last_np = None;
            }
            _ => {
                if !joined {
                    group += 1;
                }
                out.push(Mention {
                    words: np,
                    place: false,
                    group,
                });
                last_np = Some(out.len() - 1);
            }
        }
        after_link = false;
        joined = false;
    }
    out
}

/// Whether the phrase at `start` follows `<verb> for` (`calls for the bowl`), where `for` is the verb's particle.
fn particle_object(words: &[&str], start: usize) -> bool {
    let mut j = start;
    while j > 0 && is_possessive_or_determiner(words[j - 1]) {
        j -= 1;
    }
    if j >= 2 && words[j - 1] == "for" && verb_here(words, j - 2) && !is_linking(words[j - 2]) {
        return true;
    }
    // `the basket is ready except for the soup and the box`: what is missing is a thing, too.
    if j >= 2 && words[j - 1] == "for" && words[j - 2] == "except" {
        return true;
    }
    // `after you finish with the bowl`, `once you are done with the mug`: a subject's verb takes `with` as its
    // particle, and the phrase is the thing it acts on.
    j >= 3
        && words[j - 1] == "with"
        && verb_here(words, j - 2)
        && matches!(words[j - 3], "you" | "we" | "i" | "are" | "am")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn things(s: &str) -> Vec<String> {
        let words: Vec<&str> = s.split(' ').collect();
        mentions(&words)
            .into_iter()
            .map(|m| format!("{}{}", if m.place { "@" } else { "" }, m.words.join(" ")))
            .collect()
    }

    #[test]
    fn subjects_and_objects_are_things_places_are_places() {
        assert_eq!(
            things("the ketchup belongs with the condiments"),
            ["ketchup"]
        );
        assert_eq!(things("the black bowl needs relocation"), ["black bowl"]);
        assert_eq!(
            things("the plate needs to be closer to the heat"),
            ["plate", "@heat"]
        );
        assert_eq!(
            things("the recipe calls for the black bowl"),
            ["recipe", "black bowl"]
        );
        assert_eq!(things("the recipe calls for milk"), ["recipe", "milk"]);
        assert_eq!(things("i love bbq sauce"), ["bbq sauce"]);
        assert_eq!(
            things("the bbq sauce is essential for our meal"),
            ["bbq sauce"]
        );
        assert_eq!(
            things("the butter is part of our ingredients list"),
            ["butter"]
        );
        assert_eq!(things("the basket is ready now"), ["basket"]);
        assert_eq!(
            things("remember that black bowl we used yesterday"),
            ["black bowl"]
        );
        assert_eq!(
            things("in the kitchen you will find a black bowl on the wooden cabinet"),
            ["@kitchen", "black bowl on wooden cabinet"]
        );
        assert_eq!(
            things("the bowl goes in the top drawer"),
            ["bowl", "@top drawer"]
        );
        assert_eq!(things("after washing the plate"), ["plate"]);
        assert_eq!(
            things("the black bowl between the plate and ramekin needs to be moved"),
            ["black bowl between plate and ramekin"]
        );
        assert_eq!(
            things("for perfect ribs we will need the bbq sauce"),
            ["bbq sauce"]
        );
    }

    #[test]
    fn coordinated_phrases_share_a_group() {
        let words: Vec<&str> = "the alphabet soup and cream cheese box are on the counter"
            .split(' ')
            .collect();
        let m = mentions(&words);
        assert_eq!(m.len(), 3);
        assert_eq!(m[0].group, m[1].group);
        assert!(m[2].place && m[2].group != m[1].group);
    }
}
