# Source me: the kd stack environment (venv, ROS 2 overlay, isolation).
#   . scripts/env.sh
_KD_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
export KD_ROOT="$_KD_ROOT"
export VIRTUAL_ENV="$_KD_ROOT/.venv"
case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
if [ -f "$_KD_ROOT/ros2_ws/install/setup.bash" ]; then
  # colcon's scripts read unset variables: relax `set -u` while sourcing them.
  case $- in *u*) _kd_nounset=1; set +u ;; *) _kd_nounset=0 ;; esac
  # shellcheck disable=SC1091
  . "$_KD_ROOT/ros2_ws/install/setup.bash"
  [ "$_kd_nounset" = 1 ] && set -u
  unset _kd_nounset
fi
case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$VIRTUAL_ENV" ;; esac
# The library sources first, so edits take effect without a rebuild.
for _p in kd_core kd_planner kd_feedback kd_mujoco_bridge; do
  case ":${PYTHONPATH:-}:" in *":$_KD_ROOT/ros2_ws/src/$_p:"*) ;; *) export PYTHONPATH="$_KD_ROOT/ros2_ws/src/$_p${PYTHONPATH:+:$PYTHONPATH}" ;; esac
done
case ":${PYTHONPATH:-}:" in *":$_KD_ROOT/scripts:"*) ;; *) export PYTHONPATH="$_KD_ROOT/scripts:$PYTHONPATH" ;; esac
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export MUJOCO_GL="${MUJOCO_GL:-osmesa}"
# Small matrices everywhere (QPs, Riccati, pinocchio): BLAS threads only add contention on 2 cores.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
export PYOPENGL_PLATFORM="${PYOPENGL_PLATFORM:-osmesa}"
unset _KD_ROOT _p
