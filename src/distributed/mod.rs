//! The rover's agents in several processes over Zenoh (`--transport zenoh`).
//!
//! Shape. The agents reach each other through the runtime's transport
//! ([`System::connect`]), and their actions through the runtime's action link
//! ([`Link::serve_actions`], [`Link::forward_actions`]); what the runtime cannot know
//! is that every action of every agent acts on ONE robot. So exactly one process, the
//! robot process (`--robot`), owns the simulated robot ([`Rover`](crate::agents::Rover)):
//! the world task, the simulator, the functional modules, and the mission's operator,
//! which needs the world's clock and the path. It serves the actions of the agents
//! that run elsewhere on the real [`FunctionalLayer`]; the agents of the other
//! processes run on the generated `Forwarded` actions, whose sets come back to them.
//! This module is the rover's choice of what runs where, and the end of the mission.
//!
//! Time. Zenoh needs a multi-thread runtime, so the mission runs on the real clock at
//! a time scale of simulated seconds per second (see [`crate::mission`]).
//!
//! Starting and ending. The runtime knows no start nor end of a mission, so the robot
//! serves one more action, [`MISSION_ENDED`] of the pseudo-agent [`MISSION_AGENT`]:
//! every other process calls it once it sees every agent of the mission, naming its
//! own, and the call answers when the mission is over, with its outcome
//! ([`MissionEnded`]). The robot starts the mission once every agent was named so:
//! seeing every agent itself is not enough, since a process that does not see a third
//! yet would take an agent of it for a misspelt name. A process whose call fails
//! instead (the robot's token went away: it crashed or quit) ends too, with a failure,
//! so no process outlives the mission.

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::Duration;

use roar_runtime::remote::{ActionCall, ActionFailure, ActionForwarder};
use roar_runtime::transport::{Link, LinkForwarder, ServedActions, ZenohConfig};
use roar_runtime::value::EvalError;
use roar_runtime::{ActionContext, Record, System, Value};
use tokio::sync::watch;
use tokio::time::Instant;

use crate::agents::spec;
use crate::agents::{FunctionalLayer, with_forwarded_actions, with_functional_layer};
use crate::mission::{self, MissionOptions, MissionOutcome, Scenario};

/// How long the other processes linger after the mission ended, for the last releases
/// to reach them, real time; the robot lingers as long, for its last answers.
const LINGER: Duration = Duration::from_millis(300);

/// Zenoh's own lease, for a configuration file that does not set one.
const ZENOH_DEFAULT_LEASE: Duration = Duration::from_secs(10);

/// How long the releases of the mission's end may take to land, real time: what a
/// silent peer (a process stopped, its link dropped) held is released only when its
/// lease expires, so the lease, and the lingering.
fn releases_land(plan: &ProcessPlan) -> Duration {
    plan.transport.lease.unwrap_or(ZENOH_DEFAULT_LEASE) + LINGER
}

/// Lingers after the mission ended, for the last releases to land here: at least
/// [`LINGER`], then while a constraint is alive, up to [`releases_land`].
async fn linger(system: &System, plan: &ProcessPlan) {
    let until = Instant::now() + releases_land(plan);
    tokio::time::sleep(LINGER).await;
    while Instant::now() < until && !system.live_constraints().await.is_empty() {
        tokio::time::sleep(LINGER).await;
    }
}

/// The pseudo-agent whose one action says the mission ended (module docs).
pub const MISSION_AGENT: &str = "mission";
/// Its action, `ended(agents)`: the caller's agents (comma-separated) are ready, and
/// the answer comes once the mission is over.
pub const MISSION_ENDED: &str = "ended";

/// How this process takes part.
#[derive(Clone, Debug)]
pub struct ProcessPlan {
    /// The system's name (the keys' prefix), shared by every process of the mission.
    pub system: String,
    /// The agents this process runs.
    pub agents: Vec<String>,
    /// The agents the other processes run.
    pub others: Vec<String>,
    pub robot: bool,
    /// The runtime transport's configuration.
    pub transport: ZenohConfig,
    /// How long to wait for the other agents, real time.
    pub wait_agents: Duration,
    /// Simulated seconds per real second.
    pub time_scale: f64,
}

/// The robot process's last word: the mission is over.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionEnded {
    pub succeeded: bool,
    /// The summary's first line.
    pub summary: String,
    /// How long the mission ran, real µs (the others stamp their records from its start).
    pub real_us: u64,
}

impl MissionEnded {
    const TYPE: &str = "mission_ended";

    fn to_value(&self) -> Value {
        Value::structure(
            Self::TYPE,
            &[
                ("succeeded", Value::Bool(self.succeeded)),
                ("summary", Value::str(&self.summary)),
                (
                    "real_us",
                    Value::Int(i64::try_from(self.real_us).unwrap_or(i64::MAX)),
                ),
            ],
        )
    }

