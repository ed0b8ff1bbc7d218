#!/usr/bin/env bash
# Bench-only extra: install TSID (stack-of-tasks, `tsid` Python bindings) into the project venv, so that
# scripts/bench/hid.py can time it beside our HID. NOT part of setup.sh / requirements.txt: CI never builds it.
#   scripts/bench/install_tsid.sh
# libtsid has only an sdist on PyPI, and the PyPI wheel of the tsid bindings was built against another
# pinocchio ABI (with pin 4.1.0 `import tsid` works but tsid.RobotWrapper(model) raises MemoryError or
# aborts with "double free"), so BOTH are built from source against the installed pin 4.1.0: ~10 min
# for libtsid plus ~6 min for the bindings the first time on this 2-core machine (CMEEL_JOBS=1 keeps
# the C++ build within memory); later runs reuse pip's wheel cache and take seconds.
# It only ADDS packages: every version it would install is checked first against what is installed, and
# it aborts, installing nothing more, if an installed package would change version (the one exception:
# a broken tsid 1.10.0 binding, which only this script installs, is replaced by the same version built
# here). Idempotent: nothing to do when tsid imports and builds a RobotWrapper of a pinocchio model.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
. scripts/env.sh

# The probe: import, and the pinocchio model crossing into the bindings (what an ABI mismatch breaks).
PROBE="import warnings; warnings.simplefilter('ignore'); import pinocchio as pin, tsid
w = tsid.RobotWrapper(pin.buildSampleModelHumanoid(), False); assert w.na == w.nv - 6"
if python -c "$PROBE" > /dev/null 2>&1; then
  echo "[install_tsid] tsid already works ($(python -W ignore -c 'import tsid; print(tsid.__file__)' 2> /dev/null)): nothing to do"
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

echo "[install_tsid] step 1/4: build dependencies ${BUILD_DEPS[*]}"
pip install --quiet --dry-run --report "$work/deps.json" "${BUILD_DEPS[@]}"
new_deps=$(check_plan "$work/deps.json")
if [ -n "$new_deps" ]; then
  # shellcheck disable=SC2086
  pip install --quiet --no-deps $new_deps
fi

echo "[install_tsid] step 2/4: building libtsid 1.10.0 from its sdist (~10 min the first time; then cached)"
CMEEL_JOBS=1 pip wheel --quiet --no-deps --wheel-dir "$work/wheels" libtsid==1.10.0
echo "[install_tsid] step 3/4: building the tsid 1.10.0 bindings from their sdist (~6 min the first time; then cached)"
CMEEL_JOBS=1 pip wheel --quiet --no-deps --no-binary tsid --find-links "$work/wheels" --wheel-dir "$work/wheels" \
  tsid==1.10.0

echo "[install_tsid] step 4/4: ${TSID_PKGS[*]}"
pip install --quiet --dry-run --report "$work/tsid.json" --no-index --find-links "$work/wheels" \
  --no-deps "${TSID_PKGS[@]}"
plan=$(check_plan "$work/tsid.json")  # aborts (set -e) if a version would change
new_tsid=$(printf '%s\n' "$plan" | grep -v -i "^tsid==" || true)
# Requirements of tsid/libtsid other than themselves must already be met (checked by pip check below);
# the two are installed from the wheels just built, tsid replacing a broken prebuilt binding if any.
if [ -n "$new_tsid" ]; then
  # shellcheck disable=SC2086
  pip install --quiet --no-deps --no-index --find-links "$work/wheels" $new_tsid
fi
pip install --quiet --no-deps --no-index --force-reinstall --find-links "$work/wheels" tsid==1.10.0

if ! python -c "$PROBE" > /dev/null 2>&1; then
  echo "[install_tsid] FAILED: tsid installed but the RobotWrapper probe fails" >&2
  exit 1
fi
python -W ignore -c "import tsid; print('[install_tsid] tsid', tsid.__file__)"
# Every declared requirement of what was added must be met by what is installed.
pip check 2>&1 | grep -i -E "^(tsid|libtsid|eiquadprog|jrl-cmakemodules|cmeel-eigen|cmeel-urdfdom-headers) " && {
  echo "[install_tsid] ABORT: unmet requirements above" >&2
  exit 1
}
echo "[install_tsid] done"
