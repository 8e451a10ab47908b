//! The mission scenarios: a world preset, a fault schedule and what the operator asks.

use serde::Serialize;

use crate::sim::{Fault, FaultKind, Preset};

/// A glare the bench can compensate by lowering its exposure (up to 4, see
/// [`FaultKind::StereoOverExposed`]).
const COMPENSABLE_GLARE: f64 = 3.0;

/// When `tour` asks for the target: pos drives on 3DMap, in the rough band.
const TOUR_TARGET_AT: f64 = 21.0;
/// When `agent-killed` blinds the bench: pos drives on 3DMap, in the rough band.
const KILLED_GLARE_AT: f64 = 30.0;
/// When `agent-killed` kills laser2D: pos drives on 2DMap fed by it by then.
const LASER_KILLED_AT: f64 = 40.0;

/// When the glare blinds the bench in `tour`: targetPos holds it by then.
const TOUR_GLARE_AT: f64 = 24.0;

/// One mission: where, what goes wrong and when, and what is asked of the system.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    pub name: &'static str,
    pub summary: &'static str,
    pub preset: Preset,
    pub faults: Vec<Fault>,
    /// When the operator also asks for the target to be tracked (`targetPos::tracked`),
    /// simulated seconds.
    pub track_target_at: Option<f64>,
    /// The mission fails when the goal is not reached by then, simulated seconds.
    pub time_limit: f64,
}

/// The names of every scenario, in the CLI's order.
pub const SCENARIO_NAMES: [&str; 8] = [
    "reach",
    "rough",
    "stereo-failure",
    "target-conflict",
    "path-not-found",
    "temporary-failure",
    "agent-killed",
    "tour",
];

/// Every scenario, in the CLI's order.
pub fn scenarios() -> Vec<Scenario> {
    SCENARIO_NAMES.iter().filter_map(|n| scenario(n)).collect()
}

/// The scenario called `name`.
pub fn scenario(name: &str) -> Option<Scenario> {
    let s = |summary, preset, faults, track_target_at, time_limit| Scenario {
        name: SCENARIO_NAMES
            .iter()
            .find(|n| **n == name)
            .copied()
            .unwrap_or(""),
        summary,
        preset,
        faults,
        track_target_at,
        time_limit,
    };
    Some(match name {
        "reach" => s(
            "reach coordinates on flat ground among rocks (2D navigation)",
            Preset::Reach,
            vec![],
            None,
            150.0,
        ),
        "rough" => s(
            "cross a rough band: 2D, then 3D navigation (Listing 2), then 2D again",
            Preset::Rough,
            vec![],
            None,
            200.0,
        ),
        "stereo-failure" => s(
            "the stereo bench is blinded on rough ground: pos falls back on 2DMap fed by \
             laser2D, not stereo (Figure 5)",
            Preset::Rough,
            vec![Fault::stereo_over_exposed(30.0, None)],
            None,
            200.0,
        ),
        "target-conflict" => s(
            "a target must be tracked while 3DMap holds the stereo bench: pos switches to \
             2DMap and targetPos gets the bench (Figure 6)",
            Preset::Rough,
            vec![],
            Some(30.0),
            200.0,
        ),
        "path-not-found" => s(
            "3DPath finds no path for a while: the map is cleared, a panoramic view taken, \
             and 3D navigation resumes (Listing 3)",
            Preset::Rough,
            vec![Fault::path_not_found(20.0, Some(1.2))],
            None,
            200.0,
        ),
        "temporary-failure" => s(
            "glare over-exposes the stereo bench; it lowers its exposure and streams again \
             while what depends on it waits (Figure 4)",
            Preset::Reach,
            vec![Fault {
                at: 8.0,
                duration: Some(6.0),
                kind: FaultKind::StereoOverExposed {
                    glare: COMPENSABLE_GLARE,
                },
            }],
            None,
            150.0,
        ),
        "agent-killed" => s(
            "the stereo bench is blinded on rough ground, pos goes on with laser2D, and \
             laser2D's process dies: the mission fails with agent down, and stops cleanly",
            Preset::Rough,
            vec![
                Fault::stereo_over_exposed(KILLED_GLARE_AT, None),
                Fault::agent_killed(LASER_KILLED_AT, "laser2D"),
            ],
            None,
            200.0,
        ),
        "tour" => s(
            "flat ground, a rough band where the target is asked while 3DMap holds the \
             stereo bench (pos gives it up, Figure 6), then a blinding glare: the target is \
             lost, pos takes 3D back, and the glare sends it to 2DMap on laser2D (Figure 5)",
            Preset::Tour,
            // The target is asked just inside the rough band, while pos runs its 3D
            // strategy; its 2D fallback on laser data crosses the rest of the band by
            // getting round the slopes the rover felt (the laser sweeps over them).
            vec![Fault::stereo_over_exposed(TOUR_GLARE_AT, Some(15.0))],
            Some(TOUR_TARGET_AT),
            320.0,
        ),
        _ => return None,
    })
}
