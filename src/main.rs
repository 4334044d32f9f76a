use std::process::ExitCode;

use clap::{Parser, Subcommand};

use mtsp::bench::{bench_command, BenchArgs};
use mtsp::cli::{gen_command, solve_command, GenArgs, SolveArgs};

/// Min-max multi-depot multiple TSP: solve, generate and benchmark problems.
#[derive(Parser)]
#[command(name = "mtsp", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a problem file and print the solution JSON.
    Solve(SolveArgs),
    /// Write a seeded random problem in the JSON form.
    Gen(GenArgs),
    /// Rerun a benchmark table of BENCHMARKS.md.
    Bench(BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve(args) => solve_command(args),
        Command::Gen(args) => gen_command(args),
        Command::Bench(args) => bench_command(args).map_err(mtsp::cli::CliError::Usage),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mtsp: {e}");
            ExitCode::FAILURE
        }
    }
}
