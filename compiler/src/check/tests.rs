//! Focused tests of the checker: each parses a small spec set with the syntax layer,
//! checks it, and asserts the codes, the primary span (by the text it covers) and the
//! hint; the paper's listings check clean and give the model the paper describes.

use crate::diagnostics::{Code, Diagnostic, Diagnostics, Span};
use crate::model::{self, ConstraintKind, ExprKind, Model, StmtKind, Type, TypeKind, VarKind};
use crate::syntax;

struct Checked {
    sources: Vec<String>,
    model: Option<Model>,
    diags: Vec<Diagnostic>,
}

/// Parses and checks `sources` (file `i` is `sources[i]`); the sources must parse.
fn run(sources: &[&str]) -> Checked {
    let mut sink = Diagnostics::new();
    let files: Vec<_> = sources
        .iter()
        .enumerate()
        .map(|(i, text)| syntax::parse(i as u32, text, &mut sink))
        .collect();
    assert!(
        !sink.has_errors(),
        "syntax errors: {:?}",
        sink.iter().map(|d| &d.message).collect::<Vec<_>>()
    );
    let model = super::check(&files, &mut sink);
    Checked {
        sources: sources.iter().map(|s| s.to_string()).collect(),
        model,
        diags: sink.into_sorted(),
    }
}

impl Checked {
    fn codes(&self) -> Vec<&'static str> {
        self.diags.iter().map(|d| d.code.as_str()).collect()
    }

    fn text(&self, span: Span) -> &str {
        &self.sources[span.file as usize][span.range()]
    }

    /// The one diagnostic, asserting that it is the only one and has `code`.
    fn only(&self, code: Code) -> &Diagnostic {
        assert_eq!(self.codes(), vec![code.as_str()], "{:#?}", self.diags);
        &self.diags[0]
    }

    fn hint(&self, code: Code) -> &str {
        self.only(code).hint.as_deref().unwrap_or("")
    }

    fn primary(&self, code: Code) -> &str {
        self.text(self.only(code).primary.span)
    }

    fn model(&self) -> &Model {
        match &self.model {
            Some(m) => m,
            None => panic!("no model: {:#?}", self.diags),
        }
    }
}

const DOMAIN: &str = "
struct point { double x, y, z; };
struct path { point start, finish; };
newtype dist double;
dist distance(point A, point B);
enum terrain { flat, rough };
opaque image;
";

const MAP: &str = "
3DMap = agent {
    controllable = { bool isEmpty = true; }
    readable = { point lastMerged; dist threshold = 0.5; bool empty = false; }
    private = { int merges = 0; }
    errors = { No_data }
}

clear = task {
    pre = {{isEmpty == false}}
    post = {{isEmpty == true}}
}

merge = task {
    pre = {{isEmpty == false}}
    post = {{isEmpty == false}
            {distance(lastMerged, pos::current) < threshold}}
}

panoramicView = task {
    pre = {{isEmpty == true}}
    post = {{isEmpty == false}
            {distance(lastMerged, pos::current) < threshold}}
}

clear_map = recipe {
    Post = {{isEmpty == true}}
    body = { set isEmpty true set merges 0 }
}

merge_scan = recipe {
    Post = {{isEmpty == false} {distance(lastMerged, pos::current) < threshold}}
    body = { set isEmpty false }
}

rules {
    never_both: isEmpty == true, merges > 0 |- ;
    symmetry: distance(A, B) < D |- distance(B, A) < D;
}
";

const PATH: &str = "
3DPath = agent {
    controllable = { point goal; }
    readable = { path plan; }
    errors = { Path_not_found }
}
";

const CONTROL: &str = "control = agent { controllable = { path tracker; } }";

/// Listings 2 and 3 in the agent `pos`, with the regular recipe Listing 3 calls.
const POS: &str = "
pos = agent {
    readable = { point current; point goal; dist goalThreshold = 0.1; dist threshold = 1; }
}

reach = task { post = {{ distance(goal, pos::current) < goalThreshold }} }

