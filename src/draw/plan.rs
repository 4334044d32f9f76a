//! The plan on the plane, in the paper's conventions: depots as triangles, tasks as circles, one
//! colour per agent, each route a closed path, the longest drawn thick and on top, and a caption
//! with the costs and why the search stopped. Fleet routes run from their start to their end
//! (small squares where those are not the depot); an open route stops at its last task; a task
//! the plan leaves out is a hollow circle.
//!
//! The drawer takes its geometry through `Scene`, not the problem: a route is any sequence of
//! points, so a route that bends around obstacles (waypoints between its tasks) and the obstacles
//! themselves (`polygons`) are drawn without touching the drawer. Matrix problems are drawn at
//! their coordinates, the only places they have, even where their distances disagree.

use std::collections::HashMap;
use std::iter::once;

use svg::node::element::path::Data;
use svg::node::element::{Circle, Group, Path, Rectangle, Text, Title};
use svg::Document;

use super::{agent_colour, cost, px};
use crate::wire::{route_ends, SolutionDto};
use mtsp_solver::Distance;
use mtsp_solver::Problem;

/// The plot's width in px; its height follows the plan's aspect, up to the same.
const PLOT: f64 = 960.0;
const MARGIN: f64 = 20.0;
/// Room under the plot for the caption.
const CAPTION: f64 = 30.0;
/// The narrowest canvas, so that the caption of a tall, thin plan still fits.
const MIN_WIDTH: f64 = 640.0;
/// Up to these counts depots and tasks carry their ids; beyond, labels would only be noise.
const LABEL_AGENTS: usize = 30;
const LABEL_TASKS: usize = 40;
/// The labels' font size in px, and a generous width of one of their characters in ems (a
/// sans-serif averages about 0.55): enough to tell whether a label fits beside its marker.
const LABEL_FONT: f64 = 11.0;
const LABEL_EM: f64 = 0.6;

