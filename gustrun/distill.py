"""gustwind distill: one policy for every wind, learnt from teachers that each walk part of it.

Reinforcement learning in every wind at once keeps finding a walk for the easy winds and
losing the hard ones (docs/results/every_wind.md), while single policies walk cells the
every-wind runs never do: the level-6 curriculum policy every crosswind to its left at
levels 4-6, the head-wind specialist head-on at level 5, and their mirror images
(gustwind.symmetry) the same winds from the other side. Distillation (DAgger: Ross, Gordon
and Bagnell 2011; the teacher-student training of legged-robot controllers) puts them into
one net: a file names, for each wind cell (Beaufort level x direction), the policy that
teaches there; the student plays every cell, mixing in the teacher's actions at a share
``beta`` that falls each iteration, every state it visits is labelled with that cell's
teacher's action, and the student is fitted to all labels so far (mean squared error).
The student's file is an exported policy (``gustwind evaluate FILE``, its robustness map),
which carries the env settings the cells were played in and its teachers.

The file (YAML):

    name: every_wind_distilled
    env: {settings: {profile: mathworks, wind_direction_sigma_rad: 0.3}}
    teachers:
      - policy: docs/results/policies/crossq_every_wind_force_curriculum_seed0_276k.pt
        levels: [0, 1, 2, 3]
        directions: [to_left, to_right, head, tail]
      - policy: docs/results/policies/d_td3_curriculum_level6_seed0_200k.pt
        mirror: true            # its mirror image teaches the mirrored wind
        levels: [5, 6]
        directions: [to_right]
    student: {hiddens: [256, 256]}
    dagger: {iterations: 8, episodes: 2}

Every cell has exactly one teacher. The rollouts' seeds start at ``dagger.seed`` (50000:
beyond the evaluation's, the checkpoint tests', the maps' and the goal check's).
"""
from __future__ import annotations

import dataclasses
import functools
import io
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from gustwind.wind import WIND_DIRECTIONS as DIRECTIONS


class DistillError(ValueError):
    """A distill file that cannot run: one line naming the field and the fix."""


@dataclass(frozen=True)
class TeacherSpec:
    policy: str
    """An exported policy file (or a checkpoint or trial folder) that teaches its cells."""
    levels: list[int]
    """The Beaufort levels it teaches."""
    directions: list[str]
    """The wind directions it teaches, by the robustness map's names (to_left, to_right, head,
    tail, wandering)."""
    mirror: bool = False
    """Teach with its mirror image: the observation mirrored in, the action mirrored out."""


@dataclass(frozen=True)
class DaggerSpec:
    iterations: int = 8
    """Rounds of rollouts and fitting; the first plays the teachers alone."""
    episodes: int = 2
    """Episodes a cell per round."""
    beta: float = 0.5
    """The share of the steps the teacher's action is played in the second round ..."""
    beta_decay: float = 0.5
    """... times this each round after (the first round: 1, the teachers alone)."""
    epochs: int = 10
    """Passes over all labels so far after each round."""
    batch_size: int = 512
    lr: float = 1e-3
    seed: int = 50_000
    """The first rollout's seed (each round's and cell's episodes take their own)."""
    workers: int = 2
    """Processes that play the rollouts."""
    balance: bool = True
    """Weigh the labels so that every cell counts the same in the loss: a cell where the
    student falls within a second gives a tenth of the labels of one it walks for 10 s, and
    the hard cells are the ones to learn."""


@dataclass(frozen=True)
class DistillSpec:
    name: str
    teachers: list[TeacherSpec]
    settings: dict = field(default_factory=dict)
    """The env settings (gustwind.config fields) the cells are played in, and the student's
    file carries (its evaluation's)."""
    reward: str = "reshaped"
    hiddens: list[int] = field(default_factory=lambda: [256, 256])
    """The student's hidden layers."""
    dagger: DaggerSpec = field(default_factory=DaggerSpec)

    def cells(self) -> dict[tuple[int, str], int]:
        """(level, direction) -> the index of its teacher."""
        return {(int(lv), d): i for i, t in enumerate(self.teachers)
                for lv in t.levels for d in t.directions}


