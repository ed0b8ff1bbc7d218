r"""Stance effectors do not accelerate (rank 1, thesis Table 1).

For the stacked stance Jacobian J_c (point: 3 linear rows, flat: 6 rows):

    J_c q̈ + J̇_c q̇ = −K_v J_c q̇.

The right-hand side is a Baumgarte-style drift correction: a contact that slips
(velocity J_c q̇ ≠ 0, e.g. after an impact or from the simulator's soft contacts)
is commanded a decelerating acceleration with rate K_v [1/s] instead of keeping
its velocity. No position term is used: pulling the foot back to an anchor would
fight the simulator's contact penetration; a velocity term cannot. K_v = 0 gives
the textbook J_c q̈ + J̇_c q̇ = 0.

It is the rank-1 *task* of the cascade: level 1 minimizes ||J_c q̈ + J̇_c q̇ + K_v J_c q̇||²
subject to the hard constraints, and level 2 keeps its optimal value.
"""

from __future__ import annotations

import numpy as np

from kd_feedback.hid.base import Task
from kd_feedback.hid.layout import VariableLayout
from kd_feedback.hid.state import DynamicsState


class StanceAccelerationTask(Task):
    """Zero acceleration of every stance effector frame, with velocity drift correction."""

    name = "stance_acceleration"

    def __init__(self, weight: float = 1.0, velocity_gain: float = 10.0) -> None:
        super().__init__(weight, rank=1)
        self.velocity_gain = float(velocity_gain)
        self._buffers: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def _get(self, layout: VariableLayout) -> tuple[np.ndarray, np.ndarray]:
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            buffers = (np.zeros((layout.n_force, layout.nx)), np.zeros(layout.n_force))
            self._buffers[layout.key] = buffers
        return buffers

    def dimension(self, layout: VariableLayout) -> int:
        return layout.n_force

    def compute_jacobian(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        J, _ = self._get(layout)
        J[:, : layout.nv] = layout.Jc
        return J

    def compute_target(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        _, b = self._get(layout)
        np.dot(layout.Jc, state.v, out=b)
        b *= -self.velocity_gain
        b -= layout.dJc_v
        return b
