# The service's settings, handed to the container with envFrom. The pods read
# them at start: after editing, `kubectl rollout restart deployment/mtsp`.
apiVersion: v1
kind: ConfigMap
metadata:
  name: mtsp-config
  labels:
    app.kubernetes.io/name: mtsp
    app.kubernetes.io/component: server
data:
  MTSP_LISTEN: "0.0.0.0:8080"
  # One solver worker per CPU of the container's limit (deployment.yaml).
  MTSP_WORKERS: "2"
  MTSP_QUEUE_CAPACITY: "64"
  MTSP_JOB_TTL_S: "3600"
  MTSP_MAX_BODY_BYTES: "16777216"
  MTSP_MAX_TIME_LIMIT_S: "300"
  MTSP_SYNC_MAX_TASKS: "1000"
  # terminationGracePeriodSeconds in deployment.yaml must stay above this plus
  # the preStop pause.
  MTSP_SHUTDOWN_GRACE_S: "30"
  MTSP_LOG_FORMAT: "json"
  # MTSP_DATABASE_URL comes from secret.yaml. A job whose pod died runs on another
  # once its lease (seconds) lapses.
  MTSP_LEASE_S: "10"
  # The memory the running solves may hold together, estimated from their sizes;
  # below the container's 1Gi limit (deployment.yaml) with room for the process.
  MTSP_SOLVE_MEMORY_MB: "640"