/// What a plan picture shows, in the problem's own coordinates.
pub struct Scene {
    pub agent_ids: Vec<String>,
    /// Each agent's depot, in agent order.
    pub depots: Vec<[f64; 2]>,
    pub task_ids: Vec<String>,
    pub tasks: Vec<[f64; 2]>,
    /// One per agent that has tasks.
    pub routes: Vec<RouteLine>,
    /// Fleet problems: separate start and end points, as (agent, point, "start" or "end").
    pub ends: Vec<(usize, [f64; 2], &'static str)>,
    /// Tasks the plan leaves out (indices into `tasks`), drawn hollow.
    pub unassigned: Vec<usize>,
    /// Areas drawn beneath the routes, such as obstacles.
    pub polygons: Vec<Vec<[f64; 2]>>,
    /// Coordinates are `[longitude, latitude]` in degrees (drawn equirectangular) rather than
    /// plane coordinates.
    pub geographic: bool,
    pub max_cost: f64,
    pub total_cost: f64,
    pub stop_reason: String,
}

/// One agent's route as drawn.
pub struct RouteLine {
    pub agent: usize,
    /// The tasks it serves (indices into `Scene::tasks`): their markers take its colour.
    pub tasks: Vec<usize>,
    /// The points the line passes through, from the start to the end (the depot back to it,
    /// unless the agent has other ends); a closed path when the two are one point.
    pub path: Vec<[f64; 2]>,
    pub cost: f64,
}

impl Scene {
    /// The scene of `solution`: its routes' legs (around the obstacles, where it has any).
    pub fn new(problem: &Problem, solution: &SolutionDto) -> Scene {
        let agent_ix: HashMap<&str, usize> = problem
            .agents()
            .iter()
            .enumerate()
            .map(|(i, a)| (a.id.as_str(), i))
            .collect();
        let task_ix: HashMap<&str, usize> = problem
            .tasks()
            .iter()
            .enumerate()
            .map(|(i, t)| (t.id.as_str(), i))
            .collect();
        let routes = solution
            .routes
            .iter()
            .filter_map(|r| {
                let agent = *agent_ix.get(r.agent.as_str())?;
                let tasks: Vec<usize> = r
                    .tasks
                    .iter()
                    .filter_map(|t| task_ix.get(t.as_str()).copied())
                    .collect();
                let (start, end) = route_ends(problem, agent);
                if tasks.is_empty() && end.is_none_or(|e| e == start) {
                    return None;
                }
                // Obstacle routes carry the walk around the obstacles; others are straight legs.
                let path = r.path.clone().unwrap_or_else(|| {
                    once(start)
                        .chain(tasks.iter().map(|&t| problem.tasks()[t].location))
                        .chain(end)
                        .collect()
                });
                Some(RouteLine {
                    agent,
                    tasks,
                    path,
                    cost: r.cost,
                })
            })
            .collect();
        Scene {
            agent_ids: problem.agents().iter().map(|a| a.id.clone()).collect(),
            depots: problem.agents().iter().map(|a| a.depot).collect(),
            task_ids: problem.tasks().iter().map(|t| t.id.clone()).collect(),
            tasks: problem.tasks().iter().map(|t| t.location).collect(),
            routes,
            ends: (0..problem.agents().len())
                .flat_map(|g| {
                    let depot = problem.agents()[g].depot;
                    let (start, end) = route_ends(problem, g);
                    [(start, "start"), (end.unwrap_or(depot), "end")]
                        .into_iter()
                        .filter(move |&(p, _)| p != depot)
                        .map(move |(p, kind)| (g, p, kind))
                })
                .collect(),
            unassigned: solution
                .unassigned
                .iter()
                .flatten()
                .filter_map(|u| task_ix.get(u.task.as_str()).copied())
                .collect(),
            polygons: match problem.distance() {
                Distance::Obstacles(o) => o.polygons().iter().map(|p| p.vertices.clone()).collect(),
                _ => Vec::new(),
            },
            geographic: *problem.distance() == Distance::Geographic,
            max_cost: solution.max_cost,
            total_cost: solution.total_cost,
            stop_reason: solution.stop_reason.clone(),
        }
    }
}

/// The plan of `solution` as an SVG document.
pub fn svg(problem: &Problem, solution: &SolutionDto) -> String {
    render(&Scene::new(problem, solution))
}

/// From the scene's coordinates to the canvas: projected, scaled to fit, y pointing up.
struct Canvas {
    /// Longitudes shrink by the cosine of the mean latitude (1 on the plane), so that shapes
    /// near the middle of a geographic plan keep their proportions.
    x_scale: f64,
    min: [f64; 2],
    max: [f64; 2],
    scale: f64,
    left: f64,
    width: f64,
    height: f64,
}

impl Canvas {
    fn new(scene: &Scene) -> Canvas {
        let x_scale = if scene.geographic {
            let lats: Vec<f64> = scene
                .depots
                .iter()
                .chain(&scene.tasks)
                .map(|p| p[1])
                .collect();
            let mean = lats.iter().sum::<f64>() / lats.len().max(1) as f64;
            mean.to_radians().cos().max(0.01)
        } else {
            1.0
        };
        let points = scene
            .depots
            .iter()
            .chain(&scene.tasks)
            .chain(scene.polygons.iter().flatten())
            .chain(scene.routes.iter().flat_map(|r| &r.path));
        let (mut min, mut max) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points {
            let q = [p[0] * x_scale, p[1]];
            for d in 0..2 {
                min[d] = min[d].min(q[d]);
                max[d] = max[d].max(q[d]);
            }
        }
        let span = [max[0] - min[0], max[1] - min[1]];
        let fit = |s: f64| if s > 0.0 { PLOT / s } else { f64::INFINITY };
        let scale = match fit(span[0]).min(fit(span[1])) {
            s if s.is_finite() => s,
            _ => 1.0,
        };
        let plot = [span[0] * scale, span[1] * scale];
        let width = (plot[0] + 2.0 * MARGIN).max(MIN_WIDTH).ceil();
        Canvas {
            x_scale,
            min,
            max,
            scale,
            left: (width - plot[0]) / 2.0,
            width,
            height: (plot[1] + 2.0 * MARGIN + CAPTION).ceil(),
        }
    }

