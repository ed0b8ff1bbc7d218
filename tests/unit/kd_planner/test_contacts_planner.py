"""plan_contacts: optimality, constraint satisfaction, dynamics awareness, errors (thesis Sec. 3.3.2)."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from kd_core import InfeasibleProblem, InvalidMotion, InvalidSurface, Surface, Terrain, load_robot
from kd_planner.contacts import (
    ContactPlannerSettings,
    ContactSequence,
    ContactSpec,
    EffectorLimits,
    Goal,
    build_contact_problem,
    load_scenario,
    plan_contacts,
)
from kd_planner.contacts.branch_and_bound import solve_assignment
from kd_planner.contacts.formulation import GRAVITY, effector_offsets

TALOS_LIMITS = EffectorLimits(
    step_min=np.array([-0.6, -0.4, -0.2]), step_max=np.array([0.6, 0.4, 0.2]), com_distance=0.3, max_force=2.5
)


def _tile(
    name: str, x0: float, x1: float, y0: float = -0.5, y1: float = 0.5, z: float = 0.0, mu: float = 0.7
):
    return Surface(name, np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]), mu)


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


def _small_walk(free: int, velocity: float = 0.6) -> tuple[Terrain, ContactSequence]:
    """Talos on 3-4 tiles: 2 fixed contacts then ``free`` alternating steps (<= 3)."""
    terrain = Terrain(
        (
            _tile("a", -0.6, 0.22),
            _tile("b", 0.25, 0.5, z=0.02),
            _tile("c", 0.53, 1.2),
            _tile("side", 0.0, 0.6, y0=-0.9, y1=-0.55),
        )
    )
    contacts = [
        ContactSpec("left_sole", 0.0, 0.5, position=np.array([0.0, 0.085, 0.0])),
        ContactSpec("right_sole", 0.0, 0.1, position=np.array([0.0, -0.085, 0.0])),
        ContactSpec("right_sole", 0.3, 1.0),
        ContactSpec("left_sole", 0.7, 1.0),
        ContactSpec("right_sole", 1.1, 1.2),
    ][: 2 + free]
    horizon = max(c.t_end for c in contacts)
    if free < 3:
        contacts[-1] = replace(contacts[-1], t_end=horizon)
    sequence = ContactSequence(
        tuple(contacts),
        initial_com=np.array([0.0, 0.0, 0.87]),
        initial_lmom=np.array([90.27 * velocity, 0.0, 0.0]),
        default_limits=TALOS_LIMITS,
        goal=Goal(com=np.array([0.5, 0.0, 0.0]), com_velocity=np.array([0, 0, 0]), axes=np.array([1, 1, 0])),
    )
    return terrain, sequence


def _enumerate(problem) -> float:
    """Exhaustive enumeration: one convex problem per assignment of every group."""
    program = problem.program
    best = np.inf
    for choice in itertools.product(*[positions for positions, _ in program.groups]):
        values = np.zeros(program.binaries.size)
        values[list(choice)] = 1.0
        best = min(best, solve_assignment(program, values)[1])
    return best


@pytest.mark.parametrize(
    ("model", "formulation", "free"),
    [("none", "hull", 3), ("single_iteration", "hull", 2), ("single_iteration", "big_m", 2)],
)
def test_optimum_equals_exhaustive_enumeration(talos, model: str, formulation: str, free: int) -> None:
    terrain, sequence = _small_walk(free)
    settings = ContactPlannerSettings(
        dynamics_model=model, formulation=formulation, time_step=0.1, relative_gap=1e-6, absolute_gap=1e-7
    )
    result = plan_contacts(terrain, talos, sequence, settings)
    problem = build_contact_problem(terrain, talos, sequence, settings)
    assert sum(len(g) for g, _ in problem.program.groups) <= 4 * free
    best = _enumerate(problem)
    assert result.status == "optimal"
    assert result.objective == pytest.approx(best, rel=1e-5, abs=1e-6)
    assert result.bound <= result.objective + 1e-9


def _first_steps(contacts: int):
    sc = load_scenario("stepping_stones")
    return sc, replace(sc.sequence, contacts=sc.sequence.contacts[:contacts])


@pytest.mark.parametrize("model", ["none", "single_iteration"])
def test_compatibility_cuts_keep_the_enumerated_optimum(talos, model: str) -> None:
    """Enumeration over the plain formulation (no pruning, no cuts) = the planner (pruning + cuts)."""
    sc, sequence = _first_steps(5)
    settings = replace(sc.settings, dynamics_model=model, relative_gap=1e-6, absolute_gap=1e-7)
    plain = build_contact_problem(sc.terrain, talos, sequence, settings, compatibility_cuts=False)
    cut = build_contact_problem(sc.terrain, talos, sequence, settings)
    assert sum(map(len, cut.candidates.values())) < sum(map(len, plain.candidates.values()))
    best = _enumerate(plain)
    result = plan_contacts(sc.terrain, talos, sequence, settings)
    assert result.status == "optimal"
    assert result.objective == pytest.approx(best, rel=1e-5, abs=1e-6)


def test_pruned_surfaces_are_infeasible_choices(talos) -> None:
    """Every surface the compatibility pruning removes makes the plain program infeasible when forced."""
    from kd_planner.contacts.branch_and_bound import BranchAndBoundSettings, solve_branch_and_bound

    sc = load_scenario("stepping_stones")
    settings = replace(sc.settings, dynamics_model="none")
    plain = build_contact_problem(sc.terrain, talos, sc.sequence, settings, compatibility_cuts=False)
    cut = build_contact_problem(sc.terrain, talos, sc.sequence, settings)
    removed = [(n, r) for n in cut.candidates for r in plain.candidates[n] if r not in cut.candidates[n]]
    assert removed

    def infeasible(assignment: dict[int, int]) -> bool:
        try:
            forced = build_contact_problem(
                sc.terrain,
                talos,
                sc.sequence,
                settings,
                fixed_assignment=assignment,
                compatibility_cuts=False,
            )
        except InfeasibleProblem:
            return True
        res = solve_branch_and_bound(forced.program, BranchAndBoundSettings(node_limit=300))
        assert res.status in ("infeasible", "optimal", "node_limit")
        return res.status == "infeasible"

    contacts = sc.sequence.contacts
    for n, r in removed:
        # some related foot (previous / next step, or in contact at the same time) has no surface
        # that works together with r: every pair (r, r') is infeasible in the plain program
        related = [
            m
            for m in plain.candidates
            if m != n
            and (
                sc.sequence.previous_contact(m) == n
                or sc.sequence.previous_contact(n) == m
                or (contacts[m].t_start < contacts[n].t_end and contacts[n].t_start < contacts[m].t_end)
            )
        ]
        assert any(all(infeasible({n: r, m: rm}) for rm in plain.candidates[m]) for m in related), (
            n,
            sc.terrain.surfaces[r].name,
        )


def test_surfaces_with_one_force_set_share_a_force_copy(talos) -> None:
    """Hull copies of f: one per distinct friction pyramid among a contact's candidates."""
    terrain, sequence = _small_walk(2)
    settings = ContactPlannerSettings(dynamics_model="single_iteration", time_step=0.1)
    problem = build_contact_problem(terrain, talos, sequence, settings)
    k = problem.active[2][-1]
    assert len(problem.candidates[2]) >= 2
    copies = [
        name for name in problem.program.names if name.startswith("F[2,") and name.endswith(f",{k}][0]")
    ]
    assert len(copies) == 1  # every tile is flat with mu = 0.7
    slippery = Terrain(terrain.surfaces[:1] + (_tile("b", 0.25, 0.5, z=0.02, mu=0.4),) + terrain.surfaces[2:])
    problem = build_contact_problem(slippery, talos, sequence, settings)
    copies = [
        name for name in problem.program.names if name.startswith("F[2,") and name.endswith(f",{k}][0]")
    ]
    assert len(copies) == 2


