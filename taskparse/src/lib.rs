//! Instruction → multi-step plan (ProbeAct §3.5, "Multi-Step Task Support").
//!
//! The paper splits an instruction into N (pick, place) subtask pairs on the keywords *both*, *two* and *and*;
//! after each `Placed` event the loop blacklists the placed object, resets the tracker and clears the CBF zones.
//! This crate produces those pairs, and also the steps that are not pick-and-place (open/close a drawer or the
//! microwave, turn the stove on or off, push an object), so the loop knows which subtask it is in.
//!
//! ```
//! use probeact_taskparse::{parse, Relation, Step};
//! let plan = parse("turn on the stove and put the moka pot on it")?;
//! assert_eq!(plan.steps, [
//!     Step::TurnOn { object: "stove".into() },
//!     Step::PickPlace { object: "moka pot".into(), target: "stove".into(), relation: Relation::On },
//! ]);
//! # Ok::<(), probeact_taskparse::ParseError>(())
//! ```
//!
//! # How it parses
//! Not a table of known instructions: a small grammar over closed-class words (verbs and their particles,
//! prepositions, determiners, quantifiers, pronouns, colour/material adjectives, in `lexicon`); every other
//! word is a noun-phrase word, so unseen objects parse the same way (`put the zorbly gadget into the blue
//! crate` works).
//! 1. `lexer`: case folding, punctuation, possessives (`the cabinet’s middle drawer` → `the middle drawer of
//!    the cabinet`).
//! 2. `grammar`: clauses split at `,`/`and`/`then` only where a verb follows; inside a clause `and` joins
//!    objects (`both the alphabet soup and the tomato sauce`), colour adjectives (`the yellow and white mug`, one
//!    object) or closes `between A and B`; quantifiers expand plurals (`both moka pots`, `two bowls`).
//! 3. `resolve`: the verb decides which prepositional phrase is the destination (for `put`, the first spatial
//!    one that is not a bare position, so `the black bowl at the back on the plate` goes on the plate; for
//!    `pick`, none unless directional, so `pick up the bowl on the stove` keeps `on stove` as a qualifier);
//!    `it`, `them`, bare `inside` and `to the right` are resolved from earlier mentions by role; a pick clause
//!    followed by `place it …` is one (pick, place) step.
//!
//! Phrases are normalised: lower case, articles dropped, punctuation trimmed (see [`plan`]).
//!
//! # Agreement with LIBERO (measured 2026-12-13)
//! `tests/libero_bddl.rs` parses the `(:language …)` of every BDDL file that `./setup.sh libero` installs and
//! checks the plan against the file's `(:goal …)`: pick-place and push steps one-to-one with the `On`/`In`
//! atoms (object and target phrases matching the atoms' names), every `Open`/`Close`/`Turnon`/`Turnoff` atom
//! covered by a step of that kind, every articulation step backed by an atom or by the instruction's own words.
//! Files whose goal contradicts their own instruction are named exceptions in that test, with the reason.
//!
//! | suites | files | agree | named exceptions | agree, exceptions aside |
//! |---|---|---|---|---|
//! | libero_spatial | 10 | 10 (100 %) | 0 | 100 % |
//! | libero_object | 10 | 10 (100 %) | 0 | 100 % |
//! | libero_goal | 10 | 10 (100 %) | 0 | 100 % |
//! | libero_10 | 10 | 9 (90 %) | 1 | 100 % |
//! | libero_90 | 90 | 87 (96.7 %) | 3 | 100 % |
//! | **LIBERO, all five** | 130 | 126 (96.9 %) | 4 | 100 % |
//! | libero_spatial_lan (LIBERO-PRO paraphrases) | 10 | 10 (100 %) | 0 | 100 % |
//! | libero_object_lan | 10 | 10 (100 %) | 0 | 100 % |
//! | libero_goal_lan | 10 | 10 (100 %) | 0 | 100 % |
//! | libero_10_lan | 10 | 9 (90 %) | 1 | 100 % |
//! | **paraphrases, all four** | 40 | 39 (97.5 %) | 1 | 100 % |
//! | the other 59 LIBERO-PRO folders (`_swap`, `_object`, `_task`, `_with_*`, `_temp_*`, …) | 554 | 503 (90.8 %) | — | — |
//!
//! The five exceptions: three goals also demand `(Turnon flat_stove_1)` that their instructions (`put both moka
//! pots on the stove`, its paraphrase, `put the right moka pot on the stove`) never mention, and two say `to the
//! right compartment of the caddy` where the goal is the table region right of the caddy. The other LIBERO-PRO
//! folders keep the original words while changing the scene on purpose, so their 51 disagreements are by design:
//! goals about a `red_sticker_1` or `black_bowl_1` the words do not name (`_object`, `_with_trigger*`), the
//! `akita` the words keep after the asset lost it (`libero_spatial_object`), the unmentioned stove again, and
//! five `libero_study_table` instructions truncated in the files (`Prepare a meal by mixing popco`), which are
//! parse errors. What the check cannot see: which of two identical objects a position word picks (`left plate`
//! is accepted for `plate_1` and for `plate_2`), and `On` against `In` (LIBERO writes `On` for `in the bowl` and
//! `In` for `on the cabinet shelf`, so the goal's predicate is not compared with the relation). The matcher's
//! synonyms (`white mug` ~ `porcelain_mug`, `frying pan` ~ `frypan`, `drawer` ~ a
//! cabinet region, the two-layer shelf called a `cabinet`) are listed and explained in
//! `tests/support/names.rs`.
//!
//! # Cost
//! `benches/parse.rs`: parsing all ten LIBERO-10 instructions takes 82 µs (criterion interval 80–85 µs), about
//! 8 µs an instruction, on an `Intel(R) Xeon(R) Processor` with 2 cores shared with other builds, 2026-12-13.
//! A plan is parsed once per episode, so this never touches the control loop's budget.
//!
//! # Contents
//! - [`parse`]: the entry point; [`MAX_INPUT_BYTES`], [`MAX_STEPS`] bound the work.
//! - [`Plan`], [`Step`], [`Relation`] ([`plan`]): the output, with `Display` (a canonical instruction that
//!   `parse` reads back) and serde.
//! - [`ParseError`]: what went wrong and in which clause.

