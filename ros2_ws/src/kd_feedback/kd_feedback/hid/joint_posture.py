r"""Joint acceleration (posture) tracking (rank 2, thesis Table 1 "joint acceleration control task").

    q̈_j = q̈_ref + K_p (q_ref − q_j) + K_d (q̇_ref − q̇_j) + δq̈_j,

on the actuated joints (x[6:nv]); q̈_ref, q_ref, q̇_ref come from the plan (Fig. 33)
and δq̈_j is the whole-body gain correction (K_q δx mapped to accelerations by the
controller, Sec. 5.5.2).
"""

from __future__ import annotations

import numpy as np

from kd_feedback.hid.base import Task
from kd_feedback.hid.layout import VariableLayout
from kd_feedback.hid.state import DynamicsState


class JointPostureTask(Task):
    """PD + feedforward joint acceleration reference, one row per actuated joint."""

    name = "joint_posture"
    constant_hessian = True

    def __init__(self, num_joints: int, weight: float = 0.05, kp: float = 100.0, kd: float = 20.0) -> None:
        super().__init__(weight)
        self.num_joints = num_joints
        self.kp = np.full(num_joints, float(kp))
        self.kd = np.full(num_joints, float(kd))
        self.position = np.zeros(num_joints)
        self.velocity = np.zeros(num_joints)
        self.acceleration = np.zeros(num_joints)
        self.correction = np.zeros(num_joints)
        self._buffers: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def set_reference(
        self,
        position: np.ndarray,
        velocity: np.ndarray,
        acceleration: np.ndarray,
        correction: np.ndarray | None = None,
    ) -> None:
        """q_ref [rad], q̇_ref [rad/s], q̈_ref and δq̈ [rad/s²], each (n_joints,)."""
        self.position[:] = position
        self.velocity[:] = velocity
        self.acceleration[:] = acceleration
        if correction is None:
            self.correction[:] = 0.0
        else:
            self.correction[:] = correction

    def _get(self, layout: VariableLayout) -> tuple[np.ndarray, np.ndarray]:
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            J = np.zeros((self.num_joints, layout.nx))
            J[:, 6 : layout.nv] = np.eye(self.num_joints)
            buffers = (J, np.zeros(self.num_joints))
            self._buffers[layout.key] = buffers
        return buffers

    def dimension(self, layout: VariableLayout) -> int:
        return self.num_joints

    def add_qp_objective(
        self, state: DynamicsState, layout: VariableLayout, H: np.ndarray, g: np.ndarray
    ) -> None:
        """J selects q̈[6:nv]: H gets w on that diagonal block, g gets −w b."""
        idx = self._diagonal(layout.nv)
        H[idx, idx] += self.weight
        self.add_qp_gradient(state, layout, g)

    def add_qp_gradient(self, state: DynamicsState, layout: VariableLayout, g: np.ndarray) -> None:
        g[6 : layout.nv] -= self.weight * self.compute_target(state, layout)

    def _diagonal(self, nv: int) -> np.ndarray:
        cached = self.__dict__.get("_diag")
        if cached is None or cached.shape[0] != nv - 6:
            cached = np.arange(6, nv)
            self._diag = cached
        return cached

    def compute_jacobian(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        return self._get(layout)[0]

    def compute_target(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        _, b = self._get(layout)
        b[:] = (
            self.acceleration
            + self.kp * (self.position - state.q[7:])
            + self.kd * (self.velocity - state.v[6:])
            + self.correction
        )
        return b
