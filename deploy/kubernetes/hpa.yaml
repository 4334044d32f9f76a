# Scales on CPU: solves are CPU-bound. Scaling in ends pods: their running jobs
# get the shutdown grace, then go back to the shared queue and run on another pod
# (from the start), so scale-down is still slow and one pod at a time.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: mtsp
  labels:
    app.kubernetes.io/name: mtsp
    app.kubernetes.io/component: server
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: mtsp
  minReplicas: 2
  maxReplicas: 6
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 600
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
