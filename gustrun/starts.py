"""Trained starts (``algorithms[i].init``): each method's checkpoint found and checked on the
driver, before Ray starts, so that a start that cannot work is one line naming the field
(no such folder, another algorithm's checkpoint, other observations, nets of another shape)
instead of a trial failing on the cluster. The trial itself loads the nets
(gustrun.trainable.GustTrial._start_from)."""
from __future__ import annotations

import dataclasses
import os
from dataclasses import replace

from gustrun.evaluate import (MODULE_SUBDIR, CheckpointError, find_checkpoint, is_policy_file,
                              local_path, read_checkpoint_state, unpacked_nets)
from gustrun.schema import STATE_FILE, Experiment, ExperimentError


def resolve_starts(exp: Experiment) -> Experiment:
    """``exp`` with each ``algorithms[i].init`` as the absolute path of the checkpoint it
    names (a trial folder's best, as gustwind evaluate finds it), or of the policy file
    exported with its nets: a trial runs in its own trial directory, where a relative path
    would mean nothing. Each start is then compared with its method (imports RLlib and
    builds the nets; starts nothing). Raises ExperimentError, every fault a line."""
    if not any(algo.init for algo in exp.algorithms):
        return exp
    shown = os.path.relpath(exp.path) if exp.path else "the experiment"
    errors: list[str] = []

    def err(where: str, message: str) -> None:
        errors.append(f"{shown}: {where}: {message}")

    resolved = []
    for i, algo in enumerate(exp.algorithms):
        if algo.init:
            in_file = exp.algorithm_positions[i] if exp.algorithm_positions else i
            try:
                start = (local_path(algo.init) if is_policy_file(algo.init)
                         else find_checkpoint(algo.init))
                algo = replace(algo, init=start)
            except CheckpointError as e:
                err(f"algorithms[{in_file}].init", f"{e} (init takes an earlier run's trial "
                    "folder, one of its checkpoint_NNNNNN folders, or a policy file exported "
                    "--with-nets)")
        resolved.append(algo)
    exp = replace(exp, algorithms=resolved)
    if not errors:
        for trial in {t.method.label: t for t in exp.trials() if t.method.init}.values():
            _check_init(trial, err)
    if len(errors) == 1:
        raise ExperimentError(errors[0])
    if errors:
        raise ExperimentError(f"{len(errors)} errors:\n" + "\n".join(errors))
    return exp


#: Where a periodic checkpoint keeps what ``algorithms[i].init_with`` carries (RLlib's
#: layout): the learner's state (its optimisers among it) and the algorithm's (the replay
#: buffer among it, under the algorithm's BUFFER_STATE_KEY).
LEARNER_STATE = os.path.join("learner_group", "learner", "state.pkl")
ALGORITHM_STATE = "algorithm_state.pkl"


def _load_pickle(path: str) -> dict | None:
    import pickle

    try:
        with open(path, "rb") as f:
            return pickle.load(f)
    except OSError:
        return None


def saved_optimizer_state(checkpoint: str) -> dict | None:
    """The optimisers' state of a periodic checkpoint (RLlib's learner state), or None."""
    from ray.rllib.core import COMPONENT_OPTIMIZER

    state = _load_pickle(os.path.join(checkpoint, LEARNER_STATE))
    return None if state is None else state.get(COMPONENT_OPTIMIZER)


def buffer_state_key(algorithm: str) -> str | None:
    """The algorithm state's key of ``algorithm``'s replay buffer; None if it keeps none."""
    from algos.registry import build_algorithm_config

    return getattr(build_algorithm_config(algorithm).algo_class, "BUFFER_STATE_KEY", None)


def saved_replay_buffer(checkpoint: str, algorithm: str) -> dict | None:
    """The replay buffer's state saved in a periodic checkpoint of ``algorithm``, or None."""
    key = buffer_state_key(algorithm)
    state = _load_pickle(os.path.join(checkpoint, ALGORITHM_STATE)) if key else None
    return None if state is None else state.get(key)


def _check_carried(trial, err) -> None:
    """``algorithms[i].init_with``: the start's checkpoint holds each item it names."""
    m = trial.method
    where, init = f"{m.where}.init_with", m.init
    if is_policy_file(init) or not os.path.isfile(os.path.join(init, ALGORITHM_STATE)):
        err(where, f"{init} carries the nets only (a policy file, or a test_chosen/ folder): "
                   f"start from one of the run's periodic checkpoints (its checkpoint_NNNNNN "
                   f"folders) to carry {', '.join(m.init_with)}")
        return
    if "optimizer" in m.init_with and not saved_optimizer_state(init):
        err(where, f"optimizer: {init} holds no optimiser state ({LEARNER_STATE})")
    if "replay_buffer" in m.init_with:
        if buffer_state_key(m.algorithm) is None:
            err(where, f"replay_buffer: {m.algorithm} keeps no replay buffer; remove it")
        elif not (read_checkpoint_state(init).get("spec", {}).get("algorithm_settings")
                  or {}).get("store_buffer_in_checkpoints", True):
            # Its own settings say so: the buffer itself (tens of MB) is read once, by the trial.
            err(where, f"replay_buffer: {init} was saved without its replay buffer "
                       "(store_buffer_in_checkpoints: false in its run)")


