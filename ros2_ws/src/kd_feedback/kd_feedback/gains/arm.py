r"""Reference problem of Sec. 5.6.1: a 2-DOF planar arm passing through three via points.

Dynamics :math:`M(q)\ddot q + C(q,\dot q)\dot q + B_f \dot q = \tau` (horizontal plane, no
external force, so the :math:`J^T\lambda` term of the thesis is zero), state
:math:`x = [q_1, q_2, \dot q_1, \dot q_2]`, explicit Euler step (36):
:math:`x_{k+1} = x_k + \Delta t\,[\dot q; M^{-1}(\tau - C\dot q - B_f\dot q)]`.

Two-link arm parameters of the iLQG literature (Li & Todorov 2004): m = (1.4, 1.0) kg,
link lengths (0.30, 0.33) m, CoM distances (0.11, 0.16) m, inertias (0.025, 0.045) kg m^2,
joint friction B_f = [[0.05, 0.025], [0.025, 0.05]] N m s. With
:math:`a_1 = I_1 + I_2 + m_2 l_1^2`, :math:`a_2 = m_2 l_1 s_2`, :math:`a_3 = I_2`:
:math:`M = [[a_1 + 2a_2\cos q_2, a_3 + a_2\cos q_2], [a_3 + a_2 \cos q_2, a_3]]`,
:math:`C\dot q = a_2 \sin q_2 [-\dot q_2(2\dot q_1 + \dot q_2), \dot q_1^2]`.

Cost of the form of Sec. 5.6.1 on the end-effector position p(q) and velocity
:math:`\dot p = J(q)\dot q` (Cartesian, 4D):

.. math::
    \mathcal J = \sum_k \tfrac12 r \|\tau_k\|^2 \Delta t
    + \sum_{i=1}^{3} \tfrac12 \|[p; \dot p](x_{k_i}) - x_i\|^2_{W_{via}}
    + \tfrac12 \|[p;\dot p](x_N) - x_{goal}\|^2_{W_f}

The quadratic expansion is Gauss-Newton (:math:`\Phi^T W \Phi` with :math:`\Phi = \partial[p;\dot p]/\partial x`;
the gradient is exact). Noise as in Sec. 5.6.1: additive process noise on the whole state,
:math:`dx = f dt + d\omega`, so :math:`C_k = \sqrt{\Delta t} I_4` (36), :math:`\Omega = \omega I_4`; full-state
measurement y = x + γ with per-step covariance :math:`\Gamma = \gamma I_4`; initial estimate
covariance :math:`\Sigma_0 = \varsigma_0 I_4`.

Measured noise trends (Algorithm 2 iterated on this nonlinear problem, nominal re-optimized at
every level; ``scripts/bench/gains.py``, pinned by ``tests/unit/kd_feedback/test_gains_arm.py``):

(gain norm at a via point = peak of ||L_k||_F on its approach segment, ``gain_norms_at_viapoints``)

- process noise, sigma = 1: the gains at the three via points rise strictly with omega
  (first via point +41 % exact, +34 % first order from omega = 0 to 2e-3; omega = 1e-2 breaks
  down with sigma_max ~ 0.3-0.45), as in Fig. 34 (centre);
- measurement noise (omega = 1e-3): for sigma = 0 the gains do not change at all (separation);
  for sigma = 1 they *rise* weakly (~0.1 %) until breakdown at Gamma ~ 1e-3; for sigma = -1 they
  also rise (~0.5 % up to Gamma = 1e-2); with omega = 0 and Sigma_0 > 0 they do not move (Sigma
  decays in a few steps, so beta = K D Gamma D^T K^T vanishes). The thesis's "higher measurement
  noise, lower gains" (Fig. 34 right) is not reproduced at the via points in any regime measured.
  The direct beta term stays below 1 % of the process term sigma r_x^T alpha r_x, which grows
  because the x-x_hat coupling blocks of S make the x rows r_x grow as the estimate degrades
  (``diagnostics``). Control weight 10 (instead of the iLQG literature's 1e-2) keeps the control
  cost comparable to B^T S B; with cheap control the gains are nearly dead-beat and insensitive
  to any noise.
"""

from __future__ import annotations

import numpy as np

from kd_feedback.gains.isotropic_noise import IsotropicNoiseProblem
from kd_feedback.gains.problem import CostExpansion

LINK_LENGTHS = (0.30, 0.33)
COM_DISTANCES = (0.11, 0.16)
MASSES = (1.4, 1.0)
INERTIAS = (0.025, 0.045)
FRICTION = np.array([[0.05, 0.025], [0.025, 0.05]])


