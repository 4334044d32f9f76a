# kubectl apply -k deploy/kubernetes
#
# Kept deliberately plain (a resources list only) so that deploy/check.sh can
# render it without kustomize and validate exactly what kubectl would apply.
# Pick the namespace with `kubectl -n NAME apply -k deploy/kubernetes`.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - configmap.yaml
  - secret.yaml
  - deployment.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml
