//! Decode and solve small problems: whatever the JSON asks for (algorithm, seed, neighbours,
//! distances, budgets), the solve returns a plan that the independent checker accepts; in
//! evaluate mode, measuring the given plan does not panic either.
#![no_main]

use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use mtsp::wire::{decode, Caps, Decoded, SolutionDto};
use mtsp_solver::{check, solve, Distance, Silent, StopSignal};

/// Small enough for hundreds of solves a second, large enough for every phase to run.
const MAX_AGENTS: usize = 6;
const MAX_TASKS: usize = 40;
/// Obstacle geometry grows fast with the vertex count; a few polygons find its edge cases.
const MAX_POLYGON_VERTICES: usize = 40;

fuzz_target!(|data: &[u8]| {
    let caps = Caps {
        max_agents: MAX_AGENTS,
        max_tasks: MAX_TASKS,
        ..Caps::default()
    };
    let Ok(Decoded {
        problem,
        mut options,
        plan,
    }) = decode(data, &caps)
    else {
        return;
    };
    if let Distance::Obstacles(o) = problem.distance() {
        let vertices: usize = o.polygons().iter().map(|p| p.vertices.len()).sum();
        if vertices > MAX_POLYGON_VERTICES {
            return;
        }
    }
    if let Some(plan) = plan {
        let _ = SolutionDto::evaluated(&problem, &plan);
        return;
    }
    // Budgets as asked, but capped: a fuzz run must take milliseconds. One thread keeps a run
    // reproducible from its input (a time limit aside).
    options.time_limit = options.time_limit.map(|t| t.min(Duration::from_millis(20)));
    options.iterations = options.iterations.map(|i| i.min(300));
    options.max_passes = Some(options.max_passes.unwrap_or(50).min(50));
    options.threads = Some(1);
    let solution = solve(&problem, &options, &mut Silent, &StopSignal::new());
    let errors = check(&problem, &solution);
    assert!(
        errors.is_empty(),
        "the checker refused the plan: {errors:?}"
    );
});
