//! Struct literals (LANGUAGE.md §8.2) from the user's side: a crane's recipe builds
//! legs from fields, locals and constants and hands them to its action; a dispatcher
//! asks for a point built from its own variable, which travels as a snapshot and is
//! planned on by the crane.

use std::sync::Mutex;

use roar_runtime::expr::build::{eq, val, var};
use roar_runtime::{Value, VarRef};

use roar_codegen_cases::codegen_struct_literals as spec;
use spec::{Leg, Point};

struct Euclid;

impl spec::Domain for Euclid {
    fn distance(&self, a: Point, b: Point) -> f64 {
        ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt()
    }
}

/// Travels each leg at once, and remembers them.
#[derive(Default)]
struct Hoist {
    legs: Mutex<Vec<Leg>>,
}

impl spec::CraneActions for &'static Hoist {
    async fn travel(&self, l: Leg) -> Result<Point, spec::CraneError> {
        let to = l.to;
        self.legs.lock().expect("not poisoned").push(l);
        Ok(to)
    }
}

fn point(x: f64, y: f64, z: f64) -> Point {
    Point { x, y, z }
}

#[tokio::test(start_paused = true)]
async fn literals_build_the_values_recipes_send_and_actions_receive() {
    let hoist: &'static Hoist = Box::leak(Box::default());
    let system = spec::agents(spec::Implementations {
        domain: Euclid,
        crane: hoist,
    })
    .spawn()
    .expect("valid models");
    system
        .make(eq(var("dispatcher", "delivered"), val(true)))
        .await
        .expect("the dispatcher delivers through the crane");
    // `crane::target == point { x = bay, y = 2.0 * bay, z = 0.0 }` with bay = 3.
    let target = system.value(&VarRef::new("crane", "target")).await;
    assert_eq!(
        target.map(|v| v.to_string()),
        Some("point { x: 3.0, y: 6.0, z: 0.0 }".to_string())
    );
    let legs = hoist.legs.lock().expect("not poisoned").clone();
    let expected = [
        (point(0.0, 0.0, 5.0), point(0.0, 0.0, 10.0), 0.5),
        (point(0.0, 0.0, 10.0), point(3.0, 6.0, 10.0), 1.0),
        (point(3.0, 6.0, 10.0), point(3.0, 6.0, 0.0), 0.2),
    ];
    let got: Vec<(Point, Point, f64)> = legs.into_iter().map(|l| (l.from, l.to, l.speed)).collect();
    assert_eq!(got, expected);
    let hook = system.value(&VarRef::new("crane", "hook")).await;
    assert_eq!(
        hook,
        Some(Value::structure(
            "point",
            &[("x", 3.0.into()), ("y", 6.0.into()), ("z", 0.0.into())]
        ))
    );
}

#[test]
fn initial_values_may_be_literals_in_any_field_order() {
    let agents = spec::agents(spec::Implementations {
        domain: Euclid,
        crane: Box::leak(Box::<Hoist>::default()) as &'static Hoist,
    });
    let crane = &agents.models[0];
    let initial = |name: &str| {
        crane
            .variables
            .iter()
            .find(|v| &*v.name == name)
            .map(|v| v.initial.to_string())
    };
    assert_eq!(
        initial("hook").as_deref(),
        Some("point { x: 0.0, y: 0.0, z: 5.0 }")
    );
    assert_eq!(
        initial("last").as_deref(),
        Some(
            "leg { from: point { x: 0.0, y: 0.0, z: 0.0 }, to: point { x: 0.0, y: 0.0, z: 0.0 }, speed: 0.0 }"
        )
    );
}
