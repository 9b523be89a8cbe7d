"""The ``gustwind`` command line: train, evaluate, report (and check a file without running).

    gustwind train FILE [--local] [--smoke] [--tracking-uri URI] [--resume] [--storage DIR] [--address ADDR]
    gustwind evaluate CHECKPOINT|POLICY.pt [--wind-level L [L ...]] [--episodes N] [--video out.mp4]
    gustwind export CHECKPOINT --out POLICY.pt
    gustwind distill FILE [--out STUDENT.pt] [--seed N] [--tracking-uri URI]
    gustwind report EXPERIMENT [--tracking-uri URI ...] [--out DIR] [--threshold 135] [--finished-only]
    gustwind check FILE [--smoke] [--print]
    (train and check: [--set PATH=VALUE] [--seed N] [--only method=M|level=L|seed=S], repeatable)

Errors in the user's input (a malformed file, a missing checkpoint, an unreachable tracking
store, a trial too big for the cluster) end the command with one line on stderr and exit
status 2, before anything expensive starts.
"""
from __future__ import annotations

import argparse
import os
import sys

from gustwind.config import REWARD_NAMES


#: What `evaluate` and `export` take: a path (relative, absolute or ~) or a tracked trial run.
_CHECKPOINT_HELP = ("a trial checkpoint directory (or a trial directory: its best checkpoint), "
                    "relative, absolute or ~, or an MLflow trial run, runs:/RUN_ID (its logged "
                    "best checkpoint)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="gustwind",
        description="Train a biped to walk in gusty wind (Zhang et al. 2024) with RLlib, track "
                    "it in MLflow, test and report it. Commands: train, evaluate, export, "
                    "report, check; `gustwind COMMAND -h` for each.")
    p.add_argument("--version", action="version", version=f"gustwind {_version()}")
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train the trials of an experiment file with Ray Tune")
    t.add_argument("file", help="experiment YAML, e.g. experiments/smoke.yaml")
    t.add_argument("--local", action="store_true",
                   help="start a fresh single-node Ray on this machine (even if RAY_ADDRESS is set)")
    t.add_argument("--smoke", action="store_true",
                   help="apply the file's `smoke:` block: the same grid shape on a small budget")
    t.add_argument("--tracking-uri", help="MLflow tracking URI (default: $MLFLOW_TRACKING_URI, "
                                          "else sqlite:///mlflow.db in the working directory)")
    t.add_argument("--resume", action="store_true",
                   help="continue the latest interrupted run of this experiment")
    t.add_argument("--storage", help="where Tune keeps trial state and checkpoints (default ./runs; "
                                     "shared storage on a multi-node cluster)")
    t.add_argument("--address", help="Ray cluster address (default: $RAY_ADDRESS; none: a local Ray)")
    t.add_argument("--verbose", action="store_true",
                   help="show the other tools' notices too (MLflow, Ray, RLlib, Tune, PyBullet), "
                        "not only gustwind's lines")
    _grid_arguments(t)

    e = sub.add_parser("evaluate", help="test a checkpoint or an exported policy: distance in "
                                        "10 s, survival, stable walking")
    e.add_argument("checkpoint", nargs="?", metavar="CHECKPOINT",
                   help=_CHECKPOINT_HELP + ", an exported policy file (.pt)")
    e.add_argument("--tracking-uri", help="with runs:/RUN_ID: the store the run is in (as for train)")
    # Strings, checked after parsing: nargs="+" also takes a path written after the levels
    # (`--wind-level 3 PATH`), which _wind_levels gives back to the positional.
    e.add_argument("--wind-level", nargs="+", metavar="L",
                   help="Beaufort level(s) 0..12; several give Figure 12's row for this "
                        "checkpoint (default: the level it was trained at)")
    e.add_argument("--episodes", type=int, default=10, help="seeded episodes (default 10)")
    e.add_argument("--seed", type=int, default=None,
                   help="seed of the first episode (default 10000; 30000 for --robustness)")
    e.add_argument("--video", help="write one episode as mp4 to this path")
    e.add_argument("--reward", choices=REWARD_NAMES,
                   help="env reward (default: the trial's own)")
    e.add_argument("--json", action="store_true",
                   help="print only one JSON summary line per wind level (machine-readable)")
    e.add_argument("--set", action="append", dest="env_set", metavar="SETTING=VALUE",
                   help="an env setting for the test, a gustwind.config field (give it again for "
                        "more), e.g. --set gust_sigma=0 (no gusts) or --set "
                        "wind_direction_rad=3.1416 (head wind); default: the policy's own")
    e.add_argument("--robustness", action="store_true",
                   help="the robustness map: every wind level (--wind-level, default 0..9) x "
                        "wind direction (--directions), a table, CSV, JSON and heat maps in --out")
    e.add_argument("--directions", nargs="+", metavar="D",
                   help="with --robustness: to_left to_right head tail wandering (default all)")
    e.add_argument("--workers", type=int, default=1,
                   help="with --robustness: processes to run the cells in (default 1)")
    e.add_argument("--out", help="with --robustness: output directory "
                                 "(default reports/robustness/<policy>)")

    r = sub.add_parser("report", help="the paper's figures and Table 3 from the tracked runs")
    r.add_argument("experiment", help="MLflow experiment name, or the experiment YAML")
    r.add_argument("--tracking-uri", action="append",
                   help="as for train; give it again for each more store whose trials the "
                        "report takes too (a grid tracked on several machines)")
    r.add_argument("--out", help="output directory (default reports/<experiment>)")
    r.add_argument("--threshold", type=float, default=None,
                   help="Table 3 reward threshold (default 135, paper 3.4)")
    r.add_argument("--window", type=int, default=None,
                   help="episodes in the smoothed return the threshold applies to (default 100)")
    r.add_argument("--reward-marks", metavar="REWARD=RETURN,...",
                   help="also write table3_marks.md: Table 3 with each method's threshold the "
                        "mark of its reward, e.g. standard=117,reshaped=100 (a 10 s walk at "
                        "0.33 m/s on each: docs/results/standard_reward.md)")
    r.add_argument("--no-mlflow", action="store_true", help="do not log the report to MLflow")
    r.add_argument("--all-grids", action="store_true",
                   help="merge every grid (run) of the experiment, not only the newest")
    r.add_argument("--finished-only", action="store_true",
                   help="only trials that finished (trained to their budget and tested), "
                        "not those still training or interrupted")

    x = sub.add_parser("export", help="write a checkpoint's deterministic policy as a small policy file")
    x.add_argument("checkpoint", metavar="CHECKPOINT", help=_CHECKPOINT_HELP)
    x.add_argument("--tracking-uri", help="with runs:/RUN_ID: the store the run is in (as for train)")
    x.add_argument("--out", required=True, help="policy file to write (.pt)")
    x.add_argument("--note", default="", help="a line of text stored in the file")
    x.add_argument("--with-nets", action="store_true",
                   help="also carry the checkpoint's nets (critics, targets, averaged policy): "
                        "a start for algorithms[i].init on any machine (about 1 MB more)")

    d = sub.add_parser("distill", help="one policy from teachers that each walk some wind cells "
                                       "(DAgger; gustrun/distill.py has the file's format)")
    d.add_argument("file", help="a distill file (YAML: name, env, teachers, student, dagger)")
    d.add_argument("--out", help="the student's policy file (.pt; default reports/distill/NAME.pt)")
    d.add_argument("--seed", type=int, help="the first rollout's seed and the student's "
                                            "(replaces the file's dagger.seed)")
    d.add_argument("--tracking-uri", help="MLflow store for the run (as for train; default "
                                          "$MLFLOW_TRACKING_URI, else sqlite:///mlflow.db)")

    c = sub.add_parser("check", help="validate an experiment file and list its trials")
    c.add_argument("file")
    c.add_argument("--smoke", action="store_true", help="apply the file's `smoke:` block")
    c.add_argument("--print", action="store_true", dest="print_resolved",
                   help="print the resolved experiment (defaults filled in, overrides applied)")
    _grid_arguments(c)
    return p


