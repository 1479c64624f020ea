//! Does a plan's phrase name a BDDL object or region?
//!
//! BDDL names are snake case with instance numbers (`akita_black_bowl_1`, `basket_1_contain_region`,
//! `living_room_table_plate_right_region`). A phrase matches a name when:
//! 1. its core (the words before its first qualifying preposition: `black bowl` of `black bowl on stove`) has at
//!    least one content word, and every content word is one of the name's words, directly or by [`SYNONYMS`]:
//!    names carry brand and material prefixes the instructions leave out (`akita`, `chefmate`, `wooden`, `new`),
//!    so extra words in the name are fine, but a phrase word the name lacks is not (`black bowl` ≠ `white_bowl_1`);
//! 2. position words the phrase uses to choose between identical objects (`left plate`, `right bowl`,
//!    `middle black bowl`) are exempt, since instance numbers cannot be checked against them, unless the name
//!    carries a conflicting one (`top drawer` ≠ `cabinet_1_bottom_region`);
//! 3. a directional relation (`to the right of`, `in front of`) needs its direction in the name
//!    (`…_plate_right_region`), and a direction in the name needs a relation or phrase word that gives it.
//!
//! Exempt words besides positions: packaging (`box`: `cream cheese box` ~ `cream_cheese_1`) and parts (`door`:
//! `door of microwave` ~ `microwave_1`).

use probeact_taskparse::Relation;

/// A phrase word and the name words it may stand for (LIBERO's instructions and asset names differ here).
pub const SYNONYMS: &[(&str, &[&str])] = &[
    ("white", &["porcelain"]), // `white mug` is `porcelain_mug`
    ("cup", &["mug"]),
    ("frying", &["frypan"]),
    ("pan", &["frypan"]),
    ("drawer", &["cabinet", "region"]), // a drawer is a region of a cabinet (`wooden_cabinet_1_top_region`)
    ("layer", &["region"]),             // `top layer of the drawer`
    ("cabinet", &["shelf"]), // the two-layer shelf is called a cabinet (`on top of the cabinet`)
    ("compartment", &["contain"]), // `back compartment of the caddy` is `desk_caddy_1_back_contain_region`
    ("cookies", &["cookie"]),
];

const STOPWORDS: &[&str] = &["and", "of"];
const PACKAGING_AND_PARTS: &[&str] = &["box", "door", "lid"];
/// Words after which a phrase only qualifies its core (`black bowl next to plate`).
const QUALIFIER_STARTS: &[&str] = &[
    "between", "next", "beside", "near", "from", "at", "on", "in", "inside", "not", "under",
    "behind", "with", "to", "by",
];
/// Position words by axis: two words of one axis conflict.
const AXES: &[&[&str]] = &[
    &["top", "bottom", "middle"],
    &["left", "right"],
    &["front", "back"],
    &["center", "centre"],
];

/// The words of a BDDL name: split at `_`, instance numbers dropped.
pub fn name_words(name: &str) -> Vec<String> {
    name.split('_')
        .filter(|w| !w.is_empty() && !w.bytes().all(|b| b.is_ascii_digit()))
        .map(str::to_string)
        .collect()
}

/// The core words of a phrase (hyphens split, qualifiers cut).
pub fn core_words(phrase: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, w) in phrase.split_whitespace().enumerate() {
        if i > 0 && QUALIFIER_STARTS.contains(&w) {
            break;
        }
        out.extend(w.split('-').filter(|p| !p.is_empty()).map(str::to_string));
    }
    out
}

fn axis(word: &str) -> Option<usize> {
    AXES.iter().position(|a| a.contains(&word))
}

fn direction(relation: Option<Relation>) -> Option<&'static str> {
    match relation? {
        Relation::LeftOf => Some("left"),
        Relation::RightOf => Some("right"),
        Relation::FrontOf => Some("front"),
        Relation::Behind => Some("back"),
        _ => None,
    }
}

fn covered(word: &str, name: &[String]) -> bool {
    name.iter().any(|n| n == word)
        || SYNONYMS
            .iter()
            .any(|(w, alts)| *w == word && alts.iter().any(|a| name.iter().any(|n| n == a)))
}

/// Whether `phrase` (with the relation it was given, for targets) names the BDDL `name`.
pub fn matches(phrase: &str, relation: Option<Relation>, name: &str) -> bool {
    let name = name_words(name);
    let core = core_words(phrase);
    let mut content = 0;
    for w in &core {
        if STOPWORDS.contains(&w.as_str()) {
            continue;
        }
        if let Some(ax) = axis(w) {
            // A position word: fine unless the name holds a different word of the same axis.
            let conflict = name.iter().any(|n| axis(n) == Some(ax) && n != w);
            if conflict {
                return false;
            }
            continue;
        }
        if PACKAGING_AND_PARTS.contains(&w.as_str()) {
            continue;
        }
        if !covered(w, &name) {
            return false;
        }
        content += 1;
    }
    content > 0 && directions_agree(&core, relation, &name)
}

