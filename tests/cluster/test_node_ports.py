"""The test cluster's nodes get ports Ray accepts: no component port inside any node's
worker-port range, none repeated (one CI run lost its two-node tests to a port the OS handed
out inside the worker range drawn just before)."""
import re

from gw_ray_nodes import LocalRayCluster


def _ports(args):
    found = {}
    for arg in args:
        m = re.match(r"--([a-z-]+port)=(\d+)$", arg)
        if m:
            found[m.group(1)] = int(m.group(2))
    return found


def test_every_port_of_every_node_is_distinct_and_outside_every_worker_range():
    cluster = LocalRayCluster(num_workers=2)
    cluster._assigned = {cluster.gcs_port, cluster.dashboard_port}
    nodes = [_ports(cluster._node_args(i)) for i in range(3)]
    ranges = [set(range(n.pop("min-worker-port"), n.pop("max-worker-port") + 1)) for n in nodes]
    assert all(len(r) == 40 for r in ranges)
    components = [p for n in nodes for p in n.values()] + [cluster.gcs_port, cluster.dashboard_port]
    assert len(components) == len(set(components))
    workers = set().union(*ranges)
    assert len(workers) == 120  # the three ranges do not overlap
    assert not workers & set(components)
