"""k8s/ manifests and cluster/ launcher configs: strict schemas and deployment policy (fast).

KubeRay kinds are validated against the vendored CRDs in tests/cluster/data/kuberay-crds/
(made strict, see gw_k8s_schemas),
core kinds against kubernetes-validate's strict Kubernetes schemas, and the launcher configs
with Ray's own `ray up` validation (prepare_config + validate_config, offline).
"""

from __future__ import annotations

import copy
import re
from pathlib import Path

import pytest
import yaml

import gw_k8s_schemas as k8s

REPO = k8s.REPO_ROOT
CLUSTER_CONFIGS = sorted((REPO / "cluster").glob("*.yaml"))


def test_the_kuberay_crds_are_vendored():
    for name in k8s.CRD_FILES.values():
        assert (k8s.CRD_DIR / name).is_file(), f"{k8s.CRD_DIR / name} is missing"


def _docs_of_kind(kind: str) -> list[dict]:
    return [d for _, d in k8s.all_documents() if d["kind"] == kind]


def _one(kind: str) -> dict:
    docs = _docs_of_kind(kind)
    assert len(docs) == 1, f"expected one {kind} in k8s/, found {len(docs)}"
    return docs[0]


# --------------------------------------------------------------------------- schemas


def test_k8s_dir_has_the_required_kinds():
    kinds = sorted(d["kind"] for _, d in k8s.all_documents())
    for kind in ["RayCluster", "RayJob", "Deployment", "Service", "PersistentVolumeClaim"]:
        assert kind in kinds, f"k8s/ lacks a {kind}"


@pytest.mark.parametrize(
    "path_and_index",
    [(p, i) for p in k8s.manifest_files() for i, _ in enumerate(k8s.load_documents(p))],
    ids=lambda pi: f"{pi[0].name}#{pi[1]}",
)
def test_manifest_validates_strictly(path_and_index):
    path, index = path_and_index
    doc = k8s.load_documents(path)[index]
    pytest.importorskip(
        "kubernetes_validate",
        reason="core Kubernetes schemas come from PyPI's kubernetes-validate: pip install kubernetes-validate",
    )
    errors = k8s.validation_errors(doc)
    assert not errors, f"{path.name} {doc['kind']}/{doc['metadata'].get('name')}:\n" + "\n".join(errors)


def _set(doc: dict, dotted: str, key: str, value) -> dict:
    doc = copy.deepcopy(doc)
    node = doc
    for part in dotted.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    node[key] = value
    return doc


@pytest.mark.parametrize(
    "kind,where,key",
    [
        ("RayCluster", "spec.workerGroupSpecs.0", "maxReplica"),  # maxReplicas
        ("RayCluster", "spec.headGroupSpec.template.spec.containers.0.securityContext", "privilgd"),
        ("RayCluster", "spec", "enableInTreeAutoscale"),
        ("RayCluster", "metadata", "lables"),
        ("RayJob", "spec", "entryPoint"),  # entrypoint
        ("RayJob", "spec.submitterPodTemplate.spec.containers.0.resources", "limit"),
    ],
)
def test_misspelled_key_in_kuberay_kind_fails(kind, where, key):
    doc = _set(_one(kind), where, key, 3)
    errors = k8s.validation_errors(doc)
    assert any(f"'{key}' was unexpected" in e for e in errors), errors


@pytest.mark.parametrize(
    "where,key",
    [("spec.template.spec.containers.0", "resource"), ("spec", "replica"), ("metadata", "namespaces")],
)
def test_misspelled_key_in_core_kind_fails(where, key):
    pytest.importorskip("kubernetes_validate", reason="pip install kubernetes-validate")
    doc = _set(_one("Deployment"), where, key, {})
    errors = k8s.validation_errors(doc)
    assert any(f"'{key}' was unexpected" in e for e in errors), errors


def test_wrong_type_and_enum_in_kuberay_kind_fail():
    assert k8s.validation_errors(_set(_one("RayCluster"), "spec.workerGroupSpecs.0", "maxReplicas", "eight"))
    assert k8s.validation_errors(_set(_one("RayCluster"), "spec.authOptions", "mode", "password"))


