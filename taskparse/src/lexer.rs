//! Text → tokens: case folding, punctuation, possessives.
//!
//! Tokens are plain strings. Words are lower-case runs of letters and digits (any script), with inner
//! apostrophes and hyphens kept (`yellow-white`); `","` and `"."` stand for the punctuation the grammar reads
//! (commas, and sentence ends `. ; : ! ?`). Possessives are rewritten into `of` phrases, so
//! `the cabinet’s middle drawer` reads exactly like `the middle drawer of the cabinet`.

use crate::lexicon::{
    contraction, is_conjunction, is_determiner, is_possessive_or_determiner, is_relative_filler,
    prep_at, verb_at, PrepKind,
};

/// The comma token.
pub(crate) const COMMA: &str = ",";
/// The sentence-end token.
pub(crate) const STOP: &str = ".";
/// The possessive marker, split off `…'s` words and then rewritten away.
const POSSESSIVE: &str = "'s";

/// Lower-cases and splits `input` into tokens, then rewrites possessives.
pub(crate) fn tokenize(input: &str) -> Vec<String> {
    let input = capital_sentences(input);
    let chars: Vec<char> = input
        .chars()
        .flat_map(char::to_lowercase)
        .map(|c| match c {
            // Typographic apostrophes and primes all mean the ASCII one here.
            '\u{2019}' | '\u{2018}' | '\u{02bc}' | '`' | '\u{2032}' => '\'',
            '\u{2010}' | '\u{2011}' => '-',
            other => other,
        })
        .collect();
    let mut tokens = Vec::new();
    let mut word = String::new();
    for (i, &c) in chars.iter().enumerate() {
        let next_alnum = chars.get(i + 1).is_some_and(|n| n.is_alphanumeric());
        // Inner apostrophes and hyphens stay in the word (`don't`, `yellow-white`); outer ones are punctuation.
        let inner_mark = (c == '\'' || c == '-') && !word.is_empty() && next_alnum;
        if c.is_alphanumeric() || inner_mark {
            word.push(c);
        } else {
            flush(&mut word, &mut tokens);
            match c {
                ',' => tokens.push(COMMA.to_string()),
                '.' | ';' | ':' | '!' | '?' => tokens.push(STOP.to_string()),
                _ => {}
            }
        }
    }
    flush(&mut word, &mut tokens);
    reduce_relatives(rewrite_possessives(canonical_phrases(we_will(its_is(
        tokens,
    )))))
}

/// `… and well add the silverware later`: `well` opening a clause before a verb is `we'll` written without its
/// apostrophe; the adverb (`as well`, `mix well`) stays.
fn we_will(tokens: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(tokens.len());
    for (i, t) in tokens.iter().enumerate() {
        let opens =
            i == 0 || matches!(tokens[i - 1].as_str(), "and" | "then" | "so" | COMMA | STOP);
        let rest: Vec<&str> = tokens[i + 1..].iter().take(3).map(String::as_str).collect();
        // A verb the parser does not know still shows by its object right after it (`well mix it later`).
        let unknown_verb = rest.get(1).is_some_and(|o| matches!(*o, "it" | "them"));
        if t == "well" && opens && (verb_at(&rest).is_some() || unknown_verb) {
            out.extend(["we", "will"].map(String::from));
        } else {
            out.push(t.clone());
        }
    }
    out
}

/// `… in the bottom drawer of the cabinet Be sure to close it`: with no punctuation, a capitalised word after a
/// lower-case one starts a sentence when it is a word that opens one (a verb the parser knows, a pronoun, a
/// modal, politeness or a lead-in such as `Remember`); a `.` is put before it. Names (`the Italian coffee
/// maker`) and text written all in one case are left as they are.
fn capital_sentences(input: &str) -> std::borrow::Cow<'_, str> {
    let opens = |w: &str| {
        let bare: String = w
            .chars()
            .filter(|c| c.is_alphanumeric() || *c == '\'')
            .collect();
        let lower = bare.to_lowercase();
        let first = contraction(&lower).map_or(lower.as_str(), |c| c[0]);
        crate::lexicon::verb_kind(first).is_some()
            || crate::lexicon::is_filler(first)
            || crate::frame::is_leadin(first)
            || matches!(
                first,
                "it" | "its"
                    | "the"
                    | "this"
                    | "that"
                    | "would"
                    | "will"
                    | "thanks"
                    | "thank"
                    | "let"
                    | "ignore"
            )
    };
    let capitalised = |w: &str| {
        let mut cs = w.chars().filter(|c| c.is_alphabetic());
        cs.next().is_some_and(char::is_uppercase) && cs.all(char::is_lowercase)
    };
    let lower_word = |w: &str| {
        w.chars().all(|c| c.is_alphanumeric() && !c.is_uppercase())
            && w.chars().any(char::is_alphabetic)
    };
    let words: Vec<&str> = input.split_whitespace().collect();
    let cuts: Vec<usize> = (1..words.len())
        .filter(|&i| lower_word(words[i - 1]) && capitalised(words[i]) && opens(words[i]))
        .collect();
    if cuts.is_empty() {
        return std::borrow::Cow::Borrowed(input);
    }
    let mut out = String::with_capacity(input.len() + 2 * cuts.len());
    for (i, w) in words.iter().enumerate() {
        if i > 0 {
            out.push(' ');
        }
        if cuts.contains(&i) {
            out.push_str(". ");
        }
        out.push_str(w);
    }
    std::borrow::Cow::Owned(out)
}

