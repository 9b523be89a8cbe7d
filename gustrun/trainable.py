"""One trial of an experiment as a Tune Trainable: an RLlib Algorithm plus the bookkeeping
the experiment needs (episode counts, the budget, the best-reward checkpoint, the filtered
metric set the tracker logs).

Why a wrapper and not the Algorithm class itself: one Tune run then holds every method of
the grid (DDPG, SAC, A3C are different Algorithm classes), and the trial reports a small
result of named metrics (:data:`TRACKED`) instead of RLlib's ~500 keys. The resources Tune
reserves are still RLlib's own placement group (``default_resource_request``).

Episode numbering is the trial's own: episodes are counted from the per-episode series of
:mod:`algos.episode_metrics` and saved in every checkpoint, so after ``--resume`` the
metric steps (= episodes, the paper's x-axis) continue where the checkpoint left off.
"""
from __future__ import annotations

import json
import math
import os
import time
from collections import deque
from dataclasses import fields
from typing import Any

from ray import tune

from algos import metrics as M
from algos.async_sampling import POLICY_LAG_MAX, POLICY_LAG_MEAN
from algos.episode_metrics import EPISODE_FACTS, FACT_LENGTH, FACT_RETURN
from algos.off_policy import OFF_POLICY_RESULTS, UPDATES_PER_ENV_STEP
from gustrun import metric_names as N
from gustrun.adaptive_force import AdaptiveForce
from gustrun.adaptive_wind import AdaptiveWind
from gustrun.rllib_config import RETURN_WINDOW, build_rllib_config
from gustrun.schema import (STATE_FILE, TEST_CHOSEN_SUBDIR, BudgetSpec, TrialSpec, budget_of,
                            curriculum_level, curriculum_settings)
from gustwind.config import make_config
from gustwind.rollout import EvaluationSummary, walks

#: The trial's 100-episode mean return (what the tables call return(100)).
SCORE = "episode_return_mean_100"
#: The score Tune keeps the best checkpoint by (paper 3.2: the best attempt is tested): SCORE,
#: except under a wind curriculum, where only episodes of the current stage count and a later
#: stage always ranks above an earlier one (its returns, in stronger wind, are lower), so
#: the checkpoint tested after training is one trained at the curriculum's last wind.
CHECKPOINT_SCORE = "checkpoint_score"
#: CHECKPOINT_SCORE as reported before there is one (no test yet, or a curriculum stage
#: without an episode): finite, below any real score, so Tune ranks it last and its loggers
#: (TensorBoard, result.json) get a number, not -inf.
UNSCORED = -1e9
#: How far each stage still ahead puts a curriculum checkpoint's score below the last stage's.
STAGE_SCORE_OFFSET = 1e4
#: First env seed of the checkpoint tests of ``checkpoint.select: test`` (the evaluation
#: after training uses 10000 on: the checkpoint is not chosen on the episodes it is judged on).
CHECKPOINT_TEST_SEED = 20_000
#: checkpoint.select: test ranks by walking first: a checkpoint whose tests walk more ranks
#: above any that walk less, whatever the returns (an episode returns a few hundred at most).
TEST_WALK_WEIGHT = 1e4

# The filtered metric set (step = episodes). Per-episode series: tracked name -> fact key.
PER_EPISODE = {
    N.EPISODE_RETURN: FACT_RETURN,
    N.EPISODE_LENGTH: FACT_LENGTH,
    N.EPISODE_DISTANCE_M: M.EPISODE_DISTANCE_M,
}
#: Per-episode facts (algos.metrics names), averaged over the iteration's episodes -> tracked
#: name; exploration sigma is the env runners' own mean.
ENV_FACTS = {
    M.EPISODE_DISTANCE_M: N.ENV_DISTANCE_M,
    M.EPISODE_FELL: N.ENV_FALL_RATE,
    M.EPISODE_FLIGHT_FRACTION: N.ENV_FLIGHT_FRACTION,
    M.EPISODE_ALTERNATING_STEPS: N.ENV_ALTERNATING_STEPS,
    M.EPISODE_MEAN_FORWARD_SPEED_MPS: N.ENV_FORWARD_SPEED_MPS,
    M.EPISODE_WIND_FORCE_N: N.ENV_WIND_FORCE_N,
    M.EXPLORATION_SIGMA: N.EXPLORATION_SIGMA,
}


def _facts(value) -> list[dict]:
    """The EPISODE_FACTS series as a list of dicts (RLlib unwraps a single item)."""
    if isinstance(value, dict):
        return [value]
    if isinstance(value, (list, tuple)):
        return [v for v in value if isinstance(v, dict)]
    return []


def _mean(values: list) -> float | None:
    vals = [float(v) for v in values if _finite(v) is not None]
    return sum(vals) / len(vals) if vals else None


