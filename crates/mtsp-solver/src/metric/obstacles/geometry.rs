//! Exact-predicate geometry on f64: orientation, strict containment, and whether a segment
//! keeps out of every polygon's interior.
//!
//! Free space is the plane minus the polygons' open interiors, so boundaries are free: a point on
//! an edge is allowed, and a segment may run along an edge or touch a vertex. A point counts as
//! on an edge only if the orientation test gives exactly zero in f64 (axis-parallel edges,
//! vertices, points a caller computed the same way).

/// A polygon with its bounding box, for the cheap rejection that most segment tests end at.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    pub vertices: Vec<[f64; 2]>,
    /// `[min x, min y, max x, max y]`.
    pub bbox: [f64; 4],
    /// +1 for counter-clockwise vertex order, -1 for clockwise.
    pub orientation: f64,
}

impl Polygon {
    /// Builds a polygon from at least three vertices with non-zero area (checked by the caller).
    pub fn new(vertices: Vec<[f64; 2]>) -> Polygon {
        let mut bbox = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for v in &vertices {
            bbox = [
                bbox[0].min(v[0]),
                bbox[1].min(v[1]),
                bbox[2].max(v[0]),
                bbox[3].max(v[1]),
            ];
        }
        let orientation = signed_area(&vertices).signum();
        Polygon {
            vertices,
            bbox,
            orientation,
        }
    }

