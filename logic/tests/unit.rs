//! Unit tests of the logic engine, one operation at a time.

use roar_logic::{
    FactOrigin, Facts, Limits, Logic, NoPlanReason, PlanOptions, Provenance, ReplayError,
    RuleError, Step, StepError, TaskError, TermId, Truth, Value,
};

fn origin(n: u64) -> Provenance {
    Provenance::Asserted(FactOrigin(n))
}

// ---- terms ---------------------------------------------------------------------

#[test]
fn equal_terms_are_interned_once() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (a, b) = (t.var("a"), t.var("b"));
    let first = t.app("distance", &[a, b]);
    let again = t.app("distance", &[a, b]);
    let swapped = t.app("distance", &[b, a]);
    assert_eq!(first, again);
    assert_ne!(first, swapped);
    let before = t.len();
    let one = t.constant(1i64);
    let _ = t.lt(first, one);
    let _ = t.lt(first, one);
    assert_eq!(
        t.len(),
        before + 2,
        "one constant and one comparison, not more"
    );
}

#[test]
fn terms_print_in_spec_syntax_with_needed_parentheses() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (a, b, c) = (t.var("a"), t.var("b"), t.var("pos::current"));
    let sum = t.add(a, b);
    let product = t.mul(sum, c);
    assert_eq!(t.display(product).to_string(), "(a + b) * pos::current");
    let inner = t.sub(b, c);
    let nested = t.sub(a, inner);
    assert_eq!(t.display(nested).to_string(), "a - (b - pos::current)");
    let three = t.constant(3.0);
    let lt = t.lt(a, three);
    let not = t.not(lt);
    assert_eq!(t.display(not).to_string(), "!(a < 3.0)");
    let x = t.field(c, "x");
    assert_eq!(t.display(x).to_string(), "pos::current.x");
}

#[test]
fn values_compare_by_meaning_and_hash_by_structure() {
    assert_eq!(Value::Int(3).equals(&Value::Double(3.0)), Some(true));
    assert_eq!(Value::Int(3).equals(&Value::Bool(true)), None);
    assert_ne!(
        Value::Int(3),
        Value::Double(3.0),
        "structurally different constants"
    );
    let p = Value::structure("point", &[("x", 1.0.into()), ("y", 2.0.into())]);
    assert_eq!(p.find_field("y"), Some(&Value::Double(2.0)));
    assert_eq!(p.to_string(), "point { x: 1.0, y: 2.0 }");
    assert_eq!(
        Value::Int(2).compare(&Value::Double(2.5)),
        Some(std::cmp::Ordering::Less)
    );
    assert_eq!(Value::str("a").compare(&Value::str("b")), None);
}

#[test]
fn vars_of_lists_state_variables_sorted_once() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (a, b) = (t.var("a"), t.var("b"));
    let d = t.app("distance", &[b, a]);
    let lt = t.lt(d, b);
    let vars = t.vars_of(lt);
    assert_eq!(vars.len(), 2);
    assert!(vars[0] < vars[1]);
}

// ---- facts ---------------------------------------------------------------------

#[test]
fn a_new_value_replaces_the_old_one() {
    let mut logic = Logic::new();
    let x = logic.terms_mut().symbol("x");
    let seven = logic.terms_mut().constant(7i64);
    let x_term = logic.terms_mut().var("x");
    let x_is_7 = logic.terms_mut().eq(x_term, seven);
    let mut facts = Facts::new();
    facts.set_value(x, Value::Int(7), origin(1));
    assert_eq!(logic.holds(&facts, x_is_7), Truth::True);
    facts.set_value(x, Value::Int(8), origin(2));
    assert_eq!(facts.len(), 1);
    assert_eq!(logic.holds(&facts, x_is_7), Truth::False);
    assert_eq!(facts.clear_value(x), Some(Value::Int(8)));
    assert_eq!(logic.holds(&facts, x_is_7), Truth::Unknown);
}

