//! The mission report: one SVG picture of what a run did.
//!
//! Shape. A report is drawn from a [`ReportInput`], plain data that a mission outcome,
//! a `--trace` file or a test can build: the world as drawn ([`MapView`]), the rover's
//! path samples, markers (faults, recoveries, negotiations) and the runtime's decision
//! records. From the records, [`instants`] finds the key instants (the paper's
//! Figures 5 and 6) and [`ConstraintGraph::at`] rebuilds the graph there; [`layout`]
//! places the agents once for every panel. Rendering is a pure function of the input
//! with every number printed at a fixed precision, so the same run gives the same bytes.
//!
//! The page, top to bottom: the title and the summary; the map (flat and rough zones,
//! rocks, start, goal, target, the path coloured by navigation mode, the markers); a
//! timeline of the active strategy; the constraint graph panels, before and after each
//! key instant.

pub mod instants;
pub mod outcome;

pub use roar_monitor::{layout, svg};

use nalgebra::Point2;
use roar_monitor::graph::{
    ARROW_MARKERS, GraphPanel, PANEL_WIDTH, draw_panel, edge_legend, layout_of_records, time_text,
};
use roar_runtime::record::{ConstraintGraph, Record};

use crate::sim::world::Rect;
use crate::sim::{Pose, World};
use instants::{Episode, FaultStart};
use svg::{Anchor, Svg, text_width, truncate};

/// The world as the report draws it.
#[derive(Clone, Debug, PartialEq)]
pub struct MapView {
    pub width: f64,
    pub height: f64,
    pub rough_zones: Vec<Rect>,
    /// Rock outlines, as polygons.
    pub rocks: Vec<Vec<Point2<f64>>>,
    pub start: Pose,
    pub goal: Point2<f64>,
    pub goal_tolerance: f64,
    /// Where the target starts, if there is one.
    pub target: Option<Point2<f64>>,
    /// The region a moving target stays in.
    pub target_region: Option<Rect>,
}

impl MapView {
    pub fn of(world: &World) -> Self {
        MapView {
            width: world.width,
            height: world.height,
            rough_zones: world.terrain.rough_zones().to_vec(),
            rocks: world.rocks.iter().map(|r| r.outline()).collect(),
            start: world.start,
            goal: world.goal,
            goal_tolerance: world.goal_tolerance,
            target: world.target.as_ref().map(|t| Point2::new(t.x, t.y)),
            target_region: world.target.as_ref().and_then(|t| t.region),
        }
    }
}

/// The navigation modes the path is coloured by ([`PathPoint::mode`]); any other
/// mode is drawn grey under its own name.
pub const MODE_2D: &str = "2D";
pub const MODE_3D: &str = "3D";

/// One sample of the rover's path.
#[derive(Clone, Debug, PartialEq)]
pub struct PathPoint {
    /// Simulated time, s.
    pub time: f64,
    pub position: Point2<f64>,
    /// The navigation mode in use ([`MODE_2D`], [`MODE_3D`]), colours the path.
    pub mode: String,
    /// The active strategy (pos's recipe and the map it runs on).
    pub strategy: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarkerKind {
    FaultStart,
    FaultEnd,
    Recovery,
    Negotiation,
}

/// Something that happened at a time, drawn on the map and the timeline.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    pub time: f64,
    pub kind: MarkerKind,
    pub label: String,
    /// Where it happened; taken from the path at `time` when unknown.
    pub at: Option<Point2<f64>>,
}

/// Everything a report shows. See the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportInput {
    pub title: String,
    pub description: String,
    /// Lines of the summary, printed under the title.
    pub summary: Vec<String>,
    pub map: MapView,
    pub path: Vec<PathPoint>,
    pub markers: Vec<Marker>,
    pub records: Vec<Record>,
}

const PAGE_WIDTH: f64 = 1200.0;
const MARGIN: f64 = 20.0;
const MAP_MAX_HEIGHT: f64 = 520.0;
const PANEL_GAP: f64 = 20.0;