def _grid_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                   help="change a field of the file, typed by the schema, e.g. "
                        "--set algorithms[0].settings.ou_sigma=0.03 (repeatable)")
    p.add_argument("--seed", action="append", type=int, default=[], metavar="N",
                   help="run these seeds instead of the file's (repeatable)")
    p.add_argument("--only", action="append", default=[], metavar="KEY=VALUE",
                   help="run part of the grid: method=ddpg-D, level=3, seed=0 (repeatable; "
                        "commas list several values)")


def _resume_command(argv) -> str:
    """This very command with --resume: the same file, filters and overrides (a grid run
    method by method resumes only with the selection it was started with)."""
    import shlex

    from gustrun.console import runnable

    argv = list(sys.argv[1:] if argv is None else argv)
    return runnable("gustwind") + " " + shlex.join(argv + ([] if "--resume" in argv else ["--resume"]))


def _load(args):
    """The experiment of `check` and `train`: the file validated, its trained starts
    (algorithms[i].init) found and checked, all before Ray starts."""
    from gustrun.schema import load_experiment
    from gustrun.starts import resolve_starts

    return resolve_starts(load_experiment(args.file, smoke=args.smoke, overrides=tuple(args.set),
                                          seeds=args.seed or None, only=tuple(args.only)))


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("gustwind")
    except Exception:  # noqa: BLE001  (run from a source tree without an install)
        return "unknown"


