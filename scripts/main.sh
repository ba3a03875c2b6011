#!/usr/bin/env bash
# Main job on a fresh machine: make .venv with the pinned packages, then run the paper cases
# through the ROS graph (arguments go to run_case; none = every paper case).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${TWOLINK_VENV:-.venv}"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt
exec "$venv/bin/python" -m twolink_dynamics.tools.run_case "$@"
