//! Inputs the `solve` fuzz target (fuzz/) found crashing the solver, kept as regressions: each
//! solves, and the checker accepts the plan.

use mtsp_solver::{check, solve, Algorithm, Distance, Options, Problem, Silent, StopSignal};

/// fuzz/artifacts/solve/crash-39ced5ac…: one agent, Euclidean, one task ~1e16 away. The costs
/// are finite, but rounding at that magnitude breaks the triangle inequality, and the split's
/// "one trip always fits its own length" `expect` fired (construct/split.rs:79).
#[test]
fn a_task_far_beyond_the_others_breaks_no_assumption_of_the_split() {
    let depot = [72.6286207089909, 6.9817854708168365];
    let locations = [
        [87.84922015580432, 76.15171058359242],
        [18.941110891531054, 86.32112424965544],
        [7.358683815913913, 48.05538730917975],
        [62.43362165745053, 9372286126287812.0],
        [17.708923805219733, 9.452438502629013],
        [73.02538444545928, 42.05095017636521],
        [47.91031313701923, 1.5226722232134282],
        [50.8767774419383, 69.08649901525757],
        [75.54340822272636, 1.5810131804616656],
        [64.02601154763856, 22.144773050700184],
    ];
    let problem = Problem::at_points(&[depot], &locations, Distance::Euclidean).unwrap();
    for algorithm in [Algorithm::Paper, Algorithm::Fast] {
        let options = Options {
            algorithm,
            threads: Some(1),
            ..Options::default()
        };
        let s = solve(&problem, &options, &mut Silent, &StopSignal::new());
        let faults = check(&problem, &s);
        assert!(faults.is_empty(), "{algorithm:?}: {faults:?}");
        assert_eq!(s.routes[0].tasks.len(), 10, "{algorithm:?}");
    }
}