def test_hull_and_big_m_agree_and_hull_bound_is_tighter(talos) -> None:
    terrain, sequence = _small_walk(2)
    out = {}
    for formulation in ("hull", "big_m"):
        settings = ContactPlannerSettings(dynamics_model="single_iteration", formulation=formulation)
        problem = build_contact_problem(terrain, talos, sequence, settings)
        nb = problem.program.binaries.size
        root = solve_assignment  # noqa: F841 (documentation of intent)
        from kd_planner.contacts.branch_and_bound import BranchAndBoundSettings, _Relaxations

        relax = _Relaxations(problem.program, BranchAndBoundSettings())
        _, _, root_bound = relax.solve(np.zeros(nb), np.ones(nb), 10.0)
        out[formulation] = (plan_contacts(terrain, talos, sequence, settings).objective, root_bound)
    assert out["hull"][0] == pytest.approx(out["big_m"][0], rel=1e-4)
    # each bound is exact to the solver tolerance (1e-7 abs + 1e-7 rel), so equal bounds may differ by 2e-7
    assert out["hull"][1] >= out["big_m"][1] - 1e-6


def _check_plan(result, terrain, robot, sequence, settings) -> None:
    """Membership (13), reachability, friction, force limits, distance and dynamics of a result."""
    surfaces = {s.name: s for s in terrain.surfaces}
    offsets = effector_offsets(robot, sequence)
    for phase in result.contact_plan.phases:
        assert surfaces[phase.surface].contains(phase.position.tolist(), 1e-6)
        R = np.array(__import__("pinocchio").Quaternion(*phase.orientation[[3, 0, 1, 2]]).matrix())
        np.testing.assert_allclose(R[:, 2], surfaces[phase.surface].normal, atol=1e-9)
    for n, c in enumerate(sequence.contacts):
        prev = sequence.previous_contact(n)
        role = robot.effector(c.effector).role
        if prev is not None and not c.fixed and role == "foot" and settings.reachability == "linear":
            step = result.positions[n] - result.positions[prev]
            lim = sequence.limits_of(c.effector)
            assert np.all(step >= lim.step_min - 1e-6) and np.all(step <= lim.step_max + 1e-6)
    traj = result.trajectory
    if traj is None:
        return
    m, g = robot.mass, GRAVITY
    for j, e in enumerate(traj.effectors):
        for k in range(traj.num_knots):
            f = traj.forces[k, j]
            if not traj.contact_active[k, j]:
                assert np.allclose(f, 0.0)
                continue
            phase = result.contact_plan.active_phase(e, traj.times[k])
            s = surfaces[phase.surface]
            local = s.rotation.T @ f
            assert local[2] >= -1e-6 * m * g
            assert np.all(np.abs(local[:2]) <= s.friction / np.sqrt(2) * local[2] + 1e-5 * m * g)
            assert local[2] <= sequence.limits_of(e).max_force * m * g * (1 + 1e-6) + 1e-6
            dist = np.linalg.norm(phase.position - traj.com[k] - offsets[e])
            assert dist <= sequence.limits_of(e).com_distance + 1e-5
    # linear momentum and CoM follow (4b) exactly with fixed timings
    for k in range(1, traj.num_knots):
        dt = traj.times[k] - traj.times[k - 1]
        lm = traj.lmom[k - 1] + (m * np.array([0, 0, -g]) + traj.forces[k].sum(axis=0)) * dt
        np.testing.assert_allclose(traj.lmom[k], lm, atol=1e-4 * m)
        np.testing.assert_allclose(traj.com[k], traj.com[k - 1] + traj.lmom[k] / m * dt, atol=1e-6)


