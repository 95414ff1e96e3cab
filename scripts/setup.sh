#!/usr/bin/env bash
# Create .venv (python3 -m venv) and install grf_modal with ROS 2 Jazzy wheels and test tools.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
pip=(.venv/bin/python -m pip install -q --disable-pip-version-check)
quiet() { grep -v "^WARNING: Location" || true; }
# The package's build requirements first, so that it builds in this venv (no isolated one).
"${pip[@]}" 'setuptools>=64' wheel numba numpy 2>&1 | quiet
"${pip[@]}" --no-build-isolation -e '.[ros,test]' 2>&1 | quiet
.venv/bin/python -c 'import grf_modal, rclpy, rosbags, mcap' \
  || { echo "setup failed: grf_modal or its ROS wheels do not import" >&2; exit 1; }
echo "setup: the fit kernels, compiled ahead of time (once per checkout, ~70 s)"
.venv/bin/python -m grf_modal.fit.aot 2>&1 | grep -v -i "warning\|^ *return\|^ *$" \
  || echo "setup: no ahead-of-time kernels (a C compiler is needed); numba compiles them at first use"
.venv/bin/python -c 'from grf_modal.fit.fitting import warm_up; from grf_modal.fit import search; print(f"setup: fit kernels ({search.SOURCE}) ready in {warm_up():.1f} s")'
