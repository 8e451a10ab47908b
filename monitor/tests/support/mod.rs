//! A hand-made workshop for the monitor's tests (no rover): an `arm` works through an
//! `inspect` station (which needs the `camera` aimed at the belt) or, when it must, a
//! `measure` station (which needs the `gauge` on); a `picker` needs the camera aimed at
//! the part, so asking for it makes the arm negotiate its way to the gauge. And an
//! HTTP/1.0 client small enough to read server-sent events by hand.

#![allow(dead_code)]

use std::net::SocketAddr;
use std::time::Duration;

use roar_monitor::{Snapshot, SystemDescription};
use roar_runtime::expr::build::*;
use roar_runtime::{
    AgentModel, Domain, Expr, RecipeContext, RecipeDecl, System, TaskDecl, Value, recipe,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

pub fn is_true(agent: &str, v: &str) -> Expr {
    eq(var(agent, v), val(true))
}

pub fn aim(at: &str) -> Expr {
    eq(var("camera", "aim"), val(Value::enumeration("aim", at)))
}

/// For `task`: ensures `goal` on `on`, sets `flag`, and goes on until released.
fn needing(task: &str, name: &str, goal: Expr, flag: &'static str, on: &str) -> RecipeDecl {
    RecipeDecl::new(
        name,
        recipe(move |ctx: RecipeContext| {
            let goal = goal.clone();
            async move {
                ctx.ensure(goal).await?;
                ctx.set(flag, true).await?;
                loop {
                    ctx.sleep(Duration::from_millis(10)).await?;
                }
            }
        }),
    )
    .implements(task)
    .constrains(on)
}

pub fn workshop_models() -> Vec<AgentModel> {
    let arm = AgentModel::new("arm")
        .readable("working", false)
        .task(TaskDecl::new("work").post(is_true("arm", "working")))
        .recipe(
            needing(
                "work",
                "via_inspect",
                is_true("inspect", "ready"),
                "working",
                "inspect",
            )
            .prefer(2),
        )
        .recipe(
            needing(
                "work",
                "via_measure",
                is_true("measure", "ready"),
                "working",
                "measure",
            )
            .prefer(1),
        );
    let inspect = AgentModel::new("inspect")
        .readable("ready", false)
        .task(TaskDecl::new("look").post(is_true("inspect", "ready")))
        .recipe(needing(
            "look",
            "camera_on_belt",
            aim("belt"),
            "ready",
            "camera",
        ));
    let measure = AgentModel::new("measure")
        .readable("ready", false)
        .task(TaskDecl::new("gauge").post(is_true("measure", "ready")))
        .recipe(needing(
            "gauge",
            "gauge_on",
            is_true("gauge", "on"),
            "ready",
            "gauge",
        ));
    let picker = AgentModel::new("picker")
        .readable("holding", false)
        .task(TaskDecl::new("pick").post(is_true("picker", "holding")))
        .recipe(needing(
            "pick",
            "camera_on_part",
            aim("part"),
            "holding",
            "camera",
        ));
    let camera = AgentModel::new("camera").controllable("aim", Value::enumeration("aim", "down"));
    let gauge = AgentModel::new("gauge").controllable("on", false);
    vec![arm, inspect, measure, picker, camera, gauge]
}

/// The workshop running, and its description.
pub fn workshop() -> (System, SystemDescription) {
    let models = workshop_models();
    let description = SystemDescription::of_models("workshop", &models);
    let system = System::new(Domain::new());
    for m in models {
        system.spawn(m).expect("a valid model");
    }
    (system, description)
}

/// One HTTP/1.0 request: the status line and headers, then the body, read to the end.
pub async fn get(addr: SocketAddr, path: &str) -> (String, String) {
    let mut stream = TcpStream::connect(addr).await.expect("connects");
    request(&mut stream, path).await;
    let mut response = Vec::new();
    stream.read_to_end(&mut response).await.expect("reads");
    let text = String::from_utf8(response).expect("utf-8");
    let (head, body) = text.split_once("\r\n\r\n").expect("a head and a body");
    (head.to_string(), body.to_string())
}

async fn request(stream: &mut TcpStream, path: &str) {
    let req = format!("GET {path} HTTP/1.0\r\nHost: localhost\r\n\r\n");
    stream.write_all(req.as_bytes()).await.expect("writes");
}

pub async fn state(addr: SocketAddr) -> Snapshot {
    let (head, body) = get(addr, "/state").await;
    assert!(head.starts_with("HTTP/1.0 200"), "{head}");
    serde_json::from_str(&body).expect("the state is JSON")
}

/// Polls `/state` until `done` holds (at most 10 s): the state then.
pub async fn state_when(
    addr: SocketAddr,
    what: &str,
    done: impl Fn(&Snapshot) -> bool,
) -> Snapshot {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    loop {
        let s = state(addr).await;
        if done(&s) {
            return s;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "never saw {what}: {s:#?}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// A page following `/events`.
pub struct Events {
    stream: TcpStream,
    /// Bytes read and not yet parsed (a read may end inside a character).
    buffer: Vec<u8>,
    head_read: bool,
}

/// What comes before `separator` in `buffer`, taken out of it with the separator.
fn take_until(buffer: &mut Vec<u8>, separator: &[u8]) -> Option<String> {
    let at = buffer
        .windows(separator.len())
        .position(|w| w == separator)?;
    let taken: Vec<u8> = buffer.drain(..at + separator.len()).take(at).collect();
    Some(String::from_utf8(taken).expect("utf-8"))
}

impl Events {
    pub async fn open(addr: SocketAddr) -> Events {
        let mut stream = TcpStream::connect(addr).await.expect("connects");
        request(&mut stream, "/events").await;
        Events {
            stream,
            buffer: Vec::new(),
            head_read: false,
        }
    }

    /// The next `state` event (at most 10 s), or `None` when the server ended the stream.
    pub async fn next(&mut self) -> Option<Snapshot> {
        tokio::time::timeout(Duration::from_secs(10), self.next_unbounded())
            .await
            .expect("an event within 10 s")
    }

    async fn next_unbounded(&mut self) -> Option<Snapshot> {
        loop {
            if !self.head_read
                && let Some(head) = take_until(&mut self.buffer, b"\r\n\r\n")
            {
                assert!(head.starts_with("HTTP/1.0 200"), "{head}");
                assert!(head.contains("text/event-stream"), "{head}");
                self.head_read = true;
            }
            if self.head_read
                && let Some(event) = take_until(&mut self.buffer, b"\n\n")
            {
                let data: String = event
                    .lines()
                    .filter_map(|l| l.strip_prefix("data: "))
                    .collect();
                if event.lines().any(|l| l == "event: state") {
                    return Some(serde_json::from_str(&data).expect("a state event is JSON"));
                }
                // A keep-alive comment.
                continue;
            }
            let mut chunk = [0u8; 8192];
            let n = self.stream.read(&mut chunk).await.expect("reads");
            if n == 0 {
                return None;
            }
            self.buffer.extend_from_slice(&chunk[..n]);
        }
    }

    /// Events until one satisfies `done` (at most 10 s each).
    pub async fn until(&mut self, what: &str, done: impl Fn(&Snapshot) -> bool) -> Snapshot {
        loop {
            match self.next().await {
                Some(s) if done(&s) => return s,
                Some(_) => {}
                None => panic!("the stream ended before {what}"),
            }
        }
    }
}
