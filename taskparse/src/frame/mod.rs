//! Tokens → the imperative inside them: what people write around a command, taken away or rewritten before the
//! grammar reads it.
//!
//! Instructions people write wrap the command in words that say nothing to the plan, or state the goal instead
//! of commanding it. Each rule works on one sentence's tokens:
//! 1. [`drop_alternatives`]: `not the top or bottom just the middle one` → `the middle one`: a rejected
//!    alternative is not a choice to plan.
//! 2. [`goal_statement`]: `make sure the mug is inside the microwave`, `I need the stove turned on`, `ensure the
//!    basket contains the soup` → `put the mug inside the microwave`, `turn on the stove`, `put the soup in the
//!    basket`: a stated end state becomes the command that reaches it.
//! 3. [`split_preamble`]: `After washing your hands pick up …`, `Could you please put …`, `For our BBQ we need you
//!    to place …` → `pick up …`, `put …`, `place …`: everything before the first verb that can start a command
//!    (not one used as a noun, `the set`) is a leading adverbial, politeness or request frame.
//! 4. [`drop_adjuncts`]: `… on the plate when cooking`, `… but dont spill it`, `… can you handle that`: a
//!    subordinate clause, a prohibition or a tag after the command runs to the next clause boundary and is
//!    dropped.
//!
//! Modules: `goal` (stated goals), `places` (placements said once and meant again: `there`, `do this with X`, `so
//! does X`), `heat` (heating as placing and switching on); the rest, here, finds commands and drops what is no
//! command.

use crate::context::{mentions, Mention};
use crate::lexer::{COMMA, STOP};
use crate::lexicon::{
    is_copula, is_filler, is_possessive_or_determiner, is_subordinator, prep_at, state_action,
    verb_at, Action, PrepKind,
};
use crate::plan::Relation;

mod goal;
mod heat;
mod places;

use goal::*;
use heat::*;
use places::*;

/// One sentence after the rules: the command's tokens, and the noun phrases of the preamble it dropped, which a
/// pronoun of the command may still name (`The ketchup belongs with the condiments please pick it up`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Sentence {
    /// What the dropped preamble talked about, in order.
    pub context: Vec<Mention>,
    /// The command's tokens.
    pub tokens: Vec<String>,
    /// Whether the sentence as written holds a command or a goal frame (`make sure`); one that holds neither is
    /// a statement, which beside a sentence that commands is its preamble ([`drop_comments`]).
    pub asks: bool,
}

/// Applies the four rules to every sentence of `tokens`.
pub(crate) fn imperative(tokens: Vec<String>) -> Vec<Sentence> {
    let mut out = Vec::new();
    let tokens = there_as_place(pro_verb_placement(tokens));
    for sentence in tokens.split(|t| t == STOP) {
        let raw = strs(sentence);
        let asks = (0..raw.len()).any(|i| command_at(&raw, i) || opens_goal(&raw, i));
        let s = drop_pro_verb_phrases(drop_alternatives(sentence.to_vec()));
        let s = filling(heating(s));
        let s = causative_state(s);
        let s = goal_clauses(s);
        let (preamble, s) = split_preamble(s);
        out.push(Sentence {
            context: mentions(&strs(&preamble)),
            tokens: drop_adjuncts(with_placement(with_state(s))),
            asks,
        });
    }
    drop_comments(out)
}

/// `Put the bowl on the plate. It helps with organization`, `The bowl is in your way. Just put it on the
/// cabinet`: a sentence that neither commands nor frames a goal, beside one that does, comments on the task or
/// says how things are; it adds no step, and what it talks about stays an antecedent. So does a sentence left
/// with no command after the rules (`Its important to …`).
fn drop_comments(mut sentences: Vec<Sentence>) -> Vec<Sentence> {
    let commands = |s: &Sentence| {
        let words = strs(&s.tokens);
        (0..words.len()).any(|i| command_at(&words, i))
    };
    if !sentences.iter().any(|s| s.asks && commands(s)) {
        return sentences;
    }
    for s in &mut sentences {
        if !s.tokens.is_empty() && (!commands(s) || !s.asks) {
            let words = strs(&s.tokens);
            let mut context = mentions(&words);
            s.context.append(&mut context);
            s.tokens.clear();
        }
    }
    sentences
}

