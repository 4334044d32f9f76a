//! The visibility graph: the exact method. A shortest path among polygons bends only at convex
//! polygon vertices, so the graph over those vertices (an edge wherever two see each other)
//! plus each node's visible vertices holds every shortest path.

use rayon::prelude::*;

use super::geometry::{containing, visible, Polygon};
use crate::metric::euclidean;

/// A parent that is the search's source point rather than a vertex.
pub const SOURCE: u32 = u32::MAX;

/// The vertices a shortest path may bend at, and which of them see each other.
#[derive(Clone, Debug)]
pub struct VisGraph {
    pub vertices: Vec<[f64; 2]>,
    /// `V × V` segment lengths, infinite where the two vertices do not see each other.
    lengths: Vec<f64>,
}

impl VisGraph {
    /// Keeps the convex vertices that no other polygon swallows and links the mutually visible
    /// pairs: O(V² · E) segment tests, in parallel, once per problem.
    pub fn new(polygons: &[Polygon]) -> VisGraph {
        let vertices: Vec<[f64; 2]> = polygons
            .iter()
            .flat_map(|p| {
                (0..p.vertices.len())
                    .filter(|&i| p.is_convex(i))
                    .map(|i| p.vertices[i])
            })
            .filter(|&v| containing(polygons, v).is_none())
            .collect();
        let n = vertices.len();
        let mut lengths = vec![f64::INFINITY; n * n];
        lengths
            .par_chunks_mut(n.max(1))
            .enumerate()
            .for_each(|(a, row)| {
                for (b, cell) in row.iter_mut().enumerate() {
                    let (p, q) = (vertices[a.min(b)], vertices[a.max(b)]);
                    if a == b || visible(polygons, p, q) {
                        *cell = euclidean(p, q);
                    }
                }
            });
        VisGraph { vertices, lengths }
    }

    /// The vertices visible from `p`, with their distances: how a node joins the graph.
    pub fn sight(&self, polygons: &[Polygon], p: [f64; 2]) -> Vec<(u32, f64)> {
        self.vertices
            .iter()
            .enumerate()
            .filter(|&(_, &v)| visible(polygons, p, v))
            .map(|(i, &v)| (i as u32, euclidean(p, v)))
            .collect()
    }

    /// Dijkstra from a point that sees `start`, over the dense graph (O(V²), right for the
    /// few hundred vertices of a map). Lengths add up from the source outwards, in the order
    /// a client sums the reported path.
    pub fn search(&self, start: &[(u32, f64)], dist: &mut Vec<f64>, parent: &mut Vec<u32>) {
        let n = self.vertices.len();
        dist.clear();
        dist.resize(n, f64::INFINITY);
        parent.clear();
        parent.resize(n, SOURCE);
        let mut done = vec![false; n];
        for &(v, d) in start {
            dist[v as usize] = d;
        }
        loop {
            let next = (0..n)
                .filter(|&v| !done[v] && dist[v].is_finite())
                .min_by(|&a, &b| dist[a].total_cmp(&dist[b]).then(a.cmp(&b)));
            let Some(u) = next else { break };
            done[u] = true;
            let row = &self.lengths[u * n..(u + 1) * n];
            for w in 0..n {
                let c = dist[u] + row[w];
                if !done[w] && c < dist[w] {
                    dist[w] = c;
                    parent[w] = u as u32;
                }
            }
        }
    }

    /// The best way to finish at a target that sees `end` (after `search`): its length and the
    /// last vertex, or `None` if no vertex leads there.
    pub fn finish(&self, dist: &[f64], end: &[(u32, f64)]) -> Option<(f64, u32)> {
        end.iter()
            .map(|&(v, d)| (dist[v as usize] + d, v))
            .filter(|c| c.0.is_finite())
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
    }

    /// The vertices from the source to `last`, in order.
    pub fn chain(&self, parent: &[u32], last: u32) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        let mut at = last;
        while at != SOURCE {
            out.push(self.vertices[at as usize]);
            at = parent[at as usize];
        }
        out.reverse();
        out
    }

    /// Whether two vertices see each other.
    pub fn linked(&self, a: usize, b: usize) -> bool {
        self.lengths[a * self.vertices.len() + b].is_finite()
    }
}
