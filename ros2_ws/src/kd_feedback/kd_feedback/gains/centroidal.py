r"""Centroidal gains (Fig. 31): K_lambda and K_h along a motion plan.

Process model f_dyn: the discrete centroidal dynamics (4b) with the plan's timesteps
:math:`\Delta_k = t_{k+1} - t_k` and centers of pressure :math:`c_e`. The wrench
:math:`\lambda_{k+1}` of knot k+1 acts over :math:`(t_k, t_{k+1}]`:

.. math::
    l_{k+1} = l_k + (m g + \textstyle\sum_e f_e)\Delta_k,\quad
    r_{k+1} = r_k + l_{k+1}\Delta_k / m,\quad
    k_{k+1} = k_k + (\textstyle\sum_e (c_e - r_{k+1}) \times f_e + \tau_e)\Delta_k .

State h = (r, l, k) (9); control :math:`u_k = \lambda_{k+1}` = [f_e (3), τ_e (3)] per effector
in ``plan.effectors`` order (6E). Columns of effectors inactive at knot k+1, and the torque
columns of point contacts, are zero in B, so their gains are exactly zero. Jacobians, with
:math:`F = \sum_e f_e` over active effectors and :math:`[a]_\times b = a \times b`:

.. math::
    \partial r'/\partial(r, l) = (I, \tfrac{\Delta}{m} I),\;
    \partial k'/\partial r = \Delta [F]_\times,\; \partial k'/\partial l = \tfrac{\Delta^2}{m}[F]_\times,\\
    \partial l'/\partial f_e = \Delta I,\; \partial r'/\partial f_e = \tfrac{\Delta^2}{m} I,\;
    \partial k'/\partial f_e = \Delta [c_e - r']_\times + \tfrac{\Delta^3}{m}[F]_\times,\;
    \partial k'/\partial \tau_e = \Delta I .

Cost (38) around the plan: :math:`\Delta_k(\tfrac12 \delta h^T Q \delta h + \tfrac12 \delta\lambda^T R\,\delta\lambda)`,
final :math:`\tfrac12 \delta h^T Q_N \delta h` (weights in ``GainSettings``). Measurement
y = h + γ (Fig. 31). Process noise :math:`C_k = \sqrt{\Delta_k} I_9`.

Outputs, time-indexed on the plan's knots: ``K_lambda[j]`` (6E, 9) corrects the wrench of knot j,
:math:`\delta\lambda_j = K_\lambda[j]\,\delta h` (the backward-pass gain :math:`L_{j-1}`, which maps the
error at knot j-1 to :math:`\lambda_j`; ``K_lambda[0] = L_0`` masked to the effectors active at
knot 0), and ``K_h[j]`` (6, 9) = the momentum-rate control matrix
:math:`\partial[\dot l; \dot k]/\partial\lambda = [[I, 0], [[c_e - r_j]_\times, I]]_e` at knot j times
``K_lambda[j]`` (Fig. 31: force gain pre-multiplied by the control transition matrix).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_core.plan import MotionPlan
from kd_core.robots import RobotModel
from kd_feedback.gains.problem import CostExpansion, OptimalControlProblem
from kd_feedback.gains.settings import GainSettings

GRAVITY = np.array([0.0, 0.0, -9.81])


def skew(a: np.ndarray) -> np.ndarray:
    """[a]x with [a]x b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def wrench_mask(plan: MotionPlan, robot: RobotModel, knot: int) -> np.ndarray:
    """(6E,) bool: wrench components that are controls at ``knot`` (active; torques of flat contacts)."""
    mask = np.zeros(6 * len(plan.effectors), dtype=bool)
    for e, name in enumerate(plan.effectors):
        if plan.contact_active[knot, e]:
            mask[6 * e : 6 * e + 3] = True
            if robot.effector(name).contact == "flat":
                mask[6 * e + 3 : 6 * e + 6] = True
    return mask


def momentum_rate_matrix(
    plan: MotionPlan, robot: RobotModel, knot: int, com: np.ndarray | None = None
) -> np.ndarray:
    r"""(6, 6E) :math:`\partial [\dot l; \dot k] / \partial \lambda` of (3)-(4b) at ``knot`` (masked)."""
    r = plan.com[knot] if com is None else com
    E = len(plan.effectors)
    out = np.zeros((6, 6 * E))
    for e in range(E):
        out[:3, 6 * e : 6 * e + 3] = np.eye(3)
        out[3:, 6 * e : 6 * e + 3] = skew(plan.cops[knot, e] - r)
        out[3:, 6 * e + 3 : 6 * e + 6] = np.eye(3)
    return out * wrench_mask(plan, robot, knot)[None, :]


@dataclass(frozen=True)
class CentroidalScales:
    """Characteristic scales (see ``settings``): r0 [m], l0 [kg m/s], k0 [kg m^2/s], f0 [N], tau0 [N m]."""

    r0: float
    l0: float
    k0: float
    f0: float
    tau0: float

    @staticmethod
    def of(mass: float, settings: GainSettings) -> CentroidalScales:
        l0 = mass * settings.velocity_scale_mps
        f0 = mass * 9.81
        return CentroidalScales(
            r0=settings.com_scale_m,
            l0=l0,
            k0=l0 * settings.lever_arm_m,
            f0=f0,
            tau0=f0 * settings.lever_arm_m,
        )

    def state_variances(self) -> np.ndarray:
        return np.repeat([self.r0**2, self.l0**2, self.k0**2], 3)


