//! The rules of a spec set at run time (LANGUAGE.md §6), from the user's side: the
//! generated models of `codegen/cases/rules` carry the rules that name each agent's
//! vocabulary, and the agents decide with them: the symmetry rule lets `grab` follow
//! `approach`, the inconsistency rule refuses locking an open arm and is named.

use roar_codegen_cases::codegen_rules as spec;
use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{FailureKind, Value, VarRef};

struct Line;

impl spec::Domain for Line {
    fn gap(&self, a: i64, b: i64) -> i64 {
        (a - b).abs()
    }
}

#[test]
fn each_model_carries_the_rules_that_name_its_vocabulary() {
    let agents = spec::agents(spec::Implementations { domain: Line });
    let rules: Vec<(&str, Vec<&str>)> = agents
        .models
        .iter()
        .map(|m| (&*m.name, m.rules.iter().map(|r| &*r.name).collect()))
        .collect();
    assert_eq!(
        rules,
        [
            ("arm", vec!["never_both", "symmetry", "rule 3"]),
            ("lamp", vec![])
        ]
    );
}

#[tokio::test(start_paused = true)]
async fn the_symmetry_rule_plans_grab_after_approach() {
    let system = spec::agents(spec::Implementations { domain: Line })
        .spawn()
        .expect("valid models");
    system
        .make(eq(var("arm", "holding"), val(true)))
        .await
        .unwrap_or_else(|err| panic!("approach then grab: {err}"));
    assert_eq!(
        system.value(&VarRef::new("arm", "current")).await,
        Some(Value::Int(5))
    );
}

#[tokio::test(start_paused = true)]
async fn the_inconsistency_rule_refuses_locking_an_open_arm() {
    let system = spec::agents(spec::Implementations { domain: Line })
        .spawn()
        .expect("valid models");
    let open = system
        .ensure(eq(var("arm", "open"), val(true)))
        .await
        .expect("the arm opens");
    let err = system
        .make(eq(var("arm", "locked"), val(true)))
        .await
        .expect_err("never_both forbids it");
    match &err.kind {
        FailureKind::Conflict { with, proof, .. } => {
            assert_eq!(*with, open.id());
            assert_eq!(
                proof,
                "rule `never_both` forbids arm::open == true, arm::locked == true together"
            );
        }
        other => panic!("expected a conflict, got {other}"),
    }
    open.release().await;
    let err = system
        .make(eq(var("arm", "locked"), val(true)))
        .await
        .expect_err("released, the arm is still open: locking it breaks the rule");
    assert!(
        err.to_string().ends_with(
            "unsatisfiable: set arm::locked true would break: rule `never_both` forbids \
             arm::open == true, arm::locked == true together"
        ),
        "{err}"
    );
    system
        .make(eq(var("arm", "open"), val(false)))
        .await
        .expect("the arm closes");
    system
        .make(eq(var("arm", "locked"), val(true)))
        .await
        .expect("closed, it locks");
}
