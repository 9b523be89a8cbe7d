"""The paper's test of a trained policy (section 3.2, Figure 12): distance walked in 10 s with
the deterministic policy, and how many of N seeded episodes it survives (no fall).

``gustwind evaluate CHECKPOINT --wind-level L [--episodes N] [--video out.mp4]`` and the
runner (after training, on each trial's best checkpoint) both call
:func:`evaluate_checkpoint`. The policy is the checkpoint's RLModule alone (no env runners,
no Ray): its deterministic action is the actor's output (DDPG) or the mode of its action
distribution (SAC, A3C), clipped to the action space. The env gets the trial's own reward and
env settings from the checkpoint's ``gustrun_trial.json``; only the wind level is chosen here.

Beside distance and survival it measures what tells walking from standing, hopping, leaping
or diving (issue 7's "stable walking"), per episode: the share of steps with at least one
foot on the ground, alternating steps, mean forward speed and the largest lateral offset;
:func:`walks` is the verdict and :data:`WALKING` its thresholds.
"""
from __future__ import annotations

import contextlib
import json
import os
import re
from typing import Callable, Optional

import numpy as np

from gustrun.schema import STATE_FILE, EvaluationSpec, TrialEnvSpec
# The verdict, the summary and the rollout live with the env (gustwind.rollout), so tools
# that need no training stack (gustwind.gaits) use the same ones; re-exported here.
from gustwind.rollout import WALKING, EvaluationSummary, WalkingCriteria, evaluate_policy, walks

__all__ = [
    "WALKING", "CheckpointError", "EvaluationSummary", "WalkingCriteria", "evaluate_checkpoint",
    "evaluate_policy", "export_policy", "find_checkpoint", "is_policy_file", "load_any_policy",
    "load_policy",
    "module_policy", "deterministic_policy",
    "load_policy_file", "walks",
]

#: Where RLlib's Algorithm.save_to_path puts the (single-agent) RLModule.
MODULE_SUBDIR = os.path.join("learner_group", "learner", "rl_module", "default_policy")


class CheckpointError(ValueError):
    """The path is not a usable checkpoint; the message says what was expected."""


#: How a command names a trial run of the tracking store instead of a path.
RUN_URI_PREFIX = "runs:/"


def local_path(path: str) -> str:
    """``path`` as the absolute local path it names (``~`` expanded, relative to the working
    directory), or CheckpointError if nothing is there. RLlib and pyarrow read a path
    without a scheme as a URI, so only absolute paths go on to them."""
    resolved = os.path.abspath(os.path.expanduser(path))
    if not os.path.exists(resolved):
        raise CheckpointError(f"{path}: no such file or directory")
    return resolved


def find_checkpoint(path: str) -> str:
    """The absolute path of the checkpoint ``path`` names: ``path`` itself if it is one; a
    trial directory's best checkpoint_*; a grid directory's (``<storage>/<experiment>/<stamp>``)
    only trial's; an experiment directory's (``<storage>/<experiment>``) newest grid's only
    trial's. A grid of several trials is a one-line error that names them."""
    path = local_path(path)
    if _is_checkpoint(path):
        return path
    best = _best_checkpoint_in(path)
    if best is not None:
        return best
    grids = sorted((sub for sub in _subdirs(path) if _GRID_STAMP.match(os.path.basename(sub))),
                   key=os.path.basename)
    for grid in reversed(grids):  # an experiment directory: its newest grid with a trial
        trials = _trials(grid)
        if trials:
            return _only_trial_checkpoint(grid, trials)
    trials = _trials(path)
    if trials:
        return _only_trial_checkpoint(path, trials)
    raise CheckpointError(f"checkpoint {path}: not an RLlib checkpoint (no {MODULE_SUBDIR}) "
                          f"and no checkpoint_* inside; give a trial's checkpoint directory")


#: A grid directory's name: its start time, then -local / -smoke (gustrun.runner).
_GRID_STAMP = re.compile(r"^\d{8}-\d{6}")


