# Run the service locally:  docker compose -f deploy/compose.yaml up --build
# Then:                     curl http://127.0.0.1:8080/healthz
name: mtsp

services:
  mtsp:
    build:
      context: ..
      dockerfile: Dockerfile
    image: mtsp:latest
    # Published on the host's loopback only: the service has no authentication yet, so
    # it must not answer on every interface. Publish "8080:8080" once API keys exist
    # (or put an authenticating proxy in front).
    ports:
      - "127.0.0.1:8080:8080"
    environment:
      MTSP_LISTEN: "0.0.0.0:8080"
      MTSP_WORKERS: "2"
      MTSP_QUEUE_CAPACITY: "64"
      MTSP_JOB_TTL_S: "3600"
      MTSP_MAX_BODY_BYTES: "16777216"
      MTSP_MAX_TIME_LIMIT_S: "300"
      MTSP_SYNC_MAX_TASKS: "1000"
      MTSP_SHUTDOWN_GRACE_S: "30"
      MTSP_LOG_FORMAT: "text"
    # `mtsp healthcheck` reads MTSP_LISTEN too, so it checks the port set above.
    healthcheck:
      test: ["CMD", "/usr/local/bin/mtsp", "healthcheck"]
      interval: 10s
      timeout: 3s
      start_period: 10s
      retries: 3
    # SIGTERM starts a graceful shutdown that waits up to MTSP_SHUTDOWN_GRACE_S
    # (30 s as set above; the binary's default is 10 s) for running jobs; compose
    # must wait longer than that before SIGKILL.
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
