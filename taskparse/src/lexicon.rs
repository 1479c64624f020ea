//! Closed-class words: verbs and their particles, prepositions, determiners, quantifiers, pronouns and the few
//! adjective classes the grammar needs. Nouns are an open class: any other word may be part of a noun phrase,
//! which is why the parser handles objects and places it has never seen.

use crate::plan::Relation;

/// What a clause does with its object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Action {
    /// put, place, set, stack, move …: object plus destination.
    Transfer,
    /// pick, grab, take, lift …: object, often with a later clause saying where it goes.
    Acquire,
    /// push, slide …: object plus destination, without lifting.
    Push,
    /// open (also `slide/pull … open`).
    Open,
    /// close, shut (also `push … closed`).
    Close,
    /// turn/switch … on.
    TurnOn,
    /// turn/switch … off.
    TurnOff,
}

/// How a verb's action is decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum VerbKind {
    /// The verb alone says it.
    Fixed(Action),
    /// `turn`, `switch`: needs an `on`/`off` particle before or after the object.
    OnOff,
    /// `push`, `slide`, `pull`: a push unless an `open`/`closed`/`shut` particle makes it an articulation.
    Slide,
    /// `secure`, `fasten`: a placement (`secure it in the basket`) unless a `shut`/`closed` particle makes it a
    /// closing (`secure it shut`).
    Secure,
}

/// The kind of a verb's base form, if it is one this parser knows.
pub(crate) fn verb_kind(word: &str) -> Option<VerbKind> {
    use Action::*;
    Some(match word {
        "put" | "place" | "set" | "stack" | "move" | "drop" | "insert" | "transfer" | "bring"
        | "lay" | "deposit" | "load" | "relocate" | "carry" | "position" | "station" | "settle"
        | "add" | "store" | "arrange" | "return" | "situate" | "shift" | "rest" | "posit"
        | "stash" | "tuck" => VerbKind::Fixed(Transfer),
        "pick" | "grab" | "take" | "lift" | "grasp" | "get" | "fetch" | "retrieve" | "collect"
        | "raise" | "seize" => VerbKind::Fixed(Acquire),
        "push" | "slide" | "shove" | "nudge" | "pull" | "drag" | "thrust" | "propel" => {
            VerbKind::Slide
        }
        "secure" | "fasten" => VerbKind::Secure,
        // `access the middle compartment`: to reach into a drawer is to open it.
        "open" | "access" => VerbKind::Fixed(Open),
        "close" | "shut" | "seal" => VerbKind::Fixed(Close),
        "turn" | "switch" | "flip" | "power" => VerbKind::OnOff,
        "activate" | "ignite" | "engage" => VerbKind::Fixed(TurnOn),
        "deactivate" => VerbKind::Fixed(TurnOff),
        _ => return None,
    })
}

/// The base forms an `-ing` word may come from, by spelling rules: `picking` → `pick`, `placing` → `place`,
/// `putting` → `put` (a doubled final consonant is undoubled).
pub(crate) fn gerund_stems(word: &str) -> Vec<String> {
    let Some(stem) = word.strip_suffix("ing").filter(|s| s.len() >= 2) else {
        return Vec::new();
    };
    let mut out = vec![stem.to_string(), format!("{stem}e")];
    let b = stem.as_bytes();
    if b.len() >= 3 && b[b.len() - 1] == b[b.len() - 2] {
        out.push(stem[..stem.len() - 1].to_string());
    }
    out
}

/// The verb at the start of `words`: its kind and how many words it took (particles included). A gerund counts
/// as its verb (`would you mind picking up …`, `… and placing it in the basket`).
pub(crate) fn verb_at(words: &[&str]) -> Option<(VerbKind, usize)> {
    use Action::*;
    let first = *words.first()?;
    let next = words.get(1).copied();
    let kind =
        verb_kind(first).or_else(|| gerund_stems(first).iter().find_map(|s| verb_kind(s)))?;
    // `close to` is a preposition, not the verb; the caller only asks at clause starts, where it cannot be.
    let particle = match (kind, next) {
        (VerbKind::Fixed(Acquire), Some("up" | "out")) => 1,
        (VerbKind::Fixed(Transfer), Some("down" | "back" | "away")) => 1,
        _ => 0,
    };
    Some((kind, 1 + particle))
}

