//! One named test per bug fixed, on the LIBERO-plus wording that showed it (`_language_` file named in each).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_taskparse::{parse, Relation, Step};

fn steps(instruction: &str) -> Vec<Step> {
    match parse(instruction) {
        Ok(plan) => plan.steps,
        Err(e) => panic!("{instruction:?}: {e}"),
    }
}

fn pp(object: &str, target: &str, relation: Relation) -> Step {
    Step::PickPlace {
        object: object.into(),
        target: target.into(),
        relation,
    }
}

fn close(object: &str) -> Step {
    Step::Close {
        object: object.into(),
    }
}

/// libero_spatial `…_language_4`: `move X from the stove` had no target, so `set it on the plate` was never
/// reached.
#[test]
fn regression_move_without_target_then_set_it_on_the_plate() {
    assert_eq!(
        steps("Could you move the black bowl from the stove and set it on the plate for me please"),
        [pp("black bowl from stove", "plate", Relation::On)]
    );
}

/// libero_spatial `…_language_36`: the same, with a comment sentence between the move and the placement.
#[test]
fn regression_move_then_comment_then_place_it() {
    assert_eq!(
        steps("Before we start cooking could you move the black bowl Its next to the ramekin place it on the plate"),
        [pp("black bowl", "plate", Relation::On)]
    );
}

/// libero_object `…_language_21`: `out of place` read `place` as a command.
#[test]
fn regression_out_of_place_is_no_command() {
    assert_eq!(
        steps(
            "I noticed the ketchup is out of place would you pick it up and put it in the basket"
        ),
        [pp("ketchup", "basket", Relation::In)]
    );
}

/// libero_10 `…_language_28`: `why dont you turn on the stove` read the turn-on as a prohibition.
#[test]
fn regression_why_dont_you_is_a_request() {
    let s = steps("The kitchens a bit cold why dont you turn on the stove and put the moka pot on it to warm things up");
    assert_eq!(
        s[0],
        Step::TurnOn {
            object: "stove".into()
        }
    );
    assert_eq!(s.len(), 2);
}

/// libero_10 `…_language_22`, `…_48`, `…_50`, `…_47`: `make certain`, `be certain to`, `ensure to`, `proceed
/// to` were not read as lead-ins, so their command was lost or merged into the placement.
#[test]
fn regression_certainty_lead_ins() {
    assert_eq!(
        steps("Before we finish cleaning dont forget to put the black bowl in the bottom drawer of the cabinet and make certain its closed"),
        [
            pp("black bowl", "bottom drawer of cabinet", Relation::In),
            close("bottom drawer of cabinet")
        ]
    );
    assert_eq!(
        steps("For safety reasons place the black bowl in the bottom drawer of the cabinet and be certain to close the drawer completely")
            .len(),
        2
    );
    let s = steps("Place the beverage container thats colored yellow and white inside the appliance used for heating food quickly and ensure to secure its door");
    assert_eq!(s.len(), 2);
    assert!(matches!(s[1], Step::Close { .. }));
}

/// libero_10 `…_language_38`, `…_47`, `…_26`: `to a shut position`, `in a closed position` were read as
/// placements of the panel or door.
#[test]
fn regression_closed_position_is_a_closing() {
    let s = steps("insert the darkcolored dish used for serving or mixing meals into the lowest sliding storage compartment on the support piece for storing kitchen items then move its panel to a shut position");
    assert_eq!(s.len(), 2);
    assert_eq!(s[1], close("its panel"));
    let s = steps("Place the cup with a dualcolor design of yellow and white inside the electrical cooking appliance used for heating and set the door in a closed position");
    assert_eq!(s.len(), 2);
    assert!(matches!(&s[1], Step::Close { object } if object.starts_with("door")));
}

/// libero_10 `…_language_14`, `…_22`: `need to go` read `need` as a wish, with `go` its object.
#[test]
fn regression_need_to_go_is_a_modal() {
    assert_eq!(
        steps("The alphabet soup and cream cheese box need to go in the basket please take care of that"),
        [
            pp("alphabet soup", "basket", Relation::In),
            pp("cream cheese box", "basket", Relation::In)
        ]
    );
}

/// libero_10 `…_language_39`, `…_27`, `…_40`, `…_30`: an adjective before the colours (`pretty`, `dualcolored`,
/// `bicolor`, `sunshine shaded`) split `yellow and white mug` into two objects.
#[test]
fn regression_colours_after_another_adjective_stay_one_object() {
    let s = steps("place the porcelain drinking vessel with the white hue on the dish located to the left and place the dualcolored yellow and white porcelain drinking vessel on the dish located to the right");
    assert_eq!(s.len(), 2);
    assert_eq!(
        s[1].object(),
        "dualcolored yellow and white porcelain drinking vessel"
    );
    let s = steps("place the pale ceramic drinking receptacle on the left dish specifically for meals and move the sunshine shaded and pale ceramic drinking receptacle on the right dish specifically for meals");
    assert_eq!(s.len(), 2);
}