/// `get the drawer open`, `keep the drawer open`, `have the stove turned on` → `open the drawer`, `turn on the
/// stove`: a causative with a state at the end of its clause is the command that reaches the state.
pub(crate) fn causative_state(mut tokens: Vec<String>) -> Vec<String> {
    let mut i = 0;
    while i < tokens.len() {
        let words = strs(&tokens);
        // `set the door closed`, `move its panel shut`: a placing verb whose clause ends in a state, with no
        // place named before it, reaches the state the same way.
        let placing = crate::lexicon::verb_kind(words[i])
            == Some(crate::lexicon::VerbKind::Fixed(Action::Transfer))
            && (i == 0 || command_at(&words, i));
        if !matches!(words[i], "get" | "keep" | "have" | "leave") && !placing {
            i += 1;
            continue;
        }
        let end = (i + 1..words.len())
            .find(|&j| {
                boundary_at(&words, j)
                    || prep_at(&words[j..]).is_some_and(|p| p.kind == PrepKind::Purpose)
            })
            .unwrap_or(words.len());
        // The state, then nothing but fillers to the end of the clause.
        let mut last = end;
        while last > i + 2
            && (is_filler(words[last - 1]) || matches!(words[last - 1], "at" | "all" | "times"))
        {
            last -= 1;
        }
        let found = [2, 1].into_iter().find_map(|n| {
            let k = last.checked_sub(n).filter(|&k| k >= i + 2)?;
            let (action, len) = state_action(words[k], words.get(k + 1).copied())?;
            (k + len == last
                && words[i + 1..k]
                    .iter()
                    .any(|w| !is_possessive_or_determiner(w))
                && (!placing
                    || (i + 1..k).all(|j| {
                        prep_at(&words[j..]).is_none()
                            && !matches!(words[j], "and" | "then" | "there")
                    })))
            .then_some((k, len, action))
        });
        let Some((k, len, mut action)) = found else {
            i += 1;
            continue;
        };
        // `dont leave the drawer open`: forbidding a state asks for the opposite one.
        let mut start = i;
        let forbidden = words[i] == "leave"
            && words[..i]
                .iter()
                .rev()
                .find(|w| !is_filler(w))
                .is_some_and(|p| matches!(*p, "dont" | "never"));
        let opposite = match action {
            Action::Open => Some(Action::Close),
            Action::Close => Some(Action::Open),
            _ => None,
        };
        if let (true, Some(a)) = (forbidden, opposite) {
            action = a;
            if let Some(d) = (0..i).rev().find(|&j| matches!(words[j], "dont" | "never")) {
                start = d;
            }
        }
        let verb: &[&str] = match action {
            Action::Open => &["open"],
            Action::Close => &["close"],
            Action::TurnOn => &["turn", "on"],
            _ => &["turn", "off"],
        };
        let mut replacement: Vec<String> = verb.iter().map(|w| w.to_string()).collect();
        replacement.extend(tokens[i + 1..k].iter().cloned());
        tokens.splice(start..k + len, replacement);
        i = start + 1;
    }
    tokens
}

