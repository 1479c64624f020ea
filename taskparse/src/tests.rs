//! Behaviour of [`crate::parse`] on the examples and on the constructions the grammar claims.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::{parse, ParseError, Plan, Relation, Step};

fn pp(object: &str, target: &str, relation: Relation) -> Step {
    Step::PickPlace {
        object: object.into(),
        target: target.into(),
        relation,
    }
}

fn steps(instruction: &str) -> Vec<Step> {
    match parse(instruction) {
        Ok(plan) => plan.steps,
        Err(e) => panic!("{instruction:?}: {e}"),
    }
}

// The four examples of the issue.

#[test]
fn both_x_and_y_gives_two_steps_with_one_target() {
    assert_eq!(
        steps("put both the alphabet soup and the tomato sauce in the basket"),
        [
            pp("alphabet soup", "basket", Relation::In),
            pp("tomato sauce", "basket", Relation::In),
        ]
    );
}

#[test]
fn both_plural_gives_two_steps() {
    assert_eq!(
        steps("put both moka pots on the stove"),
        [
            pp("moka pot", "stove", Relation::On),
            pp("moka pot", "stove", Relation::On),
        ]
    );
}

#[test]
fn it_resolves_to_the_fixture_just_turned_on() {
    assert_eq!(
        steps("turn on the stove and put the moka pot on it"),
        [
            Step::TurnOn {
                object: "stove".into()
            },
            pp("moka pot", "stove", Relation::On),
        ]
    );
}

#[test]
fn coordinated_colours_are_one_object() {
    assert_eq!(steps("put the white mug on the left plate and put the yellow and white mug on the right plate"), [
        pp("white mug", "left plate", Relation::On),
        pp("yellow and white mug", "right plate", Relation::On),
    ]);
}

// More of the grammar.

#[test]
fn pick_then_place_it_is_one_step_and_keeps_the_qualifier() {
    assert_eq!(
        steps(
            "Pick up the black bowl between the plate and the ramekin and place it on the plate."
        ),
        [pp(
            "black bowl between plate and ramekin",
            "plate",
            Relation::On
        )]
    );
    assert_eq!(
        steps("pick up the black bowl on the stove and place it on the plate"),
        [pp("black bowl on stove", "plate", Relation::On)]
    );
}

#[test]
fn elided_object_after_a_pick_is_what_was_picked() {
    assert_eq!(
        steps("take black bowl next to ramekin and place on plate"),
        [pp("black bowl next to ramekin", "plate", Relation::On)]
    );
}

#[test]
fn close_it_after_a_placement_closes_the_container() {
    assert_eq!(
        steps("put the black bowl in the bottom drawer of the cabinet and close it"),
        [
            pp("black bowl", "bottom drawer of cabinet", Relation::In),
            Step::Close {
                object: "bottom drawer of cabinet".into()
            },
        ]
    );
}

#[test]
fn bare_inside_refers_to_the_opened_drawer() {
    assert_eq!(
        steps("Open the top layer of the drawer and put the bowl inside"),
        [
            Step::Open {
                object: "top layer of drawer".into()
            },
            pp("bowl", "top layer of drawer", Relation::In),
        ]
    );
}

#[test]
fn bare_positions_qualify_instead_of_targeting() {
    assert_eq!(
        steps("put the black bowl at the back on the plate"),
        [pp("black bowl at back", "plate", Relation::On)]
    );
    assert_eq!(
        steps("stack the black bowl in the middle on the black bowl at the front"),
        [pp(
            "black bowl in middle",
            "black bowl at front",
            Relation::On
        )]
    );
}

#[test]
fn directional_relations_are_kept_apart_from_on() {
    assert_eq!(
        steps("put the chocolate pudding to the right of the plate"),
        [pp("chocolate pudding", "plate", Relation::RightOf)]
    );
    assert_eq!(
        steps("push the plate to the front of the stove"),
        [Step::Push {
            object: "plate".into(),
            target: "stove".into(),
            relation: Relation::FrontOf
        }]
    );
    assert_eq!(
        steps("put the bowl on the top of the drawer"),
        [pp("bowl", "drawer", Relation::OnTop)]
    );
}

#[test]
fn gapping_and_elided_landmarks() {
    assert_eq!(
        steps("place white mug on plate and chocolate pudding to right"),
        [
            pp("white mug", "plate", Relation::On),
            pp("chocolate pudding", "plate", Relation::RightOf),
        ]
    );
    assert_eq!(
        steps("place white mug on left plate and yellow-white mug on right plate"),
        [
            pp("white mug", "left plate", Relation::On),
            pp("yellow-white mug", "right plate", Relation::On),
        ]
    );
}

