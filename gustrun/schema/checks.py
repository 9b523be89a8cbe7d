"""The experiment schema's semantic checks: the rules that join several fields (the
converter, gustrun.schema.convert, checks each field's type), and the env's and the
algorithms' own validation run on the file's settings before anything starts."""
from __future__ import annotations

import math

from gustrun.schema.convert import build
from gustrun.schema.spec import (DDPG_VARIANTS, PER_TRIAL_RESOURCES, VARIANT_ALGORITHMS,
                                 EnvRunnersSpec, Experiment, ExperimentError)


def _check_stage_steps(stages: list, where: str, err) -> None:
    """A curriculum's stages start at env step 0 and their env steps grow."""
    last = -1
    for i, (steps, _) in enumerate(stages):
        if steps <= last:
            err(f"{where}[{i}]", f"env_steps must grow from stage to stage, got {steps} after {last}")
        last = steps
    if stages[0][0] != 0:
        err(f"{where}[0]", f"the first stage starts at 0 env steps, got {stages[0][0]}")


def _check_curriculum(exp: Experiment, err, check_wind_level) -> None:
    stages = exp.env.wind_curriculum
    where = "env.wind_curriculum"
    example = "e.g. [[0, 3], [50000, 4], [100000, 6]]"
    if not stages:
        err(where, f"give at least one [env_steps, level] stage, {example}, or leave it out")
        return
    lists = [isinstance(stage, (list, tuple)) and len(stage) == 2 and isinstance(stage[1], list)
             for stage in stages]
    for i, stage in enumerate(stages):
        if (not isinstance(stage, (list, tuple)) or len(stage) != 2
                or isinstance(stage[0], bool) or not isinstance(stage[0], int)
                or not (lists[i] or (isinstance(stage[1], int) and not isinstance(stage[1], bool)))):
            err(f"{where}[{i}]", f"expected [env_steps, level] (two integers) or [env_steps, "
                                 f"[levels]], got {stage!r}")
            return
        _, level = stage
        try:
            if lists[i]:
                if not level:
                    raise ValueError("a stage's list needs at least one level, e.g. [0, 1, 2, 3]")
                for value in level:
                    check_wind_level(value, "each level of the list")
            else:
                check_wind_level(level, "the level")
        except ValueError as e:
            err(f"{where}[{i}]", str(e))
    _check_stage_steps(stages, where, err)
    if any(lists):
        if not all(lists):
            err(where, "give every stage's level as a list (e.g. [60000, [0, 1, 2, 3, 4]]) "
                       "or none: a list stage draws each episode's level, an integer blows one")
        if "episode_wind_levels" in exp.env.settings:
            err("env.settings.episode_wind_levels", "a wind_curriculum of level lists gives "
                "the levels the episodes draw from; remove episode_wind_levels")
        if len(exp.env.wind_levels) != 1:
            err("env.wind_levels", f"with a wind_curriculum, one level (it names the trial), "
                                   f"got {exp.env.wind_levels}")
    elif list(exp.env.wind_levels) != [stages[0][1]]:
        err("env.wind_levels", f"with a wind_curriculum, the one level it starts at: "
                               f"[{stages[0][1]}], got {exp.env.wind_levels}")


def _check_settings_curriculum(exp: Experiment, err) -> None:
    from gustwind.config import CURRICULUM_SETTINGS, make_config

    stages = exp.env.settings_curriculum
    where = "env.settings_curriculum"
    if not stages:
        err(where, "give at least one [env_steps, {setting: value}] stage, e.g. [[0, "
                   "{wind_force_scale: 0.6}], [100000, {}]], or leave it out")
        return
    for i, stage in enumerate(stages):
        if (not isinstance(stage, (list, tuple)) or len(stage) != 2
                or isinstance(stage[0], bool) or not isinstance(stage[0], int)
                or not isinstance(stage[1], dict)):
            err(f"{where}[{i}]", f"expected [env_steps, {{setting: value, ...}}], got {stage!r}")
            return
        _, settings = stage
        for name in settings:
            if name not in CURRICULUM_SETTINGS:
                err(f"{where}[{i}].{name}", "only the wind's settings change during training: "
                    f"{', '.join(CURRICULUM_SETTINGS)} (the levels: env.wind_curriculum)")
                return
        try:  # the stage's values on the file's settings, as the env runners will have them
            make_config(**{**exp.env.settings, **settings})
        except (TypeError, ValueError) as e:
            err(f"{where}[{i}]", str(e))
    _check_stage_steps(stages, where, err)


