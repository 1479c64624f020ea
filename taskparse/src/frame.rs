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

use crate::context::{mentions, Mention};
use crate::lexer::{COMMA, STOP};
use crate::lexicon::{
    is_copula, is_filler, is_possessive_or_determiner, is_subordinator, prep_at, state_action,
    verb_at, Action, PrepKind,
};
use crate::plan::Relation;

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

/// Words that open a stated goal (`make sure`, `ensure`, `confirm`, `be certain`).
fn opens_goal(words: &[&str], j: usize) -> bool {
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
fn statement_at(words: &[&str], i: usize) -> bool {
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

/// Whether `word` names getting something hot (`heat`, `heating`).
fn is_heat(word: &str) -> bool {
    matches!(word, "heat" | "heating" | "brew" | "brewing")
}

/// A participle that, after `get NP`, says the thing is to be heated (`get the moka pot brewing`).
fn is_heating_state(word: &str) -> bool {
    matches!(
        word,
        "brewing" | "going" | "heating" | "cooking" | "boiling" | "warming"
    )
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

/// `heat up the stove` → `turn on the stove`; `heat the moka pot on the stove` → `put the moka pot on the stove
/// and turn on the stove`; `get the moka pot brewing on the stove` reads as `heat the moka pot on the stove`:
/// things get hot by turning on the heater they stand on, so heating one names the placement (if any) and the
/// switching on. `the heat`, and `to heat …` as a purpose (`… on the stove to heat it`), are no command.
pub(crate) fn heating(mut tokens: Vec<String>) -> Vec<String> {
    // `get NP brewing [up] …` → `heat NP …`.
    let mut i = 0;
    while i < tokens.len() {
        let words = strs(&tokens);
        if words[i] == "get" {
            let found = (i + 2..words.len())
                .take_while(|&k| {
                    !matches!(words[k], "and" | "then" | COMMA | STOP)
                        && prep_at(&words[k..]).is_none()
                })
                .find(|&k| is_heating_state(words[k]));
            if let Some(k) = found {
                let up = usize::from(words.get(k + 1) == Some(&"up"));
                tokens.drain(k..k + 1 + up);
                tokens[i] = "heat".to_string();
            }
        }
        i += 1;
    }
    let mut i = 0;
    while i < tokens.len() {
        let words = strs(&tokens);
        let prev = i.checked_sub(1).map(|j| words[j]);
        let purpose = prev == Some("to")
            && !i
                .checked_sub(2)
                .is_some_and(|j| matches!(words[j], "you" | "me" | "us"));
        // Only before its object or particle (`heat up …`, `heat the pot`, `heat it`), and not after a determiner
        // or a describing preposition: `the heating element`, `used for heating` name no action of the plan; the
        // gerund only where a gerund commands (`by heating`, `would you mind heating`, `… and heating`), not in
        // `for proper heating its important to …`.
        let next = words.get(i + 1).copied();
        let commanded = next.is_some_and(|n| {
            matches!(n, "up" | "it" | "them" | "some") || is_possessive_or_determiner(n)
        }) && (words[i] == "heat"
            || prev.is_some_and(|p| matches!(p, "by" | "mind" | "start" | "and" | "then" | COMMA)))
            && prev.is_none_or(|p| {
                !is_possessive_or_determiner(p)
                    && (p == "by"
                        || prep_at(&[p]).is_none_or(|q| q.kind == PrepKind::Rel(Relation::To)))
            });
        if !is_heat(words[i]) || purpose || !commanded {
            i += 1;
            continue;
        }
        let end = (i + 1..words.len())
            .find(|&j| {
                matches!(words[j], "and" | "then" | COMMA | STOP | "for")
                    || is_filler(words[j])
                    || is_subordinator(words[j])
                    || (words[j] == "to" && j > i + 1)
            })
            .unwrap_or(words.len());
        // `brewing some coffee using the moka pot on the stove`: what is brewed in is what gets hot.
        let from = (i + 1..end)
            .find(|&j| words[j] == "using")
            .map_or(i + 1, |j| j + 1);
        let span: Vec<String> = tokens[from..end]
            .iter()
            .filter(|w| *w != "up")
            .cloned()
            .collect();
        if span.is_empty() {
            i += 1;
            continue;
        }
        let sw = strs(&span);
        let place = (1..sw.len()).find(|&k| {
            prep_at(&sw[k..]).is_some_and(|p| {
                matches!(
                    p.kind,
                    PrepKind::Rel(Relation::On | Relation::In | Relation::OnTop)
                ) && k + p.len < sw.len()
            })
        });
        let mut out: Vec<String> = Vec::new();
        match place {
            Some(k) => {
                let len = prep_at(&sw[k..]).map_or(1, |p| p.len);
                out.push("put".into());
                out.extend(span.iter().cloned());
                out.extend(["and", "turn", "on"].map(String::from));
                out.extend(span[k + len..].iter().cloned());
            }
            None => {
                out.extend(["turn", "on"].map(String::from));
                out.extend(span);
            }
        }
        let n = out.len();
        tokens.splice(i..end, out);
        i += n.max(1);
    }
    tokens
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
        // (From the start of a preposition only: `next to the plate` is one phrase, not `to the plate`.)
        let inside = i > 0 && prep_at(&words[i - 1..]).is_some_and(|p| p.len > 1);
        if let Some(j) = place_end(&words, i).filter(|_| !inside) {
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

/// Where the spatial phrase starting at `words[i]` ends: the preposition, then determiners and words up to what
/// cannot be in a noun phrase; `None` when none starts there or it names no landmark.
fn place_end(words: &[&str], i: usize) -> Option<usize> {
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
        let inside = i > 0 && prep_at(&words[i - 1..]).is_some_and(|p| p.len > 1);
        if let Some(j) = place_end(&words, i).filter(|_| !inside) {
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

/// Words that may stand between a copula and what it states (`is now securely placed inside`).
fn is_statement_filler(word: &str) -> bool {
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
fn is_containing(words: &[&str], i: usize) -> bool {
    match words[i] {
        "contains" | "contain" | "holds" | "includes" | "include" => true,
        "has" => words.get(i + 1).is_some_and(|n| {
            is_possessive_or_determiner(n) || crate::lexicon::quantifier(n).is_some()
        }),
        _ => false,
    }
}

/// Modals and auxiliaries that may end a stated goal's subject (`the soup needs to go …`).
fn is_modal(word: &str) -> bool {
    matches!(
        word,
        "needs" | "need" | "should" | "must" | "will" | "would" | "can" | "could" | "may" | "might"
    )
}

/// `belongs`, `goes`: a verb that says where a thing should be, read like a copula in a stated goal (`the wine
/// bottle belongs on the cabinet top`).
fn is_belonging(word: &str) -> bool {
    matches!(word, "belongs" | "belong" | "goes" | "go")
}

/// `For optimal storage the wine bottle`, `To maintain our order the bowl`: a subject that opens with a
/// preposition or an infinitive is an adverbial followed by the subject proper, which starts at its last
/// determiner not inside an `of` phrase (`the wine bottle`). Any other subject comes back unchanged.
fn leading_adverbial_dropped(subject: Vec<&str>) -> Vec<&str> {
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
fn prep_relation_at(words: &[&str]) -> bool {
    match prep_at(words) {
        Some(p) if matches!(p.kind, PrepKind::Rel(_)) => true,
        Some(p) if p.kind == PrepKind::From => (p.len..words.len())
            .any(|j| prep_at(&words[j..]).is_some_and(|q| matches!(q.kind, PrepKind::Rel(_)))),
        _ => false,
    }
}

/// The past participle of a verb the parser knows, by spelling (`picked`, `placed`, `moved`, `relocated`,
/// `dropped`), or an irregular one (`put`, `set`, `taken`).
fn is_participle(word: &str) -> bool {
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
mod tests {
    use super::*;
    use crate::lexer::tokenize;

    fn run(s: &str) -> String {
        imperative(tokenize(s))
            .iter()
            .map(|s| s.tokens.join(" "))
            .collect::<Vec<_>>()
            .join(" . ")
    }

    #[test]
    fn alternatives_that_are_rejected_are_dropped() {
        assert_eq!(
            run("open the center drawer not the top or bottom just the middle one"),
            "open the center drawer the middle one"
        );
        assert_eq!(
            run("open the drawer not the top or the bottom"),
            "open the drawer"
        );
        // A `not` with no alternative is left for the grammar (`not between …`).
        assert_eq!(run("put it not on the plate"), "put it not on the plate");
    }

    #[test]
    fn stated_goals_become_commands() {
        assert_eq!(
            run("Make sure the wine bottle is placed on the rack"),
            "put the wine bottle on the rack"
        );
        assert_eq!(
            run("Please make sure the middle drawer of the cabinet is open"),
            "open the middle drawer of the cabinet"
        );
        assert_eq!(
            run("I need the stove turned on please"),
            "turn on the stove please"
        );
        assert_eq!(
            run("Ensure the basket contains the cream cheese box and butter"),
            "put the cream cheese box and butter in the basket"
        );
        assert_eq!(
            run("Id like the salad dressing in the basket"),
            "put the salad dressing in the basket"
        );
        // A command before the copula keeps the sentence a command.
        assert_eq!(
            run("put the bowl on the plate and the mug is yours"),
            "put the bowl on the plate and the mug is yours"
        );
    }

    #[test]
    fn a_bare_statement_before_a_command_is_its_preamble() {
        // No frame (`make sure`, `I need`): the statement says how things are; the command is the plan.
        assert_eq!(
            run("The bbq sauce is on the counter pick it up and place it in the basket"),
            "pick it up and place it in the basket"
        );
        assert_eq!(
            run("Your next task is to pick up the milk"),
            "pick up the milk"
        );
        // A framed statement stays a goal, a bare one with no command after it too.
        assert_eq!(
            run("Make sure the bowl is on the plate and close the drawer"),
            "put the bowl on the plate and close the drawer"
        );
        assert_eq!(run("the bowl is on the plate"), "put the bowl on the plate");
        // A wish whose object holds the command states no goal of its own.
        assert_eq!(
            run("Id like it if you could place the bowl on the stove"),
            "place the bowl on the stove"
        );
        assert_eq!(
            run("I need the stove to be on please"),
            "turn on the stove please"
        );
        assert_eq!(
            run("The soup needs to be in the basket"),
            "put the soup in the basket"
        );
    }

    #[test]
    fn there_stands_for_the_place_last_named() {
        assert_eq!(
            run("The bowl belongs in the basket please put it there"),
            "put it in the basket"
        );
        // Existential `there is` stays; with no place named before, so does `there`.
        assert_eq!(
            run("put the bowl on the plate there is room"),
            "put the bowl on the plate there is room"
        );
        assert_eq!(run("put it there"), "put it there");
    }

    #[test]
    fn a_verb_phrase_repeating_the_request_is_dropped() {
        assert_eq!(
            run("The middle drawer needs to be opened please take care of that"),
            "open the middle drawer"
        );
        // The request words before it go with it.
        assert_eq!(
            run("The basket needs to contain the soup could you handle that for me"),
            "put the soup in the basket"
        );
        assert_eq!(
            run("The bowl needs to be relocated from the box to the plate would you handle that"),
            "put the bowl from the box to the plate"
        );
        // With an object of its own, `take` is a command.
        assert_eq!(run("take care of the bowl"), "take care of the bowl");
    }

    #[test]
    fn a_contrast_with_one_rejected_thing_is_dropped() {
        assert_eq!(
            run("Pick up the ketchup from the table not the mustard and put it in the basket"),
            "Pick up the ketchup from the table and put it in the basket".to_lowercase()
        );
        assert_eq!(
            run("Open the top drawer not the bottom one and then put the bowl inside"),
            "open the top drawer and then put the bowl inside"
        );
        // `is not`, `do not` are no contrast.
        let kept = tokenize("the bowl is not the blue one and do not the");
        assert_eq!(drop_alternatives(kept.clone()), kept);
    }

    #[test]
    fn participial_and_purpose_adjuncts_are_dropped() {
        assert_eq!(
            run("Put the bowl on the cabinet being careful not to chip it"),
            "put the bowl on the cabinet"
        );
        assert_eq!(
            run("place it in the basket to complete the set"),
            "place it in the basket"
        );
        // `to` before a command is no purpose: `remember to close the door`.
        assert_eq!(
            run("place the mug in the microwave and remember to close the door"),
            "place the mug in the microwave and remember to close the door"
        );
    }

    #[test]
    fn verbs_that_are_no_command_where_they_stand() {
        let words = |s: &'static str| s.split(' ').collect::<Vec<_>>();
        // `access` commands before its object, not as the noun of `for easy access later`.
        assert!(command_at(&words("access the middle drawer"), 0));
        assert!(!command_at(&words("for easy access later put it"), 2));
        // A gerund after `for` describes: `the cabinet used for storing items`.
        assert!(!command_at(&words("the cabinet used for storing items"), 4));
        // A progressive after a copula, a gerund after `need`, the head of `det word verb`.
        assert!(!command_at(&words("the butter is getting soft"), 3));
        assert!(!command_at(
            &words("the bowl needs relocating pick it up"),
            3
        ));
        assert!(!command_at(&words("for the table setting we need"), 3));
        assert!(!command_at(
            &words("its part of our table setting routine"),
            5
        ));
        assert!(command_at(
            &words("pick up the bowl placing it on the plate"),
            4
        ));
        assert!(!command_at(&words("please take care to put it"), 1));
        assert!(command_at(
            &words("after washing your hands open microwave"),
            4
        ));
        assert!(command_at(&words("would you mind picking up the soup"), 3));
    }

    #[test]
    fn a_causative_with_a_state_is_the_command_for_it() {
        assert_eq!(
            run("Could you get the middle drawer of the cabinet open please"),
            "open the middle drawer of the cabinet please"
        );
        assert_eq!(
            run("we need to keep the drawer open at all times"),
            "open the drawer at all times"
        );
        assert_eq!(
            run("Id like you to have the stove turned on please"),
            "turn on the stove please"
        );
        // `get` with an object and nowhere else to go is a fetch.
        assert_eq!(run("get the bowl"), "get the bowl");
    }

    #[test]
    fn a_verb_with_a_subject_or_after_a_copula_is_no_command() {
        assert_eq!(
            run("When you get a chance could you open the drawer"),
            "open the drawer"
        );
        assert_eq!(
            run("In our system we place bowls on plates so pick up the bowl"),
            "pick up the bowl"
        );
        assert_eq!(
            run("The kitchen timer is set now we need to turn on the stove"),
            "turn on the stove"
        );
        assert_eq!(
            run("Dont just set it anywhere put the bottle on the rack"),
            "put the bottle on the rack"
        );
        assert_eq!(
            run("Lets get the meal started by turning on the stove"),
            "turning on the stove"
        );
    }

    #[test]
    fn a_goal_stated_after_a_command_is_one_more_command() {
        assert_eq!(
            run("put the bowl in the drawer and make sure the drawer is closed"),
            "put the bowl in the drawer and close the drawer"
        );
        assert_eq!(
            run("Ensure the bowl is inside the drawer and that its closed"),
            "put the bowl inside the drawer and close it"
        );
        // A question is no goal.
        assert!(!run("open the drawer and check if everything is in order").contains("put"));
    }

    #[test]
    fn heating_a_thing_turns_on_its_heater() {
        assert_eq!(
            run("Could you heat up the stove for me"),
            "turn on the stove for me"
        );
        assert_eq!(
            run("Could you heat up the moka pot on the stove please"),
            "put the moka pot on the stove and turn on the stove please"
        );
        assert_eq!(
            run("put the moka pot on the stove and heat it up"),
            "put the moka pot on the stove and turn on it"
        );
        // `get NP brewing` is `heat NP`.
        assert_eq!(
            run("Id like you to get the moka pot brewing on the stove"),
            "put the moka pot on the stove and turn on the stove"
        );
        assert_eq!(run("get the stove heating up"), "turn on the stove");
        // A noun, a describing gerund, a purpose: no command.
        for kept in [
            "place the pot on the heating element",
            "put the pot on the heat source",
            "put the mug in the appliance used for heating",
        ] {
            assert_eq!(run(kept), kept);
        }
        // The purpose goes as any other does.
        assert_eq!(
            run("turn on the stove to heat the pot"),
            "turn on the stove"
        );
    }

    #[test]
    fn a_sentence_that_neither_commands_nor_frames_a_goal_is_a_comment() {
        assert_eq!(
            run("Would you mind putting the bowl on the plate It helps with organization"),
            "putting the bowl on the plate . "
        );
        assert_eq!(
            run("The bowl is in your way. Just put it up on the cabinet"),
            " . put it up on the cabinet"
        );
        // A framed goal in a sentence of its own stays a goal.
        assert_eq!(
            run("Make sure the bowl is on the plate. Close the drawer"),
            "put the bowl on the plate . close the drawer"
        );
        // With no command anywhere, a statement is the goal it states.
        assert_eq!(run("the bowl is on the plate"), "put the bowl on the plate");
        // A request summed up before it is spelled out.
        assert_eq!(
            run("Could you arrange the mugs. Put the white one on the left plate"),
            " . put the white one on the left plate"
        );
    }

    #[test]
    fn belongs_and_goes_state_a_goal_after_an_adverbial() {
        assert_eq!(
            run("For optimal storage conditions the wine bottle belongs on the cabinet top"),
            "put the wine bottle on the cabinet top"
        );
        assert_eq!(
            run("To maintain our kitchens organization the wine bottle goes on the cabinet top"),
            "put the wine bottle on the cabinet top"
        );
        assert_eq!(
            run("For proper table arrangement the black bowl should be centered on the plate"),
            "put the black bowl on the plate"
        );
        // A subject with no adverbial keeps its qualifiers.
        assert_eq!(
            run("the bowl in the top drawer goes on the plate"),
            "put the bowl in the top drawer on the plate"
        );
        // A comment after the goal goes.
        assert_eq!(
            run("The bowl goes on the plate thats the standard procedure here"),
            "put the bowl on the plate"
        );
    }

    #[test]
    fn a_second_statement_after_a_framed_goal_is_one_more_goal() {
        assert_eq!(
            run(
                "Make sure the yellow and white mug is inside the microwave and the door is closed"
            ),
            "put the yellow and white mug inside the microwave and close the door"
        );
        assert_eq!(
            run("make sure the moka pot is on the stove and its turned on"),
            "put the moka pot on the stove and turn on it"
        );
        // Two subjects of one statement are one goal.
        assert_eq!(
            run("Make sure the soup and the cream cheese box are in the basket"),
            "put the soup and the cream cheese box in the basket"
        );
        // No frame, no goal: a command stays as it is.
        assert_eq!(
            run("put the mug in the microwave and the door is closed"),
            "put the mug in the microwave and the door is closed"
        );
    }

    #[test]
    fn a_thing_given_with_with_and_a_direction_is_one_more_placement() {
        assert_eq!(
            run("put the mug on the plate with the pudding to its right"),
            "put the mug on the plate and put the pudding to the right of it"
        );
        // `with` describing a thing stays.
        assert_eq!(
            run("put the box with the red lid on the plate"),
            "put the box with the red lid on the plate"
        );
    }

    #[test]
    fn a_gerund_in_a_subordinate_phrase_is_no_command() {
        assert_eq!(
            run("Before setting the table please pick up the sauce"),
            "pick up the sauce"
        );
        assert_eq!(
            run("As part of setting the table please retrieve the bowl"),
            "retrieve the bowl"
        );
    }

    #[test]
    fn containers_that_have_things_are_goals() {
        assert_eq!(
            run("Make sure the basket has both the soup and the sauce in it"),
            "put both the soup and the sauce in the basket"
        );
        assert_eq!(
            run("Ensure the basket includes the butter"),
            "put the butter in the basket"
        );
        assert_eq!(
            run("Could both moka pots be placed on the stove"),
            "put both moka pots on the stove"
        );
    }

    #[test]
    fn preambles_before_the_first_command_are_dropped() {
        assert_eq!(
            run("After washing your hands pick up the bowl"),
            "pick up the bowl"
        );
        assert_eq!(
            run("Could you please put the mug on the plate"),
            "put the mug on the plate"
        );
        // A verb used as a noun does not start the command, nor `get` before a participle.
        assert_eq!(run("In its place set the bowl"), "set the bowl");
        assert_eq!(
            run("Lets get organized pick up the bowl"),
            "pick up the bowl"
        );
        // Gerunds start commands too (`would you mind picking up …`).
        assert_eq!(
            run("Would you mind picking up the soup"),
            "picking up the soup"
        );
    }

    #[test]
    fn a_state_given_with_with_is_a_command() {
        assert_eq!(
            run("put the mug inside the microwave with the door closed"),
            "put the mug inside the microwave and close the door"
        );
        assert_eq!(
            run("Ensure the mug is inside the microwave with the door shut"),
            "put the mug inside the microwave and close the door"
        );
        // `with` describing an object stays.
        assert_eq!(
            run("put the box with the red lid on the plate"),
            "put the box with the red lid on the plate"
        );
    }

    #[test]
    fn trailing_adjuncts_are_dropped_up_to_the_next_command() {
        assert_eq!(
            run("push the plate to the stove when cooking"),
            "push the plate to the stove"
        );
        assert_eq!(
            run("put the cheese in the bowl but dont spill it and close the drawer"),
            "put the cheese in the bowl and close the drawer"
        );
        assert_eq!(
            run("put the wine bottle on the rack can you handle that"),
            "put the wine bottle on the rack"
        );
        assert_eq!(
            run("put it on the plate and dont forget to close the drawer"),
            "put it on the plate and dont forget to close the drawer"
        );
    }
}