#[test]
fn retract_by_id_and_by_origin() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (a, b) = (t.var("a"), t.var("b"));
    let lt = t.lt(a, b);
    let le = t.le(a, b);
    let mut facts = Facts::new();
    let id = facts.assert(lt, origin(1));
    facts.assert(le, origin(2));
    facts.set_value(t.symbol("c"), Value::Int(1), origin(2));
    assert!(facts.retract(id));
    assert!(!facts.retract(id));
    assert_eq!(facts.retract_origin(FactOrigin(2)), 2);
    assert!(facts.is_empty());
}

#[test]
fn forget_vars_drops_every_fact_mentioning_them() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (a, b, c) = (t.var("a"), t.var("b"), t.var("c"));
    let ab = t.lt(a, b);
    let c_pos = t.gt(c, a);
    let (sa, sc) = (t.symbol("a"), t.symbol("c"));
    let mut facts = Facts::new();
    facts.assert(ab, origin(1));
    facts.assert(c_pos, origin(2));
    facts.set_value(sa, Value::Int(1), origin(3));
    facts.set_value(sc, Value::Int(2), origin(4));
    let sb = logic.terms_mut().symbol("b");
    facts.forget_vars(logic.terms(), &[sb]);
    assert_eq!(facts.atoms().len(), 1, "`a < b` goes, `c > a` stays");
    assert_eq!(facts.values().len(), 2);
}

// ---- the builtin theory ----------------------------------------------------------

#[test]
fn congruence_closure_carries_facts_across_equal_arguments() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (x, y) = (t.var("x"), t.var("y"));
    let (fx, fy) = (t.app("f", &[x]), t.app("f", &[y]));
    let three = t.constant(3i64);
    let x_eq_y = t.eq(x, y);
    let fx_lt = t.lt(fx, three);
    let fy_lt = t.lt(fy, three);
    let fx_eq_fy = t.eq(fx, fy);
    let mut facts = Facts::new();
    facts.assert(fx_lt, origin(1));
    assert_eq!(logic.holds(&facts, fy_lt), Truth::Unknown);
    facts.assert(x_eq_y, origin(2));
    assert_eq!(logic.holds(&facts, fy_lt), Truth::True);
    assert_eq!(logic.holds(&facts, fx_eq_fy), Truth::True);
}

#[test]
fn order_bounds_propagate_through_transitivity() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (y, z) = (t.var("y"), t.var("z"));
    let (c8, c9, c12, c20) = (
        t.constant(8i64),
        t.constant(9i64),
        t.constant(12i64),
        t.constant(20i64),
    );
    let y_lt_9 = t.lt(y, c9);
    let z_lt_y = t.lt(z, y);
    let z_lt_12 = t.lt(z, c12);
    let z_lt_9 = t.lt(z, c9);
    let z_lt_8 = t.lt(z, c8);
    let z_gt_20 = t.gt(z, c20);
    let z_le_y = t.le(z, y);
    let y_le_z = t.le(y, z);
    let mut facts = Facts::new();
    facts.assert(y_lt_9, origin(1));
    facts.assert(z_lt_y, origin(2));
    assert_eq!(logic.holds(&facts, z_lt_12), Truth::True);
    assert_eq!(logic.holds(&facts, z_lt_9), Truth::True);
    assert_eq!(logic.holds(&facts, z_lt_8), Truth::Unknown);
    assert_eq!(logic.holds(&facts, z_gt_20), Truth::False);
    assert_eq!(logic.holds(&facts, z_le_y), Truth::True);
    assert_eq!(logic.holds(&facts, y_le_z), Truth::False);
}

