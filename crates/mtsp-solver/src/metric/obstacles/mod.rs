//! Distances among polygonal obstacles: shortest collision-free paths in the plane.
//!
//! The exact method (no `resolution`) is the visibility graph: shortest paths bend only at
//! convex polygon vertices, so with V of them (a few hundred on a map) one O(V²) Dijkstra per
//! source gives exact lengths. The grid method (with `resolution` r) is any-angle search over a
//! lattice of spacing r, kept for callers who want it and for comparison; its lengths are at
//! least the exact ones. Either way the table is built once per solve, one search per source
//! row, in parallel, and only the legs of the final routes get their waypoints reconstructed.

pub mod geometry;
pub(crate) mod grid;
pub(crate) mod solve;
pub(crate) mod visibility;

use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::metric::{euclidean, Metric, Table};
use crate::model::problem::{FieldError, FieldPath};
use geometry::{containing, properly_cross, signed_area, visible, Polygon};
use grid::{Grid, Scratch, MAX_GRID_POINTS};
use visibility::VisGraph;

/// The default cap on the distance table: 128 MiB, which is 4096 nodes.
pub const DEFAULT_MAX_TABLE_BYTES: u64 = 128 << 20;

/// How many rows are built between two progress reports and stop checks.
const ROWS_PER_STEP: usize = 32;

/// The bytes of the (k + n)² table of f64 an obstacle problem needs.
pub fn table_bytes(nodes: usize) -> u64 {
    (nodes as u64)
        .saturating_mul(nodes as u64)
        .saturating_mul(8)
}

/// Validated obstacles: simple polygons with area, an optional grid spacing, and the visibility
/// graph of their vertices (built once, used both to validate nodes and to solve).
#[derive(Clone, Debug)]
pub struct Obstacles {
    polygons: Vec<Polygon>,
    resolution: Option<f64>,
    graph: VisGraph,
}

impl PartialEq for Obstacles {
    fn eq(&self, other: &Obstacles) -> bool {
        self.polygons == other.polygons && self.resolution == other.resolution
    }
}