3DPath_reach_goal = recipe {
    Pre = {{ failure == none }}
    Post = {{ distance(goal, pos::current) < goalThreshold }}
    body = {
        ensure (distance(3DMap::lastMerged, pos::current) < threshold)
        ensure (3DPath::goal == goal)
        ensure (control::tracker == 3DPath::plan)
        wait (distance(goal, pos::current) < goalThreshold)
    }
}

3DPath_reach_goal_planning_failed = recipe {
 Pre = {{failure == 3DPath::Path_not_found}}
 Post = {{distance(goal, pos::current) < goalThreshold}}
 Body = {
   make(3DMap::empty == true)
   make(distance(3DMap::lastMerged, pos::current) < 0.0)
   3dPath_reach_goal()
}}

3dPath_reach_goal = recipe {
    Post = {{ distance(goal, pos::current) < goalThreshold }}
    body = { ensure (3DPath::goal == goal) }
}
";

fn listings() -> Checked {
    run(&[DOMAIN, MAP, PATH, CONTROL, POS])
}

/// A spec set of the domain and one agent file `agent`.
fn with_domain(agent: &str) -> Checked {
    run(&[DOMAIN, agent])
}

#[test]
fn the_paper_listings_check_clean() {
    let checked = listings();
    assert_eq!(checked.codes(), Vec::<&str>::new(), "{:#?}", checked.diags);
    let model = checked.model();
    let names: Vec<&str> = model.agents.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["3DMap", "3DPath", "control", "pos"]);
}

#[test]
fn listing2_recipe_implements_reach_and_its_ensures_have_the_paper_targets() {
    let checked = listings();
    let model = checked.model();
    let pos = model.agent(model.agent_named("pos").unwrap());
    let recipe = pos
        .recipes
        .iter()
        .find(|r| r.name == "3DPath_reach_goal")
        .unwrap();
    let tasks: Vec<&str> = recipe
        .tasks
        .iter()
        .map(|t| pos.task(*t).name.as_str())
        .collect();
    assert_eq!(tasks, ["reach"]);
    assert!(!recipe.explicit_task);
    let targets: Vec<Option<&str>> = recipe
        .body
        .iter()
        .filter_map(|s| match &s.kind {
            StmtKind::Constraint(c) => {
                assert_eq!(c.kind, ConstraintKind::Ensure);
                Some(c.target.map(|a| model.agent(a).name.as_str()))
            }
            _ => None,
        })
        .collect();
    assert_eq!(targets, [Some("3DMap"), Some("3DPath"), Some("control")]);
    assert!(matches!(recipe.body[3].kind, StmtKind::Wait(_)));
    let constrains: Vec<&str> = recipe
        .constrains
        .iter()
        .map(|a| model.agent(*a).name.as_str())
        .collect();
    assert_eq!(constrains, ["3DMap", "3DPath", "control"]);
}

#[test]
fn listing3_recipe_tests_the_error_and_calls_the_regular_recipe() {
    let checked = listings();
    let model = checked.model();
    let path = model.agent_named("3DPath").unwrap();
    let pos = model.agent(model.agent_named("pos").unwrap());
    let recipe = &pos.recipes[1];
    assert_eq!(recipe.name, "3DPath_reach_goal_planning_failed");
    let ExprKind::Binary { lhs, rhs, .. } = &recipe.pre[0].kind else {
        panic!("{:?}", recipe.pre[0]);
    };
    assert_eq!(lhs.kind, ExprKind::Failure);
    assert_eq!(
        rhs.kind,
        ExprKind::Error {
            agent: path,
            error: model::ErrorId(0)
        }
    );
    assert_eq!(
        recipe.body[2].kind,
        StmtKind::RecipeCall(model::RecipeId(2))
    );
    // `make(distance(...) < 0.0)`: a literal typed as the newtype it is compared with.
    let StmtKind::Constraint(c) = &recipe.body[1].kind else {
        panic!()
    };
    let ExprKind::Binary { rhs, .. } = &c.cond.kind else {
        panic!()
    };
    assert_eq!(rhs.ty, Type::Named(model::TypeId(2)));
    // Its constrained agents include those of the recipe it calls.
    let constrains: Vec<&str> = recipe
        .constrains
        .iter()
        .map(|a| model.agent(*a).name.as_str())
        .collect();
    assert_eq!(constrains, ["3DMap", "3DPath"]);
}