    fn from_value(value: &Value) -> Result<Self, EvalError> {
        let summary = match value.field("summary")? {
            Value::Str(s) => s.to_string(),
            other => return Err(EvalError::TypeMismatch(format!("a summary, not {other}"))),
        };
        let real_us = match value.field("real_us")? {
            Value::Int(us) => u64::try_from(*us).unwrap_or(0),
            other => return Err(EvalError::TypeMismatch(format!("µs, not {other}"))),
        };
        Ok(MissionEnded {
            succeeded: value.field("succeeded")?.as_bool()?,
            summary,
            real_us,
        })
    }
}

/// How a process that served agents ended.
#[derive(Clone, Debug, PartialEq)]
pub enum ServedUntil {
    /// The robot said the mission ended (and how).
    MissionEnded(MissionEnded),
    /// The robot process went away without saying so.
    RobotGone,
}

/// The multi-thread runtime Zenoh needs (two workers: the machine's cores).
pub fn runtime() -> std::io::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
}

/// The models of `agents` that this process runs, spawned on `system`.
fn spawn_local(system: &System, agents: spec::Agents, plan: &ProcessPlan) -> Result<(), String> {
    for model in agents.models {
        if plan.agents.iter().any(|a| **a == *model.name) {
            system
                .spawn(model)
                .map_err(|e| format!("the generated agents do not run: {e}"))?;
        }
    }
    Ok(())
}

/// Connects `system` to the others of the mission.
async fn connect(system: &System, plan: &ProcessPlan) -> Result<Link, String> {
    system
        .connect(plan.transport.clone())
        .await
        .map_err(|e| format!("cannot join system {:?}: {e}", plan.system))
}

/// The robot process: serves the actions, runs its agents and the mission.
pub async fn run_robot(
    plan: &ProcessPlan,
    scenario: &Scenario,
    seed: u64,
    options: &MissionOptions,
) -> Result<MissionOutcome, String> {
    let rover = mission::new_rover(scenario, seed)?;
    let agents = with_functional_layer(&rover);
    let system = System::new(agents.domain.clone());
    spawn_local(&system, agents, plan)?;
    let link = connect(&system, plan).await?;
    let (ended_tx, ended) = watch::channel(None::<MissionEnded>);
    let ready = Arc::new(watch::Sender::new(BTreeSet::<String>::new()));
    let layer = FunctionalLayer::new(rover.clone());
    let handler = {
        let ready = ready.clone();
        move |call: ActionCall, ctx: ActionContext| {
            let (layer, ended, ready) = (layer.clone(), ended.clone(), ready.clone());
            async move {
                if call.agent == MISSION_AGENT {
                    return answer_when_ended(&call, &ready, ended).await;
                }
                spec::dispatch(&layer, ctx, call).await
            }
        }
    };
    let mut served: Vec<&str> = plan.others.iter().map(String::as_str).collect();
    served.push(MISSION_AGENT);
    let served = Arc::new(
        link.serve_actions(&served, handler)
            .await
            .map_err(|e| format!("cannot serve the actions: {e}"))?,
    );
    let others: Vec<&str> = plan.others.iter().map(String::as_str).collect();
    link.wait_for(&others, plan.wait_agents)
        .await
        .map_err(|e| e.to_string())?;
    let mut named = ready.subscribe();
    let all_ready = named.wait_for(|r| plan.others.iter().all(|a| r.contains(a)));
    if !matches!(
        tokio::time::timeout(plan.wait_agents, all_ready).await,
        Ok(Ok(_))
    ) {
        let missing: Vec<&str> = (plan.others.iter())
            .filter(|a| !named.borrow().contains(*a))
            .map(String::as_str)
            .collect();
        return Err(format!(
            "the processes of {} did not see every agent of the mission within {:?}",
            missing.join(", "),
            plan.wait_agents
        ));
    }
    let options = MissionOptions {
        recorder_started: Some(Instant::now()),
        time_scale: Some(plan.time_scale),
        recipes_elsewhere: Some(recipes_elsewhere(&served)),
        releases_land: Some(releases_land(plan)),
        ..options.clone()
    };
    let began = Instant::now();
    let outcome = mission::operate(scenario, seed, &options, &rover, &system).await;
    ended_tx.send_replace(Some(MissionEnded {
        real_us: u64::try_from(began.elapsed().as_micros()).unwrap_or(u64::MAX),
        succeeded: outcome.succeeded(),
        summary: crate::report::outcome::summary_lines(&outcome)
            .into_iter()
            .next()
            .unwrap_or_default(),
    }));
    tokio::time::sleep(LINGER).await;
    drop(options);
    drop(served);
    link.close().await;
    Ok(outcome)
}

