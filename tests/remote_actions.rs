//! Remote actions through generated code (issue 7): the arm of
//! `compiler/tests/codegen/cases/remote.roar`, compiled by the test-only crate
//! `codegen-cases`, runs once on its real actions and once on `Forwarded` actions whose
//! forwarder carries every call, as JSON, to the generated `dispatch` over the same real
//! actions. The two runs must be indistinguishable: same outcome, same failure trees,
//! same recipes, same calls. Then what the spec cannot express: a lost link, a wrong
//! answer, an undeclared error (each a contained `Panic` failure of the recipe, from
//! which a recipe that takes any failure recovers), and the calls `dispatch` refuses.

use std::future::Future;
use std::sync::{Arc, Mutex};

use remote::{ArmActions, ArmError, Grip, Point};
use roar_codegen_cases::codegen_remote as remote;
use roar_runtime::remote::{ActionCall, ActionFailure, ActionForwarder};
use roar_runtime::spec::SpecValue;
use roar_runtime::{Failure, FailureKind, System, Value, VarRef};

struct NoFunctions;

impl remote::Domain for NoFunctions {}

/// The arm's functional layer: blocked when asked to go fast far out, out of reach
/// beyond 100; it logs every call it runs.
#[derive(Default)]
struct Arm {
    log: Mutex<Vec<String>>,
}

impl Arm {
    fn logged(&self, call: String) {
        if let Ok(mut log) = self.log.lock() {
            log.push(call);
        }
    }

    fn calls(&self) -> Vec<String> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }
}

impl ArmActions for Arm {
    async fn reach(&self, p: Point, speed: f64) -> Result<Point, ArmError> {
        self.logged(format!("reach({}, {}, {speed})", p.x, p.y));
        if p.x.abs() > 100.0 {
            Err(ArmError::OutOfReach)
        } else if speed > 1.0 && p.x > 5.0 {
            Err(ArmError::Blocked)
        } else {
            Ok(p)
        }
    }

    async fn close(&self, force: i64) -> Result<Grip, ArmError> {
        self.logged(format!("close({force})"));
        if force > 0 {
            Ok(Grip::Closed)
        } else {
            Err(ArmError::Blocked)
        }
    }

    async fn home(&self) -> Result<bool, ArmError> {
        self.logged("home()".to_string());
        Ok(true)
    }
}

/// Carries each call to `dispatch` on the robot's arm through JSON, as a network would.
#[derive(Clone)]
struct Wire {
    robot: Arc<Arm>,
}

fn over_json<T: serde::Serialize + serde::de::DeserializeOwned>(x: &T) -> T {
    let text = serde_json::to_string(x).expect("serializes");
    serde_json::from_str(&text).expect("deserializes")
}

impl ActionForwarder for Wire {
    fn call(&self, call: ActionCall) -> impl Future<Output = Result<Value, ActionFailure>> + Send {
        let robot = Arc::clone(&self.robot);
        async move {
            let answer = remote::dispatch(&*robot, over_json(&call)).await;
            over_json(&answer)
        }
    }
}

/// A forwarder that gives every call the same answer, whatever the call.
#[derive(Clone)]
struct Answers(Result<Value, ActionFailure>);

impl ActionForwarder for Answers {
    fn call(&self, _: ActionCall) -> impl Future<Output = Result<Value, ActionFailure>> + Send {
        std::future::ready(self.0.clone())
    }
}

fn point(x: f64, y: f64) -> Value {
    Point { x, y }.to_value()
}

/// What a user can observe of a mission: its outcome and the arm's state and choices.
#[derive(Debug, PartialEq)]
struct Outcome {
    result: Result<(), Failure>,
    at: Option<Value>,
    hand: Option<Value>,
    tries: Option<Value>,
    recipes: Vec<(String, String)>,
}

/// Sets the arm's target, asks for `at == target`, then for a closed hand.
async fn mission(system: &System, target: Point) -> Outcome {
    system
        .make(remote::arm::target().eq(target))
        .await
        .expect("target is controllable");
    let mut result = system
        .make(remote::arm::at().eq(remote::arm::target()))
        .await;
    if result.is_ok() {
        result = system.make(remote::arm::hand().eq(Grip::Closed)).await;
    }
    Outcome {
        result,
        at: system.value(&VarRef::new("arm", "at")).await,
        hand: system.value(&VarRef::new("arm", "hand")).await,
        tries: system.value(&VarRef::new("arm", "tries")).await,
        recipes: system
            .recorder()
            .recipes_chosen()
            .into_iter()
            .map(|(_, task, recipe)| (task, recipe))
            .collect(),
    }
}