def _drawn_levels(exp: Experiment) -> list:
    """Every level some training episode may draw: a wind_curriculum's level lists, else
    env.settings.episode_wind_levels."""
    stages = exp.env.wind_curriculum or []
    return ([s for stage in stages if isinstance(stage, (list, tuple)) and len(stage) == 2
             and isinstance(stage[1], list) for s in stage[1]]
            or list(exp.env.settings.get("episode_wind_levels") or []))


def _check_force_adaptive(exp: Experiment, err, check_wind_level) -> None:
    rule, where = exp.env.wind_force_adaptive, "env.wind_force_adaptive"
    if not rule.levels:
        err(f"{where}.levels", "name the levels whose training force adapts, e.g. [5, 6]")
    drawn = set(_drawn_levels(exp))
    for i, level in enumerate(rule.levels):
        try:
            check_wind_level(level, "the level")
        except ValueError as e:
            err(f"{where}.levels[{i}]", str(e))
            continue
        if level not in drawn:
            err(f"{where}.levels[{i}]", f"level {level} is not one the training episodes draw "
                f"({sorted(drawn) or 'none'}: env.settings.episode_wind_levels or a "
                "wind_curriculum of level lists); drop it or add it to the draws")
    if len(set(rule.levels)) != len(rule.levels):
        err(f"{where}.levels", f"duplicate levels in {rule.levels}")
    if not 0 < rule.start <= 1:
        err(f"{where}.start", f"must be in (0, 1] (a share of the level's force), got {rule.start!r}")
    if not 0 < rule.step <= 1:
        err(f"{where}.step", f"must be in (0, 1], e.g. 0.05, got {rule.step!r}")
    if not 0 <= rule.lower_at < rule.raise_at <= 1:
        err(f"{where}.raise_at", "needs 0 <= lower_at < raise_at <= 1 (shares of episodes "
            f"that survived), got lower_at {rule.lower_at!r} and raise_at {rule.raise_at!r}")
    if rule.episodes < 1:
        err(f"{where}.episodes", f"must be >= 1, got {rule.episodes!r}")
    if rule.judge == "tests" and not exp.checkpoint.test_episodes:
        err(f"{where}.judge", "tests judges each level at the checkpoint tests: give "
            "checkpoint.test_episodes > 0, or judge walked or survived")
    named = ["env.settings"] if "level_force_scales" in exp.env.settings else []
    named += [f"env.settings_curriculum[{i}]"
              for i, stage in enumerate(exp.env.settings_curriculum or [])
              if isinstance(stage, (list, tuple)) and len(stage) == 2
              and isinstance(stage[1], dict) and "level_force_scales" in stage[1]]
    for name in named:
        err(f"{name}.level_force_scales", "wind_force_adaptive sets the training levels' force "
            "scales itself; remove level_force_scales or wind_force_adaptive")
    if exp.checkpoint.select != "test":
        err(where, "needs checkpoint.select: test (training returns at a changing force do not "
            "rank checkpoints)")


