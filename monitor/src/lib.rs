//! The live monitor of a ROAR system, and the constraint graph's drawing it shares with
//! the rover's report.
//!
//! Shape. [`layout`] places the agents of a constraint graph, [`graph`] draws it with
//! the report's colours over the small SVG writer [`svg`]: the report and the monitor
//! draw the graph with this one code.

pub mod graph;
pub mod layout;
pub mod svg;
