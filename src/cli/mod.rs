//! The mission CLI: `cargo run --release -- --scenario <name>`.
//!
//! Shape. [`run`] takes the arguments and the two output streams and returns the exit
//! code, so `main` is one line and the tests can drive everything but the terminal. The
//! mission itself is [`crate::mission::run_mission_blocking`]; this module only parses,
//! shows progress, writes the trace and the report, and prints the summary. Progress
//! goes to stderr (a line redrawn in place on a terminal, plain log lines otherwise) so
//! that stdout holds the summary alone.
//!
//! Exit codes: 0 when the mission succeeds, 1 when it fails, 2 for a usage error, a
//! file that cannot be written or a monitor address that cannot be listened on.
//!
//! `--monitor <addr>` serves the live monitor of the mission (see `monitor`): the
//! mission then runs on the real clock, sped up by `--time-scale`.
//!
//! Several processes (`--transport zenoh`): each process runs the agents `--agents`
//! names; the one started with `--robot` also owns the simulated robot, the world task
//! and the operator, and prints the summary and the report; the others serve until the
//! mission ends (see `crate::distributed`, built with the `zenoh` feature). Without
//! `--agents`, the process runs every agent and the robot, reachable over Zenoh (on
//! [`DEFAULT_ENDPOINT`] unless told otherwise), so that the `roar` command line watches
//! and, with `--allow-clients`, commands it. Combinations that cannot work (a subset
//! of agents in one process, endpoints without Zenoh, a time scale on the paused clock)
//! are refused as clap usage errors.

mod monitor;
mod progress;

use std::ffi::OsString;
use std::io::{self, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use clap::builder::PossibleValuesParser;
use clap::error::ErrorKind;
use clap::{CommandFactory, Parser, ValueEnum};
use roar_runtime::record::Record;
use roar_runtime::timeline;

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
    /// Write the runtime's decisions here as a timeline people read.
    #[arg(long, value_name = "FILE.txt")]
    pub timeline: Option<PathBuf>,
    /// Write the SVG report here.
    #[arg(long, value_name = "FILE.svg", default_value = DEFAULT_REPORT)]
    pub report: PathBuf,
    /// Override the scenario's time limit, in simulated seconds.
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,
    /// How this process's agents reach the others: all in this process, or over Zenoh.
    #[arg(long, value_enum, default_value_t = TransportKind::Inproc)]
    pub transport: TransportKind,
    /// The agents this process runs (default: all of them, and then, with --transport
    /// zenoh, the robot too).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "AGENT,...",
        value_parser = PossibleValuesParser::new(AGENT_NAMES)
    )]
    pub agents: Vec<String>,
    /// This process owns the simulated robot and the world task, and runs the mission
    /// (the operator); the other processes serve their agents until it ends. Implied
    /// when this process runs every agent (no --agents).
    #[arg(long)]
    pub robot: bool,
    /// A Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// The Zenoh endpoint this process listens on, e.g. tcp/127.0.0.1:7447.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// A Zenoh configuration file (router or client mode, TLS, access control) for the
    /// agents' transport and their actions; it replaces the loopback defaults of
    /// --listen and --connect.
    #[arg(long, value_name = "FILE.json5", conflicts_with_all = ["listen", "connect"])]
    pub zenoh_config: Option<PathBuf>,
    /// The name the processes of one mission share (the Zenoh keys' prefix).
    #[arg(long, default_value = "rover", value_name = "NAME")]
    pub system: String,
    /// Simulated seconds per real second, for a mission on the real clock
    /// (--transport zenoh: default 10; --monitor: default 5).
    #[arg(long, value_name = "N")]
    pub time_scale: Option<f64>,
    /// Let clients of the system (`roar make`, `roar ensure`) post constraints to this
    /// process's agents (--transport zenoh); without it they only watch.
    #[arg(long)]
    pub allow_clients: bool,
    /// Serve a live monitor of the mission on this address (a page to open in a
    /// browser, e.g. 127.0.0.1:8080; port 0 picks a free one): the mission then runs on
    /// the real clock, --time-scale simulated seconds per second (default 5).
    #[arg(long, value_name = "ADDR:PORT")]
    pub monitor: Option<SocketAddr>,
    /// Let the monitor listen on an address other machines can reach.
    #[arg(long, requires = "monitor")]
    pub monitor_allow_remote: bool,
    /// How long to wait for the other processes' agents to appear, real seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 30.0)]
    pub wait_agents: f64,
}

