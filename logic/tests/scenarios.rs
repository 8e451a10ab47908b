//! The two scenarios of issue 3, each listed answer asserted one by one.

use roar_logic::{
    FactOrigin, Facts, Logic, NoPlanReason, PlanOptions, Provenance, Step, TermId, Truth, Value,
};

fn distance(args: &[Value]) -> Option<Value> {
    let [a, b] = args else { return None };
    let coordinate = |p: &Value, name: &str| p.find_field(name).and_then(Value::number);
    let mut sum = 0.0;
    for name in ["x", "y", "z"] {
        let d = coordinate(a, name)? - coordinate(b, name)?;
        sum += d * d;
    }
    Some(Value::Double(sum.sqrt()))
}

fn point(x: f64, y: f64, z: f64) -> Value {
    Value::structure(
        "point",
        &[("x", x.into()), ("y", y.into()), ("z", z.into())],
    )
}

/// The Reasoning scenario: its domain, rules and facts.
struct Reasoning {
    logic: Logic,
    facts: Facts,
}

impl Reasoning {
    fn new() -> Reasoning {
        let mut logic = Logic::new();
        logic.register_function("distance", distance);
        let t = logic.terms_mut();
        let (x, y, z) = (t.hole("X"), t.hole("Y"), t.hole("Z"));
        let (a, b, d) = (t.hole("A"), t.hole("B"), t.hole("D"));
        let x_lt_y = t.lt(x, y);
        let y_lt_z = t.lt(y, z);
        let x_lt_z = t.lt(x, z);
        let y_lt_x = t.lt(y, x);
        let x_lt_x = t.lt(x, x);
        let d_ab = t.app("distance", &[a, b]);
        let d_ba = t.app("distance", &[b, a]);
        let d_ab_lt = t.lt(d_ab, d);
        let d_ba_lt = t.lt(d_ba, d);
        logic
            .add_rule("transitivity", &[x_lt_y, y_lt_z], &[x_lt_z])
            .unwrap();
        logic.add_rule("symmetry", &[d_ab_lt], &[d_ba_lt]).unwrap();
        logic.add_rule("irreflexivity", &[x_lt_x], &[]).unwrap();
        logic
            .add_rule("antisymmetry", &[x_lt_y, y_lt_x], &[])
            .unwrap();
        let mut facts = Facts::new();
        let sources = [
            "x == y",
            "x == 7",
            "y < 9",
            "z < y",
            "distance(center, object) < 3.0",
            "object == balloon",
        ];
        for (i, source) in sources.iter().enumerate() {
            let atom = parse(&mut logic, source);
            facts.assert(atom, Provenance::Asserted(FactOrigin(i as u64 + 1)));
        }
        Reasoning { logic, facts }
    }

    fn holds(&mut self, source: &str) -> Truth {
        let p = parse(&mut self.logic, source);
        self.logic.holds(&self.facts, p)
    }
}

/// A tiny reader for the atoms of these tests: `lhs op rhs` where each side is a
/// number, a name or `f(name, name)`.
fn parse(logic: &mut Logic, source: &str) -> TermId {
    let ops = ["==", "!=", "<=", ">=", "<", ">"];
    let (op, at) = ops
        .iter()
        .filter_map(|op| source.find(op).map(|at| (*op, at)))
        .min_by_key(|&(op, at)| (at, std::cmp::Reverse(op.len())))
        .expect("an operator");
    let lhs = side(logic, source[..at].trim());
    let rhs = side(logic, source[at + op.len()..].trim());
    let t = logic.terms_mut();
    match op {
        "==" => t.eq(lhs, rhs),
        "!=" => t.ne(lhs, rhs),
        "<=" => t.le(lhs, rhs),
        ">=" => t.ge(lhs, rhs),
        "<" => t.lt(lhs, rhs),
        _ => t.gt(lhs, rhs),
    }
}

fn side(logic: &mut Logic, source: &str) -> TermId {
    let t = logic.terms_mut();
    if let Some(open) = source.find('(') {
        let args: Vec<TermId> = source[open + 1..source.len() - 1]
            .split(',')
            .map(|arg| side_atom(t, arg.trim()))
            .collect();
        return t.app(&source[..open], &args);
    }
    side_atom(t, source)
}

fn side_atom(t: &mut roar_logic::TermStore, source: &str) -> TermId {
    if source.contains('.')
        && let Ok(d) = source.parse::<f64>()
    {
        return t.constant(d);
    }
    if let Ok(i) = source.parse::<i64>() {
        return t.constant(i);
    }
    t.var(source)
}

#[test]
fn reasoning_true_answers() {
    let mut r = Reasoning::new();
    assert!(
        r.logic.check(&r.facts).is_ok(),
        "the scenario's facts are consistent"
    );
    for query in [
        "x == 7",
        "7 == x",
        "7 == y",
        "z < 12",
        "x < 12",
        "distance(center, object) < 5.0",
        "distance(center, balloon) < 5.0",
        "distance(object, center) < 8.0",
    ] {
        assert_eq!(r.holds(query), Truth::True, "{query}");
    }
}

#[test]
fn reasoning_unknown_answers() {
    let mut r = Reasoning::new();
    for query in [
        "distance(object, center) < 1.0",
        "distance(object, x) < 2.0",
    ] {
        assert_eq!(r.holds(query), Truth::Unknown, "{query}");
    }
}

