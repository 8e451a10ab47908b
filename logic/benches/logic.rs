//! Benchmarks of the logic engine (issue 3): the 3DMap accept-and-plan decision, and
//! planning on synthetic agents of 10, 100 and 1,000 tasks with plans of depth 5.
//!
//! Run: `cargo bench -p roar-logic --bench logic`. Figures: `logic/BENCHMARKS.md`.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use roar_logic::{FactOrigin, Facts, Logic, PlanOptions, Provenance, Step, TermId, Truth, Value};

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

/// Listing 1's 3DMap: values, one active constraint, and the constraint to accept.
struct Map3D {
    logic: Logic,
    values: Facts,
    constraints: Facts,
    near: TermId,
}

fn map3d() -> Map3D {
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
    let origin = Provenance::Asserted(FactOrigin(0));
    let t = logic.terms_mut();
    let mut values = Facts::new();
    values.set_value(t.symbol("isEmpty"), Value::Bool(false), origin);
    values.set_value(t.symbol("lastMerged"), point(0.0, 0.0, 0.0), origin);
    values.set_value(t.symbol("pos::current"), point(10.0, 0.0, 0.0), origin);
    values.set_value(t.symbol("threshold"), Value::Double(0.5), origin);
    let mut constraints = Facts::new();
    constraints.assert(positive, Provenance::Asserted(FactOrigin(1)));
    Map3D {
        logic,
        values,
        constraints,
        near,
    }
}

/// docs/DESIGN.md, §3.1 steps 1 to 3: holds now? consistent with the active constraints?
/// then plan.
fn accept_and_plan(m: &Map3D) -> Vec<Step> {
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

/// A synthetic agent of `n` tasks whose goal needs a plan of depth 5.
///
/// Five tasks form the chain `stage == k |- stage == k + 1` (k = 0..4). With
/// `detours`, half of the other tasks are detours that also change `stage` (so the
/// planner reaches them) but need a tool the agent does not have (`tool_i == true`,
/// false): the tasks reached grow with `n`. The other tasks change unrelated
/// variables (`aux_i`), which the planner must never look at.
pub struct Synthetic {
    pub logic: Logic,
    pub facts: Facts,
    pub goal: TermId,
}

pub fn synthetic(n: usize, detours: bool) -> Synthetic {
    let mut logic = Logic::new();
    let mut facts = Facts::new();
    let origin = Provenance::Asserted(FactOrigin(0));
    let t = logic.terms_mut();
    let stage = t.var("stage");
    let stage_is: Vec<TermId> = (0..=5)
        .map(|k| {
            let k = t.constant(k as i64);
            t.eq(stage, k)
        })
        .collect();
    let stage_symbol = t.symbol("stage");
    facts.set_value(stage_symbol, Value::Int(0), origin);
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
            facts.set_value(t.symbol(&format!("tool_{i}")), Value::Bool(false), origin);
            logic
                .add_task(&format!("detour{i}"), &[stage_is[k], has_tool], &[target])
                .expect("detour");
        } else {
            let aux = t.var(&format!("aux_{i}"));
            let (zero, one) = (t.constant(0i64), t.constant(1i64));
            let (pre, post) = (t.eq(aux, zero), t.eq(aux, one));
            facts.set_value(t.symbol(&format!("aux_{i}")), Value::Int(0), origin);
            logic
                .add_task(&format!("aux{i}"), &[pre], &[post])
                .expect("aux");
        }
    }
    Synthetic {
        logic,
        facts,
        goal: stage_is[5],
    }
}

/// CPU time (user + system) of this thread in seconds, from `/proc` (clock ticks of
/// 10 ms): on a machine shared with builds, wall-clock medians include the time the
/// benchmark waits for a core, and this says how much of it was work.
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Runs `f` for about two seconds and prints the CPU time per call, unless the
/// command line filters the benchmarks and `name` does not match.
fn report_cpu_time(name: &str, mut f: impl FnMut()) {
    let filter = std::env::args().skip(1).find(|arg| !arg.starts_with('-'));
    if filter.is_some_and(|filter| !name.contains(&filter)) {
        return;
    }
    let (Some(cpu_start), wall_start) = (thread_cpu_seconds(), std::time::Instant::now()) else {
        return;
    };
    let mut calls = 0u64;
    while wall_start.elapsed().as_secs_f64() < 2.0 {
        for _ in 0..1000 {
            f();
        }
        calls += 1000;
    }
    let Some(cpu_end) = thread_cpu_seconds() else {
        return;
    };
    let wall = wall_start.elapsed().as_secs_f64();
    eprintln!(
        "{name}: {:.2} µs CPU per call, {:.2} µs wall ({calls} calls, {:.0}% of a core)",
        (cpu_end - cpu_start) * 1e6 / calls as f64,
        wall * 1e6 / calls as f64,
        100.0 * (cpu_end - cpu_start) / wall
    );
}

fn bench_map3d(c: &mut Criterion) {
    let m = map3d();
    assert_eq!(accept_and_plan(&m).len(), 1, "merge");
    report_cpu_time("3dmap/accept_and_plan", || {
        black_box(accept_and_plan(black_box(&m)));
    });
    c.bench_function("3dmap/accept_and_plan", |b| {
        b.iter(|| black_box(accept_and_plan(black_box(&m))))
    });
    c.bench_function("3dmap/holds", |b| {
        b.iter(|| black_box(m.logic.holds(&m.values, m.near)))
    });
}

fn bench_synthetic(c: &mut Criterion) {
    for (group_name, detours) in [
        ("synthetic/reached_grows", true),
        ("synthetic/reached_fixed", false),
    ] {
        let mut group = c.benchmark_group(group_name);
        for n in [10, 100, 1000] {
            let s = synthetic(n, detours);
            let options = PlanOptions::default();
            let plan = s.logic.plan(&s.facts, &[s.goal], &options).expect("a plan");
            assert_eq!(plan.steps.len(), 5);
            let reached = s.logic.reached_steps(&s.facts, &[s.goal], &[]).len();
            eprintln!(
                "{group_name} n={n}: {reached} tasks reached, {} nodes",
                plan.nodes
            );
            report_cpu_time(&format!("{group_name}/{n}"), || {
                black_box(s.logic.plan(&s.facts, &[s.goal], &options).is_ok());
            });
            group.bench_with_input(BenchmarkId::from_parameter(n), &s, |b, s| {
                b.iter(|| black_box(s.logic.plan(&s.facts, &[s.goal], &options)))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench_map3d, bench_synthetic);
criterion_main!(benches);