@pytest.fixture(scope="module")
def push():
    sc = load_scenario("push_recovery")
    robot = load_robot(sc.robot)
    kinematic = plan_contacts(sc.terrain, robot, sc.sequence, replace(sc.settings, dynamics_model="none"))
    dynamic = plan_contacts(sc.terrain, robot, sc.sequence, sc.settings)
    return sc, robot, kinematic, dynamic


def test_push_recovery_dynamics_picks_the_next_tile(push) -> None:
    sc, robot, kinematic, dynamic = push
    assert sc.settings.dynamics_model == "iterative"
    free = range(sc.sequence.num_fixed, len(sc.sequence.contacts))
    assert [kinematic.surfaces[n] for n in free] == ["tile_a", "tile_a"]
    assert [dynamic.surfaces[n] for n in free] == ["tile_b", "tile_b"]
    # capture point x + v / omega of the initial state lies on tile_b; the steps go beyond it
    omega = np.sqrt(GRAVITY / sc.sequence.initial_com[2])
    capture = sc.sequence.initial_com[0] + sc.sequence.initial_lmom[0] / robot.mass / omega
    assert min(dynamic.positions[n][0] for n in free) >= capture - 0.05
    assert dynamic.status == "optimal" and kinematic.status == "optimal"
    _check_plan(dynamic, sc.terrain, robot, sc.sequence, sc.settings)
    _check_plan(kinematic, sc.terrain, robot, sc.sequence, sc.settings)
    # the recovered robot comes to rest
    assert np.linalg.norm(dynamic.lmom[-1] / robot.mass) < 0.1


