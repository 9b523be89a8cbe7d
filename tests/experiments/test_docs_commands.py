"""Every command in the README and docs/ runs as written.

The commands are the lines of the code blocks of README.md, docs/*.md, docs/results/README.md
and cluster/README.md (the log in docs/results/log/ is history: its commands are those of
their day), and every inline `.venv/bin/...` command there. A line is a command when it starts
with a program this project documents (after `VAR=value`, `nice -n N` and `flock FILE`); other
lines of a block (output, YAML, formulas) are not. Each command is then one of:

- **run** as written, from the repository root, where it is cheap and needs nothing but the
  checkout: `gustwind check`, `gustwind evaluate` of a committed policy, the gait replay,
  `python -m gustwind.wind`;
- **checked** where it trains, needs a cluster, a server or the runs of an earlier command:
  a `gustwind` command is parsed by gustwind's own parser, and `train`'s file and grid options
  (`--set`, `--seed`, `--only`, `--smoke`) validated by `gustwind check` (`gustwind evaluate
  runs/...`, the trials of such a training, is parsed only); `gustwind distill`'s file
  checked as the command checks it, without its rollouts; a `ray` command is
  parsed by Ray's own CLI (its entrypoint or script checked in turn); a script's options are
  looked up in its `--help`; a pytest command is collected; `mlflow ui`'s options are looked up
  in its help; `bash` scripts are syntax-checked;
- **not ours**: docker, kubectl and kustomize (not installed here): the files they name exist.

A line that starts like a command but is none of these fails, so a new kind of command is
classified when it is written.
"""
from __future__ import annotations

import contextlib
import io
import re
import shlex
import subprocess
import tempfile
import sys
import warnings
from pathlib import Path

import pytest

from gw_exp_helpers import ROOT, clean_env

pytestmark = pytest.mark.slow

DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
             ROOT / "docs" / "results" / "README.md", ROOT / "cluster" / "README.md"]
VENV_BIN = Path(sys.executable).parent
#: Programs a documented command starts with.
PROGRAMS = {"gustwind", "python", "ray", "mlflow", "bash", "export", "cd", "docker", "kubectl",
            "kustomize"}
NOT_OURS = {"docker", "kubectl", "kustomize"}
#: A stand-in a reader replaces (a time stamp, a host, a bucket, a job id): parse, never run.
PLACEHOLDER = re.compile(r"<[^>]+>|XXXX|YOUR-|\.\.\.")
#: `gustwind train` options that say where and how to run, not what: `check` drops them.
TRAIN_ONLY = {"--local": 0, "--resume": 0, "--verbose": 0, "--tracking-uri": 1, "--storage": 1,
              "--address": 1}


def _blocks(text: str):
    """Code-block lines of a Markdown text: indented (4+ spaces) after a blank line, or fenced."""
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            i += 1
            while i < len(lines) and not lines[i].startswith("```"):
                out.append(lines[i])
                i += 1
        elif line.startswith("    ") and (i == 0 or not lines[i - 1].strip()) and \
                not line.lstrip().startswith(("|", "-", "*")):
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                out.append(lines[i].strip())
                i += 1
            out.append("")
            continue
        i += 1
    return out


def _commands(path: Path) -> list[str]:
    """The documented command lines of a file, continuation lines and quotes joined."""
    text = path.read_text()
    found, pending = [], ""
    for line in _blocks(text) + [""]:
        pending = f"{pending} {line}".strip() if pending else line.strip()
        if not pending:
            continue
        if pending.endswith("\\"):
            pending = pending[:-1]
            continue
        try:
            shlex.split(pending, comments=True)
        except ValueError:  # an open quote: the command goes on on the next line
            if line:
                continue
        found.append(pending)
        pending = ""
    found += [" ".join(c.split()) for c in re.findall(r"`(\.venv/bin/\S+ [^`]+)`", text)]
    commands = []
    for command in found:
        words = _words(command)
        if words and _program(words[0]) in PROGRAMS:
            commands.append(command)
    return commands


def _words(command: str) -> list[str]:
    try:
        words = shlex.split(command, comments=True)
    except ValueError:
        return []
    while words and (re.fullmatch(r"[A-Z_]+=\S*", words[0]) or words[0] in ("nice", "flock")):
        if words[0] == "nice":
            words = words[3:] if words[1:2] == ["-n"] else words[1:]
        elif words[0] == "flock":
            words = words[2:]
        else:
            words = words[1:]
    return words


def _program(word: str) -> str:
    word = word.lstrip("(")
    return Path(word).name if word.startswith(".venv/bin/") else word


def _all_commands() -> list[tuple[str, str]]:
    """(file, command) of every documented command, each command once (its first file)."""
    seen, out = set(), []
    for path in DOCUMENTS:
        for command in _commands(path):
            key = " ".join(_words(command))
            if key not in seen:
                seen.add(key)
                out.append((str(path.relative_to(ROOT)), command))
    return out


ALL = _all_commands()


def test_the_documents_hold_commands():
    assert len(ALL) > 40, ALL  # the extraction works (README alone has a dozen)
    assert any("gustwind evaluate docs/results/policies/" in c for _, c in ALL)
    assert any(c.startswith("ray job submit") for _, c in ALL)


@pytest.mark.parametrize("where,command", ALL, ids=[f"{w}: {c[:60]}" for w, c in ALL])
def test_a_documented_command_runs_as_written(where, command):
    for part in re.split(r"\s&&\s", command.strip().strip("()")):
        _check(_words(part), command)