#[test]
fn ground_evaluation_through_domain_functions_and_arithmetic() {
    let mut logic = Logic::new();
    logic.register_function("twice", |args| match args {
        [Value::Int(i)] => i.checked_mul(2).map(Value::Int),
        _ => None,
    });
    let t = logic.terms_mut();
    let x = t.var("x");
    let twice = t.app("twice", &[x]);
    let eight = t.constant(8i64);
    let twice_is_8 = t.eq(twice, eight);
    let one = t.constant(1i64);
    let zero = t.constant(0i64);
    let plus = t.add(x, one);
    let five = t.constant(5i64);
    let plus_lt_5 = t.lt(plus, five);
    let by_zero = t.div(x, zero);
    let by_zero_is_0 = t.eq(by_zero, zero);
    let unknown_fn = t.app("nobody", &[x]);
    let unknown_is_0 = t.eq(unknown_fn, zero);
    let sx = t.symbol("x");
    let mut facts = Facts::new();
    facts.set_value(sx, Value::Int(4), origin(1));
    assert_eq!(logic.holds(&facts, twice_is_8), Truth::True);
    assert_eq!(logic.evaluate(&facts, twice), Some(Value::Int(8)));
    assert_eq!(logic.holds(&facts, plus_lt_5), Truth::False);
    assert_eq!(
        logic.holds(&facts, by_zero_is_0),
        Truth::Unknown,
        "division by zero is undefined"
    );
    assert_eq!(
        logic.holds(&facts, unknown_is_0),
        Truth::Unknown,
        "no evaluator registered"
    );
    facts.set_value(sx, Value::Int(i64::MAX), origin(1));
    assert_eq!(
        logic.holds(&facts, twice_is_8),
        Truth::Unknown,
        "overflow is undefined, not a panic"
    );
}

#[test]
fn fields_negation_and_boolean_variables() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let p = t.var("p");
    let px = t.field(p, "x");
    let one = t.constant(1.0);
    let px_is_1 = t.eq(px, one);
    let empty = t.var("isEmpty");
    let not_empty = t.not(empty);
    let three = t.constant(3i64);
    let n = t.var("n");
    let n_lt_3 = t.lt(n, three);
    let not_n_lt_3 = t.not(n_lt_3);
    let both = t.and(not_empty, not_n_lt_3);
    let (sp, se, sn) = (t.symbol("p"), t.symbol("isEmpty"), t.symbol("n"));
    let mut facts = Facts::new();
    facts.set_value(
        sp,
        Value::structure("point", &[("x", 1.0.into())]),
        origin(1),
    );
    facts.set_value(se, Value::Bool(false), origin(2));
    facts.set_value(sn, Value::Int(5), origin(3));
    assert_eq!(logic.holds(&facts, px_is_1), Truth::True);
    assert_eq!(logic.holds(&facts, not_empty), Truth::True);
    assert_eq!(logic.holds(&facts, empty), Truth::False);
    assert_eq!(logic.holds(&facts, both), Truth::True);
}

#[test]
fn a_clause_propagates_its_last_open_side_and_conflicts_when_all_fail() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let a = t.var("a");
    let (one, two, three) = (t.constant(1i64), t.constant(2i64), t.constant(3i64));
    let (a1, a2, a3) = (t.eq(a, one), t.eq(a, two), t.eq(a, three));
    let clause = t.or(a1, a2);
    let not_1 = t.ne(a, one);
    let mut facts = Facts::new();
    facts.assert(clause, origin(1));
    assert_eq!(logic.holds(&facts, a2), Truth::Unknown);
    facts.assert(not_1, origin(2));
    assert_eq!(logic.holds(&facts, a2), Truth::True);
    let conflict = logic.consistent(&facts, a3).unwrap_err();
    assert_eq!(
        conflict.origins(),
        [FactOrigin(1)],
        "the clause alone excludes `a == 3`"
    );
    assert!(
        conflict.reason.contains("none of a == 1 || a == 2"),
        "{conflict}"
    );
}