def check_semantics(exp: Experiment, err) -> None:
    """Report to ``err`` every rule of the file that joins fields (the types are the
    converter's): the grid is not empty, levels and seeds are valid, budgets, resources and
    checkpoint selection make sense."""
    from gustwind.config import check_wind_level  # pure dataclasses, no PyBullet

    if not exp.name.replace("-", "").replace("_", "").replace(".", "").isalnum():
        err("name", f"use letters, digits, '-', '_' or '.', got {exp.name!r}")
    if not exp.env.wind_levels:
        err("env.wind_levels", "empty grid: give at least one Beaufort level, e.g. [3]")
    for i, level in enumerate(exp.env.wind_levels):
        try:
            check_wind_level(level, "the level")
        except ValueError as e:
            err(f"env.wind_levels[{i}]", str(e))
    if len(set(exp.env.wind_levels)) != len(exp.env.wind_levels):
        err("env.wind_levels", f"duplicate levels in {exp.env.wind_levels}")
    if exp.env.wind_curriculum is not None:
        _check_curriculum(exp, err, check_wind_level)
    if exp.env.settings_curriculum is not None:
        _check_settings_curriculum(exp, err)
    if exp.env.wind_force_adaptive is not None:
        _check_force_adaptive(exp, err, check_wind_level)
    if exp.env.wind_adaptive:
        if len(set(_drawn_levels(exp))) < 2:
            err("env.wind_adaptive", "weights the levels each training episode draws from: give "
                "env.settings.episode_wind_levels (e.g. [0, 1, 2, 3, 4, 5, 6]) or a "
                "wind_curriculum of level lists, or remove wind_adaptive")
        if exp.env.wind_adaptive_score == "tests" and not exp.checkpoint.test_episodes:
            err("env.wind_adaptive_score", "tests weighs the levels by the checkpoint tests: "
                "give checkpoint.test_episodes > 0, or another score")
        if exp.checkpoint.select != "test":
            err("env.wind_adaptive", "needs checkpoint.select: test (training returns at a "
                "changing wind do not rank checkpoints)")
    floor = exp.env.wind_adaptive_floor
    if not (isinstance(floor, (int, float)) and not isinstance(floor, bool)
            and math.isfinite(floor) and floor >= 0):
        err("env.wind_adaptive_floor", f"must be a finite number >= 0 (a level's weight "
            f"beyond its score, e.g. 0.1 or 1), got {floor!r}")
    for name, default in (("wind_adaptive_score", "falls"), ("wind_adaptive_share", "episodes"),
                          ("wind_adaptive_floor", 0.1)):
        if getattr(exp.env, name) != default and not exp.env.wind_adaptive:
            err(f"env.{name}", "weighs the levels only with env.wind_adaptive: true; "
                f"add it, or remove {name}")
    if not exp.algorithms:
        err("algorithms", "empty grid: give at least one algorithm, e.g. [{name: ddpg}]")
    if not exp.seeds:
        err("seeds", "empty grid: give at least one seed, e.g. [0]")
    if len(set(exp.seeds)) != len(exp.seeds):
        err("seeds", f"duplicate seeds in {exp.seeds}")
    for i, s in enumerate(exp.seeds):
        if s < 0:
            err(f"seeds[{i}]", f"seeds must be >= 0, got {s}")
    for i, algo in enumerate(exp.algorithms):
        where = f"algorithms[{i}]"
        if algo.env_runners is not None:
            build(EnvRunnersSpec, algo.env_runners, f"{where}.env_runners", err)
        if algo.resources is not None:
            for key, value in algo.resources.items():
                if key not in PER_TRIAL_RESOURCES:
                    err(f"{where}.resources.{key}",
                        f"unknown field; allowed here: {', '.join(PER_TRIAL_RESOURCES)}")
                if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                    err(f"{where}.resources.{key}", f"expected a number >= 0, got {value!r}")
        if algo.init_with and not algo.init:
            err(f"{where}.init_with", "carries state from the start's checkpoint: give "
                                      f"{where}.init too, or remove it")
        if len(set(algo.init_with)) != len(algo.init_with):
            err(f"{where}.init_with", f"names an item twice in {algo.init_with}")
        if algo.variants is not None:
            if algo.name not in VARIANT_ALGORITHMS:
                err(f"{where}.variants", f"only {list(VARIANT_ALGORITHMS)} have variants; remove it "
                                         f"for {algo.name!r}")
            if not algo.variants:
                err(f"{where}.variants", "empty grid: list variants (A, B, C, D) or remove the field")
            for j, v in enumerate(algo.variants):
                if v not in DDPG_VARIANTS:
                    err(f"{where}.variants[{j}]", f"unknown variant {v!r}; choose from {sorted(DDPG_VARIANTS)}")
            clash = sorted(set(algo.settings) & {"adaptive_exploration", "her"})
            if clash:
                err(f"{where}.settings.{clash[0]}", "set by the variants; remove it or drop `variants`")
            if algo.reward is not None:
                err(f"{where}.reward", "set by the variants (A, C standard; B, D reshaped); remove it")
    labels = [m.label for m in exp.methods()]
    dup = sorted({lb for lb in labels if labels.count(lb) > 1})
    if dup:
        err("algorithms", f"two methods are both called {dup[0]!r}; give one a `label`")
    b = exp.budget
    if (b.episodes is None) == (b.env_steps is None):
        err("budget", "give exactly one of episodes, env_steps (e.g. budget: {episodes: 5000})")
    for name in ("episodes", "env_steps"):
        v = getattr(b, name)
        if v is not None and v < 1:
            err(f"budget.{name}", f"must be >= 1, got {v}")
    for m in exp.methods():
        r = m.env_runners
        pre = f"{m.where}.env_runners" if exp.algorithms[m.index].env_runners else "env_runners"
        if r.num_env_runners < 0:
            err(f"{pre}.num_env_runners", f"must be >= 0, got {r.num_env_runners}")
        if r.num_envs_per_env_runner < 1:
            err(f"{pre}.num_envs_per_env_runner", f"must be >= 1, got {r.num_envs_per_env_runner}")
        if r.num_cpus_per_env_runner < 0:
            err(f"{pre}.num_cpus_per_env_runner", f"must be >= 0, got {r.num_cpus_per_env_runner}")
        if r.max_num_env_runner_restarts < 0:
            err(f"{pre}.max_num_env_runner_restarts", f"must be >= 0, got {r.max_num_env_runner_restarts}")
        pre = f"{m.where}.resources" if exp.algorithms[m.index].resources else "resources"
        if m.resources.num_learners < 0:
            err(f"{pre}.num_learners", f"must be >= 0, got {m.resources.num_learners}")
        for key in ("num_cpus_per_learner", "num_gpus_per_learner"):
            if getattr(m.resources, key) < 0:
                err(f"{pre}.{key}", f"must be >= 0, got {getattr(m.resources, key)}")
    if b.iteration_env_steps is not None and b.iteration_env_steps < 1:
        err("budget.iteration_env_steps", f"must be >= 1 or null, got {b.iteration_env_steps}")
    res = exp.resources
    if res.num_cpus_for_main_process < 0:
        err("resources.num_cpus_for_main_process", f"must be >= 0, got {res.num_cpus_for_main_process}")
    if res.max_concurrent_trials is not None and res.max_concurrent_trials < 1:
        err("resources.max_concurrent_trials", f"must be >= 1 or null, got {res.max_concurrent_trials}")
    if res.local_num_cpus is not None and res.local_num_cpus < 1:
        err("resources.local_num_cpus", f"must be >= 1 or null, got {res.local_num_cpus}")
    if exp.checkpoint.every_iterations < 0:
        err("checkpoint.every_iterations", f"must be >= 0, got {exp.checkpoint.every_iterations}")
    if exp.checkpoint.max_failures < 0:
        err("checkpoint.max_failures", f"must be >= 0, got {exp.checkpoint.max_failures}")
    if exp.checkpoint.select not in ("return", "test"):
        err("checkpoint.select", f"expected 'return' or 'test', got {exp.checkpoint.select!r}")
    if exp.checkpoint.test_episodes < 0:
        err("checkpoint.test_episodes", f"must be >= 0 (0: no checkpoint tests), got "
                                        f"{exp.checkpoint.test_episodes}")
    every_test = exp.checkpoint.test_every_iterations
    if isinstance(every_test, int) and every_test < 1:  # the type: convert.py
        err("checkpoint.test_every_iterations", f"expected an iteration count >= 1 or null "
                                                f"(only periodic checkpoints are tested), got {every_test!r}")
    if exp.checkpoint.test_workers < 1:
        err("checkpoint.test_workers", f"must be >= 1 (1: the trial's own process), got "
                                       f"{exp.checkpoint.test_workers}")
    if exp.checkpoint.test_online_policy:
        if exp.checkpoint.test_episodes < 1:
            err("checkpoint.test_online_policy", "needs checkpoint tests (test_episodes >= 1)")
        for m in exp.methods():
            if not float(m.settings.get("policy_average_tau", 0.0) or 0.0) > 0.0:
                err("checkpoint.test_online_policy",
                    f"{m.label}'s policy is not averaged (set {m.where}.settings."
                    "policy_average_tau > 0, e.g. 0.001, or remove test_online_policy)")
    stop = exp.checkpoint.test_stop_below
    if stop is not None and not (isinstance(stop, (int, float)) and not isinstance(stop, bool)
                                 and 0.0 < stop <= 1.0):
        err("checkpoint.test_stop_below", f"expected a walking share in (0, 1] (e.g. 0.8) or "
                                          f"null (every test episode runs), got {stop!r}")
    directions = exp.checkpoint.test_wind_directions
    if directions is not None:
        from gustwind.wind import WIND_DIRECTIONS as DIRECTIONS

        if not isinstance(directions, list) or not directions:
            err("checkpoint.test_wind_directions", f"expected a non-empty list of directions "
                f"({', '.join(DIRECTIONS)}) or null, got {directions!r}")
        for i, name in enumerate(directions):
            if not isinstance(name, str) or name not in DIRECTIONS:
                err(f"checkpoint.test_wind_directions[{i}]", f"unknown direction {name!r} "
                    f"(one of {', '.join(DIRECTIONS)})")
        if len(set(directions)) != len(directions):
            err("checkpoint.test_wind_directions", f"names a direction twice: {directions!r}")
    if exp.checkpoint.select == "test":
        if exp.checkpoint.test_episodes < 1:
            err("checkpoint.test_episodes", f"must be >= 1 with select: test, got "
                                            f"{exp.checkpoint.test_episodes}")
        if exp.checkpoint.every_iterations < 1 and not every_test:
            err("checkpoint.select", "'test' (the default) runs at the periodic checkpoints: "
                                     "set checkpoint.every_iterations >= 1, or select: return")
        for i, level in enumerate(exp.checkpoint.test_wind_levels or []):
            try:
                check_wind_level(level)
            except ValueError as e:
                err(f"checkpoint.test_wind_levels[{i}]", str(e))
    if exp.evaluation.episodes < 0:
        err("evaluation.episodes", f"must be >= 0, got {exp.evaluation.episodes}")
    if exp.evaluation.wind_levels is not None:
        levels = exp.evaluation.wind_levels
        if not isinstance(levels, list) or not levels:
            err("evaluation.wind_levels", f"expected a non-empty list of Beaufort levels, e.g. "
                                          f"[3, 4, 5, 6], got {levels!r}")
        for i, level in enumerate(levels):
            try:
                check_wind_level(level, "the level")
            except ValueError as e:
                err(f"evaluation.wind_levels[{i}]", str(e))
        if len(set(map(str, levels))) != len(levels):
            err("evaluation.wind_levels", f"duplicate levels in {levels}")