#[test]
fn reasoning_inconsistent_answers() {
    let mut r = Reasoning::new();
    let h_lt_h = parse(&mut r.logic, "h < h");
    let conflict = r.logic.consistent(&r.facts, h_lt_h).unwrap_err();
    assert!(
        conflict.clashing.is_empty(),
        "`h < h` needs no fact to be false: {conflict}"
    );

    for (binding, query, value) in [
        ("a == 9", "a < x", "a == 9"),
        ("b == 10", "b < x", "b == 10"),
    ] {
        let mut facts = r.facts.clone();
        let atom = parse(&mut r.logic, binding);
        facts.assert(atom, Provenance::Asserted(FactOrigin(100)));
        assert!(
            r.logic.check(&facts).is_ok(),
            "{binding} alone is consistent"
        );
        let p = parse(&mut r.logic, query);
        let conflict = r.logic.consistent(&facts, p).unwrap_err();
        let texts: Vec<&str> = conflict.clashing.iter().map(|f| f.text.as_str()).collect();
        assert_eq!(texts, ["x == 7", value], "{query}: {conflict}");
        assert_eq!(conflict.origins(), [FactOrigin(2), FactOrigin(100)]);
        let proof = conflict.to_string();
        assert!(proof.contains(query) && proof.contains("x == 7"), "{proof}");
    }
}

/// The paper's Listing 1: the 3DMap agent and its three tasks.
struct Map3D {
    logic: Logic,
    clear: roar_logic::TaskId,
    merge: roar_logic::TaskId,
    panoramic_view: roar_logic::TaskId,
    near: TermId,
    empty: TermId,
}

impl Map3D {
    fn new() -> Map3D {
        let mut logic = Logic::new();
        logic.register_function("distance", distance);
        let t = logic.terms_mut();
        let is_empty = t.var("isEmpty");
        let (yes, no) = (t.constant(true), t.constant(false));
        let empty = t.eq(is_empty, yes);
        let not_empty = t.eq(is_empty, no);
        let (last, current, threshold) = (
            t.var("lastMerged"),
            t.var("pos::current"),
            t.var("threshold"),
        );
        let d = t.app("distance", &[last, current]);
        let near = t.lt(d, threshold);
        let clear = logic.add_task("clear", &[not_empty], &[empty]).unwrap();
        let merge = logic
            .add_task("merge", &[not_empty], &[not_empty, near])
            .unwrap();
        let panoramic_view = logic
            .add_task("panoramicView", &[empty], &[not_empty, near])
            .unwrap();
        let is_empty = logic.terms_mut().symbol("isEmpty");
        logic.set_controllable(is_empty);
        Map3D {
            logic,
            clear,
            merge,
            panoramic_view,
            near,
            empty,
        }
    }

    fn facts(&mut self, empty: bool) -> Facts {
        let t = self.logic.terms_mut();
        let mut facts = Facts::new();
        let origin = Provenance::Asserted(FactOrigin(0));
        facts.set_value(t.symbol("isEmpty"), Value::Bool(empty), origin);
        facts.set_value(t.symbol("lastMerged"), point(0.0, 0.0, 0.0), origin);
        facts.set_value(t.symbol("pos::current"), point(10.0, 0.0, 0.0), origin);
        facts.set_value(t.symbol("threshold"), Value::Double(0.5), origin);
        facts
    }
}

#[test]
fn map3d_plans() {
    let mut m = Map3D::new();
    let options = PlanOptions::default();
    let (empty, full) = (m.facts(true), m.facts(false));
    assert_eq!(
        m.logic.holds(&empty, m.near),
        Truth::False,
        "10 m from the last merge"
    );

    let plan = m.logic.plan(&empty, &[m.near], &options).unwrap();
    assert_eq!(plan.steps, [Step::Task(m.panoramic_view)]);
    let plan = m.logic.plan(&full, &[m.near], &options).unwrap();
    assert_eq!(plan.steps, [Step::Task(m.merge)]);
    let plan = m.logic.plan(&full, &[m.empty], &options).unwrap();
    assert_eq!(plan.steps, [Step::Task(m.clear)]);
    let plan = m.logic.plan(&empty, &[m.empty], &options).unwrap();
    assert_eq!(plan.steps, []);
}

#[test]
fn map3d_excluding_the_failed_task() {
    let mut m = Map3D::new();
    let full = m.facts(false);
    // merge failed: clear the map, then take a panoramic view.
    let options = PlanOptions {
        excluded: vec![m.merge],
        ..PlanOptions::default()
    };
    let plan = m.logic.plan(&full, &[m.near], &options).unwrap();
    assert_eq!(
        plan.steps,
        [Step::Task(m.clear), Step::Task(m.panoramic_view)]
    );
    // Both producers of the goal failed: nothing fits, and the reason names the goal.
    let options = PlanOptions {
        excluded: vec![m.merge, m.panoramic_view],
        ..PlanOptions::default()
    };
    let no_plan = m.logic.plan(&full, &[m.near], &options).unwrap_err();
    match &no_plan.reasons[..] {
        [NoPlanReason::Unproducible { atoms, text }] => {
            assert_eq!(atoms, &[m.near]);
            assert_eq!(text, &["distance(lastMerged, pos::current) < threshold"]);
        }
        other => panic!("unexpected reasons {other:?}"),
    }
}
