//! The first plan: the paper's nearest-depot partition, or, when every agent shares one depot,
//! a giant tour (greedy edge, then 2-opt, Or-opt and 3-opt) cut exactly into trips.

pub mod giant;
mod greedy_edge;
pub mod partition;
mod split;
pub mod warm;