#[test]
fn conflicts_name_a_minimal_set_of_facts_with_their_origins() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (x, y, w) = (t.var("x"), t.var("y"), t.var("w"));
    let three = t.constant(3i64);
    let x_ne_y = t.ne(x, y);
    let x3 = t.eq(x, three);
    let y3 = t.eq(y, three);
    let w3 = t.eq(w, three);
    let mut facts = Facts::new();
    facts.assert(x_ne_y, origin(1));
    facts.assert(w3, origin(2));
    facts.assert(x3, origin(3));
    assert!(logic.check(&facts).is_ok());
    let conflict = logic.consistent(&facts, y3).unwrap_err();
    assert_eq!(
        conflict.origins(),
        [FactOrigin(1), FactOrigin(3)],
        "`w == 3` is not part of it"
    );
    let proof = conflict.to_string();
    assert!(
        proof.starts_with("`y == 3` contradicts these facts:"),
        "{proof}"
    );
    assert!(proof.contains("1. x != y    [origin 1]"), "{proof}");
    assert!(proof.contains("so: "), "{proof}");
}

#[test]
fn a_value_that_contradicts_an_atom_is_a_conflict() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let x = t.var("x");
    let three = t.constant(3i64);
    let x3 = t.eq(x, three);
    let sx = t.symbol("x");
    let mut facts = Facts::new();
    facts.assert(x3, origin(1));
    facts.set_value(sx, Value::Int(4), origin(2));
    let conflict = logic.check(&facts).unwrap_err();
    assert_eq!(conflict.origins(), [FactOrigin(1), FactOrigin(2)]);
    assert_eq!(
        logic.holds(&facts, x3),
        Truth::Unknown,
        "nothing is known on inconsistent facts"
    );
}

#[test]
fn strict_cycles_are_conflicts() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (a, b, c) = (t.var("a"), t.var("b"), t.var("c"));
    let (ab, bc, ca) = (t.lt(a, b), t.le(b, c), t.le(c, a));
    let mut facts = Facts::new();
    facts.assert(ab, origin(1));
    facts.assert(bc, origin(2));
    let conflict = logic.consistent(&facts, ca).unwrap_err();
    assert_eq!(conflict.origins(), [FactOrigin(1), FactOrigin(2)]);
    assert!(
        conflict.reason.contains("below itself"),
        "{}",
        conflict.reason
    );
}

#[test]
fn a_knowledge_answers_many_queries_from_one_closure() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let x = t.var("x");
    let (one, two) = (t.constant(1i64), t.constant(2i64));
    let (x1, x2) = (t.eq(x, one), t.eq(x, two));
    let sx = t.symbol("x");
    let mut facts = Facts::new();
    facts.set_value(sx, Value::Int(1), origin(1));
    let knowledge = logic.knowledge(&facts);
    assert!(knowledge.is_consistent());
    assert_eq!(knowledge.holds(x1), Truth::True);
    assert_eq!(knowledge.holds(x2), Truth::False);
    assert!(knowledge.holds_all(&[x1]));
    assert_eq!(knowledge.value_of(x), Some(Value::Int(1)));
    assert!(knowledge.consistent_with(x2).is_err());
}

// ---- rules -----------------------------------------------------------------------

#[test]
fn rules_are_checked_when_added() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (x, y) = (t.hole("X"), t.hole("Y"));
    let zero = t.constant(0i64);
    let premise = t.gt(x, zero);
    let conclusion = t.gt(y, zero);
    assert!(matches!(
        logic.add_rule("bad", &[premise], &[conclusion]),
        Err(RuleError::UnboundHole { .. })
    ));
    assert!(matches!(
        logic.add_rule("empty", &[], &[conclusion]),
        Err(RuleError::NoPremises { .. })
    ));
    assert!(logic.add_rule("ok", &[premise], &[premise]).is_ok());
}