/// libero_spatial `…_language_19`, `…_5`, `…_22`, `…_32`: a generic rule (`bowls on plates`) then `do that with
/// the black bowl` or `move the black bowl accordingly` planned nothing.
#[test]
fn regression_pro_verb_after_a_generic_placement() {
    for text in [
        "The cooking show host recommends bowls on plates for presentation Lets do that with the black bowl nearby",
        "Our new dining protocol requires bowls on plates Please implement this with the black bowl next to the plate",
        "To prevent spills were putting bowls on plates today Please move the black bowl accordingly",
        "In Japanese table setting style we place bowls on plates Please do this with the black bowl you see nearby",
    ] {
        let s = steps(text);
        assert_eq!(s.len(), 1, "{text}");
        assert_eq!(s[0].target(), Some(("plate", Relation::On)), "{text}");
        assert!(s[0].object().starts_with("black bowl"), "{text}");
    }
}

/// libero_goal `…_language_46`, `…_49`, `…_7`: `the front edge of the stove` and `the cooking appliances
/// forward section` lost their direction.
#[test]
fn regression_front_edge_and_forward_section() {
    assert_eq!(
        steps("Could you please place the plate at the front edge of the stove"),
        [pp("plate", "stove", Relation::FrontOf)]
    );
    let s = steps("propel the flat circular object used for meals towards the heating appliances foremost section");
    assert_eq!(
        s[0].target(),
        Some(("heating appliances front section", Relation::To))
    );
}

/// libero_goal `…_language_47`, `…_17`: `stash` and `engage` were unknown verbs.
#[test]
fn regression_stash_and_engage() {
    assert_eq!(
        steps("Before guests arrive quickly open the top drawer and stash the bowl inside").len(),
        2
    );
    assert!(matches!(
        steps("engage the cooking appliances power")[..],
        [Step::TurnOn { .. }]
    ));
}

/// libero_goal `…_language_17`, `…_1`, `…_6`, `…_4`, `…_35`, `…_48`, `…_5`, `…_11`: a directive verb before
/// `you`, `could we`, `well` for `we'll`, `let it …`, `the one with …`, `finish with the bowl` and `to put …`
/// after the command.
#[test]
fn regression_goal_suite_wordings() {
    let one = |text: &str, object: &str, target: &str| {
        let s = steps(text);
        assert_eq!(s.len(), 1, "{text}: {s:?}");
        assert_eq!(s[0].object(), object, "{text}");
        assert_eq!(s[0].target().map(|t| t.0), Some(target), "{text}");
    };
    one(
        "The chef recommends you put the bowl on the plate before adding food",
        "bowl",
        "plate",
    );
    one(
        "Could we place the wine bottle in the rack",
        "wine bottle",
        "rack",
    );
    one(
        "Put the bowl on the plate now and well add the silverware later",
        "bowl",
        "plate",
    );
    one(
        "Put the cream cheese in the bowl now and well mix it later with other components",
        "cream cheese",
        "bowl",
    );
    one(
        "For best results put the bowl on the stove and let it preheat first",
        "bowl",
        "stove",
    );
    one(
        "After you finish with the bowl please put it on the plate for serving",
        "bowl",
        "plate",
    );
    assert_eq!(
        steps("Open the middle drawer of the cabinet the one with the silverware in it").len(),
        1
    );
    for text in [
        "When you get a chance would you mind opening the top drawer to store the bowl inside",
        "Could you do me a favor Open the top drawer right now to put the bowl inside",
    ] {
        let s = steps(text);
        assert!(matches!(s[0], Step::Open { .. }), "{text}");
        assert_eq!(s[1].target(), Some(("top drawer", Relation::In)), "{text}");
    }
}

/// libero_10 `…_language_39`, `…_43`, `…_23`, `…_48`: `arrange for … to be …` and a `with` phrase that took the
/// direction of another clause or stood beside `beside it`.
#[test]
fn regression_arrange_for_and_with_directions() {
    for text in [
        "Arrange for the white mug to be placed on the left plate and the yellow and white mug on the right plate",
        "Please arrange for the white mug to be on the plate and the chocolate pudding to be placed to the right of the plate",
        "Arrange for the white mug to be on the plate with the chocolate pudding right beside it to the right",
        "position the ceramic drinking vessel of lighter hue atop the flat dishware item and place the dessert with a rich cocoa flavor to the starboard side of the flat dishware item",
    ] {
        assert_eq!(steps(text).len(), 2, "{text}");
    }
}

