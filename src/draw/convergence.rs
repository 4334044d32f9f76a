//! The convergence of a solve, as in the paper's convergence figures: max_cost (top panel) and
//! total_cost (bottom panel) against the time since the solve began.
//!
//! One point per progress report, coloured by its phase, joined by steps (a report's values hold
//! until the next one); a dashed line marks where each phase begins, and the passes show as
//! `data-pass` on the points. Where the reports carry a gap, the max_cost panel also draws the
//! proved lower bound (`max_cost / (1 + gap)`) as a dashed line, and the heading states the last
//! report's gap: how far above the optimum the makespan can be at most.

use svg::node::element::path::Data;
use svg::node::element::{Circle, Group, Line, Path, Rectangle, Text, Title};
use svg::Document;

use super::{px, ticks};
use crate::wire::ProgressDto;

const WIDTH: f64 = 800.0;
/// Room left of the panels for the cost labels.
const LEFT: f64 = 90.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 56.0;
const PANEL: f64 = 190.0;
const GAP: f64 = 34.0;
/// Room under the panels for the time labels.
const BOTTOM: f64 = 50.0;
const HEIGHT: f64 = TOP + 2.0 * PANEL + GAP + BOTTOM;

const PHASES: [(&str, &str); 4] = [
    ("construct", "#7f7f7f"),
    ("search", "#1f77b4"),
    ("improve", "#d62728"),
    ("polish", "#2ca02c"),
];

fn phase_colour(phase: &str) -> &'static str {
    PHASES
        .iter()
        .find(|(p, _)| *p == phase)
        .map_or("#000", |(_, c)| c)
}

/// The curve of `points` (progress reports, oldest first) under the heading.
pub fn svg(points: &[ProgressDto], heading: &str) -> String {
    let plot_w = WIDTH - LEFT - RIGHT;
    let t_max = points
        .iter()
        .map(|p| p.elapsed_ms as f64 / 1000.0)
        .fold(0.0, f64::max)
        .max(0.001);
    let xs: Vec<f32> = points
        .iter()
        .map(|p| px(LEFT + p.elapsed_ms as f64 / 1000.0 / t_max * plot_w))
        .collect();
    let (time_ticks, time_decimals) = ticks(0.0, t_max, 8);
    let bound = points
        .iter()
        .rev()
        .find_map(|p| p.gap.filter(|&g| g > -1.0).map(|g| p.max_cost / (1.0 + g)));
    let last_gap = points.last().and_then(|p| p.gap);
    let caption = match last_gap {
        Some(g) => format!(
            "{heading} · {} progress reports · gap {:.2}%",
            points.len(),
            100.0 * g
        ),
        None => format!("{heading} · {} progress reports", points.len()),
    };
    let mut doc = Document::new()
        .set("width", WIDTH)
        .set("height", HEIGHT)
        .set("viewBox", (0, 0, WIDTH, HEIGHT))
        .set("font-family", "sans-serif")
        .set("font-size", 12)
        .add(Title::new(format!("mtsp convergence: {heading}")))
        .add(
            Rectangle::new()
                .set("width", "100%")
                .set("height", "100%")
                .set("fill", "#fff"),
        )
        .add(
            Text::new(caption)
                .set("class", "heading")
                .set("x", LEFT)
                .set("y", 22)
                .set("font-size", 15),
        )
        .add(legend(points));
    let series = [
        (
            "max_cost",
            points.iter().map(|p| p.max_cost).collect::<Vec<_>>(),
        ),
        ("total_cost", points.iter().map(|p| p.total_cost).collect()),
    ];
    for (n, (name, values)) in series.iter().enumerate() {
        let top = TOP + n as f64 * (PANEL + GAP);
        let bound = if *name == "max_cost" { bound } else { None };
        let view = View {
            top,
            xs: &xs,
            time_ticks: &time_ticks,
            t_max,
        };
        doc = doc.add(panel(name, points, values, bound, &view));
    }
    let axis_y = TOP + 2.0 * PANEL + GAP;
    let mut labels = Group::new()
        .set("class", "time-axis")
        .set("text-anchor", "middle");
    for &t in &time_ticks {
        labels = labels.add(
            Text::new(format!("{t:.time_decimals$}"))
                .set("x", px(LEFT + t / t_max * plot_w))
                .set("y", px(axis_y + 16.0)),
        );
    }
    labels = labels.add(
        Text::new("seconds since the solve began")
            .set("x", px(LEFT + plot_w / 2.0))
            .set("y", px(axis_y + 38.0)),
    );
    doc = doc.add(labels);
    if points.is_empty() {
        doc = doc.add(
            Text::new("no progress reported yet")
                .set("x", px(LEFT + plot_w / 2.0))
                .set("y", px(TOP + PANEL / 2.0))
                .set("text-anchor", "middle")
                .set("fill", "#666"),
        );
    }
    doc.to_string()
}

