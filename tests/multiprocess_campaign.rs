//! The multi-process fault campaign (issue 16): seeded missions of the rover's agents
//! split over three processes on loopback (`--transport zenoh`), under process faults
//! at random real instants, each checked for what a supervisor must keep whatever
//! goes wrong.
//!
//! A seed draws ([`case`], on a ChaCha stream of its own, `Stream::Processes`) the
//! scenario (every scenario in turn, as `campaign::case` does), how the agents are
//! split over the robot's process and two others, and one or two faults of the other
//! processes, each at a random instant of the mission:
//!
//! - **a process killed** (SIGKILL): its agents are gone without a word; the others see
//!   their liveliness tokens go away within Zenoh's lease
//!   ([`ZenohConfig::LOOPBACK_LEASE`]), and what depended on them fails with *agent
//!   down*, as in one process (docs/DESIGN.md, §6);
//! - **a dropped link** (SIGSTOP for longer than the lease, then SIGCONT): the process
//!   says nothing and hears nothing, exactly as if its link had gone, and comes back.
//!   What the runtime does then: once the lease expires the others drop its agents'
//!   proxies, their constraints on them fail with *agent down* and so do new ones
//!   (the names stay known: docs/DESIGN.md, §6), so the robot's recipes take another
//!   strategy or the mission fails with that cause in its tree; the actions it
//!   forwarded to the robot end (their caller's token went away), and the constraints
//!   its agents held on the others' are released. When it resumes (at its instant, or
//!   at once if the mission ended meanwhile), its session finds its peers gone (the
//!   lease expired on its side too): its agents see the others' down and release
//!   what they served, its call waiting for the mission's end fails, and it ends as a
//!   process whose robot went away (`roar_rover::distributed`: it closes its link
//!   first, so that its recipes' `end` blocks do not wait for a server), unless Zenoh
//!   reconnected first and it hears the end. It is right because a link lost for
//!   longer than the lease cannot be told from a crash, by the others or by itself:
//!   what both sides held was failed or released when the lease expired, so nothing
//!   silently carries on from before the drop, and every process still ends with the
//!   mission.
//!
//! Invariants of every mission, from the exit statuses, stdout and `--trace` records:
//! the robot process ends (success or a failure tree) within its time limit plus a
//! margin, real time; every process exits by itself (none is left to be killed); no
//! constraint is left alive; a failed mission's tree names an injected fault (*agent
//! down* of an agent of a faulted process; in a scenario with faults of its own, the
//! records' check explains every failure instead); the record of every surviving
//! process keeps `campaign::record_invariants` (no recipe run left, every failure
//! explained by a fault, no holding ensure contradicted; a cause chain may cross
//! processes, so the survivors' records are each other's context). The seeds that
//! broke an invariant are kept as ignored replays (seed 13).
//!
//! What a seed replays is the draw, not the interleaving: the processes run on the real
//! clock. `cargo test --release --features zenoh --test multiprocess_campaign fifty --
//! --ignored` runs [`MISSIONS`] missions (a soak: real time, a few minutes); the short
//! test runs [`SHORT_SEEDS`] in every `cargo test --features zenoh`. A mission that
//! breaks an invariant prints its seed and the command that replays it alone.
#![cfg(feature = "zenoh")]

mod common;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::{Duration, Instant};

use common::processes::{Mission, RoverProcess, TIME_SCALE};
use rand::RngExt;
use rand::seq::SliceRandom;
use roar_rover::campaign::{END_MARGIN, Ending, Violation, record_invariants};
use roar_rover::cli::AGENT_NAMES;
use roar_rover::mission::{SCENARIO_NAMES, Scenario};
use roar_rover::sim::random::{self, Stream, uniform};
use roar_rover::sim::{Fault, FaultKind};
use roar_runtime::ZenohConfig;
use roar_runtime::record::Record;

