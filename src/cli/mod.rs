//! The mission CLI: `cargo run --release -- --scenario <name>`.
//!
//! Shape. [`run`] takes the arguments and the two output streams and returns the exit
//! code, so `main` is one line and the tests can drive everything but the terminal. The
//! mission itself is [`crate::mission::run_mission_blocking`]; this module only parses,
//! shows progress, writes the trace and the report, and prints the summary. Progress
//! goes to stderr (a line redrawn in place on a terminal, plain log lines otherwise) so
//! that stdout holds the summary alone.
//!
//! Exit codes: 0 when the mission succeeds, 1 when it fails, 2 for a usage error or a
//! file that cannot be written.

mod progress;

use std::ffi::OsString;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use clap::Parser;
use clap::builder::PossibleValuesParser;

use crate::mission::{self, MissionOptions, MissionOutcome, SCENARIO_NAMES, Scenario};
use crate::report::{self, ReportInput, outcome::summary_lines};
use progress::ProgressLine;

/// Where the report goes when `--report` is not given.
pub const DEFAULT_REPORT: &str = "target/roar-report.svg";

pub const EXIT_SUCCESS: u8 = 0;
pub const EXIT_MISSION_FAILED: u8 = 1;
pub const EXIT_USAGE: u8 = 2;

/// Flies one of the ROAR rover's missions in simulation and draws what happened.
#[derive(Debug, Parser)]
#[command(name = "roar-rover", version, about, long_about = None)]
pub struct Args {
    /// The mission to fly (see --list-scenarios).
    #[arg(long, default_value = "tour", value_parser = PossibleValuesParser::new(SCENARIO_NAMES))]
    pub scenario: String,
    /// List the scenarios and exit.
    #[arg(long)]
    pub list_scenarios: bool,
    /// Seed of the world and of the sensors' noise: same seed, same mission.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the runtime's decision events here, as JSON lines.
    #[arg(long, value_name = "FILE.jsonl")]
    pub trace: Option<PathBuf>,
    /// Write the SVG report here.
    #[arg(long, value_name = "FILE.svg", default_value = DEFAULT_REPORT)]
    pub report: PathBuf,
    /// Override the scenario's time limit, in simulated seconds.
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,
}

/// Runs the CLI on `args` (the program name first); progress goes to stderr, shown as
/// a live line when `live` (stderr is a terminal).
pub fn run(args: impl IntoIterator<Item = OsString>, stdout: &mut dyn Write, live: bool) -> u8 {
    let args = match Args::try_parse_from(args) {
        Ok(args) => args,
        Err(e) => {
            // Help and version are printed on stdout and are not errors.
            let _ = e.print();
            return if e.use_stderr() {
                EXIT_USAGE
            } else {
                EXIT_SUCCESS
            };
        }
    };
    init_tracing();
    if args.list_scenarios {
        return match list_scenarios(stdout) {
            Ok(()) => EXIT_SUCCESS,
            Err(e) => io_failure(Path::new("stdout"), &e),
        };
    }
    if let Some(limit) = args.time_limit
        && !(limit.is_finite() && limit > 0.0)
    {
        eprintln!("error: --time-limit must be a positive number of seconds, not {limit}");
        return EXIT_USAGE;
    }
    let Some(scenario) = mission::scenario(&args.scenario) else {
        // The parser accepts only the known names; this is the same message anyway.
        eprintln!("error: unknown scenario {:?}", args.scenario);
        return EXIT_USAGE;
    };
    fly(&args, &scenario, stdout, live)
}

/// With `RUST_LOG` set (e.g. `RUST_LOG=roar=info`), the runtime's decision events and
/// the simulator's are logged to stderr as they happen.
fn init_tracing() {
    if std::env::var_os("RUST_LOG").is_none() {
        return;
    }
    let filter = tracing_subscriber::EnvFilter::from_default_env();
    // A second initialisation (run called twice in one process) keeps the first.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
}

fn list_scenarios(out: &mut dyn Write) -> io::Result<()> {
    let width = SCENARIO_NAMES.iter().map(|n| n.len()).max().unwrap_or(0);
    for s in mission::scenarios() {
        writeln!(out, "{:width$}  {}", s.name, s.summary)?;
    }
    Ok(())
}

fn io_failure(what: &Path, e: &io::Error) -> u8 {
    eprintln!("error: cannot write {}: {e}", what.display());
    EXIT_USAGE
}

fn fly(args: &Args, scenario: &Scenario, stdout: &mut dyn Write, live: bool) -> u8 {
    let line = Arc::new(ProgressLine::new(live));
    let shown = line.clone();
    let options = MissionOptions {
        time_limit: args.time_limit,
        progress: Some(Arc::new(move |p| shown.show(p))),
    };
    eprintln!(
        "scenario {} (seed {}): {}",
        scenario.name, args.seed, scenario.summary
    );
    let outcome = match mission::run_mission_blocking(scenario, args.seed, &options) {
        Ok(outcome) => outcome,
        Err(e) => {
            line.finish();
            eprintln!("error: cannot start the mission's runtime: {e}");
            return EXIT_MISSION_FAILED;
        }
    };
    line.finish();
    if let Some(path) = &args.trace {
        if let Err(e) = write_file(path, &outcome.trace_json_lines()) {
            return io_failure(path, &e);
        }
        eprintln!("trace written to {}", path.display());
    }
    let svg = report::render_svg(&ReportInput::from_outcome(&outcome, scenario.summary));
    if let Err(e) = write_file(&args.report, &svg) {
        return io_failure(&args.report, &e);
    }
    eprintln!("report written to {}", args.report.display());
    match print_summary(stdout, &outcome) {
        Ok(()) if outcome.succeeded() => EXIT_SUCCESS,
        Ok(()) => EXIT_MISSION_FAILED,
        Err(e) => io_failure(Path::new("stdout"), &e),
    }
}

/// Writes `text` to `path`, creating its directory if needed.
fn write_file(path: &Path, text: &str) -> io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, text)
}

fn print_summary(out: &mut dyn Write, outcome: &MissionOutcome) -> io::Result<()> {
    for line in summary_lines(outcome) {
        writeln!(out, "{line}")?;
    }
    for r in &outcome.recoveries {
        writeln!(
            out,
            "  recovery at {:.1} s: {}",
            r.time,
            report::outcome::recovery_label(r)
        )?;
    }
    for n in &outcome.negotiations {
        writeln!(
            out,
            "  negotiation at {:.1} s: {}",
            n.time,
            report::outcome::negotiation_label(n)
        )?;
    }
    if let Some(tree) = &outcome.failure {
        writeln!(out, "failure tree:")?;
        for line in tree.lines() {
            writeln!(out, "  {line}")?;
        }
    }
    Ok(())
}
