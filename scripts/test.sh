#!/usr/bin/env bash
# All tests on a fresh machine: make .venv-test with the pinned packages, then run the unit,
# ROS integration, ament flake8/pep257 and colcon build/test checks (arguments go to pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${TWOLINK_TEST_VENV:-.venv-test}"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements-test.txt
export PATH="$PWD/$venv/bin:$PATH"
# --durations: the slowest tests, so that a slow one shows in every run.
exec "$venv/bin/python" -m pytest test -ra --durations=25 "$@"
