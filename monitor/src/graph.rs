//! The constraint graph drawn with the report's colours: holding, pending (a make being
//! reached), paused, temporarily failed, blocked by a conflict.
//!
//! Shape. One drawing for the rover's report and the live monitor: a [`GraphPanel`]
//! (the graph at one instant and what to draw as blocked) is drawn by [`draw_panel`]
//! at the places a [`GraphLayout`] gives, the layout computed once over every
//! constraint a run sent ([`layout_of_records`]) so that an agent stays where it is
//! from one instant to the next and only what changed moves. The report lays several
//! panels on its page; the monitor draws one, [`panel_svg`], as a document of its own.

use roar_runtime::record::{ConstraintGraph, Edge, Event, Record};
use roar_runtime::{ConstraintId, ConstraintKind, LifeState, MISSION};

use crate::layout::{self, GraphLayout};
use crate::svg::{Anchor, Svg, esc, num, text_width, truncate};

/// The width of one panel.
pub const PANEL_WIDTH: f64 = 570.0;
/// The height of one layer of agents.
pub const LAYER_GAP: f64 = 72.0;
const NODE_HEIGHT: f64 = 24.0;
/// The height of a panel's heading, above its first layer.
pub const PANEL_TOP: f64 = 46.0;

/// The arrow heads the edges end with, for the document's `<defs>`.
pub const ARROW_MARKERS: &str = "\
<marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"10\" refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto-start-reverse\">\
<path d=\"M0,0 L10,5 L0,10 z\" fill=\"#333333\"/></marker>\n\
<marker id=\"arrow-red\" viewBox=\"0 0 10 10\" refX=\"10\" refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto-start-reverse\">\
<path d=\"M0,0 L10,5 L0,10 z\" fill=\"#c0152f\"/></marker>\n\
<marker id=\"arrow-grey\" viewBox=\"0 0 10 10\" refX=\"10\" refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto-start-reverse\">\
<path d=\"M0,0 L10,5 L0,10 z\" fill=\"#999999\"/></marker>\n";

/// The constraint graph at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphPanel {
    /// What the panel shows, for its heading.
    pub caption: String,
    /// Simulated time, s.
    pub time: f64,
    /// The graph after the records with `seq < upto`.
    pub upto: u64,
    pub graph: ConstraintGraph,
    /// Constraints to draw as blocked (the one a conflict rejected).
    pub blocked: Vec<ConstraintId>,
}

/// A time as the report prints it.
pub fn time_text(t: f64) -> String {
    if t.is_finite() {
        format!("{t:.1} s")
    } else {
        "(no time)".to_string()
    }
}

/// The height of a panel laid out by `layout`.
pub fn panel_height(layout: &GraphLayout) -> f64 {
    PANEL_TOP + layout.layers as f64 * LAYER_GAP
}

/// One layout for all the panels, over every constraint the run sent: the hierarchy
/// of the whole run, so that an agent idle at one instant still sits where it works.
pub fn layout_of_records(records: &[Record]) -> GraphLayout {
    let mut nodes: Vec<String> = records.iter().map(|r| r.agent.clone()).collect();
    let mut edges: Vec<(String, String)> = Vec::new();
    for r in records {
        if let Event::ConstraintSent { to, .. } = &r.event {
            nodes.push(to.clone());
            edges.push((r.agent.clone(), to.clone()));
        }
    }
    nodes.sort();
    nodes.dedup();
    edges.sort();
    edges.dedup();
    layout::layout(&nodes, &edges, MISSION)
}

