#!/usr/bin/env bash
# Main job on a fresh machine: make .venv with the pinned packages, then run the paper cases
# through the ROS graph (arguments go to run_case; none = every paper case).
# The venv is made once: a stamp in it holds the hash of requirements.txt and the python3
# that made it; while both are unchanged, venv creation and pip are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${TWOLINK_VENV:-.venv}"
stamp="$venv/.twolink_requirements"
want="$(sha256sum requirements.txt | cut -d' ' -f1) $(command -v python3) $(python3 --version)"
if [[ ! -x "$venv/bin/python" || ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
    rm -f "$stamp"
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements.txt
    printf '%s\n' "$want" > "$stamp"
fi
exec "$venv/bin/python" -m twolink_dynamics.tools.run_case "$@"