/// `… please take care of that`, `… could you handle it`, `… lets do that`: a verb phrase whose object is the
/// sentence's own goal (a pro-form) repeats the request and is no command of its own; it is dropped, so the
/// statement before it is read as the goal it names.
pub(crate) fn drop_pro_verb_phrases(mut tokens: Vec<String>) -> Vec<String> {
    // (`that for me` reads `which for me` after the lexer's relative rule.)
    let pro = |w: &str| matches!(w, "that" | "this" | "it" | "so" | "which");
    let mut i = 0;
    while i < tokens.len() {
        let words = strs(&tokens);
        let len = match &words[i..] {
            ["take", "care", "of", w, ..] if pro(w) => 4,
            ["handle" | "handling" | "do" | "manage", w, ..] if pro(w) => 2,
            ["handle" | "handling", "both", "items", ..] => 3,
            ["make", "that" | "this" | "the", "adjustment" | "change", ..] => 3,
            // `could you arrange the mugs`, then how: a plural with nowhere to go sums up the request.
            ["arrange" | "organize" | "sort", d, n, ..]
                if crate::lexicon::is_article(d) && crate::lexicon::singular(n) != *n =>
            {
                3
            }
            _ => 0,
        };
        // Only at the end of the sentence or before `for me`, `please`, `now`: elsewhere the verb has an object.
        // (A subordinate clause after it, `… handle it carefully as its fragile`, ends it as well.)
        let end = (i + len..words.len())
            .find(|&j| !(is_filler(words[j]) || matches!(words[j], "for" | "me" | "us")))
            .filter(|&j| !is_subordinator(words[j]))
            .unwrap_or(words.len());
        if len > 0 && i > 0 && end == words.len() {
            // `… could you handle that for me`: the request words before it go with it.
            let mut cut = i;
            while cut > 0
                && (is_filler(words[cut - 1])
                    || matches!(words[cut - 1], "could" | "can" | "would" | "will" | "you"))
            {
                cut -= 1;
            }
            tokens.truncate(if cut == 0 { i } else { cut });
            break;
        }
        i += 1;
    }
    tokens
}

fn strs(tokens: &[String]) -> Vec<&str> {
    tokens.iter().map(String::as_str).collect()
}