def check_component_settings(exp: Experiment, err=None) -> None:
    """Validate env settings and every method's algorithm settings by building their configs."""
    if err is None:
        def err(where, message):
            raise ExperimentError(f"{exp.path}: {where}: {message}")
    from gustwind.config import make_config as make_env_config

    for key in ("wind_level", "reward"):
        if key in exp.env.settings:
            err(f"env.settings.{key}", f"set it with env.{'wind_levels' if key == 'wind_level' else key}")
    try:
        make_env_config(wind_level=exp.env.wind_levels[0], reward=exp.env.reward, **exp.env.settings)
    except (ValueError, TypeError) as e:
        err("env.settings", str(e))
    from algos.registry import build_algorithm_config
    from algos.settings import SettingsError

    seen = set()
    for m in exp.methods():
        key = (m.algorithm, repr(sorted(m.settings.items())), m.env_runners.num_env_runners)
        if key in seen:
            continue
        seen.add(key)
        try:
            # validate(): the same checks train runs, before anything starts (with the
            # method's env-runner count, which async_sampling needs).
            build_algorithm_config(m.algorithm, m.settings).env_runners(
                num_env_runners=m.env_runners.num_env_runners).validate()
        except SettingsError as e:
            for name, message in e.errors:
                err(f"{m.where}.settings.{name}", message)
        except (ValueError, TypeError) as e:  # RLlib's own checks
            for msg in str(e).splitlines():
                err(f"{m.where}.settings", msg)
