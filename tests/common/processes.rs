//! The rover binary run as several processes of one mission over Zenoh on loopback
//! (`--transport zenoh`), for tests/multiprocess.rs and tests/multiprocess_campaign.rs.
//!
//! Every child is killed when its guard drops, and every wait is bounded, so a failing
//! test never leaves processes behind nor hangs. Ports are taken free from the OS and
//! multicast scouting is off: nothing leaves loopback.

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use roar_runtime::record::Record;

/// The time scale of every process: simulated seconds per real second.
pub const TIME_SCALE: f64 = 10.0;

/// A process of the rover binary, killed when dropped; its stderr lines arrive on
/// `lines`.
pub struct RoverProcess {
    pub name: &'static str,
    pub child: Child,
    lines: mpsc::Receiver<String>,
    stderr: Vec<String>,
}

impl RoverProcess {
    pub fn start(name: &'static str, args: &[String]) -> RoverProcess {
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
        RoverProcess {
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
    pub fn wait_line(&mut self, limit: Duration, mut pred: impl FnMut(&str) -> bool) -> bool {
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

    /// Its exit status if it has exited (without waiting).
    pub fn exited(&mut self) -> Option<ExitStatus> {
        let status = self.child.try_wait().ok().flatten();
        if status.is_some() {
            self.drain();
        }
        status
    }

    /// Its exit status within `limit`, or `None` (it is then killed on drop).
    pub fn wait_exit(&mut self, limit: Duration) -> Option<ExitStatus> {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            if let Some(status) = self.exited() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        None
    }

    /// Sends `signal` (`"STOP"`, `"CONT"`) with the system's `kill`: std can send only
    /// SIGKILL ([`Child::kill`]), and one command is lighter than a dependency on libc.
    pub fn signal(&self, signal: &str) {
        let sent = Command::new("kill")
            .args([format!("-{signal}"), self.child.id().to_string()])
            .status();
        match sent {
            Ok(status) if status.success() => {}
            other => panic!("kill -{signal} {}: {other:?}", self.name),
        }
    }

    pub fn stdout(&mut self) -> String {
        let mut out = String::new();
        if let Some(mut stdout) = self.child.stdout.take() {
            let _ = std::io::Read::read_to_string(&mut stdout, &mut out);
        }
        out
    }

    /// Its stderr so far.
    pub fn stderr(&mut self) -> &[String] {
        self.drain();
        &self.stderr
    }

    pub fn log(&mut self) -> String {
        self.drain();
        format!("--- {} stderr ---\n{}", self.name, self.stderr.join("\n"))
    }
}

impl Drop for RoverProcess {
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

/// An empty directory of its own for test `name`, under the target's scratch space.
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

/// The records of a `--trace` file; `None` when it was not written.
pub fn trace(path: &Path) -> Option<Vec<Record>> {
    let text = std::fs::read_to_string(path).ok()?;
    Some(
        text.lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect(),
    )
}

/// The processes of one mission: the robot's with its agents, then one per group of
/// the others, each listening on its own port and connecting to the earlier ones (a
/// full mesh of peers). Each writes its trace to `<dir>/<name>.jsonl`.
pub struct Mission {
    pub robot: RoverProcess,
    pub others: Vec<RoverProcess>,
    pub dir: PathBuf,
}

impl Mission {
    /// Mission `test` of `scenario`, its agents split as `robot_agents` and `others`.
    pub fn start(
        test: &str,
        scenario: &str,
        robot_agents: &str,
        others: &[(&'static str, &str)],
    ) -> Mission {
        Mission::start_with(test, scenario, &[], robot_agents, others)
    }

    /// The same, with `extra` arguments for every process (e.g. `--seed`).
    pub fn start_with(
        test: &str,
        scenario: &str,
        extra: &[String],
        robot_agents: &str,
        others: &[(&'static str, &str)],
    ) -> Mission {
        let dir = scratch(test);
        let system = format!("{test}-{}", std::process::id());
        let scale = TIME_SCALE.to_string();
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
                &scale,
                "--wait-agents",
                "20",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect();
            args.extend(extra.iter().cloned());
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
            RoverProcess::start(name, &args)
        };
        let robot = start("robot", robot_agents, true);
        let others = others
            .iter()
            .map(|(name, agents)| start(name, agents, false))
            .collect();
        Mission { robot, others, dir }
    }

    /// The trace of process `name`; `None` when it wrote none.
    pub fn trace(&self, name: &str) -> Option<Vec<Record>> {
        trace(&self.dir.join(format!("{name}.jsonl")))
    }

    /// The records of process `name` (none when it wrote no trace).
    pub fn records(&self, name: &str) -> Vec<Record> {
        self.trace(name).unwrap_or_default()
    }

    pub fn logs(&mut self) -> String {
        let mut out = self.robot.log();
        for o in &mut self.others {
            out.push('\n');
            out.push_str(&o.log());
        }
        out
    }
}