def _is_checkpoint(path: str) -> bool:
    return os.path.isdir(os.path.join(path, MODULE_SUBDIR))


def _subdirs(path: str) -> list[str]:
    if not os.path.isdir(path):
        return []
    return [os.path.join(path, n) for n in sorted(os.listdir(path))
            if os.path.isdir(os.path.join(path, n))]


def _best_checkpoint_in(trial_dir: str) -> Optional[str]:
    """A trial directory's checkpoint_* with the best score its state records, or None."""
    candidates = []
    for sub in _subdirs(trial_dir):
        if os.path.basename(sub).startswith("checkpoint_") and _is_checkpoint(sub):
            score = _ranking_score(read_checkpoint_state(sub))
            candidates.append((score if score is not None else float("-inf"),
                               os.path.basename(sub), sub))
    return max(candidates)[2] if candidates else None


def _ranking_score(state: dict) -> Optional[float]:
    """The score the trial ranked this checkpoint by, as Tune kept its best: the state's
    ``checkpoint_score``; in a checkpoint saved before that was recorded, its test score
    under ``checkpoint.select: test``, else its return(100)."""
    if "checkpoint_score" in state:
        return state["checkpoint_score"]
    select = ((state.get("spec") or {}).get("checkpoint") or {}).get("select")
    return state.get("test_score") if select == "test" else state.get("score")


def _trials(grid_dir: str) -> list[tuple[str, str]]:
    """(trial directory, its best checkpoint) of each trial in a grid directory."""
    found = ((sub, _best_checkpoint_in(sub)) for sub in _subdirs(grid_dir))
    return [(trial, best) for trial, best in found if best is not None]


def _only_trial_checkpoint(grid_dir: str, trials: list[tuple[str, str]]) -> str:
    if len(trials) > 1:
        names = [os.path.basename(trial) for trial, _ in trials]
        shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
        raise CheckpointError(f"{grid_dir}: a grid of {len(trials)} trials ({shown}); give one "
                              f"of them, e.g. {trials[0][0]}")
    return trials[0][1]


