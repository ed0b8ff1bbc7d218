r"""A joint-space PD posture hold with quasi-static gravity feedforward.

The minimal torque source of the bridge's tests and benchmark (not the kd
stack's controller: that is the hierarchical inverse dynamics of kd_feedback).

    tau = tau_ff + K_p (q_ref - q) - K_d qdot

``tau_ff`` balances gravity at the reference posture with the feet in
contact. From the equations of motion at rest (qddot = 0, qdot = 0),

    g(q) = S^T tau + J_c(q)^T lambda,

the 6 base rows (S has zero base rows) give J_{c,b}^T lambda = g_b, solved for
the minimum-norm contact forces lambda (point feet: 3D forces; flat feet: 6D
wrenches, contact Jacobians in the LOCAL_WORLD_ALIGNED frame), and the joint
rows give tau_ff = g_j - J_{c,j}^T lambda.

Default gains scale with the torque limits: K_p = 10 tau_max [N m/rad],
K_d = 0.1 tau_max [N m s/rad] for TALOS (joint inertias from 90 kg legs down
to a gripper), and K_p = 5, K_d = 0.05 for Solo12 (2.7 N m motors).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kd_core.robots import RobotModel


def quasi_static_torques(robot: RobotModel, q: np.ndarray, effectors: list[str] | None = None) -> np.ndarray:
    """Joint torques (n,) holding ``q`` at rest on ``effectors`` (default: the feet) [N m]."""
    model = robot.model
    data = model.createData()
    names = effectors if effectors is not None else [e.name for e in robot.end_effectors if e.role == "foot"]
    gravity = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows = []
    for name in names:
        effector = robot.effector(name)
        jacobian = pin.getFrameJacobian(model, data, robot.frame_id(name), pin.LOCAL_WORLD_ALIGNED)
        rows.append(jacobian[:3] if effector.contact == "point" else jacobian)
    if not rows:
        return np.array(gravity[6:])
    J = np.vstack(rows)
    contact_forces = np.linalg.lstsq(J[:, :6].T, gravity[:6], rcond=None)[0]
    return np.array(gravity[6:] - J[:, 6:].T @ contact_forces)


def default_gains(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(K_p (n,), K_d (n,)) of the posture hold for ``robot`` (see module docstring)."""
    if robot.name == "solo12":
        return np.full(robot.num_joints, 5.0), np.full(robot.num_joints, 0.05)
    return 10.0 * robot.tau_max, 0.1 * robot.tau_max


@dataclass(frozen=True)
class PostureHold:
    """PD hold of ``q_reference`` (nq,) with feedforward ``torque_feedforward`` (n,)."""

    q_reference: np.ndarray
    torque_feedforward: np.ndarray
    kp: np.ndarray
    kd: np.ndarray

    @staticmethod
    def for_robot(robot: RobotModel, q_reference: np.ndarray | None = None) -> PostureHold:
        """Hold ``q_reference`` (default: the standing configuration) with default gains."""
        q = robot.standing_configuration() if q_reference is None else np.asarray(q_reference, dtype=float)
        kp, kd = default_gains(robot)
        return PostureHold(q.copy(), quasi_static_torques(robot, q), kp, kd)

    def compute_torques(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """tau (n,) [N m] at state (q (nq,), v (nv,))."""
        return self.torque_feedforward + self.kp * (self.q_reference[7:] - q[7:]) - self.kd * v[6:]
