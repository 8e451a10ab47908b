//! Property tests of the planner: every plan replays, and on random small domains the
//! planner finds a plan exactly when a brute-force enumeration of step sequences does,
//! and no longer. Mixed domains (value, equality and order conditions) exercise both
//! searches; domains of literal tasks only (`v == c` pres and posts) are answered by
//! regression, checked against the brute force on small agents and against the
//! forward search on larger, branching ones. Domains where some tasks are parametrised
//! (a constant of the post a parameter) plan through their instances exactly as the
//! brute force over every grounded task.

use proptest::prelude::*;
use roar_logic::{
    FactOrigin, Facts, Logic, NoPlanReason, PlanOptions, Provenance, Search, Step, Symbol, TaskId,
    TermId, Truth, Value,
};

/// `var op constant` with a small alphabet, so that tasks interact often.
#[derive(Clone, Debug)]
struct AtomSpec {
    var: usize,
    op: u8,
    constant: i64,
}

#[derive(Clone, Debug)]
struct TaskSpec {
    pre: Vec<AtomSpec>,
    post: Vec<AtomSpec>,
}

#[derive(Clone, Debug)]
struct Domain {
    tasks: Vec<TaskSpec>,
    /// Initial value of each variable, `None`: unknown.
    values: Vec<Option<i64>>,
    controllable: Vec<bool>,
    excluded: Vec<bool>,
    goal: Vec<AtomSpec>,
}

const VARS: usize = 3;

/// Mostly `==`, so that posts enable pres and plans chain.
fn atom() -> impl Strategy<Value = AtomSpec> {
    let op =
        prop_oneof![4 => Just(0u8), 1 => Just(1u8), 1 => Just(2u8), 1 => Just(3u8), 1 => Just(4u8)];
    (0..VARS, op, 0i64..4).prop_map(|(var, op, constant)| AtomSpec { var, op, constant })
}

/// Half free-form tasks, half transitions `v == a |- v == b` (with maybe one more
/// condition each side), which chain into plans several steps long.
fn task() -> impl Strategy<Value = TaskSpec> {
    let free = (
        prop::collection::vec(atom(), 0..3),
        prop::collection::vec(atom(), 1..3),
    )
        .prop_map(|(pre, post)| TaskSpec { pre, post });
    let transition = (
        0..2usize,
        0i64..4,
        prop_oneof![3 => Just(1i64), 1 => 0i64..4],
        prop::option::weighted(0.3, atom()),
        prop::option::weighted(0.2, atom()),
    )
        .prop_map(|(var, from, step, extra_pre, extra_post)| {
            let to = (from + step) % 4;
            let mut pre = vec![AtomSpec {
                var,
                op: 0,
                constant: from,
            }];
            pre.extend(extra_pre);
            let mut post = vec![AtomSpec {
                var,
                op: 0,
                constant: to,
            }];
            post.extend(extra_post);
            TaskSpec { pre, post }
        });
    prop_oneof![1 => free, 3 => transition]
}

fn goal_atom() -> impl Strategy<Value = AtomSpec> {
    (0..2usize, prop_oneof![1 => 0i64..4, 2 => 2i64..4]).prop_map(|(var, constant)| AtomSpec {
        var,
        op: 0,
        constant,
    })
}

/// A chain `v0 == i |- v0 == i + 1` of `len` tasks, some with an extra condition: a
/// plan `len` steps long when nothing else interferes.
fn chain(len: usize) -> impl Strategy<Value = Vec<TaskSpec>> {
    prop::collection::vec(prop::option::weighted(0.3, atom()), len).prop_map(|extras| {
        extras
            .into_iter()
            .enumerate()
            .map(|(i, extra)| {
                let mut pre = vec![AtomSpec {
                    var: 0,
                    op: 0,
                    constant: i as i64,
                }];
                pre.extend(extra);
                let post = vec![AtomSpec {
                    var: 0,
                    op: 0,
                    constant: i as i64 + 1,
                }];
                TaskSpec { pre, post }
            })
            .collect()
    })
}

