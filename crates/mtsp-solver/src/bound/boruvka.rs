//! Borůvka's algorithm over a k-d tree: the exact minimum spanning forest of points whose
//! straight-line order is the metric's order, with the first `depots` points merged into one
//! node from the start.
//!
//! Each round finds, for every component, its lightest edge to a point outside it, and adds all
//! of them; the number of components at least halves, so there are O(log n) rounds. Edges are
//! ordered strictly by (squared length, lower endpoint, higher endpoint), which makes the tree
//! unique and Borůvka's simultaneous additions safe when lengths tie. A spanning tree depends
//! only on the order of its edge weights, so the tree found by chord length on the sphere is
//! also the tree by great-circle length.
//!
//! A query asks for the nearest point of another component and skips every k-d subtree whose
//! points all share the asker's component. Two facts save most queries: a point's nearest
//! foreign point, once found, stays its nearest while it stays foreign (components only grow),
//! and its distance stays a lower bound afterwards, so a point that cannot beat its component's
//! best so far is not asked at all.

use rayon::prelude::*;

/// Points per k-d tree leaf.
const LEAF: usize = 8;

/// No component: a subtree whose points belong to more than one.
const MIXED: u32 = u32::MAX;

/// An edge's place in the strict order: squared length, then its endpoints, lower first.
type Key = (f64, u32, u32);

/// A point's nearest foreign point when last asked, with the edge's key.
type Nearest = Option<(Key, u32)>;

/// One point in a round: its component, its index, its cached nearest foreign point.
type Member = (u32, u32, Nearest);

fn key(d2: f64, a: u32, b: u32) -> Key {
    (d2, a.min(b), a.max(b))
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|d| (a[d] - b[d]) * (a[d] - b[d])).sum()
}

struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// The node's points: `order[start..end]`.
    start: usize,
    end: usize,
    /// The children's indices, for an inner node.
    children: Option<(usize, usize)>,
}

impl Node {
    /// The squared distance from `p` to the node's bounding box.
    fn box_dist2(&self, p: &[f64; 3]) -> f64 {
        (0..3)
            .map(|d| {
                let gap = (self.lo[d] - p[d]).max(p[d] - self.hi[d]).max(0.0);
                gap * gap
            })
            .sum()
    }
}

struct Tree<'a> {
    points: &'a [[f64; 3]],
    order: Vec<u32>,
    /// Parents come before their children.
    nodes: Vec<Node>,
    /// Each node's component if all its points share one, else `MIXED`; refreshed every round.
    same: Vec<u32>,
}

