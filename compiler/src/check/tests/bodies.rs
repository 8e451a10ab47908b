//! Recipes and their bodies: `set`, constraints, locals, calls of actions and recipes,
//! `failure`, and what the finish pass reports (tasks matched, cycles, warnings).

use super::*;

#[test]
fn set_on_another_agents_variable_or_a_local() {
    let c = run(&[
        MAP,
        DOMAIN,
        "pos = agent { readable = { point current; int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { set 3DMap::isEmpty true let l = 1 set l 2 set x l } }",
    ]);
    assert_eq!(c.codes(), ["E0500", "E0500"]);
    assert_eq!(c.text(c.diags[0].primary.span), "3DMap::isEmpty");
    assert!(
        c.diags[0]
            .hint
            .as_deref()
            .unwrap()
            .contains("make(3DMap::isEmpty ==")
    );
    assert_eq!(c.text(c.diags[1].primary.span), "l");
}

#[test]
fn constraint_without_target() {
    let c = run(&["a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { ensure (1.0 < 2.0) } }"]);
    assert_eq!(c.primary(Code::ConstraintWithoutTarget), "1.0 < 2.0");
    // A constraint on the agent's own variables is a sub-goal: no target, no error.
    let own = run(&["a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { make (x == 1) } }"]);
    let recipe = &own.model().agents[0].recipes[0];
    let StmtKind::Constraint(c) = &recipe.body[0].kind else {
        panic!()
    };
    assert_eq!((c.kind, c.target), (ConstraintKind::Make, None));
}

#[test]
fn abort_needs_an_identifier() {
    let c = run(&["a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { let id = ensure (x == 1) abort id abort x } }"]);
    assert_eq!(c.primary(Code::AbortNonIdentifier), "x");
}