/// libero_10 `…_language_15`, `…_29`, `…_43`, `…_33`, `…_35`, `…_47`, `…_9`; libero_goal `…_46`: comparisons,
/// statements and means after the command, commands inside `until you`/`after you`, and `secure … to …`.
#[test]
fn regression_libero_10_clauses_around_the_command() {
    for (text, n) in [
        ("Turn on the stove and position the moka pot on it just like we do every morning", 2),
        ("After you turn on the stove and place the moka pot on it we can chat about our plans for the day", 2),
        ("Turn on the stove and put the moka pot on it the guests will be here soon for coffee", 2),
        ("place the darkcolored dish used for serving or preparing food into the lowest storage compartment of the storage unit with doors and then secure the entryway to this compartment", 2),
        ("insert the darkcolored round dish into the lowermost storage section of the kitchen storage unit and secure it by pushing the panel back into position", 2),
        ("The morning isnt complete until you put both moka pots on the stove", 2),
        ("I love the smell of coffee when you put both moka pots on the stove", 2),
        ("Ill prepare the ingredients while you turn on the stove okay", 1),
    ] {
        assert_eq!(steps(text).len(), n, "{text}");
    }
}

/// libero_10 `…_language_37`, `…_8`, `…_11`, `…_38`, `…_14`, `…_28`, `…_6`: `dont leave the drawer open`, `with
/// that put …`, `add them` with the basket only in the preamble, `fill it with …`, `could you handle that`.
#[test]
fn regression_libero_10_baskets_and_drawers() {
    let s = steps("The black bowl should go in the bottom drawer please put it there now and dont leave the drawer open");
    assert_eq!(s.len(), 2);
    assert!(matches!(s[1], Step::Close { .. }));
    for text in [
        "After youre done with that put both the cream cheese box and the butter in the basket",
        "The basket isnt complete without the alphabet soup and cream cheese box please add them",
        "The basket is ready except for the alphabet soup and cream cheese box could you add them",
        "The basket is almost ready just add the cream cheese box and the butter to complete it",
        "The basket is looking empty could you fill it with both the alphabet soup and the tomato sauce",
        "The basket needs to contain both the alphabet soup and the tomato sauce could you handle that for me",
    ] {
        let s = steps(text);
        assert_eq!(s.len(), 2, "{text}: {s:?}");
        assert!(
            s.iter()
                .all(|p| p.target() == Some(("basket", Relation::In))),
            "{text}: {s:?}"
        );
    }
}

/// libero_10 `…_language_3`, `…_7`, `…_18`: a statement of what should be (`needs to go`, `should be placed`,
/// `goes … and so does …`) was taken for a preamble when a command followed.
#[test]
fn regression_obligations_before_a_command_are_goals() {
    let s = steps("The yellow and white mug needs to go in the microwave not on the counter and please close it afterward");
    assert_eq!(s.len(), 2, "{s:?}");
    assert_eq!(s[0].target(), Some(("microwave", Relation::In)));
    assert_eq!(s[1], close("microwave"));
    assert_eq!(
        steps("The white mug should be placed on the left plate and dont forget to put the yellow and white mug on the right plate").len(),
        2
    );
    assert_eq!(
        steps("The cream cheese box goes in the basket and so does the butter please handle both items"),
        [
            pp("cream cheese box", "basket", Relation::In),
            pp("butter", "basket", Relation::In)
        ]
    );
}

/// libero_goal `…_language_27` (two), `…_25`, `…_30`, `…_32`: `slide the upper drawer`, `its important to store
/// it`, `we need … please move it there`, `centered and secure`, `please comply`.
#[test]
fn regression_goal_suite_restatements() {
    for (text, n) in [
        ("Slide the upper drawer and place the dish within", 2),
        (
            "Place the wine bottle on the rack please Its important to store it properly",
            1,
        ),
        (
            "The recipe says we need the plate at the front of the stove please move it there",
            1,
        ),
        (
            "Gently place the bowl on the cabinet making sure its centered and secure",
            1,
        ),
        (
            "Our new storage system requires putting bowls on cabinet tops please comply",
            1,
        ),
    ] {
        assert_eq!(steps(text).len(), n, "{text}");
    }
}

