//! Generated models of the golden cases, built over small implementations and run.

use std::sync::atomic::{AtomicUsize, Ordering};

use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{Value, VarKind, VarRef};

use super::cases::golden_stereo_bench as stereo;

struct Sunny;

impl stereo::Domain for Sunny {
    fn brightness(&self, frame: &stereo::Image) -> f64 {
        frame.get::<f64>().copied().unwrap_or(1.0)
    }
}

#[derive(Default)]
struct PanTilt {
    rotations: AtomicUsize,
}

impl stereo::StereoActions for PanTilt {
    async fn rotate(&self, _towards: stereo::Orientation) -> Result<bool, stereo::StereoError> {
        self.rotations.fetch_add(1, Ordering::SeqCst);
        Ok(true)
    }

    async fn capture(&self, gain: f64) -> Result<stereo::Image, stereo::StereoError> {
        Ok(stereo::Image::new(gain))
    }
}

#[test]
fn the_model_declares_the_spec_variables_tasks_and_recipes_in_order() {
    let agents = stereo::agents(Sunny, PanTilt::default());
    let [model] = agents.models.as_slice() else {
        panic!("one agent")
    };
    assert_eq!(&*model.name, "stereo");
    let vars: Vec<(&str, VarKind)> = model.variables.iter().map(|v| (&*v.name, v.kind)).collect();
    assert_eq!(
        vars,
        [
            ("heading", VarKind::Controllable),
            ("exposed", VarKind::Readable),
            ("gain", VarKind::Readable),
            ("lastFrame", VarKind::Private),
            ("retries", VarKind::Private),
        ]
    );
    assert!(
        matches!(&model.variables[0].initial, Value::Enum { ty, variant } if &**ty == "orientation" && &**variant == "forward")
    );
    let tasks: Vec<&str> = model.tasks.iter().map(|t| &*t.name).collect();
    assert_eq!(tasks, ["point_forward", "point_target", "adjust_exposure"]);
    let recipes: Vec<(&str, Vec<&str>, i64)> = model
        .recipes
        .iter()
        .map(|r| (&*r.name, r.tasks.iter().map(|t| &**t).collect(), r.prefer))
        .collect();
    assert_eq!(
        recipes,
        [
            ("rotate_forward", vec!["point_forward"], 0),
            ("rotate_to_target", vec!["point_target"], 0),
            ("retry_rotation", vec!["point_target"], 1),
            ("lower_gain", vec!["adjust_exposure"], 0),
            ("give_up_exposure", vec!["adjust_exposure"], 0),
        ]
    );
    assert!(model.recipes[1].end.is_some() && model.recipes[0].end.is_none());
    model
        .validate()
        .expect("the runtime accepts the generated model");
}

#[test]
fn compiled_evaluators_agree_with_the_terms() {
    let agents = stereo::agents(Sunny, PanTilt::default());
    let model = &agents.models[0];
    let mut scope = std::collections::BTreeMap::new();
    scope.insert(
        VarRef::new("stereo", "heading"),
        Value::enumeration("orientation", "target"),
    );
    scope.insert(VarRef::new("stereo", "exposed"), Value::Bool(false));
    scope.insert(VarRef::new("stereo", "retries"), Value::Int(2));
    for decl in &model.tasks {
        for c in decl.pre.iter().chain(&decl.post) {
            assert!(c.eval.is_some(), "every condition is compiled");
            assert_eq!(
                c.holds(&scope, &agents.domain),
                c.term.holds(&scope, &agents.domain),
                "{c:?}"
            );
        }
    }
    // `retries < 3` on a missing variable: both say it is not known.
    scope.clear();
    let retry = &model.recipes[2];
    for c in &retry.pre {
        assert_eq!(
            c.holds(&scope, &agents.domain).is_err(),
            c.term.holds(&scope, &agents.domain).is_err(),
            "{c:?}"
        );
    }
}

#[tokio::test(start_paused = true)]
async fn a_recipe_body_calls_the_users_action_and_sets_the_variable() {
    let system = stereo::agents(Sunny, PanTilt::default())
        .spawn()
        .expect("valid model");
    system
        .make(eq(
            var("stereo", "heading"),
            val(Value::enumeration("orientation", "target")),
        ))
        .await
        .expect("point_target through rotate_to_target");
    let heading = system.value(&VarRef::new("stereo", "heading")).await;
    assert!(
        matches!(&heading, Some(Value::Enum { variant, .. }) if &**variant == "target"),
        "{heading:?}"
    );
}
