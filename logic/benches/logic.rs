//! Benchmarks of the logic engine: the planning problems of `logic/BENCHMARKS.md` ("The
//! planning problems": Listing 1's 3DMap queries, the synthetic `sparse` and `dense`
//! agents of 10, 100 and 1,000 tasks, seed 42), the 3DMap accept-and-plan decision over
//! its real conditions, and issue 3's chain agents.
//!
//! Run: `cargo bench -p roar-logic --bench logic`. Figures: `logic/BENCHMARKS.md`.
//! Every query is asserted to return its shortest plan before it is timed.

mod problems;

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use problems::{Family, Problem, Query, accept_and_plan, chain, map3d, map3d_decision, synthetic};
use roar_logic::PlanOptions;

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
        for _ in 0..100 {
            f();
        }
        calls += 100;
    }
    let Some(cpu_end) = thread_cpu_seconds() else {
        return;
    };
    let wall = wall_start.elapsed().as_secs_f64();
    eprintln!(
        "{name}: {:.3} µs CPU per call, {:.3} µs wall ({calls} calls, {:.0}% of a core)",
        (cpu_end - cpu_start) * 1e6 / calls as f64,
        wall * 1e6 / calls as f64,
        100.0 * (cpu_end - cpu_start) / wall
    );
}

/// Fails unless the query returns its shortest plan (the table's plan when the
/// definition gives one, a replayable plan of the shortest length otherwise), or
/// "no plan" decided (not a budget run out) when none exists.
fn assert_shortest(problem: &Problem, query: &Query) {
    let answer = problem
        .logic
        .plan(&query.facts, &query.goal, &PlanOptions::default());
    match (query.shortest, answer) {
        (Some(length), Ok(plan)) => {
            assert_eq!(plan.steps.len(), length, "{}", query.name);
            if let Some(expected) = &query.plan {
                assert_eq!(&plan.steps, expected, "{}", query.name);
            }
            let replayed = problem.logic.replay(&query.facts, &plan.steps, &query.goal);
            assert!(replayed.is_ok(), "{}: {replayed:?}", query.name);
            eprintln!("{}: {length} steps, {} nodes", query.name, plan.nodes);
        }
        (None, Err(no_plan)) => {
            assert_eq!(no_plan.budget_exhausted(), None, "{}", query.name);
            eprintln!("{}: {no_plan}", query.name);
        }
        (expected, answer) => panic!("{}: expected {expected:?}, got {answer:?}", query.name),
    }
}

fn bench_problem(c: &mut Criterion, group_name: &str, problem: &Problem) {
    let mut group = c.benchmark_group(group_name);
    let options = PlanOptions::default();
    for query in &problem.queries {
        assert_shortest(problem, query);
        let id = query.name.rsplit('/').next().unwrap_or(&query.name);
        report_cpu_time(&format!("{group_name}/{id}"), || {
            black_box(problem.logic.plan(&query.facts, &query.goal, &options)).ok();
        });
        group.bench_with_input(BenchmarkId::from_parameter(id), query, |b, query| {
            b.iter(|| {
                black_box(
                    problem
                        .logic
                        .plan(black_box(&query.facts), &query.goal, &options),
                )
            })
        });
    }
    group.finish();
}

fn bench_planning_problems(c: &mut Criterion) {
    bench_problem(c, "planning/3dmap", &map3d());
    for family in [Family::Sparse, Family::Dense] {
        for n in [10, 100, 1000] {
            let problem = synthetic(family, n, 42);
            bench_problem(c, &format!("planning/{}", family.name()), &problem);
        }
    }
}

fn bench_map3d_decision(c: &mut Criterion) {
    let m = map3d_decision();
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

fn bench_chains(c: &mut Criterion) {
    for (group_name, detours) in [
        ("synthetic/reached_grows", true),
        ("synthetic/reached_fixed", false),
    ] {
        let mut group = c.benchmark_group(group_name);
        for n in [10, 100, 1000] {
            let s = chain(n, detours);
            let options = PlanOptions::default();
            let plan = s.logic.plan(&s.facts, &[s.goal], &options).expect("a plan");
            assert_eq!(plan.steps.len(), 5);
            eprintln!("{group_name} n={n}: {} nodes", plan.nodes);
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

criterion_group!(
    benches,
    bench_planning_problems,
    bench_map3d_decision,
    bench_chains
);
criterion_main!(benches);
