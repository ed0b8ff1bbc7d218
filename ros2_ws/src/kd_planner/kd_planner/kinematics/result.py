"""Results of the kinematics optimizer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class KinematicsReport:
    """Figures of one kinematics solve (errors are kinematic minus dynamic/reference).

    Attributes:
        ik_iterations: total QP iterations of problem (17) over all knots.
        horizon_iterations: sequential convex iterations of problem (18).
        consensus_iterations: ADMM iterations (19) (0 without obstacles).
        qp_failures: QPs that stopped without the solved status.
        cost_ik, cost_final: objective after (17) and at the end.
        com_error_max_m: max_t ||r(q_t) - r_t^des|| [m].
        lmom_error_max, amom_error_max: max_t ||l_t - l_t^des|| / m [m/s],
            max_t ||k_t - k_t^des|| / m [m^2/s].
        contact_slip_max_m: max over stance knots of ||p_e(q_t) - p_e^contact|| [m].
        contact_orientation_error_max_rad: the same for flat-effector orientations [rad].
        swing_error_max_m: max swing tracking error [m].
        joint_limit_violation_max: max_t,j violation of [q_min, q_max] [rad] (0 when respected).
        velocity_limit_violation_max: max_t,j (|v_t,j| - v_max,j)_+ [rad/s].
        obstacle_clearance_min_m: min signed distance of effector spheres to obstacles
            [m] (+inf without obstacles; >= 0 means collision-free).
        seconds: wall time of the solve [s].
    """

    ik_iterations: int
    horizon_iterations: int
    consensus_iterations: int
    qp_failures: int
    cost_ik: float
    cost_final: float
    com_error_max_m: float
    lmom_error_max: float
    amom_error_max: float
    contact_slip_max_m: float
    contact_orientation_error_max_rad: float
    swing_error_max_m: float
    joint_limit_violation_max: float
    velocity_limit_violation_max: float
    obstacle_clearance_min_m: float
    seconds: float


@dataclass(frozen=True)
class KinematicsResult:
    """Whole-body trajectory of the kinematics optimizer, N knots.

    Attributes:
        times: (N,) knot times [s] (those of the centroidal trajectory).
        q: (N, nq) configurations; v: (N, nv) with v_t = (q_t (-) q_{t-1}) / Delta_t
            (v_0 the initial velocity); a: (N, nv) with a_t = (v_t - v_{t-1}) / Delta_t
            (a_0 = a_1), base velocity in the base frame (pinocchio convention).
        com, lmom, amom: (N, 3) kinematic centroidal quantities, (l, k) = A(q_t) v_t.
        effectors: names (E axis); effector_positions (N, E, 3), effector_orientations
            (N, E, 4) (x, y, z, w) by forward kinematics of q.
        reference_positions, reference_orientations: the stance/swing references.
        modes: (N, E) reference modes (``swing.STANCE``, ``SWING``, ``FREE``).
        report: ``KinematicsReport``.
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    com: np.ndarray
    lmom: np.ndarray
    amom: np.ndarray
    effectors: tuple[str, ...]
    effector_positions: np.ndarray
    effector_orientations: np.ndarray
    reference_positions: np.ndarray
    reference_orientations: np.ndarray
    modes: np.ndarray
    report: KinematicsReport
