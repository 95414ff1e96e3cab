#!/usr/bin/env bash
# Set up (first run) and run the whole ROS 2 graph on the bundled real treadmill data.
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup.sh
exec .venv/bin/python -m grf_modal.demo "$@"