#[test]
fn let_may_not_shadow() {
    let c = run(&["a = agent { readable = { int goal; } }
         t = task { post = {{ goal == 1 }} }
         r = recipe { task = t body = { let goal = 1 let p = 2 let p = 3 set goal p } }"]);
    assert_eq!(c.codes(), ["E0503", "E0503"]);
    assert_eq!(c.text(c.diags[0].secondary[0].span), "goal");
    let second = &c.diags[1];
    assert_eq!(c.text(second.primary.span), "p");
    assert!(second.secondary[0].span.start < second.primary.span.start);
}

#[test]
fn locals_are_visible_after_their_let_only() {
    let c = run(&["a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { set x l let l = 1 } end = { set x l } }"]);
    assert_eq!(c.codes(), ["E0300", "W0001", "E0300"]);
}

#[test]
fn recipe_without_task_names_the_closest() {
    let c = run(&[
        DOMAIN,
        MAP,
        "pos = agent { readable = { point current; } }",
        "3DMap_extra = agent { readable = { int x; } }
         t1 = task { post = {{ x == 1 } { x > 0 }} }
         r = recipe { Post = {{ x == 1 }} body = {} }",
    ]);
    let errors: Vec<&Diagnostic> = c.diags.iter().filter(|d| d.is_error()).collect();
    assert_eq!(errors.len(), 1, "{:#?}", c.diags);
    assert_eq!(errors[0].code, Code::RecipeWithoutTask);
    assert_eq!(c.text(errors[0].primary.span), "r");
    assert!(errors[0].hint.as_deref().unwrap().contains("`task = t1`"));
    // The task's post-condition that the recipe lacks is shown.
    let labels: Vec<&str> = errors[0].secondary.iter().map(|l| c.text(l.span)).collect();
    assert_eq!(labels, ["x > 0", "t1"]);
}

#[test]
fn foreign_action() {
    let c = run(&[
        "enum orientation { forward, target };
         stereo = agent { controllable = { orientation heading; } }
         action bool rotate(orientation o);",
        "nav = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { stereo::rotate(forward) rotate(target) } }",
    ]);
    assert_eq!(c.codes(), ["E0505", "E0505"]);
    assert_eq!(c.text(c.diags[0].primary.span), "stereo::rotate");
    assert_eq!(c.text(c.diags[0].secondary[0].span), "rotate");
}

#[test]
fn action_in_a_condition() {
    let c = run(&["a = agent { readable = { int range; } }
         action bool scan_clear(int r);
         t = task { post = {{ range == 1 }} }
         r = recipe { task = t body = { let ok = scan_clear(range) wait (scan_clear(range) == ok) } }"]);
    assert_eq!(c.primary(Code::ActionInCondition), "scan_clear");
    let model_ok = run(&["a = agent { readable = { int range; } }
         action bool scan_clear(int r);
         t = task { post = {{ range == 1 }} }
         r = recipe { task = t body = { let ok = scan_clear(range) scan_clear(1) wait (ok) } }"]);
    let body = &model_ok.model().agents[0].recipes[0].body;
    assert!(
        matches!(&body[1].kind, StmtKind::Call(e) if matches!(e.kind, ExprKind::ActionCall { .. }))
    );
}

#[test]
fn failure_only_in_a_recipe_pre() {
    let c = run(&["a = agent { readable = { int x; } }
         t = task { pre = {{ failure == none }} post = {{ x == 1 }} }
         r = recipe { task = t body = { wait (failure == none) } }"]);
    assert_eq!(c.codes(), ["E0507", "E0507"]);
    assert_eq!(c.text(c.diags[0].primary.span), "failure");
}

#[test]
fn primitive_inside_a_condition() {
    let c = run(&["a = agent { readable = { bool ready; bool empty; } }
         t = task { post = {{ ready }} }
         r = recipe { task = t body = { wait (make (empty == true) && ready) } }"]);
    assert_eq!(c.primary(Code::PrimitiveInExpression), "make");
}

#[test]
fn recursive_recipes() {
    let c = run(&["a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         brake = recipe { task = t body = { coast() } }
         coast = recipe { task = t body = { brake() } }"]);
    let d = c.only(Code::RecursiveRecipe);
    assert_eq!(c.text(d.primary.span), "brake");
    assert_eq!(c.text(d.secondary[0].span), "brake");
}

#[test]
fn set_on_something_that_is_no_variable() {
    let c = run(&[
        "a = agent { readable = { int x; } errors = { Overexposed } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { set Overexposed true } }",
    ]);
    assert_eq!(c.primary(Code::SetReadOnly), "Overexposed");
}

#[test]
fn unused_private_variable_and_local() {
    let c = run(&[
        "a = agent { readable = { int x; } private = { int count; int _spare; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { let start = x let _kept = x set count 1 } }",
    ]);
    assert_eq!(c.codes(), ["W0001", "W0001"]);
    assert_eq!(c.text(c.diags[0].primary.span), "count");
    assert_eq!(c.text(c.diags[1].primary.span), "start");
    // Warnings do not prevent the model.
    assert!(c.model.is_some());
}

#[test]
fn task_without_recipe() {
    let c = run(&["a = agent { controllable = { bool e; } }
         panoramicView = task { post = {{ e == false }} }"]);
    assert_eq!(c.primary(Code::TaskWithoutRecipe), "panoramicView");
}

#[test]
fn unselectable_recipes() {
    let c = run(&[
        PATH,
        DOMAIN,
        "a = agent { controllable = { bool e; } }
         t = task { post = {{ e == true }} }
         r1 = recipe { Pre = {{ failure == none } { 1 > 2 }} Post = {{ e == true }} body = {} }
         r2 = recipe { Pre = {{ failure == none } { failure == 3DPath::Path_not_found }}
                       Post = {{ e == true }} body = {} }
         r3 = recipe { Pre = {{ failure != none }} Post = {{ e == true }} body = {} }",
    ]);
    assert_eq!(c.codes(), ["W0003", "W0003"]);
    assert_eq!(c.text(c.diags[0].primary.span), "1 > 2");
    assert_eq!(
        c.text(c.diags[1].primary.span),
        "failure == 3DPath::Path_not_found"
    );
}

#[test]
fn actions_stand_alone_only() {
    let c = run(&["a = agent { readable = { int x; } }
         action int measure(int n);
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { let y = measure(1) + 1 set x y } }"]);
    let d = c.only(Code::ActionInCondition);
    assert_eq!(c.text(d.primary.span), "measure");
    assert!(d.message.contains("inside an expression"));
}

#[test]
fn wait_has_no_value() {
    let c = run(&["a = agent { readable = { bool x; } }
         t = task { post = {{ x }} }
         r = recipe { task = t body = { let w = wait (x) } }"]);
    assert_eq!(c.primary(Code::PrimitiveInExpression), "wait");
}

#[test]
fn recipe_without_any_close_task_gets_the_generic_hint() {
    let c = run(&["a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         by_name = recipe { task = t body = {} }
         r = recipe { Post = {{ x == 2 }} body = {} }"]);
    let d = c.only(Code::RecipeWithoutTask);
    assert!(d.secondary.is_empty());
    assert!(d.hint.as_deref().unwrap().contains("task = name"));
}

#[test]
fn a_recipe_whose_post_failed_does_not_make_tasks_orphans() {
    let c = run(&["a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { Post = {{ x == 1 } { y == 2 }} body = {} }"]);
    assert_eq!(c.codes(), ["E0300"]);
}

#[test]
fn a_pre_pinning_one_variable_to_two_values_is_unselectable() {
    let c = run(&["enum terrain { flat, rough };
         a = agent { controllable = { bool e; terrain m; int n; } }
         t = task { post = {{ e == true }} }
         r1 = recipe { Pre = {{ m == flat } { rough == m }} Post = {{ e == true }} body = {} }
         r2 = recipe { Pre = {{ n == 1 } { n != 1 }} Post = {{ e == true }} body = {} }
         r3 = recipe { Pre = {{ n != 1 } { n != 2 } { m == flat }} Post = {{ e == true }} body = {} }"]);
    assert_eq!(c.codes(), ["W0003", "W0003"]);
    assert_eq!(c.text(c.diags[0].primary.span), "rough == m");
    assert_eq!(c.text(c.diags[1].primary.span), "n != 1");
    assert_eq!(c.text(c.diags[1].secondary[0].span), "n == 1");
}

#[test]
fn constant_folding_uses_the_runtimes_operators() {
    // `e && false` is false whatever `e` (Kleene's `&&`); `0.0 == -0.0`, so pinning
    // `x` to both is no contradiction; an overflow has no value, so it is not `false`.
    let c = run(&[
        "a = agent { controllable = { bool e; double x; } }
         t = task { post = {{ e == true }} }
         r1 = recipe { Pre = {{ e && 1 / 0 > 0 && false }} Post = {{ e == true }} body = {} }
         r2 = recipe { Pre = {{ x == 0.0 } { x == -0.0 }} Post = {{ e == true }} body = {} }
         r3 = recipe { Pre = {{ 9223372036854775807 + 1 > 0 }} Post = {{ e == true }} body = {} }",
    ]);
    assert_eq!(c.codes(), ["W0003"]);
    assert_eq!(c.text(c.diags[0].primary.span), "e && 1 / 0 > 0 && false");
}
