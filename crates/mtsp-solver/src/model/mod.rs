//! The input and the answer: a validated `Problem` and the `Solution` the solver returns.

pub mod fleet;
pub mod problem;
pub mod solution;