#[test]
fn them_after_a_stack_is_the_stack_base() {
    assert_eq!(
        steps("stack the left bowl on the right bowl and place them in the tray"),
        [
            pp("left bowl", "right bowl", Relation::On),
            pp("right bowl", "tray", Relation::In),
        ]
    );
}

#[test]
fn them_after_a_multi_pick_is_every_object() {
    assert_eq!(
        steps("pick up the ketchup and the milk, then put them in the basket"),
        [
            pp("ketchup", "basket", Relation::In),
            pp("milk", "basket", Relation::In),
        ]
    );
}

#[test]
fn particles_before_or_after_the_object_and_possessives() {
    assert_eq!(
        steps("switch stove on and put moka pot on it"),
        [
            Step::TurnOn {
                object: "stove".into()
            },
            pp("moka pot", "stove", Relation::On),
        ]
    );
    assert_eq!(
        steps("Turn the stove off"),
        [Step::TurnOff {
            object: "stove".into()
        }]
    );
    assert_eq!(
        steps("open the cabinet’s middle drawer"),
        [Step::Open {
            object: "middle drawer of cabinet".into()
        }]
    );
    assert_eq!(
        steps("slide open the top drawer"),
        [Step::Open {
            object: "top drawer".into()
        }]
    );
    assert_eq!(
        steps("push the drawer shut"),
        [Step::Close {
            object: "drawer".into()
        }]
    );
}

#[test]
fn a_bare_door_belongs_to_the_last_fixture() {
    assert_eq!(
        steps("place yellow and white mug in microwave and close door"),
        [
            pp("yellow and white mug", "microwave", Relation::In),
            Step::Close {
                object: "door of microwave".into()
            },
        ]
    );
}

#[test]
fn numbers_expand_and_a_lone_pick_is_a_pick() {
    assert_eq!(steps("put two bowls in the basket").len(), 2);
    assert_eq!(
        steps("put 3 bowls in the basket")[2],
        pp("bowl", "basket", Relation::In)
    );
    assert_eq!(
        steps("pick up the book"),
        [Step::Pick {
            object: "book".into()
        }]
    );
    assert_eq!(
        steps("Please pick up the book; then open the microwave!"),
        [
            Step::Pick {
                object: "book".into()
            },
            Step::Open {
                object: "microwave".into()
            },
        ]
    );
}

#[test]
fn sequencing_words_open_clauses_but_stay_inside_phrases() {
    assert_eq!(
        steps("First open the microwave, then put the mug inside, and finally close it."),
        [
            Step::Open {
                object: "microwave".into()
            },
            pp("mug", "microwave", Relation::In),
            Step::Close {
                object: "microwave".into()
            },
        ]
    );
    assert_eq!(
        steps("now open the first drawer"),
        [Step::Open {
            object: "first drawer".into()
        }]
    );
    assert_eq!(
        steps("put the bowl on the plate then put the mug in the basket").len(),
        2
    );
}

