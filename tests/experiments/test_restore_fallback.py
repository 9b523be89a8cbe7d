"""GustTrial.restore when the experiment state names a checkpoint Tune has deleted since (the
driver was killed between Tune's deletion of a superseded checkpoint and its next
experiment-state save): it restores the trial's newest complete checkpoint instead, with that
checkpoint's own iteration counter, and says so."""
import json

import pytest
from ray import tune
from ray.train._internal.session import _TrainingResult

from gustrun.trainable import STATE_FILE, GustTrial


def _checkpoint(trial_dir, index, iteration=None, complete=True):
    path = trial_dir / f"checkpoint_{index:06d}"
    path.mkdir()
    if complete:
        state = {"episodes": 10 * index}
        if iteration is not None:
            state["iteration"] = iteration
        (path / STATE_FILE).write_text(json.dumps(state))
    return path


@pytest.fixture
def restored(monkeypatch):
    calls = []
    monkeypatch.setattr(tune.Trainable, "restore", lambda self, result: calls.append(result))
    return calls


def _restore(path, restored, iteration=7):
    result = _TrainingResult(checkpoint=tune.Checkpoint.from_directory(str(path)),
                             metrics={"training_iteration": iteration, "score": 1.0})
    GustTrial.__new__(GustTrial).restore(result)
    (passed,) = restored
    return result, passed


def test_a_checkpoint_on_disk_is_restored_as_named(tmp_path, restored):
    named = _checkpoint(tmp_path, 3, iteration=7)
    _checkpoint(tmp_path, 4, iteration=8)
    result, passed = _restore(named, restored)
    assert passed is result


def test_a_deleted_checkpoint_falls_back_to_the_newest_complete_one(tmp_path, restored, capsys):
    _checkpoint(tmp_path, 2, iteration=6)
    _checkpoint(tmp_path, 4, iteration=8)
    _checkpoint(tmp_path, 5, complete=False)  # half written when the driver died
    _, passed = _restore(tmp_path / "checkpoint_000003", restored)
    assert passed.checkpoint.path.endswith("checkpoint_000004")
    assert passed.metrics["training_iteration"] == 8  # the fallback's own counter
    assert passed.metrics["score"] == 1.0
    assert "checkpoint_000003 is gone" in capsys.readouterr().out


def test_an_old_checkpoint_without_an_iteration_keeps_the_named_counter(tmp_path, restored):
    _checkpoint(tmp_path, 4)
    _, passed = _restore(tmp_path / "checkpoint_000003", restored, iteration=7)
    assert passed.checkpoint.path.endswith("checkpoint_000004")
    assert passed.metrics["training_iteration"] == 7


def test_no_checkpoint_left_is_a_clear_error(tmp_path, restored):
    _checkpoint(tmp_path, 5, complete=False)
    with pytest.raises(RuntimeError, match="start the grid again without --resume"):
        _restore(tmp_path / "checkpoint_000003", restored)
    assert restored == []
