//! The rover's agents split over three processes on loopback, over Zenoh
//! (`--transport zenoh`): the `stereo-failure` scenario ends as in one process, and a
//! process killed mid-mission is an *agent down* that ends the mission cleanly (the
//! specs have no recipe for driving on rough ground without 3DPath).
//!
//! Every child is killed when its guard drops, and every wait is bounded, so a failing
//! test never leaves processes behind nor hangs. Ports are taken free from the OS and
//! multicast scouting is off: nothing leaves loopback.
#![cfg(feature = "zenoh")]

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use roar_runtime::record::{Event, Record};

/// How long one whole mission may take, real time.
const MISSION_DEADLINE: Duration = Duration::from_secs(60);

/// A child process, killed when dropped; its stderr lines arrive on `lines`.
struct Rover {
    name: &'static str,
    child: Child,
    lines: mpsc::Receiver<String>,
    stderr: Vec<String>,
}

impl Rover {
    fn start(name: &'static str, args: &[String]) -> Rover {
        let mut child = match Command::new(env!("CARGO_BIN_EXE_roar-rover"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
        {
            Ok(child) => child,
            Err(e) => panic!("{name}: the roar-rover binary runs: {e}"),
        };
        let (tx, lines) = mpsc::channel();
        if let Some(stderr) = child.stderr.take() {
            std::thread::spawn(move || {
                for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                    if tx.send(line).is_err() {
                        break;
                    }
                }
            });
        }
        Rover {
            name,
            child,
            lines,
            stderr: Vec::new(),
        }
    }

    fn drain(&mut self) {
        self.stderr.extend(self.lines.try_iter());
    }

    /// Waits until a stderr line satisfies `pred`, at most `limit`.
    fn wait_line(&mut self, limit: Duration, pred: impl Fn(&str) -> bool) -> bool {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            match self.lines.recv_timeout(Duration::from_millis(100)) {
                Ok(line) => {
                    let hit = pred(&line);
                    self.stderr.push(line);
                    if hit {
                        return true;
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => return false,
            }
        }
        false
    }

    /// Its exit status within `limit`, or `None` (it is then killed on drop).
    fn wait_exit(&mut self, limit: Duration) -> Option<ExitStatus> {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            if let Ok(Some(status)) = self.child.try_wait() {
                self.drain();
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        None
    }

    fn stdout(&mut self) -> String {
        let mut out = String::new();
        if let Some(mut stdout) = self.child.stdout.take() {
            let _ = std::io::Read::read_to_string(&mut stdout, &mut out);
        }
        out
    }

    fn log(&mut self) -> String {
        self.drain();
        format!("--- {} stderr ---\n{}", self.name, self.stderr.join("\n"))
    }
}

impl Drop for Rover {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn free_port() -> u16 {
    match TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()) {
        Ok(addr) => addr.port(),
        Err(e) => panic!("a free loopback port: {e}"),
    }
}

fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("multiprocess")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("cannot create {}: {e}", dir.display());
    }
    dir
}

fn records(path: &Path) -> Vec<Record> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Three processes of one mission: the robot's with `robot_agents`, then one per
/// group of `others`, each listening on its own port and connecting to the earlier
/// ones (a full mesh of peers).
struct Mission {
    robot: Rover,
    others: Vec<Rover>,
    dir: PathBuf,
}

impl Mission {
    fn start(
        test: &str,
        scenario: &str,
        robot_agents: &str,
        others: &[(&'static str, &str)],
    ) -> Mission {
        let dir = scratch(test);
        let system = format!("{test}-{}", std::process::id());
        let mut listening: Vec<String> = Vec::new();
        let mut start = |name: &'static str, agents: &str, robot: bool| {
            let listen = endpoint(free_port());
            let mut args: Vec<String> = [
                "--transport",
                "zenoh",
                "--scenario",
                scenario,
                "--system",
                &system,
                "--agents",
                agents,
                "--listen",
                &listen,
                "--time-scale",
                "10",
                "--wait-agents",
                "20",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect();
            for peer in &listening {
                args.extend(["--connect".to_string(), peer.clone()]);
            }
            args.extend([
                "--trace".to_string(),
                dir.join(format!("{name}.jsonl")).display().to_string(),
            ]);
            if robot {
                args.extend([
                    "--robot".to_string(),
                    "--report".to_string(),
                    dir.join("report.svg").display().to_string(),
                ]);
            }
            listening.push(listen);
            Rover::start(name, &args)
        };
        let robot = start("robot", robot_agents, true);
        let others = others
            .iter()
            .map(|(name, agents)| start(name, agents, false))
            .collect();
        Mission { robot, others, dir }
    }

    fn logs(&mut self) -> String {
        let mut out = self.robot.log();
        for o in &mut self.others {
            out.push('\n');
            out.push_str(&o.log());
        }
        out
    }
}

#[test]
fn stereo_failure_across_three_processes_ends_as_in_one() {
    let mut m = Mission::start(
        "stereo-failure",
        "stereo-failure",
        "pos,nav,control",
        &[
            ("maps", "3DMap,2DMap,stereo,laser2D,travmap"),
            ("paths", "3DPath,2DPath,targetPos"),
        ],
    );
    let status = m.robot.wait_exit(MISSION_DEADLINE);
    let stdout = m.robot.stdout();
    let others: Vec<Option<ExitStatus>> = m
        .others
        .iter_mut()
        .map(|o| o.wait_exit(Duration::from_secs(10)))
        .collect();
    let logs = m.logs();
    assert_eq!(status.and_then(|s| s.code()), Some(0), "{stdout}\n{logs}");
    for status in &others {
        assert_eq!(status.and_then(|s| s.code()), Some(0), "{logs}");
    }
    // As in one process (tests/scenario_stereo_failure.rs): the goal, one fault, pos
    // from the 3D strategy on stereo to the 2D one on laser2D, stereo's over-exposure
    // the cause.
    assert!(
        stdout.starts_with("mission succeeded: goal reached"),
        "{stdout}"
    );
    assert!(stdout.contains("1 fault transition(s)"), "{stdout}");
    let strategies = stdout
        .lines()
        .find(|l| l.starts_with("strategies:"))
        .unwrap_or_default();
    let on_stereo = strategies.find("3DPath_reach_goal via 3DMap<-stereo");
    let on_laser = strategies.find("2DPath_reach_goal_without_stereo via 2DMap<-laser2D");
    assert!(
        matches!((on_stereo, on_laser), (Some(a), Some(b)) if a < b),
        "{stdout}"
    );
    assert!(
        stdout.contains("pos: 3DPath_reach_goal failed, 2DPath_reach_goal_without_stereo chosen"),
        "{stdout}"
    );

    // pos (robot process) sends 2DMap its constraint with stereo in the error context;
    // 2DMap (maps process) says why it did not take stereo.
    let robot = records(&m.dir.join("robot.jsonl"));
    let avoid = robot.iter().find_map(|r| match &r.event {
        Event::ConstraintSent { to, avoid, .. } if to == "2DMap" && !avoid.is_empty() => {
            Some(avoid.clone())
        }
        _ => None,
    });
    assert_eq!(avoid, Some(vec!["stereo".to_string()]));
    let cause = robot.iter().find_map(|r| match &r.event {
        Event::RecipeEnded {
            recipe,
            failure: Some(f),
            ..
        } if r.agent == "pos" && recipe == "3DPath_reach_goal" => Some(f.to_string()),
        _ => None,
    });
    assert!(
        cause
            .as_deref()
            .is_some_and(|c| c.contains("stereo::Overexposed")),
        "{cause:?}"
    );
    let maps = records(&m.dir.join("maps.jsonl"));
    let on_laser = maps.iter().find(|r| {
        matches!(&r.event, Event::RecipeChosen { recipe, .. }
            if r.agent == "2DMap" && recipe == "segments_from_laser")
    });
    let why_not_stereo = on_laser.and_then(|r| match &r.event {
        Event::RecipeChosen { rejected, .. } => Some(rejected.clone()),
        _ => None,
    });
    // Every process stamps its records in the mission's simulated time: the switch
    // comes after the fault (30 s), a few seconds late over the wire at 10x.
    let at = on_laser.map_or(0.0, |r| r.at_us as f64 / 1e6);
    assert!((30.0..45.0).contains(&at), "2DMap on laser2D at {at} s");
    assert_eq!(
        why_not_stereo,
        Some(vec![(
            "segments_from_stereo".to_string(),
            "constrains failing agent stereo".to_string()
        )])
    );
}

#[test]
fn a_process_killed_mid_mission_is_an_agent_down_and_the_mission_ends_cleanly() {
    let mut m = Mission::start(
        "killed",
        "rough",
        "pos,nav,control,2DPath,targetPos",
        &[
            ("maps", "3DMap,2DMap,stereo,laser2D,travmap"),
            ("3dpath", "3DPath"),
        ],
    );
    // Mid-mission: pos drives on 3DPath's arcs over the rough band.
    let driving = m.robot.wait_line(MISSION_DEADLINE, |l| {
        l.contains("strategy 3DPath_reach_goal via 3DMap<-stereo")
    });
    assert!(driving, "{}", m.logs());
    if let Err(e) = m.others[1].child.kill() {
        panic!("cannot kill the 3DPath process: {e}");
    }
    let status = m.robot.wait_exit(MISSION_DEADLINE);
    let stdout = m.robot.stdout();
    let maps = m.others[0].wait_exit(Duration::from_secs(10));
    let logs = m.logs();
    assert!(status.is_some(), "the robot process ends\n{logs}");
    assert!(
        maps.is_some(),
        "the maps process ends with the mission\n{logs}"
    );
    // What depended on 3DPath learnt it is down.
    let robot = records(&m.dir.join("robot.jsonl"));
    let down = robot.iter().any(|r| match &r.event {
        Event::RecipeEnded {
            failure: Some(f), ..
        } => f.to_string().contains("agent `3DPath` is down"),
        _ => false,
    });
    assert!(down, "{stdout}\n{logs}");
    // No recipe of pos goes on without 3DPath on rough ground (their Pre name other
    // failures): the mission fails at once, with the cause in its tree, and the other
    // process hears that it ended.
    assert_eq!(status.and_then(|s| s.code()), Some(1), "{stdout}\n{logs}");
    assert!(
        stdout.starts_with("mission FAILED: goal not reached"),
        "{stdout}"
    );
    let tree = stdout.split("failure tree:").nth(1).unwrap_or_default();
    assert!(tree.contains("3DPath: agent `3DPath` is down"), "{stdout}");
    assert!(
        tree.contains("no recipe left for task reach_goal"),
        "{stdout}"
    );
    assert_eq!(maps.and_then(|s| s.code()), Some(1), "{logs}");
    assert!(logs.contains("the mission ended: mission FAILED"), "{logs}");
}
