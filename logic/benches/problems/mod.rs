//! The planning problems of the logic engine's benchmarks, built exactly as
//! `logic/BENCHMARKS.md` ("The planning problems") defines them, so that any
//! implementation builds the same tasks: Listing 1's 3DMap over two booleans, and the
//! synthetic families `sparse` and `dense` drawn from a seeded LCG.
//!
//! Also the accept-and-plan decision of Listing 1's 3DMap over its real conditions
//! (a distance and a threshold), and the chain agents of issue 3.
//!
//! Shared by the bench (`benches/logic.rs`), the instruction counter
//! (`examples/plan_count.rs`) and the test that checks every problem on several seeds
//! (`tests/planning_problems.rs`), which include this file by path.

#![allow(dead_code)] // Each includer uses its own part.

use roar_logic::{
    FactOrigin, Facts, Logic, PlanOptions, Provenance, Step, TaskId, TermId, Truth, Value,
};

/// One planning query: initial facts, goal, and the length of its shortest plan
/// (`None`: no plan exists).
pub struct Query {
    pub name: String,
    pub facts: Facts,
    pub goal: Vec<TermId>,
    pub shortest: Option<usize>,
    /// The plan the definition gives, when it gives one (3DMap's table).
    pub plan: Option<Vec<Step>>,
}

/// An agent's logic and the queries asked of it.
pub struct Problem {
    pub logic: Logic,
    pub queries: Vec<Query>,
}

fn origin() -> Provenance {
    Provenance::Asserted(FactOrigin(0))
}

/// Listing 1's 3DMap over the booleans `isEmpty` and `near`, with the five queries of
/// the definition's table.
pub fn map3d() -> Problem {
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let (is_empty, near) = (t.var("isEmpty"), t.var("near"));
    let (yes, no) = (t.constant(true), t.constant(false));
    let empty = t.eq(is_empty, yes);
    let not_empty = t.eq(is_empty, no);
    let is_near = t.eq(near, yes);
    let not_near = t.eq(near, no);
    let clear = logic
        .add_task("clear", &[not_empty], &[empty])
        .expect("clear");
    let merge = logic
        .add_task("merge", &[not_empty], &[not_empty, is_near])
        .expect("merge");
    let panoramic = logic
        .add_task("panoramicView", &[empty], &[not_empty, is_near])
        .expect("panoramicView");
    let symbols = [
        logic.terms_mut().symbol("isEmpty"),
        logic.terms_mut().symbol("near"),
    ];
    let state = |empty: bool, near: bool| {
        let mut facts = Facts::new();
        facts.set_value(symbols[0], Value::Bool(empty), origin());
        facts.set_value(symbols[1], Value::Bool(near), origin());
        facts
    };
    let query = |name: &str, facts: Facts, goal: Vec<TermId>, plan: Option<Vec<TaskId>>| Query {
        name: name.to_owned(),
        facts,
        goal,
        shortest: plan.as_ref().map(Vec::len),
        plan: plan.map(|tasks| tasks.into_iter().map(Step::Task).collect()),
    };
    let queries = vec![
        query(
            "empty_to_near",
            state(true, false),
            vec![is_near],
            Some(vec![panoramic]),
        ),
        query(
            "nonempty_to_near",
            state(false, false),
            vec![is_near],
            Some(vec![merge]),
        ),
        query("clear", state(false, true), vec![empty], Some(vec![clear])),
        query(
            "two_steps",
            state(true, false),
            vec![empty, is_near],
            Some(vec![panoramic, clear]),
        ),
        query(
            "no_plan",
            state(true, true),
            vec![not_empty, not_near],
            None,
        ),
    ];
    Problem { logic, queries }
}

/// The definition's random numbers: `s' = (1103515245·s + 12345) mod 2^31`, and
/// `rand(B) = (s' >> 16) mod B`.
pub struct Lcg(u64);

impl Lcg {
    pub fn new(seed: u64) -> Lcg {
        Lcg(seed % (1 << 31))
    }

    pub fn rand(&mut self, bound: usize) -> usize {
        self.0 = (1_103_515_245 * self.0 + 12_345) % (1 << 31);
        ((self.0 >> 16) % bound as u64) as usize
    }
}