def _fail(message: str) -> int:
    print(f"gustwind: error: {message}", file=sys.stderr)
    return 2


def _missing_training_stack() -> str:
    import importlib.util

    missing = [m for m in ("ray", "torch", "mlflow", "yaml") if importlib.util.find_spec(m) is None]
    return ", ".join(missing)


class _UsageError(ValueError):
    """A command-line value that cannot be used; the message names the option and the fix."""


def _wind_levels(args) -> "list[int] | None":
    """--wind-level's values as checked Beaufort levels (None: not given). argparse's
    nargs="+" also takes a path written after the levels (`--wind-level 3 PATH`); a last value
    that is no integer, with no positional given, is that path and goes back to it."""
    from gustwind.config import check_wind_level

    if args.wind_level is None:
        return None
    values = list(args.wind_level)
    if args.checkpoint is None and values and not _is_int(values[-1]):
        args.checkpoint = values.pop()
    levels = []
    for value in values:
        if not _is_int(value):
            raise _UsageError(f"--wind-level {value}: not a Beaufort level; give integers 0..12, "
                              "e.g. --wind-level 3 5")
        try:
            levels.append(check_wind_level(int(value), "--wind-level"))
        except ValueError as e:
            raise _UsageError(str(e)) from None
    if not levels:
        raise _UsageError("--wind-level: give at least one Beaufort level 0..12, e.g. --wind-level 3")
    return levels


#: Env settings a test cannot take from --set: the robot is the policy's own, and the wind of
#: each test episode is --wind-level's (and under --robustness each cell's direction).
_FIXED_IN_A_TEST = {"profile": "the robot is the policy's own",
                    "episode_wind_levels": "a test blows at --wind-level",
                    "episode_wind_directions_rad": "a test blows from one direction "
                                                   "(wind_direction_rad)"}
_FIXED_IN_A_MAP = {"wind_direction_rad": "each cell of the map sets its direction (--directions)",
                   "wind_direction_sigma_rad": "each cell of the map sets its direction "
                                               "(--directions wandering)"}


def _env_settings(args) -> dict:
    """evaluate's --set SETTING=VALUE pairs as env settings (gustwind.config.parse_settings,
    as the other tools' --set), each a gustwind.config field, checked before anything is
    loaded."""
    import math

    from gustwind.config import FIELD_GROUP, make_config, parse_settings

    try:
        given = parse_settings(args.env_set)
    except ValueError as e:
        raise _UsageError(str(e)) from None
    out = {}
    for name, value in given.items():
        name = name.strip().removeprefix("env.settings.")  # train's --set path, taken too
        if name not in FIELD_GROUP:
            raise _UsageError(f"--set {name}: not an env setting; give a gustwind.config field, "
                              "e.g. gust_sigma, wind_direction_rad, max_torque_nm")
        why = _FIXED_IN_A_TEST.get(name) or (_FIXED_IN_A_MAP.get(name) if args.robustness else None)
        if why:
            raise _UsageError(f"--set {name}: {why}; remove it")
        if isinstance(value, float) and not math.isfinite(value):
            raise _UsageError(f"--set {name}: {value} is not a finite number")
        out[name] = value
    if out:
        try:
            make_config(**out)
        except (TypeError, ValueError) as e:
            raise _UsageError(f"--set: {e}") from None
    return out