/// Up to `max_tasks` tasks: a chain of up to 4 and random tasks, shuffled.
fn domain(max_tasks: usize) -> impl Strategy<Value = Domain> {
    (0..=4usize.min(max_tasks))
        .prop_flat_map(move |len| {
            let tasks = (
                chain(len),
                prop::collection::vec(task(), 0..=max_tasks - len),
            )
                .prop_map(|(mut chain, random)| {
                    chain.extend(random);
                    chain
                })
                .prop_shuffle();
            let goal_of_chain = AtomSpec {
                var: 0,
                op: 0,
                constant: len as i64,
            };
            let goal = prop::collection::vec(prop_oneof![4 => goal_atom(), 1 => atom()], 0..2)
                .prop_map(move |mut goal| {
                    goal.insert(0, goal_of_chain.clone());
                    goal
                });
            let goal = prop_oneof![3 => goal, 1 => prop::collection::vec(atom(), 1..3)];
            (
                tasks,
                prop::collection::vec(
                    prop::option::weighted(0.85, prop_oneof![3 => Just(0i64), 1 => 0i64..4]),
                    VARS,
                ),
                prop::collection::vec(prop::bool::weighted(0.3), VARS),
                prop::collection::vec(prop::bool::weighted(0.1), max_tasks),
                goal,
            )
        })
        .prop_map(|(tasks, values, controllable, excluded, goal)| Domain {
            tasks,
            values,
            controllable,
            excluded,
            goal,
        })
}

struct Built {
    logic: Logic,
    facts: Facts,
    goal: Vec<TermId>,
    excluded: Vec<TaskId>,
    /// The variables LANGUAGE.md §5's rule lets a plan assign, read off the spec
    /// rather than asked of the engine: controllable, and no task's post mentions them.
    assignable: Vec<Symbol>,
}

/// The rule "assign a controllable only when no task says otherwise", as the spec
/// states it: a task says how a variable changes when its post mentions it.
fn assignable(domain: &Domain, var: usize) -> bool {
    domain.controllable[var]
        && !domain
            .tasks
            .iter()
            .any(|task| task.post.iter().any(|atom| atom.var == var))
}

/// Fails when `step` assigns a variable the rule does not let a plan assign.
fn check_assignment_rule(b: &Built, step: &Step) {
    if let Step::Assign { var, .. } = step {
        assert!(
            b.assignable.contains(var),
            "`{}` is assigned, but it is not controllable or a task's post mentions it",
            b.logic.terms().name(*var)
        );
    }
}

fn build_atom(logic: &mut Logic, spec: &AtomSpec) -> TermId {
    let t = logic.terms_mut();
    let var = t.var(&format!("v{}", spec.var));
    let constant = t.constant(spec.constant);
    match spec.op {
        0 => t.eq(var, constant),
        1 => t.ne(var, constant),
        2 => t.lt(var, constant),
        3 => t.le(var, constant),
        _ => t.gt(var, constant),
    }
}

fn build(domain: &Domain) -> Built {
    build_parametrised(domain, &[])
}

/// As [`build`], but task `i` with `parametrised[i]` whose first post atom is `v ==
/// c` is a template `v == x` for a parameter `x` (its other atoms as they are), so
/// that only matching the goal or a pre binds it (LANGUAGE.md §7.6). The goal is then
/// grounded; an excluded template has its instances excluded, as the runtime does.
fn build_parametrised(domain: &Domain, parametrised: &[bool]) -> Built {
    let mut logic = Logic::new();
    let mut excluded = Vec::new();
    for (i, spec) in domain.tasks.iter().enumerate() {
        let pre: Vec<TermId> = spec.pre.iter().map(|a| build_atom(&mut logic, a)).collect();
        let mut post: Vec<TermId> = spec
            .post
            .iter()
            .map(|a| build_atom(&mut logic, a))
            .collect();
        let template = parametrised.get(i).copied().unwrap_or(false) && spec.post[0].op == 0;
        let id = if template {
            let t = logic.terms_mut();
            let (var, x) = (t.var(&format!("v{}", spec.post[0].var)), t.hole("x"));
            post[0] = t.eq(var, x);
            logic.add_template(&format!("t{i}"), &["x"], &pre, &post)
        } else {
            logic.add_task(&format!("t{i}"), &pre, &post)
        };
        let id = id.expect("holes only as parameters");
        if domain.excluded.get(i).copied().unwrap_or(false) {
            excluded.push(id);
        }
    }
    let mut facts = Facts::new();
    for var in 0..domain.values.len() {
        let symbol = logic.terms_mut().symbol(&format!("v{var}"));
        if domain.controllable[var] {
            logic.set_controllable(symbol);
        }
        if let Some(value) = domain.values[var] {
            facts.set_value(
                symbol,
                Value::Int(value),
                Provenance::Asserted(FactOrigin(var as u64)),
            );
        }
    }
    let goal: Vec<TermId> = domain
        .goal
        .iter()
        .map(|a| build_atom(&mut logic, a))
        .collect();
    logic.ground(&goal);
    let templates = excluded.clone();
    for template in templates {
        excluded.extend(logic.instances_of(template));
    }
    let assignable = (0..domain.values.len())
        .filter(|&var| assignable(domain, var))
        .map(|var| logic.terms_mut().symbol(&format!("v{var}")))
        .collect();
    Built {
        logic,
        facts,
        goal,
        excluded,
        assignable,
    }
}

