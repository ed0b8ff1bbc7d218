r"""Joint torque limits linearized around a kinematic trajectory (thesis Sec. 3.4.1.4).

The actuated rows (2b) of the equations of motion give, at knot t,

    tau_j,t = [M(q_t) qdd_t + N(q_t, qd_t)]^a - sum_e J_e^a(q_t)^T [f_e,t ; gamma_e,t],

where J_e^a are the joint columns of the effector frame Jacobian (world-aligned
axes at the contact frame origin p_e) and gamma_e the moment about p_e,
gamma_e = (c_e - p_e) x f_e + tau_e n_e (4d). With the kinematic trajectory fixed
(q, qd, qdd from the kinematics optimizer), tau_j is affine in the forces and
torques, except the flat-contact term R^{xy} z_e x f_e, which the dynamics
optimizer linearizes around its previous iterate. The rows
tau_min <= tau_j,t <= tau_max then let it adapt wrenches and timings (Fig. 16-17).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kd_core.errors import InvalidMotion
from kd_core.robots import RobotModel


@dataclass(frozen=True)
class TorqueLimitRows:
    """Linearized joint torque limits at the N + 1 knots.

    Attributes:
        effectors: effector order of the E axis (must contain the trajectory's effectors in contact).
        joints: (J,) indices into the robot's actuated joints that are limited.
        bias: (N + 1, J) [M qdd + N]^a at the knots [N m].
        jacobians: (N + 1, E, 6, J) joint columns of the effector Jacobians (world-aligned).
        tau_min, tau_max: (J,) limits [N m].
    """

    effectors: tuple[str, ...]
    joints: np.ndarray
    bias: np.ndarray
    jacobians: np.ndarray
    tau_min: np.ndarray
    tau_max: np.ndarray

    def joint_torques(self, forces: np.ndarray, moments: np.ndarray) -> np.ndarray:
        """(N + 1, J) tau_j for wrenches (N + 1, E, 3) forces and moments about the frame origins."""
        wrench = np.concatenate([forces, moments], axis=2)  # (N+1, E, 6)
        return self.bias - np.einsum("teij,tei->tj", self.jacobians, wrench)


def build_torque_limit_rows(
    robot: RobotModel,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    effectors: Sequence[str],
    joints: Sequence[str] | None = None,
    scale: float = 1.0,
) -> TorqueLimitRows:
    """Torque-limit rows from a kinematic trajectory (q, v, a: (N + 1, nq/nv/nv)).

    Args:
        joints: names of the limited joints (default: all actuated joints).
        scale: fraction in (0, 1] of ``robot.tau_max`` used as the limit (a safety margin).
    """
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    a = np.asarray(a, dtype=float)
    if q.ndim != 2 or q.shape[1] != robot.nq or v.shape != (q.shape[0], robot.nv) or a.shape != v.shape:
        raise InvalidMotion(
            f"torque limits: q, v, a must have shapes (K, {robot.nq}), (K, {robot.nv}), (K, {robot.nv}); "
            f"got {q.shape}, {v.shape}, {a.shape}"
        )
    if not 0.0 < scale <= 1.0:
        raise InvalidMotion(f"torque limits: scale={scale} must be in (0, 1]")
    names = list(robot.joint_names) if joints is None else list(joints)
    unknown = [j for j in names if j not in robot.joint_names]
    if unknown:
        raise InvalidMotion(f"torque limits: unknown joints {unknown}; valid: {list(robot.joint_names)}")
    index = np.array([robot.joint_names.index(j) for j in names], dtype=np.int64)
    model = robot.model
    data = model.createData()
    frames = [robot.frame_id(e) for e in effectors]
    knots = q.shape[0]
    bias = np.zeros((knots, index.size))
    jac = np.zeros((knots, len(frames), 6, index.size))
    for t in range(knots):
        tau = pin.rnea(model, data, q[t], v[t], a[t])
        bias[t] = tau[6:][index]
        pin.computeJointJacobians(model, data, q[t])
        pin.updateFramePlacements(model, data)
        for k, fid in enumerate(frames):
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            jac[t, k] = J[:, 6:][:, index]
    limit = scale * robot.tau_max[index]
    return TorqueLimitRows(tuple(effectors), index, bias, jac, -limit, limit.copy())
