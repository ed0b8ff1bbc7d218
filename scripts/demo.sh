#!/usr/bin/env bash
# The main job: set-up if needed, then plan and execute a motion end to end.
#   scripts/demo.sh [--robot solo12|talos] [--motion NAME] [--no-video]
# Writes out/<robot>_<motion>_<timestamp>/ (summary.json, plots, video.mp4, run.mcap).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
scripts/setup.sh
# shellcheck disable=SC1091
. scripts/env.sh
# Shared-memory files that killed ROS processes left in /dev/shm (Fast DDS "zombies"): a new
# participant that reuses such a port first waits out a health check and can miss messages.
fastdds shm clean >/dev/null 2>&1 || true
exec python -c 'import sys; from kdtools.cli import main; sys.exit(main(["demo", *sys.argv[1:]]))' "$@"
