#!/usr/bin/env bash
# Static checks of the container and deployment files, for CI machines with no
# Docker engine, kustomize or kubectl: only python3 and pip.
#
#   bash deploy/check.sh
#
# 1. hadolint on the Dockerfile, then the image contract (non-root, EXPOSE 8080,
#    STOPSIGNAL, exec-form HEALTHCHECK with the binary, ...)
# 2. deploy/kubernetes rendered as `kustomize build` would, then
#    kubernetes-validate (strict, offline, bundled schemas) on every rendered
#    manifest for each version in MTSP_K8S_VERSIONS, then policy checks
#    (probes, security context, grace period, session affinity, references)
# 3. deploy/compose.yaml parses and names the image, port 8080, a health check
# 4. openapi-spec-validator on openapi.yaml, if the file exists
#
# Environment: MTSP_CHECK_VENV (default ${TMPDIR:-/tmp}/mtsp-deploy-check-venv,
# reused while deploy/requirements-check.txt is unchanged), MTSP_K8S_VERSIONS
# (default "1.30.0 1.37.0": the oldest cluster the manifests support, preStop
# sleep needs 1.30, and the newest schema bundled).
set -euo pipefail
cd "$(dirname "$0")/.."

VENV="${MTSP_CHECK_VENV:-${TMPDIR:-/tmp}/mtsp-deploy-check-venv}"
K8S_VERSIONS="${MTSP_K8S_VERSIONS:-1.30.0 1.37.0}"
REQS=deploy/requirements-check.txt
FAILED=()

step() { printf '\n== %s\n' "$*"; }
run() {  # run NAME CMD...: record a failure instead of stopping at the first
    local name=$1; shift
    if "$@"; then echo "  -> $name: passed"; else echo "  -> $name: FAILED"; FAILED+=("$name"); fi
}

step "checkers: venv $VENV"
if [[ -x "$VENV/bin/python" ]] && cmp -s "$REQS" "$VENV/.mtsp-requirements"; then
    echo "  reusing it (requirements unchanged)"
else
    rm -rf "$VENV"
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQS"
    cp "$REQS" "$VENV/.mtsp-requirements"
fi
BIN="$VENV/bin"
PY="$BIN/python"
echo "  $("$BIN/hadolint" --version)"
echo "  kubernetes-validate $("$BIN/kubernetes-validate" --version 2>&1 | tail -n1)"
echo "  openapi-spec-validator $("$PY" -c 'import importlib.metadata as m; print(m.version("openapi-spec-validator"))')"

step "Dockerfile: hadolint (fails on any finding, info included)"
run hadolint "$BIN/hadolint" --failure-threshold info Dockerfile
step "Dockerfile: image contract"
run dockerfile-contract "$PY" deploy/check_static.py dockerfile Dockerfile

step "Kubernetes: render deploy/kubernetes/kustomization.yaml"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/mtsp-deploy-check.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
RENDERED="$WORK/rendered.yaml"
if run kustomize-render "$PY" deploy/check_static.py render deploy/kubernetes -o "$RENDERED" \
    && [[ -s "$RENDERED" ]]; then
    for v in $K8S_VERSIONS; do
        step "Kubernetes: kubernetes-validate --strict -k $v (rendered manifests)"
        # Each rendered resource reports on its own line; any error fails the step.
        run "kubernetes-validate-$v" "$BIN/kubernetes-validate" --strict -k "$v" "$RENDERED"
    done
    step "Kubernetes: policy (probes, security, grace, affinity, references)"
    run k8s-policy "$PY" deploy/check_static.py k8s "$RENDERED"
fi

step "Compose: deploy/compose.yaml"
run compose "$PY" deploy/check_static.py compose deploy/compose.yaml

step "OpenAPI: openapi.yaml"
if [[ -f openapi.yaml ]]; then
    run openapi-spec-validator "$BIN/openapi-spec-validator" openapi.yaml
else
    echo "  skipped: openapi.yaml is not in the tree yet"
fi

step "summary"
if ((${#FAILED[@]})); then
    echo "deploy checks FAILED: ${FAILED[*]}"
    exit 1
fi
echo "deploy checks passed"
