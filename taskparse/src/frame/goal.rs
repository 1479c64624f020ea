//! Stated goals → the commands that reach them (`make sure the mug is inside the microwave`, `the soup needs to go
//! in the basket`, `arrange for the mug to be on the plate`).

use super::*;

/// Words that open a stated goal (`make sure`, `ensure`, `confirm`, `be certain`).
pub(super) fn opens_goal(words: &[&str], j: usize) -> bool {
    // `check if everything is in order` asks a question, it states no goal.
    let question = |w: Option<&&str>| w.is_some_and(|w| is_subordinator(w) || *w == "whether");
    match words.get(j..).unwrap_or(&[]) {
        ["make" | "be", "sure" | "certain", rest @ ..] => !question(rest.first()),
        // `arrange for the mug to be on the plate`.
        ["arrange", "for", ..] => true,
        ["ensure" | "confirm" | "verify" | "check", rest @ ..] => !question(rest.first()),
        ["that", ..] => true,
        _ => false,
    }
}

/// Whether a statement of its own starts at `words[i]`: a determiner or `it`, a few words with no preposition or
/// command, and a copula (`the door is closed`, `it is turned on`). After a frame (`make sure the mug is inside
/// the microwave and the door is closed`) such a conjunct is a second goal; `the yellow and white mug is …` is
/// not one (no determiner after the `and`).
pub(super) fn statement_at(words: &[&str], i: usize) -> bool {
    let start = match words.get(i) {
        Some(&"it") => return words.get(i + 1).is_some_and(|w| is_copula(w)),
        Some(w) if is_possessive_or_determiner(w) => i + 1,
        _ => return false,
    };
    (start + 1..words.len().min(start + 7))
        .take_while(|&k| {
            !matches!(words[k], "and" | "then" | COMMA)
                && prep_at(&words[k..]).is_none()
                && !command_at(words, k)
        })
        .any(|k| is_copula(words[k]))
}

/// [`goal_statement`] on the sentence, and on each clause of it that starts with a goal frame after `and`
/// (`put the bowl in the drawer and make sure the drawer is closed`, `… and that its closed`): a stated goal
/// may follow a command as well as stand alone.
pub(crate) fn goal_clauses(tokens: Vec<String>) -> Vec<String> {
    let words = strs(&tokens);
    // A frame before `and`, and a statement of its own after the frame (`… is inside the microwave`), so that the
    // conjunct is a second goal, not a second subject (`the soup and the box are in the basket`).
    let framed_before = |j: usize| {
        (0..j)
            .rev()
            .find(|&k| opens_goal(&words, k))
            .is_some_and(|k| (k..j).any(|c| is_copula(words[c])))
    };
    let mut cuts: Vec<usize> = (1..words.len())
        .filter(|&j| {
            matches!(words[j], "and" | "then")
                && ((j + 1..words.len())
                    .find(|&k| !is_filler(words[k]))
                    .is_some_and(|k| opens_goal(&words, k))
                    || (framed_before(j) && statement_at(&words, j + 1)))
        })
        .collect();
    if cuts.is_empty() {
        return goal_statement(&tokens).unwrap_or(tokens);
    }
    cuts.push(words.len());
    let mut out = goal_statement(&tokens[..cuts[0]]).unwrap_or_else(|| tokens[..cuts[0]].to_vec());
    for pair in cuts.windows(2) {
        let (from, to) = (pair[0], pair[1]);
        let part = &tokens[from + 1..to];
        out.push(tokens[from].clone());
        match goal_statement(part) {
            Some(command) => out.extend(command),
            None => out.extend(part.iter().cloned()),
        }
    }
    out
}

/// Words that may stand between a copula and what it states (`is now securely placed inside`).
pub(super) fn is_statement_filler(word: &str) -> bool {
    matches!(
        word,
        "now"
            | "securely"
            | "safely"
            | "properly"
            | "firmly"
            | "placed"
            | "put"
            | "set"
            | "positioned"
            | "located"
            | "sitting"
            | "resting"
            | "kept"
            | "stored"
            | "moved"
            | "returned"
            | "back"
            | "up"
            | "turned"
            | "switched"
            | "left"
            | "fully"
            | "completely"
            | "both"
            | "all"
            | "stowed"
            | "away"
            | "centered"
            | "centred"
    )
}

/// `contains`, `holds`, `includes`, and `has` before what it has (`the basket has both the soup and …`).
pub(super) fn is_containing(words: &[&str], i: usize) -> bool {
    match words[i] {
        "contains" | "contain" | "holds" | "includes" | "include" => true,
        "has" => words.get(i + 1).is_some_and(|n| {
            is_possessive_or_determiner(n) || crate::lexicon::quantifier(n).is_some()
        }),
        _ => false,
    }
}

/// Modals and auxiliaries that may end a stated goal's subject (`the soup needs to go …`).
pub(super) fn is_modal(word: &str) -> bool {
    matches!(
        word,
        "needs" | "need" | "should" | "must" | "will" | "would" | "can" | "could" | "may" | "might"
    )
}

/// `belongs`, `goes`: a verb that says where a thing should be, read like a copula in a stated goal (`the wine
/// bottle belongs on the cabinet top`).
pub(super) fn is_belonging(word: &str) -> bool {
    matches!(word, "belongs" | "belong" | "goes" | "go")
}

/// `For optimal storage the wine bottle`, `To maintain our order the bowl`: a subject that opens with a
/// preposition or an infinitive is an adverbial followed by the subject proper, which starts at its last
/// determiner not inside an `of` phrase (`the wine bottle`). Any other subject comes back unchanged.
pub(super) fn leading_adverbial_dropped(subject: Vec<&str>) -> Vec<&str> {
    let opens = subject.first().is_some_and(|w| {
        prep_at(&subject).is_some()
            || (*w == "following" || *w == "as")
            || (*w == "to"
                && subject
                    .get(1)
                    .is_some_and(|n| !is_possessive_or_determiner(n)))
    });
    if !opens {
        return subject;
    }
    let last_det = (1..subject.len())
        .rev()
        .find(|&k| crate::lexicon::is_article(subject[k]) && subject[k - 1] != "of");
    match last_det {
        Some(k) if k + 1 < subject.len() => subject[k..].to_vec(),
        _ => subject,
    }
}

