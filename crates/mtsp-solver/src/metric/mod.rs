//! Distances between nodes, behind one small trait so that new metrics (geographic, obstacle
//! paths) slot in without touching the search.
//!
//! `Distance` is what a problem declares; `Metric` is what the search calls in its inner loops.
//! The search is generic over `Metric`, so each metric's lookup is inlined there.

pub(crate) mod neighbors;
pub mod obstacles;

use std::sync::Arc;

use crate::metric::obstacles::Obstacles;
use crate::model::problem::{FieldError, FieldPath};

/// How the distance between two nodes is defined.
#[derive(Clone, Debug, PartialEq)]
pub enum Distance {
    /// The straight-line distance between the nodes' plane coordinates.
    Euclidean,
    /// The caller's own distances (road networks, say), depots first, then tasks. May be
    /// asymmetric: entry `[a][b]` is the cost of travelling from `a` to `b`.
    Matrix(Arc<Matrix>),
    /// Coordinates are `[longitude, latitude]` in degrees (the GeoJSON order); distances are
    /// great-circle metres on a sphere of the Earth's mean radius.
    Geographic,
    /// Plane coordinates among polygonal obstacles: the shortest collision-free path.
    Obstacles(Arc<Obstacles>),
}

/// A square table of distances, stored row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    size: usize,
    cells: Vec<f64>,
}

impl Matrix {
    /// Builds a matrix from rows; the shape is checked by `Distance::validate`, not here, so the
    /// error can name the offending row.
    pub fn from_rows(rows: Vec<Vec<f64>>) -> Result<Matrix, Vec<FieldError>> {
        let size = rows.len();
        let mut errors = Vec::new();
        let mut cells = Vec::with_capacity(size * size);
        let base = FieldPath::new().key("distance").key("matrix");
        for (r, row) in rows.into_iter().enumerate() {
            if row.len() != size {
                errors.push(FieldError::new(
                    base.clone().index(r),
                    format!("row has {} entries, the matrix has {size} rows", row.len()),
                ));
                continue;
            }
            for (c, v) in row.iter().enumerate() {
                if !(v.is_finite() && *v >= 0.0) && errors.len() < 100 {
                    errors.push(FieldError::new(
                        base.clone().index(r).index(c),
                        "not a finite non-negative number",
                    ));
                }
            }
            cells.extend(row);
        }
        if errors.is_empty() {
            Ok(Matrix { size, cells })
        } else {
            Err(errors)
        }
    }

    pub fn size(&self) -> usize {
        self.size
    }

    #[inline]
    pub fn get(&self, from: usize, to: usize) -> f64 {
        self.cells[from * self.size + to]
    }

    /// Returns true if and only if every entry equals its transpose.
    pub fn is_symmetric(&self) -> bool {
        (0..self.size).all(|a| (a + 1..self.size).all(|b| self.get(a, b) == self.get(b, a)))
    }
}

impl Distance {
    /// Checks that this definition covers exactly `nodes` nodes.
    pub fn validate(&self, nodes: usize) -> Result<(), Vec<FieldError>> {
        match self {
            Distance::Euclidean | Distance::Geographic | Distance::Obstacles(_) => Ok(()),
            Distance::Matrix(m) if m.size() == nodes => Ok(()),
            Distance::Matrix(m) => Err(vec![FieldError::new(
                FieldPath::new().key("distance").key("matrix"),
                format!(
                    "matrix has {} rows, but there are {nodes} nodes (agents, then tasks)",
                    m.size()
                ),
            )]),
        }
    }
}

/// The distance lookup the search runs on. Nodes are numbered depots first, then tasks.
pub trait Metric: Sync {
    fn dist(&self, from: usize, to: usize) -> f64;

    /// Returns true if and only if `dist(a, b) == dist(b, a)` for all nodes, which lets the
    /// search reverse route segments at no cost.
    fn symmetric(&self) -> bool;