class CentroidalProblem(OptimalControlProblem):
    """The tracking problem of Fig. 31 along ``plan`` (see the module docstring)."""

    state_dim = 9

    def __init__(self, plan: MotionPlan, robot: RobotModel, settings: GainSettings) -> None:
        self.plan = plan
        self.robot = robot
        self.settings = settings
        self.mass = float(robot.mass)
        self.horizon = plan.num_knots - 1
        self.control_dim = 6 * len(plan.effectors)
        self.dt = np.diff(plan.times)
        self.states = np.hstack([plan.com, plan.lmom, plan.amom])  # (N, 9)
        wrenches = np.concatenate([plan.forces, plan.torques], axis=2)  # (N, E, 6)
        self.wrenches = wrenches.reshape(plan.num_knots, -1)  # (N, 6E)
        self.controls = self.wrenches[1:]  # u_k = lambda_{k+1}
        self.masks = np.array([wrench_mask(plan, robot, j) for j in range(plan.num_knots)])
        self.x0 = self.states[0].copy()
        sc = CentroidalScales.of(self.mass, settings)
        self.scales = sc
        self.Q = np.diag(
            np.repeat(
                [
                    settings.com_weight / sc.r0**2,
                    settings.lmom_weight / sc.l0**2,
                    settings.amom_weight / sc.k0**2,
                ],
                3,
            )
        )
        per_effector = np.concatenate(
            [np.full(3, settings.force_weight / sc.f0**2), np.full(3, settings.torque_weight / sc.tau0**2)]
        )
        self.R = np.diag(np.tile(per_effector, len(plan.effectors)))
        self.Omega = settings.process_noise * np.diag(sc.state_variances())
        self.Gamma = settings.measurement_noise * np.diag(sc.state_variances())
        self.Sigma0 = settings.initial_covariance * np.diag(sc.state_variances())

    # --- (4b) --------------------------------------------------------------------------------
    def dynamics(self, k: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        dt, m = self.dt[k], self.mass
        w = (u * self.masks[k + 1]).reshape(-1, 6)
        cops = self.plan.cops[k + 1]
        l_next = x[3:6] + (m * GRAVITY + w[:, :3].sum(axis=0)) * dt
        r_next = x[0:3] + l_next * dt / m
        torque = np.cross(cops - r_next, w[:, :3]).sum(axis=0) + w[:, 3:].sum(axis=0)
        k_next = x[6:9] + torque * dt
        return np.concatenate([r_next, l_next, k_next])

    def dynamics_jacobians(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Analytic (A, B) of (4b), see the module docstring."""
        dt, m = self.dt[k], self.mass
        mask = self.masks[k + 1]
        w = (u * mask).reshape(-1, 6)
        F = w[:, :3].sum(axis=0)
        l_next = x[3:6] + (m * GRAVITY + F) * dt
        r_next = x[0:3] + l_next * dt / m
        I3 = np.eye(3)
        A = np.eye(9)
        A[0:3, 3:6] = dt / m * I3
        A[6:9, 0:3] = dt * skew(F)
        A[6:9, 3:6] = dt**2 / m * skew(F)
        B = np.zeros((9, self.control_dim))
        for e in range(len(self.plan.effectors)):
            c = self.plan.cops[k + 1, e]
            cols = slice(6 * e, 6 * e + 3)
            B[0:3, cols] = dt**2 / m * I3
            B[3:6, cols] = dt * I3
            B[6:9, cols] = dt * skew(c - r_next) + dt**3 / m * skew(F)
            B[6:9, 6 * e + 3 : 6 * e + 6] = dt * I3
        return A, B * mask[None, :]

    def process_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.sqrt(self.dt[k]) * np.eye(9), self.Omega

    def measurement_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(9), self.Gamma

    def initial_covariance(self) -> np.ndarray:
        return self.Sigma0

    # --- cost (38)-(39) ----------------------------------------------------------------------
    def running_cost(self, k: int, x: np.ndarray, u: np.ndarray) -> float:
        dx, du = x - self.states[k], u - self.controls[k]
        return float(0.5 * self.dt[k] * (dx @ self.Q @ dx + du @ self.R @ du))

    def running_cost_expansion(self, k: int, x: np.ndarray, u: np.ndarray) -> CostExpansion:
        dt = self.dt[k]
        return CostExpansion(
            value=self.running_cost(k, x, u), qx=dt * self.Q @ (x - self.states[k]),
            qu=dt * self.R @ (u - self.controls[k]), Qxx=dt * self.Q, Pxu=np.zeros((9, self.control_dim)),
            Ruu=dt * self.R,
        )  # fmt: skip

    def final_cost(self, x: np.ndarray) -> float:
        dx = x - self.states[-1]
        return float(0.5 * self.settings.final_weight * dx @ self.Q @ dx)

    def final_cost_expansion(self, x: np.ndarray) -> CostExpansion:
        QN = self.settings.final_weight * self.Q
        return CostExpansion.final(self.final_cost(x), QN @ (x - self.states[-1]), QN)

    def initial_controls(self) -> np.ndarray:
        return self.controls.copy()

    # --- outputs -----------------------------------------------------------------------------
    def knot_gains(self, L: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K_lambda (N, 6E, 9), K_h (N, 6, 9)) on the plan's knots from the step gains L (N-1, 6E, 9)."""
        N = self.plan.num_knots
        K_lambda = np.zeros((N, self.control_dim, 9))
        K_lambda[1:] = L
        K_lambda[0] = L[0] if N > 1 else 0.0
        K_lambda *= self.masks[:, :, None]
        K_h = np.array([momentum_rate_matrix(self.plan, self.robot, j) @ K_lambda[j] for j in range(N)])
        return K_lambda, K_h
