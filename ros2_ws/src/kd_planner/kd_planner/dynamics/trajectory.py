r"""The centroidal trajectory: what the dynamics optimizer hands to kinematics.

N knots, knot 0 = initial state at times[0] = 0; E effectors in ``effectors`` order.
Wrench convention: effector e applies force f_e at its center of pressure c_e
(world frame) plus a torque tau_e about c_e (only along the contact normal for
flat contacts, zero for point contacts), so the momentum rates are (3), (4b):

    l_dot = m g + sum_e f_e,
    k_dot = sum_e (c_e - r) x f_e + tau_e.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kd_core.plan import ContactPhase, ContactPlan


@dataclass
class CentroidalTrajectory:
    """Centroidal motion plan of the dynamics optimizer (thesis problem (4)).

    Attributes:
        times: (N,) knot times [s], strictly increasing, times[0] = 0.
        com: (N, 3) CoM r [m]; lmom: (N, 3) l [kg m/s]; amom: (N, 3) k [kg m^2/s].
        effectors: effector names, the order of the E axis.
        forces: (N, E, 3) contact forces, world frame [N].
        cops: (N, E, 3) centers of pressure, world frame [m].
        torques: (N, E, 3) torques about the CoP, world frame [N m].
        effector_positions: (N, E, 3) contact frame origins [m] (planned contact
            location during stance; last/next contact location otherwise).
        effector_orientations: (N, E, 4) quaternions (x, y, z, w).
        contact_active: (N, E) bool.
        mass: robot mass [kg].
        nominal_times: (N,) knot times of the motion file (k dt) before time optimization [s],
            or None when unknown (then equal to ``times``).
    """

    times: np.ndarray
    com: np.ndarray
    lmom: np.ndarray
    amom: np.ndarray
    effectors: tuple[str, ...]
    forces: np.ndarray
    cops: np.ndarray
    torques: np.ndarray
    effector_positions: np.ndarray
    effector_orientations: np.ndarray
    contact_active: np.ndarray
    mass: float
    nominal_times: np.ndarray | None = field(default=None)

    @property
    def num_knots(self) -> int:
        return int(self.times.shape[0])

    @property
    def timesteps(self) -> np.ndarray:
        """(N-1,) optimized timesteps Delta_t [s]."""
        return np.diff(self.times)

    def frame_moments(self) -> np.ndarray:
        """(N, E, 3) moments about the contact frame origins p_e: (c_e - p_e) x f_e + tau_e [N m]
        (with ``forces``, the wrenches the joint-torque rows of ``torque_limits`` take)."""
        return np.cross(self.cops - self.effector_positions, self.forces) + self.torques

    def retime(self, t_nominal: float | np.ndarray) -> np.ndarray:
        """Optimized time of nominal time(s) ``t_nominal`` [s] (piecewise linear between knots).

        With time optimization (4f) the knots keep their index but move in time; a contact
        phase given in nominal time therefore starts and ends at ``retime(t)``.
        """
        nominal = self.times if self.nominal_times is None else self.nominal_times
        return np.interp(np.asarray(t_nominal, dtype=float), nominal, self.times)

    def retimed_contact_plan(self, plan: ContactPlan) -> ContactPlan:
        """``plan`` (nominal times) with every phase's t_start / t_end mapped by ``retime``."""
        phases = [
            ContactPhase(
                p.effector,
                float(self.retime(p.t_start)),
                float(self.retime(p.t_end)),
                p.position,
                p.orientation,
                p.surface,
            )  # fmt: skip
            for p in plan.phases
        ]
        return ContactPlan(tuple(phases), robot=plan.robot)
