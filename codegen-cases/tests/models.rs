//! Generated models of the test cases, built over small implementations and run: what a
//! user relies on, names, kinds, tasks and recipes as the spec declares them, compiled
//! conditions that agree with their terms, and a recipe body that calls the user's
//! action.

use std::sync::atomic::{AtomicUsize, Ordering};

use roar_runtime::{Value, VarKind, VarRef};

use roar_codegen_cases::golden_stereo_bench as stereo;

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
    async fn rotate(
        &self,
        _ctx: stereo::StereoContext,
        _towards: stereo::Orientation,
    ) -> Result<bool, stereo::StereoError> {
        self.rotations.fetch_add(1, Ordering::SeqCst);
        Ok(true)
    }

    async fn capture(
        &self,
        _ctx: stereo::StereoContext,
        gain: f64,
    ) -> Result<stereo::Image, stereo::StereoError> {
        Ok(stereo::Image::new(gain))
    }
}

#[test]
fn the_model_declares_the_spec_variables_tasks_and_recipes_in_order() {
    let agents = stereo::agents(stereo::Implementations {
        domain: Sunny,
        stereo: PanTilt::default(),
    });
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
    let agents = stereo::agents(stereo::Implementations {
        domain: Sunny,
        stereo: PanTilt::default(),
    });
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
    let system = stereo::agents(stereo::Implementations {
        domain: Sunny,
        stereo: PanTilt::default(),
    })
    .spawn()
    .expect("valid model");
    system
        .make(stereo::stereo::heading().eq(stereo::Orientation::Target))
        .await
        .expect("point_target through rotate_to_target");
    let heading = system.value(&VarRef::new("stereo", "heading")).await;
    assert!(
        matches!(&heading, Some(Value::Enum { variant, .. }) if &**variant == "target"),
        "{heading:?}"
    );
}

mod domain_types {
    use std::collections::BTreeMap;

    use roar_runtime::{Value, VarRef};

    use roar_codegen_cases::codegen_domain_types as spec;

    struct Flatland;

    impl spec::Domain for Flatland {
        fn distance(&self, a: spec::Point, b: spec::Point) -> spec::Dist {
            spec::Dist(((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt())
        }
        fn flat_enough(&self, ground: spec::Terrain, slope: spec::Meters) -> bool {
            ground == spec::Terrain::Flat && slope.0.0 < 1.0
        }
        fn brightness(&self, frame: &spec::Image) -> f64 {
            frame.get::<f64>().copied().unwrap_or(0.0)
        }
        fn scale(&self, v: f64) -> spec::Dist {
            spec::Dist(v * 10.0)
        }
    }

    fn initial(model: &roar_runtime::AgentModel, var: &str) -> String {
        let decl = model
            .variables
            .iter()
            .find(|v| &*v.name == var)
            .expect("declared");
        decl.initial.to_string()
    }

    #[test]
    fn initial_values_are_the_spec_constants_and_type_defaults() {
        let agents = spec::agents(spec::Implementations { domain: Flatland });
        let model = &agents.models[0];
        assert_eq!(&*model.name, "3DMap");
        assert_eq!(initial(model, "count"), "-3");
        assert_eq!(
            initial(model, "ratio"),
            "1.0",
            "an int literal where a double is expected"
        );
        assert_eq!(initial(model, "steep"), "true");
        assert_eq!(
            initial(model, "margin"),
            "20.0",
            "scale(4.0 / 2) through the user's domain"
        );
        assert_eq!(initial(model, "ground"), "terrain::flat");
        assert_eq!(initial(model, "note"), r#""a \"quoted\" note""#);
        assert_eq!(initial(model, "move"), "point { x: 0.0, y: 0.0 }");
        assert_eq!(initial(model, "last"), "<image>");
        model
            .validate()
            .expect("the runtime accepts the generated model");
    }

    /// What a client of a running system reads of the agent: the spec's declared
    /// types (a newtype, every enum value, an opaque type), its functions and errors,
    /// not only the shapes of the initial values.
    #[test]
    fn the_description_gives_the_specs_declarations() {
        use roar_runtime::description::{FunctionDescription, TypeDescription};
        let agents = spec::agents(spec::Implementations { domain: Flatland });
        let description = agents.models[0].description();
        let ty = |var: &str| {
            let v = description.variables.iter().find(|v| v.name == var);
            v.and_then(|v| v.ty.clone()).expect("typed")
        };
        assert_eq!(
            (ty("reach"), ty("climbed"), ty("last")),
            ("dist".into(), "meters".into(), "image".into())
        );
        assert!(description.types.contains(&TypeDescription::Enum {
            name: "terrain".into(),
            variants: vec!["flat".into(), "rough".into(), "self".into()],
        }));
        assert!(description.types.contains(&TypeDescription::Newtype {
            name: "meters".into(),
            base: "dist".into(),
        }));
        assert!(description.functions.contains(&FunctionDescription {
            name: "distance".into(),
            params: vec![("a".into(), "point".into()), ("b".into(), "point".into())],
            ret: "dist".into(),
        }));
    }

    fn point(x: f64, y: f64) -> Value {
        Value::structure("point", &[("x", x.into()), ("y", y.into())])
    }

    #[test]
    fn compiled_evaluators_agree_with_the_terms_through_the_users_functions() {
        let agents = spec::agents(spec::Implementations { domain: Flatland });
        let model = &agents.models[0];
        let conditions: Vec<_> = model
            .tasks
            .iter()
            .flat_map(|t| t.pre.iter().chain(&t.post))
            .chain(
                model
                    .recipes
                    .iter()
                    .flat_map(|r| r.pre.iter().chain(&r.post)),
            )
            .collect();
        assert_eq!(conditions.len(), 6);
        let var = |v: &str| VarRef::new("3DMap", v);
        let mut outcomes = Vec::new();
        for (x, ground, climbed) in [(0.0, "flat", 0.5), (3.0, "rough", 0.5), (30.0, "flat", 2.0)] {
            let mut scope = BTreeMap::new();
            scope.insert(var("move"), point(x, 0.0));
            let seg = Value::structure(
                "segment",
                &[
                    ("start", point(0.0, 0.0)),
                    ("end_", point(1.0, 1.0)),
                    ("label", Value::str("s")),
                ],
            );
            scope.insert(var("seg"), seg);
            scope.insert(var("reach"), Value::Double(2.5));
            scope.insert(var("margin"), Value::Double(20.0));
            scope.insert(var("ground"), Value::enumeration("terrain", ground));
            scope.insert(var("climbed"), Value::Double(climbed));
            for c in &conditions {
                let compiled = c.holds(&scope, &agents.domain);
                assert_eq!(
                    compiled,
                    c.term.holds(&scope, &agents.domain),
                    "{c:?} at x = {x}"
                );
                outcomes.push(compiled);
            }
        }
        assert!(
            outcomes.contains(&Ok(true)) && outcomes.contains(&Ok(false)),
            "{outcomes:?}"
        );
    }
}