/// How the agents of a mission reach each other.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TransportKind {
    /// Every agent in this process, on a paused clock (deterministic).
    Inproc,
    /// Agents in several processes over Zenoh, on the real clock.
    Zenoh,
}

/// The agents of `specs/`, as `--agents` names them.
pub const AGENT_NAMES: [&str; 11] = [
    "2DMap",
    "2DPath",
    "3DMap",
    "3DPath",
    "control",
    "laser2D",
    "nav",
    "pos",
    "stereo",
    "targetPos",
    "travmap",
];

/// Where a process that runs every agent (`--transport zenoh` without `--agents`)
/// listens when no endpoint nor configuration is given: where `roar` connects by
/// default.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// The time scale of a distributed mission when `--time-scale` is not given.
pub const DEFAULT_TIME_SCALE: f64 = 10.0;

impl Args {
    /// The agents this process runs, in [`AGENT_NAMES`] order.
    pub fn local_agents(&self) -> Vec<&'static str> {
        AGENT_NAMES
            .into_iter()
            .filter(|a| self.agents.is_empty() || self.agents.iter().any(|x| x == a))
            .collect()
    }

    /// Refuses the combinations of options that cannot work, as clap would.
    fn check(&self) -> Result<(), clap::Error> {
        let refuse = |kind, msg: String| Err(Args::command().error(kind, msg));
        if self.transport == TransportKind::Inproc {
            let zenoh_only = [
                ("--agents", !self.agents.is_empty()),
                ("--robot", self.robot),
                ("--connect", !self.connect.is_empty()),
                ("--listen", self.listen.is_some()),
                ("--zenoh-config", self.zenoh_config.is_some()),
                (
                    "--time-scale",
                    self.time_scale.is_some() && self.monitor.is_none(),
                ),
                ("--allow-clients", self.allow_clients),
            ];
            if let Some((flag, _)) = zenoh_only.iter().find(|(_, given)| *given) {
                return refuse(
                    ErrorKind::MissingRequiredArgument,
                    format!(
                        "{flag} needs --transport zenoh (in one process every agent runs \
                         here, on a paused clock{})",
                        if *flag == "--time-scale" {
                            ", unless --monitor runs it on the real clock"
                        } else {
                            ""
                        }
                    ),
                );
            }
        }
        if let Some(scale) = self.time_scale
            && !(scale.is_finite() && scale > 0.0)
        {
            return refuse(
                ErrorKind::InvalidValue,
                format!("--time-scale must be a positive number, not {scale}"),
            );
        }
        if !(self.wait_agents.is_finite() && self.wait_agents > 0.0) {
            return refuse(
                ErrorKind::InvalidValue,
                format!(
                    "--wait-agents must be a positive number of seconds, not {}",
                    self.wait_agents
                ),
            );
        }
        if let Some(addr) = self.monitor
            && !addr.ip().is_loopback()
            && !self.monitor_allow_remote
        {
            return refuse(
                ErrorKind::InvalidValue,
                format!(
                    "--monitor {addr} would show the mission to other machines: give \
                     --monitor-allow-remote too, or a loopback address such as 127.0.0.1:8080"
                ),
            );
        }
        if self.transport == TransportKind::Zenoh && self.monitor.is_some() {
            return refuse(
                ErrorKind::ArgumentConflict,
                "--monitor watches a mission whose agents all run here: it takes no \
                 --transport zenoh"
                    .into(),
            );
        }
        if self.transport == TransportKind::Zenoh && self.list_scenarios {
            return refuse(
                ErrorKind::ArgumentConflict,
                "--list-scenarios runs no mission: it takes no --transport zenoh".into(),
            );
        }
        Ok(())
    }
}