def forward_kinematics(q: np.ndarray) -> np.ndarray:
    """End-effector position (2,) [m] of joint angles q (2,) [rad]."""
    l1, l2 = LINK_LENGTHS
    return np.array(
        [l1 * np.cos(q[0]) + l2 * np.cos(q[0] + q[1]), l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1])]
    )


def end_effector_jacobian(q: np.ndarray) -> np.ndarray:
    """(2, 2) Jacobian dp/dq."""
    l1, l2 = LINK_LENGTHS
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def task_state(x: np.ndarray) -> np.ndarray:
    """[p (2); p_dot (2)] of the arm state x."""
    return np.concatenate([forward_kinematics(x[:2]), end_effector_jacobian(x[:2]) @ x[2:]])


def task_jacobian(x: np.ndarray) -> np.ndarray:
    r"""(4, 4) :math:`\Phi = \partial [p; \dot p] / \partial x`."""
    l1, l2 = LINK_LENGTHS
    q, dq = x[:2], x[2:]
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    w = dq[0] + dq[1]
    J = end_effector_jacobian(q)
    dpdot_dq = np.array(
        [[-l1 * c1 * dq[0] - l2 * c12 * w, -l2 * c12 * w], [-l1 * s1 * dq[0] - l2 * s12 * w, -l2 * s12 * w]]
    )
    out = np.zeros((4, 4))
    out[:2, :2] = J
    out[2:, :2] = dpdot_dq
    out[2:, 2:] = J
    return out


