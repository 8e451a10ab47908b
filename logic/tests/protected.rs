//! Plans that keep protected atoms true (`Logic::plan_protecting`): the constraints an
//! agent holds for others. A plan none of whose states makes one false is chosen over
//! a shorter one that would; with none, there is no plan. Regression (the literal
//! fragment) and the forward search give the same answers.

use roar_logic::{Facts, Logic, PlanOptions, Provenance, Search, Step, Symbol, TaskId, TermId};

/// `a`, `b`, `c` (ints) and the controllable `m`; tasks by name.
struct Agent {
    logic: Logic,
    vars: [Symbol; 4],
}

impl Agent {
    fn new() -> Agent {
        let mut logic = Logic::new();
        let t = logic.terms_mut();
        let vars = ["a", "b", "c", "m"].map(|n| t.symbol(n));
        logic.set_controllable(vars[3]);
        Agent { logic, vars }
    }

    /// `name == value`.
    fn is(&mut self, name: &str, value: i64) -> TermId {
        let t = self.logic.terms_mut();
        let (v, c) = (t.var(name), t.constant(value));
        t.eq(v, c)
    }

    fn task(&mut self, name: &str, pre: &[(&str, i64)], post: &[(&str, i64)]) -> TaskId {
        let pre: Vec<TermId> = pre.iter().map(|(n, v)| self.is(n, *v)).collect();
        let post: Vec<TermId> = post.iter().map(|(n, v)| self.is(n, *v)).collect();
        self.logic.add_task(name, &pre, &post).expect("a task")
    }

    /// a = 1, b = 0, c = 0, m = 1.
    fn facts(&self) -> Facts {
        let mut facts = Facts::new();
        for (var, value) in self.vars.iter().zip([1i64, 0, 0, 1]) {
            facts.set_value(*var, value.into(), Provenance::Query);
        }
        facts
    }
}

/// `b == 1` by `short` (which also sets `a = 2`) or by `prepare` then `finish`.
fn two_ways() -> (Agent, [TaskId; 3]) {
    let mut agent = Agent::new();
    let short = agent.task("short", &[], &[("b", 1), ("a", 2)]);
    let prepare = agent.task("prepare", &[], &[("c", 1)]);
    let finish = agent.task("finish", &[("c", 1)], &[("b", 1)]);
    (agent, [short, prepare, finish])
}

#[test]
fn a_longer_plan_is_chosen_over_one_that_breaks_a_protected_literal() {
    let (mut agent, [short, prepare, finish]) = two_ways();
    let facts = agent.facts();
    let goal = [agent.is("b", 1)];
    let a_is_1 = agent.is("a", 1);
    let options = PlanOptions::default();
    let free = agent.logic.plan(&facts, &goal, &options).expect("a plan");
    assert_eq!(free.steps, [Step::Task(short)]);
    let kept = agent
        .logic
        .plan_protecting(&facts, &goal, &[a_is_1], &options)
        .expect("the longer plan");
    assert_eq!(kept.steps, [Step::Task(prepare), Step::Task(finish)]);
    assert_eq!(kept.search, Search::Regression);
    // The forward search, every state checked, agrees.
    let forward = agent
        .logic
        .plan_forward_protecting(&facts, &goal, &[a_is_1], &options)
        .expect("the longer plan");
    assert_eq!(forward.steps, kept.steps);
    // A protection that does not hold now keeps nothing: the short plan again.
    let a_is_5 = agent.is("a", 5);
    let plan = agent
        .logic
        .plan_protecting(&facts, &goal, &[a_is_5], &options)
        .expect("a plan");
    assert_eq!(plan.steps, [Step::Task(short)]);
}

#[test]
fn with_every_plan_breaking_a_protected_literal_there_is_none() {
    let (mut agent, [_, _, finish]) = two_ways();
    let facts = agent.facts();
    let goal = [agent.is("b", 1)];
    let (a_is_1, c_is_0) = (agent.is("a", 1), agent.is("c", 0));
    let options = PlanOptions::default();
    let protected = [a_is_1, c_is_0];
    let err = agent
        .logic
        .plan_protecting(&facts, &goal, &protected, &options)
        .expect_err("short breaks a == 1, prepare breaks c == 0");
    assert_eq!(err.budget_exhausted(), None, "{err}");
    let forward = agent
        .logic
        .plan_forward_protecting(&facts, &goal, &protected, &options);
    assert!(forward.is_err(), "{forward:?}");
    // Without `c == 0` kept, the longer plan is there again.
    let plan = agent
        .logic
        .plan_protecting(&facts, &goal, &[a_is_1], &options)
        .expect("a plan");
    assert_eq!(plan.steps.last(), Some(&Step::Task(finish)));
}

#[test]
fn an_atom_that_is_not_a_literal_is_kept_by_the_forward_search() {
    let (mut agent, [_, prepare, finish]) = two_ways();
    let facts = agent.facts();
    let goal = [agent.is("b", 1)];
    let a_below_2 = {
        let t = agent.logic.terms_mut();
        let (a, two) = (t.var("a"), t.constant(2i64));
        t.lt(a, two)
    };
    let options = PlanOptions::default();
    let plan = agent
        .logic
        .plan_protecting(&facts, &goal, &[a_below_2], &options)
        .expect("the longer plan");
    assert_eq!(plan.steps, [Step::Task(prepare), Step::Task(finish)]);
    assert_eq!(plan.search, Search::Forward);
}

#[test]
fn a_protected_controllable_is_not_assigned_away() {
    let mut agent = Agent::new();
    // `b == 1` needs `m == 2`, and only an assignment gives it.
    let use_m = agent.task("use_m", &[("m", 2)], &[("b", 1)]);
    let facts = agent.facts();
    let goal = [agent.is("b", 1)];
    let m_is_1 = agent.is("m", 1);
    let options = PlanOptions::default();
    let free = agent.logic.plan(&facts, &goal, &options).expect("a plan");
    assert_eq!(free.steps.last(), Some(&Step::Task(use_m)));
    assert!(matches!(free.steps[0], Step::Assign { .. }), "{free:?}");
    let kept = agent
        .logic
        .plan_protecting(&facts, &goal, &[m_is_1], &options);
    assert!(kept.is_err(), "m == 1 is kept: {kept:?}");
}