/// `its closed`, `its turned on`: `its` before a state or a participle is `it is` written without its
/// apostrophe (the possessive comes before a noun).
fn its_is(tokens: Vec<String>) -> Vec<String> {
    let mut out = Vec::with_capacity(tokens.len());
    for (i, t) in tokens.iter().enumerate() {
        let next = tokens.get(i + 1).map(String::as_str);
        let state = next.is_some_and(|n| {
            matches!(
                n,
                "closed"
                    | "shut"
                    | "opened"
                    | "sealed"
                    | "turned"
                    | "switched"
                    | "secured"
                    | "centered"
            )
        });
        // `its important to store it`, `its time to set the table`: `its` with an infinitive after the next word.
        let infinitive = tokens.get(i + 2).is_some_and(|w| w == "to")
            && tokens
                .get(i + 3)
                .is_some_and(|v| verb_at(&[v.as_str()]).is_some());
        if t == "its" && (state || infinitive) {
            out.push("it".to_string());
            out.push("is".to_string());
        } else {
            out.push(t.clone());
        }
    }
    out
}

/// A direction word's variants after a determiner (`the rear section`, `the forefront of`), spelled as the
/// direction words the grammar reads as relations (`back`, `front`, `left`, `right`) and the plan uses; `None`
/// for any other word. Levels (`upper`, `lowest`) are no relation and stay as written.
fn canonical_direction(word: &str) -> Option<&'static str> {
    Some(match word {
        "rear" | "hind" => "back",
        "forefront" | "foremost" | "forward" | "fore" => "front",
        "leftmost" | "lefthand" => "left",
        "rightmost" | "righthand" | "starboard" => "right",
        _ => return None,
    })
}

/// Rewrites that make variants of one construction read alike:
/// - direction variants after a determiner (`the rear section` → `the back section`, [`canonical_direction`]);
/// - `along with`, `as well as` → `and`: coordination;
/// - `(to|on|at) its right [side]` → `to the right of it`: the possessive of a direction is its landmark;
/// - `right` before a spatial preposition (`right on the plate`, `right beside it`) intensifies and goes;
/// - `(to|in|into) [a|the] (closed|open|…) (position|state)` → the state word: a state named as a place.
fn canonical_phrases(tokens: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(tokens.len());
    let mut i = 0;
    while i < tokens.len() {
        let t = tokens[i].as_str();
        let next = tokens.get(i + 1).map(String::as_str);
        let after_det = out.last().is_some_and(|p| is_possessive_or_determiner(p));
        // `the cooking appliances forward section`: before a part noun the variant is a direction, too.
        let before_part = next.is_some_and(crate::lexicon::is_side_noun);
        if let Some(c) = canonical_direction(t).filter(|_| after_det || before_part) {
            out.push(c.to_string());
            i += 1;
            continue;
        }
        if (t == "along" && next == Some("with"))
            || (t == "as" && next == Some("well") && tokens.get(i + 2).is_some_and(|w| w == "as"))
        {
            out.push("and".to_string());
            i += if t == "as" { 3 } else { 2 };
            continue;
        }
        let dir = tokens.get(i + 2).map(String::as_str);
        if matches!(t, "to" | "on" | "at")
            && next == Some("its")
            && dir.is_some_and(|d| matches!(d, "left" | "right" | "front" | "back"))
        {
            let side = usize::from(tokens.get(i + 3).is_some_and(|w| w == "side"));
            out.extend(["to", "the", dir.unwrap_or_default(), "of", "it"].map(String::from));
            i += 3 + side;
            continue;
        }
        // `to a closed position`, `in the open state`: a state named as a place is the state itself (`push the
        // compartment to a closed position` → `push the compartment closed`).
        let det = usize::from(next.is_some_and(crate::lexicon::is_article));
        let state = tokens.get(i + 1 + det).map(String::as_str);
        let noun = tokens.get(i + 2 + det).map(String::as_str);
        if matches!(t, "to" | "in" | "into")
            && state.is_some_and(|w| matches!(w, "closed" | "shut" | "open" | "opened" | "sealed"))
            && matches!(noun, Some("position" | "state"))
        {
            out.push(state.unwrap_or_default().to_string());
            i += 3 + det;
            continue;
        }
        // `beside it to the right`: nearness and a direction from one landmark are the direction alone.
        let near_len = match (t, next) {
            ("beside" | "near" | "by", _) => 1,
            ("next", Some("to")) => 2,
            _ => 0,
        };
        let tail: Vec<&str> = tokens[i..]
            .iter()
            .skip(near_len)
            .take(4)
            .map(String::as_str)
            .collect();
        if near_len > 0 {
            if let ["it", "to", "the", d @ ("left" | "right"), ..] = tail.as_slice() {
                if tokens.get(i + near_len + 4).is_none_or(|w| w != "of") {
                    out.extend(["to", "the", d, "of", "it"].map(String::from));
                    i += near_len + 4;
                    continue;
                }
            }
        }
        // `right now`, `right away`: the intensifier goes with its adverb's filler.
        if t == "right" && !after_det && matches!(next, Some("now" | "away")) {
            i += 1;
            continue;
        }
        if t == "right" && !after_det && next != Some("of") {
            let rest: Vec<&str> = tokens[i + 1..].iter().take(5).map(String::as_str).collect();
            if prep_at(&rest).is_some_and(|p| matches!(p.kind, PrepKind::Rel(_))) {
                i += 1;
                continue;
            }
        }
        out.push(tokens[i].clone());
        i += 1;
    }
    out
}