/// Missions of the campaign.
const MISSIONS: u64 = 50;
/// The seeds of the short test, both on flat ground (short missions): a kill (seed 29,
/// `temporary-failure`: the process of 2DPath, control, stereo and targetPos at 7 s)
/// and a dropped link (seed 48, `reach`: laser2D's process at 36 s).
const SHORT_SEEDS: [u64; 2] = [29, 48];

/// The robot's process and two others.
const PROCESSES: usize = 3;
/// The processes' names, the robot's first.
const NAMES: [&str; PROCESSES] = ["robot", "p1", "p2"];

/// Process faults fall between these instants of the mission, simulated seconds: most
/// missions without faults end within a minute.
const EARLIEST_FAULT: f64 = 2.0;
const LATEST_FAULT: f64 = 45.0;
/// A dropped link lasts the lease and this much more, at least and at most, real s.
const DROP_OVER_LEASE: (f64, f64) = (1.0, 3.0);

/// How long the processes may take to start the mission, real time.
const STARTUP_LIMIT: Duration = Duration::from_secs(30);
/// How long past its time limit (and the campaign's margin) the robot process may take
/// to end, real time: its last releases and lingering.
const ROBOT_END_SLACK: Duration = Duration::from_secs(10);
/// How long the other processes may take to end once the robot's has, real time: the
/// lease, their lingering, and their own trace.
const OTHERS_END_LIMIT: Duration = Duration::from_secs(15);
/// How far before the instant the test injected a fault its effect may be stamped,
/// simulated seconds: the robot's clock was read from its progress line.
const STAMP_SLACK: f64 = 1.0;

/// A fault of one of the processes without the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ProcessFault {
    /// When, simulated seconds after the mission's start.
    at: f64,
    /// Which process ([`NAMES`]; never 0, the robot's).
    process: usize,
    kind: ProcessFaultKind,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum ProcessFaultKind {
    /// SIGKILL.
    Killed,
    /// SIGSTOP, then SIGCONT this many real seconds later.
    LinkDropped { for_s: f64 },
}

impl ProcessFaultKind {
    fn name(&self) -> &'static str {
        match self {
            ProcessFaultKind::Killed => "process killed",
            ProcessFaultKind::LinkDropped { .. } => "link dropped",
        }
    }
}

