//! Heating: things get hot by turning on the heater they stand on (`heat up the moka pot on the stove`).

use super::*;

/// Whether `word` names getting something hot (`heat`, `heating`).
pub(super) fn is_heat(word: &str) -> bool {
    matches!(word, "heat" | "heating" | "brew" | "brewing")
}

/// A participle that, after `get NP`, says the thing is to be heated (`get the moka pot brewing`).
pub(super) fn is_heating_state(word: &str) -> bool {
    matches!(
        word,
        "brewing" | "going" | "heating" | "cooking" | "boiling" | "warming"
    )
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