/// The length of a shortest valid sequence of at most `max_depth` steps, by plain
/// enumeration of every sequence (iterative deepening).
fn brute_force(b: &Built, max_depth: usize) -> Option<usize> {
    let steps = b.logic.all_steps(&b.goal, &b.excluded);
    for step in &steps {
        check_assignment_rule(b, step);
    }
    (0..=max_depth).find(|&depth| exists(b, &steps, &b.facts, depth))
}

fn exists(b: &Built, steps: &[Step], state: &Facts, depth: usize) -> bool {
    if depth == 0 {
        return b
            .goal
            .iter()
            .all(|&g| b.logic.holds(state, g) == Truth::True);
    }
    steps
        .iter()
        .any(|step| match b.logic.apply_step(state, step) {
            Ok(next) => exists(b, steps, &next, depth - 1),
            Err(_) => false,
        })
}

/// Replays a plan checking each pre with `holds` (not only through `replay`).
fn assert_valid(b: &Built, steps: &[Step]) {
    let mut state = b.facts.clone();
    for step in steps {
        check_assignment_rule(b, step);
        if let Step::Task(id) = step {
            assert!(!b.excluded.contains(id), "excluded task {id:?} used");
            let task = b.logic.task(*id).expect("a task of the logic");
            for &pre in &task.pre {
                assert_eq!(
                    b.logic.holds(&state, pre),
                    Truth::True,
                    "pre of {}",
                    task.name
                );
            }
        }
        state = b.logic.apply_step(&state, step).expect("applicable");
    }
    for &g in &b.goal {
        assert_eq!(b.logic.holds(&state, g), Truth::True, "goal after the plan");
    }
    assert!(b.logic.replay(&b.facts, steps, &b.goal).is_ok());
}

/// A literal `v == c` over `vars` variables of three values each.
fn literal(vars: usize) -> impl Strategy<Value = AtomSpec> {
    (0..vars, 0i64..3).prop_map(|(var, constant)| AtomSpec {
        var,
        op: 0,
        constant,
    })
}

