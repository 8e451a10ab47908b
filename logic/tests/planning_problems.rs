//! Every planning problem of `logic/BENCHMARKS.md` ("The planning problems") returns
//! a shortest plan, for the published seed 42 and three others: Listing 1's 3DMap
//! queries give the table's plans (and "no plan" for the last), the synthetic `sparse`
//! and `dense` agents of 10, 100 and 1,000 tasks give valid 5-step plans, found by
//! regression within the default budget. The bench asserts the same before timing.

#[path = "../benches/problems/mod.rs"]
mod problems;

use problems::{Family, Lcg, map3d, synthetic};
use roar_logic::{NoPlanReason, PlanOptions, Search};

#[test]
fn listing_1_queries_give_the_table_s_plans() {
    let problem = map3d();
    for query in &problem.queries {
        let answer = problem
            .logic
            .plan(&query.facts, &query.goal, &PlanOptions::default());
        match (&query.plan, answer) {
            (Some(expected), Ok(plan)) => {
                assert_eq!(&plan.steps, expected, "{}", query.name);
                assert_eq!(plan.search, Search::Regression, "{}", query.name);
            }
            (None, Err(no_plan)) => {
                assert_eq!(no_plan.reasons, [NoPlanReason::Exhausted], "{}", query.name)
            }
            (expected, answer) => panic!("{}: expected {expected:?}, got {answer:?}", query.name),
        }
    }
}

#[test]
fn the_lcg_is_the_definition_s() {
    // From seed 42: s1 = 1250496027, s2 = 1116302264, s3 = 1000676753, s4 = 1668674806
    // (worked out apart from this code), each draw `(s >> 16) mod B`.
    let mut rng = Lcg::new(42);
    let draws: Vec<usize> = [100, 2, 7, 1 << 15].map(|b| rng.rand(b)).to_vec();
    assert_eq!(draws, [81, 1, 2, 25461]);
}

#[test]
fn synthetic_agents_give_five_step_plans_on_several_seeds() {
    for seed in [42, 1, 7, 2026] {
        for family in [Family::Sparse, Family::Dense] {
            for n in [10, 100, 1000] {
                let problem = synthetic(family, n, seed);
                assert_eq!(problem.logic.tasks().len(), n);
                let query = &problem.queries[0];
                let plan = problem
                    .logic
                    .plan(&query.facts, &query.goal, &PlanOptions::default())
                    .unwrap_or_else(|no| panic!("{} seed {seed}: {no}", query.name));
                assert_eq!(plan.steps.len(), 5, "{} seed {seed}", query.name);
                assert_eq!(plan.search, Search::Regression);
                problem
                    .logic
                    .replay(&query.facts, &plan.steps, &query.goal)
                    .unwrap_or_else(|e| panic!("{} seed {seed}: {e:?}", query.name));
            }
        }
    }
}

#[test]
fn no_synthetic_plan_is_shorter_than_five_steps() {
    // The forward search proves it on the small agents: depth 4 explored completely.
    for seed in [42, 1, 7] {
        for family in [Family::Sparse, Family::Dense] {
            let problem = synthetic(family, 10, seed);
            let query = &problem.queries[0];
            let shallow = PlanOptions {
                max_depth: 4,
                max_nodes: 1_000_000,
                ..PlanOptions::default()
            };
            for answer in [
                problem.logic.plan(&query.facts, &query.goal, &shallow),
                problem
                    .logic
                    .plan_forward_only(&query.facts, &query.goal, &shallow),
            ] {
                let no_plan = answer.expect_err("no plan within 4 steps");
                assert_eq!(no_plan.budget_exhausted(), None);
            }
        }
    }
}
