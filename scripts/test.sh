#!/usr/bin/env bash
# The whole test suite (what .ci/run calls): set-up, lint, format check, types, pytest.
#   scripts/test.sh [extra pytest args, e.g. -k bridge or tests/unit]
# Exit status non-zero on any failure; "no tests collected" is a failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
scripts/setup.sh
# shellcheck disable=SC1091
. scripts/env.sh
# Shared-memory files that killed ROS processes left in /dev/shm (Fast DDS "zombies"): a new
# participant that reuses such a port first waits out a health check and can miss messages.
fastdds shm clean >/dev/null 2>&1 || true
PY_DIRS=(ros2_ws/src/kd_core/kd_core ros2_ws/src/kd_planner/kd_planner ros2_ws/src/kd_feedback/kd_feedback
         ros2_ws/src/kd_mujoco_bridge/kd_mujoco_bridge scripts/kdtools scripts/launch.py scripts/bench)
echo "[test] ruff check"
ruff check .
echo "[test] ruff format --check"
ruff format --check .
echo "[test] mypy"
existing=(); for d in "${PY_DIRS[@]}"; do [ -e "$d" ] && existing+=("$d"); done
mypy "${existing[@]}"
echo "[test] pytest"
mkdir -p out
set +e
python -m pytest -p no:cacheprovider --junitxml=out/junit.xml "$@"
status=$?
set -e
if [ "$status" -eq 5 ]; then
  echo "[test] FAILED: pytest collected no tests" >&2
  exit 1
fi
exit "$status"
