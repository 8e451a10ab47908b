//! `roarc`, the command line: a thin shell over [`roarc::driver`]. It parses arguments,
//! reads the files, prints, and turns the outcome into an exit code; everything else is
//! the library's. Subcommands are an enum so that `build` and `graph` slot in beside
//! `check`.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use codespan_reporting::term::termcolor::{ColorChoice, StandardStream};
use roarc::builder::{self, BuildError};
use roarc::codegen;
use roarc::diagnostics::render;
use roarc::driver::{self, CheckOutcome, fs};

#[derive(Parser)]
#[command(
    name = "roarc",
    version,
    about = "The compiler of the ROAR specification language"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and check a spec set, report every problem, generate nothing.
    Check(CheckArgs),
    /// Check a spec set and write its Rust module; on an error, print the diagnostics and
    /// write nothing. `--list` prints the Rust names generated for each spec item.
    Build(BuildArgs),
    /// Print the static constraint graph (which agent's recipes constrain which agent) as
    /// Graphviz DOT on stdout.
    Graph(CheckArgs),
}

#[derive(clap::Args)]
struct BuildArgs {
    #[command(flatten)]
    check: CheckArgs,
    /// The Rust file to write (left untouched when its content would not change).
    #[arg(short, long, value_name = "FILE", required_unless_present = "list")]
    output: Option<PathBuf>,
    /// Print on stdout the Rust names generated for each spec item (types, functions,
    /// agents, their errors, actions and recipes).
    #[arg(long)]
    list: bool,
}

#[derive(clap::Args)]
struct CheckArgs {
    /// `.roar` files, or directories standing for every `.roar` file under them.
    #[arg(required = true, value_name = "PATH")]
    paths: Vec<PathBuf>,
    /// `human`: rendered on stderr; `json`: one JSON object per diagnostic on stdout.
    #[arg(long, value_enum, default_value_t = MessageFormat::Human)]
    message_format: MessageFormat,
    /// Colour the human output: `auto` colours only when stderr is a terminal.
    #[arg(long, value_enum, default_value_t = Color::Auto)]
    color: Color,
}

#[derive(Clone, Copy, ValueEnum)]
enum MessageFormat {
    Human,
    Json,
}

#[derive(Clone, Copy, ValueEnum)]
enum Color {
    Auto,
    Always,
    Never,
}

/// Exit codes: no error, an error in the specs, a usage or I/O problem.
const EXIT_ERRORS: u8 = 1;
const EXIT_USAGE: u8 = 2;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { EXIT_USAGE } else { 0 });
        }
    };
    match cli.command {
        Command::Check(args) => check(&args),
        Command::Build(args) => build(&args),
        Command::Graph(args) => graph(&args),
    }
}

/// The checked spec set of `build` and `graph`; an empty set is a valid (empty) one, as
/// for the build API, so a crate can start without specs.
fn load(paths: &[PathBuf]) -> Result<CheckOutcome, ExitCode> {
    fs::collect_spec_files(paths)
        .and_then(|files| driver::check_spec_set(&files, &fs::FsLoader))
        .map_err(|e| usage_error(&e.to_string()))
}

fn build(args: &BuildArgs) -> ExitCode {
    let outcome = match load(&args.check.paths) {
        Ok(outcome) => outcome,
        Err(code) => return code,
    };
    if let Err(e) = report(&outcome, &args.check) {
        return usage_error(&format!("cannot write diagnostics: {e}"));
    }
    match builder::generate_checked(&outcome) {
        Ok(code) => {
            if let Some(output) = &args.output
                && let Err(e) = builder::write_if_changed(output, &code)
            {
                return usage_error(&e.to_string());
            }
            if args.list {
                let model = outcome.model.as_ref();
                let text = model.map(|m| codegen::list::to_text(&codegen::list::entries(m)));
                let mut out = std::io::stdout().lock();
                if let Err(e) = out
                    .write_all(text.unwrap_or_default().as_bytes())
                    .and_then(|()| out.flush())
                {
                    return usage_error(&format!("cannot write the list: {e}"));
                }
            }
            ExitCode::SUCCESS
        }
        // The diagnostics are already printed.
        Err(BuildError::Specs { .. }) => ExitCode::from(EXIT_ERRORS),
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(EXIT_ERRORS)
        }
    }
}

fn graph(args: &CheckArgs) -> ExitCode {
    let outcome = match load(&args.paths) {
        Ok(outcome) => outcome,
        Err(code) => return code,
    };
    if let Err(e) = report(&outcome, args) {
        return usage_error(&format!("cannot write diagnostics: {e}"));
    }
    match &outcome.model {
        Some(model) if !outcome.has_errors() => {
            let mut out = std::io::stdout().lock();
            match out
                .write_all(roarc::graph::to_dot(model).as_bytes())
                .and_then(|()| out.flush())
            {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => usage_error(&format!("cannot write the graph: {e}")),
            }
        }
        _ => ExitCode::from(EXIT_ERRORS),
    }
}

fn check(args: &CheckArgs) -> ExitCode {
    let outcome = fs::collect_spec_files(&args.paths).and_then(|files| {
        if files.is_empty() {
            return Ok(None);
        }
        driver::check_spec_set(&files, &fs::FsLoader).map(Some)
    });
    let outcome = match outcome {
        Ok(Some(outcome)) => outcome,
        Ok(None) => return usage_error("no `.roar` file found in the given paths"),
        Err(e) => return usage_error(&e.to_string()),
    };
    if let Err(e) = report(&outcome, args) {
        // A closed pipe or a full disk: the user cannot see the result, so say so.
        return usage_error(&format!("cannot write diagnostics: {e}"));
    }
    if outcome.has_errors() {
        ExitCode::from(EXIT_ERRORS)
    } else {
        ExitCode::SUCCESS
    }
}

fn report(outcome: &CheckOutcome, args: &CheckArgs) -> std::io::Result<()> {
    match args.message_format {
        MessageFormat::Json => {
            let mut out = std::io::stdout().lock();
            for d in &outcome.diagnostics {
                writeln!(out, "{}", render::to_json(&outcome.db, d))?;
            }
            out.flush()?;
        }
        MessageFormat::Human => {
            let mut err = StandardStream::stderr(color_choice(args.color));
            for d in &outcome.diagnostics {
                render::to_terminal(&outcome.db, d, &mut err)?;
            }
        }
    }
    if let Some(line) = render::summary(outcome.error_count(), outcome.warning_count()) {
        writeln!(std::io::stderr(), "{line}")?;
    }
    Ok(())
}

fn color_choice(color: Color) -> ColorChoice {
    match color {
        // `Auto` still lets termcolor honour `NO_COLOR` and `TERM=dumb` on a terminal.
        Color::Auto if std::io::stderr().is_terminal() => ColorChoice::Auto,
        Color::Auto | Color::Never => ColorChoice::Never,
        Color::Always => ColorChoice::Always,
    }
}

fn usage_error(message: &str) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::from(EXIT_USAGE)
}