/// `the bowl that is on the box`, `the dish located next to the plate`, `the bowl you will find in the drawer`
/// → `the bowl on the box` …: the words between a noun and its qualifying preposition go; `used to`/`meant to`
/// (a purpose) becomes `for`, so that `to` is not read as a destination.
fn reduce_relatives(mut tokens: Vec<String>) -> Vec<String> {
    let mut i = 1;
    while i < tokens.len() {
        let words: Vec<&str> = tokens.iter().map(String::as_str).collect();
        if matches!(words[i - 1], "used" | "meant" | "designed" | "intended") && words[i] == "to" {
            tokens[i] = "for".to_string();
            i += 1;
            continue;
        }
        let mut j = i;
        let you_find = matches!(words[i], "you" | "we")
            && words
                .get(i + 1)
                .is_some_and(|w| matches!(*w, "will" | "can" | "may" | "should"))
            && words
                .get(i + 2)
                .is_some_and(|w| matches!(*w, "find" | "see"));
        if you_find {
            j = i + 3;
        }
        // A copula alone is the statement's (`the bottle is on the rack`); after `that`/`which` it is a relative.
        let copula_first = matches!(words[i], "is" | "are" | "sits" | "rests" | "lies");
        while !copula_first && j < words.len() && is_relative_filler(words[j]) {
            j += 1;
        }
        let after_noun = !matches!(words[i - 1], COMMA | STOP)
            && !is_determiner(words[i - 1])
            && !is_conjunction(words[i - 1]);
        if j > i && after_noun && prep_at(&words[j..]).is_some() {
            // `that is`, `which is`: a relative clause, kept as one mark (`which`), so the grammar knows the
            // phrase after it qualifies the noun rather than saying where it goes (`put the bowl that is next to
            // the ramekin on the plate`).
            let relative = matches!(words[i], "that" | "which" | "who");
            if relative {
                tokens.splice(i..j, ["which".to_string()]);
            } else {
                tokens.drain(i..j);
            }
        }
        i += 1;
    }
    tokens
}

fn flush(word: &mut String, tokens: &mut Vec<String>) {
    if word.is_empty() {
        return;
    }
    let w = std::mem::take(word);
    if let Some(words) = contraction(&w) {
        tokens.extend(words.iter().map(|w| w.to_string()));
        return;
    }
    match w.strip_suffix(POSSESSIVE) {
        Some(stem) if !stem.is_empty() => {
            tokens.push(stem.to_string());
            tokens.push(POSSESSIVE.to_string());
        }
        _ => tokens.push(w),
    }
}

/// Whether `tokens[i]` can sit inside a noun phrase (so a possessive's owner or possessed part may span it).
fn np_internal(tokens: &[String], i: usize) -> bool {
    let t = tokens[i].as_str();
    let rest: Vec<&str> = tokens[i..].iter().take(5).map(String::as_str).collect();
    !(t == COMMA
        || t == STOP
        || t == POSSESSIVE
        || is_determiner(t)
        || is_conjunction(t)
        || prep_at(&rest).is_some()
        || verb_at(&rest).is_some())
}