/// The two synthetic families.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// About two achievers per variable: `K = max(2, ceil(N/12))`.
    Sparse,
    /// Achievers grow like √N: `K = max(2, ceil(√N / 2))`.
    Dense,
}

impl Family {
    pub fn name(self) -> &'static str {
        match self {
            Family::Sparse => "sparse",
            Family::Dense => "dense",
        }
    }

    /// Variables per level.
    pub fn per_level(self, n: usize) -> usize {
        let k = match self {
            Family::Sparse => n.div_ceil(12),
            Family::Dense => ((n as f64).sqrt() / 2.0).ceil() as usize,
        };
        k.max(2)
    }
}

/// The synthetic agent of `n` tasks of `family` drawn from `seed`, with its one query
/// (`b5 == true` from the level-0 variables true, shortest plan 5 steps).
pub fn synthetic(family: Family, n: usize, seed: u64) -> Problem {
    let k = family.per_level(n);
    let v = 6 * k;
    let mut logic = Logic::new();
    let t = logic.terms_mut();
    let vars: Vec<TermId> = (0..v).map(|i| t.var(&format!("b{i}"))).collect();
    let (yes, no) = (t.constant(true), t.constant(false));
    let is_true: Vec<TermId> = vars.iter().map(|&b| t.eq(b, yes)).collect();
    let is_false: Vec<TermId> = vars.iter().map(|&b| t.eq(b, no)).collect();
    let literal = |i: usize, value: bool| if value { is_true[i] } else { is_false[i] };
    for k in 1..=5 {
        logic
            .add_task(&format!("t{k}"), &[is_true[k - 1]], &[is_true[k]])
            .expect("chain task");
    }
    let mut rng = Lcg::new(seed);
    for index in 6..=n {
        let p = rng.rand(v);
        let lp = p % 6;
        let le = (lp.saturating_sub(1) + rng.rand(2)).min(5);
        let mut e = le + 6 * rng.rand(k);
        if e == p {
            e = (e + 6) % v;
        }
        let mut pre = vec![is_true[e]];
        if rng.rand(2) == 1 {
            let q = rng.rand(v);
            if q != p && q != e {
                pre.push(literal(q, rng.rand(2) == 1));
            }
        }
        let mut post = vec![is_true[p]];
        if rng.rand(2) == 1 {
            let r = 6 * rng.rand(k) + 1 + rng.rand(5);
            if r != p {
                post.push(is_false[r]);
            }
        }
        logic
            .add_task(&format!("t{index}"), &pre, &post)
            .expect("random task");
    }
    let mut facts = Facts::new();
    for i in 0..v {
        let symbol = logic.terms_mut().symbol(&format!("b{i}"));
        facts.set_value(symbol, Value::Bool(i % 6 == 0), origin());
    }
    let query = Query {
        name: format!("{}/{n}", family.name()),
        facts,
        goal: vec![is_true[5]],
        shortest: Some(5),
        plan: None,
    };
    Problem {
        logic,
        queries: vec![query],
    }
}

