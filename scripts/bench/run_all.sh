#!/usr/bin/env bash
# Run every benchmark, one after the other (they measure time: never in parallel),
# writing out/bench/<name>.json (plus plots beside some). Not part of the test suite.
# hid's TSID peer runs only where scripts/bench/install_tsid.sh was run (bench-only extra, ~10 min
# source build once; never in setup.sh / CI); without it hid.json records the peer as missing.
#   scripts/bench/run_all.sh [name ...]     e.g. scripts/bench/run_all.sh dynamics hid
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
scripts/setup.sh
# shellcheck disable=SC1091
. scripts/env.sh
mkdir -p out/bench
names=("$@")
[ ${#names[@]} -eq 0 ] && names=(bridge dynamics kinodynamic contacts gains hid closed_loop execution)
status=0
for name in "${names[@]}"; do
  echo "[bench] $name"
  start=$(date +%s)
  if python "scripts/bench/$name.py" --json "out/bench/$name.json" > "out/bench/$name.log" 2>&1; then
    echo "[bench]   out/bench/$name.json ($(( $(date +%s) - start )) s)"
  else
    echo "[bench]   FAILED, see out/bench/$name.log"; status=1
  fi
done
exit $status