def walked_in_training(fact: dict, leg_length_m: float) -> bool | None:
    """Whether a training episode was stable walking (gustrun.evaluate.WALKING, the tests'
    verdict), from its EPISODE_FACTS entry; None where the facts lack what it needs."""
    needed = (M.EPISODE_FLIGHT_FRACTION, M.EPISODE_ALTERNATING_STEPS,
              M.EPISODE_MEAN_FORWARD_SPEED_MPS, M.EPISODE_MAX_ABS_Y_M)
    if not all(k in fact for k in needed):
        return None
    return walks(fell=bool(fact.get(M.EPISODE_FELL, 0.0)),
                 ground_share=1.0 - fact[M.EPISODE_FLIGHT_FRACTION],
                 alternating_steps=int(fact[M.EPISODE_ALTERNATING_STEPS]),
                 speed_mps=fact[M.EPISODE_MEAN_FORWARD_SPEED_MPS],
                 max_abs_y_m=fact[M.EPISODE_MAX_ABS_Y_M], leg_length_m=leg_length_m)


def _finite(value) -> float | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _reported(score: float) -> float:
    """CHECKPOINT_SCORE for Tune: ``UNSCORED`` while there is no score yet (-inf)."""
    return score if score > UNSCORED else UNSCORED


def _restore_candidates(checkpoint_dir: str) -> list[str]:
    parent = os.path.dirname(os.path.abspath(checkpoint_dir))
    siblings = sorted(
        (os.path.join(parent, d) for d in os.listdir(parent) if d.startswith("checkpoint_")),
        reverse=True,
    ) if os.path.isdir(parent) else []
    first = os.path.abspath(checkpoint_dir)
    return [first] + [c for c in siblings if c != first]


def _newest_complete(missing_checkpoint: str):
    """The newest other checkpoint of the trial whose state file reads, with that state."""
    for path in _restore_candidates(missing_checkpoint)[1:]:
        try:
            with open(os.path.join(path, STATE_FILE)) as f:
                return path, json.load(f)
        except (OSError, ValueError):
            continue
    return None


#: Ray internal-KV namespace of the budgets the driver sets for a run (one key per experiment).
_BUDGET_KV_NAMESPACE = "gustwind_budget"


def publish_budget(experiment: str, budget: dict) -> None:
    """Driver side: the budget this run's trials train to (the experiment file's, with
    --set overrides), in Ray's cluster-wide key-value store."""
    from ray.experimental import internal_kv

    internal_kv._internal_kv_put(experiment.encode(), json.dumps(budget).encode(),
                                 overwrite=True, namespace=_BUDGET_KV_NAMESPACE)


def read_budget_override(experiment: str):
    try:
        from ray.experimental import internal_kv

        if not internal_kv._internal_kv_initialized():
            return None
        raw = internal_kv._internal_kv_get(experiment.encode(), namespace=_BUDGET_KV_NAMESPACE)
    except Exception:  # noqa: BLE001  (no Ray, an old cluster: the trial's own budget)
        return None
    return json.loads(raw) if raw else None


# The known-harmless notices' filter lives with the algorithms, whose env-runner callbacks
# install it in every env-runner process as well (algos.console).
from algos.console import quiet_known_notices  # noqa: E402


