r"""Base orientation tracking (rank 2, thesis Table 1 "base orientation control task").

The free-flyer angular acceleration is q̈[3:6] (base frame). With the measured base
rotation R, the reference R_d, ω_d, ω̇_d (world), and e = log₃(R_d Rᵀ) (world):

    q̈[3:6] = Rᵀ (ω̇_d + K_p e + K_d (ω_d − R ω)),   ω = q̇[3:6].

(The ω × term of the frame change is dropped: it is second order in the error.)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kd_feedback.hid.base import Task
from kd_feedback.hid.layout import VariableLayout
from kd_feedback.hid.state import DynamicsState


def _quaternion_to_rotation(quaternion: np.ndarray) -> np.ndarray:
    x, y, z, w = quaternion
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


_ANGULAR = np.arange(3, 6)


class BaseOrientationTask(Task):
    """PD tracking of the base orientation, 3 rows on the base angular acceleration."""

    name = "base_orientation"
    constant_hessian = True

    def __init__(self, weight: float = 0.3, kp: float = 100.0, kd: float = 20.0) -> None:
        super().__init__(weight)
        self.kp = float(kp)
        self.kd = float(kd)
        self.rotation = np.eye(3)
        self.angular_velocity = np.zeros(3)
        self.angular_acceleration = np.zeros(3)
        self._buffers: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def set_reference(
        self, rotation: np.ndarray, angular_velocity: np.ndarray, angular_acceleration: np.ndarray
    ) -> None:
        """R_d (3, 3), ω_d (3,) [rad/s], ω̇_d (3,) [rad/s²], world frame."""
        self.rotation = rotation
        self.angular_velocity = angular_velocity
        self.angular_acceleration = angular_acceleration

    def _get(self, layout: VariableLayout) -> tuple[np.ndarray, np.ndarray]:
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            J = np.zeros((3, layout.nx))
            J[:, 3:6] = np.eye(3)
            buffers = (J, np.zeros(3))
            self._buffers[layout.key] = buffers
        return buffers

    def dimension(self, layout: VariableLayout) -> int:
        return 3

    def compute_error(self, state: DynamicsState, layout: VariableLayout, x: np.ndarray) -> np.ndarray:
        return x[3:6] - self.compute_target(state, layout)

    def orientation_error(self, state: DynamicsState) -> np.ndarray:
        """e = log₃(R_d Rᵀ) [rad], world frame."""
        R = _quaternion_to_rotation(state.q[3:7])
        return pin.log3(self.rotation @ R.T)

    def add_qp_objective(
        self, state: DynamicsState, layout: VariableLayout, H: np.ndarray, g: np.ndarray
    ) -> None:
        """J selects q̈[3:6]: H gets w on that diagonal block, g gets −w b."""
        H[_ANGULAR, _ANGULAR] += self.weight
        self.add_qp_gradient(state, layout, g)

    def add_qp_gradient(self, state: DynamicsState, layout: VariableLayout, g: np.ndarray) -> None:
        g[3:6] -= self.weight * self.compute_target(state, layout)

    def compute_jacobian(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        return self._get(layout)[0]

    def compute_target(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        _, b = self._get(layout)
        R = state.base_rotation
        world = self.kp * pin.log3(self.rotation @ R.T)
        world += self.angular_acceleration
        world += self.kd * self.angular_velocity
        # Rᵀ(ω̇_d + K_p e + K_d (ω_d − R ω)) = Rᵀ(ω̇_d + K_p e + K_d ω_d) − K_d ω
        np.dot(R.T, world, out=b)
        b -= self.kd * state.v[3:6]
        return b
