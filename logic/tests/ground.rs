//! Parametrised tasks (LANGUAGE.md §7.6): a goal matched against a template's post
//! binds its parameters, the pres are planned with that binding, and a step shows it.

use roar_logic::{
    Facts, Logic, PlanOptions, Provenance, Step, StepError, TaskError, TaskId, Value,
};

fn point(x: f64, y: f64) -> Value {
    Value::structure(
        "point",
        &[
            ("x", Value::Double(x)),
            ("y", Value::Double(y)),
            ("z", Value::Double(0.0)),
        ],
    )
}

fn coords(v: &Value) -> Option<(f64, f64)> {
    Some((v.find_field("x")?.number()?, v.find_field("y")?.number()?))
}

/// An arm: `goto(point p)` with pre `reachable(p)` (within 5 of the origin) and post
/// `distance(current, p) < tolerance`; `pick` needs the arm at `home`.
struct Arm {
    logic: Logic,
    goto: TaskId,
    pick: TaskId,
    /// `goto(p = arm::home)`, made for the pre of `pick`.
    goto_home: TaskId,
}

fn arm() -> Arm {
    let mut logic = Logic::new();
    logic.register_function("distance", |args| {
        let ((ax, ay), (bx, by)) = (coords(&args[0])?, coords(&args[1])?);
        Some(Value::Double(
            ((ax - bx).powi(2) + (ay - by).powi(2)).sqrt(),
        ))
    });
    logic.register_function("reachable", |args| {
        let (x, y) = coords(&args[0])?;
        Some(Value::Bool((x * x + y * y).sqrt() <= 5.0))
    });
    let t = logic.terms_mut();
    let (current, tolerance, home, holding) = (
        t.var("arm::current"),
        t.var("arm::tolerance"),
        t.var("arm::home"),
        t.var("arm::holding"),
    );
    let p = t.hole("p");
    let reachable = t.app("reachable", &[p]);
    let gap = t.app("distance", &[current, p]);
    let near = t.lt(gap, tolerance);
    let home_gap = t.app("distance", &[current, home]);
    let at_home = t.lt(home_gap, tolerance);
    let yes = t.constant(true);
    let held = t.eq(holding, yes);
    let goto = logic
        .add_template("goto", &["p"], &[reachable], &[near])
        .unwrap();
    let pick = logic.add_task("pick", &[at_home], &[held]).unwrap();
    // The first grounding matches the ordinary tasks' pres too.
    let made = logic.ground(&[]);
    assert_eq!(made.len(), 1, "the pre of `pick` binds `p = arm::home`");
    Arm {
        logic,
        goto,
        pick,
        goto_home: made[0],
    }
}

fn facts(logic: &mut Logic) -> Facts {
    let mut facts = Facts::new();
    let t = logic.terms_mut();
    let values = [
        ("arm::current", point(0.0, 0.0)),
        ("arm::tolerance", Value::Double(0.1)),
        ("arm::home", point(3.0, 4.0)),
        ("arm::holding", Value::Bool(false)),
    ];
    for (name, value) in values {
        let symbol = t.symbol(name);
        facts.set_value(symbol, value, Provenance::Query);
    }
    facts
}

/// `distance(arm::current, g) < arm::tolerance`, the goal shaped like the post.
fn near_goal(logic: &mut Logic, g: Value) -> Vec<roar_logic::TermId> {
    let t = logic.terms_mut();
    let (current, tolerance) = (t.var("arm::current"), t.var("arm::tolerance"));
    let g = t.constant(g);
    let gap = t.app("distance", &[current, g]);
    vec![t.lt(gap, tolerance)]
}

#[test]
fn a_goal_shaped_like_the_post_plans_the_task_with_its_binding() {
    let Arm {
        mut logic, goto, ..
    } = arm();
    let goal = near_goal(&mut logic, point(1.0, 2.0));
    let made = logic.ground(&goal);
    assert_eq!(made.len(), 1, "one instance, for `p = g`");
    let facts = facts(&mut logic);
    let plan = logic.plan(&facts, &goal, &PlanOptions::default()).unwrap();
    assert_eq!(plan.steps, vec![Step::Task(made[0])]);
    let instance = logic.task(made[0]).unwrap().instance.clone().unwrap();
    assert_eq!(instance.template, goto);
    assert_eq!(
        logic.describe_step(&plan.steps[0]),
        "goto(p = point { x: 1.0, y: 2.0, z: 0.0 })"
    );
    // The plan replays: the bound post holds after the step.
    logic.replay(&facts, &plan.steps, &goal).unwrap();
}

#[test]
fn the_pres_are_regressed_with_the_binding() {
    let Arm { mut logic, .. } = arm();
    // `reachable(point { x: 30.0, ... })` is false: the bound pre stops the task.
    let goal = near_goal(&mut logic, point(30.0, 0.0));
    assert_eq!(logic.ground(&goal).len(), 1);
    let facts = facts(&mut logic);
    let no = logic
        .plan(&facts, &goal, &PlanOptions::default())
        .unwrap_err();
    assert!(no.budget_exhausted().is_none(), "{no}");
}