impl Obstacles {
    /// Validates the polygons and the resolution, naming each fault under `/distance`.
    pub fn new(
        polygons: Vec<Vec<[f64; 2]>>,
        resolution: Option<f64>,
    ) -> Result<Obstacles, Vec<FieldError>> {
        let base = FieldPath::new().key("distance");
        let mut errors = Vec::new();
        for (j, poly) in polygons.iter().enumerate() {
            let at = base.clone().key("polygons").index(j);
            if let Some(i) = poly.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
                errors.push(FieldError::new(at.index(i), "not a finite number"));
            } else if poly.len() < 3 {
                errors.push(FieldError::new(at, "a polygon needs at least 3 vertices"));
            } else if signed_area(poly) == 0.0 {
                errors.push(FieldError::new(at, "the polygon has no area"));
            } else if let Some((a, b)) = crossing_edges(poly) {
                errors.push(FieldError::new(
                    at,
                    format!("edges {a} and {b} cross: a polygon must be simple"),
                ));
            }
        }
        if let Some(r) = resolution {
            if !(r.is_finite() && r > 0.0) {
                errors.push(FieldError::new(
                    base.key("resolution"),
                    "must be a positive number",
                ));
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        let polygons: Vec<Polygon> = polygons.into_iter().map(Polygon::new).collect();
        let graph = VisGraph::new(&polygons);
        Ok(Obstacles {
            polygons,
            resolution,
            graph,
        })
    }

    pub fn polygons(&self) -> &[Polygon] {
        &self.polygons
    }

    pub fn resolution(&self) -> Option<f64> {
        self.resolution
    }

    /// What is wrong with the nodes (depots first, then tasks): one strictly inside a polygon,
    /// or one that free space does not connect to the rest. The reference is the connected
    /// region holding the most nodes; every node outside it is named.
    pub fn check_nodes(&self, points: &[[f64; 2]]) -> Vec<(usize, String)> {
        let mut faults = Vec::new();
        let inside: Vec<Option<usize>> = points
            .par_iter()
            .map(|&p| containing(&self.polygons, p))
            .collect();
        for (i, j) in inside.iter().enumerate() {
            if let Some(j) = j {
                faults.push((i, format!("inside the obstacle /distance/polygons/{j}")));
            }
        }
        let v = self.graph.vertices.len();
        let sights: Vec<Vec<(u32, f64)>> = points
            .par_iter()
            .zip(&inside)
            .map(|(&p, ins)| match ins {
                Some(_) => Vec::new(),
                None => self.graph.sight(&self.polygons, p),
            })
            .collect();
        let mut sets = UnionFind::new(v + points.len());
        for a in 0..v {
            for b in a + 1..v {
                if self.graph.linked(a, b) {
                    sets.union(a, b);
                }
            }
        }
        for (i, sight) in sights.iter().enumerate() {
            for &(u, _) in sight {
                sets.union(v + i, u as usize);
            }
        }
        // A node that sees no vertex (a pocket whose corners are all crossings of overlapping
        // polygons, or no polygons at all) is joined to the nodes it sees directly.
        for i in 0..points.len() {
            if inside[i].is_some() || !sights[i].is_empty() {
                continue;
            }
            for j in 0..points.len() {
                if j != i && inside[j].is_none() && visible(&self.polygons, points[i], points[j]) {
                    sets.union(v + i, v + j);
                    if !sights[j].is_empty() {
                        break;
                    }
                }
            }
        }
        let roots: Vec<Option<usize>> = (0..points.len())
            .map(|i| inside[i].is_none().then(|| sets.find(v + i)))
            .collect();
        let mut counts: BTreeMap<usize, (usize, usize)> = BTreeMap::new();
        for (i, r) in roots.iter().enumerate() {
            if let Some(r) = r {
                counts.entry(*r).or_insert((0, i)).0 += 1;
            }
        }
        let main = counts
            .iter()
            .max_by(|a, b| a.1 .0.cmp(&b.1 .0).then(b.1 .1.cmp(&a.1 .1)))
            .map(|(r, _)| *r);
        for (i, r) in roots.iter().enumerate() {
            if r.is_some() && *r != main {
                faults.push((
                    i,
                    "unreachable from the other depots/tasks: obstacles enclose it".to_string(),
                ));
            }
        }
        faults.sort_by_key(|f| f.0);
        faults
    }

    /// Why the grid for these nodes would be too large, if it would.
    pub fn check_grid(&self, points: &[[f64; 2]]) -> Option<String> {
        let r = self.resolution?;
        let (_, nx, ny) = Grid::shape(self.all_points(points), r);
        let size = (nx as f64) * (ny as f64);
        (size > MAX_GRID_POINTS as f64).then(|| {
            let at_least = r * (size / MAX_GRID_POINTS as f64).sqrt() * 1.01;
            format!(
                "the grid would have {size:.0} points, more than {MAX_GRID_POINTS}: \
                 use a resolution of at least {at_least:.3e}, or none for exact distances"
            )
        })
    }

    fn all_points<'a>(&'a self, nodes: &'a [[f64; 2]]) -> impl Iterator<Item = [f64; 2]> + 'a {
        nodes.iter().copied().chain(
            self.polygons
                .iter()
                .flat_map(|p| p.vertices.iter().copied()),
        )
    }
}

/// The first pair of non-adjacent edges that cross or touch, if any.
fn crossing_edges(poly: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = poly.len();
    let edge = |i: usize| (poly[i], poly[(i + 1) % n]);
    (0..n).find_map(|a| {
        (a + 1..n)
            .filter(|&b| b != a + 1 && !(a == 0 && b == n - 1))
            .find(|&b| {
                let ((p, q), (r, s)) = (edge(a), edge(b));
                properly_cross(p, q, r, s)
                    || [r, s].iter().any(|&x| geometry::on_segment(p, q, x))
                    || [p, q].iter().any(|&x| geometry::on_segment(r, s, x))
            })
            .map(|b| (a, b))
    })
}

struct UnionFind(Vec<usize>);

impl UnionFind {
    fn new(n: usize) -> UnionFind {
        UnionFind((0..n).collect())
    }

    fn find(&mut self, mut a: usize) -> usize {
        while self.0[a] != a {
            self.0[a] = self.0[self.0[a]];
            a = self.0[a];
        }
        a
    }

    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb)] = ra.min(rb);
        }
    }
}

