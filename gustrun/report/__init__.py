"""The paper's figures and Table 3, redrawn from the tracked MLflow runs alone.

``gustwind report EXPERIMENT`` reads the trial runs of an MLflow experiment (by default those
of its latest ``gustwind train`` grid; ``all_grids`` takes every one) and writes:

- ``reward_curves_<method>.png`` (Figures 6-11): one panel per wind level; each seed's raw
  per-episode returns pale, its 100-episode running mean dark;
- ``distance.png`` (Figure 12): distance walked in 10 s (left) and survival rate (right) of
  the best checkpoint against wind level, one line per method, mean over seeds with the
  seeds' standard deviation as error bars and each seed as a dot. The levels are those the
  checkpoints were tested at: ``eval/level<L>/...`` where the grid set
  ``evaluation.wind_levels`` (trained at one level, tested at several), else each trial's
  own level (``eval/...``, one grid per level as in the paper);
- ``methods_env_steps.png`` (with two or more methods): every method in one plot against
  env steps (an ablation's curves side by side), the mean over seeds of the 100-episode
  return with the seeds' range shaded, and each seed's checkpoint-test walking rate where
  checkpoints were tested; one row per training wind level;
- ``figure12.md``: the same numbers as a table, with the share of evaluation episodes that
  are stable walking (``gustrun.evaluate.WALKING``) and the mean forward speed; where the
  kept checkpoint is the paper's (``checkpoint.select: return``) and the trials tested
  their checkpoints, the best checkpoint by test beside it (``eval_test_chosen/``);
- ``checkpoint_tests.md``, where the trials tested their periodic checkpoints
  (``checkpoint.test_episodes``): when each seed's deterministic policy first walked (at
  least 80 % of its test episodes), the share of its later checkpoints that walk too (the
  steadiness), the seeds whose steadiness is at least 90 %, and the best and last rates;
- ``checkpoint_levels.md``, where those tests ran at several wind levels (a trial trained in
  every wind): each test's walked / survived / run episodes at each level;
- ``wind_draws.md``, where the training episodes drew their wind level: per trial and
  window of training, each level's share of the env steps, and under env.wind_adaptive of
  the draws and its recent falls;
- ``table3_marks.md``, with ``reward_marks`` ({reward: return}, ``--reward-marks
  standard=117,reshaped=100``): Table 3 with each method's threshold the mark of its own
  reward (a walk returns different sums on different rewards);
- ``table3.md`` (Table 3): per method, the episode at which the ``window``-episode running
  mean return first reaches ``threshold`` (135) at wind level 3, mean and spread over seeds,
  and how many seeds reached it at all; the paper's figure beside it.

Choices where the paper is silent: the threshold applies to the 100-episode running mean
(the dark line of Figures 6-11; a single lucky episode does not count), over full windows
only, so the earliest possible answer is episode 100; seeds that never reach it are
counted as "not reached", not averaged in. All of it is then logged to MLflow as artifacts
of the grid's parent run (``report/``).

Several tracking stores (``tracking_uri`` a list; ``--tracking-uri`` given more than once)
make one report: a grid's methods trained on different machines or sessions, each with its
own store. Each store gives its latest grid's trials (every grid with ``all_grids``); a
trial (method, level, seed) found in two stores is an error naming both, and the report is
logged to the first store.

The package: ``runs`` (loading the tracked runs, the numbers), ``tables`` (Table 3, Figure 12's
table), ``plots`` (the figures); :func:`make_report` writes them all.
"""
from __future__ import annotations

import os
from typing import Optional, Sequence, Union

from gustrun.report.plots import plot_distance, plot_methods, plot_reward_curves, plot_run_curve
from gustrun.report.runs import (
    DEFAULT_THRESHOLD, DEFAULT_WINDOW, METHOD_TITLES, PAPER_TABLE3, TABLE3_WIND_LEVEL,
    ReportError, RunData, episodes_to_threshold, eval_metrics_by_level, label_variants, load_runs,
    return_band,
    running_mean,
)
from gustrun.report.tables import (
    WALKING_MARK, ReportMarkError, Table3Row, checkpoint_levels_markdown, checkpoint_tests_markdown,
    figure12_markdown, table3, table3_markdown, wind_draws_markdown,
)

__all__ = [
    "DEFAULT_THRESHOLD", "DEFAULT_WINDOW", "METHOD_TITLES", "PAPER_TABLE3", "TABLE3_WIND_LEVEL",
    "ReportError", "RunData", "Table3Row", "WALKING_MARK", "checkpoint_levels_markdown",
    "checkpoint_tests_markdown", "wind_draws_markdown",
    "episodes_to_threshold", "eval_metrics_by_level",
    "figure12_markdown", "load_runs", "make_report", "plot_distance", "plot_methods",
    "plot_reward_curves", "plot_run_curve", "return_band", "running_mean", "table3", "table3_markdown",
]


