#!/usr/bin/env bash
# Sets up pushlab on this machine: system packages (scripts/setup-system.sh), then a virtual environment in .venv
# with pushlab and its test dependencies. Idempotent: run it as often as you like.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup-system.sh
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check --upgrade pip
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
echo "setup: ready (.venv/bin/pushlab, .venv/bin/python -m pytest)"
