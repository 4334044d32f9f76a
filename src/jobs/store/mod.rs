//! The durable store of jobs: SQLite (one process; the default, a file) or PostgreSQL (shared
//! by replicas), through sqlx, with embedded migrations.
//!
//! The database is the one truth every endpoint reads: any replica answers for any job. A
//! replica holds in memory only the problems it is solving. A run is fenced by its job's
//! `attempts` (the number of the claim that started it) and its replica's lease: every write of
//! a run names both, so a run whose lease lapsed and whose job was claimed again writes nothing.
//! "Now" is always the database's clock, never a replica's: leases compare like with like.
//!
//! Both engines run the same queries, written once, except where locking differs (the claim and
//! the reclaim, which take `FOR UPDATE SKIP LOCKED` on PostgreSQL). `with_pool!` expands one
//! body for each engine's pool, so each keeps its own types and connect options (no `sqlx::Any`,
//! which maps no booleans to SQLite integers and takes no pragmas).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use sqlx::postgres::{PgPool, PgPoolOptions};
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};
use sqlx::{AssertSqlSafe, Row};
use time::OffsetDateTime;

use super::{JobId, JobStatus, JobView};
use crate::auth::Owner;
use crate::wire::ProgressDto;

/// Progress events kept per job once it is final (a stream's replay); while it runs, all are.
pub const HISTORY: i64 = 1024;

/// Lost runs after which a job is `failed` rather than queued again: a job that kills its
/// worker (an OOM, an abort) must not take down replica after replica.
pub const MAX_CRASHES: i64 = 3;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("the database: {0}")]
    Db(#[from] sqlx::Error),
    #[error("the database's migrations: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("{0}")]
    Setup(String),
}

/// Why a run's write did not land.
#[derive(Debug, thiserror::Error)]
pub enum Fault {
    /// The run no longer holds its job (its lease lapsed and the job was claimed again, or the
    /// job was deleted): stop it and drop its output.
    #[error("the run no longer holds its job")]
    Fenced,
    #[error("the database: {0}")]
    Db(#[from] sqlx::Error),
}

/// A claimed run: the job and the claim's number, its fencing token.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lease {
    pub id: JobId,
    pub attempt: i64,
}

/// A job a worker claimed, with what it needs to run.
#[derive(Debug)]
pub struct Claimed {
    pub lease: Lease,
    /// The id of the newest progress event a former run flushed: this run's ids follow it.
    pub last_seq: i64,
    pub plan_no: i64,
    pub body: Vec<u8>,
    pub mem_bytes: i64,
    pub agents: usize,
    pub tasks: usize,
    /// The best plan a former run left (see `best_plan`): the run starts from it.
    pub checkpoint: Option<String>,
}

/// A job to write.
pub struct NewJob<'a> {
    pub id: JobId,
    pub owner: &'a Owner,
    pub body: &'a [u8],
    pub agents: usize,
    pub tasks: usize,
    pub mem_bytes: u64,
    pub idempotency_key: Option<&'a str>,
    pub request_sha256: String,
    /// Queued jobs across every replica beyond which the submission is refused.
    pub queue_capacity: usize,
    /// Queued and running jobs of one owner beyond which its submission is refused (0: no cap).
    pub owner_max_active: usize,
    /// How long finished jobs live: an idempotency key is remembered as long as its job.
    pub ttl: Duration,
    /// The job this one re-plans, if it is a re-plan.
    pub parent: Option<JobId>,
}

#[derive(Debug)]
pub enum Submitted {
    Created(JobView),
    /// The same key and body as an earlier submission: its job.
    Replayed(JobView),
    /// The same key as an earlier submission with another body.
    KeyReused,
    QueueFull,
    OwnerFull,
}

/// What a run writes every flush: the events since the last one and the newest plan.
#[derive(Debug, Default)]
pub struct Batch {
    pub events: Vec<(i64, String)>,
    pub plan: Option<(i64, String)>,
}

/// A solution's JSON with the costs that rank it against a checkpoint.
#[derive(Clone, Debug)]
pub struct Ranked {
    pub max_cost: f64,
    pub total_cost: f64,
    pub json: String,
}

impl Ranked {
    fn better_than(&self, max_cost: f64, total_cost: f64) -> bool {
        (self.max_cost, self.total_cost) < (max_cost, total_cost)
    }
}

/// The costs at the head of a stored plan's JSON.
#[derive(serde::Deserialize)]
struct PlanCosts {
    max_cost: f64,
    total_cost: f64,
}

/// How a run ended.
#[derive(Debug)]
pub struct End {
    pub status: JobStatus,
    pub error: Option<String>,
    pub solution: Option<Ranked>,
    /// The convergence curve, a JSON array of progress events.
    pub curve: String,
}

/// What a stream has not sent yet.
#[derive(Debug, Default)]
pub struct Tail {
    pub progress: Vec<(i64, String)>,
    pub plan: Option<(i64, String)>,
    /// Set once the job is final and every event was read: the `done` event's id and the job.
    pub done: Option<(i64, JobView)>,
    /// The job is gone (deleted, or expired and swept).
    pub gone: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    Sqlite,
    Postgres,
}

#[derive(Clone)]
enum Db {
    Sqlite(SqlitePool),
    Postgres(PgPool),
}