/// A particle that completes or changes a verb: `on`/`off` for [`VerbKind::OnOff`], `open`/`closed`/`shut`
/// for [`VerbKind::Slide`] (and harmlessly for open/close themselves).
pub(crate) fn particle_action(kind: VerbKind, word: &str) -> Option<Action> {
    match (kind, word) {
        (VerbKind::OnOff, "on") => Some(Action::TurnOn),
        (VerbKind::OnOff, "off") => Some(Action::TurnOff),
        (VerbKind::Slide, "open") => Some(Action::Open),
        (VerbKind::Slide, "closed" | "shut") => Some(Action::Close),
        // `pull out the drawer`, `slide out the compartment`.
        (VerbKind::Slide, "out") => Some(Action::Open),
        (VerbKind::Secure, "closed" | "shut") => Some(Action::Close),
        _ => None,
    }
}

/// Particles that may trail a verb phrase and carry no meaning for the plan (`pick the bowl up`).
pub(crate) fn is_empty_particle(word: &str) -> bool {
    matches!(word, "up" | "down" | "back" | "away")
}

/// What a preposition does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PrepKind {
    /// A spatial relation that can name a destination.
    Rel(Relation),
    /// `from`, `off`, `out of`: a source, only ever a qualifier.
    From,
    /// `at`: a location qualifier (`at the back`).
    At,
    /// `with`: an attribute qualifier.
    With,
    /// `for`: a purpose or beneficiary (`for me`, `for carrying items`), which names no place and is left out of
    /// the plan's phrases.
    Purpose,
}

/// A recognised preposition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Prep {
    /// What it does.
    pub kind: PrepKind,
    /// Whether it marks motion towards its landmark (`into`, `onto`, `to …`), which lets even a pick verb take it
    /// as a destination.
    pub directional: bool,
    /// `to the right` with no landmark: the landmark is understood from context (`… and the pudding to the right`).
    pub elided: bool,
    /// How many words it spans.
    pub len: usize,
}

fn dir_relation(word: &str) -> Option<Relation> {
    match word {
        "left" => Some(Relation::LeftOf),
        "right" => Some(Relation::RightOf),
        "front" => Some(Relation::FrontOf),
        "back" | "rear" => Some(Relation::Behind),
        _ => None,
    }
}

/// The preposition at the start of `words`, longest form first.
pub(crate) fn prep_at(words: &[&str]) -> Option<Prep> {
    let w = |i: usize| words.get(i).copied().unwrap_or("");
    let rel = |r: Relation, len: usize, directional: bool| Prep {
        kind: PrepKind::Rel(r),
        directional,
        elided: false,
        len,
    };
    // `(to|on|at|in) [the] <direction> [side] of`, and the elided `to [the] <direction>`.
    if matches!(w(0), "to" | "on" | "at" | "in" | "toward" | "towards") {
        let det = usize::from(w(1) == "the");
        if let Some(r) = dir_relation(w(1 + det)) {
            // `to the right side of`, `at the front edge of`.
            let side = usize::from(is_side_noun(w(2 + det)));
            let in_front = w(0) == "in" && w(1) == "front";
            if w(2 + det + side) == "of" && (w(0) != "in" || in_front) {
                return Some(rel(
                    r,
                    3 + det + side,
                    matches!(w(0), "to" | "toward" | "towards"),
                ));
            }
            if w(0) == "to" && ends_phrase(words, 2 + det + side) {
                return Some(Prep {
                    elided: true,
                    ..rel(r, 2 + det + side, true)
                });
            }
        }
    }
    if w(0) == "on" && (w(1) == "top" || (w(1) == "the" && w(2) == "top")) {
        let det = usize::from(w(1) == "the");
        return match w(2 + det) {
            "of" => Some(rel(Relation::OnTop, 3 + det, false)),
            _ if det == 0 && ends_phrase(words, 2) => Some(rel(Relation::OnTop, 2, false)),
            _ => Some(rel(Relation::On, 1, false)),
        };
    }
    if matches!(w(0), "left" | "right") && w(1) == "of" {
        return dir_relation(w(0)).map(|r| rel(r, 2, false));
    }
    if w(0) == "in" && w(1) == "back" && w(2) == "of" {
        return Some(rel(Relation::Behind, 3, false));
    }
    let two = match (w(0), w(1)) {
        ("next" | "close" | "adjacent", "to") => Some(rel(Relation::Near, 2, false)),
        ("inside", "of") => Some(rel(Relation::In, 2, false)),
        ("on", "to") => Some(rel(Relation::On, 2, true)),
        ("out" | "off", "of") => Some(Prep {
            kind: PrepKind::From,
            directional: false,
            elided: false,
            len: 2,
        }),
        _ => None,
    };
    if two.is_some() {
        return two;
    }
    let one = |kind: PrepKind, directional: bool| {
        Some(Prep {
            kind,
            directional,
            elided: false,
            len: 1,
        })
    };
    match w(0) {
        "atop" | "above" => one(PrepKind::Rel(Relation::OnTop), false),
        "behind" => one(PrepKind::Rel(Relation::Behind), false),
        "beside" | "near" | "by" | "alongside" => one(PrepKind::Rel(Relation::Near), false),
        // `the narrow space separating the dish and the bowl`: a participle that names what lies between.
        "between" | "amid" | "amidst" | "among" | "separating" | "dividing" => {
            one(PrepKind::Rel(Relation::Between), false)
        }
        "into" => one(PrepKind::Rel(Relation::In), true),
        "in" | "inside" | "within" => one(PrepKind::Rel(Relation::In), false),
        "onto" => one(PrepKind::Rel(Relation::On), true),
        "on" | "upon" => one(PrepKind::Rel(Relation::On), false),
        "under" | "underneath" | "beneath" | "below" => one(PrepKind::Rel(Relation::Under), false),
        "to" | "towards" | "toward" => one(PrepKind::Rel(Relation::To), true),
        "from" | "off" => one(PrepKind::From, false),
        "at" => one(PrepKind::At, false),
        "with" => one(PrepKind::With, false),
        "for" => one(PrepKind::Purpose, false),
        _ => None,
    }
}

