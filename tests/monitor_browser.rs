//! The live monitor in a real browser: headless Chromium loads the page of a running
//! rover (`--monitor`) and the test reads what the page shows through Chromium's
//! DevTools protocol. It needs `chromium` on the PATH (`.ci/run` installs the Debian
//! package when it is missing) and fails without it.
//!
//! The page is watched from inside: a `MutationObserver` installed once the page is
//! loaded keeps every constraint graph it drew (the edges' titles), so that a state
//! shown for a few frames is not missed between two reads.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, ChildStderr, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use roar_rover::cli::AGENT_NAMES;
use serde_json::{Value, json};

/// Kills the process when dropped (a failing test leaves nothing running).
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("monitor-browser-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    dir
}

/// The lines of `stderr`, on a channel (read on a thread of their own).
fn lines_of(stderr: ChildStderr) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// The first line of `lines` containing `marker`, within `patience`.
fn wait_line(
    lines: &mpsc::Receiver<String>,
    marker: &str,
    patience: Duration,
    who: &str,
) -> String {
    let deadline = Instant::now() + patience;
    let mut seen = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(line) if line.contains(marker) => return line,
            Ok(line) => seen.push(line),
            Err(_) => panic!("{who} never said {marker:?}; it said:\n{}", seen.join("\n")),
        }
    }
}

/// Simulated seconds per real second: slow enough that the page, loaded a second or two
/// after the mission started, sees the 3D strategy before the glare (30 s simulated).
const TIME_SCALE: &str = "5";

/// The rover flying `scenario` with its monitor on a free port: the process and the
/// page's address.
fn rover(scenario: &str, dir: &std::path::Path) -> (Running, String, mpsc::Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_roar-rover"))
        .args([
            "--scenario",
            scenario,
            "--monitor",
            "127.0.0.1:0",
            "--time-scale",
            TIME_SCALE,
        ])
        .arg("--report")
        .arg(dir.join("report.svg"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the rover starts");
    let lines = lines_of(child.stderr.take().expect("stderr"));
    let child = Running(child);
    let line = wait_line(&lines, "monitor on ", Duration::from_secs(30), "the rover");
    let url = line
        .split_once("monitor on ")
        .map(|(_, url)| url.trim().to_string())
        .expect("an address");
    (child, url, lines)
}

/// Headless Chromium on `url`, and the DevTools connection to its page.
struct Browser {
    _chromium: Running,
    page: tungstenite::WebSocket<TcpStream>,
    next_id: u64,
}

impl Browser {
    fn open(url: &str, dir: &std::path::Path) -> Browser {
        let spawned = Command::new("chromium")
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--remote-debugging-port=0",
                "--window-size=1400,1600",
            ])
            .arg(format!(
                "--user-data-dir={}",
                dir.join("chromium").display()
            ))
            .arg(url)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn();
        let mut child = match spawned {
            Ok(child) => child,
            Err(e) => panic!(
                "cannot start chromium ({e}): this test needs the browser \
                 (`apt-get install -y chromium`; .ci/run installs it)"
            ),
        };
        let lines = lines_of(child.stderr.take().expect("stderr"));
        let chromium = Running(child);
        let line = wait_line(
            &lines,
            "DevTools listening on ws://",
            Duration::from_secs(30),
            "chromium",
        );
        let port: u16 = line
            .split("ws://127.0.0.1:")
            .nth(1)
            .and_then(|rest| rest.split('/').next())
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("no port in {line:?}"));
        // The page's own DevTools endpoint.
        let targets = http_get(port, "/json/list");
        let targets: Value = serde_json::from_str(&targets).expect("targets as JSON");
        let ws = targets
            .as_array()
            .and_then(|t| {
                t.iter()
                    .find(|t| t["type"] == "page" && t["url"].as_str() == Some(url))
            })
            .and_then(|t| t["webSocketDebuggerUrl"].as_str())
            .unwrap_or_else(|| panic!("no page among {targets}"))
            .to_string();
        let stream = TcpStream::connect(("127.0.0.1", port)).expect("connects to chromium");
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .expect("a timeout");
        let (page, _) = tungstenite::client(ws.as_str(), stream).expect("a DevTools session");
        Browser {
            _chromium: chromium,
            page,
            next_id: 1,
        }
    }

    /// The value of the script `expression` in the page.
    fn eval(&mut self, expression: &str) -> Value {
        let params = json!({ "expression": expression, "returnByValue": true });
        let result = self.call("Runtime.evaluate", params);
        if let Some(e) = result.get("exceptionDetails") {
            panic!("{expression} threw: {e}");
        }
        result["result"]["value"].clone()
    }

    /// The result of the DevTools `method`.
    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let call = json!({ "id": id, "method": method, "params": params });
        self.page
            .send(tungstenite::Message::text(call.to_string()))
            .expect("sends to chromium");
        loop {
            let message = self.page.read().expect("chromium answers");
            let Ok(text) = message.to_text() else {
                continue;
            };
            let answer: Value = serde_json::from_str(text).expect("JSON from chromium");
            if answer["id"] == id {
                if let Some(e) = answer.get("error") {
                    panic!("{method} failed: {e}");
                }
                return answer["result"].clone();
            }
        }
    }

    /// Reads `expression` until `done` holds on its value (at most `patience`).
    fn until(
        &mut self,
        what: &str,
        expression: &str,
        patience: Duration,
        done: impl Fn(&Value) -> bool,
    ) -> Value {
        let deadline = Instant::now() + patience;
        loop {
            let value = self.eval(expression);
            if done(&value) {
                return value;
            }
            if Instant::now() > deadline {
                panic!("the page never showed {what}: last {value}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

/// A GET on chromium's DevTools HTTP endpoint (HTTP/1.1: it answers nothing to 1.0):
/// the body, as long as its `Content-Length` says.
fn http_get(port: u16, path: &str) -> String {
    let mut stream = TcpStream::connect(("127.0.0.1", port)).expect("connects");
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .expect("a timeout");
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    )
    .expect("writes");
    let mut reader = BufReader::new(stream);
    let mut length = 0;
    loop {
        let mut line = String::new();
        reader.read_line(&mut line).expect("a header");
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((name, value)) = line.split_once(':')
            && name.eq_ignore_ascii_case("content-length")
        {
            length = value.trim().parse().expect("a length");
        }
    }
    let mut body = vec![0; length];
    reader.read_exact(&mut body).expect("the body");
    String::from_utf8(body).expect("utf-8")
}

/// Installs the observer that keeps every graph the page drew.
const OBSERVE: &str = r#"(() => {
  window.graphsSeen = [];
  const keep = () => {
    const edges = [...document.querySelectorAll('#graph path title')]
      .map(t => t.textContent.split(':')[0]).sort();
    window.graphsSeen.push(edges);
  };
  new MutationObserver(keep).observe(document.getElementById('graph'), { childList: true });
  keep();
  return true;
})()"#;

const AGENT_CARDS: &str =
    "[...document.querySelectorAll('#agents .agent')].map(a => a.dataset.agent).sort()";
const STATUS: &str = "document.getElementById('status').textContent";
const GRAPHS_SEEN: &str = "window.graphsSeen";
const FAILURES: &str =
    "[...document.querySelectorAll('#failures li.failure')].map(l => l.textContent)";
const NEGOTIATIONS: &str =
    "[...document.querySelectorAll('#negotiations li.negotiation')].map(l => l.textContent)";

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

const PATIENCE: Duration = Duration::from_secs(25);

/// The rover flying `scenario` and a browser on its monitor, once the page shows the
/// rover's agents, with the graph observer installed.
fn watch(scenario: &str) -> (Running, Browser) {
    let dir = scratch(scenario);
    let (rover, url, _lines) = rover(scenario, &dir);
    let mut browser = Browser::open(&url, &dir);
    let mut sorted = AGENT_NAMES.map(String::from).to_vec();
    sorted.sort();
    browser.until("the rover's agents", AGENT_CARDS, PATIENCE, |v| {
        strings(v) == sorted
    });
    assert_eq!(browser.eval(STATUS), "live");
    browser.eval(OBSERVE);
    (rover, browser)
}

fn graphs(v: &Value) -> Vec<Vec<String>> {
    v.as_array()
        .map(|a| a.iter().map(strings).collect())
        .unwrap_or_default()
}

fn has(graph: &[String], edge: &str) -> bool {
    graph.iter().any(|e| e == edge)
}

/// Whether `seen` shows pos on 3DMap on stereo, then pos on 2DMap on laser2D.
fn recovered_after_stereo(seen: &[Vec<String>]) -> bool {
    let on_stereo = seen
        .iter()
        .position(|g| has(g, "3DMap → stereo") && has(g, "pos → 3DMap"));
    on_stereo.is_some_and(|at| {
        seen[at..]
            .iter()
            .any(|g| has(g, "pos → 2DMap") && has(g, "2DMap → laser2D") && !has(g, "pos → 3DMap"))
    })
}

#[test]
fn the_monitor_shows_the_rovers_agents_figure_5s_recovery_and_figure_6s_negotiation() {
    // Figure 5: 3D navigation on stereo, the bench blinded, pos on 2DMap fed by laser2D.
    let (rover, mut browser) = watch("stereo-failure");
    browser.until(
        "pos on 3DMap on stereo, then on 2DMap on laser2D",
        GRAPHS_SEEN,
        PATIENCE,
        |v| recovered_after_stereo(&graphs(v)),
    );
    browser.until(
        "pos's failure on the blinded bench",
        FAILURES,
        PATIENCE,
        |v| {
            strings(v).iter().any(|f| {
                f.contains("pos: recipe 3DPath_reach_goal") && f.contains("stereo::Overexposed")
            })
        },
    );
    drop((browser, rover));

    // Figure 6: targetPos needs the bench 3DMap holds; pos gives way.
    let (_rover, mut browser) = watch("target-conflict");
    browser.until(
        "a negotiation in which pos gives way",
        NEGOTIATIONS,
        PATIENCE,
        |v| {
            strings(v)
                .iter()
                .any(|n| n.contains("asked pos") && n.contains("switched to"))
        },
    );
}

#[test]
fn the_graph_check_needs_the_recovery_in_order() {
    let g = |edges: &[&str]| edges.iter().map(|e| e.to_string()).collect::<Vec<_>>();
    let before = g(&["pos → 3DMap", "3DMap → stereo"]);
    let after = g(&["pos → 2DMap", "2DMap → laser2D"]);
    assert!(recovered_after_stereo(&[before.clone(), after.clone()]));
    assert!(!recovered_after_stereo(&[after.clone(), before.clone()]));
    assert!(!recovered_after_stereo(&[before]));
}

/// Takes the README's picture of the monitor, `docs/monitor.png`: the tour once pos
/// has given the bench up (Figure 6) and recovered from the glare (Figure 5). Run it
/// with `cargo test --test monitor_browser -- --ignored` after changing the page.
#[test]
#[ignore = "writes docs/monitor.png"]
fn screenshot_of_the_monitor_for_the_readme() {
    let (_rover, mut browser) = watch("tour");
    browser.until("the Figure 5 recovery", FAILURES, PATIENCE, |v| {
        strings(v)
            .iter()
            .any(|f| f.contains("pos: recipe 3DPath_reach_goal"))
    });
    // A few more seconds of the mission on the timeline.
    std::thread::sleep(Duration::from_secs(2));
    let shot = browser.call("Page.captureScreenshot", json!({ "format": "png" }));
    let png = data_encoding::BASE64
        .decode(shot["data"].as_str().expect("a picture").as_bytes())
        .expect("base64");
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/monitor.png");
    std::fs::write(&path, png).expect("writes the picture");
}
