//! Placements said once and meant again: `there`, `do this with X`, `so does X`, `fill X with …`, and a `with` phrase
//! that carries a direction of its own.

use super::*;

/// `… on the plate with the pudding to its right` → `… on the plate and put the pudding to the right of it`: a
/// thing given with `with` and a direction of its own is one more placement.
pub(crate) fn with_placement(mut tokens: Vec<String>) -> Vec<String> {
    let words = strs(&tokens);
    let Some(with) = (1..words.len()).find(|&j| words[j] == "with") else {
        return tokens;
    };
    let end = (with + 1..words.len())
        .find(|&j| boundary_at(&words, j))
        .unwrap_or(words.len());
    // In the clause of the `with`: `… atop the dish and place the dessert with a rich flavor to the right of …`
    // gives the dessert, not the flavor, its direction.
    let clause_start = (0..with)
        .rev()
        .find(|&j| boundary_at(&words, j))
        .map_or(0, |j| j + 1);
    let placed_before = (clause_start..with)
        .any(|j| prep_at(&words[j..]).is_some_and(|p| matches!(p.kind, PrepKind::Rel(_))));
    let direction = (with + 2..end).find(|&k| {
        prep_at(&words[k..])
            .is_some_and(|p| matches!(p.kind, PrepKind::Rel(r) if r.is_directional()))
    });
    let (Some(k), true) = (direction, placed_before) else {
        return tokens;
    };
    // The thing: words between `with` and the direction, none of them a preposition or a verb.
    if (with + 1..k).any(|j| prep_at(&words[j..]).is_some() || command_at(&words, j)) {
        return tokens;
    }
    tokens.splice(with..with + 1, ["and", "put"].map(String::from));
    tokens
}

/// `fill the basket with the soup and the sauce` → `put the soup and the sauce in the basket`: filling a
/// container with things puts them in it.
pub(crate) fn filling(mut tokens: Vec<String>) -> Vec<String> {
    let words = strs(&tokens);
    let Some(f) = (0..words.len()).find(|&i| {
        matches!(words[i], "fill" | "filling")
            && words
                .get(i + 1)
                .is_some_and(|n| is_possessive_or_determiner(n) || *n == "it")
    }) else {
        return tokens;
    };
    let Some(with) = (f + 2..words.len())
        .take_while(|&j| !matches!(words[j], COMMA | STOP | "and" | "then"))
        .find(|&j| words[j] == "with")
    else {
        return tokens;
    };
    let end = (with + 1..words.len())
        .find(|&j| boundary_at(&words, j) || matches!(words[j], COMMA | STOP))
        .unwrap_or(words.len());
    if end == with + 1 {
        return tokens;
    }
    let mut replacement: Vec<String> = vec!["put".to_string()];
    replacement.extend(tokens[with + 1..end].iter().cloned());
    replacement.push("in".to_string());
    replacement.extend(tokens[f + 1..with].iter().cloned());
    tokens.splice(f..end, replacement);
    tokens
}

/// `The bowl belongs in the basket please put it there`: `there` stands for the place last named, and is
/// replaced by its prepositional phrase (`in the basket`); existential `there is` stays.
pub(crate) fn there_as_place(tokens: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(tokens.len());
    let mut last_place: Option<Vec<String>> = None;
    // `The basket looks empty … place it there`: with no place named, the thing a statement is about.
    let mut subject: Option<Vec<String>> = None;
    let mut i = 0;
    while i < tokens.len() {
        let words = strs(&tokens);
        if let Some(j) = whole_place_end(&words, i) {
            last_place = Some(tokens[i..j].to_vec());
        }
        let opens = i == 0 || words[i - 1] == STOP;
        if opens && subject.is_none() && crate::lexicon::is_article(words[i]) {
            let verb = (i + 2..words.len().min(i + 6))
                .take_while(|&k| !is_closed_class(words[k - 1]) || k == i + 1)
                .find(|&k| {
                    is_copula(words[k]) || matches!(words[k], "looks" | "seems" | "appears")
                });
            if let Some(k) = verb {
                if (i + 1..k).all(|j| !is_closed_class(words[j]) && verb_at(&words[j..]).is_none())
                {
                    // `The bowls spot is the bottom drawer`: a predicate noun names the place itself.
                    let predicate = words
                        .get(k + 1)
                        .is_some_and(|d| crate::lexicon::is_article(d))
                        .then(|| {
                            let end = (k + 2..words.len())
                                .find(|&j| {
                                    is_closed_class(words[j])
                                        || is_possessive_or_determiner(words[j])
                                        || command_at(&words, j)
                                })
                                .unwrap_or(words.len());
                            tokens[k + 1..end].to_vec()
                        })
                        .filter(|p| p.len() > 1);
                    subject = predicate.or_else(|| Some(tokens[i..k].to_vec()));
                }
            }
        }
        let existential = matches!(words.get(i + 1), Some(&("is" | "are" | "was")));
        if words[i] == "there" && !existential {
            if let Some(place) = &last_place {
                out.extend(place.iter().cloned());
                i += 1;
                continue;
            }
            if let Some(s) = &subject {
                out.push("in".to_string());
                out.extend(s.iter().cloned());
                i += 1;
                continue;
            }
        }
        out.push(tokens[i].clone());
        i += 1;
    }
    out
}

/// [`place_end`] from the start of a preposition only: `next to the plate` is one phrase, not `to the plate`.
fn whole_place_end(words: &[&str], i: usize) -> Option<usize> {
    let inside = i > 0 && prep_at(&words[i - 1..]).is_some_and(|p| p.len > 1);
    place_end(words, i).filter(|_| !inside)
}