/// `[det] owner 's possessed` → `[det] possessed of the owner`; a marker with no owner or nothing possessed is
/// dropped.
fn rewrite_possessives(mut tokens: Vec<String>) -> Vec<String> {
    while let Some(k) = tokens.iter().position(|t| t == POSSESSIVE) {
        let mut start = k;
        while start > 0 && np_internal(&tokens, start - 1) {
            start -= 1;
        }
        let mut end = k + 1;
        while end < tokens.len() && np_internal(&tokens, end) {
            end += 1;
        }
        if start == k || end == k + 1 {
            tokens.remove(k);
            continue;
        }
        let owner: Vec<String> = tokens[start..k].to_vec();
        let mut replacement: Vec<String> = tokens[k + 1..end].to_vec();
        replacement.push("of".to_string());
        replacement.push("the".to_string());
        replacement.extend(owner);
        tokens.splice(start..end, replacement);
    }
    tokens
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(s: &str) -> Vec<String> {
        tokenize(s)
    }

    #[test]
    fn folds_case_and_splits_punctuation() {
        assert_eq!(
            toks("Put the Bowl, then STOP."),
            ["put", "the", "bowl", ",", "then", "stop", "."]
        );
        assert_eq!(toks("(place)  \"it\"!"), ["place", "it", "."]);
    }

    #[test]
    fn keeps_inner_hyphens_and_apostrophes() {
        assert_eq!(toks("yellow-white mug"), ["yellow-white", "mug"]);
        assert_eq!(toks("-dash- o'clock"), ["dash", "o'clock"]);
    }

    #[test]
    fn variants_of_one_construction_read_alike() {
        assert_eq!(
            toks("the rear section of the lowest drawer").join(" "),
            "the back section of the lowest drawer"
        );
        // Only after a determiner: `lower the bowl` keeps its verb.
        assert_eq!(toks("lower the bowl").join(" "), "lower the bowl");
        assert_eq!(
            toks("put the soup along with the sauce").join(" "),
            "put the soup and the sauce"
        );
        assert_eq!(
            toks("add the pudding to its right").join(" "),
            "add the pudding to the right of it"
        );
        assert_eq!(
            toks("place it right on the plate").join(" "),
            "place it on the plate"
        );
        assert_eq!(
            toks("the bowl right of the plate").join(" "),
            "the bowl right of the plate"
        );
    }

    #[test]
    fn a_capitalised_opener_mid_text_starts_a_sentence() {
        assert_eq!(
            toks("put it in the drawer Be sure to close it").join(" "),
            "put it in the drawer . be sure to close it"
        );
        assert_eq!(
            toks("pick up the bowl Its next to the plate").join(" "),
            "pick up the bowl . its next to the plate"
        );
        // Names, a sentence's own start, and text in one case stay as they are.
        assert_eq!(
            toks("Position the Italian coffee maker on the stove").join(" "),
            "position the italian coffee maker on the stove"
        );
        assert_eq!(
            toks("PUT IT IN THE DRAWER BE SURE").join(" "),
            "put it in the drawer be sure"
        );
        assert_eq!(
            toks("put it down. Then close it").join(" "),
            "put it down . then close it"
        );
    }

    #[test]
    fn rewrites_possessives_into_of_phrases() {
        assert_eq!(
            toks("open the cabinet’s middle drawer"),
            ["open", "the", "middle", "drawer", "of", "the", "cabinet"]
        );
        assert_eq!(
            toks("move the plate to the stove's front"),
            ["move", "the", "plate", "to", "the", "front", "of", "the", "stove"]
        );
        // Nothing possessed: the marker is dropped.
        assert_eq!(toks("the robot's"), ["the", "robot"]);
    }

    #[test]
    fn contractions_read_with_or_without_apostrophes() {
        assert_eq!(toks("youll find it"), ["you", "will", "find", "it"]);
        assert_eq!(toks("you'll find it"), ["you", "will", "find", "it"]);
        assert_eq!(toks("Don't spill"), ["dont", "spill"]);
        assert_eq!(toks("dont spill"), ["dont", "spill"]);
    }

    #[test]
    fn reduced_relatives_leave_the_qualifier() {
        // A relative pronoun stays as the mark `which`: what follows qualifies the noun.
        assert_eq!(
            toks("the bowl thats on the box"),
            ["the", "bowl", "which", "on", "the", "box"]
        );
        assert_eq!(
            toks("the dish located next to the plate"),
            ["the", "dish", "next", "to", "the", "plate"]
        );
        assert_eq!(
            toks("the bowl youll find in the drawer"),
            ["the", "bowl", "in", "the", "drawer"]
        );
        assert_eq!(
            toks("the jar used to store salt"),
            ["the", "jar", "used", "for", "store", "salt"]
        );
        // Without a preposition after them they stay: `is` is the grammar's to read.
        assert_eq!(toks("the bowl is open"), ["the", "bowl", "is", "open"]);
    }
}