/// Nouns for a part of a thing's extent that, after a direction, still name the direction (`the right side of`,
/// `the front edge of the stove`, `the forward section`).
pub(crate) fn is_side_noun(word: &str) -> bool {
    matches!(
        word,
        "side" | "edge" | "section" | "part" | "portion" | "end" | "area" | "half"
    )
}

/// Whether a noun phrase cannot continue at `words[i]`: the end, a conjunction, or a preposition.
pub(crate) fn ends_phrase(words: &[&str], i: usize) -> bool {
    match words.get(i..) {
        None | Some([]) => true,
        Some(rest) => is_conjunction(rest[0]) || prep_at(rest).is_some(),
    }
}

/// `and`, `then`, `or`.
pub(crate) fn is_conjunction(word: &str) -> bool {
    matches!(word, "and" | "then" | "or")
}

/// Words dropped from phrases.
pub(crate) fn is_article(word: &str) -> bool {
    matches!(word, "the" | "a" | "an")
}

/// Determiners skipped at the start of a noun phrase.
pub(crate) fn is_determiner(word: &str) -> bool {
    is_article(word) || matches!(word, "this" | "that" | "these" | "those")
}

/// Determiners and possessives: a verb right after one is a noun (`the set`, `its place`).
pub(crate) fn is_possessive_or_determiner(word: &str) -> bool {
    is_determiner(word)
        || matches!(
            word,
            "its" | "your" | "my" | "our" | "their" | "his" | "her"
        )
}

/// Verbs that state where or how something is (`the bowl is on the plate`, `the mug ends up inside`).
pub(crate) fn is_copula(word: &str) -> bool {
    matches!(
        word,
        "is" | "are" | "be" | "ends" | "end" | "remains" | "stays" | "sits"
    )
}

/// Words that open a subordinate clause or an afterthought (`when cooking`, `but leave the bowls`, `so it does
/// not fall`): what follows them is not a command of the plan.
pub(crate) fn is_subordinator(word: &str) -> bool {
    matches!(
        word,
        "when"
            | "while"
            | "before"
            | "after"
            | "once"
            | "because"
            | "since"
            | "so"
            | "as"
            | "if"
            | "unless"
            | "until"
            | "without"
            | "but"
            | "where"
            | "whenever"
            | "though"
            | "although"
    )
}

