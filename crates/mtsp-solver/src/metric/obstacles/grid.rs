//! The grid method: an 8-connected lattice of spacing r over the map, searched from each source
//! with Basic Theta*'s any-angle relaxation (a point's parent may be any ancestor it sees).
//!
//! The search is uniform-cost (A* without a heuristic): a heuristic needs one target, and the
//! table wants every node from each source, so one search per source settles them all.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rayon::prelude::*;

use super::geometry::{containing, visible, Polygon};
use crate::metric::euclidean;

/// A parent that is the search's source point rather than a lattice point.
pub const SOURCE: u32 = u32::MAX;

/// The most lattice points a grid may have: 2048², about 50 MiB of search state per thread.
pub const MAX_GRID_POINTS: usize = 1 << 22;

/// The eight steps, as (dx, dy).
const STEPS: [(i64, i64); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// How often (in settled points) a search polls its stop request.
const POLL_EVERY: usize = 4096;

/// The lattice: its placement, which points are free and which steps stay in free space.
pub struct Grid {
    origin: [f64; 2],
    r: f64,
    nx: usize,
    ny: usize,
    /// Bit `d` set: the step `STEPS[d]` from this point is in bounds and in free space.
    open: Vec<u8>,
}

/// Per-thread search state, reused across searches.
#[derive(Default)]
pub struct Scratch {
    pub g: Vec<f64>,
    pub parent: Vec<u32>,
    closed: Vec<bool>,
    heap: BinaryHeap<Reverse<(u64, u32)>>,
}

impl Grid {
    /// The lattice's size for `points` (nodes and polygon vertices) at spacing `r`: their box
    /// with at least one spacing of margin all round, so paths can pass outside every polygon.
    pub fn shape(points: impl Iterator<Item = [f64; 2]>, r: f64) -> ([f64; 2], usize, usize) {
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in points {
            b = [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ];
        }
        // Saturating: a spacing tiny against the extent gives usize::MAX, which the size check
        // refuses, rather than an overflow.
        let count = |lo: f64, hi: f64| (((hi - lo) / r).floor() as usize).saturating_add(4);
        ([b[0] - r, b[1] - r], count(b[0], b[2]), count(b[1], b[3]))
    }

    /// Builds the lattice and tests each step once (in parallel).
    pub fn new(polygons: &[Polygon], origin: [f64; 2], r: f64, nx: usize, ny: usize) -> Grid {
        let mut grid = Grid {
            origin,
            r,
            nx,
            ny,
            open: Vec::new(),
        };
        let free: Vec<bool> = (0..nx * ny)
            .into_par_iter()
            .map(|i| containing(polygons, grid.point(i as u32)).is_none())
            .collect();
        grid.open = (0..nx * ny)
            .into_par_iter()
            .map(|i| {
                let mut bits = 0u8;
                if free[i] {
                    for d in 0..8 {
                        match grid.step(i as u32, d) {
                            Some(j)
                                if free[j as usize]
                                    && visible(polygons, grid.point(i as u32), grid.point(j)) =>
                            {
                                bits |= 1 << d
                            }
                            _ => {}
                        }
                    }
                }
                bits
            })
            .collect();
        grid
    }

    pub fn size(&self) -> usize {
        self.nx * self.ny
    }

    /// The coordinates of lattice point `i`, computed one way everywhere so that lengths are
    /// reproducible.
    #[inline]
    pub fn point(&self, i: u32) -> [f64; 2] {
        let (x, y) = (i as usize % self.nx, i as usize / self.nx);
        [
            self.origin[0] + x as f64 * self.r,
            self.origin[1] + y as f64 * self.r,
        ]
    }

    fn step(&self, i: u32, d: usize) -> Option<u32> {
        let (x, y) = ((i as usize % self.nx) as i64, (i as usize / self.nx) as i64);
        let (x, y) = (x + STEPS[d].0, y + STEPS[d].1);
        ((0..self.nx as i64).contains(&x) && (0..self.ny as i64).contains(&y))
            .then(|| (y as usize * self.nx + x as usize) as u32)
    }

    /// The lattice points `p` sees among the corners of its cell (or, failing those, the
    /// 4 × 4 block around it), with their distances: how a node joins the lattice.
    pub fn attach(&self, polygons: &[Polygon], p: [f64; 2]) -> Vec<(u32, f64)> {
        let cx = ((p[0] - self.origin[0]) / self.r).floor() as i64;
        let cy = ((p[1] - self.origin[1]) / self.r).floor() as i64;
        for reach in [0..2, -1..3] {
            let found: Vec<(u32, f64)> = reach
                .clone()
                .flat_map(|dy| reach.clone().map(move |dx| (cx + dx, cy + dy)))
                .filter(|&(x, y)| {
                    (0..self.nx as i64).contains(&x) && (0..self.ny as i64).contains(&y)
                })
                .map(|(x, y)| (y as usize * self.nx + x as usize) as u32)
                .filter(|&i| self.open[i as usize] != 0)
                .filter(|&i| visible(polygons, p, self.point(i)))
                .map(|i| (i, euclidean(p, self.point(i))))
                .collect();
            if !found.is_empty() {
                return found;
            }
        }
        Vec::new()
    }

    /// A uniform-cost search from `source`, joined to the lattice by `start`. With `any_angle`,
    /// a point reached from `u` takes `u`'s parent as its own when it sees it (Basic Theta*);
    /// without, the search is plain Dijkstra over the 8-connected lattice. Stops early once
    /// every point of `until` is settled; returns false if `halt` stopped it.
    #[allow(clippy::too_many_arguments)]
    pub fn search(
        &self,
        polygons: &[Polygon],
        source: [f64; 2],
        start: &[(u32, f64)],
        any_angle: bool,
        until: Option<&[u32]>,
        sc: &mut Scratch,
        halt: &dyn Fn() -> bool,
    ) -> bool {
        let n = self.size();
        sc.g.clear();
        sc.g.resize(n, f64::INFINITY);
        sc.parent.clear();
        sc.parent.resize(n, SOURCE);
        sc.closed.clear();
        sc.closed.resize(n, false);
        sc.heap.clear();
        for &(q, d) in start {
            if d < sc.g[q as usize] {
                sc.g[q as usize] = d;
                sc.heap.push(Reverse((d.to_bits(), q)));
            }
        }
        let mut waiting = until.map(|u| u.len());
        let mut settled = 0usize;
        // Non-negative f64s order like their bit patterns, which makes the heap key exact.
        while let Some(Reverse((key, u))) = sc.heap.pop() {
            let ui = u as usize;
            if sc.closed[ui] || key != sc.g[ui].to_bits() {
                continue;
            }
            sc.closed[ui] = true;
            settled += 1;
            if settled % POLL_EVERY == 0 && halt() {
                return false;
            }
            if let (Some(w), Some(list)) = (waiting.as_mut(), until) {
                *w -= list.iter().filter(|&&q| q == u).count();
                if *w == 0 {
                    break;
                }
            }
            let p = sc.parent[ui];
            let (pp, gp) = self.anchor(sc, source, p);
            let pu = self.point(u);
            for d in 0..8 {
                if self.open[ui] & (1 << d) == 0 {
                    continue;
                }
                let v = self.step(u, d).expect("open steps stay on the lattice");
                let vi = v as usize;
                if sc.closed[vi] {
                    continue;
                }
                let pv = self.point(v);
                let (cand, par) = if any_angle && visible(polygons, pp, pv) {
                    (gp + euclidean(pp, pv), p)
                } else {
                    (sc.g[ui] + euclidean(pu, pv), u)
                };
                if cand < sc.g[vi] {
                    sc.g[vi] = cand;
                    sc.parent[vi] = par;
                    sc.heap.push(Reverse((cand.to_bits(), v)));
                }
            }
        }
        true
    }

    /// A parent's position and distance from the source.
    fn anchor(&self, sc: &Scratch, source: [f64; 2], p: u32) -> ([f64; 2], f64) {
        if p == SOURCE {
            (source, 0.0)
        } else {
            (self.point(p), sc.g[p as usize])
        }
    }

    /// After a search from `source`, the shortest way on to `target` (which joins the lattice by
    /// `end`): the straight segment if it is free, else through a settled point of `end` or
    /// straight from that point's parent. Returns the length and the last point before the
    /// target (`SOURCE` for the straight segment), or `None` if the lattice does not lead there.
    pub fn finish(
        &self,
        polygons: &[Polygon],
        sc: &Scratch,
        source: [f64; 2],
        target: [f64; 2],
        end: &[(u32, f64)],
    ) -> Option<(f64, u32)> {
        if visible(polygons, source, target) {
            return Some((euclidean(source, target), SOURCE));
        }
        let mut best: Option<(f64, u32)> = None;
        for &(q, d) in end {
            if !sc.g[q as usize].is_finite() {
                continue;
            }
            let p = sc.parent[q as usize];
            let (pp, gp) = self.anchor(sc, source, p);
            let cand = if visible(polygons, pp, target) {
                (gp + euclidean(pp, target), p)
            } else {
                (sc.g[q as usize] + d, q)
            };
            if best.is_none_or(|b| cand.0 < b.0) {
                best = Some(cand);
            }
        }
        best
    }

    /// The lattice points from the source to `last`, in order.
    pub fn chain(&self, sc: &Scratch, last: u32) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        let mut at = last;
        while at != SOURCE {
            out.push(self.point(at));
            at = sc.parent[at as usize];
        }
        out.reverse();
        out
    }
}