/// An agent of literal tasks only, which branches: several tasks post each literal.
fn literal_domain(vars: usize, max_tasks: usize) -> impl Strategy<Value = Domain> {
    let task = (
        prop::collection::vec(literal(vars), 0..3),
        prop::collection::vec(literal(vars), 1..3),
    )
        .prop_map(|(pre, post)| TaskSpec { pre, post });
    (
        prop::collection::vec(task, 1..=max_tasks),
        prop::collection::vec(
            prop::option::weighted(0.9, prop_oneof![3 => Just(0i64), 1 => 0i64..3]),
            vars,
        ),
        prop::collection::vec(prop::bool::weighted(0.3), vars),
        prop::collection::vec(prop::bool::weighted(0.1), max_tasks),
        prop::collection::vec(literal(vars), 1..4),
    )
        .prop_map(|(tasks, values, controllable, excluded, goal)| Domain {
            tasks,
            values,
            controllable,
            excluded,
            goal,
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn planner_agrees_with_brute_force(domain in domain(8), depth in 0usize..=4) {
        let b = build(&domain);
        let options = PlanOptions { max_depth: depth, max_nodes: 1_000_000, excluded: b.excluded.clone() };
        let expected = brute_force(&b, depth);
        match b.logic.plan(&b.facts, &b.goal, &options) {
            Ok(plan) => {
                assert_valid(&b, &plan.steps);
                prop_assert_eq!(Some(plan.steps.len()), expected, "plan {:?}", plan.steps);
            }
            Err(no_plan) => {
                prop_assert_eq!(expected, None, "planner said {}", no_plan);
                let bounded = no_plan.reasons.iter().any(|r| matches!(r, NoPlanReason::BudgetExhausted { .. }));
                prop_assert!(!bounded, "node budget hit: {}", no_plan);
            }
        }
    }

    #[test]
    fn planner_agrees_with_brute_force_with_parametrised_tasks(
        domain in domain(8),
        parametrised in prop::collection::vec(any::<bool>(), 8),
        depth in 0usize..=4,
    ) {
        let b = build_parametrised(&domain, &parametrised);
        let options = PlanOptions { max_depth: depth, max_nodes: 1_000_000, excluded: b.excluded.clone() };
        let expected = brute_force(&b, depth);
        match b.logic.plan(&b.facts, &b.goal, &options) {
            Ok(plan) => {
                for step in &plan.steps {
                    if let Step::Task(id) = step {
                        prop_assert!(b.logic.task(*id).is_some_and(|t| t.params.is_empty()), "a template is no step");
                    }
                }
                assert_valid(&b, &plan.steps);
                prop_assert_eq!(Some(plan.steps.len()), expected, "plan {:?}", plan.steps);
            }
            Err(no_plan) => {
                prop_assert_eq!(expected, None, "planner said {}", no_plan);
                prop_assert_eq!(no_plan.budget_exhausted(), None);
            }
        }
    }

    #[test]
    fn every_plan_replays(domain in domain(16)) {
        let b = build(&domain);
        let options = PlanOptions { max_depth: 6, max_nodes: 50_000, excluded: b.excluded.clone() };
        if let Ok(plan) = b.logic.plan(&b.facts, &b.goal, &options) {
            assert_valid(&b, &plan.steps);
        }
    }

    #[test]
    fn regression_agrees_with_brute_force(domain in literal_domain(4, 7), depth in 0usize..=4) {
        let b = build(&domain);
        let options = PlanOptions { max_depth: depth, max_nodes: 1_000_000, excluded: b.excluded.clone() };
        let expected = brute_force(&b, depth);
        match b.logic.plan(&b.facts, &b.goal, &options) {
            Ok(plan) => {
                prop_assert_eq!(plan.search, Search::Regression);
                assert_valid(&b, &plan.steps);
                prop_assert_eq!(Some(plan.steps.len()), expected, "plan {:?}", plan.steps);
            }
            Err(no_plan) => {
                prop_assert_eq!(expected, None, "planner said {}", no_plan);
                prop_assert_eq!(no_plan.budget_exhausted(), None);
            }
        }
    }

    #[test]
    fn regression_agrees_with_the_forward_search_on_branching_agents(
        domain in literal_domain(5, 18),
        depth in 3usize..=6,
    ) {
        let b = build(&domain);
        let options = PlanOptions { max_depth: depth, max_nodes: 2_000_000, excluded: b.excluded.clone() };
        let regression = b.logic.plan(&b.facts, &b.goal, &options);
        let forward = b.logic.plan_forward_only(&b.facts, &b.goal, &options);
        match (regression, forward) {
            (Ok(plan), Ok(reference)) => {
                prop_assert_eq!(plan.search, Search::Regression);
                assert_valid(&b, &plan.steps);
                prop_assert_eq!(plan.steps.len(), reference.steps.len(), "plan {:?}, forward {:?}", plan.steps, reference.steps);
            }
            (Err(no_plan), Err(reference)) => {
                prop_assert_eq!(no_plan.budget_exhausted(), None, "{}", no_plan);
                prop_assert_eq!(reference.budget_exhausted(), None, "{}", reference);
            }
            (regression, forward) => {
                prop_assert!(false, "regression {:?}, forward {:?}", regression, forward);
            }
        }
    }
}