def test_push_recovery_kinematic_choice_is_worse_under_the_dynamics_model(push) -> None:
    """Forcing the kinematic planner's surfaces on the iterative model costs more (and needs
    the whole torque budget of the relaxation: a larger (12a) residual)."""
    sc, robot, kinematic, dynamic = push
    forced = tuple(
        c if c.fixed else replace(c, surface=kinematic.surfaces[n])
        for n, c in enumerate(sc.sequence.contacts)
    )
    result = plan_contacts(sc.terrain, robot, replace(sc.sequence, contacts=forced), sc.settings)
    assert result.surfaces == kinematic.surfaces
    assert result.objective > 1.2 * dynamic.objective
    assert result.dynamics_residual > dynamic.dynamics_residual


def test_gap_landing_dynamics_lands_beyond_the_gap(talos) -> None:
    sc = load_scenario("gap_crossing")
    robot = load_robot(sc.robot)
    kinematic = plan_contacts(sc.terrain, robot, sc.sequence, replace(sc.settings, dynamics_model="none"))
    dynamic = plan_contacts(sc.terrain, robot, sc.sequence, sc.settings)
    assert set(kinematic.surfaces) == {"takeoff"}
    assert set(dynamic.surfaces) == {"landing"}
    _check_plan(dynamic, sc.terrain, robot, sc.sequence, sc.settings)
    # The kinematic footholds are dynamically infeasible: with those exact positions fixed, the
    # ballistic CoM is out of reach at touch-down.
    fixed = tuple(
        replace(c, position=kinematic.positions[n], surface=kinematic.surfaces[n])
        for n, c in enumerate(sc.sequence.contacts)
    )
    pinned = replace(sc.sequence, contacts=fixed[:-1] + (replace(fixed[-1], position=None),))
    with pytest.raises(InfeasibleProblem):
        plan_contacts(sc.terrain, robot, pinned, sc.settings)
    # ... while they are fine for the kinematic model
    assert (
        plan_contacts(sc.terrain, robot, pinned, replace(sc.settings, dynamics_model="none")).status
        == "optimal"
    )


def test_hand_without_surface_carries_no_force(talos) -> None:
    terrain = Terrain(
        (
            _tile("floor", -0.5, 1.0),
            Surface(
                "rail", np.array([[-0.3, 0.44, 0.8], [1.2, 0.44, 0.8], [1.2, 0.48, 0.8], [-0.3, 0.48, 0.8]])
            ),
        )
    )
    contacts = (
        ContactSpec("left_sole", 0.0, 1.0, position=np.array([0.0, 0.085, 0.0])),
        ContactSpec("right_sole", 0.0, 0.2, position=np.array([0.0, -0.085, 0.0])),
        ContactSpec("left_hand", 0.1, 0.9),
        ContactSpec("right_hand", 0.1, 0.9),
        ContactSpec("right_sole", 0.5, 1.0),
    )
    sequence = ContactSequence(
        contacts,
        initial_com=np.array([0.0, 0.0, 0.87]),
        default_limits=TALOS_LIMITS,
        limits={
            "left_hand": EffectorLimits(com_distance=0.35, max_force=0.5),
            "right_hand": EffectorLimits(com_distance=0.35, max_force=0.5),
        },
        goal=Goal(com=np.array([0.2, 0.0, 0.0]), axes=np.array([1, 1, 0])),
    )
    settings = ContactPlannerSettings(dynamics_model="single_iteration", time_step=0.1)
    result = plan_contacts(terrain, talos, sequence, settings)
    assert result.surfaces[3] == ""  # the right hand cannot reach the rail on the left
    assert result.surfaces[2] in ("rail", "")
    assert "right_hand" not in result.contact_plan.effectors()
    traj = result.trajectory
    assert traj is not None
    j = traj.effectors.index("right_hand")
    assert np.all(traj.forces[:, j] == 0.0)
    assert not traj.contact_active[:, j].any()
    _check_plan(result, terrain, talos, sequence, settings)


