//! The report on hand-made inputs and on the simulator alone.

use nalgebra::Point2;

use super::instants::tests::stereo_failure_records;
use super::svg::check_well_formed;
use super::*;
use crate::sim::{Avoid, Preset, SegmentMap, Simulator};

fn point(time: f64, x: f64, mode: &str, strategy: &str) -> PathPoint {
    PathPoint {
        time,
        position: Point2::new(x, 10.0),
        mode: mode.to_string(),
        strategy: strategy.to_string(),
    }
}

/// A hand-made run on the `rough` world: 2D, then 3D, a stereo failure at 5 s.
fn stereo_failure_input() -> ReportInput {
    let world = Preset::Rough.build(3);
    let path = (0..=44)
        .map(|i| {
            let t = f64::from(i) * 0.5;
            let mode = if (7.0..23.0).contains(&(3.0 + t)) {
                MODE_3D
            } else {
                MODE_2D
            };
            point(
                t,
                3.0 + t,
                mode,
                if t < 5.0 {
                    "3DPath via 3DMap<-stereo"
                } else {
                    "2DPath via 2DMap<-laser2D"
                },
            )
        })
        .collect();
    ReportInput {
        title: "ROAR rover: scenario <stereo-failure> & co".to_string(),
        description: "the stereo bench is blinded".to_string(),
        summary: vec!["mission succeeded".to_string()],
        map: MapView::of(&world),
        path,
        markers: vec![Marker {
            time: 4.9,
            kind: MarkerKind::FaultStart,
            label: "stereo over-exposed".to_string(),
            at: None,
        }],
        records: stereo_failure_records(),
    }
}

fn count(doc: &str, needle: &str) -> usize {
    doc.matches(needle).count()
}

#[test]
fn a_report_is_well_formed_and_escapes_its_text() {
    let doc = render_svg(&stereo_failure_input());
    assert_eq!(check_well_formed(&doc), Ok(()));
    assert!(doc.contains("scenario &lt;stereo-failure&gt; &amp; co"));
    assert!(doc.starts_with("<?xml"));
}

#[test]
fn the_same_input_gives_the_same_bytes() {
    let input = stereo_failure_input();
    assert_eq!(render_svg(&input), render_svg(&input.clone()));
}

#[test]
fn a_fault_draws_figure_5_before_and_after_with_the_agents_involved() {
    let doc = render_svg(&stereo_failure_input());
    assert!(doc.contains("Figure 5: a failure and its recovery"));
    assert_eq!(count(&doc, "class=\"panel\""), 2);
    for agent in ["mission", "pos", "2DMap", "stereo", "laser2D"] {
        assert!(
            doc.contains(&format!(">{agent}</text>")),
            "{agent} is drawn"
        );
    }
    // The after panel names the recipe that replaced the failed one.
    assert!(doc.contains("segments_from_laser"));
    // The edge to stereo holds before, the edge to laser2D after.
    assert!(doc.contains("2DMap → stereo: #3"));
    assert!(doc.contains("2DMap → laser2D: #4"));
}

#[test]
fn the_path_is_coloured_by_mode_without_gaps() {
    let input = stereo_failure_input();
    let runs = mode_runs(&input.path);
    let modes: Vec<&str> = runs.iter().map(|(m, _)| *m).collect();
    assert_eq!(modes, ["2D", "3D", "2D"]);
    // Each run starts where the previous one ended.
    for pair in runs.windows(2) {
        let (end, start) = (pair[0].1.last(), pair[1].1.first());
        assert_eq!(end.map(|p| p.position), start.map(|p| p.position));
    }
    let doc = render_svg(&input);
    assert!(doc.contains("stroke=\"#1f6fb4\" stroke-width=\"3\" stroke-linejoin"));
    assert!(doc.contains("stroke=\"#e0660f\" stroke-width=\"3\" stroke-linejoin"));
    assert!(doc.contains(">2D navigation</text>") && doc.contains(">3D navigation</text>"));
    // The timeline shows both strategies.
    assert!(doc.contains(">3DPath via 3DMap&lt;-stereo</text>"));
    assert!(doc.contains(">2DPath via 2DMap&lt;-laser2D</text>"));
}

#[test]
fn a_marker_without_a_position_is_drawn_where_the_rover_was() {
    let input = stereo_failure_input();
    assert_eq!(position_at(&input.path, 4.9), Some(Point2::new(7.5, 10.0)));
    assert_eq!(position_at(&input.path, -1.0), Some(Point2::new(3.0, 10.0)));
    assert_eq!(position_at(&[], 1.0), None);
    let doc = render_svg(&input);
    assert!(doc.contains("1. 4.9 s  stereo over-exposed"));
}

/// The simulator alone: a 2D avoidance loop on the `reach` world, no agents.
#[test]
fn a_simulator_run_without_records_draws_its_world_and_path() {
    let mut sim = Simulator::preset(Preset::Reach, 42);
    let (mut map, avoid) = (SegmentMap::new(), Avoid::default());
    let goal = sim.world().goal;
    let mut path = Vec::new();
    for tick in 0..300 {
        let pose = sim.localise();
        if let Ok(scan) = sim.laser_scan() {
            map.merge_scan(&scan);
        }
        assert!(
            sim.command_velocity(avoid.command(&map, &pose, &goal))
                .is_ok()
        );
        let Ok(report) = sim.step(0.1) else {
            panic!("a 0.1 s step is valid");
        };
        if tick % 5 == 0 {
            path.push(PathPoint {
                time: report.time,
                position: report.pose.position(),
                mode: MODE_2D.to_string(),
                strategy: "Avoid".to_string(),
            });
        }
    }
    let world = sim.world().clone();
    let input = ReportInput {
        title: "simulator only".to_string(),
        description: String::new(),
        summary: Vec::new(),
        map: MapView::of(&world),
        path,
        markers: Vec::new(),
        records: Vec::new(),
    };
    let doc = render_svg(&input);
    assert_eq!(check_well_formed(&doc), Ok(()));
    // Every rock is a polygon of the map, and nothing else is a polygon there but the
    // start arrow (the goal is a circle, no target in this world).
    let map_group = doc
        .split("<g id=\"map\">")
        .nth(1)
        .and_then(|s| s.split("</g>").next())
        .unwrap_or("");
    assert_eq!(count(map_group, "<polygon"), world.rocks.len() + 1);
    assert_eq!(count(map_group, "<polyline"), 1);
    assert!(doc.contains("No decision events were recorded"));
    assert!(!doc.contains("class=\"panel\""));
}

#[test]
fn records_without_key_instants_show_the_busiest_graph() {
    let mut input = stereo_failure_input();
    input.markers.clear();
    let doc = render_svg(&input);
    assert!(doc.contains("when the most constraints were alive"));
    assert_eq!(count(&doc, "class=\"panel\""), 1);
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let mut input = stereo_failure_input();
    input.map.width = 0.0;
    input.map.height = f64::NAN;
    input.path.clear();
    input.markers.push(Marker {
        time: f64::INFINITY,
        kind: MarkerKind::Negotiation,
        label: String::new(),
        at: None,
    });
    let doc = render_svg(&input);
    assert_eq!(check_well_formed(&doc), Ok(()));
    assert!(!doc.contains("NaN") && !doc.contains("inf s"));
}

#[test]
fn long_summary_lines_wrap_at_spaces() {
    assert_eq!(wrap("a bb ccc dddd", 6), ["a bb", "    ccc", "    dddd"]);
    assert_eq!(wrap("short", 80), ["short"]);
    assert_eq!(wrap("", 80), [""]);
}