/// The recipes of the other processes' agents whose actions run here now.
fn recipes_elsewhere(served: &Arc<ServedActions>) -> mission::RecipesElsewhere {
    let served = served.clone();
    Arc::new(move || {
        (served.calls_in_flight().into_iter())
            .filter_map(|(agent, recipe)| Some((agent, recipe?)))
            .collect()
    })
}

/// The answer of [`MISSION_ENDED`]: the caller's agents marked `ready`, then the
/// outcome, once there is one.
async fn answer_when_ended(
    call: &ActionCall,
    ready: &watch::Sender<BTreeSet<String>>,
    mut ended: watch::Receiver<Option<MissionEnded>>,
) -> Result<Value, ActionFailure> {
    let agents = match call.args.as_slice() {
        [Value::Str(agents)] if call.action == MISSION_ENDED => agents.to_string(),
        _ => {
            return Err(ActionFailure::BadCall(format!(
                "`{MISSION_AGENT}` has one action, `{MISSION_ENDED}(agents)`, not {call}"
            )));
        }
    };
    ready.send_modify(|r| r.extend(agents.split(',').map(str::to_string)));
    let gone = || ActionFailure::Transport("the mission was dropped".into());
    let ended = ended.wait_for(Option::is_some).await.map_err(|_| gone())?;
    ended.as_ref().map(MissionEnded::to_value).ok_or_else(gone)
}

/// A process without the robot: runs its agents on forwarded actions until the
/// mission ends (or the robot goes away). Its recorder's records come back with it.
pub async fn serve_agents(
    plan: &ProcessPlan,
    scenario: &Scenario,
    seed: u64,
) -> Result<(ServedUntil, Vec<Record>), String> {
    // The domain's pure functions are the functional layer's; this rover is never
    // stepped: the robot process owns the real one.
    let rover = mission::new_rover(scenario, seed)?;
    let system = System::new(with_functional_layer(&rover).domain);
    let recorder_started = Instant::now();
    let link = connect(&system, plan).await?;
    let forwarder = link
        .forward_actions()
        .await
        .map_err(|e| format!("cannot forward the actions: {e}"))?;
    let agents = with_forwarded_actions(rover, forwarder.clone());
    spawn_local(&system, agents, plan)?;
    let mut served = forwarder.served();
    let seen = tokio::time::timeout(
        plan.wait_agents,
        served.wait_for(|s| s.contains(MISSION_AGENT)),
    )
    .await
    .is_ok_and(|r| r.is_ok());
    if !seen {
        link.close().await;
        return Err(format!(
            "no robot process seen in system {:?} within {:?}",
            plan.system, plan.wait_agents
        ));
    }
    // Ready once every agent is seen here too (module docs).
    let others: Vec<&str> = plan.others.iter().map(String::as_str).collect();
    if let Err(e) = link.wait_for(&others, plan.wait_agents).await {
        link.close().await;
        return Err(e.to_string());
    }
    let until = until_ended(&forwarder, &plan.agents).await;
    let ended_at = Instant::now();
    // The robot gone, nothing serves this process's actions any more: the link closed
    // first, the calls of its recipes' `end` blocks end at once instead of waiting for
    // a server, and its recipe runs end before its record is taken.
    let open = match until {
        ServedUntil::RobotGone => {
            link.close().await;
            None
        }
        ServedUntil::MissionEnded(_) => Some(link),
    };
    linger(&system, plan).await;
    let mut records = system.recorder().records();
    if let ServedUntil::MissionEnded(ended) = &until {
        let began = ended_at - Duration::from_micros(ended.real_us);
        let late = began.saturating_duration_since(recorder_started);
        mission::to_simulated_time(&mut records, late, plan.time_scale);
    }
    if let Some(link) = open {
        link.close().await;
    }
    drop(system);
    Ok((until, records))
}

/// Tells the robot that `agents` are ready, and waits for it to say the mission ended,
/// or to go away.
async fn until_ended(forwarder: &LinkForwarder, agents: &[String]) -> ServedUntil {
    // Nothing of the mission's agent is read or set: a context that keeps nothing.
    let (ctx, _call) = ActionContext::relayed(MISSION_AGENT, None, [], |_, _| {});
    let agents = vec![Value::str(&agents.join(","))];
    let call = ActionCall::new(MISSION_AGENT, MISSION_ENDED, agents);
    match forwarder.call(call, ctx).await {
        Ok(value) => match MissionEnded::from_value(&value) {
            Ok(ended) => ServedUntil::MissionEnded(ended),
            Err(e) => {
                tracing::warn!(target: "roar::rover", error = %e, "the robot's last word is unreadable");
                ServedUntil::RobotGone
            }
        },
        Err(_) => ServedUntil::RobotGone,
    }
}