/// Whether a command can start at `words[i]`: a verb there, not used as a noun after a determiner (`the set`,
/// `its place`), nor as a participle's particle.
pub(crate) fn command_at(words: &[&str], i: usize) -> bool {
    if i >= words.len() {
        return false;
    }
    // `get organized`, `get started`: `get` with a participle is a change of state, not a fetch.
    // `get the meal started`: a participle of no placing verb after the object, too.
    let get_state = words[i] == "get"
        && (words
            .get(i + 1)
            .is_some_and(|w| w.ends_with("ed") || matches!(*w, "ready" | "going" | "set"))
            || (i + 2..words.len().min(i + 6))
                .take_while(|&j| {
                    !matches!(words[j], "and" | "then" | COMMA) && prep_at(&words[j..]).is_none()
                })
                .any(|j| {
                    words[j].len() > 4 && words[j].ends_with("ed") && !is_participle(words[j])
                }));
    // `take care to put …`: a lead-in, not a fetch.
    let take_care = words[i] == "take" && words.get(i + 1) == Some(&"care");
    let prev = i.checked_sub(1).map(|j| words[j]);
    // `is getting soft`, `needs relocating`: a gerund after a copula is a progressive, after `need` a passive
    // complement; neither is a command.
    let gerund = words[i].ends_with("ing") && crate::lexicon::verb_kind(words[i]).is_none();
    let complement = gerund
        && prev.is_some_and(|p| {
            is_copula(p)
                || matches!(
                    p,
                    // `before putting anything away`, `as part of setting the table`: a gerund in a
                    // subordinate or prepositional phrase names another action, not this plan's.
                    "was"
                        | "were"
                        | "needs"
                        | "need"
                        | "requires"
                        | "require"
                        | "before"
                        | "while"
                        | "of"
                        | "about"
                        | "for"
                )
        });
    // `the table setting we need`, `in the wrong place please …`: a verb with no object after `det word` is the
    // head of that noun phrase.
    let compound_head = i >= 2
        && is_possessive_or_determiner(words[i - 2])
        && !is_closed_class(words[i - 1])
        && verb_at(&words[i - 1..]).is_none()
        && words.get(i + 1).is_some_and(|n| {
            is_filler(n)
                || is_subordinator(n)
                || crate::lexicon::is_conjunction(n)
                || matches!(*n, COMMA | "we" | "i" | "you")
                // `our table setting routine`: a gerund between nouns is part of the compound.
                || (words[i].ends_with("ing")
                    && !is_closed_class(n)
                    && !is_possessive_or_determiner(n)
                    && verb_at(&[n]).is_none())
        });
    // `in Japanese table setting style`: a gerund between two nouns is part of their compound, with or without
    // a determiner before it.
    let open_class = |w: &str| {
        !is_closed_class(w)
            && !is_possessive_or_determiner(w)
            && !is_copula(w)
            && crate::lexicon::quantifier(w).is_none()
            && !crate::lexicon::is_empty_particle(w)
            && verb_at(&[w]).is_none()
            && !matches!(
                w,
                "mind" | "start" | "begin" | "keep" | "us" | "me" | "please"
            )
    };
    let gerund_compound =
        gerund && prev.is_some_and(open_class) && words.get(i + 1).is_some_and(|n| open_class(n));
    // `when you get a chance`, `we place bowls on plates`: a verb with a subject states, it does not command;
    // `could you put …` asks, and is one. `is set`, `dont set it anywhere`: a participle, a prohibition.
    let before_subject = i.checked_sub(2).map(|j| words[j]);
    let stated = prev.is_some_and(|p| {
        // `could we place the bottle in the rack` asks, as `could you` does.
        (matches!(p, "i" | "we" | "they")
            && !(p == "we"
                && before_subject.is_some_and(|b| matches!(b, "could" | "can" | "shall"))))
            || (p == "you"
                && !i.checked_sub(2).is_some_and(|j| {
                    matches!(
                        words[j],
                        "could" | "can" | "would" | "will" | "please"
                        // `the chef recommends you put …`: a directive verb hands the command on.
                        | "recommends" | "recommend" | "suggests" | "suggest" | "advises"
                        | "wants" | "asks" | "requests"
                    )
                        // `why dont you turn on the stove`: a suggestion, asked like a request.
                        || (words[j] == "dont" && j > 0 && words[j - 1] == "why")
                        // `… until you put both pots on the stove`, `after you turn on the stove …`: what the
                        // listener does in a time clause is what is asked (not `when you get a chance`, and not
                        // `before you …`, which would run it out of order).
                        || (matches!(words[j], "until" | "when" | "while" | "after" | "once")
                            && words[i] != "get")
                }))
            // `and we will add the silverware later` tells what comes after; `we should put …` still suggests.
            || (p == "will"
                && before_subject.is_some_and(|b| matches!(b, "i" | "we" | "they")))
    });
    let unasserted = prev.is_some_and(|p| is_copula(p) || matches!(p, "was" | "were" | "been"))
        || words[..i]
            .iter()
            .rev()
            .find(|w| !is_filler(w))
            .is_some_and(|p| matches!(*p, "dont" | "never"));
    // `access the drawer` commands; `for easy access later` names the act. A verb that is as often a noun is a
    // command only before its object's determiner.
    let noun_use = words[i] == "access"
        && !words
            .get(i + 1)
            .is_some_and(|n| is_possessive_or_determiner(n));
    // `out of place`, `in position`: a bare verb right after a preposition is its noun.
    let after_prep = !words[i].ends_with("ing")
        && prev.is_some_and(|p| {
            p == "of"
                || (!matches!(p, "to" | "by" | "then")
                    && prep_at(&[p]).is_some()
                    && verb_at(&[p]).is_none())
        });
    // `Its time to set the table pick up the bowl …`: what it is time for introduces the command after it.
    let time_for = prev == Some("to")
        && i >= 2
        && words[i - 2] == "time"
        && (i + 2..words.len()).any(|j| {
            verb_at(&words[j..]).is_some_and(|(_, n)| n == 2)
                && words
                    .get(j + 2)
                    .is_some_and(|d| is_possessive_or_determiner(d))
                && command_at(words, j)
        });
    // `making sure its centered and secure`: `secure` with nothing after it describes.
    let adjective =
        matches!(words[i], "secure" | "secured") && words.get(i + 1).is_none_or(|n| *n == STOP);
    verb_at(&words[i..]).is_some()
        && !noun_use
        && !adjective
        && !time_for
        && !after_prep
        && !get_state
        && !take_care
        && !stated
        && !unasserted
        && !complement
        && !compound_head
        && !gerund_compound
        && (prev.is_none_or(|p| !is_possessive_or_determiner(p))
            || demonstrative_before_verb(words, i))
}