def _fields(cls, data, where: str) -> dict:
    if not isinstance(data, dict):
        raise DistillError(f"{where}: expected a mapping, got {data!r}"[:300])
    known = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in known:
            raise DistillError(f"{where}.{key}: unknown field; the fields are {sorted(known)}")
    return dict(data)


#: A distill file's top-level fields.
FILE_FIELDS = ("name", "env", "teachers", "student", "dagger")


def load_distill(path: str) -> DistillSpec:
    """The distill file at ``path``, checked: every field's error is one line naming it."""
    import yaml

    from gustwind.config import check_wind_level, make_config

    try:
        with open(path) as f:
            raw = yaml.safe_load(f)
    except OSError as e:
        raise DistillError(f"{path}: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise DistillError(f"{path}: not YAML ({str(e).splitlines()[0]})") from None
    if not isinstance(raw, dict):
        raise DistillError("expected a mapping with name, env, teachers, student, dagger")
    unknown = sorted(set(raw) - set(FILE_FIELDS))
    if unknown:
        raise DistillError(f"{unknown[0]}: unknown field; the fields are {list(FILE_FIELDS)}")
    raw = dict(raw)
    env = raw.pop("env", None) or {}
    if not isinstance(env, dict) or set(env) - {"settings", "reward"}:
        raise DistillError("env: give {settings: {...}, reward: NAME} (the env the cells are played in)")
    raw.update({k: env[k] for k in ("settings", "reward") if k in env})
    student = raw.pop("student", None) or {}
    if not isinstance(student, dict) or set(student) - {"hiddens"}:
        raise DistillError("student: give {hiddens: [256, 256]} (the student's hidden layers)")
    if "hiddens" in student:
        raw["hiddens"] = student["hiddens"]
    if "name" not in raw or not isinstance(raw["name"], str) or not raw["name"]:
        raise DistillError("name: give the distillation a name, e.g. name: every_wind_distilled")
    dagger = DaggerSpec(**_fields(DaggerSpec, raw.pop("dagger", None) or {}, "dagger"))
    if not isinstance(dagger.balance, bool):
        raise DistillError(f"dagger.balance: true or false, got {dagger.balance!r}")
    for f in dataclasses.fields(DaggerSpec):
        if f.name == "balance":
            continue
        value = getattr(dagger, f.name)
        share, positive = f.name in ("beta", "beta_decay"), f.name == "lr"
        low = 0 if share or positive or f.name == "seed" else 1
        whole = f.type in (int, "int")
        if (not isinstance(value, (int, float)) or isinstance(value, bool)
                or (whole and not isinstance(value, int)) or not math.isfinite(value)
                or value < low or (share and value > 1) or (positive and value <= 0)):
            bound = ("in [0, 1]" if share else "a number > 0" if positive
                     else f"a whole number >= {low}")
            raise DistillError(f"dagger.{f.name}: must be {bound}, got {value!r}")
    teachers = []
    for i, t in enumerate(raw.pop("teachers", None) or []):
        where = f"teachers[{i}]"
        t = _fields(TeacherSpec, t, where)
        for key in ("policy", "levels", "directions"):
            if key not in t:
                raise DistillError(f"{where}.{key}: missing (a teacher names its policy and "
                                   "the levels and directions it teaches)")
        if not os.path.exists(os.path.expanduser(str(t["policy"]))):
            raise DistillError(f"{where}.policy: no such file or directory: {t['policy']}")
        for key in ("levels", "directions"):
            if not isinstance(t[key], list) or not t[key]:
                raise DistillError(f"{where}.{key}: give a list, e.g. "
                                   + ("[5, 6]" if key == "levels" else "[to_left, head]"))
        for j, level in enumerate(t["levels"]):
            try:
                check_wind_level(level, "the level")
            except ValueError as e:
                raise DistillError(f"{where}.levels[{j}]: {e}") from None
        for j, d in enumerate(t["directions"]):
            if d not in DIRECTIONS:
                raise DistillError(f"{where}.directions[{j}]: unknown {d!r}; choose from "
                                   f"{list(DIRECTIONS)}")
        if not isinstance(t.get("mirror", False), bool):
            raise DistillError(f"{where}.mirror: true or false, got {t['mirror']!r}")
        teachers.append(TeacherSpec(**t))
    if not teachers:
        raise DistillError("teachers: name at least one teacher (policy, levels, directions)")
    seen: dict = {}
    for i, t in enumerate(teachers):
        for lv in t.levels:
            for d in t.directions:
                if (lv, d) in seen:
                    raise DistillError(f"teachers[{i}]: level {lv} {d} is taught by "
                                       f"teachers[{seen[(lv, d)]}] already; one teacher a cell")
                seen[(lv, d)] = i
    hiddens = raw.get("hiddens", [256, 256])
    if not isinstance(hiddens, list) or not hiddens or not all(
            isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in hiddens):
        raise DistillError(f"student.hiddens: a list of layer widths, e.g. [256, 256], got {hiddens!r}")
    spec = DistillSpec(teachers=teachers, dagger=dagger, **raw)
    if not isinstance(spec.settings, dict):
        raise DistillError(f"env.settings: a mapping of gustwind.config fields, got {spec.settings!r}")
    try:
        make_config(**spec.settings)
    except (TypeError, ValueError) as e:
        raise DistillError(f"env.settings: {e}"[:300]) from None
    return spec


# ---------------------------------------------------------------- the student --
def _student_net(obs_dim: int, act_dim: int, hiddens, mean, std):
    import torch
    from torch import nn

    class Student(nn.Module):
        """obs -> action in [-1, 1]: the observation standardised by the first round's
        statistics (kept in the net), an MLP, tanh."""

        def __init__(self):
            super().__init__()
            self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32))
            self.register_buffer("std", torch.as_tensor(std, dtype=torch.float32))
            layers, width = [], obs_dim
            for h in hiddens:
                layers += [nn.Linear(width, h), nn.ReLU()]
                width = h
            layers.append(nn.Linear(width, act_dim))
            self.net = nn.Sequential(*layers)

        def forward(self, obs):
            return torch.tanh(self.net((obs - self.mean) / self.std))

    return Student()


