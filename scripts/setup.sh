#!/usr/bin/env bash
# Idempotent set-up of the kd stack on a fresh Debian 12 machine:
#   Debian packages (offscreen rendering), .venv with the pinned requirements,
#   CMake path fix of the ROS wheels, colcon build of ros2_ws.
# A second run with nothing changed does no work (a few seconds).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
say() { echo "[setup] $*"; }
# One set-up at a time per checkout (test.sh and demo.sh both call it).
exec 9>"$ROOT/.setup.lock"
flock 9

# 1. Debian packages.
APT_PACKAGES=(libosmesa6 libgl1 libegl1)
missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  say "installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# 2. Python venv with the pinned requirements.
PY="${KD_PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  say "creating .venv"
  "$PY" -m venv .venv
fi
REQ_HASH="$(sha256sum requirements.txt | cut -d' ' -f1)"
if [ "$(cat .venv/.kd_requirements 2>/dev/null || true)" != "$REQ_HASH" ]; then
  say "installing pinned requirements (first time: several minutes)"
  .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip==26.3
  .venv/bin/python -m pip install -q --disable-pip-version-check -r requirements.txt
  echo "$REQ_HASH" > .venv/.kd_requirements
fi
fixed="$(.venv/bin/python scripts/fix_cmake_paths.py)"
[ "$fixed" != "0" ] && say "fixed build-machine include paths in $fixed CMake files"

# 3. colcon build of ros2_ws (skipped when no source file changed).
SRC_HASH="$(cd ros2_ws/src && find . -type f \( -name '*.msg' -o -name '*.srv' -o -name 'CMakeLists.txt' \
  -o -name 'package.xml' -o -name 'setup.py' -o -name 'setup.cfg' \) -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -d' ' -f1)"
if [ "$(cat ros2_ws/install/.kd_src_hash 2>/dev/null || true)" != "$SRC_HASH" ] || [ ! -f ros2_ws/install/setup.bash ]; then
  say "building ros2_ws with colcon"
  (
    export VIRTUAL_ENV="$ROOT/.venv"
    export PATH="$VIRTUAL_ENV/bin:$PATH"
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
    export PYTHONWARNINGS="ignore::DeprecationWarning,ignore::UserWarning"
    cd ros2_ws
    rm -rf build install log
    colcon build --symlink-install --event-handlers console_direct- \
      --cmake-args -DPython3_EXECUTABLE="$VIRTUAL_ENV/bin/python" -DBUILD_TESTING=OFF \
      > "$ROOT/ros2_ws/colcon_build.log" 2>&1 || { cat "$ROOT/ros2_ws/colcon_build.log"; exit 1; }
  )
  echo "$SRC_HASH" > ros2_ws/install/.kd_src_hash
fi
say "ready ($(date +%H:%M:%S))"
