# Scales on CPU: solves are CPU-bound. Scaling in ends pods, and the jobs kept
# in their memory go with them (running ones get the shutdown grace first), so
# scale-down is slow and one pod at a time.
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
