#!/usr/bin/env python3
"""Static checks of the deployment files, for CI machines without Docker, kustomize or kubectl.

Subcommands (deploy/check.sh runs them all):

  render DIR -o FILE   render DIR/kustomization.yaml as `kustomize build` would, into one
                       multi-document YAML file (only the kustomization features used here are
                       supported; anything else is an error, so the rendering stays faithful)
  k8s FILE             policy checks on the rendered manifests, beyond schema validation: the
                       probes, security context, grace period, affinity and references that
                       issue 5 asks for
  compose FILE         the compose file parses; two or more mtsp replicas (image, port 8080,
                       health check, grace) share one PostgreSQL service they wait for
  dockerfile FILE      the Dockerfile has the instructions the image contract needs

Each check prints what it checked; any failure exits 1.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import yaml

# ---------------------------------------------------------------------------------------------
# reporting

FAILURES: list[str] = []


def ok(msg: str) -> None:
    print(f"  ok    {msg}")


def fail(msg: str) -> None:
    print(f"  FAIL  {msg}")
    FAILURES.append(msg)


def check(cond: bool, msg: str) -> bool:
    (ok if cond else fail)(msg)
    return cond


def finish() -> int:
    if FAILURES:
        print(f"  {len(FAILURES)} check(s) failed")
        return 1
    return 0


# ---------------------------------------------------------------------------------------------
# kustomize rendering

# Keys of kustomization.yaml this renderer implements. Anything else (commonLabels, patches,
# images, generators, ...) is refused rather than silently ignored.
SUPPORTED_KEYS = {"apiVersion", "kind", "resources", "namespace"}

# Kinds kustomize's `namespace:` does not touch (cluster-scoped).
CLUSTER_SCOPED = {
    "Namespace", "ClusterRole", "ClusterRoleBinding", "CustomResourceDefinition",
    "PersistentVolume", "StorageClass", "PriorityClass", "IngressClass", "RuntimeClass",
    "ValidatingWebhookConfiguration", "MutatingWebhookConfiguration", "APIService",
}


class RenderError(Exception):
    pass


def load_kustomization(directory: Path) -> dict:
    for name in ("kustomization.yaml", "kustomization.yml", "Kustomization"):
        path = directory / name
        if path.is_file():
            with path.open() as f:
                doc = yaml.safe_load(f) or {}
            if not isinstance(doc, dict):
                raise RenderError(f"{path}: not a mapping")
            return doc
    raise RenderError(f"{directory}: no kustomization.yaml")


def render(directory: Path) -> list[dict]:
    kust = load_kustomization(directory)
    unknown = sorted(set(kust) - SUPPORTED_KEYS)
    if unknown:
        raise RenderError(
            f"{directory}/kustomization.yaml uses {unknown}, which this renderer does not "
            f"implement; extend deploy/check_static.py or keep the kustomization plain"
        )
    if kust.get("kind", "Kustomization") != "Kustomization":
        raise RenderError(f"{directory}/kustomization.yaml: kind must be Kustomization")
    resources = kust.get("resources") or []
    if not isinstance(resources, list) or not resources:
        raise RenderError(f"{directory}/kustomization.yaml: resources must be a non-empty list")

    out: list[dict] = []
    for entry in resources:
        if not isinstance(entry, str) or "://" in entry or entry.startswith("github.com/"):
            raise RenderError(f"{directory}: unsupported resource entry {entry!r}")
        path = (directory / entry).resolve()
        if path.is_dir():
            out.extend(render(path))
            continue
        if not path.is_file():
            raise RenderError(f"{directory}: resource {entry!r} does not exist")
        with path.open() as f:
            docs = [d for d in yaml.safe_load_all(f) if d is not None]
        for doc in docs:
            if not isinstance(doc, dict):
                raise RenderError(f"{path}: a document is not a mapping")
            for key in ("apiVersion", "kind"):
                if not doc.get(key):
                    raise RenderError(f"{path}: a document has no {key}")
            if not (doc.get("metadata") or {}).get("name"):
                raise RenderError(f"{path}: a {doc['kind']} has no metadata.name")
            out.append(doc)

    namespace = kust.get("namespace")
    if namespace:
        for doc in out:
            if doc["kind"] not in CLUSTER_SCOPED:
                doc["metadata"]["namespace"] = namespace

    seen = set()
    for doc in out:
        group = doc["apiVersion"].rsplit("/", 1)[0] if "/" in doc["apiVersion"] else ""
        key = (group, doc["kind"], doc["metadata"].get("namespace"), doc["metadata"]["name"])
        if key in seen:
            raise RenderError(f"{directory}: duplicate resource {key}")
        seen.add(key)
    return out


def cmd_render(args: argparse.Namespace) -> int:
    directory = Path(args.directory)
    try:
        docs = render(directory)
    except (RenderError, yaml.YAMLError) as e:
        fail(f"render {directory}: {e}")
        return finish()
    with open(args.output, "w") as f:
        yaml.safe_dump_all(docs, f, sort_keys=False, default_flow_style=False)
    for doc in docs:
        ok(f"rendered {doc['apiVersion']} {doc['kind']}/{doc['metadata']['name']}")
    ok(f"{len(docs)} resources from {directory}/kustomization.yaml -> {args.output}")
    return finish()


# ---------------------------------------------------------------------------------------------
# Kubernetes policy checks

def duration_s(value) -> float | None:
    """'45s', '1m30s', '2m', 45 -> seconds (compose durations)."""
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        return None
    parts = re.findall(r"(\d+(?:\.\d+)?)(us|ms|s|m|h)", value.strip())
    if not parts or "".join(n + u for n, u in parts) != value.strip():
        return None
    scale = {"us": 1e-6, "ms": 1e-3, "s": 1, "m": 60, "h": 3600}
    return sum(float(n) * scale[u] for n, u in parts)


def mebibytes(value) -> float | None:
    """'1Gi', '512Mi', '1G' -> MiB (Kubernetes quantities, the suffixes used here)."""
    m = re.fullmatch(r"(\d+(?:\.\d+)?)(Ki|Mi|Gi|K|M|G)?", str(value or "").strip())
    if not m:
        return None
    scale = {None: 2**-20, "Ki": 2**-10, "Mi": 1, "Gi": 2**10,
             "K": 1e3 / 2**20, "M": 1e6 / 2**20, "G": 1e9 / 2**20}
    return float(m.group(1)) * scale[m.group(2)]


def selector_matches(selector: dict, labels: dict) -> bool:
    return bool(selector) and all(labels.get(k) == v for k, v in selector.items())


def cmd_k8s(args: argparse.Namespace) -> int:
    with open(args.file) as f:
        docs = [d for d in yaml.safe_load_all(f) if d]
    by_kind: dict[str, list[dict]] = {}
    for d in docs:
        by_kind.setdefault(d["kind"], []).append(d)

    def one(kind: str, api: str) -> dict | None:
        items = by_kind.get(kind, [])
        if not check(len(items) == 1, f"exactly one {kind} (found {len(items)})"):
            return None
        check(items[0]["apiVersion"] == api, f"{kind} uses {api}")
        return items[0]

    dep = one("Deployment", "apps/v1")
    svc = one("Service", "v1")
    hpa = one("HorizontalPodAutoscaler", "autoscaling/v2")
    pdb = one("PodDisruptionBudget", "policy/v1")
    cm = one("ConfigMap", "v1")
    secret = one("Secret", "v1")

    settings = (cm or {}).get("data") or {}
    if cm:
        for key in ("MTSP_LISTEN", "MTSP_WORKERS", "MTSP_QUEUE_CAPACITY", "MTSP_JOB_TTL_S",
                    "MTSP_MAX_BODY_BYTES", "MTSP_MAX_TIME_LIMIT_S", "MTSP_SYNC_MAX_TASKS",
                    "MTSP_SHUTDOWN_GRACE_S", "MTSP_LOG_FORMAT"):
            check(key in settings, f"ConfigMap sets {key}")
        check(all(k.startswith("MTSP_") for k in settings), "ConfigMap holds only MTSP_* keys")
        check(settings.get("MTSP_LISTEN") == "0.0.0.0:8080", "MTSP_LISTEN is 0.0.0.0:8080")
        check(settings.get("MTSP_LOG_FORMAT") == "json", "MTSP_LOG_FORMAT is json")
        check("MTSP_DATABASE_URL" not in settings,
              "ConfigMap does not hold MTSP_DATABASE_URL (it carries a password: the Secret does)")
    if secret:
        secret_keys = set((secret.get("stringData") or {})) | set((secret.get("data") or {}))
        check("MTSP_DATABASE_URL" in secret_keys, "Secret holds MTSP_DATABASE_URL")
        url = str((secret.get("stringData") or {}).get("MTSP_DATABASE_URL", "postgres://"))
        check(url.startswith(("postgres://", "postgresql://")),
              "the Secret's MTSP_DATABASE_URL is a PostgreSQL URL (replicas share it)")

    if dep:
        tmpl = dep["spec"]["template"]
        pod = tmpl["spec"]
        labels = tmpl["metadata"].get("labels") or {}
        check(selector_matches(dep["spec"]["selector"].get("matchLabels") or {}, labels),
              "Deployment selector matches its pod template labels")
        ann = tmpl["metadata"].get("annotations") or {}
        check(ann.get("prometheus.io/scrape") == "true"
              and ann.get("prometheus.io/port") == "8080"
              and ann.get("prometheus.io/path") == "/metrics",
              "pod template has Prometheus scrape annotations (port 8080, /metrics)")
        containers = pod.get("containers") or []
        check(len(containers) == 1, "one container")
        c = containers[0] if containers else {}
        check(any(p.get("containerPort") == 8080 for p in c.get("ports") or []),
              "container port 8080")

        def probe_path(name: str) -> str | None:
            return ((c.get(name) or {}).get("httpGet") or {}).get("path")

        check(probe_path("readinessProbe") == "/readyz", "readiness probe GET /readyz")
        check(probe_path("livenessProbe") == "/healthz", "liveness probe GET /healthz")

        res = c.get("resources") or {}
        for part in ("requests", "limits"):
            check({"cpu", "memory"} <= set(res.get(part) or {}), f"resources.{part} cpu+memory")

        db_refs = [((e.get("valueFrom") or {}).get("secretKeyRef") or {})
                   for e in c.get("env") or [] if e.get("name") == "MTSP_DATABASE_URL"]
        check(secret is not None and len(db_refs) == 1
              and db_refs[0].get("name") == secret["metadata"]["name"]
              and db_refs[0].get("key") == "MTSP_DATABASE_URL",
              "container takes MTSP_DATABASE_URL from the Secret (secretKeyRef)")
        limit = mebibytes((res.get("limits") or {}).get("memory"))
        budget = float(settings.get("MTSP_SOLVE_MEMORY_MB", "640"))
        check(limit is not None and budget < limit,
              f"MTSP_SOLVE_MEMORY_MB ({budget:g}) < the memory limit ({limit} MiB)")

        refs = [e["configMapRef"]["name"] for e in c.get("envFrom") or [] if "configMapRef" in e]
        check(cm is not None and cm["metadata"]["name"] in refs,
              "container envFrom references the ConfigMap")

        grace = pod.get("terminationGracePeriodSeconds")
        shutdown = float(settings.get("MTSP_SHUTDOWN_GRACE_S", "30"))
        pre_stop = (((c.get("lifecycle") or {}).get("preStop") or {}).get("sleep") or {})
        pause = float(pre_stop.get("seconds", 0))
        check(isinstance(grace, int) and grace > shutdown + pause,
              f"terminationGracePeriodSeconds ({grace}) > preStop pause ({pause:g}) + "
              f"MTSP_SHUTDOWN_GRACE_S ({shutdown:g})")

        psc = pod.get("securityContext") or {}
        csc = c.get("securityContext") or {}

        def either(key):
            return csc.get(key, psc.get(key))

        check(either("runAsNonRoot") is True, "runAsNonRoot: true")
        check(either("runAsUser") != 0,
              "not running as uid 0")
        check(csc.get("readOnlyRootFilesystem") is True, "readOnlyRootFilesystem: true")
        check(csc.get("allowPrivilegeEscalation") is False, "allowPrivilegeEscalation: false")
        check("ALL" in ((csc.get("capabilities") or {}).get("drop") or []),
              "capabilities drop ALL")
        check((either("seccompProfile") or {}).get("type") == "RuntimeDefault",
              "seccompProfile RuntimeDefault")

        if svc:
            spec = svc["spec"]
            check(spec.get("type", "ClusterIP") == "ClusterIP", "Service type ClusterIP")
            check(selector_matches(spec.get("selector") or {}, labels),
                  "Service selector matches the pods")
            port_ok = False
            for p in spec.get("ports") or []:
                target = p.get("targetPort")
                named = {cp.get("name"): cp.get("containerPort") for cp in c.get("ports") or []}
                if p.get("port") == 80 and (target == 8080 or named.get(target) == 8080):
                    port_ok = True
            check(port_ok, "Service port 80 -> container 8080")
            check(spec.get("sessionAffinity", "None") == "None",
                  "Service has no session affinity (any replica answers for any job)")
        if hpa:
            ref = hpa["spec"]["scaleTargetRef"]
            check(ref.get("kind") == "Deployment" and ref.get("name") == dep["metadata"]["name"],
                  "HPA targets the Deployment")
            check(any(m.get("type") == "Resource" and m["resource"]["name"] == "cpu"
                      for m in hpa["spec"].get("metrics") or []), "HPA scales on CPU")
            check(hpa["spec"].get("minReplicas", 1) <= hpa["spec"]["maxReplicas"],
                  "HPA minReplicas <= maxReplicas")
        if pdb:
            check(selector_matches(pdb["spec"]["selector"].get("matchLabels") or {}, labels),
                  "PDB selector matches the pods")
    return finish()


# ---------------------------------------------------------------------------------------------
# compose

def cmd_compose(args: argparse.Namespace) -> int:
    path = Path(args.file)
    try:
        with path.open() as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as e:
        fail(f"{path} parses as YAML: {e}")
        return finish()
    ok(f"{path} parses as YAML")
    services = (doc or {}).get("services") or {}
    if not check("mtsp" in services, "service 'mtsp' defined"):
        return finish()
    replicas = {name: svc for name, svc in services.items()
                if str((svc or {}).get("image", "")).split(":")[0].endswith("mtsp")}
    check(len(replicas) >= 2, f"two or more mtsp replicas ({sorted(replicas)})")
    urls = set()
    hosts = []
    for name, s in replicas.items():
        print(f"  -- replica {name}")
        check_compose_replica(path, name, s, services)
        env = compose_env(s)
        url = str(env.get("MTSP_DATABASE_URL") or "")
        urls.add(url)
        hosts.append(published_host_port(s))
    check(len(urls) == 1 and next(iter(urls)).startswith(("postgres://", "postgresql://")),
          "the replicas share one PostgreSQL MTSP_DATABASE_URL")
    check(None not in hosts and len(set(hosts)) == len(hosts),
          f"each replica publishes container port 8080 on a host port of its own ({hosts})")
    check(8080 in hosts, "one replica publishes host port 8080")
    url = next(iter(urls)) if len(urls) == 1 else ""
    db_host = re.sub(r"^[a-z]+://(?:[^@/]*@)?([^:/?]+).*$", r"\1", url)
    db = services.get(db_host)
    if check(db is not None, f"the database host {db_host!r} is a compose service"):
        check(str(db.get("image", "")).split(":")[0] == "postgres",
              f"{db_host} runs the postgres image")
        hc = db.get("healthcheck") or {}
        check("pg_isready" in (hc.get("test") or []), f"{db_host} has a pg_isready health check")
        for name, s in replicas.items():
            dep = (s.get("depends_on") or {})
            cond = (dep.get(db_host) or {}).get("condition") if isinstance(dep, dict) else None
            check(cond == "service_healthy",
                  f"{name} waits for {db_host} to be healthy (depends_on)")
    return finish()


def compose_env(s: dict) -> dict:
    env = s.get("environment") or {}
    if isinstance(env, list):
        env = dict(e.split("=", 1) if "=" in e else (e, None) for e in env)
    return env


def published_host_port(s: dict) -> int | None:
    """The host port a service publishes container port 8080 on, or None."""
    for p in s.get("ports") or []:
        if isinstance(p, dict):
            if str(p.get("target")) == "8080" and p.get("published") is not None:
                return int(p["published"])
        else:
            parts = str(p).split("/")[0].split(":")
            if parts[-1] == "8080" and len(parts) >= 2:
                return int(parts[-2])
    return None


def check_compose_replica(path: Path, name: str, s: dict, services: dict) -> None:
    image = s.get("image", "")
    check(isinstance(image, str) and image.split(":")[0].endswith("mtsp"),
          f"names the image ({image!r})")
    build = s.get("build")
    context = build if isinstance(build, str) else (build or {}).get("context")
    dockerfile = "Dockerfile" if isinstance(build, str) else (build or {}).get("dockerfile",
                                                                               "Dockerfile")
    if check(context is not None, f"builds from a context ({context!r})"):
        check((path.parent / context / dockerfile).is_file(),
              f"build context {context!r} holds {dockerfile}")

    hc = s.get("healthcheck") or {}
    test = hc.get("test")
    check(bool(test) and not hc.get("disable") and test != ["NONE"], "has a healthcheck")
    check(isinstance(test, list) and "healthcheck" in test and test[0] in ("CMD",),
          f"healthcheck runs the binary in exec form ({test!r})")

    env = compose_env(s)
    check(str(env.get("MTSP_LISTEN")) == "0.0.0.0:8080", "MTSP_LISTEN=0.0.0.0:8080")
    shutdown = float(env.get("MTSP_SHUTDOWN_GRACE_S") or 30)
    grace = duration_s(s.get("stop_grace_period", "10s"))
    check(grace is not None and grace > shutdown,
          f"stop_grace_period ({s.get('stop_grace_period')}) > MTSP_SHUTDOWN_GRACE_S "
          f"({shutdown:g} s)")


# ---------------------------------------------------------------------------------------------
# Dockerfile contract (hadolint lints style; this checks the image contract)

def cmd_dockerfile(args: argparse.Namespace) -> int:
    text = Path(args.file).read_text()
    # join continuation lines, drop comments
    lines = []
    for raw in re.sub(r"\\\n", " ", text).splitlines():
        raw = raw.strip()
        if raw and not raw.startswith("#"):
            lines.append(raw)
    instr = [(ln.split(None, 1)[0].upper(), ln.split(None, 1)[1] if " " in ln else "")
             for ln in lines]
    froms = [a for i, a in instr if i == "FROM"]
    check(len(froms) >= 2, f"multi-stage ({len(froms)} FROM)")
    check(bool(froms) and froms[0].startswith("rust:"), "builds in the official rust image")
    check(bool(froms) and re.match(r"(gcr\.io/distroless/|debian:\S*slim)", froms[-1]) is not None,
          f"runs in distroless or slim Debian ({froms[-1] if froms else None})")
    # the last stage's instructions
    last = len(instr) - 1 - [i for i, _ in instr][::-1].index("FROM")
    final = instr[last:]

    def has(name: str, pred=lambda a: True) -> bool:
        return any(i == name and pred(a) for i, a in final)

    check(has("USER", lambda a: a.split(":")[0] not in ("root", "0")), "non-root USER")
    check(has("EXPOSE", lambda a: "8080" in a.split()), "EXPOSE 8080")
    check(has("ENV", lambda a: "MTSP_LISTEN=0.0.0.0:8080" in a), "ENV MTSP_LISTEN=0.0.0.0:8080")
    check(has("STOPSIGNAL", lambda a: a.strip() == "SIGTERM"), "STOPSIGNAL SIGTERM")
    check(has("HEALTHCHECK", lambda a: re.search(r'CMD\s+\[\s*"[^"]*mtsp",\s*"healthcheck"', a)
              is not None), "HEALTHCHECK runs `mtsp healthcheck` in exec form")
    check(not re.search(r"\bcurl\b|\bwget\b", " ".join(a for _, a in final)),
          "runtime stage uses no curl/wget")
    check(has("ENTRYPOINT", lambda a: a.strip() == '["/usr/local/bin/mtsp"]'),
          'ENTRYPOINT ["/usr/local/bin/mtsp"]')
    check(has("CMD", lambda a: a.strip() == '["serve"]'), 'CMD ["serve"]')
    deps = re.search(r"^COPY\s+Cargo\.toml\s+Cargo\.lock", text, re.M)
    srcs = re.search(r"^COPY\s+(\.|src/?)\s", text, re.M)
    check(bool(deps and srcs and deps.start() < srcs.start()),
          "dependencies build in their own layer before the sources are copied")

    ignore = Path(args.file).with_name(".dockerignore")
    if check(ignore.is_file(), ".dockerignore exists"):
        pats = {ln.strip().rstrip("/") for ln in ignore.read_text().splitlines()
                if ln.strip() and not ln.startswith("#")}
        check("target" in pats or "/target" in pats, ".dockerignore keeps target/ out")
        check(".git" in pats, ".dockerignore keeps .git out")
    return finish()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("render")
    r.add_argument("directory")
    r.add_argument("-o", "--output", required=True)
    r.set_defaults(fn=cmd_render)
    for name, fn in (("k8s", cmd_k8s), ("compose", cmd_compose), ("dockerfile", cmd_dockerfile)):
        p = sub.add_parser(name)
        p.add_argument("file")
        p.set_defaults(fn=fn)
    args = ap.parse_args()
    return args.fn(args)


if __name__ == "__main__":
    sys.exit(main())
