//! How fast `roarc check` is: the whole in-memory pipeline (lex, parse, check) over
//! generated spec sets of about 10,000 and 100,000 lines, reported in lines per second.
//!
//! The generator is deterministic (no randomness at all: every name and number derives
//! from the agent's and task's index), so that every run measures the same input. Its
//! specs look like the rover's: a shared domain file with types, functions and rules,
//! and one file per agent with variables, actions, tasks and recipes whose bodies use
//! every primitive and constrain the neighbouring agent. The set checks without error,
//! so the figures are those of the path a user's valid specs take.
//!
//! Each set is measured as `roarc check` runs it (one thread) and with its files parsed
//! on every core (`CheckOptions::jobs`). Run with `cargo bench -p roarc --bench check`; see `compiler/BENCHMARKS.md`.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::hint::black_box;
use std::io;
use std::path::{Path, PathBuf};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use roarc::driver::{self, CheckOptions};

/// Tasks per agent; each comes with two recipes. About 500 lines per agent.
const TASKS_PER_AGENT: usize = 13;

/// The kinds of resource agents the generated set is made of, cycled.
const KINDS: &[&str] = &[
    "stereo",
    "laser",
    "wheelOdometry",
    "imu",
    "gps",
    "panTilt",
    "terrainMap",
    "arcPlanner",
    "segmentMap",
    "tracker",
    "battery",
    "arm",
    "gripper",
    "radio",
    "sunSensor",
    "thermal",
];

const DOMAIN: &str = "\
// The shared logic domain of the generated rover.
struct point {
    double x, y, z;
};

newtype dist double;
newtype heading double;

enum mode { idle, cruise, precise };

opaque scan;

dist distance(point A, point B);
heading bearing(point from, point to);
bool reachable(point A, point B, dist D);
double quality(scan S);

rules {
    symmetry: distance(A, B) < D |- distance(B, A) < D;
    reach: distance(A, B) < D |- reachable(A, B, D);
    reach_symmetric: reachable(A, B, D) |- reachable(B, A, D);
    widen: reachable(A, B, D), D < E |- reachable(A, B, E);
    triangle: distance(A, B) < D, distance(B, C) < E |- distance(A, C) < D + E;
    nonnegative: distance(A, B) < 0.0 |- ;
}
";

fn agent_name(i: usize) -> String {
    format!("{}{i}", KINDS[i % KINDS.len()])
}

/// One agent's file: its variables, two actions, its tasks, and two recipes per task
/// (the regular one and a recovery one selected on the neighbour's failure).
fn agent_file(i: usize, agents: usize) -> String {
    let me = agent_name(i);
    let next = agent_name((i + 1) % agents);
    let mut s = String::new();
    let _ = write!(
        s,
        "// Generated resource agent {i} of {agents}: constrains its neighbour `{next}`.
{me} = agent {{
    controllable = {{ bool active = false; double setpoint = 0.5; mode regime = mode::idle; point target; }}
    readable = {{ double level = 0.0; dist reach = 1.0; point position; int cycles = 0; }}
    private = {{ int retries = 0; double gainK = 1.0; scan lastScan; }}
    errors = {{ Timeout, Saturated, Lost_signal }}
}}

action bool calibrate(double gain);
action point measure(int samples);
action scan acquire(mode m);

"
    );
    for t in 0..TASKS_PER_AGENT {
        task(&mut s, t, &next);
    }
    s
}

fn task(s: &mut String, t: usize, next: &str) {
    let _ = write!(
        s,
        "step{t} = task {{
    pre = {{{{active == false}} {{level < {t}.5}}}}
    post = {{{{level >= {t}.0}} {{active == true}}}}
}}

step{t}_direct = recipe {{
    Pre = {{{{failure == none}} {{cycles < {limit}}}}}
    Post = {{{{level >= {t}.0}} {{active == true}}}}
    prefer = {prefer}
    body = {{
        let probe = ensure ({next}::level > setpoint)
        let spot = measure({samples})
        set target spot
        make ({next}::regime == mode::cruise)
        let frame = acquire(mode::precise)
        set lastScan frame
        wait (distance(position, {next}::position) < reach && quality(lastScan) > 0.{t})
        calibrate(gainK * 2.0 + {t}.0)
        set cycles cycles + 1
        set level level + {t}.0
        set active true
        abort probe
    }}
    end = {{ set retries 0 }}
}}

step{t}_recover = recipe {{
    task = step{t}
    Pre = {{{{failure == {next}::Timeout}} {{retries < 3}}}}
    Post = {{{{level >= {t}.0}} {{active == true}}}}
    body = {{
        set retries retries + 1
        make (reachable(position, {next}::position, reach))
        fail(Saturated)
    }}
}}

",
        limit = t + 10,
        prefer = t % 3,
        samples = t + 1,
    );
}

/// A spec set of `agents` agents: `(path, text)` for the domain and each agent.
fn spec_set(agents: usize) -> Vec<(PathBuf, String)> {
    let mut files = vec![(PathBuf::from("specs/domain.roar"), DOMAIN.to_string())];
    files.extend((0..agents).map(|i| {
        (
            PathBuf::from(format!("specs/{}.roar", agent_name(i))),
            agent_file(i, agents),
        )
    }));
    files
}

fn lines(files: &[(PathBuf, String)]) -> u64 {
    files
        .iter()
        .map(|(_, text)| text.lines().count() as u64)
        .sum()
}

fn bench_check(c: &mut Criterion) {
    let mut group = c.benchmark_group("check");
    group.sample_size(10);
    for (label, agents) in [("10k_lines", 20), ("100k_lines", 200)] {
        let files = spec_set(agents);
        let roots: Vec<PathBuf> = files.iter().map(|(p, _)| p.clone()).collect();
        let memory: BTreeMap<PathBuf, Vec<u8>> = files
            .iter()
            .map(|(p, t)| (p.clone(), t.clone().into_bytes()))
            .collect();
        let loader = |path: &Path| {
            memory
                .get(path)
                .cloned()
                .ok_or_else(|| io::Error::from(io::ErrorKind::NotFound))
        };
        let outcome = driver::check_spec_set(&roots, &loader).expect("in-memory roots");
        if let Some(d) = outcome.diagnostics.first() {
            panic!(
                "the generated set must check cleanly; first of {}: {}",
                outcome.diagnostics.len(),
                roarc::diagnostics::render::to_string(&outcome.db, d)
            );
        }
        let lines = lines(&files);
        eprintln!(
            "check/{label}: {lines} lines in {} files, {agents} agents",
            files.len()
        );
        group.throughput(Throughput::Elements(lines));
        // As `roarc check` runs (one thread), then parsing on every core for comparison.
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        for (name, jobs) in [
            (label.to_string(), 1),
            (format!("{label}_{cores}_jobs"), cores),
        ] {
            let options = CheckOptions { jobs };
            group.bench_function(name, |b| {
                b.iter(|| {
                    black_box(driver::check_spec_set_with(
                        black_box(&roots),
                        &loader,
                        options,
                    ))
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_check);
criterion_main!(benches);
