# Voluntary disruptions (node drains, upgrades) take at most one pod at a time.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: mtsp
  labels:
    app.kubernetes.io/name: mtsp
    app.kubernetes.io/component: server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: mtsp
      app.kubernetes.io/component: server