/// Where the spatial phrase starting at `words[i]` ends: the preposition, then determiners and words up to what
/// cannot be in a noun phrase; `None` when none starts there or it names no landmark.
pub(super) fn place_end(words: &[&str], i: usize) -> Option<usize> {
    let p = prep_at(&words[i..]).filter(|p| matches!(p.kind, PrepKind::Rel(_)) && !p.elided)?;
    let mut j = i + p.len;
    while j < words.len()
        && !(words[j] == COMMA
            || words[j] == STOP
            || crate::lexicon::is_conjunction(words[j])
            || is_filler(words[j])
            || is_subordinator(words[j])
            || matches!(
                words[j],
                "it" | "them" | "there" | "not" | "could" | "would" | "today" | "please"
            )
            || prep_at(&words[j..]).is_some()
            || command_at(words, j))
    {
        j += 1;
    }
    (j > i + p.len).then_some(j)
}

/// `We place bowls on plates. Please do this with the black bowl`, `… requires bowls on plates. Move the black
/// bowl accordingly` → `put the black bowl on plate`, `move the black bowl on plate`: a pro-verb (`do this with
/// X`, `implement that with X`) or `accordingly` repeats the placement last stated, with its landmark in the
/// singular since one thing is placed. Phrases of X's own qualify it (marked as a relative, `which`), and a
/// clause with a subject of its own after X (`you see nearby`) goes.
pub(crate) fn pro_verb_placement(mut tokens: Vec<String>) -> Vec<String> {
    let mut last_place: Option<Vec<String>> = None;
    // The bare noun run right before the last place (`requires putting bowls on cabinet tops`), for `comply`.
    let mut last_object: Vec<String> = Vec::new();
    let mut i = 0;
    while i < tokens.len() {
        let words = strs(&tokens);
        if let Some(j) = whole_place_end(&words, i) {
            last_place = Some(tokens[i..j].to_vec());
            let mut k = i;
            while k > 0
                && !is_closed_class(words[k - 1])
                && !is_possessive_or_determiner(words[k - 1])
                && !is_copula(words[k - 1])
                && !matches!(
                    words[k - 1],
                    STOP | "requires" | "require" | "recommends" | "needs"
                )
                && verb_at(&words[k - 1..]).is_none()
            {
                k -= 1;
            }
            last_object = tokens[k..i].to_vec();
        }
        // `… requires putting bowls on cabinet tops please comply`: complying does the placement stated, on one of
        // the things it names.
        let comply = words[i] == "comply"
            && words.get(i + 1).is_none_or(|n| *n == STOP)
            && !last_object.is_empty();
        if let (true, Some(place)) = (comply, last_place.clone()) {
            let mut replacement = vec!["put".to_string()];
            replacement.extend(last_object.iter().cloned());
            replacement.extend(place);
            for w in replacement.iter_mut().skip(1) {
                *w = crate::lexicon::singular(w);
            }
            let n = replacement.len();
            tokens.splice(i..i + 1, replacement);
            i += n;
            continue;
        }
        // `the box goes in the basket and so does the butter`: `so does X` repeats the placement with X.
        let so_does = matches!(&words[i..], ["so", "does" | "do", n, ..] if is_possessive_or_determiner(n))
            // `… in the basket and dont forget the butter too`: a thing not to forget gets the same placement.
                || matches!(&words[i..], ["dont", "forget", n, ..] if is_possessive_or_determiner(n));
        let pro = match &words[i..] {
            _ if so_does => 2,
            // (`that with` is `which with` after the lexer's relative rule.)
            ["do" | "implement" | "apply" | "repeat", "this" | "that" | "which", "with", ..] => 3,
            ["do", "the", "same", "with", ..] => 4,
            _ => 0,
        };
        let accordingly = words[i] == "accordingly" && i > 1;
        let Some(place) = last_place.clone().filter(|_| pro > 0 || accordingly) else {
            i += 1;
            continue;
        };
        let mut place = place;
        if let Some(head) = place.last_mut() {
            *head = crate::lexicon::singular(head);
        }
        if accordingly {
            let n = place.len();
            tokens.splice(i..i + 1, place);
            i += n;
            continue;
        }
        // The object: to the end of its clause, or to a subject of its own, whose clause goes with it; after `so
        // does X` to the first word that cannot be in X's phrase (`… so does the butter please handle both`).
        let end = (i + pro..words.len())
            .find(|&j| {
                matches!(words[j], COMMA | STOP | "and" | "then" | "you" | "we" | "i")
                    || is_subordinator(words[j])
                    || (so_does
                        && j > i + pro
                        && (is_filler(words[j])
                            || command_at(&words, j)
                            || matches!(words[j], "too" | "as")))
            })
            .unwrap_or(words.len());
        let clause_end = if so_does {
            end
        } else {
            (end..words.len())
                .find(|&j| matches!(words[j], COMMA | STOP | "and" | "then"))
                .unwrap_or(words.len())
        };
        let mut object: Vec<String> = Vec::new();
        for (k, w) in tokens[i + pro..end].iter().enumerate() {
            let at = i + pro + k;
            if k > 0 && prep_at(&words[at..]).is_some() && !object.iter().any(|o| o == "which") {
                object.push("which".to_string());
            }
            object.push(w.clone());
        }
        let mut replacement = vec!["put".to_string()];
        replacement.extend(object);
        let n = replacement.len() + place.len();
        replacement.extend(place);
        tokens.splice(i..clause_end, replacement);
        i += n;
    }
    tokens
}
