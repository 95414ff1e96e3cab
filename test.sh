#!/usr/bin/env bash
# Set up (first run) and run every test: core, CLI, colcon layout and multi-process DDS tests.
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup.sh
exec .venv/bin/python -m pytest -W error::RuntimeWarning -q test "$@"
