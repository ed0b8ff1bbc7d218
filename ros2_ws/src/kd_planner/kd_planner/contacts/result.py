"""What the contact planner returns."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kd_core.plan import ContactPlan
from kd_planner.contacts.conic_program import MixedIntegerConicProgram
from kd_planner.dynamics.trajectory import CentroidalTrajectory


@dataclass(frozen=True)
class ContactPlanResult:
    """Chosen surfaces and poses, with the solver figures.

    Attributes:
        contact_plan: every contact of the sequence (hands on no surface left out), positions on
            their surfaces, orientation = surface normal + yaw as a quaternion (x, y, z, w).
        surfaces: (N,) chosen surface name per contact of the sequence ("" = a hand on no surface).
        positions: (N, 3) contact points [m]; yaws: (N,) yaw about the surface normal [rad].
        objective: objective of the returned plan; bound: proven lower bound; gap: relative gap.
        nodes: branch-and-bound nodes (all iterations); relaxations: Clarabel solves.
        solve_sec: wall time of the whole call [s].
        status: "optimal", "node_limit" or "time_limit" (the incumbent is returned with its gap).
        dynamics_model: the model used; iterations: sequential convex iterations run.
        times: (K+1,) knot times [s] (re-timed by the time-varying model).
        com, lmom, amom: (K+1, 3) CoM [m], linear [kg m/s] and angular [kg m^2/s] momentum of the
            model (lmom is the finite-difference CoM velocity times m for ``none``; amom 0 there).
        dynamics_residual: (12a) error between the model's states and the states integrated from
            its forces with the exact cross products (0 for ``none``; per unit mass).
        trajectory: the dynamics model's centroidal trajectory (None for ``none``).
        problem_size: variables, rows, binaries, cones of the last program.
        last_solve_sec, last_nodes: branch and bound of the last iteration alone.
        program: the last mixed-integer program (what a peer solver is given in benchmarks).
    """

    contact_plan: ContactPlan
    surfaces: tuple[str, ...]
    positions: np.ndarray
    yaws: np.ndarray
    objective: float
    bound: float
    gap: float
    nodes: int
    relaxations: int
    solve_sec: float
    status: str
    dynamics_model: str
    iterations: int
    times: np.ndarray
    com: np.ndarray
    lmom: np.ndarray
    amom: np.ndarray
    dynamics_residual: float = 0.0
    trajectory: CentroidalTrajectory | None = None
    problem_size: dict[str, int] = field(default_factory=dict)
    last_solve_sec: float = 0.0
    last_nodes: int = 0
    program: MixedIntegerConicProgram | None = field(default=None, repr=False, compare=False)

    @property
    def chosen_surfaces(self) -> tuple[str, ...]:
        return self.surfaces
