//! `cargo run -p warehouse-shuttle [nominal|obstacle|jammed-mast]`: flies one
//! retrieval order in simulation and prints what the agents decided.

use std::process::ExitCode;

use warehouse_shuttle::mission::{self, OrderFailure, Scenario};

fn main() -> ExitCode {
    let wanted = std::env::args().nth(1);
    let scenarios: Vec<Scenario> = match wanted.as_deref() {
        None => Scenario::ALL.to_vec(),
        Some(name) => match Scenario::ALL.into_iter().find(|s| s.name() == name) {
            Some(s) => vec![s],
            None => {
                let names: Vec<&str> = Scenario::ALL.iter().map(|s| s.name()).collect();
                eprintln!(
                    "unknown scenario `{name}`: expected one of {}",
                    names.join(", ")
                );
                return ExitCode::from(2);
            }
        },
    };
    for scenario in scenarios {
        let outcome = mission::run_blocking(scenario);
        println!("== {} ==", scenario.name());
        print!("{}", outcome.timeline);
        match &outcome.result {
            Ok(()) => println!(
                "delivered {:?} in {:.1} s (simulated)",
                outcome.delivered, outcome.elapsed
            ),
            Err(OrderFailure::Failed(tree)) => {
                println!("order failed after {:.1} s:\n{tree}", outcome.elapsed)
            }
            Err(OrderFailure::TimedOut) => {
                println!("order timed out after {:.1} s", outcome.elapsed)
            }
        }
        println!();
    }
    ExitCode::SUCCESS
}
