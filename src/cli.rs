//! The `solve` and `gen` subcommands: the solver from a shell.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, ValueEnum};

use crate::instances::generate::{generate, mixed_fleet, with_random_depots, Layout};
use crate::instances::{hehao, tsplib, EdgeWeight, ReadError};
use crate::wire::{self, Caps, DecodeError, Decoded, ModeDto, OptionsDto, ProblemDto, SolutionDto};
use mtsp_solver::Problem;
use mtsp_solver::{check, solve, Algorithm, Options};
use mtsp_solver::{Control, Progress, StopSignal};

/// The exit status of `mtsp solve --evaluate` when the plan breaks a rule (its JSON is
/// written all the same): not 1, which is an error, nor 2, clap's usage error.
pub const EXIT_VIOLATIONS: u8 = 3;

#[derive(Args, Debug)]
#[command(
    after_help = "Exit status: 0 on success; 1 on an error (a refused problem lists each \
    fault as `at \"POINTER\": MESSAGE`); 2 on a usage error; with --evaluate, 3 when the plan \
    breaks a rule (the evaluation, with its `violations`, is written all the same)."
)]
pub struct SolveArgs {
    /// A problem: the JSON form, a TSPLIB `.tsp` file or a He & Hao `.txt` file.
    pub file: PathBuf,
    /// Solve nothing: measure the plan the JSON problem's `agents[].route` give (as
    /// `options.mode: "evaluate"` does) and print its costs, schedule and `violations`.
    #[arg(long, conflicts_with_all = ["agents", "algorithm", "seed", "neighbors", "time_limit"])]
    pub evaluate: bool,
    /// Agents for `.tsp` files (required) and `.txt` files (default: the file's count); all
    /// start at node 1.
    #[arg(long)]
    pub agents: Option<usize>,
    #[arg(long, value_enum)]
    pub algorithm: Option<AlgorithmArg>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// M: how many nearest depots each task may migrate to.
    #[arg(long)]
    pub neighbors: Option<usize>,
    /// Seconds; the best solution so far is returned when it runs out.
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Write the solution here instead of standard output.
    #[arg(long, short)]
    pub output: Option<PathBuf>,
    /// Also draw the plan as an SVG picture into this file.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// No progress on standard error.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print the process's peak resident memory (`peak_rss_kib N`) on standard error at the end.
    #[arg(long, hide = true)]
    pub peak_memory: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum AlgorithmArg {
    Paper,
    Fast,
}

impl From<AlgorithmArg> for Algorithm {
    fn from(a: AlgorithmArg) -> Algorithm {
        match a {
            AlgorithmArg::Paper => Algorithm::Paper,
            AlgorithmArg::Fast => Algorithm::Fast,
        }
    }
}

#[derive(Args, Debug)]
pub struct GenArgs {
    /// Agents (with `--from`: as `mtsp solve --agents`, all at node 1).
    #[arg(long, short = 'k')]
    pub agents: Option<usize>,
    #[arg(long, short = 'n', conflicts_with = "from")]
    pub tasks: Option<usize>,
    /// Build the problem from a TSPLIB `.tsp` or He & Hao `.txt` file instead: as `mtsp solve`
    /// reads it (node 1 the depot of every agent), or with `--depots`.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["layout", "size", "fleet"])]
    pub from: Option<PathBuf>,
    /// With `--from`: every node of the file a task, and this many agents, each at its own
    /// depot drawn (from `--seed`) uniformly in the nodes' bounding box: the multi-depot family
    /// of BENCHMARKS.md.
    #[arg(long, requires = "from", conflicts_with = "agents")]
    pub depots: Option<usize>,
    #[arg(long, value_enum, default_value = "uniform")]
    pub layout: LayoutArg,
    /// The side of the square the points are drawn in.
    #[arg(long, default_value_t = 100.0)]
    pub size: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A heterogeneous fleet on top of the layout: `mixed` draws speeds, service times,
    /// separate ends, open routes and binding range limits (BENCHMARKS.md's fleet family).
    #[arg(long, value_enum)]
    pub fleet: Option<FleetArg>,
    #[arg(long, short)]
    pub output: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FleetArg {
    Mixed,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum LayoutArg {
    Uniform,
    Clustered,
    Single,
}

impl From<LayoutArg> for Layout {
    fn from(l: LayoutArg) -> Layout {
        match l {
            LayoutArg::Uniform => Layout::Uniform,
            LayoutArg::Clustered => Layout::Clustered,
            LayoutArg::Single => Layout::SingleDepot,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{0}")]
    Read(#[from] ReadError),
    /// A JSON problem the contract refuses: one `at "POINTER": MESSAGE` line per fault, the
    /// pointers and messages the API's 422 lists.
    #[error("{path}: {}", describe(source))]
    Decode { path: String, source: DecodeError },
    #[error("{0}")]
    Usage(String),
    #[error("writing output: {0}")]
    Write(#[from] std::io::Error),
    #[error("internal error: the solution failed its check: {0}")]
    Check(String),
    /// `--evaluate` on a plan that breaks rules: not a failure of the command, but a status a
    /// script can test (`EXIT_VIOLATIONS`).
    #[error("the plan breaks {0} rule(s): see its \"violations\"")]
    Violations(usize),
}

impl CliError {
    /// The process's exit status for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Violations(_) => EXIT_VIOLATIONS,
            _ => 1,
        }
    }
}

fn describe(e: &DecodeError) -> String {
    match e {
        DecodeError::Syntax(_) => e.to_string(),
        DecodeError::Invalid(p) => {
            let n = p.errors.len();
            let mut out = format!(
                "the file is JSON but not a valid problem: {n} error{}",
                if n == 1 { "" } else { "s" }
            );
            for f in &p.errors {
                out.push_str(&format!("\n  at {:?}: {}", f.path.pointer(), f.message));
            }
            out
        }
    }
}

/// Reads a problem file of any supported kind, with the options a JSON file carries.
pub fn load(path: &Path, agents: Option<usize>) -> Result<(Problem, Options), CliError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    match ext {
        "tsp" => {
            let k = agents.ok_or_else(|| CliError::Usage("a .tsp file needs --agents K".into()))?;
            Ok((tsplib::read(path)?.to_problem(k)?, Options::default()))
        }
        "txt" => {
            let inst = hehao::read(path)?;
            let k = agents.or(inst.salesmen).unwrap_or(1);
            Ok((inst.to_problem(k)?, Options::default()))
        }
        _ => read_json(path, None).map(|d| (d.problem, d.options)),
    }
}

/// Reads a JSON problem with the same decoder and caps as the server's defaults (one
/// contract), in `mode` if given, else in the mode the file asks for.
fn read_json(path: &Path, mode: Option<ModeDto>) -> Result<Decoded, CliError> {
    let text = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.display().to_string(),
        source,
    })?;
    match mode {
        Some(mode) => wire::decode_in(&text, &Caps::default(), mode),
        None => wire::decode(&text, &Caps::default()),
    }
    .map_err(|source| CliError::Decode {
        path: path.display().to_string(),
        source,
    })
}

pub fn solve_command(args: SolveArgs) -> Result<(), CliError> {
    let ext = args.file.extension().and_then(|e| e.to_str()).unwrap_or("");
    let json = !matches!(ext, "tsp" | "txt");
    if args.evaluate && !json {
        return Err(CliError::Usage(
            "--evaluate reads a JSON problem: its agents[].route are the plan".into(),
        ));
    }
    let (problem, mut options) = if json {
        let d = read_json(&args.file, args.evaluate.then_some(ModeDto::Evaluate))?;
        // Evaluate mode, from the flag or from the file's `options.mode`.
        if let Some(plan) = d.plan {
            return evaluate(&args, &d.problem, &plan);
        }
        (d.problem, d.options)
    } else {
        load(&args.file, args.agents)?
    };
    if let Some(a) = args.algorithm {
        options.algorithm = a.into();
    }
    if let Some(s) = args.seed {
        options.seed = s;
    }
    if let Some(m) = args.neighbors {
        options.neighbors = m.max(1);
    }
    if let Some(t) = args.time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(CliError::Usage(
                "--time-limit must be a positive number".into(),
            ));
        }
        options.time_limit = Some(Duration::from_secs_f64(t));
    }
    let mut reporter = Reporter::new(args.quiet);
    let solution = solve(
        &problem,
        &options,
        &mut |p: &Progress| reporter.show(p),
        &StopSignal::new(),
    );
    reporter.finish();
    let problems = check(&problem, &solution);
    if !problems.is_empty() {
        let problems: Vec<String> = problems.iter().map(ToString::to_string).collect();
        return Err(CliError::Check(problems.join("; ")));
    }
    if args.peak_memory {
        let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
        if let Some(kib) = status.lines().find_map(|l| l.strip_prefix("VmHWM:")) {
            eprintln!("peak_rss_kib {}", kib.trim().trim_end_matches(" kB"));
        }
    }
    write_solution(&args, &problem, &SolutionDto::new(&problem, &solution))
}

