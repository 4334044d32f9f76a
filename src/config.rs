//! Every setting of `mtsp serve`, once: its flag, its `MTSP_*` variable, its default.
//!
//! A flag wins over its variable, which wins over the default. `Config::default()` gives the
//! defaults without reading the environment (the tests start servers from it).

use std::net::SocketAddr;
use std::time::Duration;

use clap::{Args, ValueEnum};

use crate::auth::ApiKeys;

pub const DEFAULT_LISTEN: &str = "127.0.0.1:8080";
pub const DEFAULT_QUEUE_CAPACITY: usize = 64;
pub const DEFAULT_JOB_TTL_S: u64 = 3600;
/// 64 MiB: room for about a million tasks in the JSON form.
pub const DEFAULT_MAX_BODY_BYTES: usize = 64 * 1024 * 1024;
pub const DEFAULT_TIME_LIMIT_S: f64 = 30.0;
pub const DEFAULT_MAX_TIME_LIMIT_S: f64 = 600.0;
pub const DEFAULT_SYNC_MAX_TASKS: usize = 2000;
pub const DEFAULT_SHUTDOWN_GRACE_S: u64 = 10;
pub const DEFAULT_MAX_AGENTS: usize = 10_000;
pub const DEFAULT_MAX_TASKS: usize = 1_000_000;
pub const DEFAULT_REQUEST_TIMEOUT_S: u64 = 60;
pub const DEFAULT_SSE_KEEP_ALIVE_S: u64 = 15;
/// A SQLite file in the working directory: jobs survive restarts with nothing installed.
pub const DEFAULT_DATABASE_URL: &str = "sqlite:mtsp.db";
pub const DEFAULT_LEASE_S: u64 = 10;
/// 640 MiB (see `jobs::DEFAULT_MEMORY_BUDGET`).
pub const DEFAULT_SOLVE_MEMORY_MB: u64 = crate::jobs::DEFAULT_MEMORY_BUDGET / (1024 * 1024);
/// 128 MiB: the distance table of 4096 nodes.
pub const DEFAULT_MAX_TABLE_BYTES: u64 = mtsp_solver::metric::obstacles::DEFAULT_MAX_TABLE_BYTES;
/// No cap: one owner may fill the whole queue, as every caller could before there were keys.
pub const DEFAULT_KEY_MAX_ACTIVE: usize = 0;

/// How log lines are written (to standard error).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Text,
    /// One JSON object per line.
    Json,
}

