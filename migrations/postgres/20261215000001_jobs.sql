-- The jobs shared by every replica. Instants are unix milliseconds (bigint), as on SQLite, so
-- one set of queries serves both engines; "now" is always the database's clock.
CREATE TABLE jobs (
    id               text PRIMARY KEY,
    seq              bigint GENERATED ALWAYS AS IDENTITY UNIQUE, -- FIFO order and list cursor
    owner            text   NOT NULL,
    status           text   NOT NULL,                   -- queued|running|succeeded|failed|cancelled
    agents           bigint NOT NULL,
    tasks            bigint NOT NULL,
    mem_bytes        bigint NOT NULL,                   -- what its solve is expected to hold
    idempotency_key  text,
    request_sha256   text,
    progress         text,                              -- newest progress event (JSON)
    error            text,
    attempts         bigint NOT NULL DEFAULT 0,         -- runs started: the fencing token
    crashes          bigint NOT NULL DEFAULT 0,         -- runs lost with their worker
    lease_owner      text,                              -- not indexed: renewals stay HOT updates
    lease_expires_at bigint,
    cancel_requested bigint NOT NULL DEFAULT 0,
    run_after        bigint NOT NULL,
    last_seq         bigint NOT NULL DEFAULT 0,         -- the newest progress event's id
    plan_no          bigint NOT NULL DEFAULT 0,
    created_at       bigint NOT NULL,
    started_at       bigint,
    finished_at      bigint,
    UNIQUE (owner, idempotency_key)
) WITH (fillfactor = 70);
CREATE INDEX jobs_queued ON jobs (seq) WHERE status = 'queued';
CREATE INDEX jobs_running ON jobs (seq) WHERE status = 'running';
CREATE INDEX jobs_owner ON jobs (owner, seq);
CREATE INDEX jobs_finished ON jobs (finished_at);

-- The large, write-once and rarely read parts live apart from the small hot row.
CREATE TABLE job_inputs (
    job_id text PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    body   bytea NOT NULL
);
CREATE TABLE job_events (
    job_id text   NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    seq    bigint NOT NULL,
    data   text   NOT NULL,
    PRIMARY KEY (job_id, seq)
);
CREATE TABLE job_plans (
    job_id  text PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    plan_no bigint NOT NULL,
    plan    text   NOT NULL
);
CREATE TABLE job_results (
    job_id     text PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    final      bigint NOT NULL,                          -- 0: a checkpoint handed back at shutdown
    max_cost   double precision NOT NULL,
    total_cost double precision NOT NULL,
    solution   text NOT NULL,
    curve      text
);