#[test]
fn forward_rules_derive_facts_that_queries_see() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let x = t.hole("X");
    let temperature = t.app("temperature", &[x]);
    let fifty = t.constant(50i64);
    let hot = t.gt(temperature, fifty);
    let danger = t.app("danger", &[x]);
    logic.add_rule("overheat", &[hot], &[danger]).unwrap();
    let t = logic.terms_mut();
    let motor = t.var("motor");
    let motor_temperature = t.app("temperature", &[motor]);
    let seventy = t.constant(70i64);
    let motor_hot = t.eq(motor_temperature, seventy);
    let motor_danger = t.app("danger", &[motor]);
    let wheel = t.var("wheel");
    let wheel_danger = t.app("danger", &[wheel]);
    let mut facts = Facts::new();
    facts.assert(motor_hot, origin(1));
    assert_eq!(
        logic.holds(&facts, motor_danger),
        Truth::True,
        "70 > 50 is evaluated in the premise"
    );
    assert_eq!(logic.holds(&facts, wheel_danger), Truth::Unknown);
}

#[test]
fn inconsistency_rules_forbid_their_premises_together() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (empty, merges) = (t.var("isEmpty"), t.var("merges"));
    let (yes, zero) = (t.constant(true), t.constant(0i64));
    let is_empty = t.eq(empty, yes);
    let merged = t.gt(merges, zero);
    logic
        .add_rule("never_both", &[is_empty, merged], &[])
        .unwrap();
    let (se, sm) = (
        logic.terms_mut().symbol("isEmpty"),
        logic.terms_mut().symbol("merges"),
    );
    let mut facts = Facts::new();
    facts.set_value(se, Value::Bool(true), origin(1));
    assert_eq!(
        logic.holds(&facts, merged),
        Truth::False,
        "refuted by the rule"
    );
    let conflict = logic.consistent(&facts, merged).unwrap_err();
    assert!(conflict.reason.contains("never_both"), "{conflict}");
    facts.set_value(sm, Value::Int(2), origin(2));
    assert!(logic.check(&facts).is_err());
}

#[test]
fn backward_chaining_proves_what_saturation_did_not_derive() {
    let mut logic = Logic::new();
    logic.set_limits(Limits {
        saturation_rounds: 0,
        ..Limits::default()
    });
    let t = logic.terms_mut();
    let (a, b, d) = (t.hole("A"), t.hole("B"), t.hole("D"));
    let (dab, dba) = (t.app("distance", &[a, b]), t.app("distance", &[b, a]));
    let (premise, conclusion) = (t.lt(dab, d), t.lt(dba, d));
    logic
        .add_rule("symmetry", &[premise], &[conclusion])
        .unwrap();
    let t = logic.terms_mut();
    let (p, q) = (t.var("p"), t.var("q"));
    let (dpq, dqp) = (t.app("distance", &[p, q]), t.app("distance", &[q, p]));
    let (three, five, one) = (t.constant(3.0), t.constant(5.0), t.constant(1.0));
    let fact = t.lt(dpq, three);
    let query = t.lt(dqp, five);
    let too_strong = t.lt(dqp, one);
    let mut facts = Facts::new();
    facts.assert(fact, origin(1));
    assert_eq!(logic.holds(&facts, query), Truth::True);
    assert_eq!(logic.holds(&facts, too_strong), Truth::Unknown);
}

// ---- planning --------------------------------------------------------------------

/// A tiny domain: `pos` moves along 0 → 1 → 2 by `step`, `mode` is controllable and
/// no task changes it, `light` is controllable but `switch` changes it.
struct Rover {
    logic: Logic,
    facts: Facts,
    pos: [TermId; 3],
    mode_fast: TermId,
    light_on: TermId,
    steps: [roar_logic::TaskId; 2],
    switch: roar_logic::TaskId,
}