/// The colour of a navigation mode's stretch of path.
fn mode_colour(mode: &str) -> &'static str {
    match mode {
        MODE_2D => "#1f6fb4",
        MODE_3D => "#e0660f",
        _ => "#777777",
    }
}

fn mode_name(mode: &str) -> &str {
    match mode {
        MODE_2D => "2D navigation",
        MODE_3D => "3D navigation",
        other => other,
    }
}

/// The report as an SVG document.
pub fn render_svg(input: &ReportInput) -> String {
    let mut svg = Svg::default();
    svg.raw(DEFS_BEFORE_ARROWS);
    svg.raw(ARROW_MARKERS);
    svg.raw(DEFS_AFTER_ARROWS);
    let mut y = header(&mut svg, input);
    y = map_section(&mut svg, input, y + 10.0);
    y = timeline(&mut svg, input, y + 16.0);
    y = graph_section(&mut svg, input, y + 24.0);
    svg.finish(PAGE_WIDTH, y + MARGIN)
}

/// The page's `<defs>` (the rough ground's hatching, then the graph's arrow heads) and
/// its white background.
const DEFS_BEFORE_ARROWS: &str = "<defs>\n\
<pattern id=\"rough\" width=\"8\" height=\"8\" patternUnits=\"userSpaceOnUse\" patternTransform=\"rotate(45)\">\
<rect width=\"8\" height=\"8\" fill=\"#e8d7b4\"/><line x1=\"0\" y1=\"0\" x2=\"0\" y2=\"8\" stroke=\"#c9b07e\" stroke-width=\"3\"/></pattern>\n";
const DEFS_AFTER_ARROWS: &str = "</defs>\n\
<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n";

/// Title, description and summary; returns the y below them.
fn header(svg: &mut Svg, input: &ReportInput) -> f64 {
    let mut y = MARGIN + 16.0;
    svg.text(
        MARGIN,
        y,
        Anchor::Start,
        "font-size=\"20\" font-weight=\"bold\"",
        &input.title,
    );
    if !input.description.is_empty() {
        y += 20.0;
        svg.text(
            MARGIN,
            y,
            Anchor::Start,
            "font-size=\"13\" fill=\"#444444\"",
            &input.description,
        );
    }
    for line in input
        .summary
        .iter()
        .flat_map(|l| wrap(l, SUMMARY_LINE_CHARS))
    {
        y += 18.0;
        svg.text(MARGIN, y, Anchor::Start, "font-size=\"13\"", &line);
    }
    y
}

/// The most characters of a summary line that fit the page.
const SUMMARY_LINE_CHARS: usize = 145;

/// `text` cut at spaces into lines of at most `width` characters (a longer word stands
/// alone on its line).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
            line.push_str("    ");
        } else if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    lines.push(line);
    lines
}

/// World to page coordinates for the map.
struct MapFrame {
    x0: f64,
    y0: f64,
    scale: f64,
    height: f64,
}

impl MapFrame {
    fn new(map: &MapView, top: f64) -> Self {
        let (w, h) = (map.width.max(1.0), map.height.max(1.0));
        let scale = ((PAGE_WIDTH - 2.0 * MARGIN) / w).min(MAP_MAX_HEIGHT / h);
        MapFrame {
            x0: MARGIN,
            y0: top,
            scale,
            height: h,
        }
    }

    fn at(&self, p: &Point2<f64>) -> (f64, f64) {
        (
            self.x0 + p.x * self.scale,
            self.y0 + (self.height - p.y) * self.scale,
        )
    }

    fn rect(&self, r: &Rect) -> (f64, f64, f64, f64) {
        let (x, y) = self.at(&Point2::new(r.min_x, r.max_y));
        (
            x,
            y,
            (r.max_x - r.min_x) * self.scale,
            (r.max_y - r.min_y) * self.scale,
        )
    }
}

