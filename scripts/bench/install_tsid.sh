#!/usr/bin/env bash
# Bench-only extra: install TSID (stack-of-tasks, `tsid` Python bindings) into the project venv, so that
# scripts/bench/hid.py can time it beside our HID. NOT part of setup.sh / requirements.txt: CI never builds it.
#   scripts/bench/install_tsid.sh
# libtsid has only an sdist on PyPI: the first run builds it from source, ~10 min on this 2-core machine
# (CMEEL_JOBS=1 keeps the C++ build within memory); later runs reuse pip's wheel cache.
# It only ADDS packages: every version it would install is checked first against what is installed, and
# it aborts, installing nothing more, if an installed package would change version. Idempotent.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
. scripts/env.sh

if python -c "import tsid" > /dev/null 2>&1; then
  echo "[install_tsid] tsid already importable ($(python -c 'import tsid; print(tsid.__file__)' 2> /dev/null)): nothing to do"
  exit 0
fi

# The versions the bench was proven with (pinocchio 4.1.0 is the project's pin).
PIN_VERSION=4.1.0
BUILD_DEPS=(jrl-cmakemodules==2.1.0 cmeel-eigen==3.4.1 cmeel-urdfdom-headers==3.0.0 eiquadprog==1.3.2)
TSID_PKGS=(tsid==1.10.0 libtsid==1.10.0)

have=$(python -c "import importlib.metadata as m; print(m.version('pin'))" 2> /dev/null || echo none)
if [ "$have" != "$PIN_VERSION" ]; then
  echo "[install_tsid] ABORT: pin $PIN_VERSION expected in $VIRTUAL_ENV, found: $have (run scripts/setup.sh first)" >&2
  exit 1
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Refuse any plan (a pip --report JSON) that would change the version of an installed distribution;
# print the plan as name==version lines otherwise.
check_plan() {
  python - "$1" << 'EOF'
import importlib.metadata as md
import json
import sys

from packaging.utils import canonicalize_name

with open(sys.argv[1], encoding="utf-8") as f:
    report = json.load(f)
installed = {canonicalize_name(d.metadata["Name"]): d.version for d in md.distributions()}
changes = []
for item in report.get("install", []):
    name, version = item["metadata"]["name"], item["metadata"]["version"]
    old = installed.get(canonicalize_name(name))
    if old is not None and old != version:
        changes.append(f"{name} {old} -> {version}")
    elif old is None:
        print(f"{name}=={version}")
if changes:
    print("[install_tsid] ABORT: this would change installed versions: " + ", ".join(changes), file=sys.stderr)
    print("[install_tsid] the venv is shared: install nothing that changes a version.", file=sys.stderr)
    sys.exit(1)
EOF
}

echo "[install_tsid] step 1/3: build dependencies ${BUILD_DEPS[*]}"
pip install --quiet --dry-run --report "$work/deps.json" "${BUILD_DEPS[@]}"
new_deps=$(check_plan "$work/deps.json")
if [ -n "$new_deps" ]; then
  # shellcheck disable=SC2086
  pip install --quiet --no-deps $new_deps
fi

echo "[install_tsid] step 2/3: building libtsid 1.10.0 from its sdist (~10 min the first time; then cached)"
CMEEL_JOBS=1 pip wheel --quiet --no-deps --wheel-dir "$work/wheels" libtsid==1.10.0

echo "[install_tsid] step 3/3: ${TSID_PKGS[*]}"
pip install --quiet --dry-run --report "$work/tsid.json" --find-links "$work/wheels" "${TSID_PKGS[@]}"
new_tsid=$(check_plan "$work/tsid.json")
if [ -n "$new_tsid" ]; then
  # shellcheck disable=SC2086
  pip install --quiet --no-deps --find-links "$work/wheels" $new_tsid
fi

python -W ignore -c "import tsid; print('[install_tsid] tsid', tsid.__file__)"
# Every declared requirement of what was added must be met by what is installed.
pip check 2>&1 | grep -i -E "^(tsid|libtsid|eiquadprog|jrl-cmakemodules|cmeel-eigen|cmeel-urdfdom-headers) " && {
  echo "[install_tsid] ABORT: unmet requirements above" >&2
  exit 1
}
echo "[install_tsid] done"
