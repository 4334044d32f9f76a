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

    /// Refreshes `route_of` and `pos` for the tasks of tour `r`.
    pub fn reindex(&mut self, r: usize) {
        for (i, &t) in self.tours[r].iter().enumerate() {
            self.route_of[t as usize] = r as u32;
            self.pos[t as usize] = i as u32;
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
