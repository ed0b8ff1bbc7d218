r"""Reference problem of Sec. 5.6.2: car parking with bounded steering and acceleration.

State :math:`x = (p_x, p_y, \theta, v)` (position of the point between the back wheels [m],
heading [rad], front-wheel speed [m/s]); control :math:`u = (\alpha, a)` (front-wheel angle
[rad], front-wheel acceleration [m/s^2]). Discrete dynamics as in the thesis (and [31]):

.. math::
    f = \Delta v,\quad b = f\cos\alpha + d - \sqrt{d^2 - f^2\sin^2\alpha},\\
    p_{x,k+1} = p_x + b\cos\theta,\; p_{y,k+1} = p_y + b\sin\theta,\;
    \theta_{k+1} = \theta + \arcsin(\sin\alpha\, f/d),\; v_{k+1} = v + \Delta a .

Standard parameters of the control-limited DDP paper [31] (Tassa, Mansard, Todorov 2014):
d = 2.0 m, Δ = 0.03 s, N = 500 steps, x0 = (1, 1, 3π/2, 0), bounds α ∈ [-0.5, 0.5] rad,
a ∈ [-2, 2] m/s^2, smooth-abs :math:`\mathrm{sabs}(z, p) = \sqrt{z^2 + p^2} - p` costs:
running :math:`c_u \cdot u^2 + c_x \cdot \mathrm{sabs}(p_{xy}, (0.1, 0.1))` with
:math:`c_u = 10^{-2}(1, 0.01)`, :math:`c_x = 10^{-3}(1, 1)`; final
:math:`c_f \cdot \mathrm{sabs}(x_N, (0.01, 0.01, 0.01, 1))` with :math:`c_f = (0.1, 0.1, 1, 0.3)`
(park at the origin facing east, at rest). Expansions: exact gradients and Hessians of these
separable costs. Noise: :math:`x_{k+1} = f(x_k, u_k) + \omega_k`, :math:`\Omega = \omega I_4`
per step; measurement y = x + γ, :math:`\Gamma = \gamma I_4`; :math:`\Sigma_0 = \varsigma_0 I_4`.
"""

from __future__ import annotations

import numpy as np

from kd_feedback.gains.isotropic_noise import IsotropicNoiseProblem
from kd_feedback.gains.problem import CostExpansion

AXLE_DISTANCE = 2.0
TIMESTEP = 0.03
CONTROL_COST = 1e-2 * np.array([1.0, 0.01])
FINAL_COST = np.array([0.1, 0.1, 1.0, 0.3])
FINAL_SCALE = np.array([0.01, 0.01, 0.01, 1.0])
RUNNING_COST = 1e-3 * np.array([1.0, 1.0])
RUNNING_SCALE = np.array([0.1, 0.1])


def _sabs(z: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth absolute value, its first and second derivatives (elementwise)."""
    root = np.sqrt(z**2 + p**2)
    return root - p, z / root, p**2 / root**3


class CarParkingProblem(IsotropicNoiseProblem):
    """The car-parking task of Fig. 35-36 (see the module docstring).

    Args:
        process_noise, measurement_noise, initial_covariance: omega, gamma, varsigma_0 (per step).
        horizon: number of steps (500 in [31]); seed: of the small random initial controls.
    """

    state_dim = 4
    control_dim = 2

    def __init__(
        self,
        process_noise: float = 0.0,
        measurement_noise: float = 0.0,
        initial_covariance: float = 0.0,
        horizon: int = 500,
        seed: int = 0,
    ) -> None:
        self.set_noise_levels(process_noise, measurement_noise, initial_covariance)
        self.horizon = int(horizon)
        self.x0 = np.array([1.0, 1.0, 1.5 * np.pi, 0.0])
        self.control_lower = np.array([-0.5, -2.0])
        self.control_upper = np.array([0.5, 2.0])
        self.seed = seed

    def initial_controls(self) -> np.ndarray:
        return self.clip_controls(0.1 * np.random.default_rng(self.seed).standard_normal((self.horizon, 2)))

    def dynamics(self, k: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        d, h = AXLE_DISTANCE, TIMESTEP
        f = h * x[3]
        sa, ca = np.sin(u[0]), np.cos(u[0])
        b = d + f * ca - np.sqrt(d**2 - (f * sa) ** 2)
        dtheta = np.arcsin(sa * f / d)
        return x + np.array([b * np.cos(x[2]), b * np.sin(x[2]), dtheta, h * u[1]])

    def dynamics_jacobians(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Analytic (A, B) of the dynamics above."""
        d, h = AXLE_DISTANCE, TIMESTEP
        f = h * x[3]
        sa, ca = np.sin(u[0]), np.cos(u[0])
        root = np.sqrt(d**2 - (f * sa) ** 2)
        b = d + f * ca - root
        db_df = ca + f * sa**2 / root
        db_dalpha = -f * sa + f**2 * sa * ca / root
        arg = sa * f / d
        dasin = 1.0 / np.sqrt(1.0 - arg**2)
        dth_df = dasin * sa / d
        dth_dalpha = dasin * ca * f / d
        ct, st = np.cos(x[2]), np.sin(x[2])
        A = np.eye(4)
        A[0, 2] = -b * st
        A[1, 2] = b * ct
        A[0, 3] = db_df * h * ct
        A[1, 3] = db_df * h * st
        A[2, 3] = dth_df * h
        B = np.zeros((4, 2))
        B[0, 0] = db_dalpha * ct
        B[1, 0] = db_dalpha * st
        B[2, 0] = dth_dalpha
        B[3, 1] = h
        return A, B

    def process_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(4), self.omega * np.eye(4)

    def running_cost(self, k: int, x: np.ndarray, u: np.ndarray) -> float:
        value, _, _ = _sabs(x[:2], RUNNING_SCALE)
        return float(CONTROL_COST @ u**2 + RUNNING_COST @ value)

    def running_cost_expansion(self, k: int, x: np.ndarray, u: np.ndarray) -> CostExpansion:
        _, d1, d2 = _sabs(x[:2], RUNNING_SCALE)
        qx = np.zeros(4)
        qx[:2] = RUNNING_COST * d1
        Qxx = np.zeros((4, 4))
        Qxx[0, 0], Qxx[1, 1] = RUNNING_COST * d2
        return CostExpansion(
            value=self.running_cost(k, x, u), qx=qx, qu=2.0 * CONTROL_COST * u, Qxx=Qxx,
            Pxu=np.zeros((4, 2)), Ruu=np.diag(2.0 * CONTROL_COST),
        )  # fmt: skip

    def final_cost(self, x: np.ndarray) -> float:
        value, _, _ = _sabs(x, FINAL_SCALE)
        return float(FINAL_COST @ value)

    def final_cost_expansion(self, x: np.ndarray) -> CostExpansion:
        _, d1, d2 = _sabs(x, FINAL_SCALE)
        return CostExpansion.final(self.final_cost(x), FINAL_COST * d1, np.diag(FINAL_COST * d2))