#[test]
fn listing1_tasks_rules_and_variables_are_typed() {
    let checked = listings();
    let model = checked.model();
    let map = model.agent(model.agent_named("3DMap").unwrap());
    let kinds: Vec<(&str, VarKind)> = map.vars.iter().map(|v| (v.name.as_str(), v.kind)).collect();
    assert_eq!(
        kinds,
        [
            ("isEmpty", VarKind::Controllable),
            ("lastMerged", VarKind::Readable),
            ("threshold", VarKind::Readable),
            ("empty", VarKind::Readable),
            ("merges", VarKind::Private),
        ]
    );
    // `dist threshold = 0.5`: the literal has the newtype's type; no init is a default.
    assert_eq!(
        map.vars[2].init.as_ref().map(|e| e.ty),
        Some(map.vars[2].ty)
    );
    assert!(map.vars[1].init.is_none());
    let merge_scan = &map.recipes[1];
    let tasks: Vec<&str> = merge_scan
        .tasks
        .iter()
        .map(|t| map.task(*t).name.as_str())
        .collect();
    // Both tasks with that post are implemented by the one recipe.
    assert_eq!(tasks, ["merge", "panoramicView"]);
    let symmetry = &model.rules[1];
    let vars: Vec<(&str, Type)> = symmetry
        .vars
        .iter()
        .map(|v| (v.name.as_str(), v.ty))
        .collect();
    assert_eq!(
        vars,
        [
            ("A", Type::Named(model::TypeId(0))),
            ("B", Type::Named(model::TypeId(0))),
            ("D", Type::Named(model::TypeId(2))),
        ]
    );
    assert_eq!(model.rules[0].agent, model.agent_named("3DMap"));
    assert!(model.rules[0].conclusions.is_empty());
    assert!(matches!(model.types[4].kind, TypeKind::Opaque));
}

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
fn newtype_is_not_its_base() {
    let c = with_domain(
        "a = agent { readable = { dist d; double s; } }
         t = task { post = {{ d + s < 1.0 }} }
         r = recipe { task = t body = {} }",
    );
    let d = c.only(Code::TypeMismatch);
    assert_eq!(c.text(d.primary.span), "s");
    assert!(d.notes[0].contains("newtype"));
    // A literal converts; an int literal to a double too.
    let ok = with_domain(
        "a = agent { readable = { dist d = 1; double s = 2; } }
         t = task { post = {{ d + 1 < 2.5 && s * 2 > 1 }} }
         r = recipe { task = t body = {} }",
    );
    assert_eq!(ok.codes(), Vec::<&str>::new(), "{:#?}", ok.diags);
}

