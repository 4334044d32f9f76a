//! The pass loops that move tasks between agents.
//!
//! `paper` is Algorithm 1 as written; `fast` is the same search with delta evaluation and
//! candidate lists. Both work on a `Plan` whose stored route costs are always the exact lengths
//! of the stored tours.

pub mod exchange;
pub mod fast;
pub mod paper;

use crate::plan::Plan;
use crate::progress::control::RunControl;
use crate::progress::{Phase, StopReason};

/// How a pass ended: the loop goes on, or it ends because the search converged or was stopped.
pub enum PassEnd {
    Continue,
    Converged,
    Stopped(StopReason),
}

/// Ends pass number `pass` (counted from 1) that accepted `moved` moves: reports it and says
/// whether the pass loop ends, and why.
pub fn close_pass(watch: &mut RunControl, plan: &mut Plan, pass: u32, moved: u64) -> PassEnd {
    watch.moves += moved;
    plan.loads.resum();
    if let Some(reason) = watch.milestone_plan(Phase::Search, pass, &plan.loads, &plan.tours) {
        return PassEnd::Stopped(reason);
    }
    if moved == 0 {
        PassEnd::Converged
    } else {
        PassEnd::Continue
    }
}