def read_checkpoint_state(checkpoint: str) -> dict:
    try:
        with open(os.path.join(checkpoint, STATE_FILE)) as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def load_policy(checkpoint: str) -> tuple[Callable[[np.ndarray], np.ndarray], dict]:
    """A deterministic obs -> action callable from the checkpoint, and the trial spec (or {})."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    # Importing the algorithms registers their classes for unpickling the module spec.
    import algos.registry  # noqa: F401

    module = RLModule.from_checkpoint(os.path.join(checkpoint, MODULE_SUBDIR))
    return module_policy(module), read_checkpoint_state(checkpoint).get("spec", {})


def module_policy(module) -> Callable[[np.ndarray], np.ndarray]:
    """A deterministic obs -> action callable of an RLModule (DDPG's actions, or the
    deterministic action of a distribution's inputs: SAC, A3C, CrossQ, DroQ): the net
    :func:`deterministic_policy` builds, on one observation at a time."""
    import torch

    module.eval()
    net = deterministic_policy(module)

    def policy(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            action = net(torch.as_tensor(obs[None], dtype=torch.float32))
        return action[0].cpu().numpy().astype(np.float32)

    return policy


#: Name of the JSON an exported policy file carries (TorchScript extra file).
POLICY_META = "gustwind_policy.json"
POLICY_SUFFIX = ".pt"
#: A policy file exported with its nets (``gustwind export --with-nets``) also carries this
#: extra file: a tar of the checkpoint's RL module (policy, critics, targets, averaged policy,
#: batch-norm statistics) and its gustwind state, laid out as in the checkpoint, so that
#: ``algorithms[i].init`` can start a trial from the file on any machine.
POLICY_NETS = "gustwind_nets.tar"


def is_policy_file(path: str) -> bool:
    """An exported policy (``gustwind export``), as opposed to a checkpoint or trial folder."""
    return os.path.isfile(os.path.expanduser(path)) and path.endswith(POLICY_SUFFIX)


def export_policy(checkpoint_path: str, out: str, *, note: str = "", with_nets: bool = False) -> str:
    """Write the deterministic policy of a checkpoint (DDPG's actor, or its averaged actor;
    the mode of SAC's, A3C's, CrossQ's and DroQ's action distribution: what
    :func:`module_policy` runs) as one small TorchScript file that carries the env settings
    it was trained on (``gustwind evaluate FILE`` runs it with no training checkpoint, Ray or
    RLlib). ``with_nets``: the file also carries the checkpoint's whole RL module
    (:data:`POLICY_NETS`), a start for ``algorithms[i].init``. Returns the path written."""
    import torch

    checkpoint = find_checkpoint(checkpoint_path)
    import algos.registry  # noqa: F401  (module classes for unpickling)
    from ray.rllib.core.rl_module.rl_module import RLModule

    module = RLModule.from_checkpoint(os.path.join(checkpoint, MODULE_SUBDIR))
    module.eval()
    # The deterministic policy's net (DDPG's averaged actor where policy_average_tau is on).
    inference_actor = getattr(module, "inference_actor", None)
    actor = inference_actor() if inference_actor is not None else getattr(module, "actor", None)
    if actor is None:
        actor = deterministic_policy(module)
    actor.eval()
    state = read_checkpoint_state(checkpoint)
    spec = state.get("spec", {})
    obs_dim = int(module.observation_space.shape[0])
    scripted = torch.jit.trace(actor, torch.zeros(1, obs_dim))
    env = TrialEnvSpec.of_stored(spec)
    meta = {
        "format": 1,
        "env": {"reward": env.reward, "settings": env.settings},
        "wind_level": spec.get("wind_level"),
        "trial": spec.get("trial"),
        "algorithm_settings": spec.get("algorithm_settings", {}),
        "env_steps": state.get("env_steps"),
        "episodes": state.get("episodes"),
        # Which checkpoint of the trial, not where it lay: no path of the exporting machine.
        "checkpoint": os.path.basename(os.path.normpath(checkpoint)),
        "note": note,
        "nets": with_nets,
    }
    extra = {POLICY_META: json.dumps(meta, indent=1)}
    if with_nets:
        extra[POLICY_NETS] = _nets_tar(checkpoint, state)
    out = os.path.expanduser(out)
    if not out.endswith(POLICY_SUFFIX):
        out += POLICY_SUFFIX
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    torch.jit.save(scripted, out, _extra_files=extra)
    return out


def _nets_tar(checkpoint: str, state: dict) -> bytes:
    """The checkpoint's RL module folder and its gustwind state (what the start's checks
    read: the spec and counters, not the returns), as tar bytes in the checkpoint's layout."""
    import io
    import tarfile

    kept = {k: state[k] for k in ("spec", "env_steps", "episodes") if k in state}
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as tar:
        tar.add(os.path.join(checkpoint, MODULE_SUBDIR), arcname=MODULE_SUBDIR)
        data = json.dumps(kept, indent=1).encode()
        info = tarfile.TarInfo(STATE_FILE)
        info.size = len(data)
        tar.addfile(info, io.BytesIO(data))
    return buffer.getvalue()


def policy_nets(path: str) -> Optional[bytes]:
    """The :data:`POLICY_NETS` tar a policy file carries, or None (exported without
    ``--with-nets``). CheckpointError if it is not an exported policy."""
    import zipfile

    path = local_path(path)
    try:
        with zipfile.ZipFile(path) as archive:  # a TorchScript file is a zip: read no nets
            names = [n for n in archive.namelist() if n.endswith(f"/extra/{POLICY_NETS}")]
            return archive.read(names[0]) if names else None
    except zipfile.BadZipFile:
        raise CheckpointError(f"policy {path}: not an exported gustwind policy") from None