fn rover() -> Rover {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let pos = t.var("pos");
    let at: Vec<TermId> = (0..3)
        .map(|i| {
            let c = t.constant(i as i64);
            t.eq(pos, c)
        })
        .collect();
    let mode = t.var("mode");
    let fast = t.constant(Value::enumeration("mode", "fast"));
    let mode_fast = t.eq(mode, fast);
    let light = t.var("light");
    let yes = t.constant(true);
    let light_on = t.eq(light, yes);
    let steps = [
        logic.add_task("step0", &[at[0]], &[at[1]]).unwrap(),
        logic.add_task("step1", &[at[1]], &[at[2]]).unwrap(),
    ];
    let switch = logic.add_task("switch", &[], &[light_on]).unwrap();
    let (sp, sm, sl) = (
        logic.terms_mut().symbol("pos"),
        logic.terms_mut().symbol("mode"),
        logic.terms_mut().symbol("light"),
    );
    logic.set_controllable(sm);
    logic.set_controllable(sl);
    let mut facts = Facts::new();
    facts.set_value(sp, Value::Int(0), origin(1));
    facts.set_value(sm, Value::enumeration("mode", "slow"), origin(2));
    facts.set_value(sl, Value::Bool(false), origin(3));
    Rover {
        logic,
        facts,
        pos: [at[0], at[1], at[2]],
        mode_fast,
        light_on,
        steps,
        switch,
    }
}

#[test]
fn a_controllable_variable_no_task_changes_is_assigned() {
    let r = rover();
    let plan = r
        .logic
        .plan(&r.facts, &[r.mode_fast], &PlanOptions::default())
        .unwrap();
    let sm = r.logic.terms().find_symbol("mode").unwrap();
    assert_eq!(
        plan.steps,
        [Step::Assign {
            var: sm,
            value: Value::enumeration("mode", "fast")
        }]
    );
    assert!(plan.tasks().is_empty());
}

#[test]
fn a_controllable_variable_a_task_changes_goes_through_the_task() {
    let r = rover();
    let plan = r
        .logic
        .plan(&r.facts, &[r.light_on], &PlanOptions::default())
        .unwrap();
    assert_eq!(plan.steps, [Step::Task(r.switch)]);
}

/// Issue 5's locomotion agent: `goal` is controllable, but `move` (post
/// `goal == pos`) mentions it, so the tasks say how it changes.
struct Locomotion {
    logic: Logic,
    facts: Facts,
    init: roar_logic::TaskId,
    move_: roar_logic::TaskId,
    goal_eq_pos: TermId,
    pos_eq_goal: TermId,
    goal_eq_7: TermId,
}

fn locomotion() -> Locomotion {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (goal, pos, flag) = (t.var("goal"), t.var("pos"), t.var("init"));
    let (yes, no, seven) = (t.constant(true), t.constant(false), t.constant(7i64));
    let (not_init, is_init) = (t.eq(flag, no), t.eq(flag, yes));
    let (goal_eq_pos, pos_eq_goal) = (t.eq(goal, pos), t.eq(pos, goal));
    let goal_ne_pos = t.ne(goal, pos);
    let goal_eq_7 = t.eq(goal, seven);
    let init = logic.add_task("init", &[not_init], &[is_init]).unwrap();
    let move_ = logic
        .add_task("move", &[is_init, goal_ne_pos], &[goal_eq_pos])
        .unwrap();
    let symbols = ["goal", "pos", "init"].map(|name| logic.terms_mut().symbol(name));
    logic.set_controllable(symbols[0]);
    let mut facts = Facts::new();
    facts.set_value(symbols[0], Value::Int(5), origin(1));
    facts.set_value(symbols[1], Value::Int(0), origin(2));
    facts.set_value(symbols[2], Value::Bool(false), origin(3));
    Locomotion {
        logic,
        facts,
        init,
        move_,
        goal_eq_pos,
        pos_eq_goal,
        goal_eq_7,
    }
}

