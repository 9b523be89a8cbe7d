"""--resume picks the newest restorable grid of the right kind: a --smoke run (the file's
`smoke:` block) and a full run of one file are different grids, wherever they ran."""
from gustrun.runner import latest_grid_dir


def _grid(root, name, restorable=True):
    d = root / name
    d.mkdir(parents=True)
    if restorable:
        (d / "tuner.pkl").write_bytes(b"")  # Tune's marker of a restorable experiment
    return str(d)


def test_resume_keeps_smoke_and_full_grids_apart(tmp_path):
    full_local = _grid(tmp_path, "20261216-070000-local")  # --local: where it ran, same grid
    _grid(tmp_path, "20261216-080000-smoke")
    full = _grid(tmp_path, "20261216-060000")
    _grid(tmp_path, "20261216-090000", restorable=False)  # never got as far as Tune's state
    assert latest_grid_dir(str(tmp_path), smoke=False) == full_local
    assert latest_grid_dir(str(tmp_path), smoke=True).endswith("080000-smoke")
    assert latest_grid_dir(str(tmp_path)).endswith("080000-smoke")  # no filter: the newest
    (tmp_path / "20261216-070000-local" / "tuner.pkl").unlink()
    assert latest_grid_dir(str(tmp_path), smoke=False) == full
    assert latest_grid_dir(str(tmp_path / "nosuch"), smoke=False) is None