    fn at(&self, p: [f64; 2]) -> (f32, f32) {
        (
            px(self.left + (p[0] * self.x_scale - self.min[0]) * self.scale),
            px(MARGIN + (self.max[1] - p[1]) * self.scale),
        )
    }
}

/// Sizes that keep a plan of a thousand routes readable: markers shrink with the square root of
/// their count (their spacing), strokes with the markers.
struct Style {
    radius: f32,
    stroke: f32,
    longest: f32,
    depot: f32,
}

impl Style {
    fn new(markers: usize) -> Style {
        let radius = (0.15 * PLOT / (markers.max(1) as f64).sqrt()).clamp(1.2, 5.0);
        let stroke = (radius * 0.45).clamp(0.4, 2.0);
        Style {
            radius: px(radius),
            stroke: px(stroke),
            longest: px((stroke * 2.5).max(2.5)),
            depot: px(radius * 2.6),
        }
    }
}

/// Renders a scene; see the module doc for the conventions.
pub fn render(scene: &Scene) -> String {
    let canvas = Canvas::new(scene);
    let style = Style::new(scene.depots.len() + scene.tasks.len());
    let longest = scene
        .routes
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.cost.total_cmp(&b.1.cost))
        .map(|(i, _)| i);
    let mut doc = Document::new()
        .set("width", canvas.width)
        .set("height", canvas.height)
        .set("viewBox", (0, 0, canvas.width, canvas.height))
        .set("font-family", "sans-serif")
        .add(Title::new(format!(
            "mtsp plan: {} agents, {} tasks",
            scene.depots.len(),
            scene.tasks.len()
        )))
        .add(
            Rectangle::new()
                .set("width", "100%")
                .set("height", "100%")
                .set("fill", "#fff"),
        );
    if !scene.polygons.is_empty() {
        let mut group = Group::new()
            .set("class", "polygons")
            .set("fill", "#ccc")
            .set("stroke", "#888");
        for polygon in &scene.polygons {
            group = group.add(Path::new().set("d", closed(&canvas, polygon)));
        }
        doc = doc.add(group);
    }
    let mut routes = Group::new()
        .set("class", "routes")
        .set("fill", "none")
        .set("stroke-width", style.stroke)
        .set("stroke-linejoin", "round");
    // The longest goes last, so nothing covers it.
    let order = (0..scene.routes.len())
        .filter(|&i| Some(i) != longest)
        .chain(longest);
    for i in order {
        let r = &scene.routes[i];
        let mut path = Path::new()
            .set(
                "class",
                if Some(i) == longest {
                    "route longest"
                } else {
                    "route"
                },
            )
            .set("data-agent", scene.agent_ids[r.agent].as_str())
            .set("data-tasks", r.tasks.len())
            .set("stroke", agent_colour(r.agent))
            .set("d", line(&canvas, &r.path));
        if Some(i) == longest {
            path = path.set("stroke-width", style.longest);
        }
        routes = routes.add(path);
    }
    doc = doc.add(routes);
    doc = doc.add(tasks(scene, &canvas, &style));
    doc = doc.add(depots(scene, &canvas, &style));
    if !scene.ends.is_empty() {
        doc = doc.add(ends(scene, &canvas, &style));
    }
    if scene.depots.len() <= LABEL_AGENTS || scene.tasks.len() <= LABEL_TASKS {
        doc = doc.add(labels(scene, &canvas, &style));
    }
    let longest_agent = longest
        .map(|i| format!(" (thick: {})", scene.agent_ids[scene.routes[i].agent]))
        .unwrap_or_default();
    let caption = format!(
        "max_cost {}{longest_agent} · total_cost {} · stop_reason {} · {} agents, {} tasks",
        cost(scene.max_cost),
        cost(scene.total_cost),
        scene.stop_reason,
        scene.depots.len(),
        scene.tasks.len()
    );
    doc = doc.add(
        Text::new(caption)
            .set("class", "caption")
            .set("x", MARGIN)
            .set("y", canvas.height - 10.0)
            .set("font-size", 14),
    );
    doc.to_string()
}

