# Any replica answers for any job: they all read and write the one PostgreSQL
# database (secret.yaml), so the Service balances every route freely, no affinity.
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