def _scripted_bytes(net, obs_dim: int) -> bytes:
    import torch

    net.eval()
    buffer = io.BytesIO()
    torch.jit.save(torch.jit.trace(net, torch.zeros(1, obs_dim)), buffer)
    return buffer.getvalue()


@functools.lru_cache(maxsize=1)
def _student_policy(script: bytes):
    """The student of ``script`` as obs -> action, loaded once per worker and round."""
    from gustrun.test_workers import policy_of

    return policy_of(script)


@functools.lru_cache(maxsize=8)
def teacher_policy(path: str, mirror: bool):
    """obs -> action of the policy at ``path`` (an exported file, a checkpoint or a trial),
    or of its mirror image: the observation mirrored in, the action mirrored out."""
    from algos.console import quiet_known_notices
    from gustrun.evaluate import load_any_policy
    from gustwind.symmetry import mirror_action, mirror_observation

    quiet_known_notices()
    policy = load_any_policy(path)[0]
    if not mirror:
        return policy
    return lambda obs: mirror_action(policy(mirror_observation(obs)))


def _rollout(teacher: TeacherSpec, env_kwargs: dict, level: int, direction: str, seed: int,
             beta: float, student: Optional[bytes]):
    """One episode in one cell: the teacher acts at a share ``beta`` of the steps (drawn from
    ``seed``), the student at the rest; returns (observations, the teacher's actions,
    the episode's walking verdict, its distance)."""
    import torch

    from gustwind.env import GustyBipedEnv
    from gustwind.rollout import judged_episode

    torch.set_num_threads(1)
    teach = teacher_policy(teacher.policy, teacher.mirror)
    learn = _student_policy(student) if student is not None else None
    rng = np.random.default_rng(seed)
    obs_seen, labels = [], []

    def act(obs):
        label = np.clip(np.asarray(teach(obs), dtype=np.float32), -1.0, 1.0)
        obs_seen.append(np.asarray(obs, dtype=np.float32))
        labels.append(label)
        if learn is None or rng.random() < beta:
            return label
        return np.asarray(learn(obs), dtype=np.float32)

    env = GustyBipedEnv(wind_level=int(level), **{**env_kwargs, **DIRECTIONS[direction]})
    try:
        facts = judged_episode(env, act, seed)
    finally:
        env.close()
    return np.stack(obs_seen), np.stack(labels), bool(facts.walking), float(facts.distance_m)


