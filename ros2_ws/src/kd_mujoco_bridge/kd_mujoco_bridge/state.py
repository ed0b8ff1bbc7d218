r"""State conversion between pinocchio's (q, v) and MuJoCo's (qpos, qvel).

Pinocchio free flyer (kd stack convention, ARCHITECTURE.md §4):

    q = [p (3), quat (x, y, z, w) (4), joints (n)]      p: base origin in world
    v = [v_B (3), w_B (3), joint rates (n)]             base twist in the BASE frame

MuJoCo free joint:

    qpos = [p (3), quat (w, x, y, z) (4), joints in MuJoCo tree order]
    qvel = [v_W (3), w_B (3), joint rates in MuJoCo tree order]

MuJoCo's free-joint linear velocity is the velocity of the body origin in the
WORLD frame, its angular velocity is in the body (local) frame, so

    v_W = R(quat) v_B,   w_B unchanged,

and the joint entries are permuted by name (``BridgeModel.qpos_address`` /
``dof_address``). The map is linear in v for a fixed q; both directions are
exact up to floating-point rounding of one 3x3 rotation product (tested to
1e-15 relative).
"""

from __future__ import annotations

import numpy as np

from kd_mujoco_bridge.errors import InvalidState

QUATERNION_TOLERANCE = 1e-6


def rotation_from_xyzw(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w) (normalized first)."""
    x, y, z, w = np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def validate_state(q: np.ndarray, v: np.ndarray | None, nq: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Check sizes, finiteness and the quaternion norm; return float copies.

    Raises:
        InvalidState: naming the problem (size, non-finite index, quaternion norm).
    """
    q = np.array(q, dtype=float).reshape(-1)
    v = np.zeros(nv) if v is None else np.array(v, dtype=float).reshape(-1)
    if q.size != nq:
        raise InvalidState(f"q has {q.size} entries, expected nq={nq}")
    if v.size != nv:
        raise InvalidState(f"v has {v.size} entries, expected nv={nv}")
    bad_q = np.flatnonzero(~np.isfinite(q))
    if bad_q.size:
        raise InvalidState(f"q is not finite at indices {bad_q.tolist()}")
    bad_v = np.flatnonzero(~np.isfinite(v))
    if bad_v.size:
        raise InvalidState(f"v is not finite at indices {bad_v.tolist()}")
    norm = float(np.linalg.norm(q[3:7]))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise InvalidState(
            f"base quaternion q[3:7] (x, y, z, w) has norm {norm:.9g}, must be 1 within {QUATERNION_TOLERANCE}"
        )
    return q, v


def pinocchio_to_mujoco(
    q: np.ndarray, v: np.ndarray, qpos_address: np.ndarray, dof_address: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) in pinocchio convention -> (qpos, qvel) of MuJoCo (see module docstring)."""
    nq, nv = q.size, v.size
    qpos = np.empty(nq)
    qvel = np.empty(nv)
    qpos[0:3] = q[0:3]
    qpos[3] = q[6]
    qpos[4:7] = q[3:6]
    qpos[qpos_address] = q[7:]
    qvel[0:3] = rotation_from_xyzw(q[3:7]) @ v[0:3]
    qvel[3:6] = v[3:6]
    qvel[dof_address] = v[6:]
    return qpos, qvel


def mujoco_to_pinocchio(
    qpos: np.ndarray, qvel: np.ndarray, qpos_address: np.ndarray, dof_address: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of MuJoCo -> (q, v) in pinocchio convention (see module docstring)."""
    nq, nv = qpos.size, qvel.size
    q = np.empty(nq)
    v = np.empty(nv)
    q[0:3] = qpos[0:3]
    q[3:6] = qpos[4:7]
    q[6] = qpos[3]
    q[7:] = qpos[qpos_address]
    v[0:3] = rotation_from_xyzw(q[3:7]).T @ qvel[0:3]
    v[3:6] = qvel[3:6]
    v[6:] = qvel[dof_address]
    return q, v