/// The mission on the real actions, then on forwarded ones: outcomes and robot calls.
async fn direct_and_forwarded(target: Point) -> [(Outcome, Vec<String>); 2] {
    let direct_arm = Arc::new(Arm::default());
    let direct = remote::agents(remote::Implementations {
        domain: NoFunctions,
        arm: ArcArm(Arc::clone(&direct_arm)),
    })
    .spawn()
    .expect("the generated model is valid");
    let direct = mission(&direct, target).await;

    let robot = Arc::new(Arm::default());
    let wire = Wire {
        robot: Arc::clone(&robot),
    };
    let forwarded = remote::agents(remote::Implementations {
        domain: NoFunctions,
        arm: remote::Forwarded(wire),
    })
    .spawn()
    .expect("the generated model is valid");
    let forwarded = mission(&forwarded, target).await;
    [(direct, direct_arm.calls()), (forwarded, robot.calls())]
}

/// The shared arm as the direct run's actions (so the test can read its log after).
struct ArcArm(Arc<Arm>);

impl ArmActions for ArcArm {
    fn reach(&self, p: Point, speed: f64) -> impl Future<Output = Result<Point, ArmError>> + Send {
        let arm = Arc::clone(&self.0);
        async move { arm.reach(p, speed).await }
    }
    fn close(&self, force: i64) -> impl Future<Output = Result<Grip, ArmError>> + Send {
        let arm = Arc::clone(&self.0);
        async move { arm.close(force).await }
    }
    fn home(&self) -> impl Future<Output = Result<bool, ArmError>> + Send {
        let arm = Arc::clone(&self.0);
        async move { arm.home().await }
    }
}

#[tokio::test(start_paused = true)]
async fn forwarded_actions_recover_from_a_spec_error_as_direct_calls_do() {
    let [(direct, direct_calls), (forwarded, robot_calls)] =
        direct_and_forwarded(Point { x: 7.0, y: 1.0 }).await;
    assert_eq!(direct.result, Ok(()), "slow reaches where fast is blocked");
    assert_eq!(direct.at, Some(point(7.0, 1.0)));
    assert_eq!(direct.hand, Some(Grip::Closed.to_value()));
    assert_eq!(direct.tries, Some(Value::Int(2)));
    assert_eq!(
        direct.recipes,
        [
            ("reach_target".to_string(), "fast".to_string()),
            ("reach_target".into(), "slow".into()),
            ("hold".into(), "grab".into()),
        ]
    );
    assert_eq!(
        direct_calls,
        ["reach(7, 1, 2)", "home()", "reach(7, 1, 0.5)", "close(3)"]
    );
    assert_eq!(forwarded, direct);
    assert_eq!(robot_calls, direct_calls, "every call ran on the robot");
}

#[tokio::test(start_paused = true)]
async fn a_spec_error_fails_a_forwarded_mission_with_the_same_failure_tree() {
    let [(direct, direct_calls), (forwarded, robot_calls)] =
        direct_and_forwarded(Point { x: 200.0, y: 0.0 }).await;
    let failure = direct.result.as_ref().expect_err("out of reach");
    assert!(failure.mentions_error("arm::Out_of_reach"), "{failure}");
    assert_eq!(
        direct_calls,
        ["reach(200, 0, 2)", "reach(200, 0, 0.1)"],
        "slow needs Blocked, careful takes any failure"
    );
    assert_eq!(forwarded, direct);
    assert_eq!(robot_calls, direct_calls);
}

/// The panic messages of a failure tree (the contained ends of forwarded actions).
fn panics(failure: &Failure) -> Vec<String> {
    failure
        .nodes()
        .into_iter()
        .filter_map(|n| match &n.kind {
            FailureKind::Panic { message } => Some(message.clone()),
            _ => None,
        })
        .collect()
}

async fn mission_answered(answer: Result<Value, ActionFailure>) -> Failure {
    let system = remote::agents(remote::Implementations {
        domain: NoFunctions,
        arm: remote::Forwarded(Answers(answer)),
    })
    .spawn()
    .expect("the generated model is valid");
    let outcome = mission(&system, Point { x: 1.0, y: 1.0 }).await;
    assert_eq!(outcome.at, Some(Point::default().to_value()), "not moved");
    outcome.result.expect_err("no recipe can reach the target")
}

#[tokio::test(start_paused = true)]
async fn a_lost_link_fails_the_recipe_with_a_contained_panic_naming_the_call() {
    let failure = mission_answered(Err(ActionFailure::Transport("link lost".into()))).await;
    let lost =
        "remote action `arm.reach` failed outside its spec: the call did not complete: link lost";
    assert_eq!(
        panics(&failure),
        [lost, lost],
        "fast, then careful: {failure}"
    );
}

/// Loses the first call, then carries the others to the robot.
#[derive(Clone)]
struct FlakyOnce {
    wire: Wire,
    lost: Arc<Mutex<bool>>,
}

impl ActionForwarder for FlakyOnce {
    fn call(&self, call: ActionCall) -> impl Future<Output = Result<Value, ActionFailure>> + Send {
        let first = self
            .lost
            .lock()
            .map(|mut lost| !std::mem::replace(&mut *lost, true))
            .unwrap_or(false);
        let wire = self.wire.clone();
        async move {
            if first {
                Err(ActionFailure::Transport("link lost".into()))
            } else {
                wire.call(call).await
            }
        }
    }
}

