//! A goal checked on its own against a spec set (`driver::check_goal_text`, what the
//! `roar` command line runs before sending a goal): the rules of a `make` outside every
//! agent, with the diagnostics of `roarc check`, spans in the goal's own file.

use roarc::diagnostics::{Code, render};
use roarc::driver::check_goal_text;

fn specs() -> Vec<(String, String)> {
    vec![
        (
            "domain.roar".into(),
            "struct point { double x; double y; }\nenum terrain { flat, rough };\n\
             double distance(point a, point b);\n"
                .into(),
        ),
        (
            "pos.roar".into(),
            "pos = agent {\n    controllable = { point goal; }\n    readable = { point current; terrain mode; }\n    private = { int legs; }\n}\n"
                .into(),
        ),
    ]
}

/// The errors of `goal` (the spec set's own warnings, a private variable nobody reads,
/// are not the goal's).
fn codes(goal: &str) -> Vec<Code> {
    let outcome = check_goal_text(&specs(), "<goal>", goal);
    assert_eq!(outcome.checked.is_some(), !outcome.has_errors(), "{goal}");
    let errors = outcome.diagnostics.iter().filter(|d| d.is_error());
    errors.map(|d| d.code).collect()
}

#[test]
fn a_goal_over_public_variables_functions_and_literals_checks() {
    for goal in [
        "pos::goal == point { x = 40.0, y = 0.0 }",
        "distance(pos::goal, pos::current) < 1",
        "pos::mode == rough && pos::current.x > 2.0",
    ] {
        assert_eq!(codes(goal), vec![], "{goal}");
    }
}

#[test]
fn a_typo_gets_the_nearest_name_in_the_goals_file() {
    let outcome = check_goal_text(&specs(), "<goal>", "pos::curent.x > 2.0");
    let errors: Vec<_> = outcome
        .diagnostics
        .iter()
        .filter(|d| d.is_error())
        .collect();
    assert_eq!(errors.len(), 1);
    let d = errors[0];
    assert_eq!(d.primary.span.file, outcome.goal_file);
    let text = render::to_string(&outcome.db, d);
    assert!(text.contains("did you mean `pos::current`"), "{text}");
}

#[test]
fn what_a_make_may_not_hold_is_refused() {
    for goal in [
        "pos::legs == 2",            // a private variable
        "pos::mode == 3.0",          // a wrong type
        "pos::current.x + 1.0",      // not a condition
        "1 < 2",                     // no target
        "pos::goal == point { x = ", // does not parse
    ] {
        assert!(!codes(goal).is_empty(), "{goal}");
    }
    assert_eq!(codes("1 < 2"), vec![Code::ConstraintWithoutTarget]);
}