def test_soc_reachability_with_yaw_sectors(talos) -> None:
    terrain, sequence = _small_walk(2, velocity=0.0)
    circles = ((np.array([0.0, 0.0]), 0.45),)
    sequence = replace(sequence, default_limits=replace(TALOS_LIMITS, circles=circles))
    settings = ContactPlannerSettings(dynamics_model="none", reachability="soc", yaw_sectors=4)
    result = plan_contacts(terrain, talos, sequence, settings)
    assert result.status == "optimal"
    lo, hi = sequence.yaw_range
    for n in range(2, 4):
        prev = sequence.previous_contact(n)
        assert np.linalg.norm((result.positions[n] - result.positions[prev])[:2]) <= 0.45 + 1e-6
        assert lo - 1e-9 <= result.yaws[n] <= hi + 1e-9
    _check_plan(result, terrain, talos, sequence, settings)


def test_time_varying_model_retimes_and_keeps_order(talos) -> None:
    terrain, sequence = _small_walk(2)
    settings = ContactPlannerSettings(dynamics_model="time_varying", iterations=2, time_step=0.1)
    result = plan_contacts(terrain, talos, sequence, settings)
    steps = np.diff(result.times)
    assert np.all(steps >= 0.05 - 1e-9) and np.all(steps <= 0.15 + 1e-9)
    for phase in result.contact_plan.phases:
        assert phase.t_end > phase.t_start
    result.contact_plan.validate(talos.effector_names)
    assert result.iterations >= 2


def test_no_reachable_surface_names_the_contact(talos) -> None:
    terrain, sequence = _small_walk(2)
    far = Terrain((_tile("a", -0.6, 0.22), _tile("far", 3.0, 4.0)))
    with pytest.raises(InfeasibleProblem, match=r"contact #3 \(left_sole.*cannot be placed"):
        plan_contacts(
            far,
            talos,
            replace(
                sequence,
                contacts=sequence.contacts[:2]
                + (sequence.contacts[2],)
                + (replace(sequence.contacts[3], surface="far"),),
            ),
            ContactPlannerSettings(dynamics_model="none"),
        )


def test_unreachable_goal_names_a_contact(talos) -> None:
    terrain, sequence = _small_walk(2)
    goal = Goal(com=np.array([2.5, 0.0, 0.0]), com_tolerance=0.05, axes=np.array([1, 1, 0]))
    with pytest.raises(InfeasibleProblem, match=r"contact #\d \((left|right)_sole.*cannot be placed"):
        plan_contacts(
            terrain, talos, replace(sequence, goal=goal), ContactPlannerSettings(dynamics_model="none")
        )


def test_limits_give_a_flagged_incumbent(talos) -> None:
    sc = load_scenario("slope_down")
    robot = load_robot(sc.robot)
    settings = replace(sc.settings, dynamics_model="none", node_limit=12)
    result = plan_contacts(sc.terrain, robot, sc.sequence, settings)
    assert result.status == "node_limit"
    assert result.nodes == 12
    assert np.isfinite(result.objective) and result.bound <= result.objective
    assert result.gap == pytest.approx((result.objective - result.bound) / max(1, abs(result.objective)))
    assert len(result.contact_plan.phases) == len(sc.sequence.contacts)