/// The map and its legend; returns the y below them.
fn map_section(svg: &mut Svg, input: &ReportInput, top: f64) -> f64 {
    let map = &input.map;
    let frame = MapFrame::new(map, top);
    let (w, h) = (
        map.width.max(1.0) * frame.scale,
        map.height.max(1.0) * frame.scale,
    );
    svg.open_group("id=\"map\"");
    svg.rect(
        frame.x0,
        frame.y0,
        w,
        h,
        "fill=\"#eef2e4\" stroke=\"#888888\"",
    );
    for zone in &map.rough_zones {
        let (x, y, zw, zh) = frame.rect(zone);
        svg.rect(x, y, zw, zh, "fill=\"url(#rough)\" opacity=\"0.8\"");
    }
    for rock in &map.rocks {
        let points: Vec<(f64, f64)> = rock.iter().map(|p| frame.at(p)).collect();
        svg.poly(&points, true, "fill=\"#6e6a64\" stroke=\"#3f3c38\"");
    }
    if let Some(region) = &map.target_region {
        let (x, y, rw, rh) = frame.rect(region);
        svg.rect(
            x,
            y,
            rw,
            rh,
            "fill=\"none\" stroke=\"#8e44ad\" stroke-dasharray=\"4 3\"",
        );
    }
    if let Some(target) = &map.target {
        let (x, y) = frame.at(target);
        let d = 7.0;
        svg.poly(
            &[(x, y - d), (x + d, y), (x, y + d), (x - d, y)],
            true,
            "fill=\"#8e44ad\"",
        );
        svg.text(
            x + 10.0,
            y + 4.0,
            Anchor::Start,
            "font-size=\"11\" fill=\"#8e44ad\"",
            "target",
        );
    }
    let (gx, gy) = frame.at(&map.goal);
    svg.circle(
        gx,
        gy,
        (map.goal_tolerance * frame.scale).max(4.0),
        "fill=\"#2ca25f\" fill-opacity=\"0.35\" stroke=\"#1b7a43\" stroke-width=\"2\"",
    );
    svg.text(
        gx,
        gy - 10.0,
        Anchor::Middle,
        "font-size=\"12\" font-weight=\"bold\" fill=\"#1b7a43\"",
        "goal",
    );
    start_marker(svg, &frame, &map.start);
    path_runs(svg, &frame, &input.path);
    markers(svg, &frame, input);
    svg.close_group();
    let y = legend(svg, input, top + h + 18.0);
    marker_list(svg, input, y + 14.0)
}

fn start_marker(svg: &mut Svg, frame: &MapFrame, start: &Pose) {
    let (x, y) = frame.at(&start.position());
    let (c, s) = (start.heading.cos(), -start.heading.sin());
    let tip = (x + 10.0 * c, y + 10.0 * s);
    let left = (x - 6.0 * c - 6.0 * s, y - 6.0 * s + 6.0 * c);
    let right = (x - 6.0 * c + 6.0 * s, y - 6.0 * s - 6.0 * c);
    svg.poly(&[tip, left, right], true, "fill=\"#222222\"");
    svg.text(
        x,
        y + 20.0,
        Anchor::Middle,
        "font-size=\"12\" font-weight=\"bold\"",
        "start",
    );
}

/// Consecutive samples of one mode as one polyline (sharing the end points, so the path
/// has no gaps).
fn mode_runs(path: &[PathPoint]) -> Vec<(&str, &[PathPoint])> {
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=path.len() {
        if i == path.len() || path[i].mode != path[start].mode {
            let end = (i + 1).min(path.len());
            runs.push((path[start].mode.as_str(), &path[start..end]));
            start = i;
        }
    }
    runs
}

fn path_runs(svg: &mut Svg, frame: &MapFrame, path: &[PathPoint]) {
    for (mode, run) in mode_runs(path) {
        let points: Vec<(f64, f64)> = run.iter().map(|p| frame.at(&p.position)).collect();
        let style = format!(
            "fill=\"none\" stroke=\"{}\" stroke-width=\"3\" stroke-linejoin=\"round\" stroke-linecap=\"round\"",
            mode_colour(mode)
        );
        svg.poly(&points, false, &style);
    }
}

