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


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.name)
def test_every_trial_of_a_committed_file_fits_its_local_ray(path):
    """`gustwind train FILE --local` starts a Ray of resources.local_num_cpus CPUs (else the
    machine's): each method's trial must fit it, or the run stops at its first line. (The
    comparison's A3C needs 2 and the file once gave 1.)"""
    from gustrun.runner import check_resources, local_cpus

    exp = load_experiment(str(path))
    if exp.resources.local_num_cpus:
        check_resources(exp, capacity=({"CPU": float(local_cpus(exp))}, None))