/// A path through `points`: closed when it ends where it starts, open otherwise (a route with
/// a separate end, or an open one).
fn line(canvas: &Canvas, points: &[[f64; 2]]) -> Data {
    if points.first() == points.last() {
        return closed(canvas, points);
    }
    let mut coords = points.iter().map(|&p| canvas.at(p));
    let mut data = Data::new();
    if let Some(start) = coords.next() {
        data = data.move_to(start);
        let rest: Vec<f32> = coords.flat_map(|(x, y)| [x, y]).collect();
        if !rest.is_empty() {
            data = data.line_to(rest);
        }
    }
    data
}

/// Separate starts and ends as small squares in their agent's colour.
fn ends(scene: &Scene, canvas: &Canvas, style: &Style) -> Group {
    let mut group = Group::new()
        .set("class", "ends")
        .set("stroke", "#222")
        .set("stroke-width", px(f64::from(style.stroke).max(0.5)));
    let side = f64::from(style.depot) * 0.8;
    for &(agent, p, kind) in &scene.ends {
        let (x, y) = canvas.at(p);
        group = group.add(
            Rectangle::new()
                .set("class", kind)
                .set("data-agent", scene.agent_ids[agent].as_str())
                .set("x", px(f64::from(x) - side / 2.0))
                .set("y", px(f64::from(y) - side / 2.0))
                .set("width", px(side))
                .set("height", px(side))
                .set("fill", agent_colour(agent)),
        );
    }
    group
}

/// A closed path through `points` (a last point equal to the first is implied by the close).
fn closed(canvas: &Canvas, points: &[[f64; 2]]) -> Data {
    let points = match points {
        [first, inner @ .., last] if first == last => &points[..inner.len() + 1],
        _ => points,
    };
    let mut coords = points.iter().map(|&p| canvas.at(p));
    let mut data = Data::new();
    if let Some(start) = coords.next() {
        data = data.move_to(start);
        let rest: Vec<f32> = coords.flat_map(|(x, y)| [x, y]).collect();
        if !rest.is_empty() {
            data = data.line_to(rest);
        }
    }
    data.close()
}

/// The task markers, grouped by the agent serving them (the group carries the colour, so each
/// marker is only its position).
fn tasks(scene: &Scene, canvas: &Canvas, style: &Style) -> Group {
    let mut served = vec![false; scene.tasks.len()];
    let mut all = Group::new().set("stroke", "none");
    let marker = |t: usize| {
        let (x, y) = canvas.at(scene.tasks[t]);
        Circle::new()
            .set("cx", x)
            .set("cy", y)
            .set("r", style.radius)
    };
    for r in &scene.routes {
        let mut group = Group::new()
            .set("class", "tasks")
            .set("data-agent", scene.agent_ids[r.agent].as_str())
            .set("fill", agent_colour(r.agent));
        for &t in &r.tasks {
            served[t] = true;
            group = group.add(marker(t));
        }
        all = all.add(group);
    }
    let left_out: std::collections::HashSet<usize> = scene.unassigned.iter().copied().collect();
    if served
        .iter()
        .enumerate()
        .any(|(t, s)| !s && !left_out.contains(&t))
    {
        let mut group = Group::new().set("class", "tasks").set("fill", "#999");
        for t in (0..scene.tasks.len()).filter(|&t| !served[t] && !left_out.contains(&t)) {
            group = group.add(marker(t));
        }
        all = all.add(group);
    }
    if !left_out.is_empty() {
        let mut group = Group::new()
            .set("class", "unassigned")
            .set("fill", "none")
            .set("stroke", "#555")
            .set("stroke-width", px(f64::from(style.stroke).max(0.5)));
        for &t in &scene.unassigned {
            group = group.add(marker(t).set("class", "unassigned"));
        }
        all = all.add(group);
    }
    all
}

