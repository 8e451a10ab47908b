//! `roar monitor` and `roar graph --svg`: the live monitor (`roar-monitor`) and the
//! report's drawing of the constraint graph, for a system found over Zenoh.
//!
//! Shape. The monitor is fed what it is fed in one process (`roar_monitor::Feed`: a
//! description of the agents, then the runtime's records); here they come from the
//! [`Observer`]. It subscribes to the records first and reads the descriptions, the
//! values and the live graph after, so that nothing recorded in between is lost; the
//! constraints already alive when it attached are given to the monitor as the records
//! that made them (sent, then in their state), at the time of the first record seen.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::Path;

use roar_monitor::graph::{GraphPanel, panel_svg};
use roar_monitor::layout::layout;
use roar_monitor::{Feed, MonitorOptions, SystemDescription};
use roar_runtime::record::{ConstraintGraph, Edge, Event, Record};
use roar_runtime::transport::observe::Observer;
use roar_runtime::{LifeState, LiveConstraint, MISSION};

use crate::commands::out;
use crate::{Exit, usage};

/// Serves the monitor of the system on `addr` until the system is gone or Ctrl-C.
pub async fn monitor(
    observer: &Observer,
    addr: SocketAddr,
    allow_remote: bool,
) -> Result<(), Exit> {
    let failed = |e: roar_runtime::transport::observe::ObserveError| usage(format!("error: {e}"));
    let mut records = observer.records().await.map_err(failed)?;
    let agents = observer.agents().await.map_err(failed)?;
    let mut values = BTreeMap::new();
    for agent in &agents {
        if let Some(now) = observer.values(&agent.name).await.map_err(failed)? {
            values.insert(agent.name.clone(), now.into_iter().collect());
        }
    }
    let alive = observer.graph().await.map_err(failed)?;
    let description = SystemDescription {
        name: observer.system().to_string(),
        agents,
        values,
        // The records' clock is the system's: a simulation sped up shows its own time
        // only to a monitor in its process.
        time_scale: 1.0,
    };
    let (sender, feed) = Feed::channel(description);
    let options = MonitorOptions {
        allow_remote,
        ..MonitorOptions::default()
    };
    let mut server = roar_monitor::serve(addr, feed, options)
        .await
        .map_err(|e| usage(format!("error: {e}")))?;
    out(format_args!(
        "monitor of `{}` on {}",
        observer.system(),
        server.url()
    ))?;
    let mut attached = Some(alive);
    loop {
        let record = tokio::select! {
            record = records.next() => record,
            _ = tokio::signal::ctrl_c() => break,
            () = server.feed_ended() => break,
        };
        let Some(record) = record else {
            break;
        };
        let mut batch = match attached.take() {
            Some(alive) => found_alive(&alive, record.at_us),
            None => Vec::new(),
        };
        batch.push(record);
        if sender.send(batch).is_err() {
            break;
        }
    }
    drop(sender);
    server.stop();
    Ok(())
}

/// The records that made the constraints found alive: each one sent, then in its
/// state, at `at_us`.
fn found_alive(alive: &[LiveConstraint], at_us: u64) -> Vec<Record> {
    let record = |agent: &str, event| Record {
        seq: 0,
        at_us,
        agent: agent.to_string(),
        event,
    };
    let mut records = Vec::new();
    for c in alive {
        records.push(record(
            &c.from,
            Event::ConstraintSent {
                id: c.id,
                kind: c.kind,
                to: c.to.clone(),
                goal: c.goal.clone(),
                recipe: None,
                serving: None,
                avoid: Vec::new(),
            },
        ));
        if c.state != LifeState::Pending {
            records.push(record(
                &c.to,
                Event::Transition {
                    id: c.id,
                    state: c.state,
                    failure: None,
                },
            ));
        }
    }
    records
}

/// The constraint graph of the constraints alive.
pub fn graph_of(alive: &[LiveConstraint]) -> ConstraintGraph {
    let edge = |c: &LiveConstraint| Edge {
        id: c.id,
        from: c.from.clone(),
        to: c.to.clone(),
        kind: c.kind,
        goal: c.goal.clone(),
        state: c.state,
    };
    ConstraintGraph {
        edges: alive.iter().map(|c| (c.id, edge(c))).collect(),
    }
}

/// The live graph as the report draws it, in the SVG file `path`.
pub fn graph_svg(alive: &[LiveConstraint], path: &Path) -> Result<(), Exit> {
    let mut nodes: Vec<String> = (alive.iter())
        .flat_map(|c| [c.from.clone(), c.to.clone()])
        .collect();
    nodes.sort();
    nodes.dedup();
    let graph = graph_of(alive);
    let arrows = graph.arrows();
    let panel = GraphPanel {
        caption: "now".to_string(),
        time: f64::NAN,
        upto: u64::MAX,
        graph,
        blocked: Vec::new(),
    };
    let svg = panel_svg(&layout(&nodes, &arrows, MISSION), &panel);
    std::fs::write(path, svg)
        .map_err(|e| usage(format!("error: cannot write {}: {e}", path.display())))
}