/// `after youre done with that put both the box and the butter in the basket`: `that`/`this` ending a phrase,
/// with the verb's own object (a determiner, quantifier or pronoun) after the verb, is a pronoun, not a
/// determiner of the verb.
fn demonstrative_before_verb(words: &[&str], i: usize) -> bool {
    i >= 2
        && matches!(words[i - 1], "that" | "this")
        && prep_at(&words[i - 2..]).is_some()
        && words.get(i + 1).is_some_and(|n| {
            is_possessive_or_determiner(n)
                || crate::lexicon::quantifier(n).is_some()
                || matches!(*n, "it" | "them" | "up" | "down")
        })
}

/// Words that are no noun of a phrase: conjunctions, prepositions, pronouns and the sentence's punctuation.
fn is_closed_class(word: &str) -> bool {
    word == COMMA
        || crate::lexicon::is_conjunction(word)
        || prep_at(&[word]).is_some()
        || is_filler(word)
        || is_subordinator(word)
        || matches!(word, "it" | "them" | "you" | "we" | "i" | "not" | "to")
}

/// `not X or Y just Z` → `Z`; `not X or Y` at the end of a sentence is dropped; so is a contrast with one
/// rejected thing after what it is contrasted with (`from the table not the mustard`, `in the microwave not the
/// oven`, `the top drawer not the bottom one`).
pub(crate) fn drop_alternatives(tokens: Vec<String>) -> Vec<String> {
    drop_contrast(drop_disjunctions(tokens))
}

fn drop_contrast(mut tokens: Vec<String>) -> Vec<String> {
    let mut i = 1;
    while i < tokens.len() {
        let words = strs(&tokens);
        // `in the microwave not on the counter`: a rejected place, too.
        let contrast = words[i] == "not"
            && (words
                .get(i + 1)
                .is_some_and(|w| crate::lexicon::is_article(w) || matches!(*w, "that" | "this"))
                // (not `not between A and B`, a negated qualifier whose pair spans an `and`)
                || prep_at(&words[i + 1..]).is_some_and(|p| {
                    matches!(p.kind, PrepKind::Rel(r) if r != Relation::Between)
                }))
            && !is_closed_class(words[i - 1])
            && !is_copula(words[i - 1])
            && !matches!(
                words[i - 1],
                "do" | "does" | "dont" | "is" | "are" | "will" | "should"
            );
        if contrast {
            let end = (i + 1..words.len())
                .find(|&j| {
                    matches!(
                        words[j],
                        COMMA | "and" | "then" | "so" | "but" | "just" | "only"
                    ) || command_at(&words, j)
                })
                .unwrap_or(words.len());
            tokens.drain(i..end);
            continue;
        }
        i += 1;
    }
    tokens
}

fn drop_disjunctions(mut tokens: Vec<String>) -> Vec<String> {
    loop {
        let words = strs(&tokens);
        let Some(not) = words.iter().position(|w| *w == "not") else {
            return tokens;
        };
        // The rejected stretch: from `not` to the next clause boundary, holding an `or`/`nor`.
        let end = (not + 1..words.len())
            .find(|&j| words[j] == COMMA || (words[j] == "and" && command_at(&words, j + 1)))
            .unwrap_or(words.len());
        let or = (not + 1..end).find(|&j| matches!(words[j], "or" | "nor"));
        let Some(or) = or else {
            return tokens;
        };
        let resume =
            (or + 1..end).find(|&j| matches!(words[j], "just" | "only" | "but" | "rather"));
        let cut_to = resume.map_or(end, |j| j + 1);
        tokens.drain(not..cut_to);
    }
}

