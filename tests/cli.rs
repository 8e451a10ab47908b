//! The mission CLI as a user runs it: the root binary, its exit codes, its files.

use std::path::PathBuf;
use std::process::{Command, Output};

use roar_rover::mission::SCENARIO_NAMES;
use roar_rover::report::svg::check_well_formed;
use roar_runtime::{MISSION, Recorder};

fn rover(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_roar-rover"))
        .args(args)
        .output();
    match out {
        Ok(out) => out,
        Err(e) => panic!("the roar-rover binary runs: {e}"),
    }
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("cannot create {}: {e}", dir.display());
    }
    dir
}

#[test]
fn list_scenarios_names_every_scenario_with_its_summary() {
    let out = rover(&["--list-scenarios"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let names: Vec<&str> = stdout
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(names, SCENARIO_NAMES);
    assert!(
        stdout.lines().all(|l| l.split_whitespace().count() > 3),
        "{stdout}"
    );
}

#[test]
fn an_unknown_scenario_is_a_usage_error_naming_the_valid_ones() {
    let out = rover(&["--scenario", "moon-landing"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("moon-landing"), "{stderr}");
    assert!(stderr.contains("stereo-failure"), "{stderr}");
    assert!(out.stdout.is_empty());
}

#[test]
fn bad_options_are_usage_errors_and_help_is_not() {
    assert_eq!(rover(&["--seed", "minus-one"]).status.code(), Some(2));
    assert_eq!(rover(&["--time-limit", "-3"]).status.code(), Some(2));
    assert_eq!(rover(&["--frobnicate"]).status.code(), Some(2));
    let help = rover(&["--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(text(&help.stdout).contains("--scenario"));
}

#[test]
fn a_mission_writes_its_trace_and_its_report() {
    let dir = scratch("reach");
    let (trace, report) = (dir.join("reach.jsonl"), dir.join("out/reach.svg"));
    let timeline = dir.join("reach.txt");
    let out = rover(&[
        "--scenario",
        "reach",
        "--seed",
        "3",
        "--trace",
        &trace.to_string_lossy(),
        "--timeline",
        &timeline.to_string_lossy(),
        "--report",
        &report.to_string_lossy(),
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(
        stdout.starts_with("mission succeeded: goal reached"),
        "{stdout}"
    );
    assert!(
        stderr.contains(&format!("report written to {}", report.display())),
        "{stderr}"
    );
    // Off a terminal, progress is plain lines, never redrawn in place.
    assert!(!stderr.contains('\r'));
    assert!(stderr.contains("goal in"), "{stderr}");

    let records =
        match Recorder::read_json_lines(&std::fs::read_to_string(&trace).unwrap_or_default()) {
            Ok(records) => records,
            Err(e) => panic!("the trace is JSON lines of records: {e}"),
        };
    assert!(!records.is_empty());
    assert!(records.windows(2).all(|w| w[0].seq < w[1].seq));
    let mut agents: Vec<&str> = records.iter().map(|r| r.agent.as_str()).collect();
    agents.sort();
    agents.dedup();
    assert!(
        agents.contains(&MISSION) && agents.contains(&"pos"),
        "{agents:?}"
    );

    // The timeline is the trace's records as text, the mission's request first.
    let text = std::fs::read_to_string(&timeline).unwrap_or_default();
    assert_eq!(text, roar_runtime::timeline::timeline(&records));
    assert!(
        text.lines()
            .next()
            .is_some_and(|l| l.contains("mission") && l.contains("make")),
        "{text}"
    );

    let svg = std::fs::read_to_string(&report).unwrap_or_default();
    assert_eq!(check_well_formed(&svg), Ok(()));
    assert!(svg.contains("scenario reach (seed 3)"));
    for agent in agents {
        assert!(
            svg.contains(&format!(">{agent}</text>")),
            "the report draws {agent}"
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_report_bytes() {
    let dir = scratch("determinism");
    let report = |name: &str| {
        let path = dir.join(name);
        let out = rover(&[
            "--scenario",
            "reach",
            "--seed",
            "5",
            "--report",
            &path.to_string_lossy(),
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        std::fs::read(&path).unwrap_or_default()
    };
    let (a, b) = (report("a.svg"), report("b.svg"));
    assert!(!a.is_empty());
    assert!(a == b, "two runs with seed 5 drew different reports");
}

#[test]
fn a_failed_mission_exits_1_and_prints_its_failure_tree() {
    let dir = scratch("failed");
    let report = dir.join("failed.svg");
    let out = rover(&[
        "--scenario",
        "reach",
        "--time-limit",
        "3",
        "--report",
        &report.to_string_lossy(),
    ]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.starts_with("mission FAILED: goal not reached"),
        "{stdout}"
    );
    assert!(stdout.contains("failure tree:"), "{stdout}");
    assert!(stdout.contains("time limit"), "{stdout}");
    // The report is written even when the mission fails.
    let svg = std::fs::read_to_string(&report).unwrap_or_default();
    assert_eq!(check_well_formed(&svg), Ok(()));
    assert!(svg.contains("mission FAILED"));
}

#[test]
fn an_unwritable_report_is_an_error_not_a_panic() {
    let dir = scratch("unwritable");
    // A directory where the file should be.
    let out = rover(&["--scenario", "reach", "--report", &dir.to_string_lossy()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("cannot write"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn options_of_several_processes_need_zenoh_and_bad_values_are_refused() {
    usage_errors(&[
        (
            &["--agents", "pos,nav"][..],
            "--agents needs --transport zenoh",
        ),
        (&["--robot"][..], "--robot needs --transport zenoh"),
        (
            &["--connect", "tcp/127.0.0.1:7447"][..],
            "--connect needs --transport zenoh",
        ),
        (
            &["--time-scale", "10"][..],
            "--time-scale needs --transport zenoh",
        ),
        (
            &["--allow-clients"][..],
            "--allow-clients needs --transport zenoh",
        ),
        (
            &["--transport", "zenoh", "--time-scale", "0"][..],
            "--time-scale must be a positive number",
        ),
        (
            &["--robot-endpoint", "tcp/127.0.0.1:1"][..],
            "--robot-endpoint",
        ),
        (&["--transport", "zenoh", "--agents", "pos,arm"][..], "arm"),
        (&["--transport", "carrier-pigeon"][..], "carrier-pigeon"),
    ]);
}

/// Each of `cases` (arguments, what stderr says) exits 2 with that message and prints
/// nothing on stdout.
fn usage_errors(cases: &[(&[&str], &str)]) {
    for (args, says) in cases {
        let out = rover(args);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
}

#[test]
fn monitor_options_that_cannot_work_are_usage_errors() {
    usage_errors(&[
        (
            &["--monitor", "0.0.0.0:8080"][..],
            "--monitor 0.0.0.0:8080 would show the mission to other machines",
        ),
        (&["--monitor", "localhost"][..], "localhost"),
        (&["--monitor-allow-remote"][..], "--monitor"),
        (
            &["--monitor", "127.0.0.1:0", "--transport", "zenoh"][..],
            "--monitor watches a mission whose agents all run here",
        ),
        (
            &["--monitor", "127.0.0.1:0", "--time-scale", "0"][..],
            "--time-scale must be a positive number",
        ),
    ]);
}

#[test]
fn a_monitor_on_an_address_in_use_is_a_usage_error() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("a port");
    let addr = taken.local_addr().expect("an address").to_string();
    let out = rover(&["--scenario", "reach", "--monitor", &addr]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!("cannot listen on {addr}")),
        "{stderr}"
    );
}

#[cfg(not(feature = "zenoh"))]
#[test]
fn without_the_zenoh_feature_the_transport_is_a_usage_error_that_says_how_to_build_it() {
    let out = rover(&["--transport", "zenoh"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("--features zenoh"),
        "{}",
        text(&out.stderr)
    );
}

#[cfg(feature = "zenoh")]
#[test]
fn an_agent_process_that_never_sees_the_robot_gives_up_in_bounded_time() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or(1);
    let system = format!("lonely-{}", std::process::id());
    let started = std::time::Instant::now();
    let out = rover(&[
        "--transport",
        "zenoh",
        "--system",
        &system,
        "--agents",
        "3DPath",
        "--listen",
        &format!("tcp/127.0.0.1:{port}"),
        "--wait-agents",
        "1",
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no robot process seen"), "{stderr}");
    assert!(started.elapsed() < std::time::Duration::from_secs(20));
}
