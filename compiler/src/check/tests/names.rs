//! Names and declarations: what each unknown, duplicate or hidden name reports (the
//! code, the span it points at, the "did you mean"), and that one mistake silences the
//! uses of what it broke.

use super::*;

#[test]
fn second_agent_in_a_file() {
    let c = run(&["a = agent { readable = { int x; } }\nb = agent { readable = { int y; } }"]);
    let d = c.only(Code::SecondAgent);
    assert_eq!(c.text(d.primary.span), "b");
    assert_eq!(c.text(d.secondary[0].span), "a");
}

#[test]
fn task_in_a_file_without_agent() {
    let c = run(&[
        "a = agent { controllable = { bool x; } }",
        "t = task { post = {{ true }} }",
    ]);
    assert_eq!(c.primary(Code::AgentItemOutsideAgent), "t");
}

#[test]
fn unknown_name_suggests_the_closest() {
    let c = with_domain(
        "a = agent { readable = { dist threshold = 1.0; } }
         t = task { post = {{ threshhold > 0.0 }} }
         r = recipe { Post = {{ threshhold > 0.0 }} body = {} }",
    );
    assert_eq!(c.codes(), ["E0300", "E0300"]);
    assert_eq!(c.text(c.diags[0].primary.span), "threshhold");
    assert_eq!(
        c.diags[0].hint.as_deref(),
        Some("did you mean `threshold`?")
    );
}

#[test]
fn another_agents_variable_must_be_qualified() {
    let c = run(&[
        "b = agent { readable = { int speed; } }",
        "a = agent { readable = { int x; } }\nt = task { post = {{ speed > 0 }} }
         r = recipe { task = t body = {} }",
    ]);
    assert!(c.hint(Code::UnknownName).contains("`b::speed`"));
}

#[test]
fn unknown_agent() {
    let c = run(&[
        MAP,
        DOMAIN,
        "a = agent { readable = { int x; } }\nt = task { post = {{ 3DMpa::isEmpty }} }
         r = recipe { task = t body = {} }",
        "pos = agent { readable = { point current; } }",
    ]);
    let c_err: Vec<_> = c.diags.iter().filter(|d| d.is_error()).collect();
    assert_eq!(c_err.len(), 1, "{:#?}", c.diags);
    assert_eq!(c_err[0].code, Code::UnknownAgent);
    assert_eq!(c.text(c_err[0].primary.span), "3DMpa");
    assert_eq!(c_err[0].hint.as_deref(), Some("did you mean `3DMap`?"));
}

#[test]
fn unknown_type() {
    let c = with_domain("a = agent { readable = { pointt p; } }");
    assert_eq!(c.primary(Code::UnknownType), "pointt");
    assert_eq!(c.hint(Code::UnknownType), "did you mean `point`?");
}

#[test]
fn unknown_function() {
    let c = with_domain(
        "a = agent { readable = { point g; point h; } }
         t = task { post = {{ distanse(g, h) < 1.0 }} }
         r = recipe { task = t body = {} }",
    );
    assert_eq!(c.primary(Code::UnknownFunction), "distanse");
    assert_eq!(c.hint(Code::UnknownFunction), "did you mean `distance`?");
}

#[test]
fn recipe_names_are_exact() {
    let c = with_domain(
        "a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         3DPath_reach_goal = recipe { Post = {{ x == 1 }} body = {} }
         other = recipe { task = t body = { 3dPath_reach_goal() } }",
    );
    assert_eq!(c.primary(Code::UnknownFunction), "3dPath_reach_goal");
    assert_eq!(
        c.hint(Code::UnknownFunction),
        "did you mean `3DPath_reach_goal`?"
    );
}

#[test]
fn unknown_error_in_pre_and_in_fail() {
    let c = run(&[
        PATH,
        DOMAIN,
        "a = agent { readable = { int x; } errors = { Stuck } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t Pre = {{ failure == 3DPath::Path_not_fund }} body = { fail(Stuk) } }",
    ]);
    assert_eq!(c.codes(), ["E0304", "E0304"]);
    assert_eq!(c.text(c.diags[0].primary.span), "Path_not_fund");
    assert_eq!(
        c.diags[0].hint.as_deref(),
        Some("did you mean `3DPath::Path_not_found`?")
    );
    assert_eq!(c.text(c.diags[1].primary.span), "Stuk");
    assert_eq!(c.diags[1].hint.as_deref(), Some("did you mean `Stuck`?"));
}

#[test]
fn unknown_enum_value() {
    let c = with_domain("a = agent { controllable = { terrain m = terrain::rocky; } }");
    assert_eq!(c.primary(Code::UnknownEnumValue), "rocky");
    // Bare and qualified values both resolve.
    let ok = with_domain(
        "a = agent { controllable = { terrain m = flat; terrain n = terrain::rough; } }",
    );
    assert_eq!(ok.codes(), Vec::<&str>::new());
    let init = ok.model().agents[0].vars[1].init.as_ref().unwrap();
    assert!(matches!(
        init.kind,
        ExprKind::EnumValue {
            value: model::EnumValueId(1),
            ..
        }
    ));
}

#[test]
fn unknown_struct_field() {
    let c = with_domain(
        "a = agent { readable = { point g; } }
         t = task { post = {{ g.w > 0.0 }} }
         r = recipe { task = t body = {} }",
    );
    assert_eq!(c.primary(Code::UnknownStructField), "w");
}

