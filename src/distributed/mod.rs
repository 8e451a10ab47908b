//! The rover's agents in several processes over Zenoh (`--transport zenoh`).
//!
//! Shape. The agents reach each other through the runtime's transport
//! ([`System::connect`]); what the runtime cannot know is that every action of every
//! agent acts on ONE robot. So exactly one process, the robot process (`--robot`), owns
//! the simulated robot ([`Rover`](crate::agents::Rover)): the world task, the simulator, the functional
//! modules, and the mission's operator, which needs the world's clock and the path. The
//! agents of the other processes run on the generated `Forwarded` actions over a
//! [`ZenohForwarder`], whose calls the robot's [`ActionServer`] runs on the real
//! [`FunctionalLayer`](crate::agents::FunctionalLayer); the publications of a call
//! come back to the caller and are applied in its recipe's scope, the recipes the
//! callers run are noted on the robot for the mission's strategy.
//!
//! The action link is a Zenoh session of its own, in a star around the robot process:
//! it listens on `--robot-endpoint`, the others connect to it (multicast off). It is
//! separate from the transport's session because the runtime's `Link` does not lend
//! its session; sharing it would save one connection per process.
//!
//! Time. Zenoh needs a multi-thread runtime, so the mission runs on the real clock at
//! `--time-scale` simulated seconds per second (see [`crate::mission`]).
//!
//! Ending. The robot process tells the others when the mission is over
//! ([`wire::MissionEnded`]); a process that sees the robot's token go away without it
//! ends too, with a failure, so no process outlives the mission.

pub mod forwarder;
pub mod server;
pub mod wire;

use std::time::Duration;

use roar_runtime::System;
use roar_runtime::transport::{Link, ZenohConfig};
use tokio::sync::watch;
use tokio::time::Instant;
use zenoh::Session;

use crate::agents::spec::{self, Forwarded};
use crate::agents::{FunctionalLayer, in_publishing_scope, with_functional_layer};
use crate::cli::{AGENT_NAMES, Args};
use crate::mission::{self, MissionOptions, MissionOutcome, Scenario};

pub use forwarder::ZenohForwarder;
pub use server::ActionServer;

/// How long the other processes linger after the mission ended, for the last releases
/// to reach them, real time.
const LINGER: Duration = Duration::from_millis(300);

/// How this process takes part, from the CLI.
#[derive(Clone, Debug)]
pub struct ProcessPlan {
    /// The system's name (the keys' prefix), shared by every process of the mission.
    pub system: String,
    /// The agents this process runs.
    pub agents: Vec<String>,
    pub robot: bool,
    /// The runtime transport's configuration.
    pub transport: ZenohConfig,
    /// Where the robot serves the actions.
    pub robot_endpoint: String,
    /// How long to wait for the other agents, real time.
    pub wait_agents: Duration,
    /// Simulated seconds per real second.
    pub time_scale: f64,
}

impl ProcessPlan {
    /// The plan the CLI's `args` describe.
    pub fn from_args(args: &Args) -> Result<Self, String> {
        let transport = match &args.zenoh_config {
            Some(path) => ZenohConfig::from_file(&args.system, path).map_err(|e| e.to_string())?,
            None => ZenohConfig::loopback(&args.system, args.listen.clone(), args.connect.clone()),
        };
        let robot_endpoint = args
            .robot_endpoint
            .clone()
            .ok_or("--transport zenoh needs --robot-endpoint (where the robot serves actions)")?;
        Ok(ProcessPlan {
            system: args.system.clone(),
            agents: args.local_agents().into_iter().map(String::from).collect(),
            robot: args.robot,
            transport,
            robot_endpoint,
            wait_agents: Duration::from_secs_f64(args.wait_agents),
            time_scale: args.time_scale.unwrap_or(crate::cli::DEFAULT_TIME_SCALE),
        })
    }

    /// The agents the other processes run.
    fn remote_agents(&self) -> Vec<&'static str> {
        AGENT_NAMES
            .into_iter()
            .filter(|a| !self.agents.iter().any(|x| x == a))
            .collect()
    }
}