/// `mtsp solve --evaluate`: the plan a JSON problem's routes give, measured and judged.
fn evaluate(args: &SolveArgs, problem: &Problem, plan: &[Vec<usize>]) -> Result<(), CliError> {
    let dto = SolutionDto::evaluated(problem, plan);
    write_solution(args, problem, &dto)?;
    match dto.violations.as_ref().map_or(0, Vec::len) {
        0 => Ok(()),
        n => Err(CliError::Violations(n)),
    }
}

/// Writes a solution's JSON where the arguments say, and its picture if asked.
fn write_solution(args: &SolveArgs, problem: &Problem, dto: &SolutionDto) -> Result<(), CliError> {
    if let Some(path) = &args.svg {
        std::fs::write(path, crate::draw::plan::svg(problem, dto))?;
    }
    let json = serde_json::to_string_pretty(dto).expect("solutions serialise");
    match &args.output {
        Some(path) => std::fs::write(path, json + "\n")?,
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(json.as_bytes())?;
            out.write_all(b"\n")?;
        }
    }
    Ok(())
}

pub fn gen_command(args: GenArgs) -> Result<(), CliError> {
    let problem = match (&args.from, args.agents, args.tasks) {
        (Some(file), ..) => from_file(file, args.agents, args.depots, args.seed)?,
        (None, Some(k), Some(n)) => {
            if k == 0 || n == 0 || !(args.size.is_finite() && args.size > 0.0) {
                return Err(CliError::Usage(
                    "agents, tasks and size must be positive".into(),
                ));
            }
            let problem = generate(args.layout.into(), k, n, args.size, args.seed);
            match args.fleet {
                Some(FleetArg::Mixed) => mixed_fleet(problem, args.size, args.seed),
                None => problem,
            }
        }
        (None, ..) => {
            return Err(CliError::Usage(
                "gen needs -k AGENTS and -n TASKS, or --from FILE".into(),
            ))
        }
    };
    let dto = ProblemDto::from_problem(&problem, None::<OptionsDto>);
    let json = serde_json::to_string(&dto).expect("problems serialise");
    match args.output {
        Some(path) => std::fs::write(path, json + "\n")?,
        None => println!("{json}"),
    }
    Ok(())
}

