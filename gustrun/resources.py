"""Does a trial's resource request fit the Ray cluster? Fail early with the short resource named.

RLlib asks Ray for one placement group per trial (``Algorithm.default_resource_request``):
one bundle for the main process (which also holds the learner when ``num_learners`` is 0),
one per env runner, one per evaluation env runner and one per remote learner. If that group
cannot be placed, Tune waits forever ("pending") instead of failing. :func:`check_trial_fits`
compares the request with the cluster before anything starts and raises
:class:`ClusterResourceError` naming the short resource, the settings that produce the
demand and what to change, e.g.::

    trial needs 5 CPUs: main process 1 CPU + 4 env runners x 1 CPU; the cluster has 2 CPUs.
    Fix: lower num_env_runners / ...; lower num_cpus_for_main_process, or add nodes ...

Usage in the runner, after building the AlgorithmConfig and connecting to Ray::

    needs = TrialResources.from_algorithm_config(config)
    totals, nodes = cluster_capacity()   # counts what the autoscaler can still add
    check_trial_fits(needs, totals, nodes=nodes)
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

#: Resources smaller than this are treated as zero (Ray's resources are fixed-point 1e-4).
_EPS = 1e-4

#: Setting names to change for each bundle role, in the words of RLlib's AlgorithmConfig
#: (the experiment YAML's scaling group uses the same names).
_FIX_HINTS = {
    "env runner": "num_env_runners / num_cpus_per_env_runner / num_gpus_per_env_runner",
    "evaluation env runner": "evaluation_num_env_runners",
    "learner": "num_learners / num_cpus_per_learner / num_gpus_per_learner",
    # With num_learners 0 the learner runs in the main process and its GPUs count there.
    "main process": "num_cpus_for_main_process",
}


class ClusterResourceError(ValueError):
    """A trial's resource request cannot be met by the cluster."""


@dataclass(frozen=True)
class Bundle:
    """One placement-group bundle of a trial: who it is for and what it holds."""

    role: str
    resources: Mapping[str, float]


@dataclass(frozen=True)
class TrialResources:
    """The resources one trial asks for, as labelled placement-group bundles."""

    bundles: tuple[Bundle, ...]

    @classmethod
    def from_bundles(cls, roles_and_resources: Iterable[tuple[str, Mapping[str, float]]]) -> "TrialResources":
        return cls(tuple(Bundle(role, {k: float(v) for k, v in res.items() if float(v) > _EPS}) for role, res in roles_and_resources))

    @classmethod
    def from_algorithm_config(cls, config: Any) -> "TrialResources":
        """The bundles RLlib's ``default_resource_request`` asks Tune for, labelled by role.

        The order is RLlib's: main process, env runners, evaluation env runners, offline
        evaluation runners, learners.
        """
        request = config.algo_class.default_resource_request(config)
        bundles = list(request.bundles)
        num_runners = config.num_env_runners
        num_learners = config.num_learners
        roles = ["main process"] + ["env runner"] * num_runners
        roles += ["evaluation env runner"] * (len(bundles) - len(roles) - num_learners)
        roles += ["learner"] * num_learners
        if len(roles) != len(bundles):  # RLlib changed its layout: fail loudly, not mislabel
            raise RuntimeError(f"cannot label RLlib's {len(bundles)} bundles as {roles}")
        return cls.from_bundles(zip(roles, bundles))

    def totals(self) -> dict[str, float]:
        total: dict[str, float] = defaultdict(float)
        for b in self.bundles:
            for name, amount in b.resources.items():
                total[name] += amount
        return dict(total)

    def breakdown(self, resource: str) -> str:
        """'4 env runners x 1 CPU + main process 1 CPU' for one resource."""
        groups: Counter = Counter()
        for b in self.bundles:
            amount = b.resources.get(resource, 0.0)
            if amount > _EPS:
                groups[(b.role, amount)] += 1
        parts = []
        for (role, amount), count in groups.items():
            each = _plural(amount, resource)
            parts.append(f"{count} {role}s x {each}" if count > 1 else f"{role} {each}")
        return " + ".join(parts)


def _fmt(x: float) -> str:
    return str(int(x)) if abs(x - round(x)) < _EPS else f"{x:g}"


def _plural(amount: float, resource: str) -> str:
    return f"{_fmt(amount)} {resource}" + ("s" if resource in ("CPU", "GPU") and abs(amount - 1) > _EPS else "")