#[test]
fn a_pre_of_another_task_binds_a_parameter_to_a_term_that_is_no_value() {
    let Arm {
        mut logic,
        pick,
        goto_home,
        ..
    } = arm();
    let t = logic.terms_mut();
    let (holding, yes) = (t.var("arm::holding"), t.constant(true));
    let goal = vec![t.eq(holding, yes)];
    assert!(logic.ground(&goal).is_empty(), "nothing new to bind");
    let facts = facts(&mut logic);
    let plan = logic.plan(&facts, &goal, &PlanOptions::default()).unwrap();
    assert_eq!(plan.steps, vec![Step::Task(goto_home), Step::Task(pick)]);
    let shown: Vec<String> = plan.steps.iter().map(|s| logic.describe_step(s)).collect();
    assert_eq!(shown, ["goto(p = arm::home)", "pick"]);
}

#[test]
fn a_mirrored_comparison_matches_and_a_weaker_goal_binds_nothing() {
    let Arm { mut logic, .. } = arm();
    let t = logic.terms_mut();
    let (current, tolerance) = (t.var("arm::current"), t.var("arm::tolerance"));
    let g = t.constant(point(1.0, 1.0));
    let gap = t.app("distance", &[current, g]);
    let mirrored = vec![t.gt(tolerance, gap)];
    let (two, elsewhere) = (t.constant(2.0), t.constant(point(2.0, 2.0)));
    let elsewhere = t.app("distance", &[current, elsewhere]);
    let weaker = vec![t.lt(elsewhere, two)];
    assert_eq!(logic.ground(&mirrored).len(), 1);
    let facts = facts(&mut logic);
    assert!(
        logic
            .plan(&facts, &mirrored, &PlanOptions::default())
            .is_ok()
    );
    // `< 2.0` is not the post's `< arm::tolerance`: nothing binds `p`, no plan.
    let before = logic.tasks().len();
    assert!(logic.ground(&weaker).is_empty());
    assert_eq!(logic.tasks().len(), before);
    assert!(
        logic
            .plan(&facts, &weaker, &PlanOptions::default())
            .is_err()
    );
}

#[test]
fn an_instance_is_made_once_and_a_template_is_never_a_step() {
    let Arm {
        mut logic, goto, ..
    } = arm();
    let goal = near_goal(&mut logic, point(1.0, 0.0));
    let first = logic.ground(&goal);
    assert_eq!(first.len(), 1);
    assert!(logic.ground(&goal).is_empty(), "already made");
    assert_eq!(logic.instances_of(goto)[1..], first);
    let facts = facts(&mut logic);
    assert!(matches!(
        logic.apply_step(&facts, &Step::Task(goto)),
        Err(StepError::Template(id)) if id == goto
    ));
    assert!(!logic.all_steps(&goal, &[]).contains(&Step::Task(goto)));
    // Excluding the instance (it failed) leaves no plan.
    let options = PlanOptions {
        excluded: first,
        ..PlanOptions::default()
    };
    assert!(logic.plan(&facts, &goal, &options).is_err());
}

#[test]
fn a_template_refuses_a_parameter_its_post_does_not_mention_and_foreign_holes() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (x, p, q) = (t.var("x"), t.hole("p"), t.hole("q"));
    let pre = t.eq(x, p);
    let post = t.eq(x, q);
    assert!(matches!(
        logic.add_template("t", &["p"], &[pre], &[post]),
        Err(TaskError::LogicVariable { .. })
    ));
    assert!(matches!(
        logic.add_template("t", &["p", "q"], &[pre], &[post]),
        Err(TaskError::UnboundParameter { ref param, .. }) if param == "p"
    ));
    assert!(
        logic
            .add_template("t", &["p", "q"], &[], &[pre, post])
            .is_ok()
    );
}

#[test]
fn a_literal_post_grounds_into_a_literal_task_planned_by_regression_never_an_assignment() {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (target, p) = (t.var("target"), t.hole("p"));
    let post = t.eq(target, p);
    logic.add_template("aim", &["p"], &[], &[post]).unwrap();
    // A template says how `target` changes: a controllable it posts is not assigned.
    let symbol = logic.terms_mut().symbol("target");
    logic.set_controllable(symbol);
    let t = logic.terms_mut();
    let (five, seven) = (t.constant(5i64), t.constant(7i64));
    // `!(target != 7)` asks 7 of `target` but is not shaped like the post.
    let differs = t.ne(target, seven);
    let unbound = vec![t.not(differs)];
    assert!(logic.ground(&unbound).is_empty());
    assert!(
        logic
            .plan(&Facts::new(), &unbound, &PlanOptions::default())
            .is_err(),
        "nothing binds `p`, and `target` is no input to assign"
    );
    let t = logic.terms_mut();
    let goal = vec![t.eq(five, target)];
    assert_eq!(
        logic.ground(&goal).len(),
        1,
        "`5 == target` mirrors `target == p`"
    );
    let mut facts = Facts::new();
    facts.set_value(symbol, Value::Int(0), Provenance::Query);
    let plan = logic.plan(&facts, &goal, &PlanOptions::default()).unwrap();
    assert_eq!(plan.search, roar_logic::Search::Regression);
    assert_eq!(logic.describe_step(&plan.steps[0]), "aim(p = 5)");
}
