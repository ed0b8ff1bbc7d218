r"""Obstacle avoidance by consensus, Sec. 4.2.3, scaled ADMM (19a)-(19c).

x = the effector positions p_e,t(q) of the whole-body solution at the swing
knots, z_e = per-effector copies constrained to the obstacle-free set, u_e the
scaled duals. Iterate until every effector sphere is collision-free:

    z_e^{k+1} = argmin_z g_e(z) + rho/2 ||z - x^k + u_e^k||^2   (19a)  L-BFGS per effector
    x^{k+1}   = argmin_q f(q) + rho/2 sum_e ||z_e^{k+1} - p_e(q) + u_e^k||^2   (19b)
    u_e^{k+1} = u_e^k + z_e^{k+1} - x^{k+1}                                 (19c)

(19b) is the whole-body problem (18) (or (17) when the horizon is off) with the
extra consensus residuals sqrt(rho) (p_e(q_t) - (z + u)_e,t) at the swing
knots, warm-started from the previous whole-body solution; f keeps the
original swing references, so the whole body follows the moved waypoints only
as far as the obstacles require.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from kd_planner.kinematics.obstacles import clearance, project_effector_path
from kd_planner.kinematics.problem import KinematicProblem
from kd_planner.kinematics.swing import SWING


@dataclass(frozen=True)
class ConsensusReport:
    iterations: int
    clearance_min_m: float
    collision_free: bool


def effector_clearance(problem: KinematicProblem, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(N, E) signed distance of each effector sphere to the nearest obstacle [m]."""
    n, e_count, _ = positions.shape
    out = np.full((n, e_count), np.inf)
    for e in range(e_count):
        out[:, e] = clearance(problem.settings.obstacles, positions[:, e]) - radii[e]
    return out


def solve_consensus(
    problem: KinematicProblem,
    q: np.ndarray,
    radii: np.ndarray,
    whole_body: Callable[[KinematicProblem, np.ndarray], np.ndarray],
    forward_positions: Callable[[np.ndarray], np.ndarray],
) -> tuple[np.ndarray, ConsensusReport]:
    """Run (19a)-(19c) from the whole-body solution q (N, nq).

    Args:
        radii: (E,) effector sphere radii [m].
        whole_body: solves (19b) given the problem (with consensus targets) and a warm start.
        forward_positions: q (N, nq) -> (N, E, 3) effector positions.
    """
    s = problem.settings
    x = forward_positions(q)
    swing = problem.references.modes == SWING
    gap = effector_clearance(problem, x, radii)
    if not s.obstacles or np.all(gap[swing] >= 0.0):
        return q, ConsensusReport(0, float(np.min(gap[swing], initial=np.inf)), True)
    u = np.zeros_like(x)
    iterations = 0
    for _ in range(s.consensus_max_iterations):
        iterations += 1
        z = x.copy()
        for e in range(x.shape[1]):
            fixed = ~swing[:, e]
            z[:, e] = project_effector_path(
                x[:, e] - u[:, e], s.obstacles, radii[e] + s.obstacle_margin_m, fixed
            )
        problem.consensus_positions = z + u
        problem.consensus_mask = swing
        q = whole_body(problem, q)
        x = forward_positions(q)
        u = u + z - x
        gap = effector_clearance(problem, x, radii)
        if np.all(gap[swing] >= 0.0):
            break
    problem.consensus_positions = None
    problem.consensus_mask = None
    clearance_min = float(np.min(gap[swing], initial=np.inf))
    return q, ConsensusReport(iterations, clearance_min, clearance_min >= 0.0)