/// How a process that served agents ended.
#[derive(Clone, Debug, PartialEq)]
pub enum ServedUntil {
    /// The robot said the mission ended (and how).
    MissionEnded(wire::MissionEnded),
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

/// The action link's session: the robot listens on `endpoint`, the others connect.
async fn open_action_session(endpoint: &str, robot: bool) -> Result<Session, String> {
    let mut config = zenoh::Config::default();
    let endpoints = serde_json::to_string(&[endpoint]).map_err(|e| e.to_string())?;
    let (listen, connect) = if robot {
        (endpoints.as_str(), "[]")
    } else {
        ("[]", endpoints.as_str())
    };
    for (key, value) in [
        ("mode", "\"peer\""),
        ("scouting/multicast/enabled", "false"),
        ("scouting/gossip/enabled", "false"),
        ("listen/endpoints", listen),
        ("connect/endpoints", connect),
        // A crashed robot is noticed within the lease (Zenoh's default is 10 s).
        ("transport/link/tx/lease", "3000"),
    ] {
        config
            .insert_json5(key, value)
            .map_err(|e| format!("action link configuration {key}: {e}"))?;
    }
    zenoh::open(config)
        .await
        .map_err(|e| format!("cannot open the action link on {endpoint}: {e}"))
}

/// The local agents of `agents`, spawned on a new system.
fn spawn_local(agents: spec::Agents, plan: &ProcessPlan) -> Result<System, String> {
    let system = System::new(agents.domain);
    for model in agents.models {
        if plan.agents.iter().any(|a| **a == *model.name) {
            system
                .spawn(model)
                .map_err(|e| format!("the generated agents do not run: {e}"))?;
        }
    }
    Ok(system)
}

/// Connects `system` and waits for the agents of the other processes.
async fn join(system: &System, plan: &ProcessPlan, wait_for: &[&str]) -> Result<Link, String> {
    let link = system
        .connect(plan.transport.clone())
        .await
        .map_err(|e| format!("cannot join system {:?}: {e}", plan.system))?;
    link.wait_for(wait_for, plan.wait_agents)
        .await
        .map_err(|e| e.to_string())?;
    Ok(link)
}

/// The robot process: serves the actions, runs its agents and the mission.
pub async fn run_robot(
    plan: &ProcessPlan,
    scenario: &Scenario,
    seed: u64,
    options: &MissionOptions,
) -> Result<MissionOutcome, String> {
    let rover = mission::new_rover(scenario, seed)?;
    let session = open_action_session(&plan.robot_endpoint, true).await?;
    let server = ActionServer::start(&session, &plan.system, &rover)
        .await
        .map_err(|e| format!("cannot serve the actions: {e}"))?;
    let options = MissionOptions {
        recorder_started: Some(Instant::now()),
        time_scale: Some(plan.time_scale),
        ..options.clone()
    };
    let system = spawn_local(with_functional_layer(&rover), plan)?;
    let link = join(&system, plan, &plan.remote_agents()).await?;
    let began = Instant::now();
    let outcome = mission::operate(scenario, seed, &options, &rover, &system).await;
    let ended = wire::MissionEnded {
        real_us: u64::try_from(began.elapsed().as_micros()).unwrap_or(u64::MAX),
        succeeded: outcome.succeeded(),
        summary: crate::report::outcome::summary_lines(&outcome)
            .into_iter()
            .next()
            .unwrap_or_default(),
    };
    match wire::encode(&ended) {
        Ok(bytes) => {
            if let Err(e) = session
                .put(wire::Keys::new(&plan.system).mission(), bytes)
                .await
            {
                server.counters().unsent("mission", &e);
            }
        }
        Err(e) => server.counters().unsent("mission", &e),
    }
    tokio::time::sleep(LINGER).await;
    drop(server);
    link.close().await;
    let _ = session.close().await;
    Ok(outcome)
}

/// A process without the robot: runs its agents on forwarded actions until the
/// mission ends (or the robot goes away). Its recorder's records come back with it.
pub async fn serve_agents(
    plan: &ProcessPlan,
    scenario: &Scenario,
    seed: u64,
) -> Result<(ServedUntil, Vec<roar_runtime::Record>), String> {
    // The domain's pure functions are the functional layer's; this rover is never
    // stepped: the robot process owns the real one.
    let domain = FunctionalLayer::new(mission::new_rover(scenario, seed)?);
    let session = open_action_session(&plan.robot_endpoint, false).await?;
    let forwarder = ZenohForwarder::open(&session, &plan.system)
        .await
        .map_err(|e| format!("cannot reach the robot's actions: {e}"))?;
    let (ended_tx, mut ended_rx) = watch::channel(None);
    let _ended = session
        .declare_subscriber(wire::Keys::new(&plan.system).mission())
        .callback(move |sample| {
            if let Ok(ended) = wire::decode::<wire::MissionEnded>(&sample.payload().to_bytes()) {
                ended_tx.send_replace(Some(ended));
            }
        })
        .await
        .map_err(|e| format!("cannot follow the mission: {e}"))?;
    let f = Forwarded(forwarder.clone());
    let agents = spec::agents(spec::Implementations {
        domain,
        _2dmap: f.clone(),
        _2dpath: f.clone(),
        _3dmap: f.clone(),
        _3dpath: f.clone(),
        control: f.clone(),
        laser2d: f.clone(),
        nav: f.clone(),
        pos: f.clone(),
        stereo: f.clone(),
        target_pos: f.clone(),
        travmap: f,
    });
    let agents = in_publishing_scope(agents, forwarder.recipe_log());
    let recorder_started = Instant::now();
    let system = spawn_local(agents, plan)?;
    // The robot's agents are enough to start: the mission waits for everyone else.
    let link = join(&system, plan, &[]).await?;
    let mut robot = forwarder.robot_up();
    let seen = tokio::time::timeout(plan.wait_agents, robot.wait_for(|up| *up))
        .await
        .is_ok_and(|r| r.is_ok());
    if !seen {
        link.close().await;
        return Err(format!(
            "no robot process seen on {} within {:?}",
            plan.robot_endpoint, plan.wait_agents
        ));
    }
    let until = tokio::select! {
        ended = ended_rx.wait_for(Option::is_some) => match ended.ok().and_then(|e| e.clone()) {
            Some(ended) => ServedUntil::MissionEnded(ended),
            None => ServedUntil::RobotGone,
        },
        _ = robot.wait_for(|up| !*up) => ServedUntil::RobotGone,
    };
    // The robot may say the mission ended just before its token goes.
    let until = match (until, ended_rx.borrow().clone()) {
        (ServedUntil::RobotGone, Some(ended)) => ServedUntil::MissionEnded(ended),
        (until, _) => until,
    };
    let ended_at = Instant::now();
    tokio::time::sleep(LINGER).await;
    let mut records = system.recorder().records();
    if let ServedUntil::MissionEnded(ended) = &until {
        let began = ended_at - Duration::from_micros(ended.real_us);
        let late = began.saturating_duration_since(recorder_started);
        mission::to_simulated_time(&mut records, late, plan.time_scale);
    }
    link.close().await;
    drop(system);
    let _ = session.close().await;
    Ok((until, records))
}