def test_bad_inputs(talos) -> None:
    terrain, sequence = _small_walk(2)
    settings = ContactPlannerSettings(dynamics_model="none")
    with pytest.raises(InvalidSurface, match="no surfaces"):
        plan_contacts(Terrain(()), talos, sequence, settings)
    with pytest.raises(InvalidSurface, match="not a convex polygon"):
        Surface("l", np.array([[0, 0, 0], [1, 0, 0], [0.2, 0.2, 0], [0, 1, 0]], dtype=float))
    with pytest.raises(InvalidMotion, match="must be the first ones"):
        ContactSequence((sequence.contacts[2], sequence.contacts[0]), initial_com=np.array([0, 0, 0.87]))
    with pytest.raises(InvalidMotion, match="no effector 'left_foot'"):
        bad = (replace(sequence.contacts[0], effector="left_foot"),) + sequence.contacts[1:]
        plan_contacts(terrain, talos, replace(sequence, contacts=bad), settings)
    with pytest.raises(InvalidMotion, match="lies on no terrain surface"):
        bad = (replace(sequence.contacts[0], position=np.array([0.0, 3.0, 0.0])),) + sequence.contacts[1:]
        plan_contacts(terrain, talos, replace(sequence, contacts=bad), settings)
    with pytest.raises(InvalidMotion, match="overlap"):
        ContactSequence(
            (sequence.contacts[0], replace(sequence.contacts[0], position=None, t_start=0.2)),
            initial_com=np.array([0, 0, 0.87]),
        )
    with pytest.raises(InvalidMotion, match="dynamics_model='quasi_static'"):
        ContactPlannerSettings(dynamics_model="quasi_static")


def _motion_spec(sc, result, robot):
    """A MotionSpec for the dynamics optimizer of problem (4) from a scenario and a contact plan."""
    from kd_planner.dynamics import DynamicsSettings
    from kd_planner.motion_file import MotionSpec, MotionTargets

    seq = sc.sequence
    steps = round(seq.horizon / sc.settings.time_step)
    offsets = effector_offsets(robot, seq)
    # (4h) is ||p - r|| <= l: the sphere of radius |o_e| + l_e contains ours, ||p - r - o_e|| <= l_e
    distance = {
        e: float(np.linalg.norm(offsets[e]) + seq.limits_of(e).com_distance) for e in robot.effector_names
    }
    dynamics = DynamicsSettings(
        friction_cone="linear",
        max_effector_com_distance=distance,
        max_normal_force=max(seq.limits_of(e).max_force for e in robot.effector_names),
        time_limit_sec=60.0,
    )
    q0 = robot.standing_configuration()
    q0[:3] += seq.initial_com - robot.com(q0)
    dt = seq.horizon / steps
    return MotionSpec(
        robot=robot.name, name=sc.name, knots=steps, dt=dt, dt_min=0.5 * dt, dt_max=1.5 * dt,
        duration=seq.horizon, fixed_duration=True, q0=q0, v0=np.zeros(robot.nv), com0=seq.initial_com,
        lmom0=seq.initial_lmom, amom0=seq.initial_amom, contact_plan=result.contact_plan, terrain=sc.terrain,
        dynamics=dynamics, targets=MotionTargets(lmom=np.zeros(3)),
    )  # fmt: skip


def test_dynamics_optimizer_accepts_the_dynamic_plan_and_rejects_the_kinematic_one() -> None:
    """The motion planner's dynamics stage (problem (4), another implementation) solves the
    dynamics-aware gap landing and finds the kinematic one infeasible."""
    from kd_planner.dynamics import solve_dynamics

    sc = load_scenario("gap_crossing")
    robot = load_robot(sc.robot)
    kinematic = plan_contacts(sc.terrain, robot, sc.sequence, replace(sc.settings, dynamics_model="none"))
    dynamic = plan_contacts(sc.terrain, robot, sc.sequence, sc.settings)
    solved = solve_dynamics(_motion_spec(sc, dynamic, robot), robot)
    assert solved.report.status == "converged"
    assert np.linalg.norm(solved.trajectory.lmom[-1]) < 1e-2 * robot.mass
    with pytest.raises(InfeasibleProblem):
        solve_dynamics(_motion_spec(sc, kinematic, robot), robot)


def test_dynamics_optimizer_solves_the_push_recovery_plan(push) -> None:
    from kd_planner.dynamics import solve_dynamics

    sc, robot, _, dynamic = push
    solved = solve_dynamics(_motion_spec(sc, dynamic, robot), robot)
    assert solved.report.status == "converged"
    assert np.linalg.norm(solved.trajectory.lmom[-1]) < 0.05 * robot.mass


