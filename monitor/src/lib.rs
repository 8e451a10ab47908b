//! The live monitor of a ROAR system, and the constraint graph's drawing it shares with
//! the rover's report.
//!
//! Shape. [`layout`] places the agents of a constraint graph, [`graph`] draws it with
//! the report's colours over the small SVG writer [`svg`]: the report and the monitor
//! draw the graph with this one code. The monitor is fed ([`feed`]) a plain
//! description of the agents and the runtime's own records, from an in-process
//! recorder or from anywhere else, folds them into what a page shows ([`state`]) and
//! serves that page live over HTTP ([`server`]).
//!
//! ```no_run
//! # async fn run(system: roar_runtime::System, models: Vec<roar_runtime::AgentModel>) {
//! use roar_monitor::{Feed, MonitorOptions, SystemDescription};
//! let description = SystemDescription::of_models("kitchen", &models);
//! let (feed, _following) = Feed::from_recorder(description, system.recorder().clone());
//! let addr = "127.0.0.1:8080".parse().unwrap();
//! let monitor = roar_monitor::serve(addr, feed, MonitorOptions::default()).await.unwrap();
//! println!("open {}", monitor.url());
//! # }
//! ```

pub mod feed;
pub mod graph;
pub mod layout;
pub mod server;
pub mod state;
pub mod svg;

pub use feed::{Feed, FeedSender, RecorderFeed, SystemDescription};
pub use server::{MonitorOptions, MonitorServer, ServeError, serve};
pub use state::Snapshot;