/// Where a panel sits and its time axis.
struct View<'a> {
    top: f64,
    /// The reports' x positions.
    xs: &'a [f32],
    time_ticks: &'a [f64],
    t_max: f64,
}

/// One panel: the frame, the grid with its cost labels, phase starts, the lower bound if there
/// is one, the step line and the points.
fn panel(
    name: &str,
    points: &[ProgressDto],
    values: &[f64],
    bound: Option<f64>,
    view: &View,
) -> Group {
    let View {
        top,
        xs,
        time_ticks,
        t_max,
    } = *view;
    let plot_w = WIDTH - LEFT - RIGHT;
    let ranged: Vec<f64> = values.iter().copied().chain(bound).collect();
    let (lo, hi) = padded_range(&ranged);
    let y = |v: f64| px(top + (hi - v) / (hi - lo) * PANEL);
    let bottom = px(top + PANEL);
    let mut group = Group::new()
        .set("class", "panel")
        .set("data-series", name)
        .add(
            Rectangle::new()
                .set("x", LEFT)
                .set("y", top)
                .set("width", plot_w)
                .set("height", PANEL)
                .set("fill", "none")
                .set("stroke", "#999"),
        )
        .add(
            Text::new(name)
                .set("x", LEFT)
                .set("y", px(top - 6.0))
                .set("font-weight", "bold"),
        );
    let mut grid = Group::new().set("stroke", "#e4e4e4");
    let mut labels = Group::new().set("text-anchor", "end").set("fill", "#333");
    let (cost_ticks, decimals) = ticks(lo, hi, 5);
    for v in cost_ticks {
        grid = grid.add(horizontal(y(v), LEFT, LEFT + plot_w));
        labels = labels.add(
            Text::new(format!("{v:.decimals$}"))
                .set("x", px(LEFT - 6.0))
                .set("y", px(f64::from(y(v)) + 4.0)),
        );
    }
    for &t in time_ticks {
        let x = px(LEFT + t / t_max * plot_w);
        grid = grid.add(vertical(x, px(top), bottom));
    }
    group = group.add(grid).add(labels);
    let mut starts = Group::new()
        .set("class", "phase-starts")
        .set("stroke-dasharray", "4 3");
    for (i, p) in points.iter().enumerate() {
        if i == 0 || points[i - 1].phase != p.phase {
            starts =
                starts.add(vertical(xs[i], px(top), bottom).set("stroke", phase_colour(&p.phase)));
        }
    }
    group = group.add(starts);
    if let Some(lb) = bound {
        group = group.add(
            Group::new()
                .set("class", "lower-bound")
                .set("data-value", lb)
                .add(
                    horizontal(y(lb), LEFT, LEFT + plot_w)
                        .set("stroke", "#9467bd")
                        .set("stroke-dasharray", "6 4"),
                )
                .add(
                    Text::new(format!("lower bound {lb:.prec$}", prec = decimals + 1))
                        .set("x", px(LEFT + plot_w - 4.0))
                        .set("y", px(f64::from(y(lb)) - 4.0))
                        .set("text-anchor", "end")
                        .set("fill", "#9467bd"),
                ),
        );
    }
    if let Some((&x0, rest)) = xs.split_first() {
        let mut data = Data::new().move_to((x0, y(values[0])));
        for (i, &x) in rest.iter().enumerate() {
            data = data
                .horizontal_line_to(x)
                .vertical_line_to(y(values[i + 1]));
        }
        group = group.add(
            Path::new()
                .set("class", "series")
                .set("fill", "none")
                .set("stroke", "#333")
                .set("stroke-width", 1.2)
                .set("d", data),
        );
    }
    let radius = if points.len() > 300 { 1.4 } else { 2.6 };
    let mut marks = Group::new().set("class", "points").set("stroke", "none");
    for ((p, &x), &v) in points.iter().zip(xs).zip(values) {
        marks = marks.add(
            Circle::new()
                .set("class", "point")
                .set("data-phase", p.phase.as_str())
                .set("data-pass", p.pass)
                .set("cx", x)
                .set("cy", y(v))
                .set("r", radius)
                .set("fill", phase_colour(&p.phase)),
        );
    }
    group.add(marks)
}

/// The values' range with a margin, never empty.
fn padded_range(values: &[f64]) -> (f64, f64) {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        (hi - lo) * 0.06
    } else {
        (hi.abs() * 0.05).max(1e-9)
    };
    (lo - pad, hi + pad)
}

fn horizontal(y: f32, x0: f64, x1: f64) -> Line {
    Line::new()
        .set("x1", px(x0))
        .set("x2", px(x1))
        .set("y1", y)
        .set("y2", y)
}