/// Expands `$body` once per engine, with `$p` bound to that engine's pool.
macro_rules! with_pool {
    ($db:expr, $p:ident => $body:expr) => {
        match $db {
            Db::Sqlite($p) => $body,
            Db::Postgres($p) => $body,
        }
    };
}

/// The store; cheap to clone.
#[derive(Clone)]
pub struct Store {
    db: Db,
    /// This process's name in `lease_owner`.
    replica: String,
    lease: Duration,
    /// SQLite only: the open lock file that keeps a second server off the same database.
    _lock: Option<std::sync::Arc<File>>,
}

/// `{now}` in a query: the database's clock in unix milliseconds.
const NOW_PG: &str = "(extract(epoch from clock_timestamp()) * 1000)::bigint";
const NOW_SQLITE: &str = "CAST((julianday('now') - 2440587.5) * 86400000.0 AS INTEGER)";

/// The columns `view` reads.
const VIEW: &str = "id, status, agents, tasks, progress, error, attempts, created_at, \
                    started_at, finished_at, seq, parent";

/// Not yet past its time to live (`$ttl` in milliseconds is the query's last parameter).
const LIVE: &str = "(finished_at IS NULL OR finished_at > {now} - {ttl})";

impl Store {
    /// Opens the store at `url`: `sqlite:PATH` (created if missing), `sqlite::memory:`, or
    /// `postgres://…`. Applies the migrations; on PostgreSQL sqlx holds an advisory lock while
    /// it does, so replicas starting together migrate once.
    pub async fn open(url: &str, lease: Duration) -> Result<Store, StoreError> {
        let replica = format!(
            "{}-{}",
            std::process::id(),
            &uuid::Uuid::new_v4().simple().to_string()[..8]
        );
        if url.starts_with("postgres:") || url.starts_with("postgresql:") {
            let pool = PgPoolOptions::new()
                .max_connections(16)
                .acquire_timeout(Duration::from_secs(10))
                .connect(url)
                .await?;
            let mut m = sqlx::migrate!("migrations/postgres");
            // An older binary (mid-rollout) starts on a schema newer than it knows.
            m.set_ignore_missing(true);
            m.run(&pool).await?;
            return Ok(Store {
                db: Db::Postgres(pool),
                replica,
                lease,
                _lock: None,
            });
        }
        if !url.starts_with("sqlite:") {
            return Err(StoreError::Setup(format!(
                "the database URL must start with sqlite: or postgres:, not {:?}",
                url.split(':').next().unwrap_or("")
            )));
        }
        let options = SqliteConnectOptions::from_str(url)?
            .create_if_missing(true)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(5));
        let memory = options.get_filename() == Path::new(":memory:")
            || url.contains(":memory:")
            || url.contains("mode=memory");
        let (options, lock) = if memory {
            (options, None)
        } else {
            let lock = lock_file(options.get_filename())?;
            // WAL: readers never wait for the writer, and a commit survives a crash of the
            // process. FULL: and a power loss, at the price of a sync per commit.
            let options = options
                .journal_mode(SqliteJournalMode::Wal)
                .synchronous(SqliteSynchronous::Full);
            (options, Some(std::sync::Arc::new(lock)))
        };
        // One connection: SQLite has one writer anyway, a read-then-write transaction on a
        // second connection could fail with SQLITE_BUSY, and an in-memory database lives and
        // dies with its connection, which must therefore never be closed. Hence no ping before
        // an acquire either: a caller dropped during that ping (a client that gave up) drops the
        // connection with it (transact-rs/sqlx#1869), and the pool would reopen an empty
        // database. The ping buys nothing here: SQLite has no server to lose.
        let pool = SqlitePoolOptions::new()
            .max_connections(1)
            .min_connections(1)
            .test_before_acquire(false)
            .idle_timeout(None)
            .max_lifetime(None)
            .connect_with(options)
            .await?;
        let mut m = sqlx::migrate!("migrations/sqlite");
        m.set_ignore_missing(true);
        m.run(&pool).await?;
        Ok(Store {
            db: Db::Sqlite(pool),
            replica,
            lease,
            _lock: lock,
        })
    }

    pub fn engine(&self) -> Engine {
        match self.db {
            Db::Sqlite(_) => Engine::Sqlite,
            Db::Postgres(_) => Engine::Postgres,
        }
    }

    /// Returns true if and only if the jobs outlive this process (a file or a server).
    pub fn is_durable(&self) -> bool {
        self.engine() == Engine::Postgres || self._lock.is_some()
    }

    pub fn replica(&self) -> &str {
        &self.replica
    }

    pub fn lease(&self) -> Duration {
        self.lease
    }

    fn lease_ms(&self) -> i64 {
        self.lease.as_millis() as i64
    }

    /// The query text with `{view}` and `{now}` filled in for this engine.
    fn q(&self, template: &str) -> AssertSqlSafe<String> {
        self.qt(template, "")
    }

    /// As `q`, and `{live}` with the time to live in the parameter `ttl` (as `$3`).
    fn qt(&self, template: &str, ttl: &str) -> AssertSqlSafe<String> {
        let now = match self.db {
            Db::Sqlite(_) => NOW_SQLITE,
            Db::Postgres(_) => NOW_PG,
        };
        AssertSqlSafe(
            template
                .replace("{live}", LIVE)
                .replace("{ttl}", ttl)
                .replace("{view}", VIEW)
                .replace("{now}", now),
        )
    }

    /// Writes a job and its input in one transaction, unless its idempotency key names an
    /// earlier one or a capacity is reached. The key is looked at first, so that a retry is
    /// never refused for capacity.
    pub async fn submit(&self, j: NewJob<'_>) -> Result<Submitted, StoreError> {
        let ttl = j.ttl.as_millis() as i64;
        with_pool!(&self.db, p => {
            let mut tx = p.begin().await?;
            if let Some(key) = j.idempotency_key {
                let earlier = sqlx::query(self.qt(
                    "SELECT {view}, request_sha256, {live} AS live FROM jobs \
                     WHERE owner = $1 AND idempotency_key = $2", "$3"))
                .bind(j.owner.as_str())
                .bind(key)
                .bind(ttl)
                .fetch_optional(&mut *tx)
                .await?;
                if let Some(row) = earlier {
                    let live: bool = row.try_get::<i64, _>("live").map(|v| v != 0)
                        .or_else(|_| row.try_get::<bool, _>("live"))?;
                    if live {
                        let same = row.try_get::<Option<String>, _>("request_sha256")?
                            .as_deref() == Some(j.request_sha256.as_str());
                        return Ok(if same {
                            Submitted::Replayed(view(&row)?)
                        } else {
                            Submitted::KeyReused
                        });
                    }
                    // Expired but not yet swept: the key is free again.
                    sqlx::query(self.q("DELETE FROM jobs WHERE owner = $1 AND idempotency_key = $2"))
                        .bind(j.owner.as_str())
                        .bind(key)
                        .execute(&mut *tx)
                        .await?;
                }
            }
            let queued: i64 = sqlx::query_scalar(self.q(
                "SELECT count(*) FROM jobs WHERE status = 'queued'"))
                .fetch_one(&mut *tx)
                .await?;
            if queued >= j.queue_capacity as i64 {
                return Ok(Submitted::QueueFull);
            }
            if j.owner_max_active > 0 {
                let active: i64 = sqlx::query_scalar(self.q(
                    "SELECT count(*) FROM jobs WHERE owner = $1 AND status IN ('queued', 'running')"))
                    .bind(j.owner.as_str())
                    .fetch_one(&mut *tx)
                    .await?;
                if active >= j.owner_max_active as i64 {
                    return Ok(Submitted::OwnerFull);
                }
            }
            let row = sqlx::query(self.q(
                "INSERT INTO jobs (id, owner, status, agents, tasks, mem_bytes, idempotency_key, \
                 request_sha256, parent, run_after, created_at) \
                 VALUES ($1, $2, 'queued', $3, $4, $5, $6, $7, $8, {now}, {now}) \
                 ON CONFLICT (owner, idempotency_key) DO NOTHING RETURNING {view}"))
                .bind(j.id.to_string())
                .bind(j.owner.as_str())
                .bind(j.agents as i64)
                .bind(j.tasks as i64)
                .bind(j.mem_bytes.min(i64::MAX as u64) as i64)
                .bind(j.idempotency_key)
                .bind(&j.request_sha256)
                .bind(j.parent.map(|p| p.to_string()))
                .fetch_optional(&mut *tx)
                .await?;
            let Some(row) = row else {
                // A concurrent submission with the same key committed first (PostgreSQL made
                // this insert wait for it): answer as a retry would be answered.
                tx.rollback().await?;
                return Box::pin(self.submit(j)).await;
            };
            let created = view(&row)?;
            sqlx::query(self.q("INSERT INTO job_inputs (job_id, body) VALUES ($1, $2)"))
                .bind(j.id.to_string())
                .bind(j.body)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(Submitted::Created(created))
        })
    }

    /// The job, if it is the owner's and not expired.
    pub async fn get(
        &self,
        owner: &Owner,
        id: JobId,
        ttl: Duration,
    ) -> Result<Option<JobView>, StoreError> {
        let sql = self.qt(
            "SELECT {view} FROM jobs WHERE id = $1 AND owner = $2 AND {live}",
            "$3",
        );
        with_pool!(&self.db, p => {
            let row = sqlx::query(sql)
                .bind(id.to_string())
                .bind(owner.as_str())
                .bind(ttl.as_millis() as i64)
                .fetch_optional(p)
                .await?;
            Ok(row.as_ref().map(view).transpose()?)
        })
    }

    /// Up to `limit` of the owner's jobs older than `before` (a `seq`), newest first, and the
    /// cursor of the next page if there is one.
    pub async fn list(
        &self,
        owner: &Owner,
        before: Option<i64>,
        limit: usize,
        ttl: Duration,
    ) -> Result<(Vec<JobView>, Option<i64>), StoreError> {
        let sql = self.qt(
            "SELECT {view} FROM jobs WHERE owner = $1 AND seq < $2 AND {live} \
             ORDER BY seq DESC LIMIT $3",
            "$4",
        );
        with_pool!(&self.db, p => {
            let rows = sqlx::query(sql)
                .bind(owner.as_str())
                .bind(before.unwrap_or(i64::MAX))
                .bind(limit as i64 + 1)
                .bind(ttl.as_millis() as i64)
                .fetch_all(p)
                .await?;
            let mut seqs = Vec::with_capacity(rows.len());
            let mut jobs = Vec::with_capacity(rows.len());
            for row in rows.iter().take(limit) {
                seqs.push(row.try_get::<i64, _>("seq")?);
                jobs.push(view(row)?);
            }
            let next = (rows.len() > limit).then(|| seqs.last().copied()).flatten();
            Ok((jobs, next))
        })
    }

    /// Asks the job to stop: a queued job becomes `cancelled` at once; a running one is flagged,
    /// and its run sees the flag at its next flush. Returns the status after, or `None` if the
    /// job is not the owner's; a final job is left as it is.
    pub async fn cancel(&self, owner: &Owner, id: JobId) -> Result<Option<JobStatus>, StoreError> {
        with_pool!(&self.db, p => {
            let row = sqlx::query(self.q(
                "UPDATE jobs SET cancel_requested = 1, \
                 status = CASE WHEN status = 'queued' THEN 'cancelled' ELSE status END, \
                 finished_at = CASE WHEN status = 'queued' THEN {now} ELSE finished_at END \
                 WHERE id = $1 AND owner = $2 AND status IN ('queued', 'running') RETURNING status"))
                .bind(id.to_string())
                .bind(owner.as_str())
                .fetch_optional(p)
                .await?;
            match row {
                Some(row) => Ok(Some(status(&row.try_get::<String, _>("status")?)?)),
                None => {
                    let s: Option<String> = sqlx::query_scalar(self.q(
                        "SELECT status FROM jobs WHERE id = $1 AND owner = $2"))
                        .bind(id.to_string())
                        .bind(owner.as_str())
                        .fetch_optional(p)
                        .await?;
                    s.as_deref().map(status).transpose()
                }
            }
        })
    }

    /// Deletes the job and everything of it; returns false if it was not the owner's. A run
    /// of it is fenced off by the deletion and stops at its next flush.
    pub async fn delete(&self, owner: &Owner, id: JobId) -> Result<bool, StoreError> {
        with_pool!(&self.db, p => {
            let done = sqlx::query(self.q("DELETE FROM jobs WHERE id = $1 AND owner = $2"))
                .bind(id.to_string())
                .bind(owner.as_str())
                .execute(p)
                .await?;
            Ok(done.rows_affected() > 0)
        })
    }

    /// The events after `after` (with no `after`, the newest progress only), the plan if its
    /// number is past `plans_seen`, and `done` once the job is final and the events are read.
    pub async fn events_after(
        &self,
        id: JobId,
        after: Option<i64>,
        plans_seen: i64,
    ) -> Result<Tail, StoreError> {
        const PAGE: i64 = 256;
        with_pool!(&self.db, p => {
            let Some(job) = sqlx::query(self.q("SELECT {view}, last_seq, plan_no FROM jobs WHERE id = $1"))
                .bind(id.to_string())
                .fetch_optional(p)
                .await? else {
                return Ok(Tail { gone: true, ..Tail::default() });
            };
            let last_seq: i64 = job.try_get("last_seq")?;
            let plan_no: i64 = job.try_get("plan_no")?;
            let v = view(&job)?;
            let mut tail = Tail::default();
            match after {
                Some(after) => {
                    let rows = sqlx::query(self.q(
                        "SELECT seq, data FROM job_events WHERE job_id = $1 AND seq > $2 \
                         ORDER BY seq LIMIT $3"))
                        .bind(id.to_string())
                        .bind(after)
                        .bind(PAGE)
                        .fetch_all(p)
                        .await?;
                    for r in &rows {
                        tail.progress.push((r.try_get("seq")?, r.try_get("data")?));
                    }
                }
                None => {
                    let progress: Option<String> = job.try_get("progress")?;
                    if let Some(data) = progress {
                        tail.progress.push((last_seq, data));
                    }
                }
            }
            if plan_no > plans_seen {
                let plan = sqlx::query(self.q("SELECT plan_no, plan FROM job_plans WHERE job_id = $1"))
                    .bind(id.to_string())
                    .fetch_optional(p)
                    .await?;
                if let Some(r) = plan {
                    tail.plan = Some((r.try_get("plan_no")?, r.try_get("plan")?));
                }
            }
            let drained = after.is_none()
                || tail.progress.len() < PAGE as usize
                || tail.progress.last().is_some_and(|(s, _)| *s >= last_seq);
            if v.status.is_final() && drained {
                tail.done = Some((last_seq + 1, v));
            }
            Ok(tail)
        })
    }

    /// The job's input body, as it was received.
    pub async fn input(&self, id: JobId) -> Result<Option<Vec<u8>>, StoreError> {
        with_pool!(&self.db, p => {
            Ok(sqlx::query_scalar(self.q("SELECT body FROM job_inputs WHERE job_id = $1"))
                .bind(id.to_string())
                .fetch_optional(p)
                .await?)
        })
    }

    /// The final solution's JSON, once there is one.
    pub async fn solution(&self, id: JobId) -> Result<Option<String>, StoreError> {
        with_pool!(&self.db, p => {
            Ok(sqlx::query_scalar(self.q(
                "SELECT solution FROM job_results WHERE job_id = $1 AND final = 1"))
                .bind(id.to_string())
                .fetch_optional(p)
                .await?)
        })
    }

    /// The job's best plan so far, as JSON with `max_cost`, `total_cost` and `routes`: the
    /// better of its result (final, or the checkpoint a handed-back run left) and the newest
    /// plan a run flushed (a running job's, or a crashed one's, which left no checkpoint).
    pub async fn best_plan(&self, id: JobId) -> Result<Option<String>, StoreError> {
        with_pool!(&self.db, p => {
            let result: Option<(f64, f64, String)> = sqlx::query_as(self.q(
                "SELECT max_cost, total_cost, solution FROM job_results WHERE job_id = $1"))
                .bind(id.to_string())
                .fetch_optional(p)
                .await?;
            let plan: Option<String> = sqlx::query_scalar(self.q(
                "SELECT plan FROM job_plans WHERE job_id = $1"))
                .bind(id.to_string())
                .fetch_optional(p)
                .await?;
            Ok(match (result, plan) {
                (Some((max_cost, total_cost, solution)), Some(plan)) => {
                    let ranked = serde_json::from_str::<PlanCosts>(&plan).ok().map(|c| Ranked {
                        max_cost: c.max_cost,
                        total_cost: c.total_cost,
                        json: plan,
                    });
                    match ranked {
                        Some(r) if r.better_than(max_cost, total_cost) => Some(r.json),
                        _ => Some(solution),
                    }
                }
                (Some((_, _, solution)), None) => Some(solution),
                (None, plan) => plan,
            })
        })
    }

    /// The progress so far: the stored curve once final, else the events held.
    pub async fn curve(&self, id: JobId) -> Result<Vec<ProgressDto>, StoreError> {
        with_pool!(&self.db, p => {
            let stored: Option<Option<String>> = sqlx::query_scalar(self.q(
                "SELECT curve FROM job_results WHERE job_id = $1 AND final = 1"))
                .bind(id.to_string())
                .fetch_optional(p)
                .await?;
            if let Some(Some(curve)) = stored {
                return Ok(serde_json::from_str(&curve).unwrap_or_default());
            }
            let rows: Vec<String> = sqlx::query_scalar(self.q(
                "SELECT data FROM job_events WHERE job_id = $1 ORDER BY seq"))
                .bind(id.to_string())
                .fetch_all(p)
                .await?;
            Ok(rows.iter().filter_map(|d| serde_json::from_str(d).ok()).collect())
        })
    }

    /// Claims the oldest queued job if its expected memory is at most `fit` bytes (`None`: any
    /// size, as when nothing else runs here). Strictly first in, first out: when the oldest
    /// does not fit, nothing is claimed, so a large job is never starved by small ones.
    pub async fn claim(&self, fit: Option<u64>) -> Result<Option<Claimed>, StoreError> {
        let fit = fit.map_or(i64::MAX, |f| f.min(i64::MAX as u64) as i64);
        const SET: &str = "status = 'running', attempts = attempts + 1, lease_owner = $1, \
             lease_expires_at = {now} + $2, started_at = COALESCE(started_at, {now})";
        let row = match &self.db {
            Db::Postgres(p) => {
                let sql = self.q(&format!(
                    "WITH next AS MATERIALIZED (SELECT id FROM jobs WHERE status = 'queued' \
                     AND run_after <= {{now}} ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED) \
                     UPDATE jobs SET {SET} FROM next WHERE jobs.id = next.id AND jobs.mem_bytes <= $3 \
                     RETURNING jobs.id, jobs.attempts, jobs.last_seq, jobs.plan_no, jobs.mem_bytes, \
                     jobs.agents, jobs.tasks"
                ));
                sqlx::query(sql)
                    .bind(&self.replica)
                    .bind(self.lease_ms())
                    .bind(fit)
                    .fetch_optional(p)
                    .await?
                    .map(|r| claimed_row(&r))
                    .transpose()?
            }
            Db::Sqlite(p) => {
                let sql = self.q(&format!(
                    "UPDATE jobs SET {SET} WHERE seq = (SELECT seq FROM jobs WHERE status = 'queued' \
                     AND run_after <= {{now}} ORDER BY seq LIMIT 1) AND mem_bytes <= $3 \
                     RETURNING id, attempts, last_seq, plan_no, mem_bytes, agents, tasks"
                ));
                sqlx::query(sql)
                    .bind(&self.replica)
                    .bind(self.lease_ms())
                    .bind(fit)
                    .fetch_optional(p)
                    .await?
                    .map(|r| claimed_row(&r))
                    .transpose()?
            }
        };
        let Some((lease, [last_seq, plan_no, mem_bytes, agents, tasks])) = row else {
            return Ok(None);
        };
        let body = self.input(lease.id).await?.unwrap_or_default();
        let checkpoint = self.best_plan(lease.id).await?;
        Ok(Some(Claimed {
            lease,
            last_seq,
            plan_no,
            body,
            mem_bytes,
            agents: agents.max(0) as usize,
            tasks: tasks.max(0) as usize,
            checkpoint,
        }))
    }

    /// The fenced update every write of a run starts with; `Fenced` when it matches nothing.
    const FENCE: &'static str =
        "WHERE id = $1 AND attempts = $2 AND lease_owner = $3 AND status = 'running'";

    /// Writes a run's new events and plan and renews its lease, in one transaction; returns
    /// whether a cancel was asked for.
    pub async fn flush(&self, l: &Lease, b: &Batch) -> Result<bool, Fault> {
        let last = b.events.last();
        with_pool!(&self.db, p => {
            let mut tx = p.begin().await?;
            let sql = self.q(&format!(
                "UPDATE jobs SET lease_expires_at = {{now}} + $4, \
                 last_seq = COALESCE($5, last_seq), progress = COALESCE($6, progress), \
                 plan_no = COALESCE($7, plan_no) {} RETURNING cancel_requested", Self::FENCE));
            let cancel: Option<i64> = sqlx::query_scalar(sql)
                .bind(l.id.to_string())
                .bind(l.attempt)
                .bind(&self.replica)
                .bind(self.lease_ms())
                .bind(last.map(|(s, _)| *s))
                .bind(last.map(|(_, d)| d.as_str()))
                .bind(b.plan.as_ref().map(|(n, _)| *n))
                .fetch_optional(&mut *tx)
                .await?;
            let Some(cancel) = cancel else {
                return Err(Fault::Fenced);
            };
            for (seq, data) in &b.events {
                sqlx::query(self.q(
                    "INSERT INTO job_events (job_id, seq, data) VALUES ($1, $2, $3) \
                     ON CONFLICT (job_id, seq) DO UPDATE SET data = excluded.data"))
                    .bind(l.id.to_string())
                    .bind(*seq)
                    .bind(data)
                    .execute(&mut *tx)
                    .await?;
            }
            if let Some((n, plan)) = &b.plan {
                sqlx::query(self.q(
                    "INSERT INTO job_plans (job_id, plan_no, plan) VALUES ($1, $2, $3) \
                     ON CONFLICT (job_id) DO UPDATE SET plan_no = excluded.plan_no, plan = excluded.plan"))
                    .bind(l.id.to_string())
                    .bind(*n)
                    .bind(plan)
                    .execute(&mut *tx)
                    .await?;
            }
            tx.commit().await?;
            Ok(cancel != 0)
        })
    }

    /// Ends a run: its final status and solution (or the checkpoint a former run handed back,
    /// if that is better), its curve, and the event history trimmed to `HISTORY`.
    pub async fn finish(&self, l: &Lease, end: &End) -> Result<JobStatus, Fault> {
        with_pool!(&self.db, p => {
            let mut tx = p.begin().await?;
            let sql = self.q(&format!(
                "UPDATE jobs SET status = CASE WHEN cancel_requested = 1 AND $4 = 'succeeded' \
                 THEN 'cancelled' ELSE $4 END, error = $5, finished_at = {{now}}, \
                 lease_owner = NULL, lease_expires_at = NULL {} RETURNING status, last_seq",
                Self::FENCE));
            let row = sqlx::query(sql)
                .bind(l.id.to_string())
                .bind(l.attempt)
                .bind(&self.replica)
                .bind(end.status.as_str())
                .bind(end.error.as_deref())
                .fetch_optional(&mut *tx)
                .await?;
            let Some(row) = row else {
                return Err(Fault::Fenced);
            };
            let final_status = status(&row.try_get::<String, _>("status")?)
                .map_err(|e| Fault::Db(sqlx::Error::Protocol(e.to_string())))?;
            let last_seq: i64 = row.try_get("last_seq")?;
            let checkpoint = sqlx::query(self.q(
                "SELECT max_cost, total_cost FROM job_results WHERE job_id = $1"))
                .bind(l.id.to_string())
                .fetch_optional(&mut *tx)
                .await?;
            let keep_checkpoint = match (&checkpoint, &end.solution) {
                (Some(c), Some(s)) => !s.better_than(c.try_get("max_cost")?, c.try_get("total_cost")?),
                (Some(_), None) => end.status != JobStatus::Failed,
                _ => false,
            };
            if keep_checkpoint {
                sqlx::query(self.q("UPDATE job_results SET final = 1, curve = $2 WHERE job_id = $1"))
                    .bind(l.id.to_string())
                    .bind(&end.curve)
                    .execute(&mut *tx)
                    .await?;
            } else if let Some(s) = &end.solution {
                sqlx::query(self.q(
                    "INSERT INTO job_results (job_id, final, max_cost, total_cost, solution, curve) \
                     VALUES ($1, 1, $2, $3, $4, $5) ON CONFLICT (job_id) DO UPDATE SET final = 1, \
                     max_cost = excluded.max_cost, total_cost = excluded.total_cost, \
                     solution = excluded.solution, curve = excluded.curve"))
                    .bind(l.id.to_string())
                    .bind(s.max_cost)
                    .bind(s.total_cost)
                    .bind(&s.json)
                    .bind(&end.curve)
                    .execute(&mut *tx)
                    .await?;
            } else {
                sqlx::query(self.q("DELETE FROM job_results WHERE job_id = $1"))
                    .bind(l.id.to_string())
                    .execute(&mut *tx)
                    .await?;
            }
            sqlx::query(self.q("DELETE FROM job_events WHERE job_id = $1 AND seq <= $2"))
                .bind(l.id.to_string())
                .bind(last_seq - HISTORY)
                .execute(&mut *tx)
                .await?;
            tx.commit().await?;
            Ok(final_status)
        })
    }

    /// Hands a run's job back to the queue (at shutdown) with its best plan as a checkpoint;
    /// the lost run costs no try. A job whose cancel was asked for ends `cancelled` instead.
    pub async fn hand_back(&self, l: &Lease, best: Option<&Ranked>) -> Result<JobStatus, Fault> {
        with_pool!(&self.db, p => {
            let mut tx = p.begin().await?;
            let sql = self.q(&format!(
                "UPDATE jobs SET status = CASE WHEN cancel_requested = 1 THEN 'cancelled' ELSE 'queued' END, \
                 finished_at = CASE WHEN cancel_requested = 1 THEN {{now}} END, \
                 lease_owner = NULL, lease_expires_at = NULL, run_after = {{now}} {} RETURNING status",
                Self::FENCE));
            let s: Option<String> = sqlx::query_scalar(sql)
                .bind(l.id.to_string())
                .bind(l.attempt)
                .bind(&self.replica)
                .fetch_optional(&mut *tx)
                .await?;
            let Some(s) = s else {
                return Err(Fault::Fenced);
            };
            let after = status(&s).map_err(|e| Fault::Db(sqlx::Error::Protocol(e.to_string())))?;
            if let Some(best) = best {
                let old = sqlx::query(self.q(
                    "SELECT max_cost, total_cost FROM job_results WHERE job_id = $1"))
                    .bind(l.id.to_string())
                    .fetch_optional(&mut *tx)
                    .await?;
                let better = match &old {
                    Some(o) => best.better_than(o.try_get("max_cost")?, o.try_get("total_cost")?),
                    None => true,
                };
                let is_final = i64::from(after == JobStatus::Cancelled);
                if better {
                    sqlx::query(self.q(
                        "INSERT INTO job_results (job_id, final, max_cost, total_cost, solution) \
                         VALUES ($1, $2, $3, $4, $5) ON CONFLICT (job_id) DO UPDATE SET \
                         final = excluded.final, max_cost = excluded.max_cost, \
                         total_cost = excluded.total_cost, solution = excluded.solution"))
                        .bind(l.id.to_string())
                        .bind(is_final)
                        .bind(best.max_cost)
                        .bind(best.total_cost)
                        .bind(&best.json)
                        .execute(&mut *tx)
                        .await?;
                } else {
                    sqlx::query(self.q("UPDATE job_results SET final = $2 WHERE job_id = $1"))
                        .bind(l.id.to_string())
                        .bind(is_final)
                        .execute(&mut *tx)
                        .await?;
                }
            }
            tx.commit().await?;
            Ok(after)
        })
    }

    /// Puts back in the queue the running jobs whose lease lapsed (their replica died), or on
    /// SQLite every running job (the one process that ran them is gone: this runs at its start).
    /// A job lost `MAX_CRASHES` times becomes `failed`; one whose cancel was asked, `cancelled`.
    /// Returns the jobs touched with their new status.
    pub async fn reclaim(&self) -> Result<Vec<(JobId, JobStatus)>, StoreError> {
        let set = format!(
            "crashes = crashes + 1, lease_owner = NULL, lease_expires_at = NULL, \
             status = CASE WHEN cancel_requested = 1 THEN 'cancelled' \
                           WHEN crashes + 1 >= {MAX_CRASHES} THEN 'failed' ELSE 'queued' END, \
             error = CASE WHEN cancel_requested = 0 AND crashes + 1 >= {MAX_CRASHES} THEN \
               'the job lost its worker {MAX_CRASHES} times (a crash, an out-of-memory kill or a \
               lost node each time) and is not run again' END, \
             finished_at = CASE WHEN cancel_requested = 1 OR crashes + 1 >= {MAX_CRASHES} \
               THEN {{now}} END, \
             run_after = {{now}} + 1000 * crashes"
        );
        let sql = match self.engine() {
            Engine::Postgres => self.q(&format!(
                "WITH lapsed AS MATERIALIZED (SELECT id FROM jobs WHERE status = 'running' \
                 AND lease_expires_at < {{now}} ORDER BY seq LIMIT 100 FOR UPDATE SKIP LOCKED) \
                 UPDATE jobs SET {set} FROM lapsed WHERE jobs.id = lapsed.id \
                 AND jobs.status = 'running' RETURNING jobs.id, jobs.status"
            )),
            Engine::Sqlite => self.q(&format!(
                "UPDATE jobs SET {set} WHERE status = 'running' RETURNING id, status"
            )),
        };
        let rows: Vec<(String, String)> =
            with_pool!(&self.db, p => sqlx::query_as(sql).fetch_all(p).await?);
        rows.into_iter()
            .map(|(id, s)| {
                let id = id
                    .parse()
                    .map_err(|e| StoreError::Setup(format!("a stored job id: {e}")))?;
                Ok((id, status(&s)?))
            })
            .collect()
    }

    /// Deletes up to 500 jobs that finished at least `ttl` ago, with all of theirs; returns how
    /// many. Every replica may run it: a row is deleted once.
    pub async fn sweep(&self, ttl: Duration) -> Result<u64, StoreError> {
        with_pool!(&self.db, p => {
            let done = sqlx::query(self.q(
                "DELETE FROM jobs WHERE id IN (SELECT id FROM jobs \
                 WHERE finished_at <= {now} - $1 LIMIT 500)"))
                .bind(ttl.as_millis() as i64)
                .execute(p)
                .await?;
            Ok(done.rows_affected())
        })
    }

    /// How many jobs are queued and running, across every replica.
    pub async fn counts(&self) -> Result<(u64, u64), StoreError> {
        with_pool!(&self.db, p => {
            let row = sqlx::query(self.q(
                "SELECT COALESCE(SUM(CASE WHEN status = 'queued' THEN 1 ELSE 0 END), 0) AS queued, \
                 COALESCE(SUM(CASE WHEN status = 'running' THEN 1 ELSE 0 END), 0) AS running \
                 FROM jobs WHERE status IN ('queued', 'running')"))
                .fetch_one(p)
                .await?;
            let queued: i64 = row.try_get("queued")?;
            let running: i64 = row.try_get("running")?;
            Ok((queued.max(0) as u64, running.max(0) as u64))
        })
    }

    /// Cancels every queued job (at the shutdown of a store that dies with the process, so
    /// that their event streams end with `done`).
    pub async fn cancel_queued(&self) -> Result<u64, StoreError> {
        with_pool!(&self.db, p => {
            let done = sqlx::query(self.q(
                "UPDATE jobs SET status = 'cancelled', cancel_requested = 1, finished_at = {now} \
                 WHERE status = 'queued'"))
                .execute(p)
                .await?;
            Ok(done.rows_affected())
        })
    }

    /// Closes the pool (an in-memory database goes with it).
    pub async fn close(&self) {
        with_pool!(&self.db, p => p.close().await)
    }
}