#[tokio::test(start_paused = true)]
async fn after_a_lost_call_the_agent_recovers_through_a_recipe_that_takes_any_failure() {
    let robot = Arc::new(Arm::default());
    let forwarder = FlakyOnce {
        wire: Wire {
            robot: Arc::clone(&robot),
        },
        lost: Arc::new(Mutex::new(false)),
    };
    let system = remote::agents(remote::Implementations {
        domain: NoFunctions,
        arm: remote::Forwarded(forwarder),
    })
    .spawn()
    .expect("the generated model is valid");
    let outcome = mission(&system, Point { x: 1.0, y: 1.0 }).await;
    assert_eq!(outcome.result, Ok(()));
    assert_eq!(outcome.at, Some(point(1.0, 1.0)));
    assert_eq!(
        outcome.recipes[..2],
        [
            ("reach_target".to_string(), "fast".to_string()),
            ("reach_target".into(), "careful".into()),
        ],
        "slow wants Blocked, which a lost link is not"
    );
    assert_eq!(robot.calls(), ["reach(1, 1, 0.1)", "close(3)"]);
}

#[tokio::test(start_paused = true)]
async fn an_answer_of_the_wrong_type_or_an_undeclared_error_is_a_bad_call() {
    let failure = mission_answered(Ok(Value::Bool(true))).await;
    let messages = panics(&failure);
    assert_eq!(messages.len(), 2, "fast, then careful: {failure}");
    for message in &messages {
        assert!(
            message.starts_with(
                "remote action `arm.reach` failed outside its spec: bad call: the answer true:"
            ),
            "{message}"
        );
    }

    let failure = mission_answered(Err(ActionFailure::Spec("Melted".into()))).await;
    let melted = "remote action `arm.reach` failed outside its spec: bad call: `Melted` is not an error of `arm`";
    assert_eq!(panics(&failure), [melted, melted]);
}

#[test]
fn error_names_round_trip_by_their_spec_names() {
    for (error, name) in [
        (ArmError::Blocked, "Blocked"),
        (ArmError::OutOfReach, "Out_of_reach"),
    ] {
        assert_eq!(error.name(), name);
        assert_eq!(ArmError::from_name(name), Some(error));
    }
    assert_eq!(
        ArmError::from_name("OutOfReach"),
        None,
        "the Rust name is not the spec's"
    );
    assert_eq!(ArmError::from_name("arm::Blocked"), None);
}

fn dispatched(agent: &str, action: &str, args: Vec<Value>) -> Result<Value, ActionFailure> {
    let arm = Arm::default();
    let call = ActionCall::new(agent, action, args);
    let runtime = tokio::runtime::Builder::new_current_thread()
        .build()
        .expect("a runtime");
    runtime.block_on(remote::dispatch(&arm, call))
}

#[test]
fn dispatch_answers_a_value_or_a_spec_error_by_name() {
    assert_eq!(
        dispatched("arm", "reach", vec![point(1.0, 2.0), Value::Double(0.5)]),
        Ok(point(1.0, 2.0))
    );
    assert_eq!(
        dispatched("arm", "reach", vec![point(1.0, 2.0), Value::Int(1)]),
        Ok(point(1.0, 2.0)),
        "an int is a double, as in the language"
    );
    assert_eq!(
        dispatched("arm", "close", vec![Value::Int(0)]),
        Err(ActionFailure::Spec("Blocked".into()))
    );
    assert_eq!(dispatched("arm", "home", vec![]), Ok(Value::Bool(true)));
}

#[test]
fn dispatch_refuses_what_no_action_of_the_spec_takes() {
    let bad = |what: &str| Err(ActionFailure::BadCall(what.to_string()));
    assert_eq!(
        dispatched("hand", "close", vec![Value::Int(1)]),
        bad("no agent `hand` with actions in this spec set")
    );
    assert_eq!(
        dispatched("arm", "fly", vec![]),
        bad("agent `arm` has no action `fly`")
    );
    assert_eq!(
        dispatched("arm", "close", vec![]),
        bad("`arm.close` takes 1 argument(s), 0 given")
    );
    assert_eq!(
        dispatched("arm", "home", vec![Value::Bool(true)]),
        bad("`arm.home` takes 0 argument(s), 1 given")
    );
    assert_eq!(
        dispatched("arm", "close", vec![Value::Double(1.5)]),
        bad("argument 1 of `arm.close`: type mismatch: expected int, found 1.5")
    );
    let wrong_struct = dispatched("arm", "reach", vec![Value::Int(3), Value::Double(1.0)]);
    assert!(
        matches!(&wrong_struct, Err(ActionFailure::BadCall(m)) if m.starts_with("argument 1 of `arm.reach`")),
        "{wrong_struct:?}"
    );
}