def test_tiny_time_limit_never_hangs() -> None:
    """A time limit shorter than one relaxation: a flagged incumbent or a SolverFailed, no hang."""
    from kd_core import SolverFailed

    sc = load_scenario("slope_down")
    robot = load_robot(sc.robot)
    settings = replace(sc.settings, time_limit_sec=1e-3)
    try:
        result = plan_contacts(sc.terrain, robot, sc.sequence, settings)
    except SolverFailed as exc:
        assert exc.status == "time_limit"
        assert "time_limit_sec=0.001" in str(exc)
    else:
        assert result.status == "time_limit"
        assert result.gap >= 0.0


def test_yaw_sectors_approximate_sine_and_cosine(talos) -> None:
    """The hull-form chords of the SOC model: exact at breakpoints, error <= 1 - cos(w / 2)."""
    terrain, sequence = _small_walk(2, velocity=0.0)
    circles = ((np.array([0.0, 0.0]), 0.45),)
    sequence = replace(sequence, default_limits=replace(TALOS_LIMITS, circles=circles))
    settings = ContactPlannerSettings(dynamics_model="none", reachability="soc", yaw_sectors=4)
    problem = build_contact_problem(terrain, talos, sequence, settings)
    program = problem.program
    lo, hi = sequence.yaw_range
    width = (hi - lo) / 4
    n = 2
    names = program.names
    sector = [i for i, name in enumerate(names) if name.startswith(f"S[{n},")]
    rng = np.random.default_rng(3)
    for _ in range(20):
        theta = rng.uniform(lo, hi)
        h = min(3, int((theta - lo) / width))
        x = np.zeros(program.num_variables)
        x[sector[h]] = 1.0
        x[names.index(f"theta[{n},{h}]")] = theta
        x[names.index(f"yaw[{n}]")] = theta
        cos_e, sin_e = problem.yaw_cos_sin[n]
        approx = np.array([cos_e.value(x)[0], sin_e.value(x)[0]])
        assert np.linalg.norm(approx - [np.cos(theta), np.sin(theta)]) <= 1 - np.cos(width / 2) + 1e-12
        assert np.linalg.norm(approx) <= 1.0 + 1e-12  # the chord lies inside the unit circle
        for corner in (lo + h * width, lo + (h + 1) * width):  # exact at the sector's breakpoints
            x[names.index(f"theta[{n},{h}]")] = corner
            np.testing.assert_allclose(
                [cos_e.value(x)[0], sin_e.value(x)[0]], [np.cos(corner), np.sin(corner)], atol=1e-12
            )


def test_relinearize_equals_a_rebuild(talos) -> None:
    """The iterative model's in-place update of the soft-constraint costs equals building anew."""
    from kd_planner.contacts.formulation import relinearize
    from kd_planner.contacts.planner import _linearization

    terrain, sequence = _small_walk(2)
    settings = ContactPlannerSettings(dynamics_model="iterative", time_step=0.1)
    base = build_contact_problem(terrain, talos, sequence, settings)
    x = solve_assignment(base.program, np.array([1.0, 0.0, 1.0, 0.0])[: base.program.binaries.size])[0]
    if x is None:  # that assignment may be infeasible; take the relaxation's point instead
        from kd_planner.contacts.branch_and_bound import solve_branch_and_bound

        x = solve_branch_and_bound(base.program).x
    assert x is not None
    lin = _linearization(base, x)
    rebuilt = build_contact_problem(terrain, talos, sequence, settings, linearization=lin).program
    updated = relinearize(base, lin)
    np.testing.assert_allclose(updated.q, rebuilt.q, atol=1e-10)
    assert updated.c0 == pytest.approx(rebuilt.c0, abs=1e-10)
    assert (updated.A != rebuilt.A).nnz == 0 and np.array_equal(updated.b, rebuilt.b)
    point = np.random.default_rng(0).normal(size=updated.num_variables)
    assert updated.objective(point) == pytest.approx(rebuilt.objective(point), rel=1e-12)
