#!/usr/bin/env bash
# One-command setup: a virtual environment in .venv with gustwind, its algorithms, the CLI
# and the test tools. Python 3.10+ must be on PATH as python3 (or set PYTHON).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# torch is pinned to a CPU build range in pyproject.toml (torch>=2.4,<2.14).
.venv/bin/python -m pip install -q -e '.[test]'
echo "setup: done. Activate with: source .venv/bin/activate"
