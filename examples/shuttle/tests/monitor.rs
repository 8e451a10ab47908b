//! The live monitor on the shuttle, from the user's side: the page's state built from
//! the shuttle's own generated agents and the records of an order, as `roar-monitor`
//! shows any system (the rover's `--monitor` and `roar monitor` feed it the same way).

use roar_monitor::SystemDescription;
use roar_monitor::state::{Answer, MonitorState};
use warehouse_shuttle::Shuttle;
use warehouse_shuttle::mission::{self, Scenario};
use warehouse_shuttle::world::Warehouse;

#[tokio::test(start_paused = true)]
async fn the_monitor_shows_the_shuttles_agents_the_negotiation_for_the_mast_and_the_order_done() {
    let outcome = mission::run(Scenario::Nominal).await;
    assert!(outcome.result.is_ok(), "{}", outcome.timeline);
    let models = Shuttle::new(Warehouse::new([], 0.0, Default::default()))
        .agents()
        .models;
    let mut state = MonitorState::new(SystemDescription::of_models("shuttle", &models));
    state.apply(outcome.records);
    state.end();
    let page = state.snapshot(0);

    let agents: Vec<&str> = page.agents.iter().map(|a| a.name.as_str()).collect();
    for agent in ["rail", "lift", "fork", "job"] {
        assert!(agents.contains(&agent), "{agent} shown: {agents:?}");
    }
    let delivered = (page.agents.iter().find(|a| a.name == "job"))
        .and_then(|job| job.variables.iter().find(|v| v.name == "delivered"))
        .and_then(|v| v.value.as_deref());
    assert_eq!(delivered, Some("true"), "the order's end reaches the page");
    // The fork needed the mast the driving rail kept stowed: the rail gave way.
    let switched = page
        .negotiations
        .iter()
        .find(|n| n.answer == Answer::Switched)
        .and_then(|n| n.switched_to.as_deref());
    assert_eq!(switched, Some("hold_unstowed"), "{:?}", page.negotiations);
    assert!(
        page.timeline
            .iter()
            .any(|span| span.recipe == "hold_unstowed"),
        "the recipes over time show the switch: {:?}",
        page.timeline
    );
    assert!(!page.live, "the order is over: the system is gone");
    assert!(page.graph.svg.contains("<svg "), "the graph is drawn");
}
