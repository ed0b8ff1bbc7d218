r"""Torque limits on the recovered torques, a hard inequality.

With τ = T x + t_0 (actuated EoM rows, see ``floating_base``):

    −τ_max − t_0 <= T x <= τ_max − t_0.

``scale`` (default 1) shrinks the bound slightly below the actuator limit so the
simulator clamp never acts.
"""

from __future__ import annotations

import numpy as np

from kd_feedback.hid.base import Constraint
from kd_feedback.hid.floating_base import torque_map
from kd_feedback.hid.layout import VariableLayout
from kd_feedback.hid.state import DynamicsState


class TorqueLimits(Constraint):
    """|τ_j| <= scale τ_max,j for every actuated joint."""

    name = "torque_limits"

    def __init__(self, tau_max: np.ndarray, scale: float = 1.0) -> None:
        self.tau_max = np.asarray(tau_max, dtype=float) * scale
        self._buffers: dict[tuple, tuple[np.ndarray, ...]] = {}

    def num_inequalities(self, layout: VariableLayout) -> int:
        return int(self.tau_max.shape[0])

    def compute_qp_inequalities(
        self, state: DynamicsState, layout: VariableLayout
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.tau_max.shape[0]
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            buffers = (np.zeros((n, layout.nx)), np.zeros(n), np.zeros(n), np.zeros(n))
            self._buffers[layout.key] = buffers
        T, t0, lo, hi = buffers
        torque_map(state, layout, T, t0)
        np.subtract(-self.tau_max, t0, out=lo)
        np.subtract(self.tau_max, t0, out=hi)
        return T, lo, hi

    def fill_qp_inequalities(
        self, state: DynamicsState, layout: VariableLayout, C: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> None:
        """The same rows written straight into the cascade's views (no buffer copy)."""
        nv = layout.nv
        C[:, :nv] = state.M[6:]
        np.negative(layout.Jc[:, 6:].T, out=C[:, nv:])
        t0 = state.nle[6:]
        np.add(self.tau_max, t0, out=lo)
        np.negative(lo, out=lo)
        np.subtract(self.tau_max, t0, out=hi)
