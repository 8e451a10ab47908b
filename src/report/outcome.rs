//! A mission's outcome as report input, and the words both the report and the CLI use
//! for it (one summary, so the picture and the terminal never disagree).

use nalgebra::Point2;

use super::{MODE_2D, MODE_3D, MapView, Marker, MarkerKind, PathPoint, ReportInput};
use crate::mission::{MissionOutcome, Negotiation, Recovery};
use crate::sim::{FaultKind, FaultTransition};

/// What a fault is called in the report and the terminal.
pub fn fault_label(kind: &FaultKind) -> String {
    match kind {
        FaultKind::StereoOverExposed { glare } => format!("stereo over-exposed (glare x{glare})"),
        FaultKind::LaserDown => "laser2D down".to_string(),
        FaultKind::PathNotFound => "3DPath finds no path".to_string(),
        FaultKind::AgentKilled { agent } => format!("agent {agent} killed"),
        FaultKind::ActionError { agent, error } => format!("an action of {agent} fails: {error}"),
        FaultKind::ActionPanic { agent } => format!("an action of {agent} panics"),
        FaultKind::ActionHang { agent } => format!("an action of {agent} hangs"),
        FaultKind::MessagesDelayed { agent, delay } => {
            format!("the messages to {agent} delayed {delay:.2} s")
        }
        FaultKind::MessagesDuplicated { agent } => format!("the messages to {agent} duplicated"),
    }
}

pub fn recovery_label(r: &Recovery) -> String {
    format!("{}: {} failed, {} chosen", r.agent, r.failed, r.chosen)
}

pub fn negotiation_label(n: &Negotiation) -> String {
    match &n.switched_to {
        Some(recipe) => format!("{} gave way: switched to {recipe}", n.asked),
        None => format!("{} could not give way", n.asked),
    }
}

/// The navigation a sample was driven in: the planner pos runs (its strategy names
/// it), else the mode `Nav` selected (`flat` is driven in 2D, `rough` in 3D).
pub fn navigation_mode(strategy: &str, selected: &str) -> String {
    let mode = if strategy.starts_with("3DPath") {
        MODE_3D
    } else if strategy.starts_with("2DPath") {
        MODE_2D
    } else {
        match selected {
            "flat" => MODE_2D,
            "rough" => MODE_3D,
            other => other,
        }
    };
    mode.to_string()
}

/// The end-of-mission summary, one line per fact.
pub fn summary_lines(outcome: &MissionOutcome) -> Vec<String> {
    let verdict = if outcome.succeeded() {
        "mission succeeded"
    } else {
        "mission FAILED"
    };
    let reached = if outcome.reached {
        "goal reached".to_string()
    } else {
        format!("goal not reached ({:.1} m to go)", outcome.distance_to_goal)
    };
    let mut lines = vec![
        format!(
            "{verdict}: {reached} in {:.1} s of simulated time, {:.1} m driven, {} leg(s), {} collision(s)",
            outcome.sim_time, outcome.distance, outcome.legs, outcome.collisions
        ),
        format!(
            "{} recovery(ies), {} negotiation(s), {} fault transition(s){}",
            outcome.recoveries.len(),
            outcome.negotiations.len(),
            outcome.faults.len(),
            match outcome.target_tracked {
                Some(true) => ", target tracked",
                Some(false) => ", target NOT tracked",
                None => "",
            }
        ),
    ];
    let strategies = outcome.strategies();
    if !strategies.is_empty() {
        lines.push(format!("strategies: {}", strategies.join(" → ")));
    }
    if !outcome.leaked.is_empty() {
        lines.push(format!(
            "{} constraint(s) still alive after the mission",
            outcome.leaked.len()
        ));
    }
    lines
}

fn marker_rank(kind: MarkerKind) -> u8 {
    match kind {
        MarkerKind::FaultStart => 0,
        MarkerKind::FaultEnd => 1,
        MarkerKind::Recovery => 2,
        MarkerKind::Negotiation => 3,
    }
}

impl ReportInput {
    /// The report of a mission; `description` says what the scenario is about.
    pub fn from_outcome(outcome: &MissionOutcome, description: &str) -> Self {
        let path = outcome
            .samples
            .iter()
            .map(|s| PathPoint {
                time: s.time,
                position: s.pose.position(),
                mode: navigation_mode(&s.strategy, &s.mode),
                strategy: s.strategy.clone(),
            })
            .collect();
        let mut markers: Vec<Marker> = outcome
            .faults
            .iter()
            .map(|f| {
                let (kind, fault) = match &f.transition {
                    FaultTransition::Started { fault } => (MarkerKind::FaultStart, fault),
                    FaultTransition::Ended { fault } => (MarkerKind::FaultEnd, fault),
                };
                let verb = if kind == MarkerKind::FaultStart {
                    ""
                } else {
                    "end of "
                };
                Marker {
                    time: f.time,
                    kind,
                    label: format!("{verb}{}", fault_label(&fault.kind)),
                    at: Some(Point2::new(f.pose.x, f.pose.y)),
                }
            })
            .collect();
        markers.extend(outcome.recoveries.iter().map(|r| Marker {
            time: r.time,
            kind: MarkerKind::Recovery,
            label: recovery_label(r),
            at: None,
        }));
        markers.extend(outcome.negotiations.iter().map(|n| Marker {
            time: n.time,
            kind: MarkerKind::Negotiation,
            label: negotiation_label(n),
            at: None,
        }));
        // In time order; at the same instant the fault first, then what it caused.
        markers.sort_by(|a, b| {
            a.time
                .total_cmp(&b.time)
                .then_with(|| marker_rank(a.kind).cmp(&marker_rank(b.kind)))
        });
        ReportInput {
            title: format!(
                "ROAR rover: scenario {} (seed {})",
                outcome.scenario, outcome.seed
            ),
            description: description.to_string(),
            summary: summary_lines(outcome),
            map: MapView::of(&outcome.world),
            path,
            markers,
            records: outcome.records.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_path_shows_the_navigation_in_use_not_only_the_ground() {
        // Blinded on rough ground, pos drives in 2D: the path says so.
        assert_eq!(
            navigation_mode(
                "2DPath_reach_goal_without_stereo via 2DMap<-laser2D",
                "rough"
            ),
            MODE_2D
        );
        assert_eq!(
            navigation_mode("3DPath_reach_goal via 3DMap<-stereo", "flat"),
            MODE_3D
        );
        // Before pos has chosen, the mode Nav selected.
        assert_eq!(navigation_mode("", "rough"), MODE_3D);
        assert_eq!(navigation_mode("", "flat"), MODE_2D);
        assert_eq!(navigation_mode("", "unknown"), "unknown");
    }

    #[test]
    fn fault_labels_name_the_fault() {
        assert_eq!(
            fault_label(&FaultKind::AgentKilled {
                agent: "laser2D".to_string()
            }),
            "agent laser2D killed"
        );
        assert_eq!(
            fault_label(&FaultKind::PathNotFound),
            "3DPath finds no path"
        );
    }
}
