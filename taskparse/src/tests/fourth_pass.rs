//! Rules of the fourth pass (2026-12-21), each on the construction it reads and on a near miss it must leave
//! alone.

use crate::{parse, ParseError, Relation, Step};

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

fn close(object: &str) -> Step {
    Step::Close {
        object: object.into(),
    }
}

#[test]
fn a_placing_verb_with_nowhere_to_go_is_held_for_the_next_placement() {
    assert_eq!(
        steps("move the black bowl from the stove and set it on the plate"),
        [pp("black bowl from stove", "plate", Relation::On)]
    );
    assert_eq!(
        steps("move the bowl then place it in the basket"),
        [pp("bowl", "basket", Relation::In)]
    );
    // With no later placement the verb still lacks its target, whatever follows.
    for text in ["move the bowl", "move the bowl and open the drawer"] {
        assert!(
            matches!(parse(text), Err(ParseError::MissingTarget { .. })),
            "{text}"
        );
    }
}

#[test]
fn a_verb_right_after_a_preposition_is_a_noun() {
    assert_eq!(
        steps("the ketchup is out of place pick it up and put it in the basket"),
        [pp("ketchup", "basket", Relation::In)]
    );
    // `to` and `by` still introduce verbs.
    assert_eq!(
        steps("remember to put the bowl on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
}

#[test]
fn why_dont_you_asks() {
    assert_eq!(
        steps("why dont you turn on the stove"),
        [Step::TurnOn {
            object: "stove".into()
        }]
    );
    // After a subject the verb still states: `we turn on the stove` asks nothing.
    assert!(parse("we turn on the stove").is_err());
}

#[test]
fn lead_ins_of_certainty_and_sequence() {
    assert_eq!(
        steps("put the bowl in the drawer and be certain to close the drawer"),
        [pp("bowl", "drawer", Relation::In), close("drawer")]
    );
    assert_eq!(
        steps("put the bowl in the drawer and make certain its closed"),
        [pp("bowl", "drawer", Relation::In), close("drawer")]
    );
    assert_eq!(
        steps("put the mug in the microwave and ensure to secure its door"),
        [pp("mug", "microwave", Relation::In), close("its door")]
    );
    assert_eq!(
        steps("put the bowl in the drawer then proceed to push the drawer shut"),
        [pp("bowl", "drawer", Relation::In), close("drawer")]
    );
}

#[test]
fn a_state_named_as_a_place_is_the_state() {
    assert_eq!(
        steps("put the bowl in the drawer then push the drawer to a closed position"),
        [pp("bowl", "drawer", Relation::In), close("drawer")]
    );
    assert_eq!(
        steps("put the mug in the microwave and set the door in a closed position"),
        [
            pp("mug", "microwave", Relation::In),
            close("door of microwave")
        ]
    );
    assert_eq!(
        steps("move its panel to a shut position"),
        [close("its panel")]
    );
    assert_eq!(
        steps("open the drawer and pull the door into the open position"),
        [
            Step::Open {
                object: "drawer".into()
            },
            Step::Open {
                object: "door of drawer".into()
            }
        ]
    );
    // A place after the state word keeps the placement: `closed` qualifies nothing here.
    assert_eq!(
        steps("put the bowl in the closed drawer"),
        [pp("bowl", "closed drawer", Relation::In)]
    );
    // `position` not after a state is a noun of the place.
    assert_eq!(
        steps("move the bowl to a new position"),
        [pp("bowl", "new position", Relation::To)]
    );
}

#[test]
fn need_to_before_a_verb_is_a_modal() {
    assert_eq!(
        steps("the soup and the butter need to go in the basket"),
        [
            pp("soup", "basket", Relation::In),
            pp("butter", "basket", Relation::In)
        ]
    );
    // `I need the stove turned on` is still a wish.
    assert_eq!(
        steps("I need the stove turned on"),
        [Step::TurnOn {
            object: "stove".into()
        }]
    );
}

#[test]
fn colours_coordinate_after_any_adjective_of_an_object() {
    assert_eq!(
        steps("take that pretty yellow and white mug and put it in the microwave"),
        [pp("pretty yellow and white mug", "microwave", Relation::In)]
    );
    assert_eq!(
        steps("move the sunshine shaded and pale ceramic cup on the right dish"),
        [pp(
            "sunshine shaded and pale ceramic cup",
            "right dish",
            Relation::On
        )]
    );
    // A noun before `and` still joins two objects.
    assert_eq!(
        steps("put the bowl and white mug on the plate"),
        [
            pp("bowl", "plate", Relation::On),
            pp("white mug", "plate", Relation::On)
        ]
    );
    // In a landmark a colour after the head starts the next, unpunctuated object.
    assert_eq!(
        steps("put the white mug on the left plate yellow and white mug on the right plate").len(),
        2
    );
}

#[test]
fn a_pro_verb_repeats_the_placement_last_stated() {
    assert_eq!(
        steps("We place bowls on plates. Please do this with the black bowl"),
        [pp("black bowl", "plate", Relation::On)]
    );
    assert_eq!(
        steps("Our protocol requires bowls on plates. Implement this with the black bowl next to the plate"),
        [pp("black bowl next to plate", "plate", Relation::On)]
    );
    assert_eq!(
        steps("We keep bowls on plates. Move the black bowl accordingly"),
        [pp("black bowl", "plate", Relation::On)]
    );
    // With no placement stated before, there is nothing to repeat.
    assert!(parse("Please do this with the black bowl").is_err());
    assert!(parse("Move the black bowl accordingly").is_err());
}

#[test]
fn a_gerund_between_nouns_is_part_of_the_compound() {
    assert_eq!(
        steps("In Japanese table setting style put the bowl on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
    // After `mind` or before a determiner the gerund still commands.
    assert_eq!(
        steps("would you mind placing the bowl on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
}

fn push(object: &str, target: &str, relation: Relation) -> Step {
    Step::Push {
        object: object.into(),
        target: target.into(),
        relation,
    }
}

#[test]
fn directions_with_a_part_noun() {
    assert_eq!(
        steps("place the plate at the front edge of the stove"),
        [pp("plate", "stove", Relation::FrontOf)]
    );
    assert_eq!(
        steps("put the cup on the left part of the table"),
        [pp("cup", "table", Relation::LeftOf)]
    );
    // A direction variant before a part noun is the direction, even with no determiner before it.
    assert_eq!(
        steps("slide the dish toward the cooking appliances forward section"),
        [push(
            "dish",
            "cooking appliances front section",
            Relation::To
        )]
    );
    // Elsewhere `forward` stays as written.
    assert_eq!(
        steps("push the plate forward to the stove"),
        [push("plate forward", "stove", Relation::To)]
    );
}

#[test]
fn more_verbs_stash_and_engage() {
    assert_eq!(
        steps("open the top drawer and stash the bowl inside"),
        [
            Step::Open {
                object: "top drawer".into()
            },
            pp("bowl", "top drawer", Relation::In)
        ]
    );
    assert_eq!(
        steps("engage the stove"),
        [Step::TurnOn {
            object: "stove".into()
        }]
    );
}

#[test]
fn requests_through_a_directive_verb_or_could_we() {
    assert_eq!(
        steps("The chef recommends you put the bowl on the plate before adding food"),
        [pp("bowl", "plate", Relation::On)]
    );
    assert_eq!(
        steps("Could we place the wine bottle in the rack"),
        [pp("wine bottle", "rack", Relation::In)]
    );
    // `we place …` alone still states.
    assert!(parse("we place the wine bottle in the rack").is_err());
}

#[test]
fn what_comes_after_is_no_step() {
    // `well` opening a clause before a verb is `we'll`: the future is told, not asked.
    assert_eq!(
        steps("Put the bowl on the plate now and well add the silverware later"),
        [pp("bowl", "plate", Relation::On)]
    );
    assert_eq!(
        steps("Put the cheese in the bowl and well mix it later"),
        [pp("cheese", "bowl", Relation::In)]
    );
    assert_eq!(
        steps("put the bowl on the stove and let it preheat first"),
        [pp("bowl", "stove", Relation::On)]
    );
    // `let us` still commands.
    assert_eq!(
        steps("let us put the bowl on the stove"),
        [pp("bowl", "stove", Relation::On)]
    );
}

#[test]
fn an_apposition_naming_the_object_again_goes() {
    assert_eq!(
        steps("Open the middle drawer of the cabinet the one with the silverware in it"),
        [Step::Open {
            object: "middle drawer of cabinet".into()
        }]
    );
    // `one` as a count stays.
    assert_eq!(
        steps("put one bowl on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
}

#[test]
fn the_object_of_a_verbs_with_particle_in_a_preamble_is_an_antecedent() {
    assert_eq!(
        steps("After you finish with the bowl please put it on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
}

#[test]
fn an_infinitive_of_placing_after_the_command_is_the_next_step() {
    assert_eq!(
        steps("open the top drawer to put the bowl inside"),
        [
            Step::Open {
                object: "top drawer".into()
            },
            pp("bowl", "top drawer", Relation::In)
        ]
    );
    // A purpose of another verb is no step, and `remember to put` is a lead-in.
    assert_eq!(
        steps("put the bowl on the plate to complete the set"),
        [pp("bowl", "plate", Relation::On)]
    );
    assert_eq!(
        steps("remember to put the bowl on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
}

#[test]
fn arrange_for_frames_a_goal() {
    assert_eq!(
        steps("Arrange for the white mug to be placed on the left plate and the yellow and white mug on the right plate"),
        [
            pp("white mug", "left plate", Relation::On),
            pp("yellow and white mug", "right plate", Relation::On)
        ]
    );
    assert_eq!(
        steps("arrange for the mug to be on the plate and the pudding to be placed to the right of the plate"),
        [
            pp("mug", "plate", Relation::On),
            pp("pudding", "plate", Relation::RightOf)
        ]
    );
    // `arrange` with an object of its own still places it.
    assert_eq!(
        steps("arrange the mug on the plate"),
        [pp("mug", "plate", Relation::On)]
    );
}

#[test]
fn a_with_phrase_takes_its_direction_only_in_its_own_clause() {
    assert_eq!(
        steps("put the mug atop the dish and place the dessert with a rich flavor to the starboard side of the dish"),
        [
            pp("mug", "dish", Relation::OnTop),
            pp("dessert with rich flavor", "dish", Relation::RightOf)
        ]
    );
    assert_eq!(
        steps("put the mug on the plate with the pudding right beside it to the right"),
        [
            pp("mug", "plate", Relation::On),
            pp("pudding", "plate", Relation::RightOf)
        ]
    );
}

#[test]
fn commands_in_a_time_clause_addressed_to_you() {
    assert_eq!(
        steps("The morning isnt complete until you put the pot on the stove"),
        [pp("pot", "stove", Relation::On)]
    );
    assert_eq!(
        steps("After you turn on the stove and place the pot on it we can chat"),
        [
            Step::TurnOn {
                object: "stove".into()
            },
            pp("pot", "stove", Relation::On)
        ]
    );
    assert_eq!(
        steps("Ill prepare the ingredients while you turn on the stove okay"),
        [Step::TurnOn {
            object: "stove".into()
        }]
    );
    // `when you get a chance` asks for nothing.
    assert_eq!(
        steps("when you get a chance put the pot on the stove"),
        [pp("pot", "stove", Relation::On)]
    );
}

#[test]
fn comparisons_statements_and_means_after_the_command_go() {
    assert_eq!(
        steps("put the pot on the stove just like we do every morning"),
        [pp("pot", "stove", Relation::On)]
    );
    assert_eq!(
        steps("turn on the stove and put the pot on it the guests will be here soon"),
        [
            Step::TurnOn {
                object: "stove".into()
            },
            pp("pot", "stove", Relation::On)
        ]
    );
    assert_eq!(
        steps("put the bowl in the drawer and secure it by pushing the panel back"),
        [pp("bowl", "drawer", Relation::In), close("drawer")]
    );
    // `like` as a verb of a subject's clause is no comparison to drop, and `by` before a noun is a place.
    assert_eq!(
        steps("put the pot by the stove"),
        [pp("pot", "stove", Relation::Near)]
    );
}

#[test]
fn secure_with_a_to_phrase_closes() {
    assert_eq!(
        steps("put the bowl in the drawer and then secure the entryway to this compartment"),
        [
            pp("bowl", "drawer", Relation::In),
            close("entryway to compartment")
        ]
    );
    assert_eq!(
        steps("secure the milk in the basket"),
        [pp("milk", "basket", Relation::In)]
    );
}

#[test]
fn forbidding_a_state_asks_for_the_opposite() {
    assert_eq!(
        steps("put the bowl in the drawer and dont leave the drawer open"),
        [pp("bowl", "drawer", Relation::In), close("drawer")]
    );
    // Leaving it open, unforbidden, opens it.
    assert_eq!(
        steps("leave the drawer open"),
        [Step::Open {
            object: "drawer".into()
        }]
    );
}

#[test]
fn a_demonstrative_pronoun_before_a_verb_and_its_object() {
    assert_eq!(
        steps("After youre done with that put the box in the basket"),
        [pp("box", "basket", Relation::In)]
    );
    // `the set`, `that set of bowls`: a verb after a determiner is still a noun.
    assert!(parse("that set of bowls").is_err());
}

#[test]
fn adding_puts_into_the_container_last_talked_about() {
    assert_eq!(
        steps("The basket is almost ready just add the box and the butter to complete it"),
        [
            pp("box", "basket", Relation::In),
            pp("butter", "basket", Relation::In)
        ]
    );
    assert_eq!(
        steps("The basket is ready except for the soup and the box could you add them"),
        [
            pp("soup", "basket", Relation::In),
            pp("box", "basket", Relation::In)
        ]
    );
    // With nothing talked about there is nowhere to add it.
    assert!(matches!(
        parse("add the butter"),
        Err(ParseError::MissingTarget { .. })
    ));
    // Other placing verbs take no container from context.
    assert!(parse("The basket is ready. move the butter").is_err());
}

#[test]
fn filling_a_container_with_things_puts_them_in_it() {
    assert_eq!(
        steps("fill the basket with both the soup and the sauce"),
        [
            pp("soup", "basket", Relation::In),
            pp("sauce", "basket", Relation::In)
        ]
    );
    assert_eq!(
        steps("The basket is empty could you fill it with the soup"),
        [pp("soup", "basket", Relation::In)]
    );
}

#[test]
fn a_pro_verb_takes_its_request_words_with_it() {
    assert_eq!(
        steps(
            "The basket needs to contain both the soup and the sauce could you handle that for me"
        ),
        [
            pp("soup", "basket", Relation::In),
            pp("sauce", "basket", Relation::In)
        ]
    );
}

#[test]
fn an_obligation_states_a_goal_unless_a_command_restates_it() {
    assert_eq!(
        steps("The mug needs to go in the microwave and please close it afterward"),
        [pp("mug", "microwave", Relation::In), close("microwave")]
    );
    assert_eq!(
        steps("The white mug should be placed on the left plate and dont forget to put the red mug on the right plate"),
        [
            pp("white mug", "left plate", Relation::On),
            pp("red mug", "right plate", Relation::On)
        ]
    );
    // A later command placing it by a pronoun makes the statement its preamble: one placement, not two.
    assert_eq!(
        steps("The black bowl should go in the bottom drawer please put it there now"),
        [pp("black bowl", "bottom drawer", Relation::In)]
    );
    assert_eq!(
        steps("The bowl goes in the top drawer so open it and put inside now"),
        [
            Step::Open {
                object: "top drawer".into()
            },
            pp("bowl", "top drawer", Relation::In)
        ]
    );
    // A bare statement of how things are stays a preamble.
    assert_eq!(
        steps("The sauce is on the counter pick it up and put it in the basket"),
        [pp("sauce", "basket", Relation::In)]
    );
}

#[test]
fn so_does_repeats_the_placement() {
    assert_eq!(
        steps("The box goes in the basket and so does the butter please handle both items"),
        [
            pp("box", "basket", Relation::In),
            pp("butter", "basket", Relation::In)
        ]
    );
}

#[test]
fn drawing_a_thing_with_nowhere_to_send_it_opens_it() {
    assert_eq!(
        steps("Slide the upper drawer and place the dish within"),
        [
            Step::Open {
                object: "upper drawer".into()
            },
            pp("dish", "upper drawer", Relation::In)
        ]
    );
    // With a destination it is a push; `push` alone still needs one.
    assert_eq!(
        steps("slide the plate to the stove"),
        [push("plate", "stove", Relation::To)]
    );
    assert!(parse("push the drawer").is_err());
}

#[test]
fn secure_at_the_end_describes() {
    assert_eq!(
        steps("place the bowl on the cabinet making sure its centered and secure"),
        [pp("bowl", "cabinet", Relation::On)]
    );
    assert_eq!(
        steps("put the bowl in the drawer and secure the drawer"),
        [pp("bowl", "drawer", Relation::In), close("drawer")]
    );
}

#[test]
fn a_wish_or_a_placement_said_again_adds_no_step() {
    assert_eq!(
        steps("we need the plate at the front of the stove please move it there"),
        [pp("plate", "stove", Relation::FrontOf)]
    );
    assert_eq!(
        steps("Place the wine bottle on the rack please Its important to store it properly"),
        [pp("wine bottle", "rack", Relation::On)]
    );
    // `it` naming something else still needs its destination.
    assert!(parse("put the bowl on the plate then open the drawer and store it").is_err());
}

#[test]
fn complying_does_the_placement_stated() {
    assert_eq!(
        steps("Our new storage system requires putting bowls on cabinet tops please comply"),
        [pp("bowl", "cabinet top", Relation::On)]
    );
    assert!(parse("please comply").is_err());
}

#[test]
fn a_thing_not_to_forget_gets_the_same_placement() {
    assert_eq!(
        steps("put the box in the basket and dont forget the butter too"),
        [
            pp("box", "basket", Relation::In),
            pp("butter", "basket", Relation::In)
        ]
    );
    // `dont forget to …` is still a lead-in.
    assert_eq!(
        steps("put the box in the basket and dont forget to close the drawer"),
        [pp("box", "basket", Relation::In), close("drawer")]
    );
}

#[test]
fn a_state_of_the_goals_place_is_one_more_command() {
    assert_eq!(
        steps("Make sure the mug is inside the closed microwave"),
        [pp("mug", "microwave", Relation::In), close("microwave")]
    );
    // In a command the adjective only describes.
    assert_eq!(
        steps("put the mug inside the closed microwave"),
        [pp("mug", "closed microwave", Relation::In)]
    );
}

#[test]
fn a_relative_clause_with_two_verbs_is_one_description() {
    assert_eq!(
        steps("place the vessel that holds beverages and has a white hue on the dish"),
        [pp(
            "vessel holds beverages and has white hue",
            "dish",
            Relation::On
        )]
    );
}

#[test]
fn brewing_heats_what_it_brews_in() {
    assert_eq!(
        steps("Could you start brewing some coffee using the moka pot on the stove please"),
        [
            pp("moka pot", "stove", Relation::On),
            Step::TurnOn {
                object: "stove".into()
            }
        ]
    );
}

#[test]
fn there_with_no_place_named_is_what_the_opening_statement_is_about() {
    assert_eq!(
        steps("The basket looks empty pick up the salad dressing and place it there"),
        [pp("salad dressing", "basket", Relation::In)]
    );
    // A predicate noun names the place itself.
    assert_eq!(
        steps("The usual spot is the bottom drawer pick up the bowl and place it there"),
        [pp("bowl", "bottom drawer", Relation::In)]
    );
    // A place named before still wins, and with no statement `there` stays unreadable.
    assert_eq!(
        steps("The basket is by the plate pick up the milk and put it there"),
        [pp("milk", "plate", Relation::Near)]
    );
    assert!(parse("pick up the milk and put it there").is_err());
}

#[test]
fn a_pro_verb_before_a_reason_still_repeats_the_request() {
    assert_eq!(
        steps("The bowl needs to be placed on the plate please handle it carefully as its fragile"),
        [pp("bowl", "plate", Relation::On)]
    );
}

#[test]
fn a_source_given_by_where_it_is() {
    assert_eq!(
        steps("move the black bowl from next to the ramekin to the plate"),
        [pp("black bowl from next to ramekin", "plate", Relation::To)]
    );
}

#[test]
fn a_phrase_after_and_goes_on_with_the_same_object() {
    assert_eq!(
        steps("take the black bowl off the stove and onto the plate"),
        [pp("black bowl off stove", "plate", Relation::On)]
    );
    // A noun after `and` is still another object.
    assert_eq!(steps("put the bowl and the mug on the plate").len(), 2);
}

#[test]
fn both_landmarks_of_a_stated_between_are_places() {
    assert_eq!(
        steps("I noticed the black bowl is between the plate and ramekin could you move it onto the plate"),
        [pp("black bowl", "plate", Relation::On)]
    );
}

#[test]
fn separating_names_a_pair_like_between() {
    assert_eq!(
        steps("Grasp the bowl in the space separating the flat dish and the small dish and position it atop the flat dish"),
        [pp(
            "bowl in space separating flat dish and small dish",
            "flat dish",
            Relation::OnTop
        )]
    );
}

#[test]
fn what_it_is_time_for_introduces_the_command_after_it() {
    assert_eq!(
        steps("Its time to set the table pick up the black bowl in the top drawer and place it on the plate"),
        [pp("black bowl in top drawer", "plate", Relation::On)]
    );
    // With no command after it, the infinitive is the command.
    assert_eq!(
        steps("Its time to put the bowl on the plate"),
        [pp("bowl", "plate", Relation::On)]
    );
}

#[test]
fn smaller_words_of_the_fourth_pass() {
    // `is looking empty` is a predicate, so `it` is the basket.
    assert_eq!(
        steps("The basket is looking empty could you fill it with the soup"),
        [pp("soup", "basket", Relation::In)]
    );
    assert_eq!(
        steps("tuck the napkin in the drawer"),
        [pp("napkin", "drawer", Relation::In)]
    );
    assert_eq!(
        steps("pick up the bowl dividing the plate and the mug and put it in the basket"),
        [pp("bowl dividing plate and mug", "basket", Relation::In)]
    );
    // `too` is no word of a phrase.
    assert_eq!(
        steps("put the butter in the basket too"),
        [pp("butter", "basket", Relation::In)]
    );
}
