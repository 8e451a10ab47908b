//! Focused tests of the checker: each parses a small spec set with the syntax layer,
//! checks it, and asserts the codes, the primary span (by the text it covers) and the
//! hint; the paper's listings check clean and give the model the paper describes.
//!
//! Here the helpers, the spec fixtures the tests share, the listings and robustness; the
//! focused tests by topic, in one file each: [`names`], [`types`], [`bodies`].

use crate::diagnostics::{Code, Diagnostic, Diagnostics, Span};
use crate::model::{self, ConstraintKind, ExprKind, Model, StmtKind, Type, TypeKind, VarKind};
use crate::syntax;

mod bodies;
mod names;
mod types;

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
    let model = crate::check::check(&files, &mut sink);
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
    assert!(crate::check::check(&[file], &mut sink).is_none());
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
        let model = crate::check::check(&[file], &mut sink);
        assert!(model.is_none() || !sink.has_errors(), "{input}");
        assert!(sink.has_errors(), "{input} should be rejected");
    }
}
