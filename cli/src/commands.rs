//! The commands, over the runtime's client of a running system (`zenoh` feature).

use std::path::Path;

use roar_runtime::description::{AgentDescription, VarKind};
use roar_runtime::logic::names::nearest;
use roar_runtime::timeline::timeline;
use roar_runtime::transport::observe::{Observer, Posted};
use roar_runtime::{ConstraintKind, Update, VarRef, ZenohConfig};

use crate::{Cli, Command, Exit, monitor, usage, vocabulary};

pub async fn run(cli: Cli) -> Result<(), Exit> {
    let config = match &cli.zenoh_config {
        Some(path) => {
            ZenohConfig::from_file(&cli.system, path).map_err(|e| usage(format!("error: {e}")))?
        }
        None => {
            let connect = if cli.connect.is_empty() {
                vec!["tcp/127.0.0.1:7447".to_string()]
            } else {
                cli.connect.clone()
            };
            ZenohConfig::loopback(&cli.system, None, connect)
        }
    };
    let observer = Observer::connect(config)
        .await
        .map_err(|e| usage(format!("error: {e}")))?;
    let outcome = match cli.command {
        Command::Agents => agents(&observer).await,
        Command::Get { path } => get(&observer, &path).await,
        Command::Make { goal } => constrain(&observer, ConstraintKind::Make, &goal).await,
        Command::Ensure { goal } => constrain(&observer, ConstraintKind::Ensure, &goal).await,
        Command::Watch { json } => watch(&observer, json).await,
        Command::Graph { dot, svg } => graph(&observer, dot, svg.as_deref()).await,
        Command::Monitor { http, allow_remote } => {
            monitor::monitor(&observer, http, allow_remote).await
        }
    };
    observer.close().await;
    outcome
}

async fn descriptions(observer: &Observer) -> Result<Vec<AgentDescription>, Exit> {
    observer
        .agents()
        .await
        .map_err(|e| usage(format!("error: {e}")))
}

async fn agents(observer: &Observer) -> Result<(), Exit> {
    for agent in descriptions(observer).await? {
        out(format_args!("{}", agent.name))?;
        for v in &agent.variables {
            let ty = v.ty.as_deref().unwrap_or("opaque");
            let initial = v
                .initial
                .as_ref()
                .map(|i| format!(" = {i}"))
                .unwrap_or_default();
            out(format_args!(
                "  {:<12} {ty} {}{initial}",
                v.kind.section(),
                v.name
            ))?;
        }
        for t in &agent.tasks {
            out(format_args!("  task         {}", t.name))?;
        }
        for r in &agent.recipes {
            out(format_args!("  recipe       {}", r.name))?;
        }
        if !agent.errors.is_empty() {
            out(format_args!("  errors       {}", agent.errors.join(", ")))?;
        }
    }
    Ok(())
}

async fn get(observer: &Observer, path: &str) -> Result<(), Exit> {
    let agents = descriptions(observer).await?;
    let (agent_name, var) = match path.split_once("::") {
        Some((a, v)) => (a, Some(v)),
        None => (path, None),
    };
    let Some(agent) = agents.iter().find(|a| a.name == agent_name) else {
        let near = nearest(agent_name, agents.iter().map(|a| a.name.as_str()));
        return Err(usage(unknown("agent", agent_name, near)));
    };
    let public = || (agent.variables.iter()).filter(|v| v.kind != VarKind::Private);
    let print = |name: &str, value: Option<&roar_runtime::Value>| match value {
        Some(value) => out(format_args!("{}::{name} = {value}", agent.name)),
        None => out(format_args!("{}::{name} (not known yet)", agent.name)),
    };
    let failed = |e| usage(format!("error: {e}"));
    match var {
        Some(var) => {
            if !public().any(|v| v.name == var) {
                let near = nearest(var, public().map(|v| v.name.as_str()))
                    .map(|n| format!("{}::{n}", agent.name));
                let name = format!("{}::{var}", agent.name);
                return Err(usage(unknown("public variable", &name, near.as_deref())));
            }
            let value = observer
                .value(&VarRef::new(&agent.name, var))
                .await
                .map_err(failed)?;
            print(var, value.as_ref())?;
        }
        None => {
            let values = observer.values(&agent.name).await.map_err(failed)?;
            let values = values.ok_or_else(|| usage(format!("error: `{}` is down", agent.name)))?;
            for v in public() {
                print(
                    &v.name,
                    values.iter().find(|(n, _)| *n == v.name).map(|(_, v)| v),
                )?;
            }
        }
    }
    Ok(())
}