#[test]
fn a_controllable_a_task_post_mentions_is_reached_through_the_tasks_in_either_order() {
    let l = locomotion();
    for goal in [l.pos_eq_goal, l.goal_eq_pos] {
        let plan = l
            .logic
            .plan(&l.facts, &[goal], &PlanOptions::default())
            .unwrap();
        assert_eq!(plan.steps, [Step::Task(l.init), Step::Task(l.move_)]);
        assert!(l.logic.replay(&l.facts, &plan.steps, &[goal]).is_ok());
    }
    let goal = l.logic.terms().find_symbol("goal").unwrap();
    assert!(
        l.logic
            .all_steps(&[l.goal_eq_7], &[])
            .iter()
            .all(|step| matches!(step, Step::Task(_))),
        "no assignment of `goal` is ever a step"
    );
    let assign = Step::Assign {
        var: goal,
        value: Value::Int(7),
    };
    let no_plan = l
        .logic
        .plan(&l.facts, &[l.goal_eq_7], &PlanOptions::default())
        .unwrap_err();
    assert_eq!(no_plan.reasons, [NoPlanReason::Exhausted]);
    // Asked explicitly, the assignment still applies: replay checks the semantics of a
    // step, the rule decides which steps a plan offers.
    assert!(l.logic.replay(&l.facts, &[assign], &[l.goal_eq_7]).is_ok());
}

#[test]
fn a_task_sets_a_value_only_when_its_post_gives_the_variable_one() {
    let l = locomotion();
    let symbol = |name| l.logic.terms().find_symbol(name).unwrap();
    assert!(
        !l.logic.task_sets_value_of(symbol("goal")),
        "`goal == pos` reads goal"
    );
    assert!(l.logic.task_sets_value_of(symbol("init")));
    assert!(
        !l.logic.task_sets_value_of(symbol("pos")),
        "`goal == pos` gives pos no value of its own"
    );
    let r = rover();
    let light = r.logic.terms().find_symbol("light").unwrap();
    let mode = r.logic.terms().find_symbol("mode").unwrap();
    assert!(
        r.logic.task_sets_value_of(light),
        "`switch` posts light == true"
    );
    assert!(!r.logic.task_sets_value_of(mode), "no task mentions mode");
    // Written the other way round, a post still sets the value.
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (empty, yes) = (t.var("isEmpty"), t.constant(true));
    let reversed = t.eq(yes, empty);
    logic.add_task("clear", &[], &[reversed]).unwrap();
    let empty = logic.terms().find_symbol("isEmpty").unwrap();
    assert!(logic.task_sets_value_of(empty));
}

#[test]
fn plans_chain_tasks_and_combine_with_assignments() {
    let r = rover();
    let goal = [r.pos[2], r.mode_fast];
    let plan = r
        .logic
        .plan(&r.facts, &goal, &PlanOptions::default())
        .unwrap();
    assert_eq!(plan.tasks(), r.steps);
    assert_eq!(plan.steps.len(), 3);
    assert!(r.logic.replay(&r.facts, &plan.steps, &goal).is_ok());
}

#[test]
fn bounds_and_exhaustion_are_reported() {
    let r = rover();
    let shallow = PlanOptions {
        max_depth: 1,
        ..PlanOptions::default()
    };
    let no_plan = r.logic.plan(&r.facts, &[r.pos[2]], &shallow).unwrap_err();
    assert_eq!(no_plan.reasons, [NoPlanReason::DepthBound { max_depth: 1 }]);
    assert_eq!(
        no_plan.budget_exhausted(),
        None,
        "a bound reached is an answer"
    );
    let stingy = PlanOptions {
        max_nodes: 1,
        ..PlanOptions::default()
    };
    let no_plan = r.logic.plan(&r.facts, &[r.pos[2]], &stingy).unwrap_err();
    assert_eq!(
        no_plan.reasons,
        [NoPlanReason::BudgetExhausted { nodes: 1 }]
    );
    // A budget that runs out proves nothing: it is never reported as "no plan".
    assert_eq!(no_plan.budget_exhausted(), Some(1));
    let text = no_plan.to_string();
    assert!(
        text.contains("the planner's budget of 1 node was exhausted"),
        "{text}"
    );
    assert!(!text.contains("no plan"), "{text}");
    let without_step1 = PlanOptions {
        excluded: vec![r.steps[1]],
        ..PlanOptions::default()
    };
    let no_plan = r
        .logic
        .plan(&r.facts, &[r.pos[2]], &without_step1)
        .unwrap_err();
    assert_eq!(no_plan.reasons, [NoPlanReason::Exhausted]);
    assert!(
        no_plan
            .to_string()
            .contains("every reachable state explored")
    );
}

