//! `roar`: the command line of a running ROAR system, over Zenoh.
//!
//! It is a client of the system (`roar_runtime::transport::observe`): it lists the
//! agents and reads their values, watches the decisions and the constraint graph as
//! they happen, and asks for goals as the system's mission would (`make`, `ensure`),
//! when the system allows its clients to. A goal is parsed and checked by the
//! compiler's front end against the vocabulary the system publishes before anything
//! is sent (`vocabulary.rs`). Exit codes: 0 success, 1 a goal that failed, 2 a usage,
//! checking or connection error.
//!
//! It needs the runtime's Zenoh transport, behind this crate's `zenoh` feature (as the
//! rover's `--transport zenoh` is behind the rover's): built without it, `roar` says
//! how to rebuild and exits 2, so that a workspace build without the feature builds no
//! Zenoh.

#[cfg(feature = "zenoh")]
mod commands;
#[cfg(feature = "zenoh")]
mod monitor;
// Without the `zenoh` feature only its own tests use it.
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
mod vocabulary;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

const EXAMPLES: &str = "\
Examples:
  roar agents
  roar get pos::current
  roar get pos
  roar make 'pos::goal == point { x = 40.0, y = 0.0, z = 0.0 }'
  roar ensure 'stereo::orientation == orientation::target'
  roar watch --json
  roar graph --dot
  roar graph --svg graph.svg
  roar monitor --http 127.0.0.1:8080
  roar --connect tcp/192.168.1.10:7447 --system rover agents";

/// Query and command a running ROAR system over Zenoh.
#[derive(Parser, Debug)]
#[command(name = "roar", version, after_help = EXAMPLES)]
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
struct Cli {
    /// A Zenoh endpoint of the system to connect to (repeatable); default
    /// tcp/127.0.0.1:7447.
    #[arg(long, value_name = "ENDPOINT", global = true)]
    connect: Vec<String>,
    /// A Zenoh configuration file (router or client mode, TLS, access control), as
    /// the system's processes take it; it replaces the loopback default of --connect.
    #[arg(
        long,
        value_name = "FILE.json5",
        global = true,
        conflicts_with = "connect"
    )]
    zenoh_config: Option<PathBuf>,
    /// The name of the system (the Zenoh keys' prefix).
    #[arg(long, default_value = "rover", value_name = "NAME", global = true)]
    system: String,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
enum Command {
    /// Every agent of the system: its variables with their types, tasks, recipes, errors.
    Agents,
    /// The current value of a variable (`pos::current`), or of every public variable
    /// of an agent (`pos`).
    Get {
        #[arg(value_name = "AGENT[::VAR]")]
        path: String,
    },
    /// Asks once for a goal: exit 0 when it is reached, 1 with its failure tree when
    /// it fails.
    Make {
        #[arg(value_name = "GOAL")]
        goal: String,
    },
    /// Asks for a goal to hold until Ctrl-C, printing each change of its state; it is
    /// released on exit.
    Ensure {
        #[arg(value_name = "GOAL")]
        goal: String,
    },
    /// The decisions of every agent as they happen, one line each (as the recorder's
    /// timeline), or one JSON record a line.
    Watch {
        #[arg(long)]
        json: bool,
    },
    /// The live constraint graph: who constrains whom, with what, in which state.
    Graph {
        /// As Graphviz DOT.
        #[arg(long, conflicts_with = "svg")]
        dot: bool,
        /// Drawn as the rover's report draws it, in this SVG file.
        #[arg(long, value_name = "FILE.svg")]
        svg: Option<PathBuf>,
    },
    /// Serves a live page of the system (agents and values, constraint graph, failure
    /// trees, negotiations, recipes over time) until Ctrl-C or the system is gone.
    Monitor {
        /// Where the page is served.
        #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8080")]
        http: std::net::SocketAddr,
        /// Let the page be served on an address other machines can reach (they then
        /// see the whole state of the system).
        #[arg(long)]
        allow_remote: bool,
    },
}

/// What ends a command: its exit code, and what it says on stderr.
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
struct Exit {
    code: u8,
    message: String,
}

#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
fn usage(message: impl Into<String>) -> Exit {
    Exit {
        code: 2,
        message: message.into(),
    }
}

#[cfg(not(feature = "zenoh"))]
fn main() -> ExitCode {
    Cli::parse();
    eprintln!(
        "error: roar was built without the `zenoh` feature: rebuild it with \
         `cargo build --release -p roar-cli --features zenoh`"
    );
    ExitCode::from(2)
}

#[cfg(feature = "zenoh")]
fn main() -> ExitCode {
    let cli = Cli::parse();
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(runtime) => runtime,
        Err(e) => {
            eprintln!("error: no tokio runtime: {e}");
            return ExitCode::from(2);
        }
    };
    match runtime.block_on(commands::run(cli)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(exit) => {
            if !exit.message.is_empty() {
                eprintln!("{}", exit.message);
            }
            ExitCode::from(exit.code)
        }
    }
}
