r"""The kinematics trajectory problem: residuals of (17a)/(18a) and their linearization.

Decision variables: the configurations q_1 ... q_{N-1} (q_0 is the given initial
configuration). A step changes them on the Lie group, q_t <- q_t (+) dq_t, and
every residual below is linearized in the steps dq_{t-2}, dq_{t-1}, dq_t:

    v_t  = (q_t (-) q_{t-1}) / Delta_t                       (17c), (18c)
    a_t  = (v_t - v_{t-1}) / Delta_t                         (17d), (18d)
    h_t  = A(q_t) v_t                                        (17e), (18e)

(v_0 is the given initial velocity.) The cost is sum_t sum_b ||rho_b,t||^2 with
the weighted residual blocks rho_b,t (weights w_b of ``KinematicsSettings``):

    com          sqrt(w_com)  (r(q_t) - r_t^des)
    momentum     sqrt(w_lmom) (l_t - l_t^des) / m,  sqrt(w_amom) (k_t - k_t^des) / m
    contact      sqrt(w_contact) (p_e(q_t) - p_e^des)               (stance knots)
                 sqrt(w_contact_orientation) log3(R_e^des^T R_e(q_t))   (flat effectors)
    swing        the same with the swing weights (swing knots)
    posture      sqrt(w_posture) (q_t (-) q_ref)_joints,
                 sqrt(w_base_orientation) (q_t (-) q_ref)_base-rotation
    velocity     sqrt(w_velocity) v_t,joints,  sqrt(w_base_velocity) v_t,base
    acceleration sqrt(w_acceleration) a_t

which is phi_reg^kin + phi_track^kin of (17a) (phi_cons^kin of (18a)). Linear
inequalities, exact in the joint coordinates (revolute joints, nq = nv on the
joints): q_min <= q_t,j + dq_t,j <= q_max (17f)/(18f) and
|q_t,j + dq_t,j - q_{t-1},j - dq_{t-1},j| <= v_max Delta_t.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kd_core.robots import RobotModel
from kd_planner.kinematics.settings import KinematicsSettings
from kd_planner.kinematics.swing import STANCE, SWING, EffectorReferences
from kd_planner.kinematics.tasks import (
    KinematicsEvaluator,
    KnotKinematics,
    configuration_difference,
    difference_jacobians,
    orientation_error,
    orientation_error_jacobian,
)


@dataclass
class ResidualBlock:
    """One weighted residual rho (m,) and its Jacobians {knot index: (m, nv)}."""

    name: str
    residual: np.ndarray
    jacobians: dict[int, np.ndarray]


@dataclass
class KinematicProblem:
    """Inspectable data of the kinematics trajectory problem (module docstring).

    Attributes:
        robot, evaluator: the robot and its kinematics evaluator.
        times: (N,) knot times [s]; dts: (N-1,) Delta_t [s].
        com_des: (N, 3); momentum_des: (N, 6) (l, k).
        references: effector references (stance/swing/free per knot).
        flat: (E,) bool, effectors with an orientation task.
        q0, v0: initial configuration and velocity; q_ref: posture reference.
        settings: weights and limits.
        consensus_positions: (N, E, 3) ADMM targets z + u (19b) or None.
        consensus_mask: (N, E) bool, where the ADMM targets apply.
    """

    robot: RobotModel
    evaluator: KinematicsEvaluator
    times: np.ndarray
    dts: np.ndarray
    com_des: np.ndarray
    momentum_des: np.ndarray
    references: EffectorReferences
    flat: np.ndarray
    q0: np.ndarray
    v0: np.ndarray
    q_ref: np.ndarray
    settings: KinematicsSettings
    consensus_positions: np.ndarray | None = None
    consensus_mask: np.ndarray | None = None
    _reference_rotations: np.ndarray = field(init=False, repr=False)
    _linearization_layout: object = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        import pinocchio as pin

        n, e_count = self.references.modes.shape
        rot = np.zeros((n, e_count, 3, 3))
        for k in range(n):
            for e in range(e_count):
                quat = self.references.orientations[k, e]
                rot[k, e] = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()
        self._reference_rotations = rot

    @property
    def num_knots(self) -> int:
        return int(self.times.shape[0])

    @property
    def nv(self) -> int:
        return self.robot.nv

    def velocity(self, q_prev: np.ndarray, q: np.ndarray, t: int) -> np.ndarray:
        """v_t = (q_t (-) q_{t-1}) / Delta_t (17c)."""
        return configuration_difference(self.robot, q_prev, q) / self.dts[t - 1]

    def blocks(
        self, t: int, q: np.ndarray, kin: KnotKinematics, jacobians: bool = True
    ) -> list[ResidualBlock]:
        """Weighted residual blocks of knot t >= 1 given the whole trajectory q (N, nq).

        With ``jacobians=False`` only the residuals are exact (Jacobians are zero),
        which is what cost evaluations (line searches) need.
        """
        zero = np.zeros((self.nv, self.nv))

        def diff_jac(qa: np.ndarray, qb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return difference_jacobians(self.robot, qa, qb) if jacobians else (zero, zero)

        s = self.settings
        m = self.evaluator.mass
        dt = self.dts[t - 1]
        out: list[ResidualBlock] = []
        # Velocity (17c) and its Jacobians.
        D0, D1 = diff_jac(q[t - 1], q[t])
        v_t = configuration_difference(self.robot, q[t - 1], q[t]) / dt
        Jv = {t: D1 / dt, t - 1: D0 / dt}
        # CoM.
        w = np.sqrt(s.weight_com)
        out.append(ResidualBlock("com", w * (kin.com - self.com_des[t]), {t: w * kin.J_com}))
        # Momentum (17e): h = A(q_t) v_t.
        h = kin.A @ v_t
        scale = np.concatenate([np.full(3, np.sqrt(s.weight_lmom)), np.full(3, np.sqrt(s.weight_amom))]) / m
        jac_h = {t: scale[:, None] * (kin.A @ Jv[t] + kin.dh_dq), t - 1: scale[:, None] * (kin.A @ Jv[t - 1])}
        out.append(ResidualBlock("momentum", scale * (h - self.momentum_des[t]), jac_h))
        # Effectors.
        modes = self.references.modes[t]
        for e in range(len(self.references.effectors)):
            mode = modes[e]
            if mode not in (STANCE, SWING):
                continue
            target = self.references.positions[t, e]
            wp = s.weight_contact if mode == STANCE else s.weight_swing
            if (
                mode == SWING
                and self.consensus_mask is not None
                and self.consensus_positions is not None
                and self.consensus_mask[t, e]
            ):
                w = np.sqrt(s.consensus_rho)
                resid = w * (kin.positions[e] - self.consensus_positions[t, e])
                out.append(ResidualBlock(f"consensus[{e}]", resid, {t: w * kin.J_pos[e]}))
            w = np.sqrt(wp)
            out.append(
                ResidualBlock(f"position[{e}]", w * (kin.positions[e] - target), {t: w * kin.J_pos[e]})
            )
            if self.flat[e]:
                wo = np.sqrt(s.weight_contact_orientation if mode == STANCE else s.weight_swing_orientation)
                R_ref = self._reference_rotations[t, e]
                err = orientation_error(kin.rotations[e], R_ref)
                jac = (
                    orientation_error_jacobian(kin.rotations[e], R_ref, kin.J_rot[e])
                    if jacobians
                    else np.zeros((3, self.nv))
                )
                out.append(ResidualBlock(f"orientation[{e}]", wo * err, {t: wo * jac}))
        # Posture.
        _, Dr1 = diff_jac(self.q_ref, q[t])
        dpost = configuration_difference(self.robot, self.q_ref, q[t])
        wpost = np.concatenate(
            [
                np.zeros(3),
                np.full(3, np.sqrt(s.weight_base_orientation)),
                np.full(self.nv - 6, np.sqrt(s.weight_posture)),
            ]
        )
        out.append(ResidualBlock("posture", wpost * dpost, {t: wpost[:, None] * Dr1}))
        # Velocity regularization.
        wv = np.concatenate(
            [np.full(6, np.sqrt(s.weight_base_velocity)), np.full(self.nv - 6, np.sqrt(s.weight_velocity))]
        )
        out.append(ResidualBlock("velocity", wv * v_t, {k: wv[:, None] * J for k, J in Jv.items()}))
        # Acceleration (17d): a_t = (v_t - v_{t-1}) / Delta_t.
        wa = np.sqrt(s.weight_acceleration)
        if t >= 2:
            dtp = self.dts[t - 2]
            P0, P1 = diff_jac(q[t - 2], q[t - 1])
            v_prev = configuration_difference(self.robot, q[t - 2], q[t - 1]) / dtp
            jac_a = {
                t: wa * Jv[t] / dt,
                t - 1: wa * (Jv[t - 1] - P1 / dtp) / dt,
                t - 2: wa * (-P0 / dtp) / dt,
            }
        else:
            v_prev = self.v0
            jac_a = {t: wa * Jv[t] / dt, t - 1: wa * Jv[t - 1] / dt}
        out.append(ResidualBlock("acceleration", wa * (v_t - v_prev) / dt, jac_a))
        # The step on knot 0 is fixed to zero.
        for block in out:
            block.jacobians.pop(0, None)
        return out

    def knot_cost(self, t: int, q: np.ndarray, kin: KnotKinematics) -> float:
        return float(sum(np.sum(b.residual**2) for b in self.blocks(t, q, kin, jacobians=False)))

    def joint_bounds(self, q: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on dq_t,joints from (17f) only (always contain 0)."""
        qj = q[t, 7:]
        lower = np.minimum(self.robot.q_lower - qj, 0.0)
        upper = np.maximum(self.robot.q_upper - qj, 0.0)
        return lower, upper

    def velocity_limit(self, t: int) -> np.ndarray:
        """v_max Delta_t [rad] of the interval (t-1, t)."""
        return self.settings.velocity_limit_scale * self.robot.v_max * self.dts[t - 1]


def evaluate_trajectory(
    problem: KinematicProblem, q: np.ndarray, derivatives: bool = True
) -> tuple[list[KnotKinematics], float]:
    """Kinematics of every knot (with dh/dq at v_t) and the total cost."""
    kins = [problem.evaluator.evaluate(q[0], problem.v0, derivatives=False)]
    cost = 0.0
    for t in range(1, problem.num_knots):
        v_t = problem.velocity(q[t - 1], q[t], t)
        kin = problem.evaluator.evaluate(q[t], v_t, derivatives=derivatives)
        kins.append(kin)
        cost += problem.knot_cost(t, q, kin)
    return kins, cost
