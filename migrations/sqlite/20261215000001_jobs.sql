-- The jobs of one `mtsp serve` on SQLite. Instants are unix milliseconds (INTEGER): they sort
-- by time, where sqlx's RFC 3339 text with varying fraction digits would not.
CREATE TABLE jobs (
    seq              INTEGER PRIMARY KEY AUTOINCREMENT, -- FIFO order and list cursor, never reused
    id               TEXT    NOT NULL UNIQUE,
    owner            TEXT    NOT NULL,
    status           TEXT    NOT NULL,                  -- queued|running|succeeded|failed|cancelled
    agents           INTEGER NOT NULL,
    tasks            INTEGER NOT NULL,
    mem_bytes        INTEGER NOT NULL,                  -- what its solve is expected to hold
    idempotency_key  TEXT,
    request_sha256   TEXT,
    progress         TEXT,                              -- newest progress event (JSON)
    error            TEXT,
    attempts         INTEGER NOT NULL DEFAULT 0,        -- runs started: the fencing token
    crashes          INTEGER NOT NULL DEFAULT 0,        -- runs lost with their worker
    lease_owner      TEXT,
    lease_expires_at INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    run_after        INTEGER NOT NULL,
    last_seq         INTEGER NOT NULL DEFAULT 0,        -- the newest progress event's id
    plan_no          INTEGER NOT NULL DEFAULT 0,
    created_at       INTEGER NOT NULL,
    started_at       INTEGER,
    finished_at      INTEGER,
    UNIQUE (owner, idempotency_key)
) STRICT;
CREATE INDEX jobs_queued ON jobs (seq) WHERE status = 'queued';
CREATE INDEX jobs_owner ON jobs (owner, seq);
CREATE INDEX jobs_finished ON jobs (finished_at);

-- The large, write-once and rarely read parts live apart from the small hot row.
CREATE TABLE job_inputs (
    job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    body   BLOB NOT NULL
) STRICT;
CREATE TABLE job_events (
    job_id TEXT    NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    seq    INTEGER NOT NULL,
    data   TEXT    NOT NULL,
    PRIMARY KEY (job_id, seq)
) STRICT;
CREATE TABLE job_plans (
    job_id  TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    plan_no INTEGER NOT NULL,
    plan    TEXT    NOT NULL
) STRICT;
CREATE TABLE job_results (
    job_id     TEXT    PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    final      INTEGER NOT NULL,                         -- 0: a checkpoint handed back at shutdown
    max_cost   REAL    NOT NULL,
    total_cost REAL    NOT NULL,
    solution   TEXT    NOT NULL,
    curve      TEXT
) STRICT;
