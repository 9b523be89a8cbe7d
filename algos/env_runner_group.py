"""Remote env runners get their config by value, so that Ray can always restart them.

RLlib's ``EnvRunnerGroup`` puts the AlgorithmConfig into the object store once
(``ray.put``) and hands that reference to every remote env runner's constructor, while it
asks Ray to restart a runner that dies (``max_restarts = max_num_env_runner_restarts``,
1000 by default). A restarted actor runs its constructor again from the same arguments, and
Ray does not keep an actor's constructor arguments in the object store alive for its
restarts: once that object is lost (its node gone, or evicted) the restart fails
(ray-project/ray#53727). Ray warns about exactly this at every such runner's creation, an
error-level ``core_worker.cc`` line: "has constructor arguments in the object store and
max_restarts > 0".

Passed by value instead, the config travels inline in the actor's creation task, which the
GCS keeps for every restart. It pickles to about 11 KB for this project's algorithms, under
Ray's 100 KB limit for inline arguments (``max_direct_call_object_size``); a config larger
than that would go to the object store anyway, and Ray's warning would say so again.

:func:`pass_config_by_value` makes RLlib's Algorithm build its env runner groups (training
and evaluation) with :class:`ConfigByValueEnvRunnerGroup`; ``algos.registry`` calls it for
every config it builds, so every process that builds an Algorithm from one has it.
"""
from __future__ import annotations

from ray.rllib.env.env_runner_group import EnvRunnerGroup


class ConfigByValueEnvRunnerGroup(EnvRunnerGroup):
    """An EnvRunnerGroup whose remote env runners receive the config itself, not an object
    store reference to it (everything else is RLlib's)."""

    # RLlib's __init__ assigns ray.put(config) to this attribute and add_workers passes it
    # as each new runner's ``config``: reading it gives the config itself instead.
    @property
    def _remote_config_obj_ref(self):
        return self._remote_config

    @_remote_config_obj_ref.setter
    def _remote_config_obj_ref(self, reference) -> None:
        del reference  # the object store copy: not handed to any runner, so let it go


def pass_config_by_value() -> None:
    """Make RLlib's Algorithm (the one place it builds env runner groups) use
    :class:`ConfigByValueEnvRunnerGroup` in this process; idempotent."""
    import ray.rllib.algorithms.algorithm as algorithm

    algorithm.EnvRunnerGroup = ConfigByValueEnvRunnerGroup