class GustTrial(tune.Trainable):
    """A Tune trial: ``config = {"trial": TrialSpec.to_dict()}`` (gustrun.schema.TrialSpec;
    typed again in setup)."""

    @classmethod
    def default_resource_request(cls, config):
        from ray.tune import PlacementGroupFactory

        algo_config = build_rllib_config(TrialSpec.from_dict(config["trial"]))
        request = algo_config.algo_class.default_resource_request(algo_config)
        # Ray rejects all-zero bundles; an env runner given 0 CPUs (to share the trial's
        # core on a small machine) needs none and runs in the group without one.
        bundles = [b for b in request.bundles if any(float(v) > 0 for v in b.values())]
        if len(bundles) == len(request.bundles):
            return request
        return PlacementGroupFactory(bundles, strategy=request.strategy)

    def setup(self, config):
        quiet_known_notices()
        self.spec = TrialSpec.from_dict(config["trial"])
        self.algo = build_rllib_config(self.spec).build_algo()
        if self.spec.init_from:
            self._start_from(self.spec.init_from)
        self.episodes = 0
        self.falls = 0
        self.non_finite = 0
        self.env_steps = 0
        self.returns: deque[float] = deque(maxlen=RETURN_WINDOW)
        # Returns of the curriculum stage under way (its level), for CHECKPOINT_SCORE.
        self.stage_level = None
        self.stage_returns: deque[float] = deque(maxlen=RETURN_WINDOW)
        self.test_score = -math.inf  # checkpoint.select: test, the last checkpoint test's
        self.best = -math.inf
        # Under checkpoint.select: return, the best checkpoint by test so far (its module
        # state and counters), saved with every checkpoint in TEST_CHOSEN_SUBDIR.
        self.test_chosen: dict | None = None
        self.started = time.time()
        #: env.wind_adaptive: the recent falls (or episodes not walking) per level
        #: (gustrun.adaptive_wind)
        self.adaptive_score = self.spec.env.wind_adaptive_score
        self.adaptive_per_env_step = self.spec.env.wind_adaptive_share == "env_steps"
        self.adaptive_floor = self.spec.env.wind_adaptive_floor
        self.adaptive = (AdaptiveWind(per_env_step=self.adaptive_per_env_step,
                                      floor=self.adaptive_floor)
                         if self.spec.env.wind_adaptive else None)
        #: env.wind_force_adaptive: each adapted level's training force scale
        #: (gustrun.adaptive_force)
        rule = self.spec.env.wind_force_adaptive
        self.force = AdaptiveForce(rule) if rule is not None else None
        #: the walking verdict's leg length (its top speed) for the training episodes
        self.leg_length_m = make_config(**self.spec.env.settings).robot.leg_length_m

    def _start_from(self, start: str) -> None:
        """AlgorithmSpec.init: the learner's nets as those of checkpoint ``start`` (or of the
        policy file exported with them), synced to the env runners (a ``--resume`` then
        restores the trial's own checkpoint over them)."""
        from gustrun.evaluate import MODULE_SUBDIR, is_policy_file, unpacked_nets

        def restore(checkpoint: str) -> None:
            self.algo.restore_from_path(os.path.join(checkpoint, MODULE_SUBDIR),
                                        component=MODULE_SUBDIR.replace(os.sep, "/"))

        if is_policy_file(start):
            with unpacked_nets(start) as nets:
                restore(nets)
        else:
            restore(start)
        carried = []
        if "optimizer" in self.spec.init_with:
            self._carry_optimizers(start)
            carried.append("its optimisers' state")
        if "replay_buffer" in self.spec.init_with:
            carried.append(f"its replay buffer ({self._carry_replay_buffer(start):,} transitions)")
        how = ""
        if self.spec.init_policy == "averaged" and self._online_from_average():
            how = " (its online policy set to its averaged one, the policy it tested and kept)"
        with_ = f", with {' and '.join(carried)}" if carried else ""
        print(f"[{self.spec.trial}] starts from the nets of {start}{with_}{how}", flush=True)

    def _carry_optimizers(self, start: str) -> None:
        """init_with optimizer: the learner's optimisers as checkpoint ``start``'s (their
        moments and step counts), their learning rates this trial's."""
        from ray.rllib.core import COMPONENT_OPTIMIZER, DEFAULT_MODULE_ID

        from gustrun.starts import saved_optimizer_state

        state = saved_optimizer_state(start)

        def load(learner, state=state):
            optimizers = [opt for _, opt in learner.get_optimizers_for_module(DEFAULT_MODULE_ID)]
            rates = [[group["lr"] for group in opt.param_groups] for opt in optimizers]
            learner.set_state({COMPONENT_OPTIMIZER: state})
            for opt, lrs in zip(optimizers, rates):
                for group, lr in zip(opt.param_groups, lrs):
                    group["lr"] = lr

        self.algo.learner_group.foreach_learner(load)

    def _carry_replay_buffer(self, start: str) -> int:
        """init_with replay_buffer: checkpoint ``start``'s transitions added to the trial's
        (empty) buffer; returns how many."""
        from gustrun.starts import saved_replay_buffer

        return self.algo.flat_replay_buffer().add_saved(
            saved_replay_buffer(start, self.spec.algorithm))

    def _online_from_average(self) -> bool:
        """init_policy averaged: the learner's online policy as its average, synced to the
        env runners; False where the module has no average."""
        from ray.rllib.core import DEFAULT_MODULE_ID

        from gustrun.evaluate import online_from_average

        changed = self.algo.learner_group.foreach_learner(
            lambda learner: online_from_average(learner.module[DEFAULT_MODULE_ID]))
        if not any(result.get() for result in changed):
            return False
        self.algo.env_runner_group.sync_weights(
            from_worker_or_learner_group=self.algo.learner_group, inference_only=True)
        return True

    # ------------------------------------------------------------------ training --
    def _call_envs(self, method: str, arg) -> None:
        """Call ``method(arg)`` of every sub-env of every env runner (the training wind's
        setters: gustwind.env.GustyBipedEnv.set_wind_level and the like)."""
        def call(runner, method=method, arg=arg):
            env = getattr(runner, "env", None)
            if env is not None:  # a driver-side runner without an env samples nothing
                env.unwrapped.call(method, arg)  # every sub-env

        self.algo.env_runner_group.foreach_env_runner(call, local_env_runner=True)

    def _follow_curriculum(self):
        """Set the env runners' training wind to the curriculum's level at this trial's env
        steps (counted across checkpoints); the level, or None without a curriculum."""
        level = curriculum_level(self.spec.env.wind_curriculum, self.env_steps)
        if level is None or level == getattr(self, "_wind_level_now", None):
            return level

        # An integer stage blows one level; a list stage has each episode draw from it.
        self._call_envs("set_episode_wind_levels" if isinstance(level, list) else "set_wind_level",
                        level)
        self._wind_level_now = level  # the driver's progress display says it (ProgressCallback)
        return level

    def _follow_settings_curriculum(self) -> None:
        """Set the env runners' training wind settings to the settings curriculum's stage at
        this trial's env steps (env.settings_curriculum; counted across checkpoints, so a
        --resume goes on at its stage)."""
        settings = curriculum_settings(self.spec.env.settings_curriculum, self.env_steps,
                                       self.spec.env.settings)
        if settings is None or settings == getattr(self, "_wind_settings_now", None):
            return
        self._call_envs("set_wind_settings", settings)
        self._wind_settings_now = settings

    def _follow_force(self) -> None:
        """env.wind_force_adaptive: set the env runners' level_force_scales to the adapted
        levels' scales now (changed only after a judgement moved one)."""
        scales = self.force.level_force_scales()
        if scales == getattr(self, "_force_now", None):
            return
        self._call_envs("set_wind_settings", {"level_force_scales": scales})
        self._force_now = scales

    def _force_edge_test(self) -> dict:
        """env.wind_force_adaptive judge tests: the checkpoint test's episodes and directions
        at each adapted level, blown at its current training force; the share of each level's
        that walked moves its scale (the next iteration's episodes blow the new one). Returns
        the FORCE_EDGE_TEST_PREFIX metrics, with the scale each level was tested at."""
        module = self.algo.get_module()
        scales = dict(self.force.scales)
        cells = self._test_summaries(module, self._test_workers(), levels=sorted(scales),
                                     settings={"level_force_scales": self.force.level_force_scales()})
        walked: dict[int, list] = {}
        for level, _, summary in cells:
            walked.setdefault(int(level), []).extend(summary.walking)
        metrics = {}
        for level, runs in walked.items():
            prefix = f"{N.FORCE_EDGE_TEST_PREFIX}level{level}/"
            metrics[prefix + "walking_rate"] = sum(runs) / len(runs)
            metrics[prefix + "force_scale"] = scales[level]
            metrics[prefix + "episodes"] = float(len(runs))
        self.force.judge_tests({lv: metrics[f"{N.FORCE_EDGE_TEST_PREFIX}level{lv}/walking_rate"]
                                for lv in walked})
        return metrics

    def _adaptive_from_test(self, metrics: dict) -> None:
        """wind_adaptive_score: tests: each tested level's share of test episodes that did
        not walk, the score its weight is made of until the next test."""
        prefix = N.CHECKPOINT_TEST_PREFIX
        for level in self.spec.checkpoint_test_levels:
            rate = metrics.get(f"{prefix}level{level}/walking_rate")
            if rate is None and len(self.spec.checkpoint_test_levels) == 1:
                rate = metrics.get(prefix + "walking_rate")
            if rate is not None:
                self.adaptive.tested[int(level)] = 1.0 - float(rate)

    def _drawn_levels(self, level) -> list:
        """The levels the training episodes draw from now: the curriculum's list, else
        env.settings.episode_wind_levels (none where the curriculum's stage is one level)."""
        if isinstance(level, list):
            return level
        if level is not None:  # a curriculum stage of one level
            return []
        return list(self.spec.env.settings.get("episode_wind_levels") or [])

    def _follow_adaptive(self, level) -> dict:
        """env.wind_adaptive: set the env runners' list to the drawn levels weighted by the
        recent falls (gustrun.adaptive_wind); each level's share of it, for the metrics."""
        drawn = self.adaptive.draw_list(self._drawn_levels(level))
        if drawn != getattr(self, "_adaptive_now", None):
            self._call_envs("set_episode_wind_levels", drawn)
            self._adaptive_now = drawn
        return {N.TRAIN_WIND_SHARE_PREFIX + f"level{lv}": drawn.count(lv) / len(drawn)
                for lv in sorted(set(drawn))}

    def _budget(self) -> BudgetSpec:
        """The budget: the experiment file's of this run (set by the driver, so that a
        --resume with a larger budget continues finished trials), else the trial's own."""
        override = read_budget_override(self.spec.experiment)
        return budget_of(override) if override is not None else self.spec.budget

    def _mean_100(self) -> float:
        return sum(self.returns) / len(self.returns) if self.returns else float("nan")

    def _checkpoint_test(self) -> dict:
        """Run ``checkpoint.test_episodes`` deterministic episodes of the current policy at
        each checkpoint test level; sets ``test_score`` (TEST_WALK_WEIGHT x the share that
        walked + their mean return) and returns the checkpoint_test/ metrics (per level under
        checkpoint_test/level<L>/ when there are several)."""
        from gustrun.evaluate import has_averaged_policy, online_policy

        module = self.algo.get_module()
        workers = self._test_workers()
        metrics = self._test_metrics(self._test_summaries(module, workers),
                                     N.CHECKPOINT_TEST_PREFIX)
        self.test_score = (TEST_WALK_WEIGHT * metrics[N.CHECKPOINT_TEST_PREFIX + "walking_rate"]
                           + metrics[N.CHECKPOINT_TEST_PREFIX + "return_mean"])
        metrics[N.CHECKPOINT_TEST_PREFIX + "score"] = self.test_score
        if workers is not None:
            metrics[N.CHECKPOINT_TEST_PREFIX + "episodes_on_workers"] = float(workers.played)
        if self.spec.checkpoint.test_online_policy and has_averaged_policy(module):
            with online_policy(module):
                metrics.update(self._test_metrics(self._test_summaries(module, workers),
                                                  N.CHECKPOINT_TEST_ONLINE_PREFIX))
        if self.spec.checkpoint.select != "test" and self.test_score > (
                self.test_chosen or {}).get("test_score", -math.inf):
            self._keep_test_chosen(module)
        return metrics

    def _test_summaries(self, module, workers, levels=None, settings=None) -> list:
        """The deterministic policy's test episodes at each checkpoint test level (or each of
        ``levels``; and each of checkpoint.test_wind_directions, where given), as ``(level,
        direction, summary)`` cells, direction None for the trial's own test wind (on the
        episode workers too where there are some); ``settings`` go on top of the test's env
        settings."""
        from gustrun.evaluate import evaluate_policy, module_policy
        from gustwind.wind import WIND_DIRECTIONS as DIRECTIONS

        was_training = module.training
        env_kwargs = {**self.spec.env.test_env_kwargs(), **(settings or {})}
        directions = self.spec.checkpoint.test_wind_directions or [None]
        try:
            if workers is None:
                policy = module_policy(module)
            else:  # one TorchScript net for every process (gustrun.test_workers)
                from gustrun.test_workers import policy_of, scripted_policy_bytes

                script = scripted_policy_bytes(module, int(module.observation_space.shape[0]))
                workers.load(script)
                workers.played = 0
                policy = policy_of(script)
            cells = []
            for level in (self.spec.checkpoint_test_levels if levels is None else levels):
                for direction in directions:
                    kwargs = {**env_kwargs, **(DIRECTIONS[direction] if direction else {})}
                    cells.append((level, direction, evaluate_policy(
                        policy, kwargs, wind_level=level,
                        episodes=int(self.spec.checkpoint.test_episodes),
                        seed=CHECKPOINT_TEST_SEED, stop_below=self.spec.checkpoint.test_stop_below,
                        helpers=workers.helpers(kwargs, level) if workers else ())))
            return cells
        finally:
            module.train(was_training)

    def _test_metrics(self, cells: list, prefix: str) -> dict:
        """A test's metrics under ``prefix``: its level's, or each level's under
        ``level<L>/`` and their means when it ran at several; with test directions, each
        level's episodes of every direction together and each cell's walking, survival,
        distance and episodes under ``level<L>/<direction>/``."""
        levels: dict[int, EvaluationSummary] = {}
        for level, _, summary in cells:
            merged = levels.setdefault(level, EvaluationSummary(wind_level=level))
            for name in fields(EvaluationSummary):
                if name.name != "wind_level":
                    getattr(merged, name.name).extend(getattr(summary, name.name))
        summaries = list(levels.values())
        if len(cells) == 1:
            return summaries[0].metrics(prefix)
        metrics = {}
        for level, summary in levels.items():
            metrics.update(summary.metrics(f"{prefix}level{level}/"))
        for level, direction, summary in cells:
            if direction is not None:
                cell = f"{prefix}level{level}/{direction}/"
                metrics[cell + "walking_rate"] = summary.walking_rate
                metrics[cell + "survival_rate"] = summary.survival_rate
                metrics[cell + "distance_m_mean"] = summary.distance_mean_m
                metrics[cell + "episodes"] = float(summary.episodes)
        returns = [r for s in summaries for r in s.returns]
        metrics[prefix + "walking_rate"] = sum(s.walking_rate for s in summaries) / len(summaries)
        metrics[prefix + "walking_rate_min"] = min(s.walking_rate for _, _, s in cells)
        metrics[prefix + "return_mean"] = sum(returns) / len(returns)
        metrics[prefix + "episodes"] = float(len(returns))
        return metrics

    def _test_workers(self):
        """The episode workers of checkpoint.test_workers (started at the first test)."""
        count = int(self.spec.checkpoint.test_workers or 1) - 1
        if count < 1:
            return None
        if getattr(self, "_workers", None) is None:
            from gustrun.test_workers import TestWorkers

            self._workers = TestWorkers(count)
        return self._workers

    def _keep_test_chosen(self, module) -> None:
        """Hold a copy of the module's state as the best checkpoint by test so far."""
        import numpy as np

        self.test_chosen = {
            "module": {k: np.array(v, copy=True) for k, v in module.get_state().items()},
            "test_score": self.test_score, "env_steps": self.env_steps,
            "episodes": self.episodes, "iteration": self.iteration + 1,
        }

    def _save_test_chosen(self, checkpoint_dir: str) -> None:
        """Write the best checkpoint by test so far into ``checkpoint_dir/TEST_CHOSEN_SUBDIR``
        as a checkpoint of its own (the module and a STATE_FILE with its counters)."""
        from gustrun.evaluate import MODULE_SUBDIR

        chosen = self.test_chosen
        path = os.path.join(checkpoint_dir, TEST_CHOSEN_SUBDIR)
        self.algo.get_module().save_to_path(os.path.join(path, MODULE_SUBDIR),
                                            state=chosen["module"])
        with open(os.path.join(path, STATE_FILE), "w") as f:
            json.dump({k: v for k, v in chosen.items() if k != "module"}
                      | {"spec": self.spec.to_dict(), "score": None}, f, indent=1)

    def _load_test_chosen(self, checkpoint_dir: str) -> None:
        from gustrun.evaluate import MODULE_SUBDIR

        path = os.path.join(checkpoint_dir, TEST_CHOSEN_SUBDIR)
        if not os.path.isfile(os.path.join(path, STATE_FILE)):
            self.test_chosen = None
            return
        from ray.rllib.core.rl_module.rl_module import RLModule

        with open(os.path.join(path, STATE_FILE)) as f:
            chosen = json.load(f)
        module = RLModule.from_checkpoint(os.path.join(path, MODULE_SUBDIR))
        self.test_chosen = {k: chosen[k] for k in ("test_score", "env_steps", "episodes",
                                                   "iteration")}
        self.test_chosen["module"] = module.get_state()

    def _checkpoint_score(self, level) -> float:
        """CHECKPOINT_SCORE: with checkpoint.select: test, the last checkpoint test's mean
        return; else return(100), or under a curriculum the mean of the current stage's last
        100 returns less STAGE_SCORE_OFFSET per stage still ahead (-inf before the stage has
        an episode)."""
        if self.spec.checkpoint.select == "test":
            return self.test_score
        stages = self.spec.env.wind_curriculum
        if not stages or level is None:
            return self._mean_100()
        if not self.stage_returns:
            return -math.inf
        ahead = sum(1 for steps, _ in stages if steps > self.env_steps)
        return (sum(self.stage_returns) / len(self.stage_returns)
                - STAGE_SCORE_OFFSET * ahead)

    def _budget_met(self, budget: BudgetSpec) -> bool:
        return bool(
            (budget.episodes and self.episodes >= budget.episodes)
            or (budget.env_steps and self.env_steps >= budget.env_steps)
        )

    def step(self):
        budget = self._budget()
        if self.env_steps and self._budget_met(budget):
            # A finished trial restored by a --resume whose budget it already meets: done,
            # without training one more iteration.
            return {SCORE: self._mean_100(),
                    CHECKPOINT_SCORE: _reported(
                        self._checkpoint_score(getattr(self, "_wind_level_now", None))),
                    "episodes_total": self.episodes,
                    "env_steps_total": self.env_steps, "first_episode": self.episodes + 1,
                    "tracked": {}, "per_episode": {}, "done": True,
                    "should_checkpoint": False}
        level = self._follow_curriculum()
        self._follow_settings_curriculum()
        if self.force is not None:
            self._follow_force()
        trained_scales = dict(self.force.scales) if self.force is not None else {}
        shares = self._follow_adaptive(level) if self.adaptive is not None else {}
        result = self.algo.train()
        runners = result.get("env_runners", {}) or {}
        facts = _facts(runners.get(EPISODE_FACTS))
        series = {name: [float(f.get(key, float("nan"))) for f in facts]
                  for name, key in PER_EPISODE.items()}
        if self._drawn_levels(level):  # each episode's own level, where they differ
            series[N.EPISODE_WIND_LEVEL] = [float(f.get(M.EPISODE_WIND_LEVEL, float("nan")))
                                            for f in facts]
        first = self.episodes + 1
        self.episodes += len(facts)
        self.falls += int(sum(f.get(M.EPISODE_FELL, 0.0) for f in facts))
        self.non_finite += int(sum(f.get(M.EPISODE_NON_FINITE, 0.0) for f in facts))
        self.returns.extend(series[N.EPISODE_RETURN])
        walked = [walked_in_training(f, self.leg_length_m) for f in facts]
        if self.adaptive is not None:
            for f, w in zip(facts, walked):
                if M.EPISODE_WIND_LEVEL in f:
                    missed = ((not w) if self.adaptive_score == "not_walking"
                              else f.get(M.EPISODE_FELL, 0.0))
                    self.adaptive.record(f[M.EPISODE_WIND_LEVEL], float(missed),
                                         f.get(FACT_LENGTH))
        if self.force is not None:
            for f, w in zip(facts, walked):
                if M.EPISODE_WIND_LEVEL in f:
                    self.force.record(f[M.EPISODE_WIND_LEVEL], walked=bool(w),
                                      fell=bool(f.get(M.EPISODE_FELL, 0.0)))
            self.force.update()  # the next iteration's episodes blow the new scales
        if level is not None:
            # Episodes of this iteration blew at `level` (set before it, at the next reset;
            # the iteration that switches may end one episode of the old level in it).
            if level != self.stage_level:
                self.stage_level, self.stage_returns = level, deque(maxlen=RETURN_WINDOW)
            self.stage_returns.extend(series[N.EPISODE_RETURN])
        # Counted here (not RLlib's lifetime counter) so that it survives checkpoints.
        new_steps = int(_finite(runners.get("num_env_steps_sampled")) or 0)
        self.env_steps += new_steps
        mean_100 = self._mean_100()

        tracked: dict[str, Any] = {
            N.TRAIN_RETURN_MEAN_100: mean_100,
            N.TRAIN_EPISODES: self.episodes,
            N.TRAIN_ENV_STEPS: self.env_steps,
            N.TRAIN_FALLS: self.falls,
            N.TRAIN_NON_FINITE_EPISODES: self.non_finite,
        }
        if facts:
            tracked[N.TRAIN_RETURN_ITER_MEAN] = _mean(series[N.EPISODE_RETURN])
            tracked[N.TRAIN_LENGTH_MEAN] = _mean(series[N.EPISODE_LENGTH])
        for key, name in ENV_FACTS.items():
            v = _mean([f[key] for f in facts if key in f])
            if v is None and key == M.EXPLORATION_SIGMA:
                v = _finite(runners.get(key))
            if v is not None:
                tracked[name] = v
        terms = sorted({k for f in facts for k in f if k.startswith(M.EPISODE_REWARD_TERM_PREFIX)})
        for key in terms:
            tracked[N.REWARD_TERM_PREFIX + key[len(M.EPISODE_REWARD_TERM_PREFIX):]] = _mean(
                [f[key] for f in facts if key in f])
        her = _finite(result.get(M.HER_RELABELED_TRANSITIONS))
        if her is not None:
            tracked[N.HER_RELABELED] = her
        off_policy = result.get(OFF_POLICY_RESULTS, {}) or {}
        for key, name in ((UPDATES_PER_ENV_STEP, N.TRAIN_UPDATES_PER_ENV_STEP),
                          (POLICY_LAG_MEAN, N.TRAIN_POLICY_LAG_MEAN),
                          (POLICY_LAG_MAX, N.TRAIN_POLICY_LAG_MAX)):
            v = _finite(off_policy.get(key))
            if v is not None:
                tracked[name] = v
        for key, value in (result.get("learners", {}).get("default_policy", {}) or {}).items():
            if isinstance(key, str) and "loss" in key:
                v = _finite(value)
                if v is not None:
                    tracked[N.LOSS_PREFIX + key] = v
        tracked[N.TIME_ITERATION_S] = float(result.get("time_this_iter_s", 0.0) or 0.0)
        if level is not None:
            tracked[N.TRAIN_WIND_LEVEL] = max(level) if isinstance(level, list) else level
        for name, value in (getattr(self, "_wind_settings_now", None) or {}).items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                tracked[N.TRAIN_WIND_SETTING_PREFIX + name] = float(value)
        tracked.update({N.TRAIN_WIND_FORCE_SCALE_PREFIX + f"level{lv}": scale
                        for lv, scale in trained_scales.items()})
        if any(w is not None for w in walked):
            tracked[N.ENV_WALKING_RATE] = _mean([float(w) for w in walked if w is not None])
        tracked.update(shares)
        if self.adaptive is not None:
            prefix = (N.TRAIN_WIND_NOT_WALKING_PREFIX if self.adaptive_score == "not_walking"
                      else N.TRAIN_WIND_FALLS_PREFIX)
            tracked.update({prefix + f"level{lv}": share
                            for lv, share in self.adaptive.fall_shares().items()})

        done = self._budget_met(budget)
        ck = self.spec.checkpoint
        # Every periodic checkpoint is tested (when test_episodes > 0), whatever ranks them:
        # under the paper's select: return too, so its grids show which checkpoints walk.
        # test_every_iterations adds tests between them; one of those is saved only when it
        # scores best so far (`improved` below, under select: test).
        periods = [int(p) for p in (ck.every_iterations, ck.test_every_iterations) if p]
        if ck.test_episodes > 0 and periods and (
                done or any((self.iteration + 1) % p == 0 for p in periods)):
            tracked.update(self._checkpoint_test())
            if self.adaptive is not None and self.adaptive_score == "tests":
                self._adaptive_from_test(tracked)
            if self.force is not None and self.force.rule.judge == "tests":
                tracked.update(self._force_edge_test())
        score = self._checkpoint_score(level)
        improved = ck.best and self.returns and score > self.best
        if improved:
            self.best = score
        return {
            SCORE: mean_100,
            CHECKPOINT_SCORE: _reported(score),
            "episodes_total": self.episodes,
            "env_steps_total": self.env_steps,
            "env_steps_this_iter": new_steps,
            "first_episode": first,
            "tracked": tracked,
            "per_episode": series,
            "done": done,
            "should_checkpoint": bool(improved),
        }

    # -------------------------------------------------------------- checkpoints --
    def save_checkpoint(self, checkpoint_dir: str):
        self.algo.save_to_path(checkpoint_dir)
        state = {
            "episodes": self.episodes, "falls": self.falls, "env_steps": self.env_steps,
            "non_finite": self.non_finite,
            "returns": list(self.returns), "best": self.best if math.isfinite(self.best) else None,
            "stage_level": self.stage_level, "stage_returns": list(self.stage_returns),
            "test_score": self.test_score if math.isfinite(self.test_score) else None,
            "iteration": self.iteration,
            "adaptive_wind": self.adaptive.state() if self.adaptive is not None else None,
            "adaptive_force": self.force.state() if self.force is not None else None,
            "spec": self.spec.to_dict(), "score": (sum(self.returns) / len(self.returns)) if self.returns else None,
        }
        # What Tune ranks the checkpoints by (a test's score, a curriculum stage's returns):
        # gustwind evaluate / export / init pick a trial folder's best by it.
        ranked = self._checkpoint_score(getattr(self, "_wind_level_now", None))
        state["checkpoint_score"] = ranked if math.isfinite(ranked) else None
        with open(os.path.join(checkpoint_dir, STATE_FILE), "w") as f:
            json.dump(state, f, indent=1)
        if self.test_chosen is not None:
            self._save_test_chosen(checkpoint_dir)
        return None

    def restore(self, checkpoint_path):
        # Tune deletes a superseded checkpoint as soon as a newer one is registered, but saves
        # the experiment state on its own timer: a driver killed in between leaves a state that
        # names a checkpoint no longer on disk, and Trainable.restore refuses it. Restore the
        # newest checkpoint the trial still has instead, with its own iteration counter (the
        # tracking callback skips the steps already logged, so nothing is logged twice).
        result = checkpoint_path
        checkpoint = getattr(result, "checkpoint", None)
        if checkpoint is not None and not os.path.isdir(checkpoint.path):
            fallback = _newest_complete(checkpoint.path)
            if fallback is None:
                raise RuntimeError(
                    f"checkpoint {checkpoint.path} is gone and its trial has no other: "
                    "start the grid again without --resume")
            path, state = fallback
            print(f"gustwind: checkpoint {checkpoint.path} is gone (deleted by Tune after the "
                  f"last experiment-state save); restoring {path}", flush=True)
            metrics = dict(result.metrics or {})
            metrics["training_iteration"] = int(state.get("iteration", metrics.get(
                "training_iteration", 0)))
            result = type(result)(checkpoint=tune.Checkpoint.from_directory(path), metrics=metrics)
        return super().restore(result)

    def load_checkpoint(self, checkpoint_dir: str):
        # A driver killed while Tune deleted a superseded checkpoint can leave the one its
        # last experiment-state snapshot names half gone: fall back to the trial's other
        # checkpoints, newest first (the metric steps follow the counters restored here).
        error: Exception | None = None
        for candidate in _restore_candidates(checkpoint_dir):
            try:
                with open(os.path.join(candidate, STATE_FILE)) as f:
                    state = json.load(f)
                self.algo.restore_from_path(candidate)
                break
            except (OSError, ValueError, EOFError) as e:
                print(f"gustwind: checkpoint {candidate} is incomplete ({e}); trying another",
                      flush=True)
                error = e
        else:
            raise RuntimeError(f"no complete checkpoint to restore near {checkpoint_dir}") from error
        self.episodes = int(state["episodes"])
        self.falls = int(state["falls"])
        self.non_finite = int(state.get("non_finite", 0))
        self.env_steps = int(state["env_steps"])
        self.returns = deque(state["returns"], maxlen=RETURN_WINDOW)
        self.best = state["best"] if state["best"] is not None else -math.inf
        # Older checkpoints have no stage record: the stage's window starts again.
        self.stage_level = state.get("stage_level")
        self.stage_returns = deque(state.get("stage_returns") or [], maxlen=RETURN_WINDOW)
        test_score = state.get("test_score")
        self.test_score = float(test_score) if test_score is not None else -math.inf
        if self.adaptive is not None:
            self.adaptive = AdaptiveWind(state.get("adaptive_wind"),
                                         per_env_step=self.adaptive_per_env_step,
                                         floor=self.adaptive_floor)
        if self.force is not None:
            self.force = AdaptiveForce(self.force.rule, state.get("adaptive_force"))
            self._force_now = None  # the restored scales go to the env runners
        self._load_test_chosen(candidate)

    def cleanup(self):
        workers = getattr(self, "_workers", None)
        if workers is not None:
            workers.stop()
        algo = getattr(self, "algo", None)
        if algo is not None:
            algo.stop()