/// One problem's nodes among the obstacles: what each sees, and the lattice if there is one.
pub struct Paths<'a> {
    obstacles: &'a Obstacles,
    points: Vec<[f64; 2]>,
    sights: Vec<Vec<(u32, f64)>>,
    lattice: Option<Lattice>,
}

struct Lattice {
    grid: Grid,
    /// Per node, the lattice points it joins by.
    attach: Vec<Vec<(u32, f64)>>,
}

impl<'a> Paths<'a> {
    /// Prepares the searches for nodes that `check_nodes` accepted.
    pub fn new(obstacles: &'a Obstacles, points: Vec<[f64; 2]>) -> Paths<'a> {
        let polys = &obstacles.polygons;
        let sights = points
            .par_iter()
            .map(|&p| obstacles.graph.sight(polys, p))
            .collect();
        let lattice = obstacles.resolution.map(|r| {
            let (origin, nx, ny) = Grid::shape(obstacles.all_points(&points), r);
            let grid = Grid::new(polys, origin, r, nx, ny);
            let attach = points.par_iter().map(|&p| grid.attach(polys, p)).collect();
            Lattice { grid, attach }
        });
        Paths {
            obstacles,
            points,
            sights,
            lattice,
        }
    }

    /// How many nodes the paths join.
    pub fn nodes(&self) -> usize {
        self.points.len()
    }

    /// The same nodes with the exact method only.
    pub fn exact(self) -> Paths<'a> {
        Paths {
            lattice: None,
            ..self
        }
    }

    /// Builds the symmetric table, entry (a, b) from the search at min(a, b), so that it equals
    /// the length of the path `legs` reconstructs. `report(rows done)` runs between steps of
    /// rows and stops the build by returning true; then there is no table.
    pub fn table(
        &self,
        halt: &(dyn Fn() -> bool + Sync),
        report: &mut dyn FnMut(usize) -> bool,
    ) -> Option<Table> {
        let n = self.points.len();
        let mut cells = vec![0.0; n * n];
        for (step, rows) in cells.chunks_mut(ROWS_PER_STEP * n).enumerate() {
            let first = step * ROWS_PER_STEP;
            rows.par_chunks_mut(n)
                .enumerate()
                .for_each_init(Work::default, |work, (i, row)| {
                    if !halt() {
                        self.row(first + i, row, work, halt);
                    }
                });
            if halt() || report((first + ROWS_PER_STEP).min(n)) {
                return None;
            }
        }
        for a in 0..n {
            for b in 0..a {
                cells[a * n + b] = cells[b * n + a];
            }
        }
        Some(Table::from_cells(n, cells))
    }

    /// Fills `row[b]` for every b > a.
    fn row(&self, a: usize, row: &mut [f64], work: &mut Work, halt: &dyn Fn() -> bool) {
        let targets: Vec<usize> = (a + 1..self.points.len()).collect();
        if let Some(lat) = &self.lattice {
            let polys = &self.obstacles.polygons;
            let (src, start) = (self.points[a], &lat.attach[a]);
            if !lat
                .grid
                .search(polys, src, start, true, None, &mut work.grid, halt)
            {
                return;
            }
            let mut exact_done = false;
            for &b in &targets {
                let found = lat
                    .grid
                    .finish(polys, &work.grid, src, self.points[b], &lat.attach[b]);
                row[b] = match found {
                    Some((d, _)) => d,
                    None => {
                        if !exact_done {
                            self.exact_search(a, work);
                            exact_done = true;
                        }
                        self.exact_finish(a, b, work).0
                    }
                };
            }
        } else {
            self.exact_search(a, work);
            for &b in &targets {
                row[b] = self.exact_finish(a, b, work).0;
            }
        }
    }

    fn exact_search(&self, a: usize, work: &mut Work) {
        self.obstacles
            .graph
            .search(&self.sights[a], &mut work.dist, &mut work.parent);
    }