fn vertical(x: f32, y0: f32, y1: f32) -> Line {
    Line::new()
        .set("x1", x)
        .set("x2", x)
        .set("y1", y0)
        .set("y2", y1)
}

/// The phases the curve has, in solve order, with their colours.
fn legend(points: &[ProgressDto]) -> Group {
    let mut group = Group::new().set("class", "legend");
    let mut x = WIDTH - RIGHT - 320.0;
    for (phase, colour) in PHASES {
        if !points.iter().any(|p| p.phase == phase) {
            continue;
        }
        group = group
            .add(
                Circle::new()
                    .set("cx", px(x))
                    .set("cy", 40)
                    .set("r", 4)
                    .set("fill", colour),
            )
            .add(Text::new(phase).set("x", px(x + 8.0)).set("y", 44));
        x += 80.0;
    }
    group
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(phase: &str, pass: u32, max: f64, total: f64, ms: u64) -> ProgressDto {
        ProgressDto {
            phase: phase.into(),
            pass,
            max_cost: max,
            total_cost: total,
            moves_accepted: 0,
            elapsed_ms: ms,
            gap: None,
        }
    }

    fn points_per_panel(text: &str) -> Vec<(String, usize)> {
        let doc = roxmltree::Document::parse(text).expect("the chart is XML");
        doc.descendants()
            .filter(|n| n.attribute("class") == Some("panel"))
            .map(|panel| {
                let n = panel
                    .descendants()
                    .filter(|n| n.attribute("class") == Some("point"))
                    .count();
                (panel.attribute("data-series").unwrap().to_string(), n)
            })
            .collect()
    }

    #[test]
    fn each_panel_has_one_point_per_report() {
        let reports = vec![
            report("construct", 0, 90.0, 300.0, 1),
            report("search", 1, 70.0, 280.0, 5),
            report("search", 2, 60.0, 270.0, 9),
            report("improve", 1, 55.0, 275.0, 120),
            report("polish", 2, 55.0, 260.0, 130),
        ];
        let text = svg(&reports, "job x · succeeded");
        assert_eq!(
            points_per_panel(&text),
            [("max_cost".to_string(), 5), ("total_cost".to_string(), 5)]
        );
        assert!(text.contains("5 progress reports"));
    }

    #[test]
    fn no_reports_and_flat_curves_still_draw() {
        assert_eq!(
            points_per_panel(&svg(&[], "queued")),
            [("max_cost".to_string(), 0), ("total_cost".to_string(), 0)]
        );
        let flat = vec![report("search", 1, 5.0, 5.0, 0); 3];
        let text = svg(&flat, "flat");
        assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    }

    #[test]
    fn the_bound_is_drawn_below_the_curve_only_when_the_reports_carry_a_gap() {
        let with_gap = |mut p: ProgressDto, lb: f64| {
            p.gap = Some((p.max_cost - lb) / lb);
            p
        };
        let reports = vec![
            with_gap(report("construct", 0, 90.0, 300.0, 1), 40.0),
            with_gap(report("search", 1, 60.0, 270.0, 9), 40.0),
        ];
        let text = svg(&reports, "job x");
        let doc = roxmltree::Document::parse(&text).unwrap();
        let bounds: Vec<roxmltree::Node> = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("lower-bound"))
            .collect();
        assert_eq!(bounds.len(), 1);
        let value: f64 = bounds[0].attribute("data-value").unwrap().parse().unwrap();
        assert!((value - 40.0).abs() < 1e-9, "{value}");
        // Drawn below every point of the max_cost panel: the range was widened to hold it.
        let line_y: f64 = bounds[0]
            .descendants()
            .find(|n| n.has_tag_name("line"))
            .and_then(|l| l.attribute("y1"))
            .unwrap()
            .parse()
            .unwrap();
        assert!(line_y < TOP + PANEL, "inside the panel: {line_y}");
        let point_ys: Vec<f64> = doc
            .descendants()
            .filter(|n| n.attribute("data-series") == Some("max_cost"))
            .flat_map(|panel| panel.descendants())
            .filter(|n| n.attribute("class") == Some("point"))
            .map(|n| n.attribute("cy").unwrap().parse().unwrap())
            .collect();
        assert_eq!(point_ys.len(), 2);
        assert!(
            point_ys.iter().all(|&y| y < line_y),
            "{point_ys:?} {line_y}"
        );
        assert!(text.contains("gap 50.00%"), "the last report's gap");
        let plain = svg(&[report("search", 1, 60.0, 270.0, 9)], "job y");
        assert!(!plain.contains("lower-bound") && !plain.contains("gap "));
    }
}
