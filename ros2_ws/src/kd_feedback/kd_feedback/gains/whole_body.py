r"""Whole-body gains (Fig. 32): K_q along a motion plan, through pinocchio's analytic ABA derivatives.

Process model f_kin: floating-base equations of motion with joint torques, a base torque slack
and contact wrenches as controls, semi-implicit Euler over the plan's timesteps
:math:`\Delta_k`:

.. math::
    a_k = \mathrm{ABA}(q_k, v_k, \tau^{tot}_k),\quad
    \tau^{tot} = [s; \tau] + \textstyle\sum_e J_e(q)^T [f_e; \tau_e + (c_e - p_e(q))\times f_e],\\
    v_{k+1} = v_k + \Delta_k a_k,\quad q_{k+1} = q_k \oplus \Delta_k v_{k+1},

i.e. :math:`\sum_e J^{W\,T}_e [f_e; c_e\times f_e + \tau_e]` with :math:`J^W_e` the WORLD-frame
(spatial) Jacobian of the effector's body, :math:`c_e` the planned CoP (fixed in the world),
s (6) the base torque slack. The tangent
state is :math:`\delta x = [\delta q; \delta v]` with :math:`q = q^n \oplus \delta q` (pinocchio
``difference(q_plan, q)``), 2 nv. Linearization:

- :math:`\partial a/\partial q = \partial\mathrm{ABA}/\partial q + M^{-1}\partial(\sum_e J_e^T w_e)/\partial q`,
  :math:`\partial a/\partial v = \partial\mathrm{ABA}/\partial v`, :math:`\partial a/\partial \tau^{tot} = M^{-1}`
  (``computeABADerivatives``, analytic); the configuration dependence of the contact term is
  analytic too (``_contact_force_derivative``: spatial cross products of Jacobian columns).
- :math:`\delta q_{k+1} = D_0\,\delta q_k + D_1 \Delta_k \delta v_{k+1}` with
  :math:`D_0, D_1` = ``dIntegrate`` with respect to q and to the increment.

The nominal torques are those of the plan, :math:`\tau^{tot}_k = \mathrm{RNEA}(q_k, v_k, a_k)`, so the
plan's accelerations are reproduced at the linearization point whatever its wrenches.
Controls u = [τ (n_j), s (6), wrench per effector (6 each, plan order)]; inactive effectors and
the torque rows of point contacts have zero columns.

Cost (Fig. 32, :math:`\phi^{kin}_{track}` + :math:`\phi^{kin}_t`) around the plan, per second:
joint and base errors :math:`w/q_0^2, w/\dot q_0^2`; centroidal momentum and CoM errors
through their analytic derivatives (``computeCentroidalDynamicsDerivatives``, CoM Jacobian)
weighted like the centroidal problem; torques :math:`w_\tau/\tau_{max}^2`; the slack heavily
penalized, :math:`10^6 w_\tau/(m g)^2` by default; wrenches :math:`w_f/(m g)^2`. Noise
(Sec. 5.6.3.2): process and measurement noise on the position and velocity coordinates of the
selected joints (``noise_joints``), a small level elsewhere.

Output: ``K_q[j]`` (n_j, 2 nv), the joint-torque rows of the gain, :math:`\delta\tau = K_q\,\delta x`
(the gain computed at knot j, ``K_q[N-1] = K_q[N-2]``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kd_core.plan import MotionPlan
from kd_core.robots import RobotModel
from kd_feedback.gains.centroidal import CentroidalScales, wrench_mask
from kd_feedback.gains.problem import CostExpansion, OptimalControlProblem
from kd_feedback.gains.settings import GainSettings


class WholeBodyProblem(OptimalControlProblem):
    """The tracking problem of Fig. 32 along ``plan`` (see the module docstring).

    The state passed to ``dynamics`` is the tangent deviation from the plan's knot, [dq; dv]
    (2 nv): x = 0 is the plan. ``dynamics`` returns the deviation of the next state from the
    plan's next knot, so the nonlinear model and its linearization can be compared directly.
    """

    def __init__(self, plan: MotionPlan, robot: RobotModel, settings: GainSettings) -> None:
        self.plan = plan
        self.robot = robot
        self.settings = settings
        self.model = robot.model
        self.data = robot.model.createData()
        nv = robot.nv
        self.nv = nv
        self.nj = robot.num_joints
        self.E = len(plan.effectors)
        self.state_dim = 2 * nv
        self.control_dim = self.nj + 6 + 6 * self.E
        self.horizon = plan.num_knots - 1
        self.dt = np.diff(plan.times)
        self.x0 = np.zeros(2 * nv)
        self.frame_ids = [robot.frame_id(name) for name in plan.effectors]
        self.masks = np.array([wrench_mask(plan, robot, j) for j in range(plan.num_knots)])
        self.wrenches = np.concatenate([plan.forces, plan.torques], axis=2).reshape(plan.num_knots, -1)
        # Nominal controls: tau_total = RNEA(q, v, a); joint part and base slack after removing the
        # planned contact wrenches.
        self.controls = np.zeros((self.horizon, self.control_dim))
        for k in range(self.horizon):
            w = self.wrenches[k] * self.masks[k]
            tau_total = pin.rnea(self.model, self.data, plan.q[k], plan.v[k], plan.a[k])
            generalized = tau_total - self._contact_generalized_force(k, plan.q[k], w)
            self.controls[k, : self.nj] = generalized[6:]
            self.controls[k, self.nj : self.nj + 6] = generalized[:6]
            self.controls[k, self.nj + 6 :] = w
        self._build_weights()

    # --- helpers -----------------------------------------------------------------------------
    def _world_jacobians(self, q: np.ndarray) -> list[np.ndarray]:
        """WORLD-frame (spatial, at the world origin) Jacobians (6, nv) of every effector frame."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return [
            np.array(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.WORLD))
            for fid in self.frame_ids
        ]

    def _spatial_wrenches(self, k: int, wrenches: np.ndarray) -> np.ndarray:
        """(E, 6) wrenches at the world origin: [f; c x f + tau] (c = planned CoP, fixed in the world)."""
        w = wrenches.reshape(self.E, 6)
        return np.hstack([w[:, :3], np.cross(self.plan.cops[k], w[:, :3]) + w[:, 3:]])

    def _contact_generalized_force(self, k: int, q: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        r"""sum_e J^W_e(q)^T W_e (nv,): the generalized force of world-fixed wrenches (6E,) at knot k."""
        W = self._spatial_wrenches(k, wrenches)
        out = np.zeros(self.nv)
        for J, We in zip(self._world_jacobians(q), W):
            if np.any(We):
                out += J.T @ We
        return out

    def _contact_force_derivative(self, k: int, q: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        r"""Analytic (nv, nv) :math:`\partial (\sum_e J^{W\,T}_e W_e) / \partial q`.

        World-frame Jacobian columns move as :math:`\partial J_i / \partial q_j = J_j \times J_i`
        (spatial motion cross product) when dof j supports dof i (j <= i on the chain, or j in
        the free-flyer, whose tangent is local), else 0. So
        :math:`\partial g_i/\partial q_j = J_i^T (J_j\times)^T W`, with
        :math:`(J_j\times)^T W = [-\omega_j \times f;\; -v_j \times f - \omega_j \times n]` for
        :math:`J_j = [v_j; \omega_j]`, :math:`W = [f; n]`.
        """
        nv = self.nv
        W = self._spatial_wrenches(k, wrenches)
        order = np.arange(nv)
        support = (order[None, :] <= order[:, None]) | (order[None, :] < 6)  # [i, j]
        out = np.zeros((nv, nv))
        for J, We in zip(self._world_jacobians(q), W):
            if not np.any(We):
                continue
            f, n = We[:3], We[3:]
            lin, ang = J[:3], J[3:]
            Y = np.vstack([-np.cross(ang.T, f).T, (-np.cross(lin.T, f) - np.cross(ang.T, n)).T])  # (6, nv)
            out += (J.T @ Y) * support
        return out

    def _contact_input_matrix(self, k: int, q: np.ndarray) -> np.ndarray:
        """(nv, 6E) d(sum_e J^W_e^T W_e)/dw at configuration q (masked by the contacts of knot k)."""
        out = np.zeros((self.nv, 6 * self.E))
        for e, J in enumerate(self._world_jacobians(q)):
            c = self.plan.cops[k, e]
            out[:, 6 * e : 6 * e + 3] = J[:3].T + J[3:].T @ _skew(c)
            out[:, 6 * e + 3 : 6 * e + 6] = J[3:].T
        return out * self.masks[k][None, :]

    def _split(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = pin.integrate(self.model, self.plan.q[k], x[: self.nv])
        v = self.plan.v[k] + x[self.nv :]
        tau = np.zeros(self.nv)
        tau[6:] = u[: self.nj]
        tau[:6] = u[self.nj : self.nj + 6]
        return q, v, tau

    # --- f_kin -------------------------------------------------------------------------------
    def dynamics(self, k: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        q, v, tau = self._split(k, x, u)
        w = u[self.nj + 6 :] * self.masks[k]
        a = pin.aba(self.model, self.data, q, v, tau + self._contact_generalized_force(k, q, w))
        v_next = v + self.dt[k] * a
        q_next = pin.integrate(self.model, q, self.dt[k] * v_next)
        dq = pin.difference(self.model, self.plan.q[k + 1], q_next)
        return np.concatenate([dq, v_next - self.plan.v[k + 1]])

    def dynamics_jacobians(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Analytic ABA derivatives + manifold chain rule (see the module docstring)."""
        model, data, nv, dt = self.model, self.data, self.nv, self.dt[k]
        q, v, tau = self._split(k, x, u)
        w = u[self.nj + 6 :] * self.masks[k]
        tau_total = tau + self._contact_generalized_force(k, q, w)
        da_dq, da_dv, Minv = pin.computeABADerivatives(model, data, q, v, tau_total)
        da_dq = np.array(da_dq)
        da_dv = np.array(da_dv)
        Minv = np.array(Minv)
        if np.any(w):
            da_dq = da_dq + Minv @ self._contact_force_derivative(k, q, w)
        a = pin.aba(model, data, q, v, tau_total)
        v_next = v + dt * a
        input_matrix = np.zeros((nv, self.control_dim))
        input_matrix[6:, : self.nj] = np.eye(self.nj)
        input_matrix[:6, self.nj : self.nj + 6] = np.eye(6)
        input_matrix[:, self.nj + 6 :] = self._contact_input_matrix(k, q)
        dvn_dq = dt * da_dq
        dvn_dv = np.eye(nv) + dt * da_dv
        dvn_du = dt * Minv @ input_matrix
        D0 = pin.dIntegrate(model, q, dt * v_next, pin.ArgumentPosition.ARG0)
        D1 = pin.dIntegrate(model, q, dt * v_next, pin.ArgumentPosition.ARG1)
        # Chain through the tangent charts at the plan knots: x = difference(q_plan_k, q); the
        # chart Jacobians are identity at x = 0 (the linearization point), exact elsewhere below.
        Jin = pin.dIntegrate(model, self.plan.q[k], x[:nv], pin.ArgumentPosition.ARG1)
        q_next = pin.integrate(model, q, dt * v_next)
        Jout = pin.dDifference(model, self.plan.q[k + 1], q_next, pin.ArgumentPosition.ARG1)
        A = np.zeros((2 * nv, 2 * nv))
        B = np.zeros((2 * nv, self.control_dim))
        A[:nv, :nv] = Jout @ (D0 + D1 @ (dt * dvn_dq)) @ Jin
        A[:nv, nv:] = Jout @ D1 @ (dt * dvn_dv)
        A[nv:, :nv] = dvn_dq @ Jin
        A[nv:, nv:] = dvn_dv
        B[:nv] = Jout @ D1 @ (dt * dvn_du)
        B[nv:] = dvn_du
        return A, B

    # --- noise -------------------------------------------------------------------------------
    def _noise_selection(self) -> np.ndarray:
        names = self.robot.joint_names
        patterns = self.settings.noise_joints
        selected = np.array([not patterns or any(p in n for p in patterns) for n in names])
        out = np.zeros(self.nv, dtype=bool)
        out[6:] = selected
        return out

    def _noise_diag(self, level: float) -> np.ndarray:
        sel = self._noise_selection()
        other = self.settings.wb_other_noise
        rel = np.where(sel, level, other)
        return np.concatenate([rel * self.position_scale**2, rel * self.velocity_scale**2])

    def process_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.sqrt(self.dt[k]) * np.eye(2 * self.nv), np.diag(
            self._noise_diag(self.settings.wb_process_noise)
        )

    def measurement_noise(self, k: int, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(2 * self.nv), np.diag(self._noise_diag(self.settings.wb_measurement_noise))

    def initial_covariance(self) -> np.ndarray:
        return np.diag(self._noise_diag(self.settings.wb_initial_covariance))

    # --- cost --------------------------------------------------------------------------------
    def _build_weights(self) -> None:
        s, nj = self.settings, self.nj
        self.position_scale = np.concatenate(
            [np.full(6, s.base_position_scale), np.full(nj, s.joint_position_scale)]
        )
        self.velocity_scale = np.concatenate(
            [np.full(6, s.base_velocity_scale), np.full(nj, s.joint_velocity_scale)]
        )
        w = np.concatenate([np.full(6, s.base_weight), np.full(nj, s.joint_weight)])
        self.Q_state = np.diag(np.concatenate([w / self.position_scale**2, w / self.velocity_scale**2]))
        sc = CentroidalScales.of(self.robot.mass, s)
        self.W_momentum = s.wb_momentum_weight * np.diag(np.repeat([1 / sc.l0**2, 1 / sc.k0**2], 3))
        self.W_com = s.wb_momentum_weight * np.eye(3) / sc.r0**2
        tau_scale = np.where(self.robot.tau_max > 0, self.robot.tau_max, 1.0)
        f0 = self.robot.mass * 9.81
        per_effector = np.concatenate([np.full(3, 1 / f0**2), np.full(3, 1 / (f0 * s.lever_arm_m) ** 2)])
        self.R = np.diag(
            np.concatenate([
                s.wb_torque_weight / tau_scale**2,
                np.full(6, s.slack_weight * s.wb_torque_weight / f0**2),
                s.wb_force_weight * np.tile(per_effector, self.E),
            ])
        )  # fmt: skip
        self.Q_knots = np.array([self._state_hessian(j) for j in range(self.plan.num_knots)])

    def _state_hessian(self, j: int) -> np.ndarray:
        """Q at knot j: state errors + momentum/CoM tracking (Gauss-Newton, analytic derivatives)."""
        model, data, nv = self.model, self.data, self.nv
        q, v, a = self.plan.q[j], self.plan.v[j], self.plan.a[j]
        dh_dq, _, _, _ = pin.computeCentroidalDynamicsDerivatives(model, data, q, v, a)
        Ag = pin.computeCentroidalMap(model, data, q)
        Jh = np.hstack([np.array(dh_dq), np.array(Ag)])
        Jcom = np.hstack([pin.jacobianCenterOfMass(model, data, q), np.zeros((3, nv))])
        return self.Q_state + Jh.T @ self.W_momentum @ Jh + Jcom.T @ self.W_com @ Jcom

    def running_cost(self, k: int, x: np.ndarray, u: np.ndarray) -> float:
        du = u - self.controls[k]
        return float(0.5 * self.dt[k] * (x @ self.Q_knots[k] @ x + du @ self.R @ du))

    def running_cost_expansion(self, k: int, x: np.ndarray, u: np.ndarray) -> CostExpansion:
        dt = self.dt[k]
        return CostExpansion(
            value=self.running_cost(k, x, u), qx=dt * self.Q_knots[k] @ x, qu=dt * self.R @ (u - self.controls[k]),
            Qxx=dt * self.Q_knots[k], Pxu=np.zeros((self.state_dim, self.control_dim)), Ruu=dt * self.R,
        )  # fmt: skip

    def final_cost(self, x: np.ndarray) -> float:
        return float(0.5 * self.settings.final_weight * x @ self.Q_knots[-1] @ x)

    def final_cost_expansion(self, x: np.ndarray) -> CostExpansion:
        QN = self.settings.final_weight * self.Q_knots[-1]
        return CostExpansion.final(self.final_cost(x), QN @ x, QN)

    def initial_controls(self) -> np.ndarray:
        return self.controls.copy()

    def knot_gains(self, L: np.ndarray) -> np.ndarray:
        """K_q (N, n_j, 2 nv): joint-torque rows of the step gains L (N-1, m, 2 nv)."""
        K = np.zeros((self.plan.num_knots, self.nj, self.state_dim))
        K[:-1] = L[:, : self.nj]
        K[-1] = L[-1, : self.nj]
        return K


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
