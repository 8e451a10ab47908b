//! Parametrised tasks (LANGUAGE.md §7.6) from the user's side, on the paused clock: a
//! goal written with the generated handles, shaped like the post of `goto(bay
//! target)`, plans `goto(target = ...)`, the recipe drives to the bay it was given, a
//! task's pre reaches `goto` through a variable, and bound pres decide.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{Event, Value, VarRef};

use roar_codegen_cases::codegen_task_params as spec;
use spec::{Bay, functions, shuttle};

/// Distances along the aisles and levels; aisle 3 is closed.
struct Warehouse;
impl spec::Domain for Warehouse {
    fn gap(&self, a: Bay, b: Bay) -> i64 {
        (a.aisle - b.aisle).abs() + (a.level - b.level).abs()
    }
    fn open(&self, b: Bay) -> bool {
        b.aisle != 3
    }
}

/// Drives a second per unit of gap, then is at the bay; every bay driven to is logged.
#[derive(Clone, Default)]
struct Motor {
    driven: Arc<Mutex<Vec<Bay>>>,
}

impl spec::ShuttleActions for Motor {
    async fn drive(&self, ctx: spec::ShuttleContext, to: Bay) -> Result<bool, spec::ShuttleError> {
        self.driven.lock().expect("not poisoned").push(to);
        let from = ctx.at().map_err(|_| spec::ShuttleError::Blocked)?;
        let units = spec::Domain::gap(&Warehouse, from, to) as u64;
        tokio::time::sleep(Duration::from_secs(units)).await;
        ctx.set_at(to)
            .await
            .map_err(|_| spec::ShuttleError::Blocked)?;
        Ok(true)
    }
}

fn system(motor: &Motor) -> roar_runtime::System {
    spec::agents(spec::Implementations {
        domain: Warehouse,
        shuttle: motor.clone(),
    })
    .spawn()
    .expect("valid models")
}

fn planned(system: &roar_runtime::System) -> Vec<Vec<String>> {
    (system.recorder().records().into_iter())
        .filter_map(|r| match r.event {
            Event::Planned { steps, .. } => Some(steps),
            _ => None,
        })
        .collect()
}

#[tokio::test(start_paused = true)]
async fn a_goal_shaped_like_the_post_plans_and_runs_goto_with_its_binding() {
    let motor = Motor::default();
    let system = system(&motor);
    let bay = Bay { aisle: 4, level: 2 };
    let start = tokio::time::Instant::now();
    system
        .make(functions::gap(shuttle::at(), bay).eq(0))
        .await
        .expect("goto(target = bay { aisle: 4, level: 2 })");
    assert_eq!(
        planned(&system),
        [["goto(target = bay { aisle: 4, level: 2 })"]]
    );
    assert_eq!(
        *motor.driven.lock().unwrap(),
        [bay],
        "the recipe read its local"
    );
    assert_eq!(start.elapsed(), Duration::from_secs(6), "a gap of 6 units");
    assert_eq!(
        system.value(&VarRef::new("shuttle", "trips")).await,
        Some(Value::Int(1))
    );
    assert!(
        (system.recorder().timeline())
            .contains("planned: goto(target = bay { aisle: 4, level: 2 })"),
        "{}",
        system.recorder().timeline()
    );
}

#[tokio::test(start_paused = true)]
async fn a_pre_reaches_the_task_through_a_variable_bound_when_the_step_starts() {
    let motor = Motor::default();
    let system = system(&motor);
    system
        .make(eq(var("shuttle", "charged"), val(true)))
        .await
        .expect("goto(target = shuttle::charger), then charge");
    assert_eq!(
        planned(&system),
        [["goto(target = shuttle::charger)", "charge"]]
    );
    assert_eq!(
        *motor.driven.lock().unwrap(),
        [Bay { aisle: 2, level: 1 }],
        "the charger's bay, read when the step started"
    );
}

#[tokio::test(start_paused = true)]
async fn bound_pres_of_the_task_and_of_the_recipe_refuse_a_bay() {
    let motor = Motor::default();
    let system = system(&motor);
    // Aisle 3 is closed: the task's pre `open(target)` is false for it.
    let closed = system
        .make(functions::gap(shuttle::at(), Bay { aisle: 3, level: 0 }).eq(0))
        .await
        .expect_err("aisle 3 is closed");
    assert!(closed.to_string().contains("no plan"), "{closed}");
    // Level 5 is open, but the recipe's `Pre` (`target.level <= 3`) refuses it.
    let high = system
        .make(functions::gap(shuttle::at(), Bay { aisle: 1, level: 5 }).eq(0))
        .await
        .expect_err("no recipe reaches level 5");
    let text = high.to_string();
    assert!(text.contains("no recipe left for task goto"), "{text}");
    assert!(
        motor.driven.lock().unwrap().is_empty(),
        "the shuttle never moved"
    );
}