def test_strictness_injection_respects_preserve_unknown_fields():
    schema = {
        "type": "object",
        "properties": {
            "free": {"type": "object", "x-kubernetes-preserve-unknown-fields": True},
            "labels": {"type": "object", "additionalProperties": {"type": "string"}},
            "fixed": {"type": "object", "properties": {"a": {"type": "integer"}}},
        },
    }
    strict = k8s.make_strict(schema)
    assert strict["additionalProperties"] is False
    assert "additionalProperties" not in strict["properties"]["free"]
    assert strict["properties"]["labels"]["additionalProperties"] == {"type": "string"}
    assert strict["properties"]["fixed"]["additionalProperties"] is False
    assert "additionalProperties" not in schema  # the CRD itself is left alone


# --------------------------------------------------------------------------- policy

_CONTAINER_LISTS = ("containers", "initContainers")


def _containers(pod_spec: dict):
    for field in _CONTAINER_LISTS:
        yield from pod_spec.get(field, []) or []


def test_every_pod_runs_as_non_root_and_unprivileged():
    specs = [(p, d, path, spec) for p, d in k8s.all_documents() for path, spec in k8s.pod_specs(d)]
    # head, cpu, gpu, submitter, mlflow
    assert len(specs) >= 5, [s[2] for s in specs]
    for file, doc, path, spec in specs:
        where = f"{file.name} {doc['kind']} {path}"
        pod_sc = spec.get("securityContext", {})
        assert pod_sc.get("runAsNonRoot") is True, f"{where}: set securityContext.runAsNonRoot: true"
        assert pod_sc.get("runAsUser", 1) != 0, f"{where}: runAsUser 0 is root"
        for flag in ("hostNetwork", "hostPID", "hostIPC"):
            assert not spec.get(flag), f"{where}: {flag} must not be set"
        for volume in spec.get("volumes", []) or []:
            assert "hostPath" not in volume, f"{where}: hostPath volume {volume['name']}"
        for c in _containers(spec):
            sc = c.get("securityContext", {})
            assert sc.get("privileged") is not True, f"{where} {c['name']}: privileged"
            assert sc.get("allowPrivilegeEscalation") is False, f"{where} {c['name']}: set allowPrivilegeEscalation: false"
            assert "ALL" in sc.get("capabilities", {}).get("drop", []), f"{where} {c['name']}: drop ALL capabilities"
            assert not sc.get("capabilities", {}).get("add"), f"{where} {c['name']}: adds capabilities"
            assert sc.get("runAsUser", 1) != 0, f"{where} {c['name']}: runAsUser 0"


_QUANTITY = re.compile(r"^([0-9.]+)([a-zA-Z]*)$")
_SUFFIX = {"": 1, "m": 1e-3, "Ki": 2**10, "Mi": 2**20, "Gi": 2**30, "Ti": 2**40, "k": 1e3, "M": 1e6, "G": 1e9}


def _quantity(value) -> float:
    m = _QUANTITY.match(str(value))
    assert m and m.group(2) in _SUFFIX, f"unparsable quantity {value!r}"
    return float(m.group(1)) * _SUFFIX[m.group(2)]


def test_every_container_has_requests_and_limits():
    seen = 0
    for file, doc in k8s.all_documents():
        resource_sets = [(f"{path} {c['name']}", c.get("resources", {})) for path, spec in k8s.pod_specs(doc) for c in _containers(spec)]
        if doc["kind"] == "RayCluster":
            resource_sets.append(("spec.autoscalerOptions", doc["spec"]["autoscalerOptions"].get("resources", {})))
        for where, res in resource_sets:
            seen += 1
            for kind in ("requests", "limits"):
                for name in ("cpu", "memory"):
                    assert name in res.get(kind, {}), f"{file.name} {where}: set resources.{kind}.{name}"
            for name, limit in res["limits"].items():
                request = res["requests"].get(name)
                if request is not None:
                    assert _quantity(request) <= _quantity(limit), f"{file.name} {where}: {name} request > limit"
    assert seen >= 6


_SECRETISH = re.compile(r"(TOKEN|SECRET|PASSWORD|PASSWD|CREDENTIAL|API_?KEY|ACCESS_?KEY)", re.I)
_SECRET_VALUES = [
    re.compile(r"AKIA[0-9A-Z]{16}"),  # AWS access key id
    re.compile(r"-----BEGIN [A-Z ]*PRIVATE KEY-----"),
    re.compile(r"(?i)://[^/\s:@]+:[^/\s@]+@"),  # user:password@ in a URI
]