impl<'a> Tree<'a> {
    fn new(points: &'a [[f64; 3]]) -> Tree<'a> {
        let mut tree = Tree {
            points,
            order: (0..points.len() as u32).collect(),
            nodes: Vec::new(),
            same: Vec::new(),
        };
        tree.build(0, points.len());
        tree
    }

    fn build(&mut self, start: usize, end: usize) -> usize {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &i in &self.order[start..end] {
            let p = &self.points[i as usize];
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        let id = self.nodes.len();
        self.nodes.push(Node {
            lo,
            hi,
            start,
            end,
            children: None,
        });
        if end - start > LEAF {
            let axis = (0..3)
                .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
                .unwrap_or(0);
            let mid = (start + end) / 2;
            let points = self.points;
            self.order[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
                points[a as usize][axis].total_cmp(&points[b as usize][axis])
            });
            let left = self.build(start, mid);
            let right = self.build(mid, end);
            self.nodes[id].children = Some((left, right));
        }
        id
    }

    fn refresh(&mut self, comp: &[u32]) {
        self.same = vec![MIXED; self.nodes.len()];
        for id in (0..self.nodes.len()).rev() {
            let node = &self.nodes[id];
            self.same[id] = match node.children {
                Some((l, r)) if self.same[l] == self.same[r] => self.same[l],
                Some(_) => MIXED,
                None => {
                    let c = comp[self.order[node.start] as usize];
                    let all = self.order[node.start..node.end]
                        .iter()
                        .all(|&i| comp[i as usize] == c);
                    if all {
                        c
                    } else {
                        MIXED
                    }
                }
            };
        }
    }

    /// Lowers `best` to the lightest edge from point `q` to a point outside component `c`, if
    /// one is lighter than `best` already is.
    fn nearest_foreign(&self, id: usize, q: u32, c: u32, comp: &[u32], best: &mut (Key, u32)) {
        let node = &self.nodes[id];
        let p = &self.points[q as usize];
        if self.same[id] == c || node.box_dist2(p) > best.0 .0 {
            return;
        }
        match node.children {
            None => {
                for &j in &self.order[node.start..node.end] {
                    if comp[j as usize] != c {
                        let k = key(dist2(p, &self.points[j as usize]), q, j);
                        if k < best.0 {
                            *best = (k, j);
                        }
                    }
                }
            }
            Some((l, r)) => {
                let (near, far) = if self.nodes[l].box_dist2(p) <= self.nodes[r].box_dist2(p) {
                    (l, r)
                } else {
                    (r, l)
                };
                self.nearest_foreign(near, q, c, comp, best);
                self.nearest_foreign(far, q, c, comp, best);
            }
        }
    }
}

pub(super) struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    pub(super) fn new(n: usize) -> UnionFind {
        UnionFind {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    pub(super) fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    /// Joins the sets of `a` and `b`; false if they were one already.
    pub(super) fn union(&mut self, a: u32, b: u32) -> bool {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return false;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
        true
    }
}

/// The edges of the minimum spanning tree over `points` with `points[..depots]` merged into one
/// node: one edge per other point, as pairs of point indices.
pub(super) fn forest(points: &[[f64; 3]], depots: usize) -> Vec<(u32, u32)> {
    let n = points.len();
    let mut sets = UnionFind::new(n);
    for a in 1..depots {
        sets.union(0, a as u32);
    }
    let mut tree = Tree::new(points);
    // Each point's nearest foreign point when last asked: still its nearest while foreign, and
    // a lower bound on it afterwards.
    let mut cache: Vec<Nearest> = vec![None; n];
    let mut edges = Vec::with_capacity(n.saturating_sub(depots.max(1)));
    loop {
        let comp: Vec<u32> = (0..n as u32).map(|i| sets.find(i)).collect();
        let mut members: Vec<Member> = (0..n).map(|i| (comp[i], i as u32, cache[i])).collect();
        members.sort_unstable_by_key(|m| (m.0, m.1));
        if members.first().map(|m| m.0) == members.last().map(|m| m.0) {
            break;
        }
        tree.refresh(&comp);
        let picks: Vec<(Key, u32, u32)> = members
            .par_chunk_by_mut(|a, b| a.0 == b.0)
            .filter_map(|group| lightest_edge_out(&tree, &comp, group))
            .collect();
        for &(_, i, cached) in &members {
            cache[i as usize] = cached;
        }
        let mut picks = picks;
        picks.sort_unstable_by(|a, b| a.0.partial_cmp(&b.0).expect("finite lengths"));
        for (_, i, j) in picks {
            if sets.union(i, j) {
                edges.push((i, j));
            }
        }
    }
    edges
}

/// The lightest edge leaving one component, whose members (component, point, cache) `group`
/// holds; the members' caches are brought up to date where a query was needed.
fn lightest_edge_out(tree: &Tree, comp: &[u32], group: &mut [Member]) -> Option<(Key, u32, u32)> {
    let c = group[0].0;
    let mut best: Option<(Key, u32, u32)> = None;
    let beats = |k: Key, best: &Option<(Key, u32, u32)>| best.is_none_or(|b| k < b.0);
    // Cached neighbours still foreign first: free, and they make the bound tight early.
    for &(_, i, cached) in group.iter() {
        if let Some((k, j)) = cached {
            if comp[j as usize] != c && beats(k, &best) {
                best = Some((k, i, j));
            }
        }
    }
    for (_, i, cached) in group.iter_mut() {
        if let Some((k, j)) = *cached {
            if comp[j as usize] != c || !beats(k, &best) {
                continue;
            }
        }
        let mut found = (
            best.map_or((f64::INFINITY, u32::MAX, u32::MAX), |b| b.0),
            u32::MAX,
        );
        tree.nearest_foreign(0, *i, c, comp, &mut found);
        if found.1 != u32::MAX {
            *cached = Some(found);
            best = Some((found.0, *i, found.1));
        }
    }
    best
}

/// A point's lightest foreign edge: (weight, lower end, higher end), the root numbered `n`.
type Edge = (f64, u32, u32);

/// A penalized query: from `p`, whose own penalty is `own`, to the points outside component
/// `c` of `comp` (any point when `foreign` is `None`), an edge to point `j` weighing `weight(j)`.
struct Query<'q, W> {
    p: &'q [f64; 3],
    own: f64,
    foreign: Option<(u32, &'q [u32])>,
    weight: &'q W,
}

impl Tree<'_> {
    /// Each node's least penalty among its points: with the box, a bound on its edges' weights.
    fn least_penalties(&self, pen: &[f64]) -> Vec<f64> {
        let mut least = vec![f64::INFINITY; self.nodes.len()];
        for id in (0..self.nodes.len()).rev() {
            let node = &self.nodes[id];
            least[id] = match node.children {
                Some((l, r)) => least[l].min(least[r]),
                None => self.order[node.start..node.end]
                    .iter()
                    .map(|&i| pen[i as usize])
                    .fold(f64::INFINITY, f64::min),
            };
        }
        least
    }
}

/// A k-d tree over points with penalties, for the penalized spanning tree and the penalized
/// nearest point.
///
/// The weight of edge {a, b} between points is `d(a, b) + pen[a] + pen[b]`, and with a root
/// each point's edge to it weighs `root[a] + pen[a]`.
pub(super) struct Penalized<'a> {
    tree: Tree<'a>,
    least: Vec<f64>,
    pen: Vec<f64>,
    /// Each point's edge to the root node, when the tree has one (the forest bound's merged
    /// depots); a region's tree has none.
    root: Option<&'a [f64]>,
    /// No two points are nearer by the metric than this times their straight-line distance:
    /// what lets a k-d box bound the weights of the edges into it.
    per_chord: f64,
}