/// Writes `text` and a newline on stdout; a stdout closed by its reader (`roar watch |
/// head`) ends the command quietly, never a panic.
pub(crate) fn out(text: impl std::fmt::Display) -> Result<(), Exit> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    match writeln!(stdout, "{text}").and_then(|()| stdout.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Exit {
            code: 0,
            message: String::new(),
        }),
        Err(e) => Err(usage(format!("error: cannot write on stdout: {e}"))),
    }
}

fn unknown(what: &str, name: &str, near: Option<&str>) -> String {
    match near {
        Some(near) => format!("error: no {what} `{name}`: did you mean `{near}`?"),
        None => format!("error: no {what} `{name}`"),
    }
}

/// `make` or `ensure` of `goal`, checked by the compiler against the system's
/// vocabulary first.
async fn constrain(observer: &Observer, kind: ConstraintKind, goal: &str) -> Result<(), Exit> {
    let agents = descriptions(observer).await?;
    let outcome = vocabulary::check(&agents, goal);
    let mut shown = String::new();
    for d in &outcome.diagnostics {
        // The vocabulary's own warnings (a variable nobody reads) are not the goal's.
        if d.is_error() || d.primary.span.file == outcome.goal_file {
            shown.push_str(&roarc::diagnostics::render::to_string(&outcome.db, d));
        }
    }
    let Some((model, typed)) = outcome.checked else {
        return Err(usage(format!("{shown}error: the goal was not sent")));
    };
    eprint!("{shown}");
    let term = vocabulary::term(&model, &typed).map_err(|e| usage(format!("error: {e}")))?;
    let mut posted = observer
        .constrain(kind, term)
        .await
        .map_err(|e| usage(format!("error: {e}")))?;
    let failed = |tree: String| Exit {
        code: 1,
        message: tree,
    };
    loop {
        let next = match kind {
            ConstraintKind::Make => posted.next().await,
            ConstraintKind::Ensure => tokio::select! {
                next = posted.next() => next,
                _ = tokio::signal::ctrl_c() => {
                    out(format_args!("{} released", posted.id()))?;
                    posted.release().await;
                    return Ok(());
                }
            },
        };
        match next {
            Some(Posted::Update(Update::Succeeded)) => {
                out(format_args!("{} succeeded", posted.id()))?;
                return Ok(());
            }
            Some(Posted::Update(Update::Failed(tree))) => {
                return Err(failed(format!("{} failed:\n{tree}", posted.id())));
            }
            Some(Posted::Update(update)) => {
                out(format_args!("{} {}", posted.id(), state(&update)))?
            }
            Some(Posted::TargetGone) => {
                return Err(failed(format!(
                    "{} failed: its target is down",
                    posted.id()
                )));
            }
            Some(Posted::Released) | None => {
                return Err(failed(format!("{} ended", posted.id())));
            }
        }
    }
}

fn state(update: &Update) -> &'static str {
    match update {
        Update::Holding => "holding",
        Update::TemporarilyFailed => "temporarily failed",
        Update::HoldingAgain => "holding again",
        Update::Succeeded => "succeeded",
        Update::Failed(_) => "failed",
    }
}

async fn watch(observer: &Observer, json: bool) -> Result<(), Exit> {
    let mut records = observer
        .records()
        .await
        .map_err(|e| usage(format!("error: {e}")))?;
    loop {
        let record = tokio::select! {
            record = records.next() => record,
            _ = tokio::signal::ctrl_c() => return Ok(()),
        };
        let Some(record) = record else {
            return Ok(());
        };
        if json {
            match serde_json::to_string(&record) {
                Ok(line) => out(line)?,
                Err(e) => return Err(usage(format!("error: {e}"))),
            }
        } else {
            out(timeline(std::slice::from_ref(&record)).trim_end())?;
        }
    }
}

async fn graph(observer: &Observer, dot: bool, svg: Option<&Path>) -> Result<(), Exit> {
    let live = observer
        .graph()
        .await
        .map_err(|e| usage(format!("error: {e}")))?;
    if let Some(path) = svg {
        monitor::graph_svg(&live, path)?;
    } else if dot {
        out(monitor::graph_of(&live).to_dot().trim_end())?;
    } else {
        for c in &live {
            out(format_args!(
                "{} {} -> {}  {:?} `{}`  {:?}",
                c.id, c.from, c.to, c.kind, c.goal, c.state
            ))?;
        }
    }
    Ok(())
}