/// The legend of the edges' strokes, a row from `(x, y)`; returns the y below it.
pub fn edge_legend(svg: &mut Svg, mut x: f64, y: f64) -> f64 {
    let items = [
        ("stroke=\"#333333\" stroke-width=\"2\"", "holding"),
        (
            "stroke=\"#333333\" stroke-width=\"1.5\" stroke-dasharray=\"5 3\"",
            "pending (make: being reached)",
        ),
        (
            "stroke=\"#999999\" stroke-width=\"1.5\" stroke-dasharray=\"2 3\"",
            "paused",
        ),
        (
            "stroke=\"#c0152f\" stroke-width=\"2\"",
            "temporarily failed",
        ),
        (
            "stroke=\"#c0152f\" stroke-width=\"2\" stroke-dasharray=\"6 3\"",
            "blocked by a conflict",
        ),
    ];
    for (style, label) in items {
        svg.line((x, y), (x + 24.0, y), style);
        svg.text(x + 30.0, y + 4.0, Anchor::Start, "font-size=\"11\"", label);
        x += 44.0 + text_width(label, 11.0);
    }
    y + 10.0
}

/// Page position of a node's centre inside a panel.
fn node_centre(layout: &GraphLayout, name: &str, (px, py): (f64, f64)) -> Option<(f64, f64)> {
    let place = layout.place(name)?;
    Some((
        px + 12.0 + place.x * (PANEL_WIDTH - 24.0),
        py + PANEL_TOP + NODE_HEIGHT / 2.0 + place.layer as f64 * LAYER_GAP,
    ))
}

fn node_width(name: &str) -> f64 {
    text_width(name, 11.0) + 14.0
}

/// How an edge of a panel is stroked: the state most worth seeing among its constraints.
fn edge_style(edges: &[&Edge], blocked: &[ConstraintId]) -> (&'static str, &'static str) {
    let any = |f: &dyn Fn(&Edge) -> bool| edges.iter().any(|e| f(e));
    if any(&|e| blocked.contains(&e.id)) {
        (
            "stroke=\"#c0152f\" stroke-width=\"2\" stroke-dasharray=\"6 3\"",
            "arrow-red",
        )
    } else if any(&|e| e.state == LifeState::TemporarilyFailed) {
        ("stroke=\"#c0152f\" stroke-width=\"2\"", "arrow-red")
    } else if any(&|e| e.state == LifeState::Paused) {
        (
            "stroke=\"#999999\" stroke-width=\"1.5\" stroke-dasharray=\"2 3\"",
            "arrow-grey",
        )
    } else if any(&|e| e.state == LifeState::Pending) {
        (
            "stroke=\"#333333\" stroke-width=\"1.5\" stroke-dasharray=\"5 3\"",
            "arrow",
        )
    } else {
        ("stroke=\"#333333\" stroke-width=\"2\"", "arrow")
    }
}

/// The first goal of an edge, without its target's name (the arrow says it).
fn edge_label(edges: &[&Edge]) -> String {
    let first = edges.first().map_or(String::new(), |e| {
        let kind = match e.kind {
            ConstraintKind::Make => "make",
            ConstraintKind::Ensure => "ensure",
        };
        let goal = e.goal.replace(&format!("{}::", e.to), "");
        format!("{kind} {goal}")
    });
    let mut label = truncate(&first, 26);
    if edges.len() > 1 {
        label.push_str(&format!(" (+{})", edges.len() - 1));
    }
    label
}