/// Runs the CLI on `args` (the program name first); progress goes to stderr, shown as
/// a live line when `live` (stderr is a terminal).
pub fn run(args: impl IntoIterator<Item = OsString>, stdout: &mut dyn Write, live: bool) -> u8 {
    let args = match Args::try_parse_from(args).and_then(|a| a.check().map(|()| a)) {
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
    match args.transport {
        TransportKind::Inproc => fly(&args, &scenario, stdout, live),
        TransportKind::Zenoh => fly_distributed(&args, &scenario, stdout, live),
    }
}

/// One process of a distributed mission: the robot's flies it and concludes as
/// [`fly`] does; the others serve their agents until it ends.
#[cfg(feature = "zenoh")]
fn fly_distributed(args: &Args, scenario: &Scenario, stdout: &mut dyn Write, live: bool) -> u8 {
    use crate::distributed::{self, ServedUntil};
    let plan = match process_plan(args) {
        Ok(plan) => plan,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_USAGE;
        }
    };
    let runtime = match distributed::runtime() {
        Ok(runtime) => runtime,
        Err(e) => {
            eprintln!("error: cannot start the mission's runtime: {e}");
            return EXIT_MISSION_FAILED;
        }
    };
    let scale = args.time_scale.unwrap_or(DEFAULT_TIME_SCALE);
    eprintln!(
        "{} process of system {:?}: agents {}",
        if plan.robot { "robot" } else { "agent" },
        plan.system,
        plan.agents.join(",")
    );
    if plan.robot {
        let line = Arc::new(ProgressLine::new(live));
        let shown = line.clone();
        let options = MissionOptions {
            time_limit: args.time_limit,
            progress: Some(Arc::new(move |p| shown.show(p))),
            time_scale: Some(scale),
            ..MissionOptions::default()
        };
        eprintln!(
            "scenario {} (seed {}, {scale}x real time): {}",
            scenario.name, args.seed, scenario.summary
        );
        let outcome =
            runtime.block_on(distributed::run_robot(&plan, scenario, args.seed, &options));
        line.finish();
        return match outcome {
            Ok(outcome) => conclude(args, scenario, &outcome, stdout),
            Err(e) => {
                eprintln!("error: {e}");
                EXIT_MISSION_FAILED
            }
        };
    }
    let served = runtime.block_on(distributed::serve_agents(&plan, scenario, args.seed));
    let (until, records) = match served {
        Ok(served) => served,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_MISSION_FAILED;
        }
    };
    if let Err(code) = write_records(args, &records) {
        return code;
    }
    match until {
        ServedUntil::MissionEnded(ended) => {
            eprintln!("the mission ended: {}", ended.summary);
            if ended.succeeded {
                EXIT_SUCCESS
            } else {
                EXIT_MISSION_FAILED
            }
        }
        ServedUntil::RobotGone => {
            eprintln!("error: the robot process went away before the mission ended");
            EXIT_MISSION_FAILED
        }
    }
}

/// How this process takes part in a distributed mission, from `args`.
#[cfg(feature = "zenoh")]
fn process_plan(args: &Args) -> Result<crate::distributed::ProcessPlan, String> {
    use roar_runtime::ZenohConfig;
    // Every agent here: this process is the whole rover, the robot included.
    let whole = args.agents.is_empty();
    let listen = match (&args.listen, whole && args.connect.is_empty()) {
        (None, true) => Some(DEFAULT_ENDPOINT.to_string()),
        (listen, _) => listen.clone(),
    };
    let transport = match &args.zenoh_config {
        Some(path) => ZenohConfig::from_file(&args.system, path).map_err(|e| e.to_string())?,
        None => ZenohConfig::loopback(&args.system, listen, args.connect.clone()),
    }
    .allow_client_constraints(args.allow_clients);
    let agents = args.local_agents();
    let others = AGENT_NAMES.iter().filter(|a| !agents.contains(a));
    Ok(crate::distributed::ProcessPlan {
        system: args.system.clone(),
        agents: agents.iter().map(|a| a.to_string()).collect(),
        others: others.map(|a| a.to_string()).collect(),
        robot: args.robot || whole,
        transport,
        wait_agents: std::time::Duration::from_secs_f64(args.wait_agents),
        time_scale: args.time_scale.unwrap_or(DEFAULT_TIME_SCALE),
    })
}