/// A state word and how many words it spans: `open`/`opened`, `closed`/`shut`, `turned on`, or a bare `on`/`off`
/// with nothing after it (`the stove is on`; `is on the rack` is a place, not a state).
pub(crate) fn state_action(word: &str, next: Option<&str>) -> Option<(Action, usize)> {
    let bare_end = next.is_none_or(|n| is_conjunction(n) || is_filler(n) || n == ",");
    match (word, next) {
        ("open" | "opened", _) => Some((Action::Open, 1)),
        ("closed" | "shut" | "sealed", _) => Some((Action::Close, 1)),
        ("turned" | "switched", Some("on")) => Some((Action::TurnOn, 2)),
        ("turned" | "switched", Some("off")) => Some((Action::TurnOff, 2)),
        ("on", _) if bare_end => Some((Action::TurnOn, 1)),
        ("off", _) if bare_end => Some((Action::TurnOff, 1)),
        _ => None,
    }
}

/// Contractions written with or without their apostrophe (`thats`, `youll`, `don't`), spelled out; `None` for
/// any other word. `dont` stays one word: the clause rules read it as a prohibition.
pub(crate) fn contraction(word: &str) -> Option<&'static [&'static str]> {
    let bare: String = word.chars().filter(|c| *c != '\'').collect();
    Some(match bare.as_str() {
        "thats" => &["that", "is"],
        "whats" => &["what", "is"],
        "heres" => &["here", "is"],
        "theres" => &["there", "is"],
        "im" => &["i", "am"],
        "id" => &["i", "would"],
        "ill" => &["i", "will"],
        "ive" => &["i", "have"],
        "youll" => &["you", "will"],
        "youre" => &["you", "are"],
        "youve" => &["you", "have"],
        "youd" => &["you", "would"],
        "weve" => &["we", "have"],
        "lets" => &["let", "us"],
        "isnt" => &["is", "not"],
        "arent" => &["are", "not"],
        "cant" => &["can", "not"],
        "wont" => &["will", "not"],
        "dont" | "doesnt" | "didnt" => &["dont"],
        _ if bare != word => return contraction(&bare).or(None),
        _ => return None,
    })
}

/// Words that introduce a reduced relative clause after a noun and say nothing the qualifier after them does not
/// (`the bowl that is on the box`, `the dish located next to the plate`): dropped when a preposition follows.
pub(crate) fn is_relative_filler(word: &str) -> bool {
    matches!(
        word,
        "that"
            | "which"
            | "who"
            | "is"
            | "are"
            | "located"
            | "positioned"
            | "situated"
            | "sitting"
            | "resting"
            | "lying"
            | "placed"
            | "found"
            | "stored"
            | "kept"
            | "currently"
            | "sits"
            | "rests"
            | "lies"
    )
}

const FILLERS: &str =
    "please just kindly simply carefully gently slowly quickly again also now securely properly \
    tightly firmly afterwards afterward immediately completely fully neatly safely promptly too";

const OPENERS: &str = "now first firstly secondly finally lastly afterwards afterward next then";

/// Manner adverbs and politeness, dropped wherever they sit: they say nothing to the plan.
pub(crate) fn is_filler(word: &str) -> bool {
    FILLERS.split(' ').any(|w| w == word)
}

/// Sequencing words that may open a clause before its verb (`first`, `then`, `finally`); elsewhere they are
/// kept, since `the first drawer` needs its `first`.
pub(crate) fn is_opener(word: &str) -> bool {
    OPENERS.split(' ').any(|w| w == word)
}

const NUMBERS: &str = "one two three four five six seven eight nine ten eleven twelve";

/// A quantifier at the start of a noun phrase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Quantifier {
    /// `both`: two, or the two conjuncts that follow.
    Both,
    /// An explicit number.
    Count(usize),
    /// `all`, `every` …: no fixed count.
    Unbounded,
}

/// The quantifier `word` is, if any. Digits are read up to six places, so the value cannot overflow.
pub(crate) fn quantifier(word: &str) -> Option<Quantifier> {
    match word {
        "both" => Some(Quantifier::Both),
        "all" | "every" | "each" | "some" | "several" | "many" | "few" | "any" => {
            Some(Quantifier::Unbounded)
        }
        "pair" => Some(Quantifier::Count(2)),
        _ if !word.is_empty() && word.len() <= 6 && word.bytes().all(|b| b.is_ascii_digit()) => {
            word.parse().ok().map(Quantifier::Count)
        }
        _ => NUMBERS
            .split(' ')
            .position(|w| w == word)
            .map(|i| Quantifier::Count(i + 1)),
    }
}

