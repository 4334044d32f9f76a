//! What a caller may ask of a solve: the algorithm, M, the seed and the budgets.

use std::time::Duration;

/// Which search to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// Algorithm 1 of the paper, as written: the baseline.
    Paper,
    /// The same search engineered to scale (the default).
    #[default]
    Fast,
}

impl Algorithm {
    pub fn as_str(self) -> &'static str {
        match self {
            Algorithm::Paper => "paper",
            Algorithm::Fast => "fast",
        }
    }
}

/// What a fleet plan may do with a task no agent can fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum UnassignedPolicy {
    /// A task no agent can serve even alone is refused before solving (the default).
    #[default]
    Forbid,
    /// Serve the most tasks possible; the solution lists the rest with reasons.
    Allow,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    pub algorithm: Algorithm,
    /// M: how many nearest depots each task may migrate to.
    pub neighbors: usize,
    pub seed: u64,
    /// With `fast`, the improvement phase runs until this limit (or a stall); without a limit
    /// or an iteration budget it does not run.
    pub time_limit: Option<Duration>,
    /// A cut-off imposed by the host (a server's cap) rather than a budget granted by the
    /// caller: the search stops there, but the improvement phase does not start because of it.
    pub stop_after: Option<Duration>,
    pub max_passes: Option<u32>,
    /// An iteration budget for the improvement phase: with it and no time limit, the result is
    /// deterministic for a given seed and thread count.
    pub iterations: Option<u64>,
    /// Improvement workers; default: the cores rayon sees.
    pub threads: Option<usize>,
    pub unassigned: UnassignedPolicy,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            algorithm: Algorithm::Fast,
            neighbors: 5,
            seed: 1,
            time_limit: None,
            stop_after: None,
            max_passes: None,
            iterations: None,
            threads: None,
            unassigned: UnassignedPolicy::Forbid,
        }
    }
}
