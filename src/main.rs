//! `cargo run --release`: the rover's mission CLI (see [`roar_rover::cli`]).

use std::io::IsTerminal;
use std::process::ExitCode;

fn main() -> ExitCode {
    let live = std::io::stderr().is_terminal();
    ExitCode::from(roar_rover::cli::run(
        std::env::args_os(),
        &mut std::io::stdout(),
        live,
    ))
}
