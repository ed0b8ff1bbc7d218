r"""Contact wrench tracking (rank 2, thesis Table 1 "force control task").

    (1/m) λ = (1/m) λ_ref,   λ_ref = λ_plan + K_λ δh  (thesis Fig. 31, Sec. 5.5.1)

stacked over the stance contacts in layout order (point: force, flat: force and
torque about the effector frame origin, world axes). Rows are divided by the
robot mass m so residuals are in m/s², comparable with the other tasks.
"""

from __future__ import annotations

import numpy as np

from kd_feedback.hid.base import Task
from kd_feedback.hid.layout import VariableLayout
from kd_feedback.hid.state import DynamicsState


class ContactForceTask(Task):
    """Track the reference wrench of every stance contact."""

    name = "contact_force"
    constant_hessian = True

    def __init__(self, mass: float, weight: float = 1e-2) -> None:
        super().__init__(weight)
        self.scale = 1.0 / mass
        self.reference = np.zeros(0)
        self._index: np.ndarray | None = None
        self._buffers: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def set_reference(self, wrenches: np.ndarray) -> None:
        """(n_force,) stacked reference λ_ref in layout order [N, N m]."""
        self.reference = wrenches

    def _get(self, layout: VariableLayout) -> tuple[np.ndarray, np.ndarray]:
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            J = np.zeros((layout.n_force, layout.nx))
            J[:, layout.nv :] = self.scale * np.eye(layout.n_force)
            buffers = (J, np.zeros(layout.n_force))
            self._buffers[layout.key] = buffers
        return buffers

    def dimension(self, layout: VariableLayout) -> int:
        return layout.n_force

    def add_qp_objective(
        self, state: DynamicsState, layout: VariableLayout, H: np.ndarray, g: np.ndarray
    ) -> None:
        """J = [0, I/m]: H gets w/m² on the force diagonal, g gets −(w/m) b."""
        if layout.n_force == 0:
            return
        idx = (
            np.arange(layout.nv, layout.nx)
            if self._index is None or self._index.shape[0] != layout.n_force or self._index[0] != layout.nv
            else self._index
        )
        self._index = idx
        H[idx, idx] += self.weight * self.scale**2
        self.add_qp_gradient(state, layout, g)

    def add_qp_gradient(self, state: DynamicsState, layout: VariableLayout, g: np.ndarray) -> None:
        """g −= (w/m) λ_ref/m."""
        if layout.n_force == 0:
            return
        if self.reference.shape[0] == layout.n_force:
            g[layout.nv :] -= (self.weight * self.scale * self.scale) * self.reference

    def compute_jacobian(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        return self._get(layout)[0]

    def compute_target(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        _, b = self._get(layout)
        if self.reference.shape[0] == layout.n_force:
            np.multiply(self.reference, self.scale, out=b)
        else:
            b[:] = 0.0
        return b