/// `mtsp gen --from FILE`: the file's problem as `mtsp solve` reads it, or with `depots` the
/// multi-depot problem over all its nodes (`with_random_depots`).
pub fn from_file(
    file: &Path,
    agents: Option<usize>,
    depots: Option<usize>,
    seed: u64,
) -> Result<Problem, CliError> {
    let Some(depots) = depots else {
        return Ok(load(file, agents)?.0);
    };
    if !(1..=crate::instances::MAX_SALESMEN).contains(&depots) {
        return Err(CliError::Usage(format!(
            "--depots {depots}: from 1 to {} are accepted",
            crate::instances::MAX_SALESMEN
        )));
    }
    let inst = match file.extension().and_then(|e| e.to_str()) {
        Some("tsp") => tsplib::read(file)?,
        Some("txt") => hehao::read(file)?,
        _ => {
            return Err(CliError::Usage(
                "--from reads a TSPLIB .tsp or a He & Hao .txt file".into(),
            ))
        }
    };
    // The random depots are priced in the plane; an ATT file's pseudo-Euclidean integers are
    // another metric, which a Euclidean problem would silently replace.
    if inst.weight != EdgeWeight::Euclidean {
        return Err(CliError::Usage(
            "--depots needs Euclidean coordinates (EUC_2D), not ATT".into(),
        ));
    }
    Ok(with_random_depots(&inst.points, depots, seed))
}

/// Progress on standard error: a bar on a terminal, plain lines otherwise, nothing if quiet.
struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
}

impl Reporter {
    fn new(quiet: bool) -> Reporter {
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let bar = indicatif::ProgressBar::new_spinner();
            bar.enable_steady_tick(Duration::from_millis(100));
            bar
        });
        Reporter {
            bar,
            plain: !quiet && !terminal,
        }
    }

    fn show(&mut self, p: &Progress) -> Control {
        let gap = p
            .gap
            .map_or(String::new(), |g| format!("  gap {:.2}%", 100.0 * g));
        let line = format!(
            "{:<9} pass {:>4}  max {:.6}  total {:.6}{gap}  moves {}  {:.2}s",
            p.phase.as_str(),
            p.pass,
            p.max_cost,
            p.total_cost,
            p.moves_accepted,
            p.elapsed.as_secs_f64()
        );
        if let Some(bar) = &self.bar {
            bar.set_message(line);
        } else if self.plain {
            eprintln!("{line}");
        }
        Control::Continue
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish();
        }
    }
}