    /// Whether reversing a stretch of tasks (never a depot) changes only the two edges at its
    /// ends: true when the distances among tasks are symmetric, even if those into or out of a
    /// depot are not (a fleet agent's start and end differ).
    fn tasks_symmetric(&self) -> bool {
        self.symmetric()
    }
}

/// Euclidean distances computed when asked: O(k + n) memory at any size.
pub struct Euclid {
    points: Vec<[f64; 2]>,
}

impl Euclid {
    pub fn new(points: Vec<[f64; 2]>) -> Euclid {
        Euclid { points }
    }
}

/// The Euclidean length of the step from `a` to `b`, as every reported cost is summed.
#[inline]
pub fn euclidean(a: [f64; 2], b: [f64; 2]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    (dx * dx + dy * dy).sqrt()
}

impl Metric for Euclid {
    #[inline]
    fn dist(&self, from: usize, to: usize) -> f64 {
        euclidean(self.points[from], self.points[to])
    }

    fn symmetric(&self) -> bool {
        true
    }
}

/// The Earth's mean radius in metres (IUGG), the sphere geographic distances are measured on.
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Great-circle distances by the haversine formula, from `[longitude, latitude]` degrees.
pub struct Geographic {
    /// (longitude, latitude) in radians and the latitude's cosine, per node.
    nodes: Vec<(f64, f64, f64)>,
}

impl Geographic {
    pub fn new(points: &[[f64; 2]]) -> Geographic {
        Geographic {
            nodes: points
                .iter()
                .map(|p| {
                    let (lon, lat) = (p[0].to_radians(), p[1].to_radians());
                    (lon, lat, lat.cos())
                })
                .collect(),
        }
    }

    /// The nodes as unit vectors: their straight-line (chord) order is the great-circle order,
    /// which lets k-d trees answer nearest-neighbour questions on the sphere.
    pub fn unit_vectors(&self) -> Vec<[f64; 3]> {
        self.nodes
            .iter()
            .map(|&(lon, lat, cos_lat)| [cos_lat * lon.cos(), cos_lat * lon.sin(), lat.sin()])
            .collect()
    }
}

impl Metric for Geographic {
    #[inline]
    fn dist(&self, from: usize, to: usize) -> f64 {
        let (lon1, lat1, c1) = self.nodes[from];
        let (lon2, lat2, c2) = self.nodes[to];
        let s_lat = ((lat2 - lat1) / 2.0).sin();
        let s_lon = ((lon2 - lon1) / 2.0).sin();
        let h = (s_lat * s_lat + c1 * c2 * s_lon * s_lon).min(1.0);
        2.0 * EARTH_RADIUS_M * h.sqrt().asin()
    }

    fn symmetric(&self) -> bool {
        true
    }
}

/// A full precomputed table: the paper's choice, right while (k + n)² stays small.
pub struct Table {
    size: usize,
    cells: Vec<f64>,
}

impl Table {
    /// Precomputes every pair of `inner`.
    pub fn precompute(inner: &impl Metric, size: usize) -> Table {
        let mut cells = Vec::with_capacity(size * size);
        for a in 0..size {
            for b in 0..size {
                cells.push(inner.dist(a, b));
            }
        }
        Table { size, cells }
    }

    /// A table of symmetric distances computed elsewhere, row-major.
    pub fn from_cells(size: usize, cells: Vec<f64>) -> Table {
        assert_eq!(cells.len(), size * size, "a square table");
        Table { size, cells }
    }
}

impl Metric for Table {
    #[inline]
    fn dist(&self, from: usize, to: usize) -> f64 {
        self.cells[from * self.size + to]
    }

    fn symmetric(&self) -> bool {
        true
    }
}

/// The caller's matrix, shared with the problem rather than copied.
pub struct UserMatrix {
    matrix: Arc<Matrix>,
    symmetric: bool,
}

impl UserMatrix {
    pub fn new(matrix: Arc<Matrix>) -> UserMatrix {
        let symmetric = matrix.is_symmetric();
        UserMatrix { matrix, symmetric }
    }
}

