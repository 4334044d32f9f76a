//! The first plan: the paper's nearest-depot partition, or a giant tour (greedy edge, then
//! 2-opt, Or-opt and 3-opt) cut exactly into trips: from the one depot when every agent shares
//! it (`giant`), else among the agents in the order their depots sit along it (`depots`). On
//! large problems with separate depots the partition is first rebalanced (`balance`).

pub mod balance;
pub mod depots;
pub mod giant;
mod greedy_edge;
mod line;
pub mod partition;
mod split;
pub mod warm;
