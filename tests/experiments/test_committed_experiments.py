"""Every experiment file the project ships loads, validates its algorithm and env settings
(building their configs, as `gustwind check` does) and expands to trials, with and without
its smoke block: a schema or settings change that breaks a committed file fails here, not
in a user's first run."""
import pathlib

import pytest

from gustrun.schema import load_experiment

EXPERIMENTS = sorted((pathlib.Path(__file__).resolve().parents[2] / "experiments").glob("*.yaml"))


def test_the_project_ships_experiment_files():
    assert {"smoke.yaml", "paper.yaml", "compare_walking.yaml"} <= {p.name for p in EXPERIMENTS}


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.name)
def test_a_committed_experiment_file_validates_and_expands(path):
    exp = load_experiment(str(path))
    names = [t.name for t in exp.trials()]
    assert names and len(names) == len(set(names))
    raw = path.read_text()
    if "\nsmoke:" in raw:
        smoke = load_experiment(str(path), smoke=True)
        assert smoke.trials()