/// Where the rover was at `time`: the last sample at or before it.
fn position_at(path: &[PathPoint], time: f64) -> Option<Point2<f64>> {
    path.iter()
        .take_while(|p| p.time <= time)
        .last()
        .or(path.first())
        .map(|p| p.position)
}

fn marker_glyph(svg: &mut Svg, kind: MarkerKind, (x, y): (f64, f64)) {
    match kind {
        MarkerKind::FaultStart => {
            svg.circle(
                x,
                y,
                8.0,
                "fill=\"#c0152f\" stroke=\"#ffffff\" stroke-width=\"1.5\"",
            );
            svg.text(
                x,
                y + 4.0,
                Anchor::Middle,
                "font-size=\"11\" font-weight=\"bold\" fill=\"#ffffff\"",
                "!",
            );
        }
        MarkerKind::FaultEnd => {
            svg.circle(
                x,
                y,
                7.0,
                "fill=\"#ffffff\" stroke=\"#c0152f\" stroke-width=\"2\"",
            );
        }
        MarkerKind::Recovery => {
            let d = 7.0;
            svg.poly(
                &[(x, y - d), (x + d, y), (x, y + d), (x - d, y)],
                true,
                "fill=\"#f2b705\" stroke=\"#7a5c00\"",
            );
        }
        MarkerKind::Negotiation => {
            svg.rect(
                x - 6.0,
                y - 6.0,
                12.0,
                12.0,
                "fill=\"#17a2b8\" stroke=\"#0b5560\"",
            );
        }
    }
}

/// Markers are numbered on the map and the timeline and listed under the legend: their
/// labels would overlap where several happen close together.
fn markers(svg: &mut Svg, frame: &MapFrame, input: &ReportInput) {
    for (i, m) in input.markers.iter().enumerate() {
        let Some(at) = m.at.or_else(|| position_at(&input.path, m.time)) else {
            continue;
        };
        let (x, y) = frame.at(&at);
        marker_glyph(svg, m.kind, (x, y));
        // Alternate numbers above and below so that neighbours do not overlap.
        let dy = if i % 2 == 0 { -10.0 } else { 19.0 };
        svg.text(
            x,
            y + dy,
            Anchor::Middle,
            MARKER_NUMBER_STYLE,
            &(i + 1).to_string(),
        );
    }
}

const MARKER_NUMBER_STYLE: &str = "font-size=\"10\" font-weight=\"bold\" fill=\"#222222\" \
     stroke=\"#ffffff\" stroke-width=\"3\" paint-order=\"stroke\"";

/// The numbered list of markers, in two columns; returns the y below it.
fn marker_list(svg: &mut Svg, input: &ReportInput, top: f64) -> f64 {
    if input.markers.is_empty() {
        return top;
    }
    let rows = input.markers.len().div_ceil(2);
    let column = (PAGE_WIDTH - 2.0 * MARGIN) / 2.0;
    for (i, m) in input.markers.iter().enumerate() {
        let (col, row) = (i / rows, i % rows);
        let (x, y) = (MARGIN + col as f64 * column, top + row as f64 * 16.0);
        marker_glyph(svg, m.kind, (x + 7.0, y - 4.0));
        let line = format!("{}. {}  {}", i + 1, time_text(m.time), m.label);
        svg.text(
            x + 20.0,
            y,
            Anchor::Start,
            "font-size=\"11\"",
            &truncate(&line, 88),
        );
    }
    top + rows as f64 * 16.0
}

