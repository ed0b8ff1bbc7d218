r"""Swing effector acceleration tracking (rank 2, thesis Table 1 "swing endeffector acceleration task").

For each swing effector e with frame Jacobian J_e (LOCAL_WORLD_ALIGNED) and the
reference position p_d, velocity ṗ_d, acceleration p̈_d (world):

    J_e,lin q̈ + J̇_e,lin q̇ = p̈_d + K_p (p_d − p) + K_d (ṗ_d − ṗ),

and for flat effectors also the orientation rows with e_R = log₃(R_d Rᵀ):

    J_e,ang q̈ + J̇_e,ang q̇ = K_p e_R + K_d (0 − ω).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kd_feedback.hid.base import Task
from kd_feedback.hid.layout import VariableLayout
from kd_feedback.hid.state import DynamicsState


class SwingReference:
    """Mutable per-effector swing reference (world frame)."""

    __slots__ = ("acceleration", "position", "rotation", "velocity")

    def __init__(self) -> None:
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)
        self.acceleration = np.zeros(3)
        self.rotation: np.ndarray | None = None


class SwingAccelerationTask(Task):
    """PD + feedforward tracking of every swing effector listed in the layout."""

    name = "swing_acceleration"

    def __init__(self, kinds: dict[str, str], weight: float = 1.0, kp: float = 400.0, kd: float = 40.0):
        super().__init__(weight)
        self.kinds = kinds
        self.kp = float(kp)
        self.kd = float(kd)
        self.references = {name: SwingReference() for name in kinds}
        self._buffers: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def rows(self, effector: str) -> int:
        return 3 if self.kinds[effector] == "point" else 6

    def dimension(self, layout: VariableLayout) -> int:
        return self._get(layout)[1].shape[0]

    def _get(self, layout: VariableLayout) -> tuple[np.ndarray, np.ndarray]:
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            n = sum(self.rows(name) for name in layout.swing)
            buffers = (np.zeros((n, layout.nx)), np.zeros(n))
            self._buffers[layout.key] = buffers
        return buffers

    def add_qp_objective(
        self, state: DynamicsState, layout: VariableLayout, H: np.ndarray, g: np.ndarray
    ) -> None:
        """J = [J_e, 0] stacked: only the (nv, nv) block of H and the q̈ part of g change."""
        if not layout.swing:
            return
        nv = layout.nv
        b = self.compute_target(state, layout)
        r = 0
        for name in layout.swing:  # H += w J_eᵀJ_e, g −= w J_eᵀ b_e per effector, no stacked J
            k = self.rows(name)
            J = state.jacobian(name)[:k]
            Jw = J.T * self.weight
            H[:nv, :nv] += Jw @ J
            g[:nv] -= Jw @ b[r : r + k]
            r += k

    def compute_jacobian(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        J, _ = self._get(layout)
        r = 0
        for name in layout.swing:
            k = self.rows(name)
            J[r : r + k, : layout.nv] = state.jacobian(name)[:k]
            r += k
        return J

    def compute_target(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        _, b = self._get(layout)
        r = 0
        for name in layout.swing:
            ref = self.references[name]
            placement = state.placement(name)
            velocity = state.frame_velocity(name)
            bias = state.bias_acceleration(name)
            b[r : r + 3] = (
                ref.acceleration
                + self.kp * (ref.position - placement.translation)
                + self.kd * (ref.velocity - velocity[:3])
                - bias[:3]
            )
            if self.rows(name) == 6:
                error = np.zeros(3) if ref.rotation is None else pin.log3(ref.rotation @ placement.rotation.T)
                b[r + 3 : r + 6] = self.kp * error - self.kd * velocity[3:] - bias[3:]
            r += self.rows(name)
        return b
