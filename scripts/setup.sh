#!/usr/bin/env bash
# One-command setup: a virtual environment in .venv with gustwind, its algorithms, the CLI
# and the test tools. Python 3.10+ must be on PATH as python3 (or set PYTHON).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# The env alone needs numpy, gymnasium, pybullet; `train` adds Ray, torch (pinned to a CPU
# build range, torch>=2.4,<2.14) and MLflow; `test` the test tools.
.venv/bin/python -m pip install -q -e '.[train,test]'
echo "setup: done. Activate with: source .venv/bin/activate"