/// A stated goal rewritten as the command that reaches it, or `None` when the sentence is not one.
///
/// `[frame] NP copula [filler*] (state | prep …)` and `[frame] NP (turned|placed …) (state | prep …)` after
/// `need`, `want`, `like`, `have`; `NP (contains|holds) NP'` puts `NP'` in `NP`. The sentence is a statement only
/// when no command starts before its copula, so `put the bowl where it is safe` stays a command.
pub(crate) fn goal_statement(tokens: &[String]) -> Option<Vec<String>> {
    let words = strs(tokens);
    // `arrange for` frames the goal, it commands nothing of its own.
    let first_command = (0..words.len()).find(|&i| {
        command_at(&words, i) && !(words[i] == "arrange" && words.get(i + 1) == Some(&"for"))
    });
    let pivot = (0..words.len()).find(|&i| {
        is_copula(words[i])
            || is_belonging(words[i])
            || is_containing(&words, i)
            // `the soup and the box need to go in the basket`: `need to` before a verb is a modal, not a wish.
            || (matches!(words[i], "need" | "want" | "like" | "have")
                && i + 1 < words.len()
                && !(words[i] == "need" && words[i + 1] == "to" && !command_at(&words, i + 2)))
    })?;
    if first_command.is_some_and(|c| c < pivot) {
        return None;
    }
    let wish = matches!(words[pivot], "need" | "want" | "like" | "have");
    // `The bbq sauce is on the counter pick it up`: a statement with no frame (`make sure`, `I need`) followed by a
    // command says how things are, not how they should end up; the command is the plan, the statement its
    // preamble. `Your task is to pick up …`: the statement only introduces the command.
    let framed = wish
        || (0..pivot).any(|j| {
            matches!(
                words[j],
                "sure" | "ensure" | "verify" | "confirm" | "check" | "certain"
            ) || (words[j] == "arrange" && words.get(j + 1) == Some(&"for"))
        });
    // `The mug needs to go in the microwave … and close it`, `The box goes in the basket and so does the butter`:
    // an obligation (`needs to`, `should`, `must`) or `goes`/`belongs` says how things should end up, a goal, unless
    // a later command places the same thing again by a pronoun (`… please put it there`), which makes the
    // statement that command's preamble.
    let obliged = is_belonging(words[pivot])
        || (0..pivot).any(|j| matches!(words[j], "needs" | "need" | "should" | "must"));
    let restated = (pivot + 1..words.len()).any(|j| {
        command_at(&words, j)
            && verb_at(&words[j..]).is_some_and(|(k, n)| {
                matches!(
                    k,
                    crate::lexicon::VerbKind::Fixed(Action::Transfer | Action::Acquire)
                ) && words.get(j + n).is_none_or(|o| {
                    matches!(*o, "it" | "them" | "there" | "both")
                        || prep_at(&words[j + n..]).is_some()
                })
            })
    });
    // `The bowl goes in the top drawer so open it`: a statement given as the reason for the command stays its
    // preamble.
    let reason = first_command.is_some_and(|c| (pivot..c).any(|j| words[j] == "so"));
    // `we need the plate at the front of the stove please move it there`: a wish a command restates is its
    // preamble, too.
    let framed = (framed && !(wish && restated)) || (obliged && !restated && !reason);
    if !framed && first_command.is_some() {
        return None;
    }
    if words.get(pivot + 1) == Some(&"to") && command_at(&words, pivot + 2) {
        return None;
    }
    // The subject starts after the frame words (`make sure`, `ensure that`, `I need`).
    let frame_end = |from: usize| {
        (0..from)
            .rev()
            .find(|&j| {
                matches!(
                    words[j],
                    "sure" | "certain" | "ensure" | "that" | "verify" | "confirm" | "check" | "see"
                ) || (words[j] == "for" && j > 0 && words[j - 1] == "arrange")
            })
            .map_or(0, |j| j + 1)
    };
    let (subject, rest): (Vec<&str>, Vec<&str>) =
        if matches!(words[pivot], "need" | "want" | "like" | "have") {
            // `I need the stove turned on`: the subject runs to the participle or the state.
            let from = pivot + 1;
            // `to have the stove turned on`: an infinitive's `to` is no place.
            let infinitive = |j: usize| {
                words[j] == "to"
                    && words.get(j + 1).is_some_and(|n| {
                        !is_possessive_or_determiner(n) && prep_at(&words[j + 1..]).is_none()
                    })
            };
            let stop = (from..words.len()).find(|&j| {
                is_statement_filler(words[j])
                    || state_action(words[j], words.get(j + 1).copied()).is_some()
                    || (prep_relation_at(&words[j..]) && !infinitive(j))
            })?;
            // `I would like it if you could place the bowl …` states no goal: the command is inside it.
            if (from..stop).any(|j| command_at(&words, j)) {
                return None;
            }
            (words[from..stop].to_vec(), words[stop..].to_vec())
        } else {
            (
                words[frame_end(pivot)..pivot].to_vec(),
                words[pivot + 1..].to_vec(),
            )
        };
    let mut subject: Vec<&str> = leading_adverbial_dropped(subject)
        .into_iter()
        .filter(|w| !matches!(*w, "you" | "to" | "be" | "have" | "has" | "get" | "gets"))
        .collect();
    // `the soup needs to go in the basket`, `the bowl should go …`, `could both pots be placed …`: the modal is
    // not part of the subject.
    while subject.last().is_some_and(|w| is_modal(w)) {
        subject.pop();
    }
    while subject.first().is_some_and(|w| is_modal(w)) {
        subject.remove(0);
    }
    if subject.is_empty() {
        return None;
    }
    if is_containing(&words, pivot) {
        let mut out = vec!["put"];
        // `the basket has both the soup and the sauce in it`: the container is said once.
        let rest = match rest.as_slice() {
            [head @ .., "in" | "inside", "it"] => head,
            all => all,
        };
        out.extend(rest);
        out.push("in");
        out.extend(&subject);
        return Some(out.into_iter().map(String::from).collect());
    }
    let mut k = 0;
    // `ends up`, `is turned on`, `to be on`, `should be picked up and placed in`: fillers and participles of
    // placing verbs, except a particle the state needs.
    while k < rest.len()
        && (is_statement_filler(rest[k])
            || is_participle(rest[k])
            || matches!(rest[k], "be" | "been")
            || (rest[k] == "and" && rest.get(k + 1).is_some_and(|w| is_participle(w)))
            || (rest[k] == "to" && rest.get(k + 1) == Some(&"be")))
        && state_action(rest[k], rest.get(k + 1).copied()).is_none()
    {
        k += 1;
    }
    // `… and the pudding to be placed to the right of the plate`: a later conjunct's `to be` and participles are
    // the statement's words, as after the first subject.
    let mut rest: Vec<&str> = rest[k..].to_vec();
    let mut j = 1;
    while j + 1 < rest.len() {
        if rest[j] == "to" && rest[j + 1] == "be" {
            let mut e = j + 2;
            while e < rest.len()
                && (is_participle(rest[e]) || is_statement_filler(rest[e]))
                && state_action(rest[e], rest.get(e + 1).copied()).is_none()
            {
                e += 1;
            }
            rest.drain(j..e);
        }
        j += 1;
    }
    let rest = &rest[..];
    let mut out: Vec<&str> = Vec::new();
    if let Some((action, len)) = rest
        .first()
        .and_then(|w| state_action(w, rest.get(1).copied()))
    {
        out.extend(match action {
            Action::Open => ["open"].as_slice(),
            Action::Close => ["close"].as_slice(),
            Action::TurnOn => ["turn", "on"].as_slice(),
            _ => ["turn", "off"].as_slice(),
        });
        out.extend(&subject);
        out.extend(&rest[len..]);
    } else if prep_relation_at(rest) {
        out.push("put");
        out.extend(&subject);
        // `make sure the mug is inside the closed microwave`: a state of the place is part of the goal, one more
        // command after the placement (`… and close the microwave`).
        let state = (1..rest.len()).find(|&k| {
            matches!(rest[k], "closed" | "shut" | "open" | "opened")
                && (crate::lexicon::is_article(rest[k - 1]) || prep_at(&rest[k - 1..]).is_some())
                && rest.get(k + 1).is_some_and(|n| !is_closed_class(n))
                && (0..k).any(|j| prep_relation_at(&rest[j..]))
        });
        match state {
            Some(k) => {
                let end = (k + 1..rest.len())
                    .find(|&j| is_closed_class(rest[j]) || is_copula(rest[j]))
                    .unwrap_or(rest.len());
                out.extend(&rest[..k]);
                out.extend(&rest[k + 1..]);
                out.push("and");
                out.push(if matches!(rest[k], "closed" | "shut") {
                    "close"
                } else {
                    "open"
                });
                out.push("the");
                out.extend(&rest[k + 1..end]);
            }
            None => out.extend(rest),
        }
    } else {
        return None;
    }
    Some(out.into_iter().map(String::from).collect())
}