def cell_weights(which: np.ndarray) -> np.ndarray:
    """Each label's weight from its cell's index (``dagger.balance``): every cell with labels
    the same total weight, the weights' mean 1."""
    counts = np.bincount(which).astype(np.float64)
    return len(which) / (np.count_nonzero(counts) * counts[which])


def _fit(net, opt, obs, act, dagger: DaggerSpec, rng, weights=None) -> float:
    """``dagger.epochs`` passes of the optimiser ``opt`` over the labels (each label's squared
    error times its weight, where given: mean 1); the last pass's mean loss."""
    import torch

    torch.manual_seed(int(rng.integers(2 ** 31)))
    x, y = torch.as_tensor(obs), torch.as_tensor(act)
    w = torch.ones(len(x)) if weights is None else torch.as_tensor(weights, dtype=torch.float32)
    net.train()
    loss_sum, batches = 0.0, 0
    for _ in range(dagger.epochs):
        order = torch.as_tensor(rng.permutation(len(x)))
        loss_sum, batches = 0.0, 0
        for start in range(0, len(x), dagger.batch_size):
            idx = order[start:start + dagger.batch_size]
            loss = torch.mean(w[idx, None] * (net(x[idx]) - y[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            loss_sum, batches = loss_sum + loss.item(), batches + 1
    loss = loss_sum / max(batches, 1)
    if not math.isfinite(loss):
        raise FloatingPointError(f"distill: the student's loss is {loss} (non-finite)")
    return loss


class _Tracker:
    """The distillation's MLflow run (experiment ``spec.name``, tag role=distill): its
    settings as params, each round's loss, labels, beta and walks as metrics (step = the
    round), the student and its record as artifacts."""

    def __init__(self, spec: DistillSpec, uri: str):
        from mlflow.tracking import MlflowClient

        self.client = MlflowClient(uri)
        found = self.client.get_experiment_by_name(spec.name)
        experiment = found.experiment_id if found else self.client.create_experiment(spec.name)
        self.run_id = self.client.create_run(experiment, run_name=spec.name,
                                             tags={"role": "distill"}).info.run_id
        params = {f"dagger.{k}": v for k, v in dataclasses.asdict(spec.dagger).items()}
        params["student.hiddens"] = spec.hiddens
        params["env.reward"] = spec.reward
        params.update({f"env.settings.{k}": v for k, v in spec.settings.items()})
        for i, t in enumerate(spec.teachers):
            params.update({f"teachers.{i}.{k}": v for k, v in dataclasses.asdict(t).items()})
        from mlflow.entities import Param

        self.client.log_batch(self.run_id, params=[Param(k, str(v)[:500])
                                                   for k, v in params.items()])

    def round(self, record: dict) -> None:
        from mlflow.entities import Metric

        now, step = int(time.time() * 1000), int(record["round"])
        values = {"distill/loss": record["loss"], "distill/labels": record["labels"],
                  "distill/beta": record["beta"]}
        by_level: dict[int, list] = {}
        for cell, share in record["walked"].items():
            by_level.setdefault(int(cell.split(":")[0]), []).append(share)
        values.update({f"distill/walking_rate/level{lv}": sum(v) / len(v)
                       for lv, v in by_level.items()})
        values["distill/walking_rate"] = (sum(record["walked"].values())
                                          / len(record["walked"]))
        self.client.log_batch(self.run_id, metrics=[Metric(k, float(v), now, step)
                                                    for k, v in values.items()])

    def end(self, paths: list[str], status: str = "FINISHED") -> None:
        for path in paths:
            self.client.log_artifact(self.run_id, path)
        self.client.set_terminated(self.run_id, status)


def distill(spec: DistillSpec, out: str, *, say=print, tracking_uri: Optional[str] = None) -> dict:
    """Run the DAgger rounds of ``spec`` and write the student as a policy file at ``out``;
    returns the record written beside it (``<out>.json``): each round's beta, labels, loss
    and the share of its episodes that walked per cell."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    import torch

    from gustrun.evaluate import POLICY_SUFFIX
    from gustwind.config import RANDOMISED_WIND_FIELDS

    d = spec.dagger
    env_kwargs = {**{k: v for k, v in spec.settings.items() if k not in RANDOMISED_WIND_FIELDS},
                  "reward": spec.reward}
    cells = sorted(spec.cells().items())
    index = {cell: i for i, (cell, _) in enumerate(cells)}
    rng = np.random.default_rng(d.seed)
    torch.manual_seed(d.seed)  # the student's first weights
    obs_all, act_all, cell_of, rounds = [], [], [], []
    net, script, started = None, None, time.monotonic()
    tracker = _Tracker(spec, tracking_uri) if tracking_uri else None
    context = multiprocessing.get_context("spawn")  # not fork: torch's threads do not copy
    with ProcessPoolExecutor(max(1, int(d.workers)), mp_context=context) as pool:
        for it in range(int(d.iterations)):
            beta = 1.0 if it == 0 else d.beta * d.beta_decay ** (it - 1)
            jobs = [((lv, di), pool.submit(_rollout, spec.teachers[ti], env_kwargs, lv, di,
                                           d.seed + 10_000 * it + 100 * ci + e, beta, script))
                    for ci, ((lv, di), ti) in enumerate(cells) for e in range(int(d.episodes))]
            walked: dict[str, list] = {}
            for (lv, di), job in jobs:
                obs, act, walk, _ = job.result()
                obs_all.append(obs)
                act_all.append(act)
                cell_of.append(np.full(len(obs), index[(lv, di)]))
                walked.setdefault(f"{lv}:{di}", []).append(walk)
            obs, act = np.concatenate(obs_all), np.concatenate(act_all)
            if net is None:
                std = obs.std(axis=0)
                net = _student_net(obs.shape[1], act.shape[1], spec.hiddens, obs.mean(axis=0),
                                   np.where(std > 1e-6, std, 1.0))
                opt = torch.optim.Adam(net.parameters(), lr=d.lr)
            weights = cell_weights(np.concatenate(cell_of)) if d.balance else None
            loss = _fit(net, opt, obs, act, d, rng, weights)
            script = _scripted_bytes(net, obs.shape[1])
            share = {cell: sum(w) / len(w) for cell, w in walked.items()}
            rounds.append({"round": it, "beta": beta, "labels": int(len(obs)), "loss": loss,
                           "walked": share})
            if tracker is not None:
                tracker.round(rounds[-1])
            by_level: dict[int, list] = {}
            for cell, w in walked.items():
                by_level.setdefault(int(cell.split(":")[0]), []).extend(w)
            levels = " ".join(f"L{lv} {sum(w)}/{len(w)}" for lv, w in sorted(by_level.items()))
            record = _write_student(spec, net, out, rounds, obs_all)  # a cut run keeps it
            say(f"[round {it + 1}/{d.iterations}] beta {beta:.3f}: walked {levels}; "
                f"{len(obs):,} labels, loss {loss:.4f}  (elapsed {time.monotonic() - started:.0f} s)")
    if tracker is not None:
        tracker.end([record["out"], record["out"][:-len(POLICY_SUFFIX)] + ".json"])
    return record


def _write_student(spec: DistillSpec, net, out: str, rounds: list, obs_all: list) -> dict:
    """The student as a policy file at ``out`` (its metadata: the env it was taught in, its
    teachers, the rounds so far) and its record beside it (``<out>.json``); the record."""
    import torch

    from gustrun.evaluate import POLICY_META, POLICY_SUFFIX

    d = spec.dagger
    meta = {
        "format": 1,
        "env": {"reward": spec.reward, "settings": spec.settings},
        "wind_level": max(lv for lv, _ in spec.cells()),
        "trial": spec.name,
        "algorithm_settings": {"actor_hiddens": list(spec.hiddens)},
        "env_steps": int(sum(len(o) for o in obs_all)),
        "episodes": int(len(rounds) * d.episodes * len(spec.cells())),
        "checkpoint": f"round {len(rounds)} of {d.iterations}",
        "note": f"distilled (DAgger, {len(rounds)} of {d.iterations} rounds, seed {d.seed}) from "
                + "; ".join(f"{os.path.basename(t.policy)}{' mirrored' if t.mirror else ''} at "
                            f"levels {t.levels} x {t.directions}" for t in spec.teachers),
        "nets": False,
        "distilled_from": [dataclasses.asdict(t) for t in spec.teachers],
    }
    if not out.endswith(POLICY_SUFFIX):
        out += POLICY_SUFFIX
    os.makedirs(os.path.dirname(os.path.abspath(out)) or ".", exist_ok=True)
    net.eval()
    obs_dim = int(obs_all[0].shape[1])
    torch.jit.save(torch.jit.trace(net, torch.zeros(1, obs_dim)), out,
                   _extra_files={POLICY_META: json.dumps(meta, indent=1)})
    record = {"spec": dataclasses.asdict(spec), "rounds": rounds, "out": out}
    with open(out[:-len(POLICY_SUFFIX)] + ".json", "w") as f:
        json.dump(record, f, indent=1)
    return record


def main_distill(path: str, out: Optional[str], tracking_uri: Optional[str] = None,
                 seed: Optional[int] = None) -> int:
    """`gustwind distill FILE --out STUDENT.pt [--seed N] [--tracking-uri URI]`: the exit
    status (2 with a one-line error before any rollout). ``seed`` replaces dagger.seed."""
    from gustrun.tracking import TrackingError, check_reachable, resolve_tracking_uri

    try:
        spec = load_distill(path)
        if seed is not None:
            if seed < 0:
                raise DistillError(f"--seed: must be a whole number >= 0, got {seed}")
            spec = dataclasses.replace(spec, dagger=dataclasses.replace(spec.dagger, seed=seed))
    except DistillError as e:
        print(f"gustwind distill: {path}: {e}", file=sys.stderr)
        return 2
    uri = resolve_tracking_uri(tracking_uri)
    try:
        check_reachable(uri)
    except TrackingError as e:
        print(f"gustwind distill: {e}", file=sys.stderr)
        return 2
    out = out or os.path.join("reports", "distill", spec.name + ".pt")
    n = len(spec.cells())
    print(f"distill {spec.name}: {len(spec.teachers)} teacher(s), {n} cells, "
          f"{spec.dagger.iterations} rounds of {spec.dagger.episodes} episode(s) a cell, "
          f"seeds {spec.dagger.seed} on, {spec.dagger.workers} worker(s)", flush=True)
    record = distill(spec, out, say=lambda line: print(line, flush=True), tracking_uri=uri)
    print(f"wrote {record['out']}")
    print(f"the run is in {uri} (experiment {spec.name}, tag role=distill)")
    return 0
