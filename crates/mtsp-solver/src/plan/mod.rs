//! The state every search mutates: each agent's tour, its exact cost, and where each task sits.
//! `search/`, `improve/` and the pipeline all work on a `Plan`.

pub mod objective;

use objective::RouteCosts;

/// Every agent's tour, its exact cost, and where each task sits.
pub struct Plan {
    pub tours: Vec<Vec<u32>>,
    pub loads: RouteCosts,
    /// The route serving each node (tasks only; depot entries are unused).
    pub route_of: Vec<u32>,
    /// The index of each task node within its tour.
    pub pos: Vec<u32>,
}

impl Plan {
    pub fn new(tours: Vec<Vec<u32>>, costs: Vec<f64>, nodes: usize) -> Plan {
        let mut plan = Plan {
            loads: RouteCosts::new(costs),
            route_of: vec![u32::MAX; nodes],
            pos: vec![u32::MAX; nodes],
            tours,
        };
        for r in 0..plan.tours.len() {
            plan.reindex(r);
        }
        plan
    }

    /// `tours` as a plan, each route measured under `m`: how tests build one.
    #[cfg(test)]
    pub(crate) fn measured(
        m: &impl crate::metric::Metric,
        tours: Vec<Vec<u32>>,
        nodes: usize,
    ) -> Plan {
        let costs = tours
            .iter()
            .enumerate()
            .map(|(g, t)| crate::tour::tour_cost(m, g, t))
            .collect();
        Plan::new(tours, costs, nodes)
    }

    /// Refreshes `route_of` and `pos` for the tasks of tour `r`.
    pub fn reindex(&mut self, r: usize) {
        self.reindex_from(r, 0);
    }

    /// Refreshes `route_of` and `pos` for the tasks of tour `r` from position `from` on: after
    /// an insertion or a removal there, the tasks before it are where they were, and a long
    /// route's full refresh on every insertion was a tenth of a 6 s run on rl5915 with 3 routes.
    pub fn reindex_from(&mut self, r: usize, from: usize) {
        for (i, &t) in self.tours[r][from..].iter().enumerate() {
            self.route_of[t as usize] = r as u32;
            self.pos[t as usize] = (from + i) as u32;
        }
    }

    /// Replaces tours `a` and `b` and their costs.
    pub fn replace(
        &mut self,
        a: usize,
        tour_a: &mut Vec<u32>,
        cost_a: f64,
        b: usize,
        tour_b: &mut Vec<u32>,
        cost_b: f64,
    ) {
        std::mem::swap(&mut self.tours[a], tour_a);
        std::mem::swap(&mut self.tours[b], tour_b);
        self.loads.set(a, cost_a);
        self.loads.set(b, cost_b);
        self.reindex(a);
        self.reindex(b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reindexing_from_a_changed_position_matches_a_full_reindex() {
        // Two agents (nodes 0, 1), tasks 2..=9; an insertion and a removal in route 0, a
        // removal in route 1, each reindexed from where it happened.
        let mut plan = Plan::new(vec![vec![2, 3, 4, 5], vec![6, 7, 8]], vec![0.0, 0.0], 10);
        plan.tours[0].insert(2, 9);
        plan.reindex_from(0, 2);
        assert_eq!((plan.pos[9], plan.pos[4], plan.pos[5]), (2, 3, 4));
        for t in plan.tours[0].drain(1..3) {
            plan.route_of[t as usize] = u32::MAX;
        }
        plan.reindex_from(0, 1);
        plan.route_of[plan.tours[1].remove(1) as usize] = u32::MAX;
        plan.reindex_from(1, 1);
        let fresh = Plan::new(plan.tours.clone(), vec![0.0, 0.0], 10);
        assert_eq!(plan.route_of, fresh.route_of);
        for t in [2, 4, 5, 6, 8] {
            assert_eq!(plan.pos[t], fresh.pos[t], "task {t}");
        }
        assert_eq!((plan.pos[4], plan.pos[8]), (1, 1));
    }
}
