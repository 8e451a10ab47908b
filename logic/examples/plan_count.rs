//! Runs one benchmark case of `benches/logic.rs` a fixed number of times, to count its
//! instructions under callgrind on a machine too loaded for wall-clock figures:
//!
//! ```text
//! cargo build --release -p roar-logic --example plan_count
//! valgrind --tool=callgrind target/release/examples/plan_count dense/1000 20
//! ```
//!
//! Cases: `accept_and_plan`, `3dmap/<query>` (`empty_to_near`, `nonempty_to_near`,
//! `clear`, `two_steps`, `no_plan`), `sparse/<N>` and `dense/<N>` (seed 42). Prints
//! the answer once, then runs the query `count` times (default 1,000): the
//! instructions per query are the total over `count`, minus a run with `count` 0.

#[path = "../benches/problems/mod.rs"]
mod problems;

use std::hint::black_box;
use std::process::ExitCode;

use problems::{Family, accept_and_plan, map3d, map3d_decision, synthetic};
use roar_logic::PlanOptions;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(case) = args.next() else {
        eprintln!("usage: plan_count <case> [count]");
        return ExitCode::from(2);
    };
    let count: usize = match args.next().map(|n| n.parse()) {
        None => 1000,
        Some(Ok(n)) => n,
        Some(Err(_)) => {
            eprintln!("count: not a number");
            return ExitCode::from(2);
        }
    };
    if case == "accept_and_plan" {
        let m = map3d_decision();
        println!("{case}: {} steps", accept_and_plan(&m).len());
        for _ in 0..count {
            black_box(accept_and_plan(black_box(&m)));
        }
        return ExitCode::SUCCESS;
    }
    let problem = match case.split_once('/') {
        Some(("3dmap", _)) => map3d(),
        Some((family, n)) => {
            let family = match family {
                "sparse" => Family::Sparse,
                "dense" => Family::Dense,
                _ => {
                    eprintln!("unknown family `{family}`");
                    return ExitCode::from(2);
                }
            };
            let Ok(n) = n.parse() else {
                eprintln!("`{n}`: not a number of tasks");
                return ExitCode::from(2);
            };
            synthetic(family, n, 42)
        }
        None => {
            eprintln!("unknown case `{case}`");
            return ExitCode::from(2);
        }
    };
    let query = problem
        .queries
        .iter()
        .find(|q| case.starts_with("3dmap/") && case[6..] == q.name || q.name == case);
    let Some(query) = query else {
        eprintln!("unknown case `{case}`");
        return ExitCode::from(2);
    };
    let options = PlanOptions::default();
    match problem.logic.plan(&query.facts, &query.goal, &options) {
        Ok(plan) => println!("{case}: {} steps, {} nodes", plan.steps.len(), plan.nodes),
        Err(no_plan) => println!("{case}: {no_plan}"),
    }
    for _ in 0..count {
        black_box(
            problem
                .logic
                .plan(black_box(&query.facts), &query.goal, &options),
        )
        .ok();
    }
    ExitCode::SUCCESS
}
