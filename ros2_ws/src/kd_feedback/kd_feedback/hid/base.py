r"""The protocol shared by every task and constraint of the inverse dynamics.

Every object works on the decision vector x of a ``VariableLayout`` and on the
``DynamicsState`` of the tick:

- a **task** is the affine residual r(x) = J x − b, minimized in the least-squares
  sense with a weight w: ``compute_jacobian`` gives J, ``compute_target`` gives b,
  ``compute_error(state, layout, x)`` evaluates r(x), and ``compute_qp_objective``
  returns (H, g) of w ||J x − b||² = xᵀ H x + 2 gᵀ x + const, i.e. H = w JᵀJ,
  g = −w Jᵀ b (the cascade uses ½ xᵀ(2H)x + (2g)ᵀx, the same minimizer);
- a **constraint** provides ``compute_qp_equalities`` (A, b: A x = b) and/or
  ``compute_qp_inequalities`` (C, l, u: l <= C x <= u), and ``compute_violation``
  (largest violation of its rows at x, >= 0).

Tasks carry their references (set by the controller each tick through their own
``set_reference``) and their gains; they hold preallocated buffers so a tick does
not allocate large arrays. A task whose J depends on the layout only (a selection
of x, e.g. the posture, base orientation and force tasks) says so with
``constant_hessian = True``: the cascade then adds its H once per layout and weight
and calls only ``add_qp_gradient`` each tick.

Constraints whose rows depend on the stance contacts only (friction pyramids, CoP
boxes) derive from ``ContactRows``: rows are rebuilt when the contacts change, never
per state. ``fill_qp_inequalities`` writes the rows into views of the cascade's
stacked matrices (the default copies ``compute_qp_inequalities``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from kd_feedback.hid.layout import Contact, VariableLayout
from kd_feedback.hid.state import DynamicsState

_EMPTY2 = np.zeros((0, 0))
_EMPTY1 = np.zeros(0)


class Task(ABC):
    """A weighted least-squares objective on x (see the module docstring)."""

    name: str = "task"
    #: J (hence H = JᵀWJ) depends on the layout and ``weights`` only, not on the state.
    constant_hessian: bool = False

    def __init__(self, weight: float = 1.0, rank: int = 2) -> None:
        self.weight = float(weight)
        self.rank = rank

    @abstractmethod
    def dimension(self, layout: VariableLayout) -> int:
        """Number of rows of J in this layout (0: the task is inactive)."""

    @abstractmethod
    def compute_jacobian(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        """(rows, nx) J."""

    @abstractmethod
    def compute_target(self, state: DynamicsState, layout: VariableLayout) -> np.ndarray:
        """(rows,) b."""

    def weights(self, layout: VariableLayout) -> np.ndarray:
        """(rows,) per-row weights (default: ``weight`` on every row)."""
        cache = self.__dict__.setdefault("_weights_cache", {})
        w = cache.get(layout.key)
        if w is None or (w.size and w[0] != self.weight):
            w = np.full(self.dimension(layout), self.weight)
            cache[layout.key] = w
        return w

    def compute_error(self, state: DynamicsState, layout: VariableLayout, x: np.ndarray) -> np.ndarray:
        """Residual J x − b at x."""
        return self.compute_jacobian(state, layout) @ x - self.compute_target(state, layout)

    def add_qp_objective(
        self, state: DynamicsState, layout: VariableLayout, H: np.ndarray, g: np.ndarray
    ) -> None:
        """H += JᵀWJ, g −= JᵀWb in place (tasks with a selection-matrix J override this for speed)."""
        J = self.compute_jacobian(state, layout)
        b = self.compute_target(state, layout)
        Jw = J.T * self.weights(layout)
        H += Jw @ J
        g -= Jw @ b

    def add_qp_gradient(self, state: DynamicsState, layout: VariableLayout, g: np.ndarray) -> None:
        """g −= JᵀWb in place (the H part of ``add_qp_objective`` left out)."""
        J = self.compute_jacobian(state, layout)
        g -= (J.T * self.weights(layout)) @ self.compute_target(state, layout)

    def compute_qp_objective(
        self, state: DynamicsState, layout: VariableLayout
    ) -> tuple[np.ndarray, np.ndarray]:
        """(H, g) with w ||J x − b||² = xᵀ H x + 2 gᵀ x + const."""
        J = self.compute_jacobian(state, layout)
        b = self.compute_target(state, layout)
        Jw = J.T * self.weights(layout)
        return Jw @ J, -(Jw @ b)


class Constraint:
    """Hard rows on x (see the module docstring). Default: no rows of either kind."""

    name: str = "constraint"
    rank: int = 1

    def num_equalities(self, layout: VariableLayout) -> int:
        return 0

    def num_inequalities(self, layout: VariableLayout) -> int:
        return 0

    def compute_qp_equalities(
        self, state: DynamicsState, layout: VariableLayout
    ) -> tuple[np.ndarray, np.ndarray]:
        return _EMPTY2, _EMPTY1

    def compute_qp_inequalities(
        self, state: DynamicsState, layout: VariableLayout
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _EMPTY2, _EMPTY1, _EMPTY1

    def fill_qp_inequalities(
        self, state: DynamicsState, layout: VariableLayout, C: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> None:
        """Write the inequality rows into C, lo, hi (views of ``num_inequalities`` rows)."""
        C[:], lo[:], hi[:] = self.compute_qp_inequalities(state, layout)

    def compute_violation(self, state: DynamicsState, layout: VariableLayout, x: np.ndarray) -> float:
        """Largest violation of the rows at x (0 if all hold)."""
        worst = 0.0
        if self.num_equalities(layout):
            A, b = self.compute_qp_equalities(state, layout)
            worst = max(worst, float(np.max(np.abs(A @ x - b))))
        if self.num_inequalities(layout):
            C, lo, hi = self.compute_qp_inequalities(state, layout)
            Cx = C @ x
            worst = max(
                worst, float(np.max(np.maximum(lo - Cx, 0.0))), float(np.max(np.maximum(Cx - hi, 0.0)))
            )
        return worst


class ContactRows(Constraint, ABC):
    """Inequality rows that depend on the stance contacts only (not on the state).

    Subclasses give ``num_inequalities``, the default bounds ``lower_default`` and
    ``_fill_rows`` (the rows of one layout from ``self.contacts``); the rows are kept
    per layout and rebuilt only after ``set_contacts`` is given a different tuple.
    """

    lower_default: float = 0.0

    def __init__(self) -> None:
        self.contacts: dict[str, Contact] = {}
        self.last_contacts: tuple[Contact, ...] | None = None
        self._built: set[tuple] = set()  # layouts whose rows match the current contacts
        self._buffers: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def set_contacts(self, contacts: tuple[Contact, ...]) -> None:
        """The stance contacts of the tick (rows are rebuilt only if this is another tuple)."""
        if contacts is self.last_contacts:
            return
        self.contacts = {c.effector: c for c in contacts}
        self.last_contacts = contacts
        self._built.clear()

    @abstractmethod
    def _fill_rows(self, layout: VariableLayout, C: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """Write the rows of ``layout`` for ``self.contacts`` (C starts at zero, lo, hi at the defaults)."""

    def compute_qp_inequalities(
        self, state: DynamicsState, layout: VariableLayout
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        buffers = self._buffers.get(layout.key)
        if buffers is None:
            rows = self.num_inequalities(layout)
            buffers = (np.zeros((rows, layout.nx)), np.full(rows, self.lower_default), np.zeros(rows))
            self._buffers[layout.key] = buffers
        if layout.key not in self._built:
            self._built.add(layout.key)
            self._fill_rows(layout, *buffers)
        return buffers