def _is_int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _reward_marks(text: str) -> dict[str, float]:
    """--reward-marks "standard=117,reshaped=100" as {reward: mark}; ReportError naming the
    flag for anything else (an unknown reward, a mark that is not a finite number)."""
    import math

    from gustrun.report import ReportError
    from gustrun.schema.spec import REWARD_NAMES

    marks = {}
    for item in text.split(","):
        reward, sep, value = item.strip().partition("=")
        try:
            mark = float(value) if sep else math.nan
        except ValueError:
            mark = math.nan
        if not math.isfinite(mark):
            raise ReportError(f"--reward-marks: expected REWARD=RETURN,..., e.g. "
                              f"standard=117,reshaped=100, got {item.strip()!r}")
        if reward not in REWARD_NAMES:
            raise ReportError(f"--reward-marks: unknown reward {reward!r}; the rewards are "
                              f"{', '.join(REWARD_NAMES)}")
        marks[reward] = mark
    return marks


def _checkpoint_source(arg: str, tracking_uri, tmp_dir: str) -> str:
    """The absolute local path that ``arg`` names: a path (relative, ./, ~ or absolute; "no such
    file or directory" if nothing is there), or runs:/RUN_ID's logged checkpoint, downloaded
    into ``tmp_dir``."""
    from gustrun.evaluate import RUN_URI_PREFIX, fetch_mlflow_checkpoint, local_path

    if arg.startswith(RUN_URI_PREFIX):
        return fetch_mlflow_checkpoint(arg, tracking_uri, tmp_dir)
    return local_path(arg)


def _export(args) -> int:
    import tempfile

    from gustrun.evaluate import CheckpointError, export_policy

    with tempfile.TemporaryDirectory() as tmp:
        try:
            source = _checkpoint_source(args.checkpoint, args.tracking_uri, tmp)
            path = export_policy(source, args.out, note=args.note, with_nets=args.with_nets)
        except CheckpointError as e:
            return _fail(str(e))
    print(f"{path}: {os.path.getsize(path) / 1e6:.2f} MB")
    return 0


def _evaluate(args) -> int:
    """`gustwind evaluate`: every input checked (levels, episodes, the path) before a policy
    is loaded or an env built."""
    import json
    import tempfile

    from gustrun.evaluate import (
        CheckpointError,
        default_wind_level,
        evaluate_checkpoint,
        find_checkpoint,
        is_policy_file,
        settings_text,
    )

    levels = args.wind_level  # checked by _wind_levels in main
    if args.checkpoint is None:
        return _fail("evaluate: give a checkpoint or trial directory, a policy file (.pt) or "
                     "runs:/RUN_ID")
    if args.episodes < 1:
        return _fail(f"--episodes must be >= 1, got {args.episodes}")
    video = os.path.expanduser(args.video) if args.video else None
    if args.robustness:
        from gustrun import robustness

        if args.workers < 1:
            return _fail(f"--workers must be >= 1, got {args.workers}")
        with tempfile.TemporaryDirectory() as tmp:
            try:
                source = _checkpoint_source(args.checkpoint, args.tracking_uri, tmp)
            except CheckpointError as e:
                return _fail(str(e))
            return robustness.main_robustness(
                source, levels=levels or list(robustness.DEFAULT_LEVELS),
                directions=args.directions or list(robustness.DIRECTIONS),
                episodes=args.episodes,
                seed=robustness.DEFAULT_SEED if args.seed is None else args.seed,
                workers=args.workers, out_dir=args.out, reward=args.reward,
                env_settings=args.env_settings)
    seed = 10_000 if args.seed is None else args.seed
    with tempfile.TemporaryDirectory() as tmp:
        try:
            source = _checkpoint_source(args.checkpoint, args.tracking_uri, tmp)
            used = source if is_policy_file(source) else find_checkpoint(source)
            if not levels:
                level = default_wind_level(used)
                if level is None:
                    return _fail(f"{args.checkpoint}: its training wind level is unknown; give "
                                 "--wind-level L")
                levels = [int(level)]
        except CheckpointError as e:
            return _fail(str(e))
        settings = args.env_settings
        if not args.json:
            print(f"evaluating {used} at wind level(s) {', '.join(map(str, levels))}"
                  + settings_text(settings))
        for level in levels:
            out = video
            if out and len(levels) > 1:  # one file per level: walk.mp4 -> walk_level5.mp4
                stem, ext = os.path.splitext(out)
                out = f"{stem}_level{level}{ext or '.mp4'}"
            try:
                summary = evaluate_checkpoint(used, wind_level=level, episodes=args.episodes,
                                              seed=seed, video=out, reward=args.reward,
                                              env_settings=settings)
            except CheckpointError as e:
                return _fail(str(e))
            if not args.json:
                print("\n".join(summary.lines()))
                if out:
                    print(f"video: {out}")
            print(json.dumps({**summary.verdict(), **({"env_settings": settings}
                                                       if settings else {})}))
    return 0


