"""--resume picks the newest restorable grid of the right kind: a --smoke run (the file's
`smoke:` block) and a full run of one file are different grids, wherever they ran."""
from gustrun.grid_dirs import latest_grid_dir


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


def _state(grid_dir, names, stamp="2026-12-16_09-49-27"):
    """An experiment state file in Tune 2.60's layout: trial_data is [trial json, runner json]."""
    import json
    import os

    trial_data = [[json.dumps({"trial_id": f"x_{i:05d}", "config": {"trial": {"trial": n}}}), "{}"]
                  for i, n in enumerate(names)]
    with open(os.path.join(grid_dir, f"experiment_state-{stamp}.json"), "w") as fh:
        json.dump({"trial_data": trial_data, "runner_data": {}, "stats": {}}, fh)


def test_resume_finds_the_grid_that_holds_the_selected_trials(tmp_path):
    """A grid run method by method (--only method=M, one directory each): --resume continues
    the directory of the selected method, not the newest one (which holds another method)."""
    from gustrun.grid_dirs import RunError, grid_trial_names, resume_grid_dir, write_grid_trials

    d_names = [f"ddpg-D_wind3_seed{s}" for s in range(3)]
    b_names = [f"ddpg-B_wind3_seed{s}" for s in range(3)]
    d_dir = _grid(tmp_path, "20261216-090937-local")
    _state(d_dir, d_names)
    b_dir = _grid(tmp_path, "20261216-124600-local")
    # Tune creates trials lazily (max_concurrent_trials=1): its state names seed 0 only ...
    _state(b_dir, b_names[:1], stamp="2026-12-16_12-46-00")
    assert grid_trial_names(b_dir) == (frozenset(b_names[:1]), False)
    assert resume_grid_dir(str(tmp_path), "compare_walking", b_names, smoke=False) == b_dir
    _state(b_dir, b_names[:2], stamp="2026-12-16_12-50-00")  # the newest state file counts
    assert grid_trial_names(b_dir) == (frozenset(b_names[:2]), False)
    # ... gustwind's own record, written when the grid starts, names the whole grid.
    write_grid_trials(b_dir, b_names)
    assert grid_trial_names(b_dir) == (frozenset(b_names), True)
    assert latest_grid_dir(str(tmp_path), smoke=False, trials=d_names) == d_dir
    assert resume_grid_dir(str(tmp_path), "compare_walking", b_names, smoke=False) == b_dir
    # A selection no directory holds (here: C) is a one-line error naming what the newest holds.
    c_names = [f"ddpg-C_wind3_seed{s}" for s in range(3)]
    try:
        resume_grid_dir(str(tmp_path), "compare_walking", c_names, smoke=False)
    except RunError as e:
        msg = str(e)
    else:
        raise AssertionError("resuming a selection no run holds must fail")
    assert "\n" not in msg and "ddpg-C_wind3_seed0" in msg and "ddpg-B_wind3_seed0" in msg
    assert "without --resume" in msg
    # A subset of a grid is not that grid: Tune would resume all of its trials.
    write_grid_trials(d_dir, d_names)
    try:
        resume_grid_dir(str(tmp_path), "compare_walking", d_names[:1], smoke=False)
    except RunError:
        pass
    else:
        raise AssertionError("--resume --seed 0 of a 3-seed grid must not resume all 3 seeds")
    # A directory whose state cannot be read (an older layout) still counts, as before.
    old = _grid(tmp_path, "20261216-130000-local")
    assert grid_trial_names(old) == (None, False)
    assert resume_grid_dir(str(tmp_path), "compare_walking", c_names, smoke=False) == old


def test_resume_can_change_how_many_trials_run_at_once(tmp_path):
    """Tune restores its trial generator's concurrency from the grid's search state, over the
    one a resume asks for: the state is rewritten so that --set resources.max_concurrent_trials
    applies to a resumed grid (read back through Tune's own restore)."""
    from ray.tune.search.basic_variant import BasicVariantGenerator

    from gustrun.grid_dirs import set_resume_concurrency

    BasicVariantGenerator(max_concurrent=1).save_to_dir(str(tmp_path), "2026-12-16_12-46-08")
    assert set_resume_concurrency(str(tmp_path), 2) == 1
    restored = BasicVariantGenerator(max_concurrent=2)
    restored.restore_from_dir(str(tmp_path))
    assert restored.max_concurrent == 2
    assert set_resume_concurrency(str(tmp_path), 2) is None  # unchanged: nothing said
    assert set_resume_concurrency(str(tmp_path / "nosuch"), 2) is None
    assert [p.name for p in tmp_path.iterdir()] == ["basic-variant-state-2026-12-16_12-46-08.json"]


def test_the_resume_hint_keeps_the_selection():
    """An interrupted run says how to continue it: the same command with its --only, --seed
    and --set (a plain `FILE --resume` would select another grid and be refused)."""
    from gustrun.cli import _resume_command
    from gustrun.console import runnable

    gustwind = runnable("gustwind")  # the command as the user's shell runs it
    argv = ["train", "experiments/compare_walking.yaml", "--local", "--only", "method=ddpg-B",
            "--set", "resources.max_concurrent_trials=2"]
    assert _resume_command(argv) == (f"{gustwind} train experiments/compare_walking.yaml --local "
                                     "--only method=ddpg-B --set resources.max_concurrent_trials=2 "
                                     "--resume")
    assert _resume_command(argv + ["--resume"]).count("--resume") == 1
    assert _resume_command(["train", "my file.yaml"]) == f"{gustwind} train 'my file.yaml' --resume"
