# Two replicas sharing one PostgreSQL store, locally:
#   docker compose -f deploy/compose.yaml up --build
# Then:  curl http://127.0.0.1:8080/healthz   (replica A)
#        curl http://127.0.0.1:8081/healthz   (replica B: it answers for A's jobs too)
name: mtsp

# The settings both replicas share; each service below adds only its published port.
x-mtsp: &mtsp
  build:
    context: ..
    dockerfile: Dockerfile
  image: mtsp:latest
  environment:
    MTSP_LISTEN: "0.0.0.0:8080"
    # Both replicas claim work from, and answer from, this one database.
    # A local example password: change it (and POSTGRES_PASSWORD below) anywhere else.
    MTSP_DATABASE_URL: "postgres://mtsp:mtsp-local@postgres:5432/mtsp"
    MTSP_LEASE_S: "10"
    MTSP_SOLVE_MEMORY_MB: "640"
    MTSP_WORKERS: "2"
    MTSP_QUEUE_CAPACITY: "64"
    MTSP_JOB_TTL_S: "3600"
    MTSP_MAX_BODY_BYTES: "16777216"
    MTSP_MAX_TIME_LIMIT_S: "300"
    MTSP_SYNC_MAX_TASKS: "1000"
    MTSP_SHUTDOWN_GRACE_S: "30"
    MTSP_LOG_FORMAT: "text"
  depends_on:
    postgres:
      condition: service_healthy
  # `mtsp healthcheck` reads MTSP_LISTEN too, so it checks the port set above.
  healthcheck:
    test: ["CMD", "/usr/local/bin/mtsp", "healthcheck"]
    interval: 10s
    timeout: 3s
    start_period: 10s
    retries: 3
  # SIGTERM starts a graceful shutdown that waits up to MTSP_SHUTDOWN_GRACE_S
  # (30 s as set above; the binary's default is 10 s) for running jobs, then hands
  # the ones still running back to the queue for the other replica; compose must
  # wait longer than that before SIGKILL.
  stop_signal: SIGTERM
  stop_grace_period: 45s
  read_only: true
  tmpfs:
    - /tmp
  cap_drop:
    - ALL
  security_opt:
    - "no-new-privileges:true"
  restart: unless-stopped

services:
  postgres:
    image: postgres:17
    environment:
      POSTGRES_USER: mtsp
      POSTGRES_PASSWORD: mtsp-local
      POSTGRES_DB: mtsp
    # Not published: only the replicas reach it, on the compose network.
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "mtsp", "-d", "mtsp"]
      interval: 2s
      timeout: 3s
      retries: 15
    restart: unless-stopped

  # Published on the host's loopback only: without MTSP_API_KEYS_FILE the service is
  # open, so it must not answer on every interface.
  mtsp:
    <<: *mtsp
    ports:
      - "127.0.0.1:8080:8080"

  mtsp-b:
    <<: *mtsp
    ports:
      - "127.0.0.1:8081:8080"

volumes:
  pgdata:
