//! Properties of `parse` over generated input: it never panics, its phrases are normalised, case does not
//! matter, and `Display`/serde round-trip.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use proptest::sample::select;

use probeact_taskparse::{parse, Plan, Relation, Step, MAX_INPUT_BYTES, MAX_STEPS};

/// Words that drive the grammar into its deeper paths (verbs, particles, prepositions, pronouns, quantifiers,
/// punctuation), mixed with nouns and adjectives.
const WORDS: &[&str] = &[
    "put", "place", "pick", "up", "take", "stack", "push", "slide", "open", "close", "turn",
    "switch", "on", "off", "in", "into", "inside", "to", "the", "a", "of", "top", "front", "back",
    "left", "right", "middle", "next", "between", "and", "then", "or", "it", "them", "both", "two",
    "all", "1000", "0", "not", "at", "from", "under", "behind", "bowl", "plate", "stove", "drawer",
    "door", "yellow", "white", "mug", "moka", "pots", ",", ".", "'s", "’s", "please", "after",
    "that", "shut", "closed", "side", "by", "one",
];

/// Clause openers, so that most generated strings get past the verb.
const VERBS: &[&str] = &[
    "put", "pick up", "take", "open", "close", "turn", "stack", "push", "place", "",
];

fn word_salad() -> impl Strategy<Value = String> {
    (select(VERBS), prop::collection::vec(select(WORDS), 0..24))
        .prop_map(|(verb, words)| format!("{verb} {}", words.join(" ")))
}

/// The normalisation the crate promises for every phrase it returns.
fn assert_normalised(phrase: &str) -> Result<(), TestCaseError> {
    prop_assert!(!phrase.is_empty(), "empty phrase");
    prop_assert_eq!(phrase.trim(), phrase);
    prop_assert!(!phrase.contains("  "), "double space in {phrase:?}");
    prop_assert_eq!(phrase.to_lowercase(), phrase);
    for w in phrase.split(' ') {
        prop_assert!(!matches!(w, "a" | "an" | "the"), "article in {phrase:?}");
        prop_assert!(
            w.chars().next().is_some_and(char::is_alphanumeric),
            "punctuation at {w:?} in {phrase:?}"
        );
        prop_assert!(
            w.chars().last().is_some_and(char::is_alphanumeric),
            "punctuation at {w:?} in {phrase:?}"
        );
    }
    Ok(())
}

fn check_plan(plan: &Plan) -> Result<(), TestCaseError> {
    prop_assert!(!plan.steps.is_empty() && plan.steps.len() <= MAX_STEPS);
    for step in &plan.steps {
        assert_normalised(step.object())?;
        if let Some((target, _)) = step.target() {
            assert_normalised(target)?;
        }
    }
    Ok(())
}

const OBJECTS: &[&str] = &[
    "black bowl",
    "moka pot",
    "alphabet soup",
    "cream cheese box",
    "yellow and white mug",
    "wine bottle",
    "ketchup",
    "frying pan",
    "zorbly gadget",
    "black bowl next to plate",
    "book in middle",
    "akita black bowl between plate and ramekin",
];
const PLAIN_OBJECTS: &[&str] = &[
    "plate",
    "black bowl",
    "cream cheese",
    "yellow-white mug",
    "orange juice",
];
const TARGETS: &[&str] = &[
    "plate",
    "basket",
    "stove",
    "top drawer of cabinet",
    "back compartment of caddy",
    "wooden tray",
    "plate next to stove",
];
const FIXTURES: &[&str] = &[
    "microwave",
    "top drawer of cabinet",
    "stove",
    "door of microwave",
    "middle layer of drawer",
];
const RELATIONS: &[Relation] = &[
    Relation::On,
    Relation::In,
    Relation::OnTop,
    Relation::Under,
    Relation::LeftOf,
    Relation::RightOf,
    Relation::FrontOf,
    Relation::Behind,
    Relation::Near,
    Relation::To,
];

/// Openings with no command in them, as LIBERO-plus writes them.
const LEADS: &[&str] = &[
    "Please",
    "Could you please",
    "Would you mind",
    "After washing your hands",
    "For our dinner setup",
    "Before the guests arrive",
    "As part of todays chores please",
    "I need you to",
    "Lets get organized",
    "On this lovely morning could you",
];
/// Sentences that comment on the task, as LIBERO-plus writes them after or before the command.
const COMMENTS: &[&str] = &[
    "It helps with organization",
    "Thanks",
    "The guests will be here soon",
    "It is a lovely morning",
];
/// Endings that add no step.
const TAILS: &[&str] = &[
    "please",
    "when cooking",
    "for me please",
    "can you handle that",
    "but dont spill anything",
    "before the guests arrive",
    "okay",
    "just like we do every morning",
    "and let it rest",
    "and well add the rest later",
];

