"""Per-episode env facts as RLlib metrics, for every algorithm (paper Figures 6-12).

:class:`EpisodeMetricsCallback` reads the env's ``info`` dicts (keys from
``gustwind.info_keys``, pure constants) when an episode ends and logs, in
``result["env_runners"]``:

- the ``algos.metrics.EPISODE_*`` names, each a mean over the episodes of the iteration's
  window (distance, fell, flight fraction, alternating steps, mean forward speed, mean wind
  force, and per-term reward sums under ``EPISODE_REWARD_TERM_PREFIX``);
- a per-episode series (``reduce="item_series"``: every completed episode's value, in
  order, cleared after each iteration and concatenated across env runners),
  :data:`EPISODE_FACTS`, a dict per episode (return, length, fell and the facts above), so
  the tracker can log raw per-episode curves at step = episode.

RLlib hands ``on_episode_end`` the last chunk of an episode; the earlier chunks (an episode
spans several ``sample()`` calls when it is longer than a rollout fragment) come as
``prev_episode_chunks``. Returns, lengths and per-step sums are taken over all chunks.
Each chunk's info list starts with the info it was started from (the reset info, or the
previous chunk's last one), so per-step infos are ``infos[1:]`` of every chunk.

It composes with other callbacks: add it to ``config.callbacks(callbacks_class=[...])``
(DDPG keeps its adaptive-exploration callback first, algos/ddpg/ddpg.py).
"""
from __future__ import annotations

from typing import Iterable

import numpy as np
from ray.rllib.callbacks.callbacks import RLlibCallback

from algos import metrics as M
from algos.console import quiet_known_notices

# Pure constants: the one gustwind import algos may make (tests/test_layering.py).
from gustwind import info_keys as K

#: Per-episode series in result["env_runners"]: one dict per completed episode, with its
#: return (FACT_RETURN), length (FACT_LENGTH) and the EPISODE_* facts under their
#: algos.metrics names (EPISODE_FELL: 1.0 where it ended in a fall, else 0.0): exact
#: per-iteration means can be taken from it (RLlib's windowed means over several sample()
#: calls per iteration are not).
EPISODE_FACTS = "episode_facts"
FACT_RETURN = "return"
FACT_LENGTH = "length"

_DISTANCE_KEY = K.DISTANCE_M
_FELL_KEY = K.FELL
_NON_FINITE_KEY = K.NON_FINITE
_FLIGHT_KEY = K.EPISODE_FLIGHT_FRACTION
_ALTERNATING_KEY = K.EPISODE_ALTERNATING_STEPS
_SPEED_KEY = K.EPISODE_MEAN_FORWARD_SPEED_MPS
_WIND_KEY = K.WIND_FORCE_N
_TERM_PREFIX = K.REWARD_TERM_PREFIX

#: Last-info facts: the env's running EPISODE_* values at the last step are the episode's.
_LAST_INFO_FACTS = (
    (_DISTANCE_KEY, M.EPISODE_DISTANCE_M),
    (_FLIGHT_KEY, M.EPISODE_FLIGHT_FRACTION),
    (_ALTERNATING_KEY, M.EPISODE_ALTERNATING_STEPS),
    (_SPEED_KEY, M.EPISODE_MEAN_FORWARD_SPEED_MPS),
    (K.WIND_LEVEL, M.EPISODE_WIND_LEVEL),
)


def _chunks(episode, prev_episode_chunks) -> list:
    return list(prev_episode_chunks or []) + [episode]


def _step_infos(chunks: Iterable) -> list[dict]:
    infos: list[dict] = []
    for chunk in chunks:
        chunk_infos = chunk.get_infos()
        infos.extend(i for i in list(chunk_infos)[1:] if isinstance(i, dict))
    return infos


class EpisodeMetricsCallback(RLlibCallback):
    """Logs the env's per-episode facts (see the module doc) when an episode ends."""

    def __init__(self):
        super().__init__()
        quiet_known_notices()  # in every env-runner process (algos.console)

    def on_episode_end(self, *, episode, prev_episode_chunks=None, metrics_logger=None, **kwargs):
        if metrics_logger is None:
            return
        chunks = _chunks(episode, prev_episode_chunks)
        ret = float(sum(c.get_return() for c in chunks))
        length = int(sum(len(c) for c in chunks))
        infos = _step_infos(chunks)
        last = infos[-1] if infos else {}

        for info_key, metric in _LAST_INFO_FACTS:
            if info_key in last:
                metrics_logger.log_value(metric, float(last[info_key]), reduce="mean", window=100)
        fell = float(bool(last.get(_FELL_KEY, False)))
        facts = {FACT_RETURN: ret, FACT_LENGTH: float(length), M.EPISODE_FELL: fell}
        for info_key, metric in _LAST_INFO_FACTS:
            if info_key in last:
                facts[metric] = float(last[info_key])
        if _FELL_KEY in last:
            metrics_logger.log_value(M.EPISODE_FELL, fell, reduce="mean", window=100)
        if last.get(_NON_FINITE_KEY):
            facts[M.EPISODE_NON_FINITE] = 1.0
        lateral = [abs(float(i[K.LATERAL_DEVIATION_M])) for i in infos
                   if K.LATERAL_DEVIATION_M in i]
        if lateral:
            facts[M.EPISODE_MAX_ABS_Y_M] = max(lateral)
        winds = [float(i[_WIND_KEY]) for i in infos if _WIND_KEY in i]
        if winds:
            facts[M.EPISODE_WIND_FORCE_N] = float(np.mean(winds))
            metrics_logger.log_value(M.EPISODE_WIND_FORCE_N, facts[M.EPISODE_WIND_FORCE_N],
                                     reduce="mean", window=100)
        terms: dict[str, float] = {}
        for info in infos:
            for key, value in info.items():
                if isinstance(key, str) and key.startswith(_TERM_PREFIX):
                    name = key[len(_TERM_PREFIX):]
                    terms[name] = terms.get(name, 0.0) + float(value)
        for name, total in terms.items():
            facts[M.EPISODE_REWARD_TERM_PREFIX + name] = total
            metrics_logger.log_value(M.EPISODE_REWARD_TERM_PREFIX + name, total,
                                     reduce="mean", window=100)
        metrics_logger.log_value(EPISODE_FACTS, facts, reduce="item_series")