def test_no_secrets_inline():
    for file, doc in k8s.all_documents():
        assert doc["kind"] != "Secret", f"{file.name}: a Secret manifest puts its data in git"
        for path, node in k8s.walk(doc):
            if isinstance(node, dict) and "name" in node and "value" in node and _SECRETISH.search(str(node["name"])):
                raise AssertionError(f"{file.name} {path}: env {node['name']} has an inline value; use valueFrom.secretKeyRef")
            if isinstance(node, str):
                for pattern in _SECRET_VALUES:
                    assert not pattern.search(node), f"{file.name} {path}: looks like a credential"
        if doc["kind"] == "ConfigMap":
            for key in doc.get("data", {}):
                assert not _SECRETISH.search(key), f"{file.name}: ConfigMap key {key} belongs in a Secret"
    text = "\n".join(p.read_text() for p in k8s.manifest_files())
    assert "redisPassword" not in text


def test_raycluster_shape():
    rc = _one("RayCluster")
    spec = rc["spec"]
    import ray

    assert spec["rayVersion"] == ray.__version__, "rayVersion must match the project's Ray"
    assert spec["authOptions"]["mode"] == "token"
    assert spec["enableInTreeAutoscaling"] is True
    assert spec["headGroupSpec"]["rayStartParams"].get("num-cpus") == "0"
    groups = {g["groupName"]: g for g in spec["workerGroupSpecs"]}
    cpu = groups["cpu"]
    assert 0 <= cpu["minReplicas"] <= cpu["replicas"] <= cpu["maxReplicas"] and cpu["maxReplicas"] > cpu["minReplicas"]
    gpu_groups = [g for g in groups.values() if any("nvidia.com/gpu" in c["resources"].get("limits", {}) for c in g["template"]["spec"]["containers"])]
    assert len(gpu_groups) == 1, "one optional GPU worker group"
    assert gpu_groups[0]["minReplicas"] == 0, "the GPU group is optional: minReplicas 0"
    for c in cpu["template"]["spec"]["containers"]:
        assert "nvidia.com/gpu" not in c["resources"]["limits"]
    images = {c["image"] for _, d in k8s.all_documents() for _, s in k8s.pod_specs(d) for c in _containers(s)}
    for image in images:
        assert not image.endswith(":latest") and ":" in image, f"pin image tag: {image}"


def test_rayjob_runs_an_existing_experiment_on_the_cluster_and_logs_to_mlflow():
    job = _one("RayJob")["spec"]
    rc = _one("RayCluster")
    assert job["clusterSelector"] == {"ray.io/cluster": rc["metadata"]["name"]}
    assert job["shutdownAfterJobFinishes"] is False, "KubeRay forbids shutdown with clusterSelector"
    m = re.search(r"gustwind train (\S+\.ya?ml)", job["entrypoint"])
    assert m, f"entrypoint must run `gustwind train experiments/X.yaml`: {job['entrypoint']}"
    assert (REPO / m.group(1)).is_file(), f"the RayJob's experiment {m.group(1)} does not exist"
    workdir = re.search(r"cd (\S+)", job["entrypoint"]).group(1)
    dockerfile = (REPO / "k8s" / "Dockerfile").read_text()
    assert f"WORKDIR {workdir}" in dockerfile, "entrypoint's cd must be the image's WORKDIR"
    env = yaml.safe_load(job["runtimeEnvYAML"])["env_vars"]
    svc = _one("Service")
    uri = f"http://{svc['metadata']['name']}:{svc['spec']['ports'][0]['port']}"
    assert env["MLFLOW_TRACKING_URI"] == uri
    assert _one("ConfigMap")["data"]["MLFLOW_TRACKING_URI"] == uri


def test_every_ray_pod_mounts_the_shared_runs_volume_and_the_job_stores_there():
    pvc = next(d for d in _docs_of_kind("PersistentVolumeClaim") if d["metadata"]["name"] == "gustwind-runs")
    assert pvc["spec"]["accessModes"] == ["ReadWriteMany"], "trials on several pods share it"
    cluster = _one("RayCluster")["spec"]
    groups = [cluster["headGroupSpec"]] + cluster["workerGroupSpecs"]
    mounts = set()
    for group in groups:
        pod = group["template"]["spec"]
        volumes = {v["name"]: v for v in pod["volumes"]}
        for container in pod["containers"]:
            for m in container["volumeMounts"]:
                claim = volumes[m["name"]].get("persistentVolumeClaim", {}).get("claimName")
                if claim == "gustwind-runs":
                    mounts.add(m["mountPath"])
                    break
            else:
                raise AssertionError(f"{container['name']} does not mount the gustwind-runs volume")
    assert len(mounts) == 1, f"one mount path on every pod, got {mounts}"
    entrypoint = _one("RayJob")["spec"]["entrypoint"]
    assert f"--storage {mounts.pop()}" in entrypoint


