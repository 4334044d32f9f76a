//! Re-optimising every tour of a plan at once, in parallel.
//!
//! The result does not depend on the thread count: each tour is optimised on its own.

use rayon::prelude::*;

use crate::metric::neighbors::Candidates;
use crate::metric::Metric;
use crate::tour::local::{Seeds, TourOpt};
use crate::tour::three_opt::ThreeOpt;
use crate::tour::EXACT_MAX;

/// How hard to work on each tour.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Depth {
    /// 2-opt and Or-opt: what the searches keep every route at.
    Quick,
    /// Then sequential 3-opt, where the metric is symmetric: for plans worth keeping.
    Deep,
}

/// Optimises every tour in `tours` and returns their exact costs.
pub fn optimize_all(
    m: &impl Metric,
    cands: &Candidates,
    tours: &mut [Vec<u32>],
    nodes: usize,
    depth: Depth,
) -> Vec<f64> {
    let agents: Vec<usize> = (0..tours.len()).collect();
    optimize_routes(m, cands, tours, &agents, nodes, depth)
}

/// Optimises `tours[i]`, the tour of agent `agents[i]`, for every `i`, and returns their exact
/// costs: for re-polishing only the routes a search changed.
pub fn optimize_routes(
    m: &impl Metric,
    cands: &Candidates,
    tours: &mut [Vec<u32>],
    agents: &[usize],
    nodes: usize,
    depth: Depth,
) -> Vec<f64> {
    let deep = depth == Depth::Deep && m.symmetric();
    tours
        .par_iter_mut()
        .zip(agents)
        .map_init(
            || (TourOpt::new(nodes), deep.then(|| ThreeOpt::new(nodes))),
            |(quick, three), (tour, &g)| {
                let cost = quick.optimize(m, cands, g, tour, Seeds::All);
                match three {
                    // A tour short enough to have been solved exactly is optimal to within
                    // rounding, far below the gain (`noise`) a 3-opt move must show: 3-opt
                    // would return it unchanged, at the same cost, after a sweep that took
                    // most of a polish of a thousand short routes.
                    Some(three) if tour.len() > EXACT_MAX => three.optimize(m, cands, g, tour),
                    _ => cost,
                }
            },
        )
        .collect()
}