#[test]
fn duplicates_name_both_places() {
    let c = run(&[DOMAIN, "struct point { double x; };"]);
    let d = c.only(Code::DuplicateDeclaration);
    assert_eq!(d.primary.span.file, 1);
    assert_eq!(c.text(d.secondary[0].span), "point");
    assert_eq!(d.secondary[0].span.file, 0);
    let vars = run(&["a = agent { readable = { int range; } private = { int range; } }"]);
    assert_eq!(vars.codes(), ["E0307"]);
    let locals = run(&["a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = {} }
         r = recipe { task = t body = {} }"]);
    assert_eq!(locals.codes(), ["E0307"]);
}

#[test]
fn unknown_task() {
    let c = run(&["a = agent { readable = { int x; } }
         merge = task { post = {{ x == 1 }} }
         r = recipe { task = mergee body = {} }"]);
    // The task has no recipe either: the warning comes with it.
    assert_eq!(c.codes(), ["W0002", "E0308"]);
    assert_eq!(c.text(c.diags[1].primary.span), "mergee");
    assert_eq!(c.diags[1].hint.as_deref(), Some("did you mean `merge`?"));
}

#[test]
fn private_variable_of_another_agent() {
    let c = run(&[
        MAP,
        DOMAIN,
        "pos = agent { readable = { point current; } }
         t = task { post = {{ 3DMap::merges > 3 }} }
         r = recipe { task = t body = {} }",
    ]);
    let d = c.only(Code::PrivateVariable);
    assert_eq!(c.text(d.primary.span), "3DMap::merges");
    assert_eq!(c.text(d.secondary[0].span), "merges");
}

#[test]
fn unknown_variable_of_an_agent() {
    let c = run(&[
        MAP,
        DOMAIN,
        "pos = agent { readable = { point current; } }
         t = task { post = {{ distance(3DMap::lastMerge, current) < 1.0 }} }
         r = recipe { task = t body = {} }",
    ]);
    assert_eq!(c.primary(Code::UnknownVariable), "lastMerge");
    assert_eq!(
        c.hint(Code::UnknownVariable),
        "did you mean `3DMap::lastMerged`?"
    );
}

#[test]
fn own_agent_may_qualify_its_names() {
    let c = run(&["a = agent { readable = { int x; } errors = { E } }
         t = task { post = {{ a::x == 1 }} }
         helper = recipe { task = t body = { set a::x 1 } }
         r = recipe { task = t Pre = {{ failure != a::E }} body = { a::helper() fail(a::E) } }"]);
    assert_eq!(c.codes(), Vec::<&str>::new(), "{:#?}", c.diags);
    let body = &c.model().agents[0].recipes[1].body;
    assert_eq!(body[0].kind, StmtKind::RecipeCall(model::RecipeId(0)));
    assert_eq!(body[1].kind, StmtKind::Fail(model::ErrorId(0)));
}

#[test]
fn a_value_of_several_enums_needs_its_type() {
    let c = run(&["enum terrain { flat, rough }; enum road { flat, steep };
         a = agent { controllable = { terrain t = flat; road r = road::flat; } }"]);
    assert_eq!(c.codes(), Vec::<&str>::new(), "{:#?}", c.diags);
    let bad = run(&["enum terrain { flat, rough }; enum road { flat, steep };
         a = agent { readable = { int x; } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t body = { let f = flat set x 1 } }"]);
    let d = bad.only(Code::UnknownName);
    assert!(
        d.hint
            .as_deref()
            .unwrap()
            .contains("`terrain::flat` or `road::flat`")
    );
}

#[test]
fn rule_labels_are_unique_and_rules_keep_file_order() {
    let c = run(&[
        "rules { a_rule: 1 < 2 |- ; }",
        "x = agent { readable = { int v; } }\nrules { b_rule: v > 0 |- ; }",
        "rules { a_rule: 2 < 3 |- ; }",
    ]);
    let d = c.only(Code::DuplicateDeclaration);
    assert_eq!(d.primary.span.file, 2);
    assert_eq!(d.secondary[0].span.file, 0);
    let ok = run(&[
        "rules { a_rule: 1 < 2 |- ; }",
        "x = agent { readable = { int v; } }\nrules { b_rule: v > 0 |- ; }",
    ]);
    let labels: Vec<_> = ok
        .model()
        .rules
        .iter()
        .map(|r| r.label.as_deref())
        .collect();
    assert_eq!(labels, [Some("a_rule"), Some("b_rule")]);
}

#[test]
fn an_unknown_type_in_a_signature_or_field_silences_its_uses() {
    let c = run(&["struct p { pointt x; double y; };
         distt dist2(p a, p b);
         a = agent { readable = { p g; } }
         action bool go(pointt to);
         t = task { post = {{ dist2(g, g) < 1.0 } { g.x == 1 } { g.y > 0.0 }} }
         r = recipe { task = t body = { go(g) } }"]);
    assert_eq!(c.codes(), ["E0302", "E0302", "E0302"]);
}

#[test]
fn a_bare_unknown_error_in_a_failure_test() {
    let c = run(&["a = agent { readable = { int x; } errors = { Stuck } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t Pre = {{ failure == Stuk }} body = {} }"]);
    assert_eq!(c.primary(Code::UnknownError), "Stuk");
    assert_eq!(c.hint(Code::UnknownError), "did you mean `Stuck`?");
}