/// Splits the sentence at its first command: (the preamble, the command and what follows).
pub(crate) fn split_preamble(mut tokens: Vec<String>) -> (Vec<String>, Vec<String>) {
    let words = strs(&tokens);
    match (0..words.len()).find(|&i| command_at(&words, i)) {
        Some(i) => {
            let rest = tokens.split_off(i);
            (tokens, rest)
        }
        None => (Vec::new(), tokens),
    }
}

/// `… inside the microwave with the door closed` → `… inside the microwave and close the door`: a state given
/// with `with` is one more command.
pub(crate) fn with_state(mut tokens: Vec<String>) -> Vec<String> {
    let words = strs(&tokens);
    let Some(with) = words.iter().position(|w| *w == "with") else {
        return tokens;
    };
    let end = (with + 1..words.len())
        .find(|&j| boundary_at(&words, j))
        .unwrap_or(words.len());
    let Some(k) =
        (with + 2..end).find(|&k| state_action(words[k], words.get(k + 1).copied()).is_some())
    else {
        return tokens;
    };
    let Some((action, len)) = state_action(words[k], words.get(k + 1).copied()) else {
        return tokens;
    };
    if k + len != end {
        return tokens;
    }
    let verb: &[&str] = match action {
        Action::Open => &["open"],
        Action::Close => &["close"],
        Action::TurnOn => &["turn", "on"],
        _ => &["turn", "off"],
    };
    let object: Vec<String> = tokens[with + 1..k].to_vec();
    let mut replacement: Vec<String> = std::iter::once("and")
        .chain(verb.iter().copied())
        .map(String::from)
        .collect();
    replacement.extend(object);
    tokens.splice(with..end, replacement);
    tokens
}

/// Whether a clause may start again at `words[j]` (a boundary word followed by a command).
fn boundary_at(words: &[&str], j: usize) -> bool {
    matches!(words[j], "and" | "then" | COMMA)
        && (j + 1..words.len())
            .find(|&k| !matches!(words[k], "and" | "then" | COMMA) && !is_leadin(words[k]))
            .is_some_and(|k| command_at(words, k))
}

/// Words between a boundary and the next command (`and then please also put …`, `and make sure to close …`).
pub(crate) fn is_leadin(word: &str) -> bool {
    crate::lexicon::is_filler(word)
        || crate::lexicon::is_opener(word)
        || matches!(
            word,
            "remember"
                | "make"
                | "sure"
                | "be"
                | "to"
                | "dont"
                | "forget"
                | "you"
                | "can"
                | "could"
                // `be certain to close`, `ensure to secure its door`, `then proceed to push …`.
                | "certain"
                | "ensure"
                | "proceed"
        )
}

