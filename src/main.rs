use std::net::SocketAddr;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};

use mtsp::bench::{bench_command, BenchArgs};
use mtsp::cli::{gen_command, solve_command, GenArgs, SolveArgs};
use mtsp::config::Config;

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
    /// Run the HTTP service (every flag also reads an MTSP_* environment variable).
    Serve(Config),
    /// Manage API keys for `serve --api-keys-file`.
    Keys {
        #[command(subcommand)]
        command: KeysCommand,
    },
    /// GET the server's /healthz (or a URL) and exit 0 if and only if it answers 200 (for
    /// container health checks).
    Healthcheck {
        /// The URL to check [default: /healthz where --listen points].
        #[arg(long, env = "MTSP_HEALTHCHECK_URL")]
        url: Option<String>,
        /// Where the server listens, as for `serve`; on 0.0.0.0 or [::] it is reached on
        /// 127.0.0.1.
        #[arg(long, env = "MTSP_LISTEN", default_value = mtsp::config::DEFAULT_LISTEN)]
        listen: SocketAddr,
        /// Seconds to wait for the answer.
        #[arg(long, default_value_t = 5)]
        timeout_s: u64,
    },
}

#[derive(Subcommand)]
enum KeysCommand {
    /// Print a fresh random key (once: only its hash is kept) and the keys-file line that
    /// admits it as NAME: first line the key, second line the line.
    New {
        /// The key's name, which owns the jobs the key makes (letters, digits, '.', '_', '-').
        name: String,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve(args) => solve_command(args),
        Command::Gen(args) => gen_command(args),
        Command::Bench(args) => bench_command(args).map_err(mtsp::cli::CliError::Usage),
        Command::Serve(config) => return serve(config),
        Command::Keys {
            command: KeysCommand::New { name },
        } => return new_key(&name),
        Command::Healthcheck {
            url,
            listen,
            timeout_s,
        } => {
            let url = url
                .filter(|u| !u.is_empty())
                .unwrap_or_else(|| mtsp::healthcheck::url_for(listen));
            return match mtsp::healthcheck::check(&url, Duration::from_secs(timeout_s.max(1))) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("mtsp healthcheck: {e}");
                    ExitCode::FAILURE
                }
            };
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mtsp: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// `mtsp keys new NAME`: the key and its line on standard output, what to do with them on
/// standard error, so `mtsp keys new ci > ci.txt` keeps exactly the two lines.
fn new_key(name: &str) -> ExitCode {
    match mtsp::auth::new_key(name) {
        Ok(new) => {
            println!("{}\n{}", new.key, new.line);
            eprintln!(
                "mtsp keys: the first line is the key, shown only now: give it to the client \
                 (Authorization: Bearer KEY). Add the second line to the file that \
                 --api-keys-file / MTSP_API_KEYS_FILE names, then restart mtsp serve."
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("mtsp keys new: {e}");
            ExitCode::FAILURE
        }
    }
}

fn serve(config: Config) -> ExitCode {
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("mtsp: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(mtsp::server::serve(config)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mtsp serve: {e}");
            ExitCode::FAILURE
        }
    }
}