def _expand_user(args) -> None:
    """``~`` in the paths a command takes, for a path the shell did not expand (quoted, or
    from a script); URIs (s3://, sqlite:///) stay as given."""
    for name in ("file", "storage", "out", "experiment"):
        value = getattr(args, name, None)
        if isinstance(value, str) and "://" not in value:
            setattr(args, name, os.path.expanduser(value))


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    _expand_user(args)
    if args.command in ("evaluate", "export"):  # cheap checks first: nothing loaded yet
        from gustrun.evaluate import RUN_URI_PREFIX, CheckpointError, local_path

        try:
            if args.command == "evaluate":
                args.wind_level = _wind_levels(args)
                args.env_settings = _env_settings(args)
            if args.checkpoint and not args.checkpoint.startswith(RUN_URI_PREFIX):
                local_path(args.checkpoint)
        except (_UsageError, CheckpointError) as e:
            return _fail(str(e))
    if getattr(args, "verbose", False):
        os.environ["GUSTWIND_VERBOSE"] = "1"  # gustrun.console.VERBOSE_ENV: every process reads it
    missing = _missing_training_stack()
    if missing:
        return _fail(f"the training stack is not installed ({missing} missing): "
                     "pip install 'gustwind[train]' (the env alone needs only numpy, "
                     "gymnasium and pybullet)")
    # RLlib's per-config and deprecation notices ("You are running DDPG on the new API
    # stack!", "RLModule(config=...) has been deprecated") are not the user's business:
    # algos.console drops the known-harmless ones (--verbose keeps them); warnings of other
    # libraries still show.
    from gustrun import console

    console.quiet_driver()
    if args.command in ("check", "train", "export", "evaluate", "distill"):
        from algos.console import quiet_known_notices

        quiet_known_notices()
    from gustrun.schema import ExperimentError

    try:
        if args.command == "check":
            exp = _load(args)
            if args.print_resolved:
                import yaml

                from gustrun.schema.spec import as_file_data

                resolved = as_file_data(exp)
                print(yaml.safe_dump(resolved, sort_keys=False), end="")
            for trial in exp.trials():
                print(trial.name)
            print(f"{args.file}: ok, {len(exp.trials())} trials")
            return 0
        if args.command == "train":
            from gustrun.runner import RunError, run_experiment
            from gustrun.tracking import TrackingError

            try:
                exp = _load(args)
                return run_experiment(exp, local=args.local, smoke=args.smoke,
                                      tracking_uri=args.tracking_uri,
                                      resume=args.resume, storage=args.storage, address=args.address,
                                      resume_command=_resume_command(argv))
            except (RunError, TrackingError) as e:
                return _fail(str(e))
        if args.command == "export":
            return _export(args)
        if args.command == "distill":
            from gustrun.distill import main_distill

            return main_distill(args.file, args.out, args.tracking_uri, args.seed)
        if args.command == "evaluate":
            return _evaluate(args)
        if args.command == "report":
            from gustrun.report import ReportError, make_report
            from gustrun.tracking import TrackingError

            try:
                marks = _reward_marks(args.reward_marks) if args.reward_marks else None
                out = make_report(args.experiment, tracking_uri=args.tracking_uri, out_dir=args.out,
                                  threshold=args.threshold, window=args.window,
                                  log_to_mlflow=not args.no_mlflow, all_grids=args.all_grids,
                                  finished_only=args.finished_only, reward_marks=marks)
            except (ReportError, TrackingError) as e:
                return _fail(str(e))
            for path in out:
                print(path)
            return 0
    except ExperimentError as e:
        return _fail(str(e))
    except KeyboardInterrupt:
        print("gustwind: interrupted; continue with --resume", file=sys.stderr)
        return 130
    return 2


if __name__ == "__main__":
    sys.exit(main())