    /// The edges as (start, end) pairs, the last closing the ring.
    pub fn edges(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// Whether `p` lies in the open interior (a point on the boundary does not).
    pub fn strictly_contains(&self, p: [f64; 2]) -> bool {
        if p[0] <= self.bbox[0]
            || p[0] >= self.bbox[2]
            || p[1] <= self.bbox[1]
            || p[1] >= self.bbox[3]
        {
            return false;
        }
        let mut inside = false;
        for (a, b) in self.edges() {
            if on_segment(a, b, p) {
                return false;
            }
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Whether vertex `i` is convex: the only vertices a shortest path can bend around.
    pub fn is_convex(&self, i: usize) -> bool {
        let n = self.vertices.len();
        let prev = self.vertices[(i + n - 1) % n];
        let next = self.vertices[(i + 1) % n];
        orient(prev, self.vertices[i], next) * self.orientation > 0.0
    }

    /// Whether the segment `p`–`q` passes through the open interior.
    ///
    /// Without a proper crossing, the segment meets the boundary only at its ends and at
    /// vertices lying on it; between two consecutive such points it is wholly inside or wholly
    /// outside (or along an edge), so one midpoint per piece decides.
    fn blocks(&self, p: [f64; 2], q: [f64; 2]) -> bool {
        let sb = [
            p[0].min(q[0]),
            p[1].min(q[1]),
            p[0].max(q[0]),
            p[1].max(q[1]),
        ];
        if sb[2] < self.bbox[0]
            || sb[0] > self.bbox[2]
            || sb[3] < self.bbox[1]
            || sb[1] > self.bbox[3]
        {
            return false;
        }
        let mut cuts = vec![0.0, 1.0];
        // The parameter ranges of edges the segment runs along: pieces there are boundary,
        // though a computed midpoint may fall a rounding error inside.
        let mut along: Vec<(f64, f64)> = Vec::new();
        let d = [q[0] - p[0], q[1] - p[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        let param = |a: [f64; 2]| ((a[0] - p[0]) * d[0] + (a[1] - p[1]) * d[1]) / len2;
        for (a, b) in self.edges() {
            let (o1, o2) = (orient(p, q, a), orient(p, q, b));
            if o1 * o2 < 0.0 && orient(a, b, p) * orient(a, b, q) < 0.0 {
                return true;
            }
            if o1 == 0.0 && len2 > 0.0 {
                let t = param(a);
                if t > 0.0 && t < 1.0 {
                    cuts.push(t);
                }
                if o2 == 0.0 {
                    let (ta, tb) = (t, param(b));
                    along.push((ta.min(tb), ta.max(tb)));
                }
            }
        }
        cuts.sort_by(f64::total_cmp);
        cuts.windows(2).any(|w| {
            let t = (w[0] + w[1]) / 2.0;
            w[1] > w[0]
                && !along.iter().any(|&(lo, hi)| lo <= t && t <= hi)
                && self.strictly_contains([p[0] + t * d[0], p[1] + t * d[1]])
        })
    }
}

/// Twice the signed area: positive for counter-clockwise order.
pub fn signed_area(vertices: &[[f64; 2]]) -> f64 {
    let n = vertices.len();
    (0..n)
        .map(|i| {
            let (a, b) = (vertices[i], vertices[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum()
}

/// The orientation of `c` relative to the line `a`→`b`: positive to the left, zero on it.
#[inline]
pub fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether `p` lies on the closed segment `a`–`b`.
pub fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    orient(a, b, p) == 0.0
        && p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// Whether the open segments `a`–`b` and `c`–`d` cross at a single interior point of both.
pub fn properly_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    orient(a, b, c) * orient(a, b, d) < 0.0 && orient(c, d, a) * orient(c, d, b) < 0.0
}

/// Whether the segment `p`–`q` stays in free space.
pub fn visible(polygons: &[Polygon], p: [f64; 2], q: [f64; 2]) -> bool {
    !polygons.iter().any(|poly| poly.blocks(p, q))
}

/// The index of a polygon whose open interior holds `p`, if any.
pub fn containing(polygons: &[Polygon], p: [f64; 2]) -> Option<usize> {
    polygons.iter().position(|poly| poly.strictly_contains(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Polygon {
        Polygon::new(vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]])
    }

    #[test]
    fn containment_is_strict() {
        let sq = square(0.0, 0.0, 2.0);
        assert!(sq.strictly_contains([1.0, 1.0]));
        assert!(!sq.strictly_contains([0.0, 1.0]), "an edge point is free");
        assert!(!sq.strictly_contains([2.0, 2.0]), "a vertex is free");
        assert!(!sq.strictly_contains([3.0, 1.0]));
        let cw = Polygon::new(sq.vertices.iter().rev().copied().collect());
        assert!(cw.strictly_contains([1.0, 1.0]));
        assert!((0..4).all(|i| sq.is_convex(i) && cw.is_convex(i)));
    }

    #[test]
    fn segments_may_touch_but_not_enter() {
        let polys = [square(0.0, 0.0, 2.0)];
        assert!(
            !visible(&polys, [-1.0, 1.0], [3.0, 1.0]),
            "straight through"
        );
        assert!(visible(&polys, [-1.0, 0.0], [3.0, 0.0]), "along an edge");
        assert!(!visible(&polys, [-1.0, -1.0], [1.0, 3.0]));
        assert!(
            visible(&polys, [-1.0, 1.0], [1.0, 3.0]),
            "touching a corner"
        );
        assert!(
            !visible(&polys, [0.0, 0.0], [2.0, 2.0]),
            "a diagonal between own vertices"
        );
        assert!(visible(&polys, [0.0, 0.0], [2.0, 0.0]), "an edge itself");
        assert!(
            visible(&polys, [0.0, 1.0], [-5.0, 7.0]),
            "leaving from the boundary"
        );
        assert!(
            !visible(&polys, [0.0, 1.0], [5.0, 1.5]),
            "entering from the boundary"
        );
    }

    #[test]
    fn slanted_edges_are_free_to_run_along() {
        // Coordinates whose edge midpoints are not exactly on the edge in f64.
        let poly = Polygon::new(vec![
            [373.3601140667427, 729.1554891908072],
            [404.147874556294, 741.6155448620833],
            [351.9614353293617, 867.5664493702465],
            [298.8438147078882, 770.9097828242711],
        ]);
        let polys = [poly.clone()];
        for (a, b) in poly.edges() {
            assert!(visible(&polys, a, b), "{a:?} → {b:?}");
            assert!(visible(&polys, b, a), "{b:?} → {a:?}");
        }
        assert!(!visible(&polys, poly.vertices[0], poly.vertices[2]));
    }

    #[test]
    fn a_concave_polygon_blocks_the_chord_through_its_notch_only_inside() {
        // A U shape: the chord across the notch's mouth lies in free space.
        let u = Polygon::new(vec![
            [0.0, 0.0],
            [3.0, 0.0],
            [3.0, 3.0],
            [2.0, 3.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [0.0, 3.0],
        ]);
        let polys = [u.clone()];
        assert!(visible(&polys, [1.0, 3.0], [2.0, 3.0]));
        assert!(
            visible(&polys, [0.0, 3.0], [3.0, 3.0]),
            "along the arms and over the notch"
        );
        assert!(
            !visible(&polys, [0.5, 2.0], [2.5, 2.0]),
            "through both arms"
        );
        assert!(!u.is_convex(4) && !u.is_convex(5));
        assert!(u.is_convex(0));
    }
}