class TwoLinkArmProblem(IsotropicNoiseProblem):
    """The via-point task of Fig. 34 (see the module docstring).

    Args:
        process_noise: omega, intensity of the state noise d omega (Omega = omega I_4, per second).
        measurement_noise: gamma, per-step measurement covariance (Gamma = gamma I_4).
        initial_covariance: varsigma_0, initial estimation covariance (Sigma_0 = varsigma_0 I_4).
        duration_sec, dt: horizon [s] and step [s].
        q_start: (2,) initial joint angles [rad] (at rest).
        via_configurations: joint angles whose end-effector positions are the via points, and the
            goal (last entry); via points are spread evenly in time, the goal is at the end.
        via_weight, via_velocity_weight, goal_weight, goal_velocity_weight, control_weight: cost weights.
    """

    state_dim = 4
    control_dim = 2

    def __init__(
        self,
        process_noise: float = 0.0,
        measurement_noise: float = 0.0,
        initial_covariance: float = 0.0,
        duration_sec: float = 1.0,
        dt: float = 0.01,
        q_start: tuple[float, float] = (0.3, 1.9),
        via_configurations: tuple[tuple[float, float], ...] = (
            (0.55, 1.5),
            (0.9, 1.75),
            (1.15, 1.3),
            (1.5, 1.6),
        ),
        via_weight: float = 2e4,
        via_velocity_weight: float = 0.0,
        goal_weight: float = 2e4,
        goal_velocity_weight: float = 2e2,
        control_weight: float = 10.0,
    ) -> None:
        self.set_noise_levels(process_noise, measurement_noise, initial_covariance)
        if dt <= 0.0 or duration_sec <= dt:
            raise ValueError(f"need 0 < dt={dt} < duration_sec={duration_sec}")
        self.dt = float(dt)
        self.horizon = int(round(duration_sec / dt))
        self.x0 = np.array([q_start[0], q_start[1], 0.0, 0.0])
        targets = [forward_kinematics(np.array(c)) for c in via_configurations]
        n_via = len(targets) - 1
        self.via_knots = tuple(int(round(self.horizon * (i + 1) / (n_via + 1))) for i in range(n_via))
        self.via_targets = tuple(np.concatenate([t, np.zeros(2)]) for t in targets[:-1])
        self.goal = np.concatenate([targets[-1], np.zeros(2)])
        self.W_via = np.diag([via_weight, via_weight, via_velocity_weight, via_velocity_weight])
        self.W_goal = np.diag([goal_weight, goal_weight, goal_velocity_weight, goal_velocity_weight])
        self.control_weight = float(control_weight)
        a1 = INERTIAS[0] + INERTIAS[1] + MASSES[1] * LINK_LENGTHS[0] ** 2
        a2 = MASSES[1] * LINK_LENGTHS[0] * COM_DISTANCES[1]
        a3 = INERTIAS[1]
        self._a = (a1, a2, a3)

    # --- dynamics ----------------------------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        a1, a2, a3 = self._a
        c2 = np.cos(q[1])
        return np.array([[a1 + 2 * a2 * c2, a3 + a2 * c2], [a3 + a2 * c2, a3]])

    def _acceleration(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a2 = self._a[1]
        q, dq = x[:2], x[2:]
        coriolis = a2 * np.sin(q[1]) * np.array([-dq[1] * (2 * dq[0] + dq[1]), dq[0] ** 2])
        M = self.mass_matrix(q)
        Minv = np.linalg.inv(M)
        return Minv @ (u - coriolis - FRICTION @ dq), M, Minv

    def dynamics(self, k: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        ddq, _, _ = self._acceleration(x, u)
        return x + self.dt * np.concatenate([x[2:], ddq])

    def dynamics_jacobians(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Analytic (A, B) of the Euler step (see the module docstring)."""
        a2 = self._a[1]
        q, dq = x[:2], x[2:]
        ddq, _, Minv = self._acceleration(x, u)
        s2, c2 = np.sin(q[1]), np.cos(q[1])
        dM_dq2 = np.array([[-2 * a2 * s2, -a2 * s2], [-a2 * s2, 0.0]])
        dc_dq2 = a2 * c2 * np.array([-dq[1] * (2 * dq[0] + dq[1]), dq[0] ** 2])
        dc_ddq = a2 * s2 * np.array([[-2 * dq[1], -2 * dq[0] - 2 * dq[1]], [2 * dq[0], 0.0]])
        dddq_dq = np.zeros((2, 2))
        dddq_dq[:, 1] = Minv @ (-dc_dq2 - dM_dq2 @ ddq)
        dddq_ddq = Minv @ (-dc_ddq - FRICTION)
        A = np.eye(4)
        A[:2, 2:] += self.dt * np.eye(2)
        A[2:, :2] += self.dt * dddq_dq
        A[2:, 2:] += self.dt * dddq_ddq
        B = np.zeros((4, 2))
        B[2:] = self.dt * Minv
        return A, B

    def process_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.sqrt(self.dt) * np.eye(4), self.omega * np.eye(4)

    # --- cost --------------------------------------------------------------------------------
    def _target(self, k: int) -> tuple[np.ndarray, np.ndarray] | None:
        if k in self.via_knots:
            return self.via_targets[self.via_knots.index(k)], self.W_via
        return None

    def running_cost(self, k: int, x: np.ndarray, u: np.ndarray) -> float:
        value = 0.5 * self.control_weight * float(u @ u) * self.dt
        target = self._target(k)
        if target is not None:
            e = task_state(x) - target[0]
            value += 0.5 * float(e @ target[1] @ e)
        return value

    def running_cost_expansion(self, k: int, x: np.ndarray, u: np.ndarray) -> CostExpansion:
        r = self.control_weight * self.dt
        qx = np.zeros(4)
        Qxx = np.zeros((4, 4))
        target = self._target(k)
        if target is not None:
            e = task_state(x) - target[0]
            Phi = task_jacobian(x)
            qx = Phi.T @ target[1] @ e
            Qxx = Phi.T @ target[1] @ Phi
        return CostExpansion(
            value=self.running_cost(k, x, u),
            qx=qx,
            qu=r * u,
            Qxx=Qxx,
            Pxu=np.zeros((4, 2)),
            Ruu=r * np.eye(2),
        )

    def final_cost(self, x: np.ndarray) -> float:
        e = task_state(x) - self.goal
        return 0.5 * float(e @ self.W_goal @ e)

    def final_cost_expansion(self, x: np.ndarray) -> CostExpansion:
        e = task_state(x) - self.goal
        Phi = task_jacobian(x)
        return CostExpansion.final(self.final_cost(x), Phi.T @ self.W_goal @ e, Phi.T @ self.W_goal @ Phi)

    def gain_norms_at_viapoints(self, L: np.ndarray) -> list[float]:
        r"""Gain norm at each via point and at the goal: :math:`\max_k \|L_k\|_F` over the approach
        segment of each target, :math:`k \in [k_{i-1}, k_i)` (the steps whose controls still act
        before the target is reached; the gains peak a few steps before it and drop right after).
        ``L``: (N, 2, 4)."""
        ends = [*self.via_knots, self.horizon]
        starts = [0, *self.via_knots]
        norms = np.linalg.norm(L, axis=(1, 2))
        return [float(np.max(norms[a:b])) for a, b in zip(starts, ends)]
