r"""Decision variables of the inverse dynamics for one contact configuration.

x = [q̈ (nv); λ_1; ...; λ_C] with, per stance effector c (in the given order),
λ_c = f_c (3, world frame, at the effector frame origin) for a point contact and
λ_c = [f_c; τ_c] (6, world axes, torque about the effector frame origin) for a flat
contact. Swing effectors have no force variable: their commanded force is zero by
construction.

``VariableLayout.update(state)`` stacks the contact Jacobian J_c (nλ, nv) and bias
J̇_c q̇ (nλ,) once per tick; the constraints and tasks read them from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kd_core.errors import KdError
from kd_feedback.hid.state import DynamicsState


@dataclass(frozen=True)
class Contact:
    """A stance effector of the current tick.

    Attributes:
        effector: effector name of the robot model.
        kind: ``"point"`` (3D force) or ``"flat"`` (6D wrench, CoP constrained).
        rotation: (3, 3) contact frame in the world; column 2 is the surface normal
            (pointing into the robot), columns 0, 1 span the tangent plane.
        friction: Coulomb coefficient μ > 0.
        half_size: (2,) sole half-lengths along the contact frame x, y [m] (flat only).
        max_normal_force: upper bound of the normal force [N] (used to blend touch-downs).
        min_normal_force: lower bound of the normal force [N] (>= 0, unilateral contact).
    """

    effector: str
    kind: str = "point"
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    friction: float = 0.7
    half_size: tuple[float, float] = (0.0, 0.0)
    max_normal_force: float = 1e6
    min_normal_force: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("point", "flat"):
            raise KdError(f"contact {self.effector!r}: kind={self.kind!r}; valid: 'point', 'flat'")
        if not self.friction > 0.0:
            raise KdError(f"contact {self.effector!r}: friction={self.friction} must be > 0")
        if not 0.0 <= self.min_normal_force <= self.max_normal_force:
            raise KdError(
                f"contact {self.effector!r}: need 0 <= min_normal_force={self.min_normal_force} "
                f"<= max_normal_force={self.max_normal_force}"
            )

    @property
    def dimension(self) -> int:
        return 3 if self.kind == "point" else 6


class VariableLayout:
    """Index bookkeeping and stacked contact Jacobian for one contact configuration."""

    def __init__(self, nv: int, stance: tuple[str, ...], kinds: tuple[str, ...], swing: tuple[str, ...]):
        self.nv = nv
        self.stance = stance
        self.kinds = kinds
        self.swing = swing
        self.force_slices: dict[str, slice] = {}
        start = nv
        for name, kind in zip(stance, kinds):
            dim = 3 if kind == "point" else 6
            self.force_slices[name] = slice(start, start + dim)
            start += dim
        self.nx = start
        self.n_force = start - nv
        self.Jc = np.zeros((self.n_force, nv))  # stacked contact Jacobian
        self.dJc_v = np.zeros(self.n_force)  # stacked J̇_c q̇
        self._rows = [
            (name, self.force_rows(name), 3 if kind == "point" else 6) for name, kind in zip(stance, kinds)
        ]

    @property
    def key(self) -> tuple:
        return (self.stance, self.kinds, self.swing)

    def force_rows(self, effector: str) -> slice:
        """Rows of J_c (and entries of λ) of a stance effector, counted from 0."""
        s = self.force_slices[effector]
        return slice(s.start - self.nv, s.stop - self.nv)

    def update(self, state: DynamicsState) -> None:
        for name, rows, dim in self._rows:
            self.Jc[rows] = state.jacobian(name)[:dim]
            self.dJc_v[rows] = state.bias_acceleration(name)[:dim]

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q̈, λ) views of a solution vector."""
        return x[: self.nv], x[self.nv :]