@contextlib.contextmanager
def unpacked_nets(path: str):
    """Within it, a temporary folder laid out as a checkpoint (the RL module, the gustwind
    state) holding the nets of policy file ``path`` (exported ``--with-nets``), for the
    readers of checkpoints. CheckpointError if the file carries no nets."""
    import io
    import tarfile
    import tempfile

    from gustrun.console import runnable

    data = policy_nets(path)
    if data is None:
        raise CheckpointError(f"policy {path} carries its policy only, not the nets a start "
                              f"needs: export it from its checkpoint with "
                              f"`{runnable('gustwind')} export CHECKPOINT --out FILE --with-nets`")
    with tempfile.TemporaryDirectory(prefix="gustwind_nets_") as tmp:
        with tarfile.open(fileobj=io.BytesIO(data)) as tar:
            tar.extractall(tmp, filter="data")
        yield tmp


def has_averaged_policy(module) -> bool:
    """Whether the module's deterministic policy is an average of its policy's weights
    (``policy_average_tau`` > 0: CrossQ's ``average_pi``, DDPG's ``average_actor``)."""
    return (getattr(module, "average_pi", None) is not None
            or getattr(module, "average_actor", None) is not None)


def online_from_average(module) -> bool:
    """Set the module's online policy (the one that explores and learns) to its averaged
    policy, weight for weight; False if it has no average (nothing changed)."""
    for average, online in (("average_pi", "pi"), ("average_actor", "actor")):
        if getattr(module, average, None) is not None:
            getattr(module, online).load_state_dict(getattr(module, average).state_dict())
            return True
    return False


@contextlib.contextmanager
def online_policy(module):
    """Within it, the module's deterministic policy (forward_inference, and so
    :func:`deterministic_policy` and what is traced from it) is the online policy, not its
    average; a module without an average is unchanged."""
    before = getattr(module, "infer_online", False)
    module.infer_online = True
    try:
        yield module
    finally:
        module.infer_online = before