fn distance(args: &[Value]) -> Option<Value> {
    let [a, b] = args else { return None };
    let mut sum = 0.0;
    for name in ["x", "y", "z"] {
        let d = a.find_field(name)?.number()? - b.find_field(name)?.number()?;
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

/// Listing 1's 3DMap over its real conditions: values, one active constraint, and the
/// constraint to accept, `distance(lastMerged, pos::current) < threshold`.
pub struct Map3dDecision {
    pub logic: Logic,
    pub values: Facts,
    pub constraints: Facts,
    pub near: TermId,
}

pub fn map3d_decision() -> Map3dDecision {
    let mut logic = Logic::new();
    logic.register_function("distance", distance);
    let t = logic.terms_mut();
    let is_empty = t.var("isEmpty");
    let (yes, no) = (t.constant(true), t.constant(false));
    let empty = t.eq(is_empty, yes);
    let not_empty = t.eq(is_empty, no);
    let (last, current) = (t.var("lastMerged"), t.var("pos::current"));
    let threshold = t.var("threshold");
    let d = t.app("distance", &[last, current]);
    let near = t.lt(d, threshold);
    let zero = t.constant(0.0);
    let positive = t.gt(threshold, zero);
    logic
        .add_task("clear", &[not_empty], &[empty])
        .expect("clear");
    logic
        .add_task("merge", &[not_empty], &[not_empty, near])
        .expect("merge");
    logic
        .add_task("panoramicView", &[empty], &[not_empty, near])
        .expect("panoramicView");
    let t = logic.terms_mut();
    let mut values = Facts::new();
    values.set_value(t.symbol("isEmpty"), Value::Bool(false), origin());
    values.set_value(t.symbol("lastMerged"), point(0.0, 0.0, 0.0), origin());
    values.set_value(t.symbol("pos::current"), point(10.0, 0.0, 0.0), origin());
    values.set_value(t.symbol("threshold"), Value::Double(0.5), origin());
    let mut constraints = Facts::new();
    constraints.assert(positive, Provenance::Asserted(FactOrigin(1)));
    Map3dDecision {
        logic,
        values,
        constraints,
        near,
    }
}

/// docs/DESIGN.md, §3.1 steps 1 to 3: holds now? consistent with the active
/// constraints? then plan (`[merge]`).
pub fn accept_and_plan(m: &Map3dDecision) -> Vec<Step> {
    let now = m.logic.knowledge(&m.values);
    if now.holds(m.near) == Truth::True {
        return Vec::new();
    }
    if m.logic.consistent(&m.constraints, m.near).is_err() {
        return Vec::new();
    }
    match now.plan(&[m.near], &PlanOptions::default()) {
        Ok(plan) => plan.steps,
        Err(_) => Vec::new(),
    }
}

/// Issue 3's synthetic agent of `n` tasks whose goal needs a plan of depth 5.
///
/// Five tasks form the chain `stage == k |- stage == k + 1` (k = 0..4). With
/// `detours`, half of the other tasks are detours that also change `stage` (so the
/// planner reaches them) but need a tool the agent does not have (`tool_i == true`,
/// false): the tasks reached grow with `n`. The other tasks change unrelated
/// variables (`aux_i`), which the planner must never look at.
pub struct Chain {
    pub logic: Logic,
    pub facts: Facts,
    pub goal: TermId,
}

pub fn chain(n: usize, detours: bool) -> Chain {
    let mut logic = Logic::new();
    let mut facts = Facts::new();
    let t = logic.terms_mut();
    let stage = t.var("stage");
    let stage_is: Vec<TermId> = (0..=5)
        .map(|k| {
            let k = t.constant(k as i64);
            t.eq(stage, k)
        })
        .collect();
    let stage_symbol = t.symbol("stage");
    facts.set_value(stage_symbol, Value::Int(0), origin());
    let yes = logic.terms_mut().constant(true);
    for k in 0..5 {
        let (pre, post) = (stage_is[k], stage_is[k + 1]);
        logic
            .add_task(&format!("step{k}"), &[pre], &[post])
            .expect("step");
    }
    for i in 0..n.saturating_sub(5) {
        let t = logic.terms_mut();
        if detours && i % 2 == 0 {
            let tool = t.var(&format!("tool_{i}"));
            let has_tool = t.eq(tool, yes);
            let k = i % 5;
            let target = stage_is[(k + 2).min(5)];
            facts.set_value(t.symbol(&format!("tool_{i}")), Value::Bool(false), origin());
            logic
                .add_task(&format!("detour{i}"), &[stage_is[k], has_tool], &[target])
                .expect("detour");
        } else {
            let aux = t.var(&format!("aux_{i}"));
            let (zero, one) = (t.constant(0i64), t.constant(1i64));
            let (pre, post) = (t.eq(aux, zero), t.eq(aux, one));
            facts.set_value(t.symbol(&format!("aux_{i}")), Value::Int(0), origin());
            logic
                .add_task(&format!("aux{i}"), &[pre], &[post])
                .expect("aux");
        }
    }
    Chain {
        logic,
        facts,
        goal: stage_is[5],
    }
}
