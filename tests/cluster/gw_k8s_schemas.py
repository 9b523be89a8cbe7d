"""Strict offline schema validation of the k8s/ manifests (helper for test_cluster_manifests).

Two sources of schemas, both on disk, no API server:

- KubeRay kinds (RayCluster, RayJob, RayService): the CRDs' ``openAPIV3Schema`` from
  ``tests/cluster/data/kuberay-crds/`` (vendored). The API server *prunes* unknown fields of a CRD object
  (silently drops them) unless a schema node says ``x-kubernetes-preserve-unknown-fields``;
  a misspelled key would therefore vanish instead of failing. To make it fail here we inject
  ``additionalProperties: false`` into every object node that sets neither that flag nor
  ``additionalProperties`` itself. The CRDs give ``metadata`` only as ``type: object``; it is
  checked against the strict Kubernetes ObjectMeta schema instead.
- Core kinds (Namespace, ConfigMap, Deployment, Service, PersistentVolumeClaim, ...): the
  strict JSON schemas (``additionalProperties: false`` throughout) that the PyPI package
  ``kubernetes-validate`` ships for every Kubernetes minor version.
"""

from __future__ import annotations

import copy
import functools
import json
from pathlib import Path
from typing import Any, Iterator

import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]
K8S_DIR = REPO_ROOT / "k8s"
#: The vendored KubeRay CRDs (data/kuberay-crds/README.md: version and licence).
CRD_DIR = Path(__file__).resolve().parent / "data" / "kuberay-crds"

#: Kubernetes minor version whose core schemas the manifests are checked against.
KUBERNETES_VERSION = "1.37"

#: kind -> CRD file in CRD_DIR.
CRD_FILES = {
    "RayCluster": "ray.io_rayclusters.yaml",
    "RayJob": "ray.io_rayjobs.yaml",
    "RayService": "ray.io_rayservices.yaml",
}

OBJECT_META_REF = "https://kubernetes.io/api/_definitions.json#/$defs/io.k8s.apimachinery.pkg.apis.meta.v1.ObjectMeta"


def manifest_files() -> list[Path]:
    """Every Kubernetes manifest in k8s/ (kustomization.yaml is kustomize's, not the API's)."""
    return sorted(p for p in K8S_DIR.glob("*.yaml") if p.name != "kustomization.yaml")


def load_documents(path: Path) -> list[dict]:
    with open(path) as f:
        return [d for d in yaml.safe_load_all(f) if d]


def all_documents() -> list[tuple[Path, dict]]:
    return [(p, d) for p in manifest_files() for d in load_documents(p)]


def make_strict(schema: Any) -> Any:
    """Copy of an OpenAPI v3 CRD schema where unknown keys fail instead of being pruned."""
    schema = copy.deepcopy(schema)

    def visit(node: Any) -> None:
        if isinstance(node, dict):
            is_object = node.get("type") == "object" or "properties" in node
            if (
                is_object
                and not node.get("x-kubernetes-preserve-unknown-fields")
                and "additionalProperties" not in node
            ):
                node["additionalProperties"] = False
            for value in node.values():
                visit(value)
        elif isinstance(node, list):
            for item in node:
                visit(item)

    visit(schema)
    return schema


@functools.lru_cache(maxsize=None)
def _core_schema_dir() -> Path:
    import kubernetes_validate

    base = Path(kubernetes_validate.__file__).parent / "kubernetes-json-schema"
    return base / f"v{KUBERNETES_VERSION}.0-local-strict"


@functools.lru_cache(maxsize=None)
def _core_registry():
    from referencing import Registry, Resource

    defs = json.loads((_core_schema_dir() / "_definitions.json").read_text())
    return Resource.from_contents(defs) @ Registry()


@functools.lru_cache(maxsize=None)
def crd_schema(kind: str, api_version: str) -> dict:
    """The strict openAPIV3Schema of a KubeRay kind at the manifest's version."""
    if kind not in CRD_FILES:
        raise KeyError(f"no KubeRay CRD for kind {kind!r}")
    # The CRDs are 1-1.4 MB of YAML: libyaml's loader is ~10x faster than the pure-Python one.
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    crd = yaml.load((CRD_DIR / CRD_FILES[kind]).read_text(), Loader=loader)
    group, _, version = api_version.partition("/")
    if group != crd["spec"]["group"]:
        raise ValueError(f"{kind}: apiVersion group {group!r} is not the CRD's {crd['spec']['group']!r}")
    for v in crd["spec"]["versions"]:
        if v["name"] == version:
            if not v.get("served", False):
                raise ValueError(f"{kind}: version {version} is not served by the CRD")
            schema = make_strict(v["schema"]["openAPIV3Schema"])
            schema["properties"]["metadata"] = {"$ref": OBJECT_META_REF}
            schema["required"] = sorted(set(schema.get("required", [])) | {"apiVersion", "kind", "metadata", "spec"})
            return schema
    raise ValueError(f"{kind}: CRD serves no version {version!r}")


def validation_errors(doc: dict) -> list[str]:
    """Every schema violation of one manifest document, as 'path: message' lines."""
    import jsonschema

    kind, api_version = doc.get("kind"), doc.get("apiVersion", "")
    if kind in CRD_FILES:
        schema = crd_schema(kind, api_version)
    else:
        group_version = api_version.split("/")
        # kubernetes-validate's file naming: <kind>-<group without domain>-<version>.json
        name = kind.lower() + "-" + "-".join(
            [group_version[0].split(".")[0], group_version[1]] if len(group_version) == 2 else group_version
        )
        path = _core_schema_dir() / f"{name}.json"
        if not path.exists():
            return [f"no Kubernetes {KUBERNETES_VERSION} schema for {kind} {api_version}"]
        schema = json.loads(path.read_text())
    validator = jsonschema.Draft202012Validator(schema, registry=_core_registry())
    return [
        f"{'.'.join(str(p) for p in e.absolute_path) or '<root>'}: {e.message}"
        for e in sorted(validator.iter_errors(doc), key=lambda e: list(map(str, e.absolute_path)))
    ]


def walk(node: Any, path: str = "") -> Iterator[tuple[str, Any]]:
    """(path, value) for every node of a document, depth first."""
    yield path, node
    if isinstance(node, dict):
        for key, value in node.items():
            yield from walk(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, list):
        for i, item in enumerate(node):
            yield from walk(item, f"{path}[{i}]")


def pod_specs(doc: dict) -> list[tuple[str, dict]]:
    """Every PodSpec in a document (anything holding a 'containers' list), with its path."""
    return [
        (path, node)
        for path, node in walk(doc)
        if isinstance(node, dict) and isinstance(node.get("containers"), list)
    ]