def _check_init(trial, err) -> None:
    """``algorithms[i].init``: the checkpoint (or the nets a policy file carries) is a gustwind
    trial of this algorithm whose observations and nets are this method's, tensor by tensor,
    so that a mismatch is one line here instead of a trial failing on the cluster."""
    init = trial.method.init
    if trial.method.init_with:
        _check_carried(trial, err)
    if not is_policy_file(init):
        _check_nets(trial, init, init, err)
        return
    try:
        with unpacked_nets(init) as nets:
            _check_nets(trial, nets, init, err)
    except CheckpointError as e:
        err(f"{trial.method.where}.init", str(e))


def _check_nets(trial, folder: str, path: str, err) -> None:
    """_check_init of the checkpoint laid out in ``folder``, named ``path`` in the messages."""
    from ray.rllib.core import DEFAULT_MODULE_ID
    from ray.rllib.core.rl_module.rl_module import RLModule

    import algos.registry  # noqa: F401  (module classes for unpickling)
    from gustrun.rllib_config import build_rllib_config
    from gustwind.env import GustyBipedEnv

    m = trial.method
    where = f"{m.where}.init"
    saved_spec = read_checkpoint_state(folder).get("spec") or {}
    if not saved_spec:
        err(where, f"{path}: no readable {STATE_FILE}: not a gustwind trial's checkpoint")
        return
    if saved_spec.get("algorithm") != m.algorithm:
        err(where, f"{path} is a {saved_spec.get('algorithm')} trial's; this entry trains "
                   f"{m.algorithm}: start it from a {m.algorithm} run")
        return
    spec = trial.spec()
    env = GustyBipedEnv(wind_level=spec.wind_level, **spec.env.env_kwargs())
    try:
        spaces = (env.observation_space, env.action_space)
    finally:
        env.close()
    saved = RLModule.from_checkpoint(os.path.join(folder, MODULE_SUBDIR))
    if saved.observation_space.shape != spaces[0].shape or saved.action_space.shape != spaces[1].shape:
        err(where, f"{path}'s policy observes {saved.observation_space.shape[0]} numbers and "
                   f"drives {saved.action_space.shape[0]} joints, this entry's env "
                   f"{spaces[0].shape[0]} and {spaces[1].shape[0]}: start from a run on the same "
                   f"env settings (it ran {saved_spec.get('env', {}).get('settings')})")
        return
    have = {k: tuple(v.shape) for k, v in saved.state_dict().items()}

    def shapes(settings: dict) -> dict:
        config = build_rllib_config(dataclasses.replace(spec, algorithm_settings=settings))
        module = config.get_rl_module_spec(spaces={DEFAULT_MODULE_ID: spaces}).build()
        return {k: tuple(v.shape) for k, v in module.state_dict().items()}

    def differing(want: dict) -> list[str]:
        return sorted(k for k in want.keys() | have.keys() if want.get(k) != have.get(k))

    want = shapes(spec.algorithm_settings)
    differ = differing(want)
    if not differ:
        return
    # The settings that shape the nets: those whose saved value alone closes some of the gap.
    ours, theirs = spec.algorithm_settings, saved_spec.get("algorithm_settings") or {}
    named = []
    for k in sorted(ours.keys() | theirs.keys()):
        if ours.get(k) == theirs.get(k):
            continue
        swapped = ({**ours, k: theirs[k]} if k in theirs
                   else {key: v for key, v in ours.items() if key != k})
        try:
            closer = len(differing(shapes(swapped))) < len(differ)
        except (ValueError, TypeError):  # the saved value is no longer a valid setting
            closer = False
        if closer:
            named.append(f"{k}: {theirs.get(k, 'the default')} there, "
                         f"{ours.get(k, 'the default')} here")
    shown = differ[0]
    err(where, f"its nets differ from this entry's in {len(differ)} tensors (e.g. {shown}: "
               f"{have.get(shown, 'absent')} there, {want.get(shown, 'absent')} here): give "
               "this entry the net settings of the run it starts from"
               + (f" ({'; '.join(named)})" if named else ""))