#[cfg(not(feature = "zenoh"))]
fn fly_distributed(_: &Args, _: &Scenario, _: &mut dyn Write, _: bool) -> u8 {
    eprintln!(
        "error: this roar-rover was built without Zenoh; build it with \
         `cargo build --release --features zenoh` for --transport zenoh"
    );
    EXIT_USAGE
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
    let mut options = MissionOptions {
        time_limit: args.time_limit,
        progress: Some(Arc::new(move |p| shown.show(p))),
        ..MissionOptions::default()
    };
    let outcome = if let Some(addr) = args.monitor {
        let scale = args
            .time_scale
            .unwrap_or(monitor::DEFAULT_MONITOR_TIME_SCALE);
        options.time_scale = Some(scale);
        eprintln!(
            "scenario {} (seed {}, {scale}x real time): {}",
            scenario.name, args.seed, scenario.summary
        );
        let served = roar_monitor::MonitorOptions {
            allow_remote: args.monitor_allow_remote,
            ..roar_monitor::MonitorOptions::default()
        };
        let announce = |url: &str| eprintln!("monitor on {url}");
        monitor::run_monitored(scenario, args.seed, &options, addr, served, &announce).map_err(
            |e| {
                // The monitor's address is the user's to fix, as a file that cannot be written.
                let code = match e {
                    monitor::MonitoredError::Monitor(_) => EXIT_USAGE,
                    _ => EXIT_MISSION_FAILED,
                };
                (e.to_string(), code)
            },
        )
    } else {
        eprintln!(
            "scenario {} (seed {}): {}",
            scenario.name, args.seed, scenario.summary
        );
        mission::run_mission_blocking(scenario, args.seed, &options).map_err(|e| {
            (
                format!("cannot start the mission's runtime: {e}"),
                EXIT_MISSION_FAILED,
            )
        })
    };
    let outcome = match outcome {
        Ok(outcome) => outcome,
        Err((e, code)) => {
            line.finish();
            eprintln!("error: {e}");
            return code;
        }
    };
    line.finish();
    conclude(args, scenario, &outcome, stdout)
}

/// Writes the trace and the report of `outcome`, prints its summary: the exit code.
pub(crate) fn conclude(
    args: &Args,
    scenario: &Scenario,
    outcome: &MissionOutcome,
    stdout: &mut dyn Write,
) -> u8 {
    if let Err(code) = write_records(args, &outcome.records) {
        return code;
    }
    let svg = report::render_svg(&ReportInput::from_outcome(outcome, scenario.summary));
    if let Err(e) = write_file(&args.report, &svg) {
        return io_failure(&args.report, &e);
    }
    eprintln!("report written to {}", args.report.display());
    match print_summary(stdout, outcome) {
        Ok(()) if outcome.succeeded() => EXIT_SUCCESS,
        Ok(()) => EXIT_MISSION_FAILED,
        Err(e) => io_failure(Path::new("stdout"), &e),
    }
}

/// Writes the trace (`--trace`) and the timeline (`--timeline`) of `records`; the exit
/// code when one cannot be written.
fn write_records(args: &Args, records: &[Record]) -> Result<(), u8> {
    let files = [
        (&args.trace, "trace", mission::trace_json_lines(records)),
        (&args.timeline, "timeline", timeline::timeline(records)),
    ];
    for (path, what, text) in files {
        if let Some(path) = path {
            write_file(path, &text).map_err(|e| io_failure(path, &e))?;
            eprintln!("{what} written to {}", path.display());
        }
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agents::with_functional_layer;

    #[test]
    fn agent_names_are_the_specs_agents() {
        let s = mission::scenario("reach").expect("a scenario");
        let rover = mission::new_rover(&s, 1).expect("a rover");
        let mut names: Vec<String> = with_functional_layer(&rover)
            .models
            .iter()
            .map(|m| m.name.to_string())
            .collect();
        names.sort();
        let mut ours: Vec<String> = AGENT_NAMES.iter().map(|n| n.to_string()).collect();
        ours.sort();
        assert_eq!(ours, names);
    }

    #[test]
    fn a_process_runs_the_agents_it_is_given_in_one_order() {
        let args = Args::try_parse_from([
            "roar-rover",
            "--transport",
            "zenoh",
            "--agents",
            "travmap,pos",
        ])
        .expect("parses");
        assert_eq!(args.local_agents(), ["pos", "travmap"]);
        let all = Args::try_parse_from(["roar-rover"]).expect("parses");
        assert_eq!(all.local_agents(), AGENT_NAMES);
    }
}
