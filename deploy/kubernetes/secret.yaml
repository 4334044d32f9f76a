# Where the replicas keep their jobs: one PostgreSQL database they all share.
# An example with a placeholder: put your own URL in (or create the Secret out of
# band, e.g. `kubectl create secret generic mtsp-database --from-literal=MTSP_DATABASE_URL=...`,
# and drop this file from kustomization.yaml) before applying. The pods read it at start.
apiVersion: v1
kind: Secret
metadata:
  name: mtsp-database
  labels:
    app.kubernetes.io/name: mtsp
    app.kubernetes.io/component: server
type: Opaque
stringData:
  MTSP_DATABASE_URL: "postgres://mtsp:CHANGE-ME@postgres.example.internal:5432/mtsp"