/// The depot triangles, outlined so that they stand out of the tasks around them.
fn depots(scene: &Scene, canvas: &Canvas, style: &Style) -> Group {
    let mut group = Group::new()
        .set("class", "depots")
        .set("stroke", "#222")
        .set("stroke-width", px(f64::from(style.stroke).max(0.5)));
    let h = f64::from(style.depot);
    let w = px(h * 0.6);
    for (agent, &d) in scene.depots.iter().enumerate() {
        let (x, y) = canvas.at(d);
        let data = Data::new()
            .move_to((x, px(f64::from(y) - h * 2.0 / 3.0)))
            .line_by((w, style.depot))
            .horizontal_line_by(-2.0 * w)
            .close();
        group = group.add(
            Path::new()
                .set("class", "depot")
                .set("data-agent", scene.agent_ids[agent].as_str())
                .set("fill", agent_colour(agent))
                .set("d", data),
        );
    }
    group
}

fn labels(scene: &Scene, canvas: &Canvas, style: &Style) -> Group {
    let offset = f64::from(style.depot).max(6.0) * 0.6;
    let depots = scene.depots.iter().zip(&scene.agent_ids);
    let tasks = scene.tasks.iter().zip(&scene.task_ids);
    let shown = depots
        .take(if scene.depots.len() <= LABEL_AGENTS {
            usize::MAX
        } else {
            0
        })
        .chain(tasks.take(if scene.tasks.len() <= LABEL_TASKS {
            usize::MAX
        } else {
            0
        }));
    let mut group = Group::new()
        .set("class", "labels")
        .set("font-size", LABEL_FONT)
        .set("fill", "#333");
    for (&p, id) in shown {
        let (x, y) = canvas.at(p);
        let (x, y) = (f64::from(x), f64::from(y) - offset);
        // A label goes right of its marker unless it would cross the right edge; then left.
        let wide = LABEL_EM * LABEL_FONT * id.chars().count() as f64;
        let text = if x + offset + wide <= canvas.width {
            Text::new(id.as_str()).set("x", px(x + offset))
        } else {
            Text::new(id.as_str())
                .set("x", px(x - offset))
                .set("text-anchor", "end")
        };
        group = group.add(text.set("y", px(y)));
    }
    group
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instances::generate::{generate, Layout};
    use mtsp_solver::StopSignal;
    use mtsp_solver::{solve, Options, Silent};

    fn plan(problem: &Problem) -> (SolutionDto, String) {
        let s = solve(
            problem,
            &Options::default(),
            &mut Silent,
            &StopSignal::new(),
        );
        let dto = SolutionDto::new(problem, &s);
        let svg = svg(problem, &dto);
        (dto, svg)
    }

    fn count(doc: &roxmltree::Document, class: &str) -> usize {
        doc.descendants()
            .filter(|n| {
                n.attribute("class")
                    .is_some_and(|c| c.split(' ').any(|c| c == class))
            })
            .count()
    }

    #[test]
    fn one_path_per_busy_route_and_one_marker_per_depot_and_task() {
        let problem = generate(Layout::Uniform, 6, 50, 100.0, 2);
        let (dto, text) = plan(&problem);
        let doc = roxmltree::Document::parse(&text).expect("the plan is XML");
        let busy = dto.routes.iter().filter(|r| !r.tasks.is_empty()).count();
        assert_eq!(count(&doc, "route"), busy);
        assert_eq!(count(&doc, "longest"), 1);
        assert_eq!(count(&doc, "depot"), 6);
        let circles = doc
            .descendants()
            .filter(|n| n.has_tag_name("circle"))
            .filter(|n| n.parent().and_then(|p| p.attribute("class")) == Some("tasks"))
            .count();
        assert_eq!(circles, 50);
        let caption = doc
            .descendants()
            .find(|n| n.attribute("class") == Some("caption"))
            .and_then(|n| n.text())
            .unwrap();
        assert!(
            caption.contains(&format!("max_cost {}", cost(dto.max_cost))),
            "{caption}"
        );
        assert!(caption.contains(&dto.stop_reason), "{caption}");
    }

    #[test]
    fn the_longest_route_is_the_one_of_max_cost_and_is_drawn_last() {
        let problem = generate(Layout::Clustered, 5, 60, 100.0, 4);
        let (dto, text) = plan(&problem);
        let doc = roxmltree::Document::parse(&text).unwrap();
        let routes: Vec<_> = doc
            .descendants()
            .filter(|n| {
                n.attribute("class")
                    .is_some_and(|c| c.split(' ').any(|c| c == "route"))
            })
            .collect();
        let last = routes.last().unwrap();
        assert_eq!(last.attribute("class"), Some("route longest"));
        let agent = last.attribute("data-agent").unwrap();
        let longest = dto.routes.iter().find(|r| r.agent == agent).unwrap();
        assert_eq!(longest.cost, dto.max_cost);
    }

    #[test]
    fn geographic_plans_shrink_longitudes_by_the_cosine_of_the_latitude() {
        // A square of one degree at 60° north is half as wide as it is tall.
        let scene = Scene {
            agent_ids: vec!["a".into()],
            depots: vec![[10.0, 60.0]],
            task_ids: vec!["t".into()],
            tasks: vec![[11.0, 61.0]],
            routes: Vec::new(),
            ends: Vec::new(),
            unassigned: Vec::new(),
            polygons: Vec::new(),
            geographic: true,
            max_cost: 0.0,
            total_cost: 0.0,
            stop_reason: "converged".into(),
        };
        let canvas = Canvas::new(&scene);
        let (x0, y0) = canvas.at([10.0, 60.0]);
        let (x1, y1) = canvas.at([11.0, 61.0]);
        let ratio = f64::from(x1 - x0) / f64::from(y0 - y1);
        assert!((ratio - 60.5f64.to_radians().cos()).abs() < 0.01, "{ratio}");
    }

    #[test]
    fn polygons_are_drawn_beneath_the_routes() {
        let problem = generate(Layout::Uniform, 2, 10, 100.0, 1);
        let s = solve(
            &problem,
            &Options::default(),
            &mut Silent,
            &StopSignal::new(),
        );
        let mut scene = Scene::new(&problem, &SolutionDto::new(&problem, &s));
        scene.polygons = vec![vec![[10.0, 10.0], [20.0, 10.0], [15.0, 20.0]]];
        let text = render(&scene);
        let doc = roxmltree::Document::parse(&text).unwrap();
        let kinds: Vec<_> = doc
            .root_element()
            .children()
            .filter_map(|n| n.attribute("class"))
            .collect();
        assert_eq!(kinds[..2], ["polygons", "routes"]);
    }

    #[test]
    fn fleet_plans_mark_starts_and_ends_leave_open_routes_open_and_draw_left_out_tasks_hollow() {
        let body = br#"{"agents": [
            {"id": "a", "depot": [0, 0], "start": [0, 5], "end": [5, 0], "max_tasks": 1},
            {"id": "b", "depot": [10, 0], "end": "open", "max_tasks": 1}],
          "tasks": [{"id": "x", "location": [1, 1]}, {"id": "y", "location": [9, 1]}, {"id": "z", "location": [5, 5]}],
          "options": {"unassigned": "allow"}}"#;
        let d = crate::wire::decode(body, &Default::default()).unwrap();
        let s = mtsp_solver::solve(
            &d.problem,
            &d.options,
            &mut mtsp_solver::Silent,
            &mtsp_solver::StopSignal::new(),
        );
        let dto = SolutionDto::new(&d.problem, &s);
        let text = svg(&d.problem, &dto);
        let doc = roxmltree::Document::parse(&text).unwrap();
        assert_eq!(count(&doc, "start"), 1);
        assert_eq!(count(&doc, "end"), 1);
        assert_eq!(
            count(&doc, "unassigned"),
            2,
            "the group and its one hollow marker"
        );
        for route in doc.descendants().filter(|n| {
            n.attribute("class")
                .is_some_and(|c| c.split(' ').any(|c| c == "route"))
        }) {
            let d = route.attribute("d").unwrap();
            // Neither route comes back to where it started.
            assert!(
                !d.trim_end().ends_with('z') && !d.trim_end().ends_with('Z'),
                "{d}"
            );
        }
    }
}