/// Draws `panel` in the rectangle of [`PANEL_WIDTH`] by `height` at `(px, py)`, its agents
/// where `layout` places them: every agent of the layout, greyed when no constraint of
/// the panel touches it.
pub fn draw_panel(
    svg: &mut Svg,
    layout: &GraphLayout,
    panel: &GraphPanel,
    (px, py): (f64, f64),
    height: f64,
) {
    svg.open_group(&format!("class=\"panel\" data-upto=\"{}\"", panel.upto));
    svg.rect(
        px,
        py,
        PANEL_WIDTH,
        height,
        "fill=\"#fafafa\" stroke=\"#bbbbbb\" rx=\"6\"",
    );
    // "before: what" as a bold heading and a line of detail.
    let (head, detail) = panel
        .caption
        .split_once(": ")
        .unwrap_or((panel.caption.as_str(), ""));
    svg.text(
        px + 10.0,
        py + 17.0,
        Anchor::Start,
        "font-size=\"12\" font-weight=\"bold\"",
        &truncate(&format!("{}, t = {}", head, time_text(panel.time)), 80),
    );
    svg.text(
        px + 10.0,
        py + 32.0,
        Anchor::Start,
        "font-size=\"11\"",
        &truncate(detail, 84),
    );
    // Edges grouped by (from, to), in id order within a group.
    let mut groups: Vec<((&str, &str), Vec<&Edge>)> = Vec::new();
    for e in panel.graph.edges.values() {
        let key = (e.from.as_str(), e.to.as_str());
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(e),
            None => groups.push((key, vec![e])),
        }
    }
    groups.sort_by(|a, b| a.0.cmp(&b.0));
    let active: Vec<&str> = groups.iter().flat_map(|((a, b), _)| [*a, *b]).collect();
    for (i, ((from, to), edges)) in groups.iter().enumerate() {
        // Edges into the same agent take turns for the label rows.
        let sharing = groups[..i].iter().filter(|((_, t), _)| t == to).count();
        let edge = DrawnEdge {
            from,
            to,
            edges,
            sharing,
        };
        draw_edge(svg, layout, (px, py), &edge, &panel.blocked);
    }
    for place in &layout.nodes {
        let Some((cx, cy)) = node_centre(layout, &place.name, (px, py)) else {
            continue;
        };
        let w = node_width(&place.name);
        let (fill, stroke, text) = if place.name == MISSION {
            ("#333333", "#333333", "#ffffff")
        } else if active.contains(&place.name.as_str()) {
            ("#ffffff", "#333333", "#111111")
        } else {
            ("#f0f0f0", "#cccccc", "#aaaaaa")
        };
        svg.rect(
            cx - w / 2.0,
            cy - NODE_HEIGHT / 2.0,
            w,
            NODE_HEIGHT,
            &format!("fill=\"{fill}\" stroke=\"{stroke}\" rx=\"5\""),
        );
        svg.text(
            cx,
            cy + 4.0,
            Anchor::Middle,
            &format!("font-size=\"11\" fill=\"{text}\""),
            &place.name,
        );
    }
    svg.close_group();
}

/// The constraints from one agent to another, drawn as one arrow.
struct DrawnEdge<'a> {
    from: &'a str,
    to: &'a str,
    edges: &'a [&'a Edge],
    /// How many arrows into `to` were drawn before this one.
    sharing: usize,
}

fn draw_edge(
    svg: &mut Svg,
    layout: &GraphLayout,
    origin: (f64, f64),
    edge: &DrawnEdge,
    blocked: &[ConstraintId],
) {
    let DrawnEdge {
        from,
        to,
        edges,
        sharing,
    } = *edge;
    let (Some(a), Some(b)) = (
        node_centre(layout, from, origin),
        node_centre(layout, to, origin),
    ) else {
        return;
    };
    let (style, arrow) = edge_style(edges, blocked);
    let half = NODE_HEIGHT / 2.0;
    let (d, mid) = if b.1 > a.1 + 1.0 {
        // Downwards, the usual case: from the bottom of one box to the top of the other.
        let (s, e) = ((a.0, a.1 + half), (b.0, b.1 - half));
        // The label just above the target, where fanned-out edges are apart; on two
        // rows alternating between neighbouring targets so that labels do not collide.
        let stagger = layout
            .nodes
            .iter()
            .filter(|n| layout.place(to).is_some_and(|t| t.layer == n.layer))
            .position(|n| n.name == to)
            .unwrap_or(0)
            + sharing;
        let ly = e.1 - if stagger % 2 == 0 { 7.0 } else { 19.0 };
        let f = ((ly - s.1) / (e.1 - s.1)).clamp(0.0, 1.0);
        (
            format!("M{},{} L{},{}", num(s.0), num(s.1), num(e.0), num(e.1)),
            (s.0 + (e.0 - s.0) * f, ly),
        )
    } else {
        // Sideways or upwards (a cycle): a curve below both boxes.
        let (s, e) = ((a.0, a.1 + half), (b.0, b.1 + half));
        let low = s.1.max(e.1) + 28.0;
        let c = ((s.0 + e.0) / 2.0, low);
        (
            format!(
                "M{},{} Q{},{} {},{}",
                num(s.0),
                num(s.1),
                num(c.0),
                num(c.1),
                num(e.0),
                num(e.1)
            ),
            (c.0, (s.1.max(e.1) + low) / 2.0 + 4.0),
        )
    };
    let goals: Vec<String> = edges
        .iter()
        .map(|e| format!("{} {} ({:?})", e.id, e.goal, e.state))
        .collect();
    svg.raw(&format!("<path d=\"{d}\" fill=\"none\" {style} marker-end=\"url(#{arrow})\"><title>{}</title></path>\n", esc(&format!("{from} → {to}: {}", goals.join("; ")))));
    svg.text(mid.0, mid.1, Anchor::Middle, "font-size=\"9\" fill=\"#333333\" stroke=\"#fafafa\" stroke-width=\"3\" paint-order=\"stroke\"", &edge_label(edges));
}

