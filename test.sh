#!/usr/bin/env bash
# Set up (first run) and run every test: core, CLI, colcon layout and multi-process DDS tests.
# One worker per core (pytest-xdist): the DDS tests run one after another in one worker
# (conftest.py groups them), the others beside them.
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup.sh
exec .venv/bin/python -m pytest -W error::RuntimeWarning -q -n auto --dist loadgroup test "$@"
