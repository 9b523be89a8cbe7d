"""What a path given to `gustwind evaluate` / `export` names: a checkpoint, a trial's best, a
grid's only trial, an experiment's newest grid; a grid of several trials is an error naming
them (directories as Tune and gustrun.runner lay them out)."""
import json
import os

import pytest

from gustrun.evaluate import MODULE_SUBDIR, CheckpointError, find_checkpoint
from gustrun.schema import STATE_FILE


def checkpoint(path, score):
    os.makedirs(path / MODULE_SUBDIR)
    (path / STATE_FILE).write_text(json.dumps({"score": score}))
    return str(path)


@pytest.fixture
def experiment(tmp_path):
    """runs/fast_walk with an older grid of one trial, a newer one of one trial, and a
    grid of three trials in between."""
    root = tmp_path / "runs" / "fast_walk"
    old = root / "20261217-101500-local" / "crossq_wind3_seed0_aaaa"
    checkpoint(old / "checkpoint_000004", 5.0)
    for seed in range(3):
        checkpoint(root / "20261217-120000-local" / f"crossq_wind3_seed{seed}_b{seed}"
                   / "checkpoint_000009", 1.0)
    new = root / "20261217-141053-local" / "crossq_wind3_seed0_cccc"
    best = checkpoint(new / "checkpoint_000005", 9.0)
    checkpoint(new / "checkpoint_000010", 2.0)  # the latest, kept beside the best
    (root / "notes").mkdir()  # not a grid: ignored
    return root, best


def test_a_checkpoint_and_a_trial_directory(experiment):
    root, best = experiment
    assert find_checkpoint(best) == best
    assert find_checkpoint(os.path.dirname(best)) == best


def test_an_experiment_directory_means_its_newest_grids_only_trial(experiment):
    root, best = experiment
    assert find_checkpoint(str(root)) == best
    assert find_checkpoint(str(root / "20261217-141053-local")) == best


def test_a_trial_tested_at_its_checkpoints_means_its_best_tested(tmp_path):
    """Under checkpoint.select: test a trial's best is its best tested checkpoint, whatever
    the training return of the last (checkpoints saved before the state recorded the
    score Tune ranked them by; newer ones record it)."""
    trial = tmp_path / "crossq_wind3_seed0_aaaa"
    tested = {"spec": {"checkpoint": {"select": "test"}}}
    for name, score, test in (("checkpoint_000009", 12.0, 6726.8), ("checkpoint_000010", 13.3, 3374.3)):
        os.makedirs(trial / name / MODULE_SUBDIR)
        (trial / name / STATE_FILE).write_text(json.dumps({**tested, "score": score, "test_score": test}))
    assert find_checkpoint(str(trial)).endswith("checkpoint_000009")
    (trial / "checkpoint_000010" / STATE_FILE).write_text(json.dumps(
        {**tested, "score": 13.3, "test_score": 3374.3, "checkpoint_score": 9999.0}))
    assert find_checkpoint(str(trial)).endswith("checkpoint_000010")


def test_a_grid_of_several_trials_is_an_error_naming_them(experiment):
    root, _ = experiment
    with pytest.raises(CheckpointError, match=r"a grid of 3 trials \(crossq_wind3_seed0_b0, "
                                              r"crossq_wind3_seed1_b1, crossq_wind3_seed2_b2\); "
                                              r"give one of them"):
        find_checkpoint(str(root / "20261217-120000-local"))


def test_a_directory_without_checkpoints_is_an_error(tmp_path):
    with pytest.raises(CheckpointError, match="no checkpoint_"):
        find_checkpoint(str(tmp_path))