/// Margin around the panel of [`panel_svg`].
const MARGIN: f64 = 10.0;

/// `panel` as an SVG document of its own, with the edges' legend under it: the live
/// monitor's picture of the graph.
pub fn panel_svg(layout: &GraphLayout, panel: &GraphPanel) -> String {
    let mut svg = Svg::default();
    svg.raw("<defs>\n");
    svg.raw(ARROW_MARKERS);
    svg.raw("</defs>\n");
    let height = panel_height(layout);
    draw_panel(&mut svg, layout, panel, (MARGIN, MARGIN), height);
    // The legend is wider than a panel: two rows would need their own layout, so the
    // document is as wide as the legend.
    let bottom = edge_legend(&mut svg, MARGIN, MARGIN + height + 16.0);
    svg.finish(
        LEGEND_WIDTH.max(PANEL_WIDTH + 2.0 * MARGIN),
        bottom + MARGIN,
    )
}

/// The width the edges' legend takes, margins included.
const LEGEND_WIDTH: f64 = 760.0;

#[cfg(test)]
mod tests {
    use super::*;
    use roar_runtime::record::Record;

    fn record(seq: u64, agent: &str, event: Event) -> Record {
        Record {
            seq,
            at_us: seq * 1000,
            agent: agent.to_string(),
            event,
        }
    }

    fn sent(seq: u64, from: &str, to: &str, id: u64) -> Record {
        record(
            seq,
            from,
            Event::ConstraintSent {
                id: ConstraintId(id),
                kind: ConstraintKind::Ensure,
                to: to.to_string(),
                goal: format!("{to}::ready == true"),
                recipe: None,
                serving: None,
                avoid: Vec::new(),
            },
        )
    }

    #[test]
    fn a_panel_of_its_own_is_a_document_with_each_state_stroked_as_the_report_does() {
        let records = vec![
            sent(0, MISSION, "arm", 1),
            sent(1, "arm", "gripper", 2),
            record(
                2,
                "gripper",
                Event::Transition {
                    id: ConstraintId(2),
                    state: LifeState::TemporarilyFailed,
                    failure: None,
                },
            ),
        ];
        let layout = layout_of_records(&records);
        let panel = GraphPanel {
            caption: "now: live".to_string(),
            time: 0.002,
            upto: 3,
            graph: ConstraintGraph::at(&records, 3),
            blocked: vec![ConstraintId(1)],
        };
        let doc = panel_svg(&layout, &panel);
        crate::svg::check_well_formed(&doc).expect("well-formed");
        for name in ["arm", "gripper", MISSION] {
            assert!(doc.contains(&format!(">{name}</text>")), "{name} drawn");
        }
        // arm -> gripper temporarily failed: red, solid; mission -> arm blocked: red, dashed.
        assert!(doc.contains("stroke=\"#c0152f\" stroke-width=\"2\" marker-end"));
        assert!(
            doc.contains(
                "stroke=\"#c0152f\" stroke-width=\"2\" stroke-dasharray=\"6 3\" marker-end"
            )
        );
        assert!(doc.contains("blocked by a conflict"));
    }
}