#[test]
fn condition_must_be_bool() {
    let c = run(&["a = agent { readable = { int scans; } }
         t = task { post = {{ scans }} }
         r = recipe { task = t body = {} }"]);
    assert_eq!(c.primary(Code::TypeMismatch), "scans");
    assert!(
        c.only(Code::TypeMismatch)
            .message
            .contains("expected `bool`, found `int`")
    );
}

#[test]
fn wrong_arity() {
    let c = with_domain(
        "a = agent { readable = { point g; } }
         t = task { post = {{ distance(g) < 1.0 }} }
         r = recipe { task = t body = {} }",
    );
    let d = c.only(Code::WrongArity);
    assert_eq!(c.text(d.primary.span), "distance(g)");
    assert_eq!(c.text(d.secondary[0].span), "distance");
}

#[test]
fn invalid_operands() {
    let c = run(&[
        "a = agent { controllable = { bool e; } readable = { int s; string n; } }
         t = task { post = {{ !s == 0 } { e + 1 == 2 } { n < n }} }
         r = recipe { task = t body = {} }",
    ]);
    assert_eq!(c.codes(), ["E0402", "E0402", "E0402"]);
    let ops: Vec<&str> = c.diags.iter().map(|d| c.text(d.primary.span)).collect();
    assert_eq!(ops, ["!", "+", "<"]);
}

#[test]
fn rule_variable_that_cannot_be_typed() {
    let c = run(&["rules { eq_symmetry: X == Y |- Y == X; }"]);
    assert_eq!(c.codes(), ["E0403", "E0403"]);
    assert_eq!(c.text(c.diags[0].primary.span), "X");
    // One typed use is enough, even at the end of a chain.
    let ok = run(&[
        DOMAIN,
        "rules { chain: X < Y, Y < distance(A, B) |- X < distance(A, B); }",
    ]);
    assert_eq!(ok.codes(), Vec::<&str>::new(), "{:#?}", ok.diags);
    let vars: Vec<Type> = ok.model().rules[0].vars.iter().map(|v| v.ty).collect();
    assert_eq!(vars.len(), 4);
    assert!(
        vars[..2]
            .iter()
            .all(|t| *t == Type::Named(model::TypeId(2)))
    );
}

#[test]
fn opaque_values_are_not_compared() {
    let c = with_domain(
        "a = agent { readable = { image left; image right; } }
         t = task { post = {{ left == right }} }
         r = recipe { task = t body = {} }",
    );
    assert_eq!(c.primary(Code::OpaqueComparison), "==");
}

#[test]
fn recursive_types() {
    let c = with_domain("struct route { point head; route tail; };");
    let d = c.only(Code::RecursiveType);
    assert_eq!(c.text(d.primary.span), "tail");
    let mutual = run(&["struct a { b x; }; struct b { a y; };"]);
    assert_eq!(mutual.codes(), ["E0405"]);
}

#[test]
fn newtype_over_a_struct() {
    let c = with_domain("newtype waypoint point;");
    assert_eq!(c.primary(Code::InvalidNewtypeBase), "point");
}

#[test]
fn an_enum_without_values_is_rejected_and_gives_no_model() {
    let c = run(&["enum fault {}", "a = agent { readable = { fault f; } }"]);
    assert_eq!(c.primary(Code::EmptyEnum), "fault");
    assert!(
        c.model.is_none(),
        "nothing to generate for a variable of no value"
    );
    assert!(c.hint(Code::EmptyEnum).contains("at least one value"));
}

#[test]
fn initial_value_is_a_constant() {
    let c = with_domain("a = agent { readable = { dist g = 0.2; dist t = g * 5.0; } }");
    assert_eq!(c.primary(Code::NonConstantInit), "g");
    let mismatch = run(&["a = agent { controllable = { bool e = 1; } }"]);
    assert_eq!(mismatch.primary(Code::TypeMismatch), "1");
}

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
fn one_mistake_one_diagnostic() {
    // An unknown type on a variable silences every use of it.
    let c = run(&["a = agent { readable = { pointt g; } }
         t = task { post = {{ g.x > 0.0 } { g == g }} }
         r = recipe { task = t body = { set g g } }"]);
    assert_eq!(c.codes(), ["E0302"]);
}

#[test]
fn parse_recovery_nodes_never_panic() {
    let mut sink = Diagnostics::new();
    let text = "a = agent { readable = { int x = ; } }\nt = task { post = {{ x == }} }\n\
                r = recipe { Post = {{ ) }} body = { let = 3 set x ( } }";
    let file = syntax::parse(0, text, &mut sink);
    assert!(sink.has_errors());
    assert!(super::check(&[file], &mut sink).is_none());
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
fn literal_arithmetic_takes_the_newtype() {
    let c = with_domain(
        "a = agent { readable = { dist d = -2 * 0.5; } }
         t = task { post = {{ d < 1 + 2.5 }} }
         r = recipe { task = t body = {} }",
    );
    assert_eq!(c.codes(), Vec::<&str>::new(), "{:#?}", c.diags);
    let init = c.model().agents[0].vars[0].init.as_ref().unwrap();
    let dist = Type::Named(model::TypeId(2));
    let ExprKind::Binary { lhs, rhs, .. } = &init.kind else {
        panic!()
    };
    assert_eq!((init.ty, lhs.ty, rhs.ty), (dist, dist, dist));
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
fn weird_trees_never_panic() {
    let inputs = [
        "a = agent {} a = agent {}",
        "t = task { post = {{ failure }} } r = recipe { body = { r() } }",
        "struct s { s a; s b; }; newtype n n; newtype m s;",
        "a = agent { readable = { int x = x; } private = { a y; } }",
        "rules { : |- ; r: X |- Y; r: f(X) |- ; }",
        "a = agent { readable = { int x; } } r = recipe { task = r Pre = {{ make(x == 1) }} \
         body = { abort(make(x == 1)) let a = a set a a fail(a) a::a() b::c() } end = { r() } }",
    ];
    for input in inputs {
        let mut sink = Diagnostics::new();
        let file = syntax::parse(0, input, &mut sink);
        let model = super::check(&[file], &mut sink);
        assert!(model.is_none() || !sink.has_errors(), "{input}");
        assert!(sink.has_errors(), "{input} should be rejected");
    }
}

#[test]
fn failure_is_only_tested_against_none_or_an_error() {
    let c = run(&["a = agent { readable = { int x; } errors = { E } }
         t = task { post = {{ x == 1 }} }
         r1 = recipe { task = t Pre = {{ failure == failure } { failure == 3 }} body = {} }
         r2 = recipe { task = t Pre = {{ failure }} body = {} }
         r3 = recipe { task = t Pre = {{ E != failure }} body = {} }"]);
    assert_eq!(c.codes(), ["E0400", "E0400", "E0400"]);
    let texts: Vec<&str> = c.diags.iter().map(|d| c.text(d.primary.span)).collect();
    assert_eq!(texts, ["failure", "3", "failure"]);
    // `E != failure` is kept with `failure` on the left.
    let ok = run(&["a = agent { readable = { int x; } errors = { E } }
         t = task { post = {{ x == 1 }} }
         r3 = recipe { task = t Pre = {{ E != failure }} body = {} }"]);
    let pre = &ok.model().agents[0].recipes[0].pre[0];
    let ExprKind::Binary { op, lhs, .. } = &pre.kind else {
        panic!()
    };
    assert_eq!((*op, &lhs.kind), (model::BinaryOp::Ne, &ExprKind::Failure));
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

#[test]
fn the_deepest_expressions_check_on_a_test_thread_stack() {
    // Just under the syntax layer's bound, nested on the right (`+`) and through unary
    // operators and calls: the recursive walk must fit a 2 MiB test thread.
    let depth = crate::syntax::ast::MAX_EXPR_DEPTH as usize - 4;
    let sum = format!("{}x{}", "x + (".repeat(depth / 2), ")".repeat(depth / 2));
    let nots = format!("{}b", "!".repeat(depth - 2));
    let calls = format!("{}x{}", "f(".repeat(depth - 2), ")".repeat(depth - 2));
    let text = format!(
        "int f(int a);
         a = agent {{ readable = {{ int x; bool b; }} }}
         t = task {{ post = {{{{ {sum} > 0 }} {{ {nots} }} {{ {calls} > 0 }}}} }}
         r = recipe {{ task = t body = {{}} }}"
    );
    let c = run(&[&text]);
    assert_eq!(c.codes(), Vec::<&str>::new(), "{:#?}", c.diags);
}

#[test]
fn a_bare_unknown_error_in_a_failure_test() {
    let c = run(&["a = agent { readable = { int x; } errors = { Stuck } }
         t = task { post = {{ x == 1 }} }
         r = recipe { task = t Pre = {{ failure == Stuk }} body = {} }"]);
    assert_eq!(c.primary(Code::UnknownError), "Stuk");
    assert_eq!(c.hint(Code::UnknownError), "did you mean `Stuck`?");
}