def make_report(
    experiment: str,
    *,
    tracking_uri: Union[None, str, Sequence[str]] = None,
    out_dir: Optional[str] = None,
    threshold: Optional[float] = None,
    window: Optional[int] = None,
    log_to_mlflow: bool = True,
    all_grids: bool = False,
    finished_only: bool = False,
    reward_marks: Optional[dict[str, float]] = None,
) -> list[str]:
    """Write the report files for ``experiment`` (name or YAML path) from one tracking store
    or several (``tracking_uri`` a list: their trials together); returns their paths."""
    from mlflow.tracking import MlflowClient

    from gustrun.tracking import check_reachable, resolve_tracking_uri

    threshold = DEFAULT_THRESHOLD if threshold is None else float(threshold)
    window = DEFAULT_WINDOW if window is None else int(window)
    if window < 1:
        raise ReportError(f"--window must be >= 1, got {window}")
    name = experiment
    if experiment.endswith((".yaml", ".yml")):
        from gustrun.schema import load_experiment

        name = load_experiment(experiment, check_settings=False).experiment_name
    flags = [tracking_uri] if tracking_uri is None or isinstance(tracking_uri, str) else list(tracking_uri)
    uris = [resolve_tracking_uri(flag) for flag in flags]
    for uri in uris:  # all checked before any is read
        if uri.startswith("sqlite:///") and not os.path.exists(uri[len("sqlite:///"):]):
            # Reading a store that is not there would create an empty one (MLflow makes the file).
            raise ReportError(f"no tracking store at {uri[len('sqlite:///'):]}: nothing to report; "
                              "give --tracking-uri of the store the runs were tracked in")
        check_reachable(uri)
    if len(set(uris)) != len(uris):
        raise ReportError(f"--tracking-uri: a store is given twice in {uris}; give each once")
    client = MlflowClient(uris[0])
    experiment_id, parent, runs = load_runs(client, name, all_grids=all_grids,
                                            finished_only=finished_only)
    store_of = {id(r): uris[0] for r in runs}
    for uri in uris[1:]:
        _, _, more = load_runs(MlflowClient(uri), name, all_grids=all_grids,
                               finished_only=finished_only)
        store_of.update({id(r): uri for r in more})
        runs += more
    # trials of one method with other settings are shown as variants, not as more seeds
    labelled = label_variants(runs)
    store_of = {id(new): store_of[id(old)] for old, new in zip(runs, labelled)}
    runs = labelled
    found = {}
    for r in runs:
        key = (r.method, r.wind_level, r.seed)
        if found.setdefault(key, store_of[id(r)]) != store_of[id(r)]:
            raise ReportError(
                f"trial {r.method} / wind {r.wind_level} / seed {r.seed} is in two stores, "
                f"{found[key]} and {store_of[id(r)]}, with the same settings; report from one "
                "of them (leave the other's --tracking-uri out, or give --finished-only if one "
                "copy was cut)")
    try:  # before anything is written: a reward without a mark is the user's to fix
        marked = table3(runs, threshold, window, marks=reward_marks) if reward_marks else None
    except ReportMarkError as e:
        raise ReportError(str(e)) from None
    out_dir = os.path.abspath(out_dir or os.path.join("reports", name))
    os.makedirs(out_dir, exist_ok=True)

    paths = plot_reward_curves(runs, out_dir, window)
    paths += plot_reward_curves(runs, out_dir, window, x_axis="env_steps")
    for figure in (plot_methods(runs, out_dir, window), plot_distance(runs, out_dir)):
        if figure:
            paths.append(figure)
    rows = table3(runs, threshold, window)
    tables = {
        "figure12.md": figure12_markdown(runs),
        "checkpoint_tests.md": checkpoint_tests_markdown(runs),
        "checkpoint_levels.md": checkpoint_levels_markdown(runs),
        "wind_draws.md": wind_draws_markdown(runs),
        "table3.md": (table3_markdown(rows, threshold, window) if rows else
                      f"# Table 3\n\nNo trial ran at wind level {TABLE3_WIND_LEVEL}.\n"),
    }
    if marked:
        tables["table3_marks.md"] = table3_markdown(marked, threshold, window, marks=reward_marks)
    for filename, text in tables.items():
        if text:  # a table with nothing to show is not written
            path = os.path.join(out_dir, filename)
            with open(path, "w") as f:
                f.write(text)
            paths.append(path)
    if log_to_mlflow:
        target = parent
        if target is None:
            target = client.create_run(experiment_id, run_name=f"{name} report",
                                       tags={"role": "report"}).info.run_id
        for p in paths:
            client.log_artifact(target, p, "report")
    return paths