def deterministic_policy(module):
    """obs (B, obs_dim) -> the deterministic action (B, act_dim) of an RLModule, clipped to
    [-1, 1]: its actions where its forward gives them (DDPG: the actor, or the averaged one),
    else the mode of its action distribution (SAC, A3C, CrossQ, DroQ). An nn.Module that
    traces into TorchScript (export) and that the checkpoint tests and the evaluation run
    (:func:`module_policy`); torch is imported here, not with this file."""
    import torch
    from ray.rllib.core.columns import Columns

    class DeterministicPolicy(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.module = module
            self.dist_cls = None  # looked up on the first distribution (DDPG has none)

        def forward(self, obs):
            out = self.module.forward_inference({Columns.OBS: obs})
            if Columns.ACTIONS in out:
                return out[Columns.ACTIONS].clamp(-1.0, 1.0)
            if self.dist_cls is None:
                self.dist_cls = self.module.get_inference_action_dist_cls()
            dist = self.dist_cls.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic()
            return dist.sample().clamp(-1.0, 1.0)

    return DeterministicPolicy()


def load_policy_file(path: str) -> tuple[Callable[[np.ndarray], np.ndarray], dict]:
    """(obs -> action, its metadata) from an exported policy file."""
    import torch

    extra = {POLICY_META: ""}
    path = local_path(path)
    try:
        actor = torch.jit.load(path, map_location="cpu", _extra_files=extra)
    except (RuntimeError, ValueError) as e:
        raise CheckpointError(f"policy {path}: not an exported gustwind policy ({e})"[:300]) from None
    if not extra[POLICY_META]:
        from gustrun.console import runnable

        raise CheckpointError(f"policy {path}: no {POLICY_META} inside; export it with "
                              f"`{runnable('gustwind')} export CHECKPOINT --out FILE`")
    meta = json.loads(extra[POLICY_META])

    def policy(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            action = actor(torch.as_tensor(obs[None], dtype=torch.float32))
        return np.clip(action[0].numpy().astype(np.float32), -1.0, 1.0)

    return policy, meta


def fetch_mlflow_checkpoint(uri: str, tracking_uri: Optional[str], dst: str) -> str:
    """``runs:/<run_id>`` -> the trial run's logged checkpoint (``checkpoints/best``, else
    ``checkpoints/last``), downloaded into ``dst``; returns its local path."""
    from mlflow.tracking import MlflowClient

    from gustrun.tracking import resolve_tracking_uri

    run_id = uri[len(RUN_URI_PREFIX):].strip("/").split("/")[0]
    store = resolve_tracking_uri(tracking_uri)
    if store.startswith("sqlite:///") and not os.path.exists(store[len("sqlite:///"):]):
        raise CheckpointError(f"{uri}: no tracking store at {store[len('sqlite:///'):]}; give "
                              "--tracking-uri of the store the run is in")
    client = MlflowClient(store)
    try:
        client.get_run(run_id)
    except Exception:  # noqa: BLE001  (MLflow raises its own for an unknown id)
        raise CheckpointError(f"{uri}: no such run in {store}") from None
    for name in ("checkpoints/best", "checkpoints/last"):
        try:
            if client.list_artifacts(run_id, name):
                return client.download_artifacts(run_id, name, dst)
        except Exception:  # noqa: BLE001
            continue
    raise CheckpointError(f"{uri}: the run has no logged checkpoint (checkpoints/best or /last)")


def default_wind_level(path: str) -> Optional[int]:
    """The wind level a checkpoint's trial (or an exported policy) was trained at, if known."""
    if is_policy_file(path):
        try:
            return load_policy_file(path)[1].get("wind_level")
        except CheckpointError:
            return None
    try:
        return read_checkpoint_state(find_checkpoint(path)).get("spec", {}).get("wind_level")
    except CheckpointError:
        return None


def load_any_policy(path: str) -> tuple[Callable[[np.ndarray], np.ndarray], dict]:
    """(obs -> action, trial spec) from an exported policy file, a checkpoint or a trial
    directory (its best checkpoint)."""
    if is_policy_file(path):
        return load_policy_file(path)
    return load_policy(find_checkpoint(path))


def settings_text(settings: Optional[dict]) -> str:
    """``", with gust_sigma=0, ..."`` for env settings a test changed (evaluate's --set), ""
    for none: the tail of the lines and titles that name them."""
    return ", with " + ", ".join(f"{k}={v}" for k, v in settings.items()) if settings else ""


def evaluate_checkpoint(
    path: str,
    *,
    wind_level: int,
    episodes: int = EvaluationSpec.episodes,
    seed: int = EvaluationSpec.seed,
    video: Optional[str] = None,
    reward: Optional[str] = None,
    env_settings: Optional[dict] = None,
) -> EvaluationSummary:
    """Run ``episodes`` seeded deterministic episodes (10 s each unless the robot falls), in
    the policy's own env settings with ``env_settings`` (gustwind.config fields) over them."""
    from gustwind.config import check_wind_level

    # Input checks first: a bad path is one line, before PyBullet prints its banner.
    try:
        check_wind_level(wind_level, "--wind-level")
    except ValueError as e:
        raise CheckpointError(str(e)) from None
    if episodes < 1:
        raise CheckpointError(f"--episodes must be >= 1, got {episodes}")
    policy, spec = load_any_policy(path)
    from gustwind.env import GustyBipedEnv
    env_kwargs = {**TrialEnvSpec.of_stored(spec).test_env_kwargs(reward), **(env_settings or {})}
    summary = evaluate_policy(policy, env_kwargs, wind_level=int(wind_level), episodes=episodes,
                              seed=seed)
    if video:
        from gustwind.video import record_episode

        venv = GustyBipedEnv(wind_level=int(wind_level), render_mode="rgb_array", **env_kwargs)
        try:
            record_episode(venv, policy, video, seed=seed)
        finally:
            venv.close()
    return summary
