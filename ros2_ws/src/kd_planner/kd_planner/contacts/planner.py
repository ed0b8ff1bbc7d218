r"""``plan_contacts``: dynamics-aware surface selection (thesis Sec. 3.3.2).

One call builds the mixed-integer problem of ``formulation`` for the chosen
dynamics model and solves it with ``branch_and_bound``:

* ``none`` and ``single_iteration``: one mixed-integer program.
* ``iterative`` and ``time_varying``: sequential convex iterations; iteration
  0 is the single-iteration model, iteration j rebuilds the convexified model
  around iteration j-1's incumbent (soft-constraint pull of the bilinear
  torques, and for time-varying the first-order time products inside a trust
  region) and re-solves the whole mixed-integer program, warm-started with
  the previous surface choice as the first incumbent candidate. They stop
  after ``settings.iterations`` or when the choice and the (12a) residual no
  longer change. Bounds and gaps are those of the last iteration's program
  (exact for that convex model, as in the thesis's solver).

Known limits (measured, see scripts/bench/contacts.py):

* ``single_iteration`` is one convex relaxation: linear momentum, friction and
  reach are exact, but the relaxed torques (difference of convex quadratics
  with secant over-estimators over wide force boxes) can create angular
  momentum cheaply. Choices driven by linear momentum (the gap landing) are
  right; choices driven by the centre of pressure (push recovery, where the
  step must go past the capture point) need ``iterative``, whose
  soft-constraint pull makes the torques consistent (residual (12a) reported).
* The bounds and gaps of ``iterative`` / ``time_varying`` are exact for the
  last convexified program, not for the nonconvex problem (4).

Infeasible problems are diagnosed with an elastic copy of the problem in
which every free contact may leave its surface at a high cost; the contact
that has to move the most is the one named in the ``InfeasibleProblem``.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pinocchio as pin

from kd_core.errors import InfeasibleProblem, SolverFailed
from kd_core.plan import ContactPhase, ContactPlan
from kd_core.robots.model import RobotModel
from kd_core.terrain import Terrain
from kd_planner.contacts.branch_and_bound import (
    BranchAndBoundResult,
    BranchAndBoundSettings,
    solve_branch_and_bound,
)
from kd_planner.contacts.formulation import (
    GRAVITY,
    ContactProblem,
    Linearization,
    build_contact_problem,
    contact_rotation,
    relinearize,
)
from kd_planner.contacts.result import ContactPlanResult
from kd_planner.contacts.sequence import ContactPlannerSettings, ContactSequence
from kd_planner.dynamics.trajectory import CentroidalTrajectory


def branch_and_bound_settings(settings: ContactPlannerSettings, time_left: float) -> BranchAndBoundSettings:
    return BranchAndBoundSettings(
        absolute_gap=settings.absolute_gap,
        relative_gap=settings.relative_gap,
        node_limit=settings.node_limit,
        time_limit_sec=max(time_left, 1e-3),
    )


def decode_assignment(problem: ContactProblem, x: np.ndarray) -> dict[int, int]:
    """Free contact -> chosen surface index (-1 = a hand on no surface)."""
    out = {}
    for n, options in problem.surface_binaries.items():
        if not options:
            out[n] = -1
            continue
        values = [float(h.value(x)[0]) for _, h in options]
        out[n] = options[int(np.argmax(values))][0]
    return out


def binary_values_by_name(problem: ContactProblem, x: np.ndarray) -> dict[str, float]:
    prog = problem.program
    return {prog.names[i]: float(x[i]) for i in prog.binaries}


def assignment_from_names(problem: ContactProblem, values: dict[str, float]) -> np.ndarray | None:
    prog = problem.program
    out = np.zeros(prog.binaries.size)
    for j, i in enumerate(prog.binaries):
        name = prog.names[i]
        if name not in values:
            return None
        out[j] = round(values[name])
    return out


def _linearization(problem: ContactProblem, x: np.ndarray) -> Linearization:
    return Linearization(
        positions={n: p.value(x) for n, p in problem.positions.items()},
        com=np.array([c.value(x) for c in problem.com]),
        velocity=np.array([v.value(x) for v in problem.velocity]),
        forces={key: f.value(x) for key, f in problem.forces.items()},
        timesteps=np.array([float(d.value(x)[0]) for d in problem.timesteps]),
        yaw={n: float(y.value(x)[0]) for n, y in problem.yaw.items()},
    )


def dynamics_residual(problem: ContactProblem, x: np.ndarray) -> float:
    r"""Error (12a) between model states and states integrated from the model's forces.

    l^seq, r^seq and k^seq follow (12) with the exact cross products (p_n - r^seq) x f;
    the result is max(e_r, e_l, e_k) with velocities and angular momenta per unit mass.
    """
    if not problem.dynamic:
        return 0.0
    lin = _linearization(problem, x)
    K = len(problem.timesteps)
    g = GRAVITY
    r = problem.sequence.initial_com.copy()
    v = problem.sequence.initial_lmom / problem.mass
    h = problem.sequence.initial_amom / problem.mass
    model_h = np.array([a.value(x) for a in problem.amom])
    e = np.zeros(3)
    for k in range(1, K + 1):
        d = lin.timesteps[k - 1]
        at_k = [f for (_, kk), f in lin.forces.items() if kk == k]
        total = np.sum(at_k, axis=0) if at_k else np.zeros(3)
        torque = np.zeros(3)
        v_next = v + (np.array([0.0, 0.0, -g]) + g * total) * d
        r_next = r + v_next * d
        for (n, kk), f in lin.forces.items():
            if kk == k:
                torque += np.cross(lin.positions[n] - r_next, f)
        h = h + g * torque * d
        v, r = v_next, r_next
        e += [
            float(np.sum((lin.com[k] - r) ** 2)),
            float(np.sum((lin.velocity[k] - v) ** 2)),
            float(np.sum((model_h[k] - h) ** 2)),
        ]
    return float(np.max(e / K))


def _diagnose(
    terrain: Terrain, robot: RobotModel, sequence: ContactSequence, settings: ContactPlannerSettings
) -> InfeasibleProblem:
    """Name the contact that cannot be placed, from an elastic copy of the problem."""
    try:
        problem = build_contact_problem(terrain, robot, sequence, settings, elastic=True)
    except InfeasibleProblem as exc:
        return exc
    res = solve_branch_and_bound(
        problem.program, BranchAndBoundSettings(node_limit=100, time_limit_sec=10.0, relative_gap=1e-2)
    )
    if res.x is None:
        return InfeasibleProblem(
            "contact planning is infeasible even when every free contact may leave its surface: the fixed "
            "contacts, the initial CoM state and the effector-CoM distance limits are inconsistent",
            status=res.status,
        )
    moves = {n: float(np.linalg.norm(d.value(res.x))) for n, d in problem.elastic.items()}
    worst = max(moves, key=lambda n: moves[n])
    c = sequence.contacts[worst]
    return InfeasibleProblem(
        f"contact #{worst} ({c.effector}, t=[{c.t_start:g}, {c.t_end:g}] s) cannot be placed: no surface "
        f"choice satisfies reachability, friction, distance and goal constraints; it would need a slack of "
        f"{moves[worst]:.3f} m (other contacts: "
        f"{ {n: round(m, 3) for n, m in moves.items() if n != worst} }; the slack is the sum of the "
        f"surface, reachability and CoM-distance violations)",
        status="infeasible",
    )


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    return np.array(pin.Quaternion(rotation).coeffs())  # (x, y, z, w)


def _assemble(
    problem: ContactProblem,
    bb: BranchAndBoundResult,
    robot: RobotModel,
    nodes: int,
    relaxations: int,
    solve_sec: float,
    iterations: int,
) -> ContactPlanResult:
    x = bb.x
    assert x is not None
    seq = problem.sequence
    terrain = problem.terrain
    choice = decode_assignment(problem, x)
    N = len(seq.contacts)
    positions = np.zeros((N, 3))
    yaws = np.zeros(N)
    surfaces: list[str] = []
    steps = np.array([float(d.value(x)[0]) for d in problem.timesteps])
    times = np.concatenate([[0.0], np.cumsum(steps)])

    def retime(t: float) -> float:
        return float(np.interp(t, problem.knot_times, times))

    phases = []
    for n, c in enumerate(seq.contacts):
        r_index = problem.fixed_surfaces[n] if c.fixed else choice[n]
        yaws[n] = float(problem.yaw[n].value(x)[0])
        if r_index < 0:
            positions[n] = problem.positions[n].value(x)
            surfaces.append("")
            continue
        s = terrain.surfaces[r_index]
        p = (
            c.position.copy()
            if c.fixed and c.position is not None
            else s.project(problem.positions[n].value(x).tolist())
        )
        positions[n] = p
        surfaces.append(s.name)
        phases.append(
            ContactPhase(
                effector=c.effector,
                t_start=retime(c.t_start),
                t_end=retime(c.t_end),
                position=p,
                orientation=_quaternion(contact_rotation(s.normal, yaws[n])),
                surface=s.name,
            )
        )
    plan = ContactPlan(phases=tuple(phases), robot=robot.name)
    m = problem.mass
    com = np.array([e.value(x) for e in problem.com])
    lmom = m * np.array([e.value(x) for e in problem.velocity])
    amom = m * np.array([e.value(x) for e in problem.amom])
    trajectory = None
    if problem.dynamic:
        effectors = tuple(robot.effector_names)
        K1 = len(times)
        E = len(effectors)
        forces = np.zeros((K1, E, 3))
        eff_pos = np.zeros((K1, E, 3))
        eff_quat = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (K1, E, 1))
        active = np.zeros((K1, E), dtype=bool)
        for n, c in enumerate(seq.contacts):
            if surfaces[n] == "":
                continue
            j = effectors.index(c.effector)
            quat = _quaternion(contact_rotation(terrain.surface(surfaces[n]).normal, yaws[n]))
            for k in problem.active[n]:
                active[k, j] = True
                eff_pos[k, j] = positions[n]
                eff_quat[k, j] = quat
                if (n, k) in problem.forces:
                    forces[k, j] = problem.forces[(n, k)].value(x) * m * GRAVITY
        # Between contacts hold the last (or next) contact pose, as CentroidalTrajectory documents.
        for j in range(E):
            known = np.flatnonzero(active[:, j])
            if known.size == 0:
                continue
            for k in range(K1):
                if not active[k, j]:
                    before = known[known < k]
                    src = before[-1] if before.size else known[0]
                    eff_pos[k, j] = eff_pos[src, j]
                    eff_quat[k, j] = eff_quat[src, j]
        trajectory = CentroidalTrajectory(
            times=times,
            com=com,
            lmom=lmom,
            amom=amom,
            effectors=effectors,
            forces=forces,
            cops=eff_pos.copy(),
            torques=np.zeros((K1, E, 3)),
            effector_positions=eff_pos,
            effector_orientations=eff_quat,
            contact_active=active,
            mass=m,
        )
    prog = problem.program
    return ContactPlanResult(
        contact_plan=plan,
        surfaces=tuple(surfaces),
        positions=positions,
        yaws=yaws,
        objective=bb.objective,
        bound=bb.bound,
        gap=bb.gap,
        nodes=nodes,
        relaxations=relaxations,
        solve_sec=solve_sec,
        status=bb.status,
        dynamics_model=problem.settings.dynamics_model,
        iterations=iterations,
        times=times,
        com=com,
        lmom=lmom,
        amom=amom,
        dynamics_residual=dynamics_residual(problem, x),
        trajectory=trajectory,
        problem_size={
            "variables": prog.num_variables,
            "rows": prog.num_rows,
            "binaries": int(prog.binaries.size),
            "cones": sum(1 for kind, _ in prog.cones if kind == "soc"),
        },
        last_solve_sec=bb.solve_sec,
        last_nodes=bb.nodes,
        program=prog,
    )


def plan_contacts(
    terrain: Terrain,
    robot: RobotModel,
    sequence: ContactSequence,
    settings: ContactPlannerSettings | None = None,
) -> ContactPlanResult:
    """Choose a surface (and the pose on it) for every free contact of ``sequence``.

    Args:
        terrain: convex surfaces (kd_core ``Terrain``), at least one.
        robot: robot model (effector names, roles, sole sizes, mass, standing offsets).
        sequence: contacts with effector and timing, the first N_0 fixed; initial state, goal, limits.
        settings: dynamics model, reachability model, formulation, limits, weights.

    Returns:
        ContactPlanResult; ``status`` is "optimal" or, when a node or time limit stopped the
        search, "node_limit" / "time_limit" with the best incumbent, its bound and gap.

    Raises:
        InvalidSurface: empty terrain (non-convex surfaces are rejected by ``kd_core.Surface``).
        InvalidMotion: unknown effector or surface, fixed contact off the terrain, fixed contacts
            after free ones, overlapping contacts of one effector.
        InfeasibleProblem: no surface choice is feasible; the message names the contact.
        SolverFailed: a limit was hit before any feasible choice was found, or Clarabel failed.
    """
    settings = settings or ContactPlannerSettings()
    t0 = time.perf_counter()
    model = settings.dynamics_model
    rounds = settings.iterations if model in ("iterative", "time_varying") else 1
    linearization: Linearization | None = None
    previous_binaries: dict[str, float] | None = None
    previous_choice: dict[int, int] | None = None
    previous_residual = np.inf
    nodes = 0
    relaxations = 0
    best: tuple[ContactProblem, BranchAndBoundResult] | None = None
    base: ContactProblem | None = None
    iterations = 0
    for it in range(rounds):
        time_left = settings.time_limit_sec - (time.perf_counter() - t0)
        if time_left <= 0.0 and best is not None:
            break
        if model == "iterative" and base is not None and linearization is not None:
            # fixed timings: only the soft-constraint costs move, the matrices are shared
            problem = dataclasses.replace(base, program=relinearize(base, linearization))
        else:
            problem = build_contact_problem(terrain, robot, sequence, settings, linearization=linearization)
            if base is None:
                base = problem
        guesses = []
        if previous_binaries is not None:
            guess = assignment_from_names(problem, previous_binaries)
            if guess is not None:
                guesses.append(guess)
        bb = solve_branch_and_bound(problem.program, branch_and_bound_settings(settings, time_left), guesses)
        nodes += bb.nodes
        relaxations += bb.relaxations
        iterations = it + 1
        if bb.x is None:
            if bb.status == "infeasible":
                if best is not None:
                    break  # a later convexification lost feasibility: keep the last good iterate
                raise _diagnose(terrain, robot, sequence, settings)
            if best is not None:
                break
            raise SolverFailed(
                f"contact planning stopped ({bb.status}) after {bb.nodes} nodes and {bb.solve_sec:.2f} s "
                f"without a feasible surface choice; raise node_limit={settings.node_limit} or "
                f"time_limit_sec={settings.time_limit_sec}",
                status=bb.status,
            )
        best = (problem, bb)
        choice = decode_assignment(problem, bb.x)
        residual = dynamics_residual(problem, bb.x)
        converged = previous_choice == choice and abs(previous_residual - residual) <= 1e-3 * max(
            1e-9, residual
        )
        if it > 0 and converged:
            break
        previous_choice, previous_residual = choice, residual
        previous_binaries = binary_values_by_name(problem, bb.x)
        linearization = _linearization(problem, bb.x)
    assert best is not None
    problem, bb = best
    return _assemble(problem, bb, robot, nodes, relaxations, time.perf_counter() - t0, iterations)
