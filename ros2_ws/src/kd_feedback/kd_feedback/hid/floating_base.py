r"""Unactuated (floating-base) rows of the equations of motion, a hard equality.

M(q) q̈ + n(q, q̇) = Sᵀ τ + J_cᵀ λ  (whole-body dynamics, thesis Fig. 32 process model);
its first six rows carry no actuator (S = [0 I]) and must hold for any torque:

    [M_u  −J_{c,u}ᵀ] x = −n_u,   M_u = M[0:6, :], J_{c,u} = J_c[:, 0:6].

The actuated rows then give the torques (``recover_torques``):
τ = M_a q̈ + n_a − J_{c,a}ᵀ λ, which is affine in x: τ = T x + t_0.
"""

from __future__ import annotations

import numpy as np

from kd_feedback.hid.base import Constraint
from kd_feedback.hid.layout import VariableLayout
from kd_feedback.hid.state import DynamicsState


class FloatingBaseDynamics(Constraint):
    """The six unactuated rows of the EoM (always enforced, every level)."""

    name = "floating_base_dynamics"
    rank = 0

    def __init__(self) -> None:
        self._buffers: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def num_equalities(self, layout: VariableLayout) -> int:
        return 6

    def compute_qp_equalities(
        self, state: DynamicsState, layout: VariableLayout
    ) -> tuple[np.ndarray, np.ndarray]:
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            buffers = (np.zeros((6, layout.nx)), np.zeros(6))
            self._buffers[layout.key] = buffers
        A, b = buffers
        self.fill_qp_equalities(state, layout, A, b)
        return A, b

    def fill_qp_equalities(
        self, state: DynamicsState, layout: VariableLayout, A: np.ndarray, b: np.ndarray
    ) -> None:
        """Write the six rows into A (6, nx) and b (6,) (views of the cascade's stacked equalities)."""
        A[:, : layout.nv] = state.M[:6]
        np.negative(layout.Jc[:, :6].T, out=A[:, layout.nv :])
        np.negative(state.nle[:6], out=b)


def torque_map(state: DynamicsState, layout: VariableLayout, T: np.ndarray, t0: np.ndarray) -> None:
    """Fill T (n, nx) and t0 (n,) with τ = T x + t0 (actuated rows of the EoM)."""
    nv = layout.nv
    T[:, :nv] = state.M[6:]
    T[:, nv:] = -layout.Jc[:, 6:].T
    t0[:] = state.nle[6:]


def recover_torques(state: DynamicsState, layout: VariableLayout, x: np.ndarray) -> np.ndarray:
    """Joint torques τ = M_a q̈ + n_a − J_{c,a}ᵀ λ [N m] of a solution x."""
    qdd, lam = layout.split(x)
    return state.M[6:] @ qdd + state.nle[6:] - layout.Jc[:, 6:].T @ lam
