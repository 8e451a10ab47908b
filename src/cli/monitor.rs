//! `--monitor <addr>`: the mission watched live in a browser.
//!
//! The monitor's page follows the mission as it happens, so the mission cannot run on
//! the paused clock (a simulated minute would go by in a blink): it runs on the real
//! clock, `--time-scale` simulated seconds per second (default
//! [`DEFAULT_MONITOR_TIME_SCALE`]), every agent in this process. The monitor is
//! `roar_monitor`, fed by the system's own recorder; when the mission is over the page
//! is told that the system is gone, and the CLI concludes as without a monitor.

use std::net::SocketAddr;
use std::time::Duration;

use roar_monitor::{Feed, MonitorOptions, SystemDescription};

use crate::agents::with_functional_layer;
use crate::mission::{self, MissionOptions, MissionOutcome, Scenario};

/// Simulated seconds per real second when `--monitor` is given without `--time-scale`:
/// slow enough to watch the recoveries and negotiations happen.
pub const DEFAULT_MONITOR_TIME_SCALE: f64 = 5.0;

/// How long the pages are given to receive the last state once the mission is over.
const LAST_STATE_GRACE: Duration = Duration::from_millis(500);

/// The system's name on the page.
const SYSTEM_NAME: &str = "rover";

/// Why a monitored mission did not run.
#[derive(Debug, thiserror::Error)]
pub enum MonitoredError {
    #[error("cannot start the mission's runtime: {0}")]
    Runtime(std::io::Error),
    #[error("{0}")]
    NotStarted(String),
    #[error("{0}")]
    Monitor(#[from] roar_monitor::ServeError),
}

/// Flies `scenario` on the real clock at `scale`, serving its monitor on `addr`;
/// `announce` is told the page's address once it is served.
pub fn run_monitored(
    scenario: &Scenario,
    seed: u64,
    options: &MissionOptions,
    addr: SocketAddr,
    monitor: MonitorOptions,
    announce: &dyn Fn(&str),
) -> Result<MissionOutcome, MonitoredError> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(MonitoredError::Runtime)?;
    runtime.block_on(async {
        let rover = mission::new_rover(scenario, seed).map_err(MonitoredError::NotStarted)?;
        let agents = with_functional_layer(&rover);
        let description = SystemDescription::of_models(SYSTEM_NAME, &agents.models)
            .with_time_scale(options.scale());
        let started = tokio::time::Instant::now();
        let system = agents.spawn().map_err(|e| {
            MonitoredError::NotStarted(format!("the generated agents do not run: {e}"))
        })?;
        let (feed, following) = Feed::from_recorder(description, system.recorder().clone());
        let mut server = roar_monitor::serve(addr, feed, monitor).await?;
        announce(&server.url());
        let options = MissionOptions {
            recorder_started: Some(started),
            ..options.clone()
        };
        let outcome = mission::operate(scenario, seed, &options, &rover, &system).await;
        following.end();
        server.feed_ended().await;
        tokio::time::sleep(LAST_STATE_GRACE).await;
        Ok(outcome)
    })
}