def test_mlflow_service_deployment_and_volume_are_wired():
    dep, svc = _one("Deployment"), _one("Service")
    pvc = next(d for d in _docs_of_kind("PersistentVolumeClaim") if d["metadata"]["name"] == "mlflow-data")
    pod = dep["spec"]["template"]
    assert dep["spec"]["selector"]["matchLabels"].items() <= pod["metadata"]["labels"].items()
    assert svc["spec"]["selector"].items() <= pod["metadata"]["labels"].items()
    claims = [v["persistentVolumeClaim"]["claimName"] for v in pod["spec"]["volumes"] if "persistentVolumeClaim" in v]
    assert claims == [pvc["metadata"]["name"]]
    args = " ".join(pod["spec"]["containers"][0]["args"])
    mount = next(m["mountPath"] for m in pod["spec"]["containers"][0]["volumeMounts"] if m["name"] == "data")
    assert f"sqlite:///{mount}/" in args, "the run store must live on the persistent volume"
    container_port = pod["spec"]["containers"][0]["ports"][0]
    assert svc["spec"]["ports"][0]["targetPort"] in (container_port["name"], container_port["containerPort"])
    assert f"--port={container_port['containerPort']}" in args
    assert svc["metadata"]["name"] + ":*" in args, "MLflow 3 rejects Host headers it does not allow"


def test_kustomization_lists_every_manifest():
    kust = yaml.safe_load((REPO / "k8s" / "kustomization.yaml").read_text())
    allowed = {"apiVersion", "kind", "namespace", "labels", "resources", "images", "commonAnnotations", "patches", "configMapGenerator"}
    assert set(kust) <= allowed, f"unexpected kustomization keys {set(kust) - allowed}"
    assert kust["kind"] == "Kustomization"
    assert sorted(kust["resources"]) == sorted(p.name for p in k8s.manifest_files())
    namespaces = [d["metadata"]["name"] for d in _docs_of_kind("Namespace")]
    assert kust["namespace"] in namespaces
    for _, d in k8s.all_documents():
        assert "namespace" not in d["metadata"], "the kustomization sets the namespace"
    image_names = {i["name"] for i in kust["images"]}
    used = {c["image"].split(":")[0] for _, d in k8s.all_documents() for _, s in k8s.pod_specs(d) for c in _containers(s)}
    assert used <= image_names, f"images not overridable by kustomize: {used - image_names}"


def test_dockerfile_builds_a_non_root_image_with_the_project():
    text = (REPO / "k8s" / "Dockerfile").read_text()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    base = next(ln for ln in lines if ln.startswith("FROM ")).split()[1]
    assert ":" in base and not base.endswith(":latest"), f"pin the base image: {base}"
    users = [ln.split()[1] for ln in lines if ln.startswith("USER ")]
    assert users and users[-1].split(":")[0] not in ("0", "root"), "the image must end as a non-root USER"
    uid = users[-1].split(":")[0]
    for _, doc in k8s.all_documents():
        for _, spec in k8s.pod_specs(doc):
            assert str(spec["securityContext"]["runAsUser"]) == uid
    assert '"torch==2.13.0"' in text, "same torch pin as the venv"
    import tomllib

    packages = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]["include"]
    for pkg in packages:
        assert f"COPY {pkg.rstrip('*')}/" in text, f"the image must contain the {pkg} package"
    assert "COPY experiments/" in text and "pip install --no-cache-dir ." in text


# --------------------------------------------------------------------------- cluster/ launcher configs


def _launcher(path: Path) -> dict:
    return yaml.safe_load(path.read_text())


def test_both_launcher_configs_exist():
    providers = {p.name: _launcher(p)["provider"]["type"] for p in CLUSTER_CONFIGS}
    assert "local" in providers.values() and "aws" in providers.values(), providers


@pytest.mark.parametrize("path", CLUSTER_CONFIGS, ids=lambda p: p.name)
def test_launcher_config_passes_ray_up_validation(path):
    from ray.autoscaler._private.util import prepare_config, validate_config

    validate_config(prepare_config(_launcher(path)))


@pytest.mark.parametrize("path", CLUSTER_CONFIGS, ids=lambda p: p.name)
def test_launcher_config_misspelled_key_fails(path):
    import jsonschema
    from ray.autoscaler._private.util import prepare_config, validate_config

    config = _launcher(path)
    config["setup_command"] = config.pop("setup_commands")
    with pytest.raises(jsonschema.ValidationError, match="setup_command"):
        validate_config(prepare_config(config))