/// Cuts subordinate clauses, prohibitions and tags after the command, each up to the next clause boundary.
pub(crate) fn drop_adjuncts(mut tokens: Vec<String>) -> Vec<String> {
    let mut i = 1;
    while i < tokens.len() {
        let words = strs(&tokens);
        let w = words[i];
        // `don't forget to close it` is a command; `don't spill it` is not one to plan.
        let prohibition = matches!(w, "dont" | "never" | "avoid")
            && words.get(i + 1) != Some(&"forget")
            || (w == "do" && words.get(i + 1) == Some(&"not"));
        // `… could you handle that`, but not the noun of `the can of soup`.
        let tag = (matches!(w, "can" | "could" | "would" | "will")
            && words
                .get(i + 1)
                .is_some_and(|n| matches!(*n, "you" | "we" | "i" | "they" | "someone")))
            || matches!(w, "thanks" | "thank" | "yes" | "okay" | "ok")
            || (matches!(w, "i" | "we") && !command_at(&words, i + 1));
        // `being careful not to chip it`, `making sure not to drop it`: a participial adjunct.
        let participial = w == "being"
            || (matches!(w, "making" | "taking")
                && words
                    .get(i + 1)
                    .is_some_and(|n| matches!(*n, "sure" | "care")));
        // `to complete the set`, `to keep it cool`: a purpose, `to` and a verb with an object of its own.
        let purpose = w == "to"
            && words.get(i + 1).is_some_and(|v| {
                !is_possessive_or_determiner(v)
                    && prep_at(&words[i + 1..]).is_none()
                    && !is_closed_class(v)
            })
            && !command_at(&words, i + 1)
            && words
                .get(i + 2)
                .is_some_and(|o| is_possessive_or_determiner(o) || matches!(*o, "it" | "them"));
        // `… on the plate thats the standard procedure here`: `that is` and an article comment on what was said.
        let comment = w == "that"
            && words.get(i + 1) == Some(&"is")
            && words
                .get(i + 2)
                .is_some_and(|a| crate::lexicon::is_article(a));
        // `open the top drawer to put the bowl inside`: an infinitive of a placing verb after the command is the
        // next step, not a purpose (`to complete the set` is one, below).
        let before = words[..i].iter().rev().find(|w| !is_filler(w));
        let next_step = w == "to"
            && before.is_some_and(|b| !is_leadin(b) && !is_closed_class(b))
            && command_at(&words, i + 1)
            && verb_at(&words[i + 1..])
                .is_some_and(|(k, _)| k == crate::lexicon::VerbKind::Fixed(Action::Transfer))
            && (0..i).any(|j| command_at(&words, j));
        if next_step {
            tokens[i] = "and".to_string();
            i += 1;
            continue;
        }
        // `… just like we do every morning`: a comparison with a clause of its own.
        let comparison = w == "like"
            && (words[i - 1] == "just"
                || words
                    .get(i + 1)
                    .is_some_and(|n| matches!(*n, "we" | "you" | "i" | "they")));
        // `… on it the guests will be here soon`: a statement of its own after the command, with no punctuation.
        let statement = crate::lexicon::is_article(w)
            && matches!(words[i - 1], "it" | "them")
            && (i + 2..words.len().min(i + 5)).any(|k| {
                matches!(words[k], "will" | "is" | "are" | "should" | "can")
                    && !is_closed_class(words[k - 1])
            })
            && (0..i).any(|j| command_at(&words, j));
        // `secure it by pushing the panel back`: the means, a gerund after `by`, is no step of its own.
        let means = w == "by"
            && words
                .get(i + 1)
                .is_some_and(|n| n.ends_with("ing") && verb_at(&words[i + 1..]).is_some());
        // `… and let it preheat first`, `let me know`: a causative `let` (not `let us`) says what happens next,
        // not what to do.
        let causative = w == "let" && words.get(i + 1).is_some_and(|n| *n != "us");
        // `open the middle drawer the one with the silverware in it`: an apposition that names the object again.
        let apposition = w == "one"
            && i >= 2
            && crate::lexicon::is_article(words[i - 1])
            && !is_closed_class(words[i - 2])
            && verb_at(&words[i - 2..]).is_none();
        if apposition {
            let end = (i + 1..words.len())
                .find(|&j| boundary_at(&words, j))
                .unwrap_or(words.len());
            tokens.drain(i - 1..end);
            continue;
        }
        if is_subordinator(w)
            || prohibition
            || tag
            || participial
            || purpose
            || comment
            || causative
            || comparison
            || statement
            || means
        {
            let end = (i + 1..words.len())
                .find(|&j| boundary_at(&words, j))
                .unwrap_or(words.len());
            // A boundary right before the cut joins nothing any more.
            let start = if i > 0 && matches!(words[i - 1], "and" | COMMA) {
                i - 1
            } else {
                i
            };
            tokens.drain(start..end);
            i = start.max(1);
            continue;
        }
        i += 1;
    }
    tokens
}

#[cfg(test)]
mod tests;