#[test]
fn the_frame_rule_keeps_facts_over_untouched_variables() {
    let r = rover();
    let after = r
        .logic
        .apply_step(&r.facts, &Step::Task(r.steps[0]))
        .unwrap();
    let (sp, sm) = (
        r.logic.terms().find_symbol("pos").unwrap(),
        r.logic.terms().find_symbol("mode").unwrap(),
    );
    assert_eq!(
        after.value(sp),
        None,
        "the post replaces the value of `pos`"
    );
    assert_eq!(r.logic.holds(&after, r.pos[1]), Truth::True);
    assert_eq!(r.logic.holds(&after, r.pos[0]), Truth::False);
    assert_eq!(
        after.value(sm),
        Some(&Value::enumeration("mode", "slow")),
        "`mode` is kept"
    );
}

#[test]
fn steps_that_do_not_apply_say_why() {
    let r = rover();
    assert_eq!(
        r.logic.apply_step(&r.facts, &Step::Task(r.steps[1])).err(),
        Some(StepError::PreNotHolding(r.pos[1]))
    );
    let lit = r.logic.apply_step(&r.facts, &Step::Task(r.switch)).unwrap();
    assert_eq!(
        r.logic.apply_step(&lit, &Step::Task(r.switch)).err(),
        Some(StepError::AlreadyHolds)
    );
    let goal = [r.pos[2]];
    assert!(matches!(
        r.logic.replay(&r.facts, &[Step::Task(r.steps[1])], &goal),
        Err(ReplayError::Step { index: 0, .. })
    ));
    assert_eq!(
        r.logic
            .replay(&r.facts, &[Step::Task(r.steps[0])], &goal)
            .err(),
        Some(ReplayError::GoalNotReached {
            atoms: vec![r.pos[2]]
        })
    );
}

#[test]
fn inconsistent_facts_and_bad_tasks_are_refused() {
    let mut r = rover();
    let mut facts = r.facts.clone();
    facts.assert(r.pos[1], origin(9));
    let no_plan = r
        .logic
        .plan(&facts, &[r.pos[2]], &PlanOptions::default())
        .unwrap_err();
    assert!(
        matches!(&no_plan.reasons[..], [NoPlanReason::Inconsistent(c)] if c.origins() == [FactOrigin(1), FactOrigin(9)])
    );
    let hole = r.logic.terms_mut().hole("X");
    let yes = r.logic.terms_mut().constant(true);
    let with_hole = r.logic.terms_mut().eq(hole, yes);
    assert!(matches!(
        r.logic.add_task("bad", &[], &[with_hole]),
        Err(TaskError::LogicVariable { .. })
    ));
}

#[test]
fn large_fact_sets_reason_like_small_ones() {
    // Enough nodes that the closure switches from scans to hash indexes.
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let vars: Vec<TermId> = (0..60).map(|i| t.var(&format!("x{i}"))).collect();
    let mut facts = Facts::new();
    for pair in vars.windows(2) {
        let lt = t.lt(pair[0], pair[1]);
        facts.assert(lt, origin(1));
    }
    let zero = t.constant(0i64);
    let first_is_zero = t.eq(vars[0], zero);
    facts.assert(first_is_zero, origin(2));
    let last_positive = t.gt(vars[59], zero);
    let middle_up = t.lt(vars[20], vars[40]);
    let back = t.lt(vars[40], vars[20]);
    let f59 = t.app("f", &[vars[59]]);
    let f59_again = t.app("f", &[vars[59]]);
    let same = t.eq(f59, f59_again);
    assert_eq!(logic.holds(&facts, last_positive), Truth::True);
    assert_eq!(logic.holds(&facts, middle_up), Truth::True);
    assert_eq!(logic.holds(&facts, back), Truth::False);
    assert_eq!(logic.holds(&facts, same), Truth::True);
    assert!(logic.consistent(&facts, back).is_err());
}