_RAY_CMD = re.compile(r"(^|[;&|]\s*|\s)(\S*/)?ray\s+(start|stop|job|submit|status)\b")


@pytest.mark.parametrize("path", CLUSTER_CONFIGS, ids=lambda p: p.name)
def test_launcher_config_sets_one_ray_auth_mode_everywhere(path):
    text = path.read_text()
    modes = set(re.findall(r"RAY_AUTH_MODE=(\w+)", text))
    assert len(modes) == 1, f"{path.name}: RAY_AUTH_MODE set to {modes or 'nothing'}; use one value"
    (mode,) = modes
    config = _launcher(path)
    commands = [c for key in ("head_start_ray_commands", "worker_start_ray_commands") for c in config[key]]
    ray_segments = [seg for c in commands for seg in re.split(r"[;&|]+", c) if _RAY_CMD.search(" " + seg)]
    assert len(ray_segments) >= 4
    for segment in ray_segments:
        assert re.search(rf"RAY_AUTH_MODE={mode}\s+(\S*/)?ray\s", segment), (
            f"{path.name}: `{segment.strip()}` must set RAY_AUTH_MODE={mode}"
        )
    if config.get("docker", {}).get("image"):
        assert f"--env RAY_AUTH_MODE={mode}" in config["docker"]["run_options"]
    if mode == "token":
        mounted = {k.rstrip("/") for k in config["file_mounts"]}
        assert "~/.ray/auth_token" in mounted, f"{path.name}: every node needs the cluster's token file"


@pytest.mark.parametrize("path", CLUSTER_CONFIGS, ids=lambda p: p.name)
def test_launcher_config_installs_the_project(path):
    config = _launcher(path)
    assert config["file_mounts"].get("~/gustwind") == ".", "the repository goes to ~/gustwind"
    assert any(re.search(r"pip install .*-e ~/gustwind\b", c) for c in config["setup_commands"])
    assert any("torch==2.13.0" in c for c in config["setup_commands"]), "pin torch like the venv"
    assert ".venv" in config["rsync_exclude"]


def test_aws_config_has_cpu_and_optional_gpu_workers_with_bounds():
    config = _launcher(REPO / "cluster" / "aws.yaml")
    types = config["available_node_types"]
    head = types[config["head_node_type"]]
    assert head["resources"].get("CPU") == 0, "env runners and learners belong on workers"
    workers = {name: t for name, t in types.items() if name != config["head_node_type"]}
    cpu = [t for t in workers.values() if not t["resources"].get("GPU")]
    gpu = [t for t in workers.values() if t["resources"].get("GPU")]
    assert cpu and gpu
    for t in workers.values():
        assert 0 <= t["min_workers"] <= t["max_workers"]
    assert all(t["min_workers"] == 0 for t in gpu), "the GPU type is optional"
    assert sum(t["min_workers"] for t in workers.values()) <= config["max_workers"]
    assert max(t["max_workers"] for t in cpu) > min(t["min_workers"] for t in cpu), "CPU workers autoscale"


def test_onprem_config_lists_head_and_worker_machines():
    config = _launcher(REPO / "cluster" / "onprem.yaml")
    provider = config["provider"]
    assert provider["type"] == "local"
    workers = provider["worker_ips"]
    assert workers and len(set(workers)) == len(workers) and provider["head_ip"] not in workers
    assert config["max_workers"] == len(workers)


def test_cluster_docs_name_existing_files_and_the_real_commands():
    doc = (REPO / "docs" / "cluster.md").read_text()
    for ref in set(re.findall(r"(?<![\w/.])((?:cluster|k8s|experiments|benchmarks|tests|docs)/[\w./-]+\.(?:ya?ml|py|md)|k8s/Dockerfile)\b", doc)):
        if Path(ref).stem in ("X", "XXXX"):  # placeholders in command templates
            continue
        assert (REPO / ref).exists(), f"docs/cluster.md names {ref}, which does not exist"
    for command in ("ray up", "ray down", "ray submit", "ray job submit", "ray job logs", "MLFLOW_TRACKING_URI", "kubectl apply -k k8s"):
        assert command in doc, f"docs/cluster.md should show `{command}`"
    modes = set(re.findall(r"RAY_AUTH_MODE=(\w+)", doc))
    assert modes <= {"token", "disabled"}
