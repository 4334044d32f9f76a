# Each replica keeps its own jobs in memory, so a job's follow-up calls
# (GET/DELETE /v1/jobs/{id}, /cancel, /events, /solution) must reach the pod that took
# the POST /v1/jobs. ClientIP affinity pins a client to one pod for as long as a
# job lives (MTSP_JOB_TTL_S). POST /v1/solve is stateless and could go anywhere.
apiVersion: v1
kind: Service
metadata:
  name: mtsp
  labels:
    app.kubernetes.io/name: mtsp
    app.kubernetes.io/component: server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: mtsp
    app.kubernetes.io/component: server
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
  sessionAffinity: ClientIP
  sessionAffinityConfig:
    clientIP:
      timeoutSeconds: 3600