/// The legend row; returns the y below it.
fn legend(svg: &mut Svg, input: &ReportInput, y: f64) -> f64 {
    let mut x = MARGIN;
    let item = |svg: &mut Svg, x: &mut f64, draw: &dyn Fn(&mut Svg, f64), label: &str| {
        draw(svg, *x);
        svg.text(*x + 22.0, y + 4.0, Anchor::Start, "font-size=\"11\"", label);
        *x += 30.0 + text_width(label, 11.0);
    };
    item(
        svg,
        &mut x,
        &|s, x| {
            s.rect(
                x,
                y - 6.0,
                16.0,
                12.0,
                "fill=\"#eef2e4\" stroke=\"#888888\"",
            )
        },
        "flat ground",
    );
    item(
        svg,
        &mut x,
        &|s, x| s.rect(x, y - 6.0, 16.0, 12.0, "fill=\"url(#rough)\""),
        "rough ground",
    );
    item(
        svg,
        &mut x,
        &|s, x| s.rect(x, y - 6.0, 16.0, 12.0, "fill=\"#6e6a64\""),
        "rock",
    );
    let mut modes: Vec<&str> = input.path.iter().map(|p| p.mode.as_str()).collect();
    modes.sort();
    modes.dedup();
    for mode in modes {
        let colour = mode_colour(mode);
        item(
            svg,
            &mut x,
            &|s, x| {
                s.line(
                    (x, y),
                    (x + 16.0, y),
                    &format!("stroke=\"{colour}\" stroke-width=\"3\""),
                )
            },
            mode_name(mode),
        );
    }
    let kinds = [
        (MarkerKind::FaultStart, "fault starts"),
        (MarkerKind::FaultEnd, "fault ends"),
        (MarkerKind::Recovery, "recovery"),
        (MarkerKind::Negotiation, "negotiation"),
    ];
    for (kind, label) in kinds {
        if input.markers.iter().any(|m| m.kind == kind) {
            item(
                svg,
                &mut x,
                &|s, x| marker_glyph(s, kind, (x + 8.0, y)),
                label,
            );
        }
    }
    y + 12.0
}

/// The active strategy over time, one band per stretch; returns the y below it.
fn timeline(svg: &mut Svg, input: &ReportInput, top: f64) -> f64 {
    let Some(end) = input.path.last().map(|p| p.time) else {
        return top;
    };
    let width = PAGE_WIDTH - 2.0 * MARGIN;
    let end = end.max(1e-6);
    let x_of = |t: f64| MARGIN + (t / end).clamp(0.0, 1.0) * width;
    svg.text(
        MARGIN,
        top,
        Anchor::Start,
        "font-size=\"13\" font-weight=\"bold\"",
        "Active strategy over time",
    );
    let band = top + 8.0;
    svg.open_group("id=\"timeline\"");
    let mut start = 0;
    for i in 1..=input.path.len() {
        let same = i < input.path.len()
            && input.path[i].strategy == input.path[start].strategy
            && input.path[i].mode == input.path[start].mode;
        if same {
            continue;
        }
        let first = &input.path[start];
        let stop = input.path.get(i).map_or(end, |p| p.time);
        let (x1, x2) = (x_of(if start == 0 { 0.0 } else { first.time }), x_of(stop));
        let style = format!(
            "fill=\"{}\" fill-opacity=\"0.25\" stroke=\"{}\"",
            mode_colour(&first.mode),
            mode_colour(&first.mode)
        );
        svg.rect(x1, band, x2 - x1, 22.0, &style);
        let label = if first.strategy.is_empty() {
            "(no strategy yet)"
        } else {
            &first.strategy
        };
        let room = ((x2 - x1 - 6.0) / (10.0 * 0.6)).floor().max(0.0) as usize;
        if room >= 4 {
            svg.text(
                x1 + 3.0,
                band + 15.0,
                Anchor::Start,
                "font-size=\"10\"",
                &truncate(label, room),
            );
        }
        start = i;
    }
    for m in &input.markers {
        let x = x_of(m.time);
        svg.line(
            (x, band - 3.0),
            (x, band + 25.0),
            "stroke=\"#333333\" stroke-width=\"1\"",
        );
        marker_glyph(svg, m.kind, (x, band + 33.0));
    }
    let axis = band + 56.0;
    let step = nice_step(end);
    let mut t = 0.0;
    while t <= end + 1e-9 {
        svg.text(
            x_of(t),
            axis,
            Anchor::Middle,
            "font-size=\"10\" fill=\"#555555\"",
            &format!("{t:.0} s"),
        );
        t += step;
    }
    svg.close_group();
    axis + 4.0
}