/// One mission of the campaign, as its seed draws it.
#[derive(Clone, Debug, PartialEq)]
struct ProcessCase {
    seed: u64,
    scenario: Scenario,
    /// The agents of each process, the robot's first.
    groups: [Vec<&'static str>; PROCESSES],
    faults: Vec<ProcessFault>,
}

/// The case of `seed`.
fn case(seed: u64) -> ProcessCase {
    let name = SCENARIO_NAMES[(seed % SCENARIO_NAMES.len() as u64) as usize];
    let Some(scenario) = roar_rover::mission::scenario(name) else {
        panic!("scenario {name} is listed");
    };
    let mut rng = random::stream(seed, Stream::Processes);
    let mut agents = AGENT_NAMES.to_vec();
    agents.shuffle(&mut rng);
    // Two cuts, every process with one agent at least.
    let first = rng.random_range(1..agents.len() - 1);
    let second = rng.random_range(first + 1..agents.len());
    let mut groups = [
        agents[..first].to_vec(),
        agents[first..second].to_vec(),
        agents[second..].to_vec(),
    ];
    for group in &mut groups {
        group.sort_by_key(|a| AGENT_NAMES.iter().position(|n| n == a));
    }
    let lease = ZenohConfig::LOOPBACK_LEASE.as_secs_f64();
    let faulted = rng.random_range(1..PROCESSES);
    let count = rng.random_range(1..=2);
    let faults = (0..count)
        .map(|i| {
            let at = uniform(&mut rng, EARLIEST_FAULT, LATEST_FAULT);
            let kind = if rng.random_range(0..2u32) == 0 {
                ProcessFaultKind::Killed
            } else {
                let (lo, hi) = DROP_OVER_LEASE;
                ProcessFaultKind::LinkDropped {
                    for_s: uniform(&mut rng, lease + lo, lease + hi),
                }
            };
            // The second fault is the other process's.
            let process = if i == 0 { faulted } else { PROCESSES - faulted };
            ProcessFault { at, process, kind }
        })
        .collect();
    ProcessCase {
        seed,
        scenario,
        groups,
        faults,
    }
}

/// A broken invariant of a multi-process mission.
#[derive(Debug)]
enum ProcessViolation {
    /// The robot's mission never began (no progress line).
    NeverStarted,
    /// The robot process did not end in time (it was killed).
    RobotDidNotEnd,
    /// It ended without a verdict: neither a success nor a failure with its tree.
    NoVerdict { code: Option<i32>, stdout: String },
    /// Another process was still running when it should have ended (it was killed).
    LeftRunning(&'static str),
    /// A process ended otherwise than with success or a mission failure.
    Crashed {
        process: &'static str,
        code: Option<i32>,
    },
    /// A process that ended wrote no trace.
    NoTrace(&'static str),
    /// The failure tree names no injected fault.
    FailureNamesNoFault(String),
    /// A broken invariant of a surviving process's record, or of the robot's outcome.
    Record {
        process: &'static str,
        violation: Violation,
    },
}

impl std::fmt::Display for ProcessViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProcessViolation::NeverStarted => write!(f, "the mission never began"),
            ProcessViolation::RobotDidNotEnd => write!(f, "the robot process did not end"),
            ProcessViolation::NoVerdict { code, stdout } => {
                write!(f, "no verdict (exit code {code:?}): {stdout:?}")
            }
            ProcessViolation::LeftRunning(p) => write!(f, "{p} was left running"),
            ProcessViolation::Crashed { process, code } => {
                write!(f, "{process} crashed (exit code {code:?})")
            }
            ProcessViolation::NoTrace(p) => write!(f, "{p} wrote no trace"),
            ProcessViolation::FailureNamesNoFault(tree) => {
                write!(f, "the failure tree names no injected fault: {tree}")
            }
            ProcessViolation::Record { process, violation } => {
                write!(f, "{process}'s record: {violation:?}")
            }
        }
    }
}

/// What one mission did.
#[derive(Debug)]
struct MissionReport {
    case: ProcessCase,
    /// The faults injected, at their simulated instant (a fault due after the mission
    /// ended is not).
    injected: Vec<ProcessFault>,
    ending: Option<Ending>,
    violations: Vec<ProcessViolation>,
    /// How each process whose link dropped ended: it heard the mission's end, or found
    /// the robot gone.
    after_drop: Vec<&'static str>,
    wall: Duration,
}

/// The command that replays case `seed` alone.
fn replay_command(seed: u64) -> String {
    format!(
        "ROAR_FAULT_SEED={seed} cargo test --release --features zenoh \
         --test multiprocess_campaign replay_one_seed -- --ignored --nocapture"
    )
}

/// A scenario whose faults explain what `injected` did to the processes whose record
/// is stamped on the mission's clock: each agent of a faulted process stopped
/// (*agent down*) from the instant of its fault.
fn explaining(case: &ProcessCase, injected: &[ProcessFault]) -> Scenario {
    let mut scenario = case.scenario.clone();
    for f in injected {
        for agent in &case.groups[f.process] {
            scenario.faults.push(Fault {
                at: (f.at - STAMP_SLACK).max(0.0),
                duration: None,
                kind: FaultKind::AgentKilled {
                    agent: agent.to_string(),
                },
            });
        }
    }
    scenario
}

/// The same for the record of process `process`, whose link dropped: from its side
/// every other agent went away. Its record is on its own clock (it may never have
/// heard when the mission began: `roar_rover::distributed`), so every fault counts
/// from its start: only the kinds are checked there.
fn explaining_dropped(case: &ProcessCase, process: usize) -> Scenario {
    let mut scenario = case.scenario.clone();
    for f in &mut scenario.faults {
        f.at = 0.0;
    }
    let others = AGENT_NAMES
        .iter()
        .filter(|a| !case.groups[process].contains(a));
    for agent in others {
        scenario.faults.push(Fault {
            at: 0.0,
            duration: None,
            kind: FaultKind::AgentKilled {
                agent: agent.to_string(),
            },
        });
    }
    scenario
}