    /// The exact length from `a` to `b` after `exact_search(a)`, and the last vertex before `b`
    /// (`SOURCE` for the straight segment).
    fn exact_finish(&self, a: usize, b: usize, work: &Work) -> (f64, u32) {
        let (p, q) = (self.points[a], self.points[b]);
        if visible(&self.obstacles.polygons, p, q) {
            return (euclidean(p, q), visibility::SOURCE);
        }
        self.obstacles
            .graph
            .finish(&work.dist, &self.sights[b])
            .expect("validated nodes are connected")
    }

    /// The length and waypoints (both ends included) of each leg from `a` to the nodes `to`,
    /// found by the same searches as the table, so the lengths equal its entries.
    pub fn legs(&self, a: usize, to: &[usize]) -> Vec<(f64, Vec<[f64; 2]>)> {
        let mut work = Work::default();
        let polys = &self.obstacles.polygons;
        let src = self.points[a];
        let mut exact_done = false;
        let mut exact = |work: &mut Work, b: usize| {
            if !exact_done {
                self.exact_search(a, work);
                exact_done = true;
            }
            let (d, last) = self.exact_finish(a, b, work);
            let mut path = vec![src];
            if last != visibility::SOURCE {
                path.extend(self.obstacles.graph.chain(&work.parent, last));
            }
            path.push(self.points[b]);
            (d, path)
        };
        let Some(lat) = &self.lattice else {
            return to.iter().map(|&b| exact(&mut work, b)).collect();
        };
        let until: Vec<u32> = to
            .iter()
            .flat_map(|&b| lat.attach[b].iter().map(|q| q.0))
            .collect();
        let start = &lat.attach[a];
        lat.grid.search(
            polys,
            src,
            start,
            true,
            Some(&until),
            &mut work.grid,
            &|| false,
        );
        to.iter()
            .map(|&b| {
                let dst = self.points[b];
                match lat.grid.finish(polys, &work.grid, src, dst, &lat.attach[b]) {
                    Some((d, last)) => {
                        let mut path = vec![src];
                        path.extend(lat.grid.chain(&work.grid, last));
                        path.push(dst);
                        (d, path)
                    }
                    None => exact(&mut work, b),
                }
            })
            .collect()
    }

    /// The waypoints of each closed walk `stops` (node numbers, the depot at both ends), the
    /// legs grouped by their lower end so that each source is searched once.
    pub fn walks(&self, walks: &[Vec<usize>]) -> Vec<Vec<[f64; 2]>> {
        let mut by_source: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for w in walks {
            for leg in w.windows(2) {
                let (lo, hi) = (leg[0].min(leg[1]), leg[0].max(leg[1]));
                by_source.entry(lo).or_default().push(hi);
            }
        }
        for his in by_source.values_mut() {
            his.sort_unstable();
            his.dedup();
        }
        let groups: Vec<(usize, Vec<usize>)> = by_source.into_iter().collect();
        let found: BTreeMap<(usize, usize), Vec<[f64; 2]>> = groups
            .par_iter()
            .flat_map_iter(|(lo, his)| {
                let legs = self.legs(*lo, his);
                his.iter()
                    .zip(legs)
                    .map(|(&hi, (_, path))| ((*lo, hi), path))
                    .collect::<Vec<_>>()
            })
            .collect();
        walks
            .iter()
            .map(|w| {
                let mut out: Vec<[f64; 2]> = Vec::new();
                for leg in w.windows(2) {
                    let mut path = found[&(leg[0].min(leg[1]), leg[0].max(leg[1]))].clone();
                    if leg[0] > leg[1] {
                        path.reverse();
                    }
                    let skip = usize::from(!out.is_empty());
                    out.extend(path.into_iter().skip(skip));
                }
                out
            })
            .collect()
    }
}

/// Each distance found by its own search from the lower-numbered end, as `walks` finds its
/// legs: for the few legs of a plan made without the table (a stopped build), never a search.
impl Metric for Paths<'_> {
    fn dist(&self, from: usize, to: usize) -> f64 {
        let (lo, hi) = (from.min(to), from.max(to));
        self.legs(lo, &[hi])[0].0
    }

    fn symmetric(&self) -> bool {
        true
    }
}

