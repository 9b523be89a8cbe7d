"""Train an experiment file on the cluster this runs on: the entry script for `ray submit`.

    RAY_AUTH_MODE=token ray submit cluster/aws.yaml cluster/submit.py -- \\
        experiments/paper.yaml --storage s3://YOUR-BUCKET/gustwind

`ray submit CLUSTER.yaml SCRIPT -- ARGS` copies SCRIPT to the head node's home directory and
runs `python ~/submit.py ARGS` there, attached to your terminal (add `--tmux` to keep it
running when the terminal goes; `ray attach CLUSTER.yaml --tmux` comes back to it). This
script needs only Python's standard library: it runs `gustwind train FILE [OPTIONS]`

- with the Python that has gustwind: --python, else $GUSTWIND_PYTHON, else onprem.yaml's
  ~/gustwind-venv/bin/python if there is one, else the one running this (aws.yaml's image);
- in the checkout that `ray up` synced to the head (--checkout, default ~/gustwind:
  file_mounts), so the experiment path resolves there and the synced code is the one run;
- attached to this cluster (RAY_ADDRESS=auto, unless it is set or OPTIONS hold --address or
  --local), with the nodes' RAY_AUTH_MODE (token, unless it is set).

Everything after FILE is `gustwind train`'s own options (`--help` lists them). The run
tracks to `--tracking-uri`, else $MLFLOW_TRACKING_URI, else sqlite:///mlflow.db in the
checkout: the head's own disk, which outlives the run (unlike a `ray job submit` job's
working directory). On more than one node `--storage` must be shared (s3://..., NFS).
"""
from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys

#: Where `ray up` syncs this repository on the head (file_mounts of cluster/*.yaml).
DEFAULT_CHECKOUT = "~/gustwind"
#: The venv cluster/onprem.yaml's setup_commands build on every node.
ONPREM_PYTHON = "~/gustwind-venv/bin/python"
#: This checkout, where the script is run from a clone rather than copied to a head node.
HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cluster/submit.py", add_help=False,
        description="Run `gustwind train FILE [OPTIONS]` on the cluster this runs on "
                    "(the entry script for `ray submit CLUSTER.yaml cluster/submit.py -- FILE "
                    "[OPTIONS]`).")
    p.add_argument("-h", "--help", action="store_true", help="this help and gustwind train's")
    p.add_argument("--checkout", default=DEFAULT_CHECKOUT,
                   help=f"the synced checkout to run in (default {DEFAULT_CHECKOUT})")
    p.add_argument("--python", help="the Python that has gustwind installed (default: "
                                    f"$GUSTWIND_PYTHON, {ONPREM_PYTHON}, this one)")
    p.add_argument("file", nargs="?", help="experiment YAML, relative to the checkout "
                                           "(e.g. experiments/paper.yaml)")
    p.add_argument("options", nargs=argparse.REMAINDER,
                   help="gustwind train's options (--storage, --tracking-uri, --only, ...)")
    return p


def _python(given) -> str:
    for candidate in (given, os.environ.get("GUSTWIND_PYTHON"), ONPREM_PYTHON):
        if candidate and os.path.exists(os.path.expanduser(candidate)):
            return os.path.expanduser(candidate)
    return sys.executable


def _fail(message: str) -> int:
    print(f"cluster/submit.py: error: {message}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    python = _python(args.python)
    checkout = os.path.expanduser(args.checkout)
    if args.help:
        parser.print_help()
        print("\ngustwind train's options (after FILE):\n", flush=True)
        where = checkout if os.path.isdir(checkout) else HERE
        return subprocess.run([python, "-m", "gustrun.cli", "train", "--help"], cwd=where).returncode
    if not os.path.isdir(checkout):
        return _fail(f"no checkout at {args.checkout}: `ray up CLUSTER.yaml` syncs this "
                     "repository there (file_mounts), or give --checkout DIR")
    if not args.file:
        return _fail("give an experiment file, e.g. experiments/paper.yaml")
    if not os.path.isfile(os.path.join(checkout, os.path.expanduser(args.file))):
        return _fail(f"{args.file}: no such file in the checkout {args.checkout}")
    env = dict(os.environ)
    env.setdefault("RAY_AUTH_MODE", "token")
    if not {"--address", "--local"} & {o.split("=")[0] for o in args.options}:
        env.setdefault("RAY_ADDRESS", "auto")
    command = [python, "-m", "gustrun.cli", "train", os.path.expanduser(args.file), *args.options]
    print(f"cluster/submit.py: in {checkout}: {shlex.join(command)}", flush=True)
    os.chdir(checkout)
    os.execve(python, command, env)  # the run's output and exit status are gustwind's


if __name__ == "__main__":
    sys.exit(main())