const COLOURS: &str =
    "black white yellow red green blue orange brown pink purple grey gray silver gold golden beige pale";

/// Endings of made-up colour adjectives (`sunshine shaded`, `darkcolored`, `bicolor`, `two toned`).
const COLOUR_ENDINGS: &[&str] = &[
    "colored", "coloured", "color", "colour", "shaded", "hued", "toned", "tinted",
];
const MATERIALS_AND_SIZES: &str =
    "dark light small big large little tall short wooden metal plastic glass ceramic porcelain";

/// Adjectives of colour, material and size: the words that may be coordinated inside one noun phrase
/// (`the yellow and white mug`).
pub(crate) fn is_coordinable_adjective(word: &str) -> bool {
    COLOURS
        .split(' ')
        .chain(MATERIALS_AND_SIZES.split(' '))
        .any(|w| w == word)
        || COLOUR_ENDINGS.iter().any(|e| word.ends_with(e))
        || word.contains('-') && word.split('-').all(is_coordinable_adjective)
}

const POSITION_WORDS: &str = "left right middle center centre front back rear top bottom";

/// Words that name a position rather than a thing (`at the back`, `in the middle`, `on the left`).
pub(crate) fn is_position_word(word: &str) -> bool {
    POSITION_WORDS.split(' ').any(|w| w == word)
}

/// Bare-fixture part nouns that, with no `of …`, belong to the fixture last mentioned (`close the door`).
pub(crate) fn is_part_noun(word: &str) -> bool {
    matches!(word, "door" | "lid" | "hatch" | "cover")
}

/// The singular of a plural noun, by English spelling rules (`pots` → `pot`, `boxes` → `box`,
/// `cherries` → `cherry`, `tomatoes` → `tomato`); words that do not look plural come back unchanged.
pub(crate) fn singular(word: &str) -> String {
    let strip = |n: usize| word[..word.len() - n].to_string();
    if word.len() > 4 && word.ends_with("ies") {
        return format!("{}y", &word[..word.len() - 3]);
    }
    for suffix in ["sses", "shes", "ches", "xes", "zes", "oes"] {
        if word.len() > suffix.len() + 1 && word.ends_with(suffix) {
            return strip(2);
        }
    }
    if word.len() > 2
        && word.ends_with('s')
        && !word.ends_with("ss")
        && !word.ends_with("us")
        && !word.ends_with("is")
    {
        return strip(1);
    }
    word.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singular_follows_spelling_rules() {
        for (plural, one) in [
            ("pots", "pot"),
            ("boxes", "box"),
            ("cherries", "cherry"),
            ("tomatoes", "tomato"),
            ("glasses", "glass"),
            ("glass", "glass"),
            ("ketchup", "ketchup"),
            ("bowls", "bowl"),
        ] {
            assert_eq!(singular(plural), one, "{plural}");
        }
    }

    #[test]
    fn relational_prepositions_need_of_or_an_end() {
        let p = prep_at(&["to", "the", "right", "of", "the", "plate"]);
        assert_eq!(
            p.map(|p| (p.kind, p.len)),
            Some((PrepKind::Rel(Relation::RightOf), 4))
        );
        // `to the right compartment of …` is a bare `to` followed by a noun phrase.
        let p = prep_at(&["to", "the", "right", "compartment"]);
        assert_eq!(
            p.map(|p| (p.kind, p.len)),
            Some((PrepKind::Rel(Relation::To), 1))
        );
        let p = prep_at(&["to", "right"]);
        assert_eq!(
            p.map(|p| (p.kind, p.elided)),
            Some((PrepKind::Rel(Relation::RightOf), true))
        );
        // `in the back compartment` is `in` + a noun phrase, `in front of` a relation.
        let p = prep_at(&["in", "the", "back", "compartment"]);
        assert_eq!(
            p.map(|p| (p.kind, p.len)),
            Some((PrepKind::Rel(Relation::In), 1))
        );
        let p = prep_at(&["in", "front", "of", "it"]);
        assert_eq!(
            p.map(|p| (p.kind, p.len)),
            Some((PrepKind::Rel(Relation::FrontOf), 3))
        );
        let p = prep_at(&["on", "the", "top", "of", "x"]);
        assert_eq!(
            p.map(|p| (p.kind, p.len)),
            Some((PrepKind::Rel(Relation::OnTop), 4))
        );
    }
}