impl Metric for UserMatrix {
    #[inline]
    fn dist(&self, from: usize, to: usize) -> f64 {
        self.matrix.get(from, to)
    }

    fn symmetric(&self) -> bool {
        self.symmetric
    }
}

/// An asymmetric test matrix: `1 + (a·x + b·y) mod z` off the diagonal, 0 on it.
#[cfg(test)]
pub(crate) fn skewed(n: usize, x: usize, y: usize, z: usize) -> UserMatrix {
    let rows = (0..n)
        .map(|a| {
            (0..n)
                .map(|b| {
                    if a == b {
                        0.0
                    } else {
                        ((a * x + b * y) % z + 1) as f64
                    }
                })
                .collect()
        })
        .collect();
    UserMatrix::new(Arc::new(Matrix::from_rows(rows).expect("a square matrix")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euclid_and_table_agree() {
        let e = Euclid::new(vec![[0.0, 0.0], [3.0, 4.0], [1.0, 1.0]]);
        let t = Table::precompute(&e, 3);
        assert_eq!(e.dist(0, 1), 5.0);
        for a in 0..3 {
            for b in 0..3 {
                assert_eq!(e.dist(a, b), t.dist(a, b));
            }
        }
    }

    #[test]
    fn great_circle_distances_match_known_city_pairs() {
        // [longitude, latitude]; reference distances are published great-circle figures.
        let cities = [
            ([2.3522, 48.8566], [-0.1276, 51.5072], 343_500.0), // Paris – London
            ([-74.0060, 40.7128], [-118.2437, 34.0522], 3_936_000.0), // New York – Los Angeles
            ([151.2093, -33.8688], [144.9631, -37.8136], 713_400.0), // Sydney – Melbourne
            ([139.6917, 35.6895], [-122.4194, 37.7749], 8_270_000.0), // Tokyo – San Francisco
        ];
        for (a, b, km) in cities {
            let g = Geographic::new(&[a, b]);
            let d = g.dist(0, 1);
            assert!(
                (d / km - 1.0).abs() < 0.005,
                "{a:?} {b:?}: {d} m, expected {km}"
            );
            assert_eq!(d, g.dist(1, 0));
        }
    }

    #[test]
    fn unit_vectors_order_like_great_circles() {
        let pts = [[0.0, 0.0], [179.0, 0.0], [-179.0, 0.0], [10.0, 80.0]];
        let g = Geographic::new(&pts);
        let u = g.unit_vectors();
        let chord = |a: usize, b: usize| {
            ((u[a][0] - u[b][0]).powi(2)
                + (u[a][1] - u[b][1]).powi(2)
                + (u[a][2] - u[b][2]).powi(2))
            .sqrt()
        };
        // Across the antimeridian, 179 and -179 are neighbours.
        assert!(g.dist(1, 2) < g.dist(0, 1));
        for a in 0..4 {
            for b in 0..4 {
                for c in 0..4 {
                    if g.dist(a, b) < g.dist(a, c) - 1.0 {
                        assert!(chord(a, b) < chord(a, c));
                    }
                }
            }
        }
    }

    #[test]
    fn matrix_shape_errors_name_the_row() {
        let err = Matrix::from_rows(vec![vec![0.0, 1.0], vec![1.0]]).unwrap_err();
        assert_eq!(err[0].path.pointer(), "/distance/matrix/1");
        let err = Matrix::from_rows(vec![vec![0.0, -1.0], vec![1.0, 0.0]]).unwrap_err();
        assert_eq!(err[0].path.pointer(), "/distance/matrix/0/1");
    }

    #[test]
    fn matrix_size_must_match_the_nodes() {
        let m = Matrix::from_rows(vec![vec![0.0, 1.0], vec![2.0, 0.0]]).unwrap();
        assert!(!m.is_symmetric());
        let d = Distance::Matrix(Arc::new(m));
        assert!(d.validate(2).is_ok());
        assert_eq!(
            d.validate(3).unwrap_err()[0].path.pointer(),
            "/distance/matrix"
        );
    }
}