#[test]
fn empty_particles_anywhere_in_the_verb_phrase() {
    assert_eq!(
        steps("pick the bowl up and put it in the basket"),
        [pp("bowl", "basket", Relation::In)]
    );
    assert_eq!(
        steps("put the bowl back on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
    assert_eq!(
        steps("put down the bowl gently on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
}

#[test]
fn lists_with_commas_and_later_qualifiers() {
    assert_eq!(
        steps("put the ketchup, the milk and the butter in the basket"),
        [
            pp("ketchup", "basket", Relation::In),
            pp("milk", "basket", Relation::In),
            pp("butter", "basket", Relation::In),
        ]
    );
    assert_eq!(
        steps("pick up the bowl and put it on the plate next to the mug"),
        [pp("bowl", "plate next to mug", Relation::On)]
    );
    assert_eq!(
        steps("move the mug to the left of the plate"),
        [pp("mug", "plate", Relation::LeftOf)]
    );
}

#[test]
fn an_elided_direction_as_a_qualifier_names_no_landmark() {
    // Regression: the qualifier used to keep its article and append the resolved landmark.
    let plan = parse("put the bowl on the plate to the right").unwrap();
    assert_eq!(plan.steps, [pp("bowl", "plate to right", Relation::On)]);
    assert_eq!(parse(&plan.to_string()).unwrap(), plan);
}

#[test]
fn it_as_a_placed_object_prefers_what_moved_last() {
    assert_eq!(
        steps("put the bowl on the stove and then place it on the plate"),
        [
            pp("bowl", "stove", Relation::On),
            pp("bowl", "plate", Relation::On),
        ]
    );
}

#[test]
fn unseen_nouns_parse_the_same_way() {
    assert_eq!(
        steps("put the zorbly gadget into the blue crate and close the crate lid"),
        [
            pp("zorbly gadget", "blue crate", Relation::In),
            Step::Close {
                object: "crate lid".into()
            },
        ]
    );
}

#[test]
fn errors_name_the_problem() {
    assert_eq!(parse(""), Err(ParseError::Empty));
    assert_eq!(parse(" ,. ;"), Err(ParseError::Empty));
    // `the bowl goes on the plate` is a stated goal now (`frame::goal_statement`); a verb nobody knows is not.
    assert!(matches!(
        parse("wash the bowl on the plate"),
        Err(ParseError::UnknownVerb { clause: 0, .. })
    ));
    assert!(matches!(
        parse("put the bowl"),
        Err(ParseError::MissingTarget { .. })
    ));
    assert!(matches!(
        parse("turn the stove"),
        Err(ParseError::MissingParticle { .. })
    ));
    assert!(matches!(
        parse("close it"),
        Err(ParseError::UnresolvedPronoun { .. })
    ));
    assert!(matches!(
        parse("put all bowls on the plate"),
        Err(ParseError::UnsupportedQuantity { .. })
    ));
    assert!(matches!(
        parse("put the bowl or the mug on the plate"),
        Err(ParseError::Disjunction { .. })
    ));
    assert!(matches!(
        parse("put 1000 bowls on the plate"),
        Err(ParseError::TooManySteps { .. })
    ));
    assert!(matches!(
        parse(&"a ".repeat(3000)),
        Err(ParseError::TooLong { .. })
    ));
    assert!(matches!(
        parse("open"),
        Err(ParseError::MissingObject { .. })
    ));
}

#[test]
fn display_reads_back_and_serde_round_trips() {
    for instruction in [
        "turn on the stove and put the moka pot on it",
        "put the white mug on the left plate and put the yellow and white mug on the right plate",
        "pick up the black bowl between the plate and the ramekin and place it on the plate",
        "stack the left bowl on the right bowl and place them in the tray",
        "push the plate to the front of the stove",
        "put the bowl between the plate and the ramekin",
        "pick up the book, then close the microwave door",
    ] {
        let plan = parse(instruction).unwrap();
        assert_eq!(
            parse(&plan.to_string()).unwrap(),
            plan,
            "{instruction} -> {plan}"
        );
        let json = serde_json::to_string(&plan).unwrap();
        assert_eq!(serde_json::from_str::<Plan>(&json).unwrap(), plan, "{json}");
    }
    let plan = parse("put both moka pots on the stove").unwrap();
    assert_eq!(
        plan.to_string(),
        "pick up moka pot and put it on stove, then pick up moka pot and put it on stove"
    );
    assert_eq!(
        plan.pick_place_pairs(),
        [("moka pot", "stove"), ("moka pot", "stove")]
    );
}

#[test]
fn a_pronoun_may_name_a_thing_of_the_dropped_preamble() {
    let basket = |o: &str| vec![pp(o, "basket", Relation::In)];
    assert_eq!(
        steps(
            "The ketchup belongs with the condiments please pick it up and place it in the basket"
        ),
        basket("ketchup")
    );
    assert_eq!(
        steps("The black bowl needs relocation please pick it up and put it in the basket"),
        basket("black bowl")
    );
    assert_eq!(
        steps("The recipe calls for milk first pick it up and place it in the basket"),
        basket("milk")
    );
    assert_eq!(
        steps("The bbq sauce is on the counter pick it up and place it in the basket"),
        basket("bbq sauce")
    );
    // A place of the preamble is what a later bare `inside` names, not what `it` moves.
    assert_eq!(
        steps("The basket is ready now please pick up the alphabet soup and place it inside"),
        basket("alphabet soup")
    );
    assert_eq!(
        steps("The bowl goes in the top drawer so open it"),
        [Step::Open {
            object: "top drawer".into()
        }]
    );
    // `them` names a coordinated pair of the preamble.
    assert_eq!(
        steps("The alphabet soup and cream cheese box are on the counter please put them in the basket"),
        [
            pp("alphabet soup", "basket", Relation::In),
            pp("cream cheese box", "basket", Relation::In)
        ]
    );
    // With nothing in the preamble to name, `it` is still an error.
    assert!(matches!(
        parse("After a while pick it up"),
        Err(ParseError::UnresolvedPronoun { .. })
    ));
}

#[test]
fn secure_places_or_closes() {
    assert_eq!(
        steps("secure the milk in the basket"),
        [pp("milk", "basket", Relation::In)]
    );
    assert_eq!(
        steps("put the mug in the microwave and secure the door"),
        [
            pp("mug", "microwave", Relation::In),
            Step::Close {
                object: "door of microwave".into()
            }
        ]
    );
    assert_eq!(
        steps("put the bowl in the drawer and secure it shut"),
        [
            pp("bowl", "drawer", Relation::In),
            Step::Close {
                object: "drawer".into()
            }
        ]
    );
}

#[test]
fn between_keeps_the_first_landmarks_description() {
    assert_eq!(
        steps("pick up the bowl between the dish used for serving food and the ramekin and place it on the plate"),
        [pp("bowl between dish used and ramekin", "plate", Relation::On)]
    );
}

#[test]
fn and_before_a_determiner_starts_another_object_even_in_a_description() {
    assert_eq!(
        steps("place the can of soup with letter pasta and the box of cheese into the basket"),
        [
            pp("can of soup with letter pasta", "basket", Relation::In),
            pp("box of cheese", "basket", Relation::In)
        ]
    );
}

#[test]
fn an_object_left_out_of_a_placing_verb_is_the_thing_last_moved() {
    assert_eq!(
        steps("The bowl goes in the top drawer so open it and put inside now"),
        [
            Step::Open {
                object: "top drawer".into()
            },
            pp("bowl", "top drawer", Relation::In)
        ]
    );
    // With nothing moved before, it is still an error.
    assert!(matches!(
        parse("open the drawer and put inside"),
        Err(ParseError::MissingObject { .. })
    ));
}

#[test]
fn above_all_of_one_thing_and_or_before_a_gerund() {
    assert_eq!(
        steps("place the dish above the cupboard"),
        [pp("dish", "cupboard", Relation::OnTop)]
    );
    assert_eq!(
        steps("put all the cream cheese in the bowl"),
        [pp("cream cheese", "bowl", Relation::In)]
    );
    assert!(matches!(
        parse("put all the bowls in the basket"),
        Err(ParseError::UnsupportedQuantity { .. })
    ));
    assert_eq!(
        steps("place the bottle atop the unit used for displaying or storing items"),
        [pp("bottle", "unit", Relation::OnTop)]
    );
}

#[test]
fn long_inputs_stay_cheap() {
    // Each `between … at` once re-read its rest when no `and` came (exponential), and a referent holding the
    // previous one doubled every clause; both are bounded now.
    let text = "a next top bowl moka between put at ".repeat(100);
    let _ = parse(&text);
    let text = "put both between in , mug stack bowl please ".repeat(90);
    let _ = parse(&text[..crate::MAX_INPUT_BYTES.min(text.len())]);
}

#[test]
fn a_spatial_phrase_after_a_describing_participle_describes() {
    assert_eq!(
        steps("pick up the condiment used on burgers and fries and place it in the basket"),
        [pp(
            "condiment used on burgers and fries",
            "basket",
            Relation::In
        )]
    );
}

#[test]
fn a_relative_clause_qualifies_and_a_source_keeps_its_place() {
    // `that is next to the ramekin` says which bowl; `on the plate` where it goes.
    assert_eq!(
        steps("Could you put the black bowl thats next to the ramekin on the plate"),
        [pp("black bowl next to ramekin", "plate", Relation::On)]
    );
    assert_eq!(
        steps("Ensure the black bowl thats on the ramekin is placed on the plate"),
        [pp("black bowl on ramekin", "plate", Relation::On)]
    );
    // Without the relative pronoun the first spatial phrase is still the destination.
    assert_eq!(
        steps("put the black bowl next to the ramekin on the plate"),
        [pp("black bowl", "ramekin on plate", Relation::Near)]
    );
    // Between a source and a `to`, a spatial phrase says where the source is.
    assert_eq!(
        steps("move the black bowl from its current spot on the ramekin to the plate"),
        [pp(
            "black bowl from its current spot on ramekin",
            "plate",
            Relation::To
        )]
    );
    // With no `to` after it, a phrase after a source is the destination, as before.
    assert_eq!(
        steps("move the black bowl from the stove onto the plate"),
        [pp("black bowl from stove", "plate", Relation::On)]
    );
}

/// The fourth pass over LIBERO-plus's rewordings (2026-12-21): one test per rule.
mod fourth_pass;