/// Takes `<db>-lock` beside the database file, exclusively, for as long as the file is open:
/// a second server on the same SQLite file would requeue the first one's running jobs.
fn lock_file(db: &Path) -> Result<File, StoreError> {
    let mut name = db.as_os_str().to_owned();
    name.push("-lock");
    let path = PathBuf::from(name);
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| StoreError::Setup(format!("{}: {e}", path.display())))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(StoreError::Setup(format!(
            "{} is in use by another mtsp server: SQLite serves one process; use PostgreSQL \
             (--database-url postgres://…) for replicas",
            db.display()
        ))),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(StoreError::Setup(format!("{}: {e}", path.display())))
        }
    }
}

fn status(s: &str) -> Result<JobStatus, StoreError> {
    Ok(match s {
        "queued" => JobStatus::Queued,
        "running" => JobStatus::Running,
        "succeeded" => JobStatus::Succeeded,
        "failed" => JobStatus::Failed,
        "cancelled" => JobStatus::Cancelled,
        other => return Err(StoreError::Setup(format!("a stored status {other:?}"))),
    })
}

fn instant(ms: i64) -> OffsetDateTime {
    OffsetDateTime::from_unix_timestamp_nanos(i128::from(ms) * 1_000_000)
        .unwrap_or(OffsetDateTime::UNIX_EPOCH)
}

