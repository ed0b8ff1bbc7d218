r"""Integrated sequence (12) and the convergence residual (12a).

Given the optimized wrenches and timesteps, the sequence that satisfies every
nonconvex constraint exactly is

    l_i^seq = l_0 + sum_{s<=i} (m g + sum_e f_e,s + f_ext,s) Delta_s
    r_i^seq = r_0 + (1/m) sum_{s<=i} l_s^seq Delta_s
    k_i^seq = k_0 + sum_{s<=i} (sum_e (c_e,s - r_s^seq) x f_e,s + tau_e,s + tau_ext,s) Delta_s

with c_e the CoP (p_e + R^{xy} z_e) and tau_e the torque about it, and

    e = max( mean_t ||r_t - r_t^seq||^2, mean_t ||l_t - l_t^seq||^2 / m^2, mean_t ||k_t - k_t^seq||^2 / m^2 )

in the normalized units of Sec. 3.2.0.3 (momenta per unit mass).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from kd_planner.dynamics.trajectory import CentroidalTrajectory

GRAVITY = np.array([0.0, 0.0, -9.81])


class IntegratedSequence(NamedTuple):
    """(N + 1, 3) CoM [m], linear [kg m/s] and angular momentum [kg m^2/s] of (12)."""

    com: np.ndarray
    lmom: np.ndarray
    amom: np.ndarray


class Residual(NamedTuple):
    """e of (12a) and its three components (normalized units)."""

    value: float
    com: float
    lmom: float
    amom: float


def integrate_wrenches(
    trajectory: CentroidalTrajectory,
    external_force: np.ndarray | None = None,
    external_torque: np.ndarray | None = None,
) -> IntegratedSequence:
    """Sequence (12) from the trajectory's wrenches and timesteps.

    Args:
        external_force, external_torque: (N, 3) wrench at the CoM over each timestep [N, N m].
    """
    m = trajectory.mass
    dts = np.diff(trajectory.times)[:, None]  # (N, 1)
    forces = trajectory.forces[1:]  # (N, E, 3)
    total = m * GRAVITY + forces.sum(axis=1)
    if external_force is not None:
        total = total + external_force
    lmom = trajectory.lmom[0] + np.cumsum(total * dts, axis=0)
    com = trajectory.com[0] + np.cumsum(lmom * dts, axis=0) / m
    lever = trajectory.cops[1:] - com[:, None, :]
    moment = np.cross(lever, forces).sum(axis=1) + trajectory.torques[1:].sum(axis=1)
    if external_torque is not None:
        moment = moment + external_torque
    amom = trajectory.amom[0] + np.cumsum(moment * dts, axis=0)
    return IntegratedSequence(
        np.vstack([trajectory.com[0], com]),
        np.vstack([trajectory.lmom[0], lmom]),
        np.vstack([trajectory.amom[0], amom]),
    )


def dynamics_residual(
    trajectory: CentroidalTrajectory,
    external_force: np.ndarray | None = None,
    external_torque: np.ndarray | None = None,
) -> Residual:
    """Residual e of (12a) between the planned (r, l, k) and the integrated sequence (12)."""
    seq = integrate_wrenches(trajectory, external_force, external_torque)
    m = trajectory.mass
    e_r = float(np.mean(np.sum((trajectory.com[1:] - seq.com[1:]) ** 2, axis=1)))
    e_l = float(np.mean(np.sum((trajectory.lmom[1:] - seq.lmom[1:]) ** 2, axis=1))) / m**2
    e_k = float(np.mean(np.sum((trajectory.amom[1:] - seq.amom[1:]) ** 2, axis=1))) / m**2
    return Residual(max(e_r, e_l, e_k), e_r, e_l, e_k)