mod context;
mod error;
mod frame;
mod grammar;
mod lexer;
mod lexicon;
mod phrase;
pub mod plan;
mod resolve;

pub use error::ParseError;
pub use plan::{Plan, Relation, Step};

/// The longest instruction accepted, in bytes; task instructions are a sentence or two, and the bound keeps
/// arbitrary input cheap.
pub const MAX_INPUT_BYTES: usize = 4096;

/// The most steps a plan may have; a count beyond it (`put 1000 bowls …`) is an error, not an allocation.
pub const MAX_STEPS: usize = 64;

/// Parses a task instruction into an ordered [`Plan`].
///
/// Errors name the clause and the word that could not be read; the function never panics on any input.
pub fn parse(instruction: &str) -> Result<Plan, ParseError> {
    if instruction.len() > MAX_INPUT_BYTES {
        return Err(ParseError::TooLong {
            len: instruction.len(),
            max: MAX_INPUT_BYTES,
        });
    }
    let mut discourse = resolve::Discourse::new(MAX_STEPS);
    let mut any = false;
    let mut index = 0;
    for sentence in frame::imperative(lexer::tokenize(instruction)) {
        discourse.context(&sentence.context);
        for tokens in grammar::split_clauses(&sentence.tokens) {
            if let Some(clause) = grammar::parse_clause(index, &tokens, MAX_STEPS)? {
                discourse.clause(&clause)?;
                any = true;
            }
            index += 1;
        }
    }
    if !any {
        return Err(ParseError::Empty);
    }
    Ok(Plan {
        steps: discourse.finish()?,
    })
}

#[cfg(test)]
mod tests;

/// The README's example, compiled and run as a doctest (`cargo test --doc`).
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