/// A `{view}` row as the job resource.
fn view<R>(row: &R) -> Result<JobView, sqlx::Error>
where
    R: Row,
    for<'a> &'a str: sqlx::ColumnIndex<R>,
    for<'r> i64: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    for<'r> String: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
{
    let id: String = row.try_get("id")?;
    let progress: Option<String> = row.try_get("progress")?;
    let parent: Option<String> = row.try_get("parent")?;
    let s: String = row.try_get("status")?;
    Ok(JobView {
        id: id
            .parse()
            .map_err(|e| sqlx::Error::Decode(format!("job id {id:?}: {e}").into()))?,
        status: status(&s).map_err(|e| sqlx::Error::Decode(e.to_string().into()))?,
        created_at: instant(row.try_get("created_at")?),
        started_at: row.try_get::<Option<i64>, _>("started_at")?.map(instant),
        finished_at: row.try_get::<Option<i64>, _>("finished_at")?.map(instant),
        agents: row.try_get::<i64, _>("agents")?.max(0) as usize,
        tasks: row.try_get::<i64, _>("tasks")?.max(0) as usize,
        attempts: row.try_get::<i64, _>("attempts")?.max(0) as u32,
        progress: progress.and_then(|p| serde_json::from_str(&p).ok()),
        error: row.try_get("error")?,
        parent: parent
            .map(|p| p.parse())
            .transpose()
            .map_err(|e| sqlx::Error::Decode(format!("parent job id: {e}").into()))?,
    })
}

/// A claim's row: the lease, then last_seq, plan_no, mem_bytes, agents and tasks.
fn claimed_row<R>(row: &R) -> Result<(Lease, [i64; 5]), sqlx::Error>
where
    R: Row,
    for<'a> &'a str: sqlx::ColumnIndex<R>,
    for<'r> i64: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
    for<'r> String: sqlx::Decode<'r, R::Database> + sqlx::Type<R::Database>,
{
    let id: String = row.try_get("id")?;
    Ok((
        Lease {
            id: id
                .parse()
                .map_err(|e| sqlx::Error::Decode(format!("job id {id:?}: {e}").into()))?,
            attempt: row.try_get("attempts")?,
        },
        [
            row.try_get("last_seq")?,
            row.try_get("plan_no")?,
            row.try_get("mem_bytes")?,
            row.try_get("agents")?,
            row.try_get("tasks")?,
        ],
    ))
}

#[cfg(test)]
mod tests;