fn step() -> impl Strategy<Value = Step> {
    let s = |x: &&str| x.to_string();
    prop_oneof![
        (select(OBJECTS), select(TARGETS), select(RELATIONS)).prop_map(move |(o, t, r)| {
            Step::PickPlace {
                object: s(&o),
                target: s(&t),
                relation: r,
            }
        }),
        (
            select(OBJECTS),
            select(&["plate and ramekin", "stove and basket"][..])
        )
            .prop_map(move |(o, t)| Step::PickPlace {
                object: s(&o),
                target: s(&t),
                relation: Relation::Between
            }),
        (select(PLAIN_OBJECTS), select(TARGETS), select(RELATIONS)).prop_map(move |(o, t, r)| {
            Step::Push {
                object: s(&o),
                target: s(&t),
                relation: r,
            }
        }),
        select(OBJECTS).prop_map(move |o| Step::Pick { object: s(&o) }),
        select(FIXTURES).prop_map(move |o| Step::Open { object: s(&o) }),
        select(FIXTURES).prop_map(move |o| Step::Close { object: s(&o) }),
        select(FIXTURES).prop_map(move |o| Step::TurnOn { object: s(&o) }),
        select(FIXTURES).prop_map(move |o| Step::TurnOff { object: s(&o) }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2048, ..ProptestConfig::default() })]

    #[test]
    fn any_text_gives_ok_or_err(text in any::<String>()) {
        if let Ok(plan) = parse(&text) {
            check_plan(&plan)?;
        }
    }

    #[test]
    fn odd_unicode_gives_ok_or_err(text in "[\\PC\\p{M}\u{200b}\u{202e}\u{fe0f}’'-]{0,64}") {
        let _ = parse(&text);
        let _ = parse(&format!("put the {text} on the plate"));
    }

    #[test]
    fn long_text_gives_ok_or_err(unit in word_salad(), n in 1usize..400) {
        let text = unit.repeat(n);
        let result = parse(&text);
        if text.len() > MAX_INPUT_BYTES {
            prop_assert!(result.is_err());
        }
    }

    #[test]
    fn grammar_words_give_ok_or_err_and_normalised_plans(text in word_salad()) {
        if let Ok(plan) = parse(&text) {
            check_plan(&plan)?;
        }
    }

    #[test]
    fn case_does_not_matter(text in word_salad()) {
        prop_assert_eq!(parse(&text.to_uppercase()), parse(&text));
    }

    #[test]
    fn display_reads_back(steps in prop::collection::vec(step(), 1..5)) {
        let plan = Plan { steps };
        let text = plan.to_string();
        prop_assert_eq!(parse(&text), Ok(plan), "{}", text);
    }

    /// A leading adverbial, politeness or request frame, or a trailing subordinate clause, changes nothing
    /// (`frame::split_preamble`, `frame::drop_adjuncts`).
    #[test]
    fn skippable_frames_never_change_the_plan(
        steps in prop::collection::vec(step(), 1..4),
        lead in select(LEADS),
        tail in select(TAILS),
    ) {
        let plan = Plan { steps };
        let text = plan.to_string();
        prop_assert_eq!(parse(&format!("{lead} {text}")), Ok(plan.clone()), "{} {}", lead, text);
        prop_assert_eq!(parse(&format!("{text} {tail}")), Ok(plan), "{} {}", text, tail);
    }

    /// Heating a thing on a heater is placing it there and turning the heater on (`frame::heating`), and a goal
    /// framed with `make sure` reads as the command that reaches it, a second statement after it too
    /// (`frame::goal_clauses`).
    #[test]
    fn heating_and_stated_goals_read_as_their_commands(
        object in select(PLAIN_OBJECTS),
        heater in select(&["stove", "burner", "cooking appliance", "flat stove"][..]),
        fixture in select(&["microwave", "top drawer of cabinet", "door"][..]),
        lead in select(LEADS),
        frame in select(&["make sure", "Please make sure", "Could you ensure", "Ensure that"][..]),
    ) {
        let heat = parse(&format!("{lead} heat up the {object} on the {heater}"));
        prop_assert_eq!(heat, parse(&format!("put the {object} on the {heater} and turn on the {heater}")));
        let goal = parse(&format!("{frame} the {object} is on the {heater} and the {fixture} is closed"));
        prop_assert_eq!(goal, parse(&format!("put the {object} on the {heater} and close the {fixture}")));
    }

    /// A sentence that neither commands nor frames a goal, before or after the command, adds no step
    /// (`frame::drop_comments`); without punctuation a capitalised opener starts it (`lexer::capital_sentences`).
    #[test]
    fn comment_sentences_never_change_the_plan(
        steps in prop::collection::vec(step(), 1..4),
        comment in select(COMMENTS),
        stop in select(&[". ", " "][..]),
    ) {
        let plan = Plan { steps };
        let text = plan.to_string();
        prop_assert_eq!(parse(&format!("{text}{stop}{comment}")), Ok(plan.clone()), "{} {}", text, comment);
        prop_assert_eq!(parse(&format!("{comment}. {text}")), Ok(plan), "{} {}", comment, text);
    }

    /// A placing verb with nowhere to go is held for the `it` a later clause places (`resolve`, `unplaced`), and
    /// a time clause addressed to `you` asks for what it says (`frame::command_at`).
    #[test]
    fn held_placements_read_as_one_step(
        object in select(PLAIN_OBJECTS),
        target in select(TARGETS),
        verb in select(&["move", "relocate", "take"][..]),
        place in select(&["set it on", "place it on", "put it on"][..]),
        when in select(&["until you", "when you", "after you"][..]),
    ) {
        let one = parse(&format!("put the {object} on the {target}"));
        prop_assert!(one.is_ok());
        prop_assert_eq!(parse(&format!("{verb} the {object} and {place} the {target}")), one.clone());
        prop_assert_eq!(parse(&format!("We are not done {when} put the {object} on the {target}")), one);
    }

    /// A state named as a place is the state (`lexer::canonical_phrases`), forbidding a state asks for the
    /// opposite one (`frame::causative_state`), and an obligation stated before a command is a goal of its own
    /// (`frame::goal_statement`).
    #[test]
    fn states_and_obligations_read_as_their_commands(
        object in select(PLAIN_OBJECTS),
        fixture in select(&["microwave", "top drawer of cabinet", "drawer", "cabinet door"][..]),
        target in select(TARGETS),
        det in select(&["a", "the"][..]),
        modal in select(&["needs to go", "should go", "must be placed", "goes"][..]),
    ) {
        let close = parse(&format!("close the {fixture}"));
        prop_assert!(close.is_ok());
        prop_assert_eq!(parse(&format!("push the {fixture} to {det} closed position")), close);
        let open = parse(&format!("open the {fixture}"));
        prop_assert_eq!(parse(&format!("pull the {fixture} into {det} open position")), open);
        prop_assert_eq!(
            parse(&format!("put the {object} in the {fixture} and dont leave the {fixture} open")),
            parse(&format!("put the {object} in the {fixture} and close the {fixture}"))
        );
        prop_assert_eq!(
            parse(&format!("The {object} {modal} on the {target} and please close the {fixture}")),
            parse(&format!("put the {object} on the {target} and close the {fixture}"))
        );
    }

    /// `do this with X`, `move X accordingly`, `so does X` and `dont forget X` repeat the placement last stated
    /// (`frame::pro_verb_placement`).
    #[test]
    fn pro_verbs_repeat_the_placement_last_stated(
        things in select(&["bowl", "mug", "cup", "jar"][..]),
        places in select(&["plate", "tray", "shelf", "basket"][..]),
        rel in select(&["on", "in", "next to"][..]),
        object in select(PLAIN_OBJECTS),
        other in select(&["butter", "ketchup", "milk"][..]),
    ) {
        let want = parse(&format!("put the {object} {rel} the {places}"));
        prop_assert!(want.is_ok());
        prop_assert_eq!(parse(&format!("We keep {things}s {rel} {places}s. Please do this with the {object}")), want.clone());
        prop_assert_eq!(parse(&format!("We keep {things}s {rel} {places}s. Move the {object} accordingly")), want);
        let both = parse(&format!("put the {object} {rel} the {places} and put the {other} {rel} the {places}"));
        prop_assert_eq!(parse(&format!("The {object} goes {rel} the {places} and so does the {other}")), both.clone());
        prop_assert_eq!(parse(&format!("put the {object} {rel} the {places} and dont forget the {other} too")), both);
    }

    #[test]
    fn serde_round_trips_any_plan(phrases in prop::collection::vec(any::<String>(), 1..6), r in select(RELATIONS)) {
        let steps = phrases
            .iter()
            .map(|p| Step::PickPlace { object: p.clone(), target: p.chars().rev().collect(), relation: r })
            .chain(phrases.iter().map(|p| Step::TurnOff { object: p.clone() }))
            .collect();
        let plan = Plan { steps };
        let json = serde_json::to_string(&plan).unwrap();
        prop_assert_eq!(serde_json::from_str::<Plan>(&json).unwrap(), plan);
    }
}