/// libero_10 `…_language_33`, `…_48`, `…_17`, `…_11`: `dont forget the butter too`, `inside the closed microwave`
/// in a stated goal, a relative clause with two verbs, `brewing … using the moka pot on the stove`.
#[test]
fn regression_libero_10_remembered_things_and_states() {
    assert_eq!(
        steps(
            "I need you to put the cream cheese box in the basket and dont forget the butter too"
        )
        .len(),
        2
    );
    assert_eq!(
        steps("Make sure the yellow and white mug is inside the closed microwave")[1],
        close("microwave")
    );
    assert_eq!(
        steps("place the ceramic vessel that holds beverages and has a solid white hue on the dish situated to your left and place the dualcolored ceramic vessel used for sipping warm fluids featuring hues of sunshine brightness mixed with white on the serving dish to your right").len(),
        2
    );
    assert_eq!(
        steps("Could you start brewing some coffee using the moka pot on the stove please").len(),
        2
    );
}

/// libero_object `…_language_50`, `…_23`, `…_43`: `The basket looks empty … place it there` had no place for
/// `there`.
#[test]
fn regression_there_names_the_statements_subject() {
    for text in [
        "The basket looks empty lets start by picking up the orange juice and placing it there",
        "The basket looks empty pick up the salad dressing and place it there to complete our meal setup",
        "The basket is missing one item pick up the salad dressing and place it there to complete the set",
    ] {
        let s = steps(text);
        assert_eq!(s.len(), 1, "{text}");
        assert_eq!(s[0].target(), Some(("basket", Relation::In)), "{text}");
    }
}

/// libero_spatial `…_language_9` (two), `…_35`, `…_29`: `handle it carefully as its fragile`, `off the stove
/// and onto the plate`, `from next to the ramekin`, and `it` after `is between the plate and ramekin` naming the
/// ramekin.
#[test]
fn regression_spatial_sources_and_pairs() {
    for text in [
        "The black bowl at the center of the table needs to be placed on the plate please handle it carefully as its fragile",
        "As part of kitchen organization please take the black bowl off the stove and onto the plate",
        "For our cooking session preparation please move the black bowl from next to the ramekin to the plate",
        "I noticed the black bowl is between the plate and ramekin could you move it onto the plate for me",
    ] {
        let s = steps(text);
        assert_eq!(s.len(), 1, "{text}");
        assert!(s[0].object().starts_with("black bowl"), "{text}: {s:?}");
        assert_eq!(s[0].target().map(|t| t.0), Some("plate"), "{text}");
    }
}

/// Found by `pro_verbs_repeat_the_placement_last_stated`: the place last named was read from inside a
/// two-word preposition (`next to the plate` remembered as `to the plate`), so `there` and `do this with` placed
/// `To` instead of `Near`.
#[test]
fn regression_the_place_last_named_starts_at_its_preposition() {
    assert_eq!(
        steps("The bowl belongs next to the plate please put it there"),
        [pp("bowl", "plate", Relation::Near)]
    );
    assert_eq!(
        steps("We keep bowls next to plates. Please do this with the mug"),
        [pp("mug", "plate", Relation::Near)]
    );
}

/// libero_spatial `…_language_6`: `the narrow space separating the flat dish and the small ceramic dish` read the
/// small dish as a second object.
#[test]
fn regression_separating_keeps_its_pair() {
    assert_eq!(
        steps("Grasp the darkhued curved container situated in the narrow space separating the flat dish and the small ceramic dish and position it atop the flat dish").len(),
        1
    );
}

/// libero_spatial `…_language_35`: `Its time to set the table pick up the black bowl …` planned `set the table`
/// as a second placement.
#[test]
fn regression_time_to_set_the_table_is_a_preamble() {
    assert_eq!(
        steps("Its time to set the table pick up the black bowl in the top drawer of the wooden cabinet and place it on the plate").len(),
        1
    );
}

/// libero_10 `LIVING_ROOM_SCENE6_put_the_white_mug_on_the_plate_and_put_the_chocolate_pudding_to_the_right_of_the_plate_language_32`
/// and `…_language_20`: unpunctuated gapping (`on plate chocolate pudding to right`) read the second object into
/// the first placement's landmark, one placement of the two.
#[test]
fn regression_gapped_second_placement_after_a_landmark() {
    let both = [
        pp("white mug", "plate", Relation::On),
        pp("chocolate pudding", "plate", Relation::RightOf),
    ];
    assert_eq!(
        steps("As shown in the recipe book place white mug on plate chocolate pudding to right"),
        both
    );
    let s = steps(
        "Following dessert protocol white mug goes on the plate chocolate pudding to the right of it",
    );
    assert_eq!(s.len(), 2);
    assert_eq!(s[1], both[1]);
    // A landmark of one noun keeps its direction as a qualifier.
    assert_eq!(
        steps("put the white mug on the plate to the right"),
        [pp("white mug", "plate to right", Relation::On)]
    );
}