def check_trial_fits(
    needs: TrialResources,
    cluster_resources: Mapping[str, float],
    *,
    nodes: Sequence[Mapping[str, float]] | None = None,
) -> None:
    """Raise ClusterResourceError unless one trial's bundles fit the cluster.

    Args:
        needs: the trial's request (``TrialResources.from_algorithm_config(config)``).
        cluster_resources: the cluster's total resources, ``ray.cluster_resources()``; on an
            autoscaling cluster pass what it can scale up to (its node types' maxima), since
            Ray reports only the nodes running now.
        nodes: optional per-node totals (``[n["Resources"] for n in ray.nodes() if n["Alive"]]``):
            then each single bundle must also fit on one node, since a bundle cannot span
            nodes (e.g. a learner asking for 2 GPUs on a cluster of 1-GPU nodes).
    """
    short: dict[str, str] = {}
    for resource, needed in sorted(needs.totals().items()):
        have = float(cluster_resources.get(resource, 0.0))
        if needed > have + _EPS:
            short[resource] = (
                f"trial needs {_plural(needed, resource)}: {needs.breakdown(resource)}; "
                f"the cluster has {_plural(have, resource)}"
            )
    if short:
        roles = sorted({b.role for b in needs.bundles if short.keys() & b.resources.keys()})
        hints = "; ".join(f"lower {_FIX_HINTS[r]}" for r in roles if r in _FIX_HINTS)
        raise ClusterResourceError(". ".join(short.values()) + f". Fix: {hints}, or add nodes to the cluster.")
    if nodes:
        for b in needs.bundles:
            if not any(all(n.get(r, 0.0) + _EPS >= a for r, a in b.resources.items()) for n in nodes):
                biggest = {r: max(float(n.get(r, 0.0)) for n in nodes) for r in b.resources}
                wanted = ", ".join(_plural(a, r) for r, a in b.resources.items())
                largest = ", ".join(_plural(a, r) for r, a in biggest.items())
                raise ClusterResourceError(
                    f"one {b.role} needs {wanted} on a single node, but no node has that "
                    f"(largest per resource: {largest}). Fix: lower {_FIX_HINTS.get(b.role, 'its resources')}, "
                    f"or add a larger node."
                )


def alive_node_resources() -> list[dict[str, float]]:
    """Per-node total resources of the connected Ray cluster (needs ray.init first)."""
    import ray

    return [dict(n["Resources"]) for n in ray.nodes() if n.get("Alive")]


def capacity_with_autoscaling(
    cluster_resources: Mapping[str, float],
    nodes: Sequence[Mapping[str, float]],
    cluster_config: Any,
) -> tuple[dict[str, float], list[dict[str, float]]]:
    """Totals and node shapes an autoscaling cluster can reach, from the autoscaler's config.

    ``cluster_config`` is the ``autoscaler_pb2.ClusterConfig`` the autoscaler (``ray up``'s or
    KubeRay's) publishes in the GCS: one node group per node type with its per-node
    resources and ``max_count`` (-1 = unbounded), and optional cluster-wide
    ``max_resources``. Without one (a fixed cluster, a laptop) the current figures stand.
    """
    totals = {k: float(v) for k, v in cluster_resources.items()}
    shapes = [dict(n) for n in nodes]
    if cluster_config is None or not cluster_config.node_group_configs:
        return totals, shapes
    reachable: dict[str, float] = defaultdict(float)
    for group in cluster_config.node_group_configs:
        if group.max_count == 0 or not group.resources:
            continue
        shape = {k: float(v) for k, v in group.resources.items()}
        shapes.append(shape)
        for name, amount in shape.items():
            reachable[name] += float("inf") if group.max_count < 0 else group.max_count * amount
    for name, amount in reachable.items():
        cap = cluster_config.max_resources.get(name, float("inf"))
        totals[name] = max(totals.get(name, 0.0), min(amount, float(cap)))
    return totals, shapes


def cluster_capacity() -> tuple[dict[str, float], list[dict[str, float]]]:
    """(totals, node shapes) of the connected cluster, including what its autoscaler can add.

    Use as ``check_trial_fits(needs, *cluster_capacity())``: on an autoscaling cluster
    (``ray up`` with min_workers below max_workers, KubeRay with enableInTreeAutoscaling) a
    trial that fits the node types' maxima is fine even if the nodes running now are too few
    (the autoscaler starts more when Tune asks); on a fixed cluster it is the nodes alone.
    """
    import ray

    config = None
    try:  # the autoscaler's published config; Ray keeps this accessor private
        from ray._private.state import state

        config = state.get_cluster_config()
    except Exception:  # noqa: BLE001 - no autoscaler or an older Ray: judge by the nodes alone
        config = None
    return capacity_with_autoscaling(ray.cluster_resources(), alive_node_resources(), config)