/// The service's configuration.
#[derive(Args, Clone, Debug)]
pub struct Config {
    /// The address to listen on; port 0 picks a free port (the bound address is printed).
    #[arg(long, env = "MTSP_LISTEN", default_value = DEFAULT_LISTEN)]
    pub listen: SocketAddr,
    /// Solver worker threads [default: the number of cores].
    #[arg(long, env = "MTSP_WORKERS")]
    pub workers: Option<usize>,
    /// Jobs that may wait for a worker; beyond that, submissions get 429.
    #[arg(long, env = "MTSP_QUEUE_CAPACITY", default_value_t = DEFAULT_QUEUE_CAPACITY)]
    pub queue_capacity: usize,
    /// Seconds a finished job (and its solution) is kept; then it is gone (404).
    #[arg(long, env = "MTSP_JOB_TTL_S", default_value_t = DEFAULT_JOB_TTL_S)]
    pub job_ttl_s: u64,
    /// The largest request body accepted, in bytes (413 beyond).
    #[arg(long, env = "MTSP_MAX_BODY_BYTES", default_value_t = DEFAULT_MAX_BODY_BYTES)]
    pub max_body_bytes: usize,
    /// The time limit of a job whose options set none, in seconds.
    #[arg(long, env = "MTSP_DEFAULT_TIME_LIMIT_S", default_value_t = DEFAULT_TIME_LIMIT_S)]
    pub default_time_limit_s: f64,
    /// The most time any job may run, in seconds: larger `time_limit_s` options are capped.
    #[arg(long, env = "MTSP_MAX_TIME_LIMIT_S", default_value_t = DEFAULT_MAX_TIME_LIMIT_S)]
    pub max_time_limit_s: f64,
    /// The most tasks `POST /v1/solve` takes; larger problems get 413 (use `/v1/jobs`).
    #[arg(long, env = "MTSP_SYNC_MAX_TASKS", default_value_t = DEFAULT_SYNC_MAX_TASKS)]
    pub sync_max_tasks: usize,
    /// Seconds running jobs get to finish at shutdown before they are cancelled.
    #[arg(long, env = "MTSP_SHUTDOWN_GRACE_S", default_value_t = DEFAULT_SHUTDOWN_GRACE_S)]
    pub shutdown_grace_s: u64,
    /// The most agents a problem may have (422 beyond).
    #[arg(long, env = "MTSP_MAX_AGENTS", default_value_t = DEFAULT_MAX_AGENTS)]
    pub max_agents: usize,
    /// The most tasks a problem may have (422 beyond).
    #[arg(long, env = "MTSP_MAX_TASKS", default_value_t = DEFAULT_MAX_TASKS)]
    pub max_tasks: usize,
    /// Seconds before a non-streaming request is answered 408; a synchronous solve gets at
    /// most half of it.
    #[arg(long, env = "MTSP_REQUEST_TIMEOUT_S", default_value_t = DEFAULT_REQUEST_TIMEOUT_S)]
    pub request_timeout_s: u64,
    /// Seconds between keep-alive comments on an idle event stream.
    #[arg(long, env = "MTSP_SSE_KEEP_ALIVE_S", default_value_t = DEFAULT_SSE_KEEP_ALIVE_S)]
    pub sse_keep_alive_s: u64,
    /// The largest distance table an obstacle problem may need, in bytes: (agents + tasks)² × 8
    /// (422 naming `/distance` beyond).
    #[arg(long, env = "MTSP_MAX_TABLE_BYTES", default_value_t = DEFAULT_MAX_TABLE_BYTES)]
    pub max_table_bytes: u64,
    /// Where jobs are kept: `sqlite:PATH` (a file, created if missing; one server per file),
    /// `sqlite::memory:` (inside the process: jobs die with it), or `postgres://USER@HOST/DB`
    /// (shared by any number of replicas).
    #[arg(long, env = "MTSP_DATABASE_URL", default_value = DEFAULT_DATABASE_URL)]
    pub database_url: String,
    /// Seconds a replica's claim on a running job lasts without renewal (it renews four times
    /// a second); a job whose replica died runs elsewhere once its lease lapses.
    #[arg(long, env = "MTSP_LEASE_S", default_value_t = DEFAULT_LEASE_S)]
    pub lease_s: u64,
    /// The memory the solves running in this process may hold together, in MiB, as estimated
    /// from their sizes; a job that would pass it waits in the store.
    #[arg(long, env = "MTSP_SOLVE_MEMORY_MB", default_value_t = DEFAULT_SOLVE_MEMORY_MB)]
    pub solve_memory_mb: u64,
    /// The API keys file: `name:sha256-hex-of-key` lines (`mtsp keys new NAME` makes one),
    /// `#` comments and blank lines. With it every `/v1` route needs `Authorization: Bearer
    /// KEY`; without it the service is open. Read once at start; a bad line stops the start.
    #[arg(
        long = "api-keys-file",
        env = "MTSP_API_KEYS_FILE",
        value_name = "FILE",
        value_parser = read_api_keys
    )]
    pub api_keys: Option<ApiKeys>,
    /// The most queued + running jobs one API key may have (429 beyond); 0 means no cap.
    #[arg(long, env = "MTSP_KEY_MAX_ACTIVE", default_value_t = DEFAULT_KEY_MAX_ACTIVE)]
    pub key_max_active: usize,
    /// `text` or `json`.
    #[arg(long, env = "MTSP_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            listen: DEFAULT_LISTEN.parse().expect("the default address parses"),
            workers: None,
            queue_capacity: DEFAULT_QUEUE_CAPACITY,
            job_ttl_s: DEFAULT_JOB_TTL_S,
            max_body_bytes: DEFAULT_MAX_BODY_BYTES,
            default_time_limit_s: DEFAULT_TIME_LIMIT_S,
            max_time_limit_s: DEFAULT_MAX_TIME_LIMIT_S,
            sync_max_tasks: DEFAULT_SYNC_MAX_TASKS,
            shutdown_grace_s: DEFAULT_SHUTDOWN_GRACE_S,
            max_agents: DEFAULT_MAX_AGENTS,
            max_tasks: DEFAULT_MAX_TASKS,
            request_timeout_s: DEFAULT_REQUEST_TIMEOUT_S,
            sse_keep_alive_s: DEFAULT_SSE_KEEP_ALIVE_S,
            max_table_bytes: DEFAULT_MAX_TABLE_BYTES,
            database_url: DEFAULT_DATABASE_URL.into(),
            lease_s: DEFAULT_LEASE_S,
            solve_memory_mb: DEFAULT_SOLVE_MEMORY_MB,
            api_keys: None,
            key_max_active: DEFAULT_KEY_MAX_ACTIVE,
            log_format: LogFormat::Text,
        }
    }
}