impl<'a> Penalized<'a> {
    pub(super) fn new(
        points: &'a [[f64; 3]],
        root: Option<&'a [f64]>,
        per_chord: f64,
    ) -> Penalized<'a> {
        let tree = Tree::new(points);
        let pen = vec![0.0; points.len()];
        let least = tree.least_penalties(&pen);
        Penalized {
            tree,
            least,
            pen,
            root,
            per_chord,
        }
    }

    pub(super) fn set(&mut self, pen: &[f64]) {
        self.pen.copy_from_slice(pen);
        self.least = self.tree.least_penalties(pen);
    }

    /// Lowers `best` to the lightest penalized edge of `q` into k-d node `id`'s points.
    fn lightest<W: Fn(u32) -> Edge>(&self, id: usize, q: &Query<W>, best: &mut Edge) {
        let tree = &self.tree;
        if q.foreign.is_some_and(|(c, _)| tree.same[id] == c) {
            return;
        }
        let floor = |id: usize| {
            self.per_chord * tree.nodes[id].box_dist2(q.p).sqrt() * (1.0 - 1e-9)
                + q.own
                + self.least[id]
        };
        // A margin for the rounding of the sums the floor adds.
        let beaten = |f: f64, b: f64| f - 1e-9 * (f.abs() + b.abs()) > b;
        if beaten(floor(id), best.0) {
            return;
        }
        match tree.nodes[id].children {
            None => {
                let node = &tree.nodes[id];
                for &j in &tree.order[node.start..node.end] {
                    if q.foreign.is_none_or(|(c, comp)| comp[j as usize] != c) {
                        let e = (q.weight)(j);
                        if e < *best {
                            *best = e;
                        }
                    }
                }
            }
            Some((l, r)) => {
                let (near, far) = if floor(l) <= floor(r) { (l, r) } else { (r, l) };
                self.lightest(near, q, best);
                self.lightest(far, q, best);
            }
        }
    }

    /// The penalized weights of the minimum spanning tree's edges over the points (and the root
    /// node, if there is one), exactly, in the order Borůvka's rounds join them (as `forest`);
    /// `dist(a, b)` is the metric between points.
    pub(super) fn tree_edges(&mut self, dist: &(impl Fn(u32, u32) -> f64 + Sync)) -> Vec<f64> {
        let points = self.tree.points;
        let n = points.len();
        // The root, if any, is node n.
        let nodes = n + usize::from(self.root.is_some());
        let root = n as u32;
        let (pen, root_d) = (&self.pen, self.root);
        // Canonical weights: the same sum in the same order from either end.
        let task_edge = |a: u32, b: u32| -> Edge {
            let (lo, hi) = (a.min(b), a.max(b));
            (dist(lo, hi) + (pen[lo as usize] + pen[hi as usize]), lo, hi)
        };
        let root_edge =
            |a: u32| -> Option<Edge> { root_d.map(|r| (r[a as usize] + pen[a as usize], a, root)) };
        let mut sets = UnionFind::new(nodes);
        let mut weights = Vec::with_capacity(nodes.saturating_sub(1));
        loop {
            let comp: Vec<u32> = (0..nodes as u32).map(|i| sets.find(i)).collect();
            if comp.iter().all(|&c| c == comp[0]) {
                break;
            }
            self.tree.refresh(&comp[..n]);
            let rc = comp.get(n).copied();
            let this = &*self;
            let picks: Vec<Edge> = (0..n as u32)
                .into_par_iter()
                .map(|i| {
                    let c = comp[i as usize];
                    let mut best = root_edge(i).filter(|_| Some(c) != rc).unwrap_or((
                        f64::INFINITY,
                        u32::MAX,
                        u32::MAX,
                    ));
                    let query = Query {
                        p: &points[i as usize],
                        own: pen[i as usize],
                        foreign: Some((c, &comp[..n])),
                        weight: &|j| task_edge(i, j),
                    };
                    this.lightest(0, &query, &mut best);
                    best
                })
                .collect();
            // Each component's lightest edge out; the root's own edges count for its component.
            let mut lightest: std::collections::HashMap<u32, Edge> = Default::default();
            let mut offer = |c: u32, e: Edge| {
                let slot = lightest.entry(c).or_insert(e);
                if e < *slot {
                    *slot = e;
                }
            };
            for (i, &e) in picks.iter().enumerate() {
                if e.1 != u32::MAX {
                    offer(comp[i], e);
                }
                if let (Some(rc), Some(e)) = (rc, root_edge(i as u32)) {
                    if comp[i] != rc {
                        offer(rc, e);
                    }
                }
            }
            let mut edges: Vec<Edge> = lightest.into_values().collect();
            edges.sort_unstable_by(|a, b| a.partial_cmp(b).expect("finite weights"));
            for (w, a, b) in edges {
                if sets.union(a, b) {
                    weights.push(w);
                }
            }
        }
        weights
    }

    /// The least of `dist(j) + pen[j]` over the points `j`, `dist(j)` being the metric from a
    /// place at `p`, and the point that attains it.
    pub(super) fn nearest(&self, p: &[f64; 3], dist: &impl Fn(u32) -> f64) -> (f64, u32) {
        let pen = &self.pen;
        let mut best = (f64::INFINITY, u32::MAX, u32::MAX);
        let query = Query {
            p,
            own: 0.0,
            foreign: None,
            weight: &|j| (dist(j) + pen[j as usize], j, j),
        };
        self.lightest(0, &query, &mut best);
        (best.0, best.1)
    }
}