/// Whether `cause` is a forwarded action that ended because the process serving it
/// went away, or because this process then closed its link: a `Transport` failure,
/// which the generated actions cannot express in the spec's errors and so end as a
/// panic naming it (docs/LANGUAGE.md §10). The robot's process serves every action, so
/// a process whose link dropped meets it for the calls in flight and those of its
/// recipes' `end` blocks: its fault explains it there.
fn server_gone(cause: &str) -> bool {
    cause.starts_with("panic: remote action `")
        && cause.contains("failed outside its spec: the call did not complete:")
        && (cause.ends_with("went away") || cause.ends_with("the link is closed"))
}

/// One step of the fault schedule, real seconds after the mission began.
enum Step {
    Inject(ProcessFault),
    Resume(usize),
}

/// Runs the faults of `case` on `mission`; the faults injected, at their instant.
fn inject(case: &ProcessCase, mission: &mut Mission, began: Instant, t0: f64) -> Vec<ProcessFault> {
    let mut steps: Vec<(f64, Step)> = Vec::new();
    for f in &case.faults {
        let at = (f.at - t0).max(0.0) / TIME_SCALE;
        steps.push((at, Step::Inject(*f)));
        if let ProcessFaultKind::LinkDropped { for_s } = f.kind {
            steps.push((at + for_s, Step::Resume(f.process)));
        }
    }
    steps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut injected = Vec::new();
    let mut killed = Vec::new();
    let mut stopped = Vec::new();
    for (at, step) in steps {
        let due = began + Duration::from_secs_f64(at);
        let mut robot_ended = false;
        while Instant::now() < due {
            if mission.robot.exited().is_some() {
                robot_ended = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let now = t0 + began.elapsed().as_secs_f64() * TIME_SCALE;
        match step {
            // A fault after the end hits nothing; a process killed is not stopped.
            Step::Inject(f) if robot_ended || killed.contains(&f.process) => {}
            Step::Inject(f) => {
                let process: &mut RoverProcess = &mut mission.others[f.process - 1];
                match f.kind {
                    ProcessFaultKind::Killed => {
                        if let Err(e) = process.child.kill() {
                            panic!("cannot kill {}: {e}", process.name);
                        }
                        killed.push(f.process);
                    }
                    ProcessFaultKind::LinkDropped { .. } => {
                        process.signal("STOP");
                        stopped.push(f.process);
                    }
                }
                injected.push(ProcessFault { at: now, ..f });
            }
            Step::Resume(p) if stopped.contains(&p) && !killed.contains(&p) => {
                mission.others[p - 1].signal("CONT");
            }
            Step::Resume(_) => {}
        }
    }
    injected
}

/// The simulated time of a progress line (`t =   1.0 s ...`).
fn progress_time(line: &str) -> Option<f64> {
    line.strip_prefix("t =")?
        .trim_start()
        .split(' ')
        .next()?
        .parse()
        .ok()
}

/// The robot's verdict from its exit code and stdout, with what it breaks.
fn verdict(
    case: &ProcessCase,
    injected: &[ProcessFault],
    code: Option<i32>,
    stdout: &str,
) -> (Option<Ending>, Vec<ProcessViolation>) {
    let mut violations = Vec::new();
    let record = |violation| ProcessViolation::Record {
        process: NAMES[0],
        violation,
    };
    let tree = stdout.split("failure tree:").nth(1).map(str::trim);
    let ending = match (code, tree) {
        (Some(0), None) if stdout.starts_with("mission succeeded") => Some(Ending::Succeeded),
        (Some(1), Some(tree)) if stdout.starts_with("mission FAILED") => {
            Some(if tree.starts_with("time limit") {
                Ending::TimeLimit
            } else {
                Ending::Failed
            })
        }
        _ => None,
    };
    if ending.is_none() {
        violations.push(ProcessViolation::NoVerdict {
            code,
            stdout: stdout.to_string(),
        });
    }
    if stdout.contains("still alive after the mission") {
        let leaked = stdout.lines().filter(|l| l.contains("still alive"));
        violations.push(record(Violation::Leaked(
            leaked.map(String::from).collect(),
        )));
    }
    let sim_time = stdout
        .split(" s of simulated time")
        .next()
        .and_then(|head| head.rsplit(' ').next())
        .and_then(|t| t.parse::<f64>().ok());
    if let Some(sim_time) = sim_time
        && sim_time > case.scenario.time_limit + END_MARGIN
    {
        violations.push(record(Violation::OverTimeLimit {
            sim_time,
            limit: case.scenario.time_limit,
        }));
    }
    if let (Some(Ending::Failed), Some(tree)) = (ending, tree) {
        let mut faulted = injected.iter().flat_map(|f| &case.groups[f.process]);
        // The runtime's *agent down*, or the operator's own word for it (`pos is down`).
        let names_down = faulted.any(|a| {
            tree.contains(&format!("agent `{a}` is down")) || tree.contains(&format!("{a} is down"))
        });
        // The scenario's own faults are checked against the record: each failure
        // explained by one (`record_invariants`).
        if !names_down && case.scenario.faults.is_empty() {
            violations.push(ProcessViolation::FailureNamesNoFault(tree.to_string()));
        }
    }
    (ending, violations)
}

/// Runs case `seed` and checks it; prints the processes' output when it broke one.
fn run(seed: u64) -> MissionReport {
    let began = Instant::now();
    let case = case(seed);
    let others: Vec<(&'static str, String)> = (1..PROCESSES)
        .map(|p| (NAMES[p], case.groups[p].join(",")))
        .collect();
    let others: Vec<(&'static str, &str)> = others.iter().map(|(n, a)| (*n, a.as_str())).collect();
    let mut mission = Mission::start_with(
        &format!("campaign-{seed}"),
        case.scenario.name,
        &["--seed".to_string(), seed.to_string()],
        &case.groups[0].join(","),
        &others,
    );
    let mut report = MissionReport {
        case,
        injected: Vec::new(),
        ending: None,
        violations: Vec::new(),
        after_drop: Vec::new(),
        wall: Duration::ZERO,
    };
    let stdout = fly(&mut mission, &mut report);
    if !report.violations.is_empty() {
        eprintln!("--- robot stdout ---\n{stdout}\n{}", mission.logs());
    }
    report.wall = began.elapsed();
    report
}

/// Flies `report`'s case on `mission` and checks it into `report`; the robot's stdout.
fn fly(mission: &mut Mission, report: &mut MissionReport) -> String {
    let case = report.case.clone();
    let mut t0 = None;
    mission.robot.wait_line(STARTUP_LIMIT, |l| {
        if let Some(t) = progress_time(l) {
            t0 = Some(t);
        }
        t0.is_some()
    });
    let Some(t0) = t0 else {
        report.violations.push(ProcessViolation::NeverStarted);
        return String::new();
    };
    let began = Instant::now();
    report.injected = inject(&case, mission, began, t0);

    let robot_limit =
        Duration::from_secs_f64((case.scenario.time_limit + END_MARGIN - t0) / TIME_SCALE)
            + ROBOT_END_SLACK;
    let status = mission
        .robot
        .wait_exit(robot_limit.saturating_sub(began.elapsed()));
    let Some(status) = status else {
        report.violations.push(ProcessViolation::RobotDidNotEnd);
        return String::new();
    };
    let stdout = mission.robot.stdout();
    let (ending, violations) = verdict(&case, &report.injected, status.code(), &stdout);
    report.ending = ending;
    report.violations.extend(violations);

    let killed = |p: usize| {
        (report.injected.iter()).any(|f| f.process == p && f.kind == ProcessFaultKind::Killed)
    };
    let dropped = |p: usize| {
        (report.injected.iter())
            .any(|f| f.process == p && matches!(f.kind, ProcessFaultKind::LinkDropped { .. }))
    };
    let others_until = Instant::now() + OTHERS_END_LIMIT;
    let mut records: Vec<(usize, Option<Vec<Record>>)> = vec![(0, mission.trace(NAMES[0]))];
    for (p, &name) in NAMES.iter().enumerate().skip(1) {
        if killed(p) {
            continue;
        }
        let process = &mut mission.others[p - 1];
        match process.wait_exit(others_until.saturating_duration_since(Instant::now())) {
            None => report.violations.push(ProcessViolation::LeftRunning(name)),
            Some(status) if matches!(status.code(), Some(0 | 1)) => {
                records.push((p, mission.trace(name)));
            }
            Some(status) => report.violations.push(ProcessViolation::Crashed {
                process: name,
                code: status.code(),
            }),
        }
        if dropped(p) {
            let heard = mission.others[p - 1]
                .stderr()
                .iter()
                .any(|l| l.starts_with("the mission ended"));
            report.after_drop.push(if heard {
                "heard the end"
            } else {
                "found the robot gone"
            });
        }
    }
    let on_mission_clock = explaining(&case, &report.injected);
    // A cause chain may cross processes (a conflict negotiated by another process's
    // agent, a failing agent's failure recorded where it runs): every survivor's
    // record is the context of each.
    let every_record: Vec<Record> = (records.iter())
        .filter_map(|(_, r)| r.as_ref())
        .flatten()
        .cloned()
        .collect();
    for (p, records) in &records {
        let Some(records) = records else {
            report.violations.push(ProcessViolation::NoTrace(NAMES[*p]));
            continue;
        };
        let scenario = if dropped(*p) {
            explaining_dropped(&case, *p)
        } else {
            on_mission_clock.clone()
        };
        let mut found = record_invariants(&scenario, records, &every_record, &[]);
        if dropped(*p) {
            found.retain(
                |v| !matches!(v, Violation::Unexplained { cause, .. } if server_gone(cause)),
            );
        }
        report
            .violations
            .extend(found.into_iter().map(|violation| ProcessViolation::Record {
                process: NAMES[*p],
                violation,
            }));
    }
    stdout
}

fn report_line(r: &MissionReport) -> String {
    let mut out = format!(
        "seed {} ({}, agents {:?}, faults drawn {:?}, injected {:?}): {:?}",
        r.case.seed, r.case.scenario.name, r.case.groups, r.case.faults, r.injected, r.ending
    );
    for v in &r.violations {
        let _ = write!(out, "\n  violation: {v}");
    }
    let _ = write!(out, "\n  replay: {}", replay_command(r.case.seed));
    out
}

/// The figures of a campaign.
#[derive(Debug, Default)]
struct Tally {
    missions: usize,
    per_scenario: BTreeMap<&'static str, usize>,
    drawn: BTreeMap<&'static str, usize>,
    injected: BTreeMap<&'static str, usize>,
    endings: BTreeMap<String, usize>,
    after_drop: BTreeMap<&'static str, usize>,
    violations: usize,
    failing_seeds: Vec<u64>,
    /// The longest mission, real seconds (start to the last process's end), and its seed.
    longest: Option<(f64, u64)>,
}

impl Tally {
    fn add(&mut self, r: &MissionReport) {
        self.missions += 1;
        *self.per_scenario.entry(r.case.scenario.name).or_default() += 1;
        for f in &r.case.faults {
            *self.drawn.entry(f.kind.name()).or_default() += 1;
        }
        for f in &r.injected {
            *self.injected.entry(f.kind.name()).or_default() += 1;
        }
        *self.endings.entry(format!("{:?}", r.ending)).or_default() += 1;
        for how in &r.after_drop {
            *self.after_drop.entry(how).or_default() += 1;
        }
        if !r.violations.is_empty() {
            self.violations += r.violations.len();
            self.failing_seeds.push(r.case.seed);
        }
        let wall = r.wall.as_secs_f64();
        if self.longest.is_none_or(|(w, _)| wall > w) {
            self.longest = Some((wall, r.case.seed));
        }
    }
}

/// Runs the cases of `seeds` one after the other, prints the tally, and fails with
/// every case that broke an invariant.
fn campaign(seeds: impl IntoIterator<Item = u64>) -> Tally {
    let began = Instant::now();
    let mut tally = Tally::default();
    let mut broken = Vec::new();
    for seed in seeds {
        let report = run(seed);
        tally.add(&report);
        eprintln!("{}", report_line(&report));
        if !report.violations.is_empty() {
            broken.push(report_line(&report));
        }
    }
    eprintln!(
        "{} missions in {:.1} s of wall time\n{tally:#?}",
        tally.missions,
        began.elapsed().as_secs_f64()
    );
    assert!(broken.is_empty(), "{}", broken.join("\n"));
    tally
}

#[test]
fn a_few_missions_under_a_kill_and_a_dropped_link_keep_every_invariant() {
    let tally = campaign(SHORT_SEEDS);
    assert_eq!(tally.injected.get("process killed"), Some(&1), "{tally:#?}");
    assert_eq!(tally.injected.get("link dropped"), Some(&1), "{tally:#?}");
}

#[test]
#[ignore = "the soak: 50 missions over three processes, real time (`--release`, minutes)"]
fn fifty_missions_over_three_processes_under_process_faults_keep_every_invariant() {
    let tally = campaign(0..MISSIONS);
    assert_eq!(tally.per_scenario.len(), SCENARIO_NAMES.len(), "{tally:#?}");
}

#[test]
#[ignore = "replays the case ROAR_FAULT_SEED names"]
fn replay_one_seed() {
    let seed = common::replayed_seed();
    campaign([seed]);
}

#[test]
fn the_same_seed_draws_the_same_case_and_the_draws_cover_every_fault() {
    assert_eq!(case(7), case(7));
    let cases: Vec<ProcessCase> = (0..MISSIONS).map(case).collect();
    for c in &cases {
        let mut agents: Vec<&str> = c.groups.concat();
        agents.sort_unstable();
        let mut all = AGENT_NAMES.to_vec();
        all.sort_unstable();
        assert_eq!(agents, all, "seed {}: every agent in one process", c.seed);
        assert!(c.groups.iter().all(|g| !g.is_empty()), "{c:?}");
        assert!(c.faults.iter().all(|f| f.process != 0), "{c:?}");
    }
    let kinds: std::collections::BTreeSet<&str> = (cases.iter())
        .flat_map(|c| c.faults.iter().map(|f| f.kind.name()))
        .collect();
    assert_eq!(kinds.len(), 2, "{kinds:?}");
    let splits: std::collections::BTreeSet<String> =
        cases.iter().map(|c| format!("{:?}", c.groups)).collect();
    assert!(splits.len() > 45, "{} distinct splits of 50", splits.len());
    for seed in SHORT_SEEDS {
        let c = case(seed);
        assert_eq!(c.faults.len(), 1, "{c:?}");
    }
    let short: Vec<&str> = SHORT_SEEDS
        .iter()
        .map(|s| case(*s).faults[0].kind.name())
        .collect();
    assert_eq!(short, ["process killed", "link dropped"]);
}

/// Found by the campaign: p2's link dropped at 6.4 s (stereo and 3DMap), p1 killed at
/// 28 s; the mission failed, and the robot's record was taken with travmap's
/// `from_stereo_depth` (in the robot's process) still ending, its constraint on stereo
/// released but its teardown not over (fixed: the mission's end waits for the recipe
/// runs still ending, up to `releases_land`). Met once in 50 missions, a race of the
/// real clock: ignored, as the campaign it belongs to.
#[test]
#[ignore = "a replay on the real clock (seed 13 of the campaign)"]
fn seed_13_a_dropped_link_then_a_kill_leave_no_recipe_run_open() {
    campaign([13]);
}