/// Per-thread search state for both methods.
#[derive(Default)]
struct Work {
    dist: Vec<f64>,
    parent: Vec<u32>,
    grid: Scratch,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{check, Cost, Fault};
    use crate::metric::Metric;
    use crate::model::problem::Problem;
    use crate::{solve, Distance, Options, Silent, StopSignal};
    use std::sync::Arc;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    }

    fn table_of(o: &Obstacles, points: &[[f64; 2]]) -> Table {
        Paths::new(o, points.to_vec())
            .table(&|| false, &mut |_| false)
            .expect("not stopped")
    }

    /// Scattered free points around (and between) a few rectangles.
    fn scene() -> (Vec<Vec<[f64; 2]>>, Vec<[f64; 2]>) {
        let polys = vec![
            rect(2.0, 1.0, 3.0, 8.0),
            rect(5.0, -1.0, 6.5, 5.0),
            vec![[7.0, 6.0], [9.5, 7.0], [8.0, 9.0]],
        ];
        let o = Obstacles::new(polys.clone(), None).unwrap();
        let points: Vec<[f64; 2]> = (0..40)
            .map(|i| {
                let f = i as f64;
                [(f * 3.7) % 10.0, (f * 2.3) % 10.0]
            })
            .filter(|&p| containing(o.polygons(), p).is_none())
            .collect();
        (polys, points)
    }

    #[test]
    fn a_wall_makes_the_distance_go_around_it() {
        let o = Obstacles::new(vec![rect(4.0, -3.0, 6.0, 3.0)], None).unwrap();
        let (a, b) = ([0.0, 0.0], [10.0, 0.0]);
        let t = table_of(&o, &[a, b]);
        // Over a corner: 5 (3-4-5 triangle) + 2 along the top + 5 down again.
        assert_eq!(t.dist(0, 1), 12.0);
        assert_eq!(t.dist(1, 0), 12.0);
        let paths = Paths::new(&o, vec![a, b]);
        let (d, path) = paths.legs(0, &[1]).remove(0);
        assert_eq!(d, 12.0);
        assert_eq!(path.first(), Some(&a));
        assert_eq!(path.last(), Some(&b));
        assert_eq!(path.len(), 4, "two corners: {path:?}");
        for w in path.windows(2) {
            assert!(visible(o.polygons(), w[0], w[1]), "{w:?} crosses the wall");
        }
        let walked: f64 = path.windows(2).map(|w| euclidean(w[0], w[1])).sum();
        assert_eq!(walked, d);
    }

    #[test]
    fn the_grid_also_goes_around_and_never_crosses() {
        let o = Obstacles::new(vec![rect(4.0, -3.0, 6.0, 3.0)], Some(0.25)).unwrap();
        let paths = Paths::new(&o, vec![[0.0, 0.0], [10.0, 0.0]]);
        let (d, path) = paths.legs(0, &[1]).remove(0);
        assert!((12.0..12.0 * 1.02).contains(&d), "{d}");
        for w in path.windows(2) {
            assert!(visible(o.polygons(), w[0], w[1]), "{w:?} crosses the wall");
        }
        let walked: f64 = path.windows(2).map(|w| euclidean(w[0], w[1])).sum();
        assert!((walked - d).abs() <= 1e-12 * d);
    }

    #[test]
    fn eight_connected_search_equals_brute_force_dijkstra() {
        let polys: Vec<Polygon> = [
            rect(1.0, 0.5, 1.5, 3.5),
            vec![[2.5, 1.0], [4.0, 2.0], [2.5, 3.0]],
        ]
        .into_iter()
        .map(Polygon::new)
        .collect();
        let (nx, ny) = (9, 8);
        let grid = Grid::new(&polys, [-0.5, -0.5], 0.5, nx, ny);
        let n = nx * ny;
        // Floyd–Warshall over the same lattice, with steps tested afresh.
        let free: Vec<bool> = (0..n)
            .map(|i| containing(&polys, grid.point(i as u32)).is_none())
            .collect();
        let mut d = vec![f64::INFINITY; n * n];
        for i in 0..n {
            d[i * n + i] = 0.0;
            for j in 0..n {
                let (xi, yi, xj, yj) = (i % nx, i / nx, j % nx, j / nx);
                let near = i != j && xi.abs_diff(xj) <= 1 && yi.abs_diff(yj) <= 1;
                let (p, q) = (grid.point(i as u32), grid.point(j as u32));
                if near && free[i] && free[j] && visible(&polys, p, q) {
                    d[i * n + j] = euclidean(p, q);
                }
            }
        }
        for m in 0..n {
            for i in 0..n {
                for j in 0..n {
                    let via = d[i * n + m] + d[m * n + j];
                    if via < d[i * n + j] {
                        d[i * n + j] = via;
                    }
                }
            }
        }
        let mut sc = Scratch::default();
        let mut blocked = 0;
        for s in (0..n).filter(|&s| free[s]) {
            let start = [(s as u32, 0.0)];
            assert!(grid.search(
                &polys,
                grid.point(s as u32),
                &start,
                false,
                None,
                &mut sc,
                &|| false
            ));
            for t in 0..n {
                let (got, want) = (sc.g[t], d[s * n + t]);
                assert!(
                    got == want || (got - want).abs() <= 1e-12 * want,
                    "{s} → {t}: {got} vs {want}"
                );
                blocked += usize::from(
                    want.is_finite()
                        && want
                            > 1e-9 + euclidean(grid.point(s as u32), grid.point(t as u32)) * 1.0824,
                );
            }
        }
        assert!(blocked > 0, "the obstacles must force detours somewhere");
    }

    #[test]
    fn exact_lengths_bound_the_grid_and_fine_grids_come_close() {
        let (polys, points) = scene();
        let exact = table_of(&Obstacles::new(polys.clone(), None).unwrap(), &points);
        for (r, slack) in [(0.5, 0.15), (0.05, 0.03)] {
            let grid = table_of(&Obstacles::new(polys.clone(), Some(r)).unwrap(), &points);
            let mut worst = 0.0f64;
            for a in 0..points.len() {
                for b in a + 1..points.len() {
                    let (e, g) = (exact.dist(a, b), grid.dist(a, b));
                    assert!(
                        g >= e * (1.0 - 1e-12),
                        "r {r}, {a}–{b}: grid {g} < exact {e}"
                    );
                    worst = worst.max(g / e - 1.0);
                }
            }
            assert!(
                worst < slack,
                "r {r}: grid lengths up to {worst:.4} over exact"
            );
        }
    }

    #[test]
    fn in_free_space_both_methods_are_euclidean() {
        let points = [[0.0, 0.0], [3.0, 4.0], [-2.5, 7.1], [9.0, -1.0]];
        for r in [None, Some(0.7)] {
            let o = Obstacles::new(vec![rect(20.0, 20.0, 21.0, 21.0)], r).unwrap();
            let t = table_of(&o, &points);
            for a in 0..4 {
                for b in 0..4 {
                    assert_eq!(t.dist(a, b), euclidean(points[a], points[b]), "{r:?}");
                }
            }
        }
    }

    #[test]
    fn table_entries_equal_the_reconstructed_paths() {
        let (polys, points) = scene();
        for r in [None, Some(0.3)] {
            let o = Obstacles::new(polys.clone(), r).unwrap();
            let paths = Paths::new(&o, points.clone());
            let t = paths.table(&|| false, &mut |_| false).unwrap();
            let walk: Vec<usize> = (0..points.len()).chain([0]).collect();
            let path = paths.walks(std::slice::from_ref(&walk)).remove(0);
            let walked: f64 = path.windows(2).map(|w| euclidean(w[0], w[1])).sum();
            let priced: f64 = walk.windows(2).map(|w| t.dist(w[0], w[1])).sum();
            assert!(
                (walked - priced).abs() <= 1e-12 * priced,
                "{r:?}: {walked} vs {priced}"
            );
            for w in path.windows(2) {
                assert!(visible(o.polygons(), w[0], w[1]));
            }
        }
    }

    #[test]
    fn bad_polygons_and_resolutions_are_named() {
        let err = Obstacles::new(
            vec![
                vec![[0.0, 0.0], [1.0, 0.0]],
                vec![[0.0, 0.0], [f64::NAN, 0.0], [1.0, 1.0]],
                vec![[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]],
                vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]],
            ],
            Some(0.0),
        )
        .unwrap_err();
        let pointers: Vec<String> = err.iter().map(|e| e.path.pointer()).collect();
        assert_eq!(
            pointers,
            [
                "/distance/polygons/0",
                "/distance/polygons/1/1",
                "/distance/polygons/2",
                "/distance/polygons/3",
                "/distance/resolution"
            ]
        );
    }

    fn problem(
        depots: &[[f64; 2]],
        places: &[[f64; 2]],
        o: Obstacles,
    ) -> Result<Problem, Vec<String>> {
        Problem::at_points(depots, places, Distance::Obstacles(Arc::new(o)))
            .map_err(|e| e.errors.iter().map(|f| f.to_string()).collect())
    }

    #[test]
    fn nodes_inside_or_cut_off_are_named() {
        // A ring of four overlapping bars around (5, 5); one task inside a bar.
        let ring = vec![
            rect(2.0, 2.0, 8.0, 3.0),
            rect(7.0, 2.0, 8.0, 8.0),
            rect(2.0, 7.0, 8.0, 8.0),
            rect(2.0, 2.0, 3.0, 8.0),
        ];
        let o = Obstacles::new(ring, None).unwrap();
        let err = problem(
            &[[0.0, 0.0], [5.0, 4.0]],
            &[[10.0, 10.0], [5.0, 5.0], [7.5, 5.0], [2.0, 5.0]],
            o,
        )
        .unwrap_err();
        assert_eq!(err.len(), 3, "{err:?}");
        assert!(
            err[0].starts_with("agents[1].depot: unreachable"),
            "{err:?}"
        );
        assert!(
            err[1].starts_with("tasks[1].location: unreachable"),
            "{err:?}"
        );
        assert_eq!(
            err[2],
            "tasks[2].location: inside the obstacle /distance/polygons/1"
        );
    }

    #[test]
    fn a_grid_too_fine_for_the_map_is_refused_at_the_resolution() {
        let o = Obstacles::new(vec![rect(4.0, -3.0, 6.0, 3.0)], Some(1e-3)).unwrap();
        let err = problem(&[[0.0, 0.0]], &[[1000.0, 1000.0]], o).unwrap_err();
        assert_eq!(err.len(), 1);
        assert!(
            err[0].starts_with("distance.resolution: the grid would have"),
            "{err:?}"
        );
    }

    #[test]
    fn a_resolution_so_fine_the_count_saturates_is_refused_not_a_panic() {
        // (extent / r) is beyond usize: the count saturates, and the size check refuses it.
        let o = Obstacles::new(Vec::new(), Some(1.98e-200)).unwrap();
        let err = problem(&[[0.0, 0.0]], &[[1.0, 1.0]], o).unwrap_err();
        assert_eq!(err.len(), 1);
        assert!(
            err[0].starts_with("distance.resolution: the grid would have"),
            "{err:?}"
        );
    }

    #[test]
    fn a_pocket_without_vertices_is_still_one_region() {
        // Four long bars crossing like '#': the middle square's corners are crossings only.
        let hash = vec![
            rect(0.0, 3.0, 10.0, 4.0),
            rect(0.0, 6.0, 10.0, 7.0),
            rect(3.0, 0.0, 4.0, 10.0),
            rect(6.0, 0.0, 7.0, 10.0),
        ];
        let o = Obstacles::new(hash, None).unwrap();
        // Two nodes inside the pocket and one out: the pocket holds more, so the outer is named.
        let err = problem(&[[5.0, 5.0]], &[[4.5, 5.5], [1.0, 1.0]], o).unwrap_err();
        assert_eq!(err.len(), 1, "{err:?}");
        assert!(
            err[0].starts_with("tasks[1].location: unreachable"),
            "{err:?}"
        );
    }

    #[test]
    fn obstacle_solves_pass_the_checker_with_paths() {
        let (polys, points) = scene();
        for r in [None, Some(0.4)] {
            let o = Obstacles::new(polys.clone(), r).unwrap();
            let p = problem(&points[..3], &points[3..], o).unwrap();
            let s = solve(&p, &Options::default(), &mut Silent, &StopSignal::new());
            assert_eq!(check(&p, &s), Vec::<Fault>::new());
            assert!(s
                .routes
                .iter()
                .all(|r| r.tasks.is_empty() == r.path.is_empty()));
            assert!(s
                .convergence
                .iter()
                .all(|c| c.phase != crate::progress::Phase::Distances));
        }
    }

    #[test]
    fn where_the_grid_cannot_pass_a_slit_the_exact_length_stands_in() {
        // A walled yard whose only way out is a slit 0.1 high, between lattice lines.
        let walls = vec![
            rect(0.0, 0.0, 10.0, 1.0),
            rect(0.0, 9.0, 10.0, 10.0),
            rect(0.0, 0.0, 1.0, 10.0),
            rect(9.0, 0.0, 10.0, 5.3),
            rect(9.0, 5.4, 10.0, 10.0),
        ];
        let points = [[5.0, 5.0], [15.0, 5.35]];
        let exact = table_of(&Obstacles::new(walls.clone(), None).unwrap(), &points);
        let o = Obstacles::new(walls, Some(1.0)).unwrap();
        let grid = table_of(&o, &points);
        assert_eq!(grid.dist(0, 1), exact.dist(0, 1));
        let (d, path) = Paths::new(&o, points.to_vec()).legs(0, &[1]).remove(0);
        assert_eq!(d, exact.dist(0, 1));
        for w in path.windows(2) {
            assert!(visible(o.polygons(), w[0], w[1]), "{w:?}");
        }
    }

    #[test]
    fn the_checker_catches_paths_that_cut_through_skip_stops_or_misreport() {
        let o = Obstacles::new(vec![rect(4.0, -3.0, 6.0, 3.0)], None).unwrap();
        let p = problem(&[[0.0, 0.0]], &[[10.0, 0.0]], o).unwrap();
        let s = solve(&p, &Options::default(), &mut Silent, &StopSignal::new());
        assert_eq!(s.routes[0].cost, 24.0);
        assert_eq!(check(&p, &s), Vec::<Fault>::new());
        let faults = |edit: &dyn Fn(&mut crate::model::solution::Route)| {
            let mut bad = s.clone();
            edit(&mut bad.routes[0]);
            check(&p, &bad)
        };
        let through = faults(&|r| r.path = vec![[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]]);
        assert!(
            through
                .iter()
                .any(|f| matches!(f, Fault::Crosses { obstacle: 0, .. })),
            "{through:?}"
        );
        let skipped = faults(&|r| {
            r.path = vec![[0.0, 0.0], [4.0, 3.0], [0.0, 0.0]];
            r.cost = 10.0;
        });
        assert!(
            skipped
                .iter()
                .any(|f| matches!(f, Fault::MissedStop { stop, .. } if *stop == [10.0, 0.0])),
            "{skipped:?}"
        );
        let misreported = faults(&|r| r.cost = 23.0);
        assert!(
            misreported.iter().any(|f| matches!(
                f,
                Fault::Mismatch { cost: Cost::Route(0), reported, .. } if *reported == 23.0
            )),
            "{misreported:?}"
        );
        // A route with stops but no waypoints at all is reported, not a panic.
        let pathless = faults(&|r| {
            r.path = Vec::new();
            r.cost = 0.0;
        });
        assert!(
            pathless.contains(&Fault::PathEnds { route: 0 })
                && pathless
                    .iter()
                    .any(|f| matches!(f, Fault::MissedStop { .. })),
            "{pathless:?}"
        );
    }

    #[test]
    fn a_stop_during_the_table_still_returns_a_valid_plan() {
        let (polys, points) = scene();
        let o = Obstacles::new(polys, Some(0.2)).unwrap();
        let p = problem(&points[..2], &points[2..], o).unwrap();
        let mut phases = Vec::new();
        let mut observer = |pr: &crate::Progress| {
            phases.push(pr.phase);
            crate::Control::Stop
        };
        let s = solve(&p, &Options::default(), &mut observer, &StopSignal::new());
        assert_eq!(s.stop_reason, crate::progress::StopReason::Cancelled);
        assert_eq!(phases, [crate::progress::Phase::Distances]);
        assert_eq!(check(&p, &s), Vec::<Fault>::new());
    }
}