/// Rule 3 alone: a directional relation needs its direction in the name, and a directional region
/// (`…_plate_right_region`) must be asked for by the relation or a core word of the phrase.
fn directions_agree(core: &[String], relation: Option<Relation>, name: &[String]) -> bool {
    if let Some(d) = direction(relation) {
        if !name.iter().any(|n| n == d) {
            return false;
        }
    }
    let region = name.last().is_some_and(|n| n == "region");
    !["left", "right", "front", "back"].iter().any(|d| {
        region
            && name.iter().any(|n| n == d)
            && direction(relation) != Some(*d)
            && !core.iter().any(|w| w == d)
    })
}

/// Whether nothing in `phrase` contradicts the BDDL `name`, for phrases that describe rather than name
/// (`the white liquid commonly obtained from cows` for `milk_1`, `the woven container` for `basket_1`): it
/// [`matches`] the name, or it names none of the scene's instances (`scene`) and its position words and
/// relation agree with the name (rules 2 and 3). A phrase that names another thing in the scene (`plate` where
/// the goal says `bowl`) is a contradiction however it is worded.
pub fn consistent(phrase: &str, relation: Option<Relation>, name: &str, scene: &[String]) -> bool {
    if matches(phrase, relation, name) {
        return true;
    }
    if scene.iter().any(|e| matches(phrase, None, e)) {
        return false;
    }
    let words = name_words(name);
    let core = core_words(phrase);
    let conflict = core
        .iter()
        .any(|w| axis(w).is_some_and(|ax| words.iter().any(|n| axis(n) == Some(ax) && n != w)));
    !conflict && directions_agree(&core, relation, &words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_issue_examples_match() {
        assert!(matches("black bowl", None, "akita_black_bowl_1"));
        assert!(matches(
            "black bowl between plate and ramekin",
            None,
            "akita_black_bowl_1"
        ));
        assert!(matches(
            "basket",
            Some(Relation::In),
            "basket_1_contain_region"
        ));
        assert!(matches(
            "stove",
            Some(Relation::On),
            "flat_stove_1_cook_region"
        ));
        assert!(matches(
            "cabinet",
            Some(Relation::OnTop),
            "wooden_cabinet_1_top_side"
        ));
        assert!(matches(
            "plate",
            Some(Relation::RightOf),
            "living_room_table_plate_right_region"
        ));
        assert!(matches("yellow and white mug", None, "white_yellow_mug_1"));
        assert!(matches("white mug", None, "porcelain_mug_1"));
    }

    #[test]
    fn mismatches_are_caught() {
        assert!(!matches("black bowl", None, "white_bowl_1"));
        assert!(!matches("yellow and white mug", None, "porcelain_mug_1"));
        assert!(!matches(
            "plate",
            Some(Relation::On),
            "living_room_table_plate_right_region"
        ));
        assert!(!matches(
            "plate",
            Some(Relation::LeftOf),
            "living_room_table_plate_right_region"
        ));
        assert!(!matches(
            "top drawer of cabinet",
            Some(Relation::In),
            "white_cabinet_1_bottom_region"
        ));
        assert!(!matches(
            "right compartment of caddy",
            Some(Relation::To),
            "study_table_desk_caddy_right_region"
        ));
        assert!(!matches("left", Some(Relation::On), "plate_1"));
    }

    #[test]
    fn descriptions_are_consistent_unless_they_name_something_else() {
        let scene: Vec<String> = ["basket_1", "milk_1", "plate_1", "ketchup_1"]
            .map(String::from)
            .into();
        let c = |phrase, relation, name| consistent(phrase, relation, name, &scene);
        assert!(c("white liquid obtained from cows", None, "milk_1"));
        assert!(c(
            "woven container",
            Some(Relation::In),
            "basket_1_contain_region"
        ));
        assert!(!c("ketchup", None, "milk_1"), "names another scene object");
        assert!(!c(
            "front of cooker",
            Some(Relation::To),
            "main_table_stove_back_region"
        ));
        assert!(c(
            "front of cooker",
            Some(Relation::To),
            "main_table_stove_front_region"
        ));
        assert!(!c(
            "dish",
            Some(Relation::LeftOf),
            "living_room_table_plate_right_region"
        ));
        assert!(!c(
            "top compartment",
            Some(Relation::In),
            "wooden_cabinet_1_bottom_region"
        ));
    }
}
