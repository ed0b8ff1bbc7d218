r"""Optimal control problems with process and measurement noise (thesis (21)-(23), (36)-(39)).

A problem gives, in discrete time with N control steps (states x_0 .. x_N):

- dynamics :math:`x_{k+1} = f_k(x_k, u_k) + C_k \omega_k`, :math:`\omega_k \sim N(0, \Omega_k)`,
- measurement :math:`y_k = h_k(x_k, u_k) + D_k \gamma_k`, :math:`\gamma_k \sim N(0, \Gamma_k)`,
- cost :math:`\sum_k \ell_k(x_k, u_k) + \ell_N(x_N)`,
- optional box bounds on u and an initial estimate covariance :math:`\Sigma_0`.

``OptimalControlProblem`` is the base class: subclasses implement ``dynamics``, the costs and
their expansions; analytic Jacobians are optional (central finite differences are the
fallback, and the tests compare both).  ``linearize`` builds the ``LinearQuadraticModel``
(36)-(39) along a nominal trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_feedback.gains.covariance import covariance_factor, validate_covariance
from kd_feedback.gains.errors import InvalidPlan
from kd_feedback.gains.finite_differences import jacobian


@dataclass(frozen=True)
class CostExpansion:
    r"""Quadratic expansion (38) of a running cost at (x, u):
    :math:`q + q_x^T \delta x + r^T \delta u + \tfrac12 \delta x^T Q \delta x + \delta x^T P \delta u
    + \tfrac12 \delta u^T R \delta u`. For the final cost (39), r, P, R are empty."""

    value: float
    qx: np.ndarray  # (n,)
    qu: np.ndarray  # (m,)
    Qxx: np.ndarray  # (n, n)
    Pxu: np.ndarray  # (n, m)
    Ruu: np.ndarray  # (m, m)

    @staticmethod
    def final(value: float, qx: np.ndarray, Qxx: np.ndarray) -> CostExpansion:
        """Expansion (39) of a final cost: the state terms, empty control terms (m = 0)."""
        return CostExpansion(
            value=value, qx=qx, qu=np.zeros(0), Qxx=Qxx, Pxu=np.zeros((len(qx), 0)), Ruu=np.zeros((0, 0))
        )


@dataclass(frozen=True)
class LinearQuadraticModel:
    r"""Linear dynamics, measurement and quadratic cost along a nominal trajectory, (36)-(39).

    Attributes (N steps, n states, m controls, p outputs):
        A, B: (N, n, n), (N, n, m) with :math:`\delta x_{k+1} = A_k \delta x_k + B_k \delta u_k + C_k\omega_k`.
        F: (N, p, n) measurement Jacobian :math:`\partial h/\partial x` (E cancels in the estimator).
        process_factor: (N, n, nw) :math:`C_k \Omega_k^{1/2}`, so :math:`\alpha_k = W W^T`.
        measurement_factor: (N, p, ng) :math:`D_k \Gamma_k^{1/2}`.
        q: (N+1,), qx: (N+1, n), Qxx: (N+1, n, n) state terms (index N: final cost).
        qu: (N, m), Pxu: (N, n, m), Ruu: (N, m, m) control terms.
        Sigma0: (n, n) initial estimate covariance.
    """

    A: np.ndarray
    B: np.ndarray
    F: np.ndarray
    process_factor: np.ndarray
    measurement_factor: np.ndarray
    q: np.ndarray
    qx: np.ndarray
    Qxx: np.ndarray
    qu: np.ndarray
    Pxu: np.ndarray
    Ruu: np.ndarray
    Sigma0: np.ndarray

    @property
    def horizon(self) -> int:
        return int(self.A.shape[0])

    @property
    def state_dim(self) -> int:
        return int(self.A.shape[1])

    @property
    def control_dim(self) -> int:
        return int(self.B.shape[2])

    def validate(self) -> None:
        """Raise ``InvalidPlan`` naming the first array with a wrong shape or non-finite value."""
        N, n, m = self.horizon, self.state_dim, self.control_dim
        p = self.F.shape[1]
        expected = {
            "A": (N, n, n), "B": (N, n, m), "F": (N, p, n),
            "process_factor": (N, n, self.process_factor.shape[2]),
            "measurement_factor": (N, p, self.measurement_factor.shape[2]),
            "q": (N + 1,), "qx": (N + 1, n), "Qxx": (N + 1, n, n),
            "qu": (N, m), "Pxu": (N, n, m), "Ruu": (N, m, m), "Sigma0": (n, n),
        }  # fmt: skip
        for name, shape in expected.items():
            value = getattr(self, name)
            if value.shape != shape:
                raise InvalidPlan(f"linear-quadratic model: {name} has shape {value.shape}, expected {shape}")
            if not np.all(np.isfinite(value)):
                raise InvalidPlan(f"linear-quadratic model: {name} holds NaN or inf")


class OptimalControlProblem:
    r"""Base class of a nonlinear stochastic optimal control problem (see the module docstring).

    Subclasses set ``state_dim``, ``control_dim``, ``horizon``, ``x0`` and implement
    ``dynamics``, ``running_cost``, ``running_cost_expansion``, ``final_cost``,
    ``final_cost_expansion``, ``process_noise`` and ``measurement_noise``. Override
    ``dynamics_jacobians`` / ``measurement_jacobian`` with analytic versions when available.
    """

    state_dim: int
    control_dim: int
    horizon: int
    x0: np.ndarray
    #: optional (m,) lower and upper control bounds; None = unbounded
    control_lower: np.ndarray | None = None
    control_upper: np.ndarray | None = None

    # --- model -------------------------------------------------------------------------------
    def dynamics(self, k: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def dynamics_jacobians(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) = (df/dx, df/du) at (x, u); default: central finite differences."""
        return self.dynamics_jacobians_fd(k, x, u)

    def dynamics_jacobians_fd(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        A = jacobian(lambda y: self.dynamics(k, y, u), x)
        B = jacobian(lambda v: self.dynamics(k, x, v), u)
        return A, B

    def measurement(self, k: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """h_k(x, u); default: the full state is measured (thesis Figs. 31-32)."""
        return np.asarray(x, dtype=float).copy()

    def measurement_jacobian(self, k: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """F = dh/dx; default: identity (matches the default ``measurement``)."""
        return np.eye(self.state_dim)

    def process_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C_k (n, nw), Omega_k (nw, nw)) of the per-step process noise."""
        raise NotImplementedError

    def measurement_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(D_k (p, ng), Gamma_k (ng, ng)) of the per-step measurement noise."""
        raise NotImplementedError

    def initial_covariance(self) -> np.ndarray:
        """Sigma_0: covariance of the initial estimation error; default zero."""
        return np.zeros((self.state_dim, self.state_dim))

    # --- cost --------------------------------------------------------------------------------
    def running_cost(self, k: int, x: np.ndarray, u: np.ndarray) -> float:
        raise NotImplementedError

    def running_cost_expansion(self, k: int, x: np.ndarray, u: np.ndarray) -> CostExpansion:
        raise NotImplementedError

    def final_cost(self, x: np.ndarray) -> float:
        raise NotImplementedError

    def final_cost_expansion(self, x: np.ndarray) -> CostExpansion:
        raise NotImplementedError

    def initial_controls(self) -> np.ndarray:
        """(N, m) controls of the first nominal; default zeros."""
        return np.zeros((self.horizon, self.control_dim))

    # --- derived -----------------------------------------------------------------------------
    def clip_controls(self, u: np.ndarray) -> np.ndarray:
        if self.control_lower is None or self.control_upper is None:
            return u
        return np.clip(u, self.control_lower, self.control_upper)

    def total_cost(self, states: np.ndarray, controls: np.ndarray) -> float:
        """Deterministic cost (23) of a trajectory: sum of running costs plus the final cost."""
        total = sum(self.running_cost(k, states[k], controls[k]) for k in range(self.horizon))
        return float(total + self.final_cost(states[self.horizon]))

    def rollout(self, controls: np.ndarray) -> np.ndarray:
        """(N+1, n) states of the open-loop, zero-noise rollout of ``controls`` from x0."""
        states = np.zeros((self.horizon + 1, self.state_dim))
        states[0] = self.x0
        for k in range(self.horizon):
            states[k + 1] = self.dynamics(k, states[k], controls[k])
        return states

    def linearize(self, states: np.ndarray, controls: np.ndarray) -> LinearQuadraticModel:
        r"""The ``LinearQuadraticModel`` (36)-(39) along (states, controls).

        Validates every covariance (``InvalidCovariance`` on a non-symmetric, non-PSD or
        wrongly sized matrix) and stores the noise as factors
        :math:`C_k \Omega_k^{1/2}`, :math:`D_k \Gamma_k^{1/2}`.
        """
        N, n, m = self.horizon, self.state_dim, self.control_dim
        A = np.zeros((N, n, n))
        B = np.zeros((N, n, m))
        F_list, pf_list, mf_list = [], [], []
        q = np.zeros(N + 1)
        qx = np.zeros((N + 1, n))
        Qxx = np.zeros((N + 1, n, n))
        qu = np.zeros((N, m))
        Pxu = np.zeros((N, n, m))
        Ruu = np.zeros((N, m, m))
        cache: dict[tuple[str, bytes], np.ndarray] = {}

        def factor(name: str, matrix: np.ndarray, dim: int) -> np.ndarray:
            # Most problems use the same covariance at every step: validate and factor it once.
            value = np.asarray(matrix, dtype=float)
            key = (name.split(" at step")[0] + str(value.shape), value.tobytes())
            if key not in cache:
                cache[key] = covariance_factor(validate_covariance(name, value, dim))
            return cache[key]

        for k in range(N):
            x, u = states[k], controls[k]
            A[k], B[k] = self.dynamics_jacobians(k, x, u)
            F_list.append(np.atleast_2d(self.measurement_jacobian(k, x, u)))
            C, Omega = self.process_noise(k, x, u)
            C = np.atleast_2d(np.asarray(C, dtype=float))
            if C.shape[0] != n:
                raise InvalidPlan(
                    f"process noise matrix C at step {k} has shape {C.shape}, expected ({n}, nw)"
                )
            pf_list.append(C @ factor(f"process noise covariance Omega at step {k}", Omega, C.shape[1]))
            D, Gamma = self.measurement_noise(k, x, u)
            D = np.atleast_2d(np.asarray(D, dtype=float))
            if D.shape[0] != F_list[-1].shape[0]:
                raise InvalidPlan(
                    f"measurement noise matrix D at step {k} has shape {D.shape}, "
                    f"expected ({F_list[-1].shape[0]}, ng)"
                )
            mf_list.append(D @ factor(f"measurement noise covariance Gamma at step {k}", Gamma, D.shape[1]))
            e = self.running_cost_expansion(k, x, u)
            q[k], qx[k], qu[k], Qxx[k], Pxu[k], Ruu[k] = e.value, e.qx, e.qu, e.Qxx, e.Pxu, e.Ruu
        e = self.final_cost_expansion(states[N])
        q[N], qx[N], Qxx[N] = e.value, e.qx, e.Qxx
        Sigma0 = validate_covariance("initial estimate covariance Sigma0", self.initial_covariance(), n)
        model = LinearQuadraticModel(
            A=A, B=B, F=np.array(F_list), process_factor=np.array(pf_list),
            measurement_factor=np.array(mf_list), q=q, qx=qx, Qxx=Qxx, qu=qu, Pxu=Pxu, Ruu=Ruu,
            Sigma0=Sigma0,
        )  # fmt: skip
        model.validate()
        return model