def _check(words: list[str], command: str) -> None:
    program = _program(words[0])
    args = words[1:]
    if program == "gustwind":
        _gustwind(args, command)
    elif program == "python":
        _python(args, command)
    elif program == "ray":
        _ray(args, command)
    elif program == "mlflow":
        _options_in_help([str(VENV_BIN / "mlflow"), *args[:1], "--help"], args[1:], command)
    elif program == "bash":
        script = ROOT / args[0]
        assert subprocess.run(["bash", "-n", str(script)]).returncode == 0, command
    elif program == "export":
        assert all(re.fullmatch(r"[A-Z_]+=\S+", a) for a in args), command
    elif program == "cd":
        assert (ROOT / args[0]).is_dir(), command
    elif program in NOT_OURS:
        for arg in args:
            if arg.startswith(("k8s/", "cluster/", "experiments/")):
                assert (ROOT / arg).exists(), f"{arg} of `{command}` does not exist"
    else:
        pytest.fail(f"`{command}`: no known kind of command ({program})")


def _gustwind(args: list[str], command: str) -> None:
    from gustrun.cli import _parser

    with contextlib.redirect_stderr(io.StringIO()) as err:
        try:
            parsed = _parser().parse_args(args)
        except SystemExit:
            pytest.fail(f"`{command}`: gustwind's parser refuses it: {err.getvalue()[-500:]}")
    if PLACEHOLDER.search(" ".join(args)) and parsed.command != "train":
        return  # parsed; a reader fills in the stand-in
    if parsed.command == "train":
        grid = []
        i = 2  # after "train FILE"
        while i < len(args):
            skip = TRAIN_ONLY.get(args[i])
            if skip is not None:
                i += 1 + skip
                continue
            grid.append(args[i])
            i += 1
        _run([str(VENV_BIN / "gustwind"), "check", args[1], *grid], command)
    elif parsed.command == "evaluate" and str(parsed.checkpoint).startswith("runs/"):
        pass  # parsed: a trained trial in the default storage, from a `train` before it
    elif parsed.command == "evaluate" and parsed.robustness:
        # The map as written runs 500 episodes: run it on one cell (the last flag wins).
        with tempfile.TemporaryDirectory() as out:
            _run([str(VENV_BIN / "gustwind"), *args, "--wind-level", "0", "--directions",
                  "tail", "--episodes", "1", "--workers", "1", "--out", out], command)
    elif parsed.command in ("check", "evaluate"):
        _run([str(VENV_BIN / "gustwind"), *args], command)
    elif parsed.command in ("report", "export"):
        pass  # parsed: they need the runs or checkpoints of a training before them
    elif parsed.command == "distill":
        from gustrun.distill import DistillError, load_distill

        try:  # the file checked as the command checks it (from the root), without rollouts
            with contextlib.chdir(ROOT):
                load_distill(parsed.file)
        except DistillError as e:
            pytest.fail(f"`{command}`: {e}")


def _python(args: list[str], command: str) -> None:
    if args[:2] == ["-m", "pytest"]:
        out = _run([sys.executable, *args, "--collect-only", "-q"], command, timeout=600)
        # "N tests collected", or with -q given twice one "FILE: N" line per file
        assert re.search(r"\d+ tests? collected|\.py: [1-9]\d*$", out, re.M), command
    elif args[:2] == ["-m", "gustwind.gaits"] and args[2:3] == ["replay"]:
        _run([sys.executable, *args], command)
    elif args[:2] == ["-m", "gustwind.gaits"]:
        _options_in_help([sys.executable, *args[:3], "--help"], args[3:], command)
    elif args[:2] == ["-m", "gustwind.wind"]:
        _run([sys.executable, *args], command)
    elif args and args[0].endswith(".py"):
        assert (ROOT / args[0]).is_file(), f"{args[0]} of `{command}` does not exist"
        _options_in_help([sys.executable, args[0], "--help"], args[1:], command)
    else:
        pytest.fail(f"`{command}`: no known kind of python command")


def _ray(args: list[str], command: str) -> None:
    import click
    from ray.scripts.scripts import cli

    group, name, rest = cli, "ray", list(args)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # click's protected_args
            while isinstance(group, click.Group):
                ctx = group.make_context(name, rest)
                name, group, rest = group.resolve_command(
                    ctx, list(ctx.protected_args) + list(ctx.args))
            params = group.make_context(name, rest).params
    except click.ClickException as e:
        pytest.fail(f"`{command}`: Ray's CLI refuses it: {e.format_message()}")
    for key in ("cluster_config_file",):
        if params.get(key):
            assert (ROOT / params[key]).is_file(), f"{params[key]} of `{command}` does not exist"
    if params.get("entrypoint"):  # ray job submit ... -- ENTRYPOINT
        _check(list(params["entrypoint"]), command)
    if params.get("script"):  # ray submit CLUSTER.yaml SCRIPT -- ARGS
        script = params["script"]
        assert (ROOT / script).is_file(), f"{script} of `{command}` does not exist"
        _options_in_help([sys.executable, script, "--help"], list(params["script_args"]), command)


def _options_in_help(help_command: list[str], args: list[str], command: str) -> None:
    """Every --option of ``args`` is one the program's --help lists."""
    text = _run(help_command, command)
    for option in {a.split("=")[0] for a in args if a.startswith("--")}:
        assert re.search(rf"{re.escape(option)}\b", text), \
            f"`{command}`: {option} is not an option of {' '.join(help_command[:-1])}"


def _run(argv: list[str], command: str, timeout: float = 600) -> str:
    out = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                         env=clean_env())
    assert out.returncode == 0, (f"`{command}` failed ({out.returncode}):\n"
                                 f"{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
    return out.stdout + out.stderr
