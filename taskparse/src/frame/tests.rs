//! The frame rules on the wordings they read, and on near misses they must leave alone.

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
        run("Make sure the yellow and white mug is inside the microwave and the door is closed"),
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