/// A round tick step giving about ten ticks over `span` seconds.
fn nice_step(span: f64) -> f64 {
    [1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0, 600.0]
        .into_iter()
        .find(|s| span / s <= 12.0)
        .unwrap_or(1200.0)
}

/// The panels to draw: the key instants' episodes or, when there is none, the graph
/// when the most constraints were alive.
fn panels(input: &ReportInput) -> Vec<(String, Vec<GraphPanel>)> {
    let faults: Vec<FaultStart> = input
        .markers
        .iter()
        .filter(|m| m.kind == MarkerKind::FaultStart)
        .map(|m| FaultStart {
            time: m.time,
            label: m.label.clone(),
        })
        .collect();
    let episodes: Vec<Episode> = instants::episodes(&input.records, &faults);
    if !episodes.is_empty() {
        return episodes
            .into_iter()
            .map(|e| {
                let heading = match e.figure {
                    instants::Figure::Recovery => "a failure and its recovery",
                    instants::Figure::Negotiation => "a conflict and its negotiation",
                };
                let panels = e.panels().into_iter().cloned().collect();
                (format!("Figure {}: {heading}", e.figure.number()), panels)
            })
            .collect();
    }
    busiest_panel(&input.records)
        .map(|p| {
            vec![(
                "The constraint graph when the most constraints were alive".to_string(),
                vec![p],
            )]
        })
        .unwrap_or_default()
}

fn busiest_panel(records: &[Record]) -> Option<GraphPanel> {
    let mut best: Option<(usize, u64)> = None;
    for r in records {
        let upto = r.seq + 1;
        let n = ConstraintGraph::at(records, upto).edges.len();
        if best.is_none_or(|(m, _)| n > m) {
            best = Some((n, upto));
        }
    }
    let (_, upto) = best?;
    let graph = ConstraintGraph::at(records, upto);
    let time = records
        .iter()
        .find(|r| r.seq + 1 == upto)
        .map_or(0.0, instants::seconds);
    Some(GraphPanel {
        caption: format!("{} constraints alive", graph.edges.len()),
        time,
        upto,
        graph,
        blocked: Vec::new(),
    })
}

fn graph_section(svg: &mut Svg, input: &ReportInput, top: f64) -> f64 {
    let rows = panels(input);
    if rows.is_empty() {
        svg.text(
            MARGIN,
            top,
            Anchor::Start,
            "font-size=\"13\" fill=\"#555555\"",
            "No decision events were recorded: no constraint graph to draw.",
        );
        return top + 6.0;
    }
    let layout = layout_of_records(&input.records);
    let panel_height = roar_monitor::graph::panel_height(&layout);
    let mut y = top;
    for (heading, panels) in &rows {
        svg.text(
            MARGIN,
            y,
            Anchor::Start,
            "font-size=\"15\" font-weight=\"bold\"",
            heading,
        );
        y += 10.0;
        // Two panels a row, in time order.
        for (i, panel) in panels.iter().enumerate() {
            let x = MARGIN + (i % 2) as f64 * (PANEL_WIDTH + PANEL_GAP);
            let top = y + (i / 2) as f64 * (panel_height + PANEL_GAP);
            draw_panel(svg, &layout, panel, (x, top), panel_height);
        }
        let rows = panels.len().div_ceil(2) as f64;
        y += rows * panel_height + (rows - 1.0).max(0.0) * PANEL_GAP + 30.0;
    }
    edge_legend(svg, MARGIN, y - 10.0)
}

#[cfg(test)]
mod tests;
