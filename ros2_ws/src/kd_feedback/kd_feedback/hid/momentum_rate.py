r"""Centroidal momentum rate tracking (rank 2, thesis Table 1 "momentum rate control task").

    (1/m) (A(q) q̈ + Ȧ(q, q̇) q̇) = (1/m) ḣ_des,   ḣ = [l̇; k̇] at the CoM, world axes,

with ḣ_des = ḣ_plan + K_h δh (thesis Fig. 31), or, without gains, a PD law on the
CoM and momenta (see ``kd_feedback.controller``). The linear and angular rows carry
their own weights (``linear_weight``, ``angular_weight``).
"""

from __future__ import annotations

import numpy as np

from kd_feedback.hid.base import Task
from kd_feedback.hid.layout import VariableLayout
from kd_feedback.hid.state import DynamicsState


class MomentumRateTask(Task):
    """A q̈ + Ȧ q̇ = ḣ_des (6 rows, scaled by 1/m)."""

    name = "momentum_rate"

    def __init__(self, mass: float, linear_weight: float = 1.0, angular_weight: float = 1.0) -> None:
        super().__init__(1.0)
        self.scale = 1.0 / mass
        self.row_weights = np.array([linear_weight] * 3 + [angular_weight] * 3, dtype=float)
        self.reference = np.zeros(6)
        self._buffers: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def set_reference(self, momentum_rate: np.ndarray) -> None:
        """(6,) ḣ_des = [l̇; k̇] [N, N m]."""
        self.reference = momentum_rate

    def _get(self, layout: VariableLayout) -> tuple[np.ndarray, np.ndarray]:
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            buffers = (np.zeros((6, layout.nx)), np.zeros(6))
            self._buffers[layout.key] = buffers
        return buffers

    def add_qp_objective(
        self, state: DynamicsState, layout: VariableLayout, H: np.ndarray, g: np.ndarray
    ) -> None:
        """J = [A/m, 0]: H[:nv, :nv] += AᵀWA/m², g[:nv] −= AᵀW(ḣ_des − Ȧq̇)/m² (no (6, nx) J built)."""
        nv = layout.nv
        AtW = self._scaled_transpose(state)
        H[:nv, :nv] += AtW @ state.A
        g[:nv] -= AtW @ (self.reference - state.dA_v)

    def _scaled_transpose(self, state: DynamicsState) -> np.ndarray:
        """AᵀW/m² (nv, 6), in a buffer."""
        out = self.__dict__.get("_AtW")
        if out is None or out.shape[0] != state.nv:
            out = np.zeros((state.nv, 6))
            self._AtW = out
        np.multiply(state.A.T, self.row_weights * (self.scale * self.scale), out=out)
        return out

    def weights(self, layout: VariableLayout) -> np.ndarray:
        return self.row_weights

    def dimension(self, layout: VariableLayout) -> int:
        return 6

    def compute_jacobian(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        J, _ = self._get(layout)
        np.multiply(state.A, self.scale, out=J[:, : layout.nv])
        return J

    def compute_target(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        _, b = self._get(layout)
        np.subtract(self.reference, state.dA_v, out=b)
        b *= self.scale
        return b