/// A spatial preposition, or `from` before one (`moved from the box to the plate`).
pub(super) fn prep_relation_at(words: &[&str]) -> bool {
    match prep_at(words) {
        Some(p) if matches!(p.kind, PrepKind::Rel(_)) => true,
        Some(p) if p.kind == PrepKind::From => (p.len..words.len())
            .any(|j| prep_at(&words[j..]).is_some_and(|q| matches!(q.kind, PrepKind::Rel(_)))),
        _ => false,
    }
}

/// The past participle of a verb the parser knows, by spelling (`picked`, `placed`, `moved`, `relocated`,
/// `dropped`), or an irregular one (`put`, `set`, `taken`).
pub(super) fn is_participle(word: &str) -> bool {
    if matches!(word, "taken" | "brought" | "laid" | "stowed") {
        return true;
    }
    let Some(stem) = word.strip_suffix("ed") else {
        return false;
    };
    let b = stem.as_bytes();
    let undoubled =
        (b.len() >= 3 && b[b.len() - 1] == b[b.len() - 2]).then(|| &stem[..stem.len() - 1]);
    [
        Some(stem.to_string()),
        Some(format!("{stem}e")),
        undoubled.map(String::from),
    ]
    .into_iter()
    .flatten()
    .any(|s| verb_at(&[s.as_str()]).is_some())
}
