//! Typed goals on a spec set other than the rover's (`domain_types.roar`, with a
//! struct, newtypes over newtypes, an enum, an opaque type and domain functions): the
//! goal a user builds from the generated handles is exactly the term the spec writes,
//! so the agents plan and evaluate it as theirs (`tests/models.rs` asks a running agent
//! for one).
//! What does not compile (a wrong name, a wrong type, a private variable) is proved by
//! the `compile_fail` examples of this crate's documentation (`src/lib.rs`).

use std::collections::BTreeMap;

use roar_codegen_cases::codegen_domain_types as spec;
use roar_runtime::{Expr, Goal, Value, VarRef};
use spec::{_3dmap as map, functions};

struct Flatland;

impl spec::Domain for Flatland {
    fn distance(&self, a: spec::Point, b: spec::Point) -> spec::Dist {
        spec::Dist(((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt())
    }
    fn flat_enough(&self, ground: spec::Terrain, slope: spec::Meters) -> bool {
        ground == spec::Terrain::Flat && slope.0.0 < 1.0
    }
    fn brightness(&self, _frame: &spec::Image) -> f64 {
        0.0
    }
    fn scale(&self, v: f64) -> spec::Dist {
        spec::Dist(v)
    }
}

/// The condition `task` of `3DMap`'s model has at `index` of its pre (or post).
fn spec_term(task: &str, post: bool, index: usize) -> Expr {
    let agents = spec::agents(spec::Implementations { domain: Flatland });
    let decl = agents.models[0]
        .tasks
        .iter()
        .find(|t| &*t.name == task)
        .expect("the task exists");
    let conds = if post { &decl.post } else { &decl.pre };
    conds[index].term.clone()
}

#[test]
fn a_goal_from_the_handles_is_the_term_the_spec_writes() {
    // `type`'s post: `distance(move, seg.start) <= reach` and `flat_enough(ground,
    // climbed)`; its pre: `distance(move, seg.start) > reach + margin` (margin is
    // private, so the mission cannot write it: the pre is checked in part).
    let near: Goal = functions::distance(map::r#move(), map::seg().fields().start).le(map::reach());
    assert_eq!(Expr::from(near.clone()), spec_term("type", true, 0));
    assert_eq!(
        Expr::from(functions::flat_enough(map::ground(), map::climbed())),
        spec_term("type", true, 1)
    );
    assert_eq!(
        near.to_string(),
        "distance(3DMap::move, 3DMap::seg.start) <= 3DMap::reach"
    );
}

#[test]
fn constants_newtype_literals_arithmetic_and_connectives_evaluate_as_the_spec_says() {
    let goal = functions::distance(map::r#move(), spec::Point { x: 3.0, y: 4.0 })
        .lt(5.5) // a number stands for the newtype `dist`
        .and((map::climbed() + 0.5).ge(1.0)) // `meters` is a newtype of `dist`
        .and((-(map::count() * 2)).gt(0).or(!map::note().eq("steep")))
        .and(map::ground().ne(spec::Terrain::Rough))
        .and(map::steep());
    assert_eq!(
        goal.to_string(),
        "distance(3DMap::move, point { x: 3.0, y: 4.0 }) < 5.5 && 3DMap::climbed + 0.5 >= 1.0 \
         && (-(3DMap::count * 2) > 0 || !(3DMap::note == \"steep\")) && 3DMap::ground != \
         terrain::rough && 3DMap::steep"
    );
    let agents = spec::agents(spec::Implementations { domain: Flatland });
    let var = |v: &str| VarRef::new("3DMap", v);
    let mut scope = BTreeMap::new();
    scope.insert(
        var("move"),
        Value::structure("point", &[("x", 0.0.into()), ("y", 0.0.into())]),
    );
    scope.insert(var("climbed"), Value::Double(0.5));
    scope.insert(var("count"), Value::Int(-3));
    scope.insert(var("note"), Value::str("flat"));
    scope.insert(var("ground"), Value::enumeration("terrain", "flat"));
    scope.insert(var("steep"), Value::Bool(true));
    let goal = Expr::from(goal);
    assert_eq!(goal.holds(&scope, &agents.domain), Ok(true));
    scope.insert(var("ground"), Value::enumeration("terrain", "rough"));
    assert_eq!(goal.holds(&scope, &agents.domain), Ok(false));
}