impl Config {
    /// The worker count: the setting, or the number of cores; at least 1.
    pub fn workers(&self) -> usize {
        self.workers
            .unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            })
            .max(1)
    }

    pub fn job_ttl(&self) -> Duration {
        Duration::from_secs(self.job_ttl_s)
    }

    pub fn default_time_limit(&self) -> Duration {
        secs(self.default_time_limit_s)
    }

    pub fn max_time_limit(&self) -> Duration {
        secs(self.max_time_limit_s)
    }

    pub fn lease(&self) -> Duration {
        Duration::from_secs(self.lease_s.max(1))
    }

    pub fn shutdown_grace(&self) -> Duration {
        Duration::from_secs(self.shutdown_grace_s)
    }

    pub fn request_timeout(&self) -> Duration {
        Duration::from_secs(self.request_timeout_s.max(1))
    }

    /// The most time a synchronous solve may take: half the request timeout.
    pub fn sync_time_limit(&self) -> Duration {
        self.request_timeout() / 2
    }
}

/// The keys file is read while the flags are parsed, so a bad file stops `mtsp serve` before
/// anything starts, with clap's usage error naming the file and line. An empty name is refused
/// too rather than taken as "no keys": a setting meant to lock the service must not open it.
fn read_api_keys(path: &str) -> Result<ApiKeys, String> {
    if path.is_empty() {
        return Err(
            "the API keys file's name is empty (for an open service, leave \
                    MTSP_API_KEYS_FILE unset)"
                .into(),
        );
    }
    ApiKeys::load(std::path::Path::new(path)).map_err(|e| e.to_string())
}

/// Seconds as a duration; nonsense (negative, NaN) becomes a millisecond, huge values a year.
fn secs(s: f64) -> Duration {
    if s.is_finite() && s > 0.0 {
        Duration::from_secs_f64(s.min(365.0 * 86400.0))
    } else {
        Duration::from_millis(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        config: Config,
    }

    #[test]
    fn flags_parse_and_the_rest_default() {
        let cli = Cli::parse_from(["mtsp", "--listen", "0.0.0.0:9000", "--workers", "3"]);
        assert_eq!(cli.config.listen.port(), 9000);
        assert_eq!(cli.config.workers(), 3);
        assert_eq!(cli.config.queue_capacity, DEFAULT_QUEUE_CAPACITY);
    }

    #[test]
    fn the_keys_file_is_read_with_the_flags_and_a_bad_or_empty_one_is_a_usage_error() {
        let dir = std::env::temp_dir().join(format!("mtsp-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("keys");
        std::fs::write(&good, format!("ci:{}\n", "0a".repeat(32))).unwrap();
        let cli = Cli::try_parse_from(["mtsp", "--api-keys-file", good.to_str().unwrap()]).unwrap();
        assert_eq!(cli.config.api_keys.map(|k| k.len()), Some(1));
        assert!(Cli::parse_from(["mtsp"]).config.api_keys.is_none());
        let bad = dir.join("bad-keys");
        std::fs::write(&bad, "ci\n").unwrap();
        let e = Cli::try_parse_from(["mtsp", "--api-keys-file", bad.to_str().unwrap()])
            .err()
            .expect("refused");
        assert!(
            e.to_string().contains(&format!("{} line 1", bad.display())),
            "{e}"
        );
        let e = Cli::try_parse_from(["mtsp", "--api-keys-file", ""])
            .err()
            .expect("refused");
        assert!(
            e.to_string().contains("leave MTSP_API_KEYS_FILE unset"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_sync_limit_is_half_the_request_timeout() {
        let c = Config::default();
        assert_eq!(c.sync_time_limit(), Duration::from_secs(30));
    }
}
