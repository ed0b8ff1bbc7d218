r"""Sequential convex optimization of problem (4) with Clarabel (thesis Sec. 3.2.0.3).

Algorithm:

0. Build the conic program once (``build_dynamics_problem``) and create one
   Clarabel solver; later iterations only update values (same CSC patterns).
1. Iteration 0 solves the convex relaxation (Q(p) <= a_bar, no heuristic); if
   it is infeasible, so is problem (4): ``InfeasibleProblem``. A warm start
   skips it and linearizes around the given trajectory. Deviation from the
   thesis, on purpose: with time optimization, iteration 0 keeps the
   timesteps at their nominal value (time products exact at delta = 1) rather
   than relaxing the products with delta too; the fully relaxed time products
   leave (4b) almost unconstrained (residual ~ 10 on the Solo12 jump), and the
   soft-constraint heuristic then settled near that poor first iterate.
2. Phase 1 (full quadratic approximation): every bilinear term through its DC
   split with the heuristic (trust region: sigma_i = sigma_0 c^i; soft
   constraint: eta_1).
3. Phase 2 (time optimization): the cross products keep the second-order
   model, the time products use their first-order model around the previous
   iterate inside a box on delta that shrinks by c each iteration (soft
   constraint: eta_2). Phase 2 starts after ``phase1_iterations`` or once the
   residual is below 100 x tolerance. Without time optimization the two phases
   differ only in eta.
4. After each iteration the residual e (12a) against the integrated sequence
   (12) is computed; stop when e <= tolerance and the cost (4a) changed by at
   most ``objective_tolerance`` (relative) since the previous iteration
   ("converged": feasible and settled; the residual alone would stop at the
   first feasible iterate, often the relaxation of iteration 0, whose cost the
   tie-breaker biases), when e has not
   decreased by ``min_improvement`` (relative) for 3 iterations in the last
   phase ("insufficient_improvement"), at ``max_iterations`` or at the time
   limit. The feasible iterate (e <= tolerance) with the lowest cost (4a) is
   returned, or, when none is feasible, the one with the lowest residual (so
   time optimization never returns a worse motion than the feasible
   nominal-time iterates it started from).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import clarabel
import numpy as np

from kd_core.errors import InfeasibleProblem, SolverFailed
from kd_core.robots import RobotModel
from kd_planner.dynamics.consensus import ConsensusTarget
from kd_planner.dynamics.problem import _FREE, DynamicsProblem, IterationState, build_dynamics_problem
from kd_planner.dynamics.residual import dynamics_residual
from kd_planner.dynamics.settings import DynamicsSettings
from kd_planner.dynamics.soft_constraint import soft_constraint_eta
from kd_planner.dynamics.torque_limits import TorqueLimitRows
from kd_planner.dynamics.trajectory import CentroidalTrajectory
from kd_planner.dynamics.trust_region import SIGMA_RETRIES, SIGMA_RETRY_FACTOR, trust_region_sigma

if TYPE_CHECKING:
    from kd_planner.motion_file import MotionSpec

_NOMINAL_RHO = 1e-7
_ACCEPTED = {"Solved", "AlmostSolved"}
_INFEASIBLE = {"PrimalInfeasible", "AlmostPrimalInfeasible", "DualInfeasible", "AlmostDualInfeasible"}


@dataclass(frozen=True)
class DynamicsReport:
    """How a solve went.

    Attributes:
        status: "converged" | "insufficient_improvement" | "max_iterations" | "time_limit".
        iterations: total convex solves; iterations_per_phase: (phase 1, phase 2), where phase 1
            includes, with time optimization, the ``iterations_nominal_time`` iterations at the
            nominal timesteps that precede it.
        residual_history: e (12a) after each iteration; objective_history: cost (4a) after each;
        residual: e of the returned iterate;
        residual_components: (e_r, e_l, e_k) of the returned iterate.
        objective: cost (4a) of the returned iterate (heuristic terms excluded).
        solve_sec: wall time of the whole solve (assembly included); solve_cpu_sec: CPU time of
            this process for it (the wall time of a loaded machine overstates it); sec_per_iteration: mean
            wall time of one convex iteration (update + Clarabel + residual).
        solver_statuses: Clarabel status of every iteration.
        tolerance: the residual tolerance used; variables, constraints: size of the conic program.
    """

    status: str
    iterations: int
    iterations_per_phase: tuple[int, int]
    iterations_nominal_time: int
    residual_history: tuple[float, ...]
    objective_history: tuple[float, ...]
    residual: float
    residual_components: tuple[float, float, float]
    objective: float
    solve_sec: float
    solve_cpu_sec: float
    sec_per_iteration: float
    solver_statuses: tuple[str, ...]
    tolerance: float
    heuristic: str
    time_optimization: bool
    contact_optimization: bool
    knots: int
    variables: int
    constraints: int

    @property
    def converged(self) -> bool:
        return self.status == "converged"


@dataclass(frozen=True)
class DynamicsResult:
    """Output of ``solve_dynamics``."""

    trajectory: CentroidalTrajectory
    report: DynamicsReport


def _clarabel_settings(time_limit: float) -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False
    s.input_sparse_dropzeros = False
    s.max_iter = 200
    s.time_limit = max(time_limit, 1e-3)
    s.tol_gap_abs = 1e-7
    s.tol_gap_rel = 1e-7
    s.tol_feas = 1e-7
    # The variables are already normalized (settings module); Clarabel's equilibration would be
    # computed once for the first iteration's data and then reused by every data update, and
    # switching it off saved ~15% of the time per iteration on the 100-knot TALOS walk.
    s.equilibrate_enable = False
    return s


class _Clarabel:
    """One Clarabel solver kept across iterations; values updated in place when allowed."""

    def __init__(self, problem: DynamicsProblem, time_limit: float) -> None:
        self.problem = problem
        self.settings = _clarabel_settings(time_limit)
        self.solver: clarabel.DefaultSolver | None = None

    def solve(self, time_limit: float) -> tuple[str, np.ndarray]:
        p = self.problem
        if self.solver is None or not self.solver.is_data_update_allowed():
            self.settings.time_limit = max(time_limit, 1e-3)
            self.solver = clarabel.DefaultSolver(p.P(), p.q(), p.A(), p.b, p.cones, self.settings)
        else:
            self.solver.update(P=p.P_assembler.data(), q=p.q(), A=p.A_assembler.data(), b=p.b)
        solution = self.solver.solve()
        return str(solution.status), np.asarray(solution.x, dtype=float)


def solve_dynamics(
    spec: MotionSpec,
    robot: RobotModel,
    *,
    consensus: ConsensusTarget | None = None,
    torque_limits: TorqueLimitRows | None = None,
    warm_start: CentroidalTrajectory | None = None,
    settings: DynamicsSettings | None = None,
) -> DynamicsResult:
    """Centroidal momentum, wrenches and (optionally) timings and contact locations: problem (4).

    Args:
        spec: the motion (initial state, contact plan, terrain, targets).
        robot: its robot model (mass, effectors).
        consensus: kinematic targets of the kino-dynamic loop (Fig. 3).
        torque_limits: linearized joint torque rows (Sec. 3.4.1.4).
        warm_start: a previous solution with the same knots (skips the initial relaxation).
        settings: overrides ``spec.dynamics``.

    Raises:
        InfeasibleProblem: the convex relaxation (a superset of problem (4)) has no solution,
            or a trust-region iteration stays infeasible after enlarging sigma.
        SolverFailed: Clarabel fails on the first iteration for numerical reasons.
        InvalidMotion: inconsistent inputs (consensus or warm start shapes, phases shorter than dt).
    """
    s = settings or spec.dynamics
    start = time.perf_counter()
    cpu_start = time.process_time()
    problem = build_dynamics_problem(spec, robot, s, consensus, torque_limits)
    solver = _Clarabel(problem, s.time_limit_sec)
    ext_f = problem.ext_force * robot.mass
    ext_t = problem.ext_torque * robot.mass

    if warm_start is not None:
        x_val = problem.vector_from_trajectory(warm_start)
        iteration0 = 1
    else:
        x_val = problem.initial_state().x_val
        iteration0 = 0
    # Stages: 0 = nominal timesteps (time optimization only: the cross products of (4c)-(4d)
    # are converged first with delta frozen), 1 = phase 1 (full quadratic approximation),
    # 2 = phase 2 (first-order time terms). Without time optimization, stage 2 only changes eta.
    stage = 0 if s.time_optimization else 1
    stage_count = [0, 0, 0]
    stage_iter = 0  # iterations in the current stage (sigma and rho schedules restart per stage)
    last_stage = 2 if (s.time_optimization or s.heuristic == "soft_constraint") else 1
    history: list[float] = []
    objectives: list[float] = []
    statuses: list[str] = []
    best: tuple[float, np.ndarray, tuple[float, float, float]] | None = None
    best_rank: tuple[int, float] = (2, np.inf)
    status = "max_iterations"
    stall = 0
    best_e = np.inf
    best_objective = np.inf
    iter_times: list[float] = []
    sigma_scale = 1.0
    iteration = iteration0
    while len(history) < s.max_iterations:
        elapsed = time.perf_counter() - start
        if history and elapsed > s.time_limit_sec:
            status = "time_limit"
            break
        t_iter = time.perf_counter()
        k = stage_iter + (1 if iteration0 == 1 or stage > 0 or not s.time_optimization else 0)
        if s.heuristic == "trust_region":
            # sigma = sigma_0 c^k in each stage, scaled by the enlargements infeasible steps needed
            sigma = (
                _FREE
                if iteration == 0
                else sigma_scale * trust_region_sigma(max(k, 1), s.trust_region_sigma0, s.trust_region_decay)
            )
            eta = 0.0
        else:
            sigma = _FREE
            eta = soft_constraint_eta(iteration, 2 if stage == 2 else 1, s.soft_eta_phase1, s.soft_eta_phase2)
        if stage == 0:
            time_mode, rho = "first_order", _NOMINAL_RHO
        elif stage == 1:
            time_mode, rho = "dc", _FREE
        else:
            time_mode = "first_order"
            rho = sigma_scale * s.time_trust_region * s.trust_region_decay**stage_iter
        state = IterationState(x_val, time_mode, sigma, rho, eta)
        retries = 0
        while True:
            problem.update(state)
            sol_status, x = solver.solve(s.time_limit_sec - (time.perf_counter() - start))
            if sol_status in _ACCEPTED or (
                sol_status not in _INFEASIBLE and np.all(np.isfinite(x)) and iteration > iteration0
            ):
                break
            if sol_status in _INFEASIBLE and iteration == 0 and stage == 0:
                # The nominal timing admits no motion: relax the time products as well (the
                # thesis's first iteration) and let time optimization look for one.
                stage = 1
                state = IterationState(x_val, "dc", _FREE, _FREE, 0.0)
                continue
            if sol_status in _INFEASIBLE and iteration == 0:
                raise InfeasibleProblem(
                    f"{spec.source}: the convex relaxation of problem (4) is infeasible (Clarabel: "
                    f"{sol_status}); no motion satisfies the contact plan, friction cones, CoP boxes, "
                    "length limits and timing bounds",
                    status=sol_status,
                )
            if s.heuristic == "trust_region" and sol_status in _INFEASIBLE and retries < SIGMA_RETRIES:
                retries += 1
                state.sigma *= SIGMA_RETRY_FACTOR
                if stage == 2:
                    state.rho *= SIGMA_RETRY_FACTOR
                sigma_scale *= SIGMA_RETRY_FACTOR
                continue
            if sol_status in _INFEASIBLE:
                raise InfeasibleProblem(
                    f"{spec.source}: iteration {iteration} of problem (4) is infeasible "
                    f"(Clarabel: {sol_status}, heuristic {s.heuristic})",
                    status=sol_status,
                )
            if best is not None:
                break
            raise SolverFailed(f"{spec.source}: Clarabel failed at iteration {iteration}: {sol_status}",
                               status=sol_status)  # fmt: skip
        statuses.append(sol_status)
        if not np.all(np.isfinite(x)):
            status = "solver_failed"
            break
        traj = problem.trajectory(x)
        res = dynamics_residual(traj, ext_f, ext_t)
        objective = problem.task_objective(x)
        history.append(res.value)
        objectives.append(objective)
        stage_count[stage] += 1
        iter_times.append(time.perf_counter() - t_iter)
        # keep the feasible iterate (e <= tolerance) of lowest cost, else the lowest residual
        rank = (0, objective) if res.value <= s.tolerance else (1, res.value)
        if best is None or rank <= best_rank:
            best, best_rank = (res.value, x, (res.com, res.lmom, res.amom)), rank
        settled = len(objectives) >= 2 and abs(
            objectives[-1] - objectives[-2]
        ) <= s.objective_tolerance * max(1.0, abs(objectives[-1]))
        feasible = res.value <= s.tolerance
        # the cost no longer decreases although the iterate is feasible: as good as settled
        if feasible and stage >= 1:
            if objective > (1.0 - s.min_improvement) * best_objective:
                stall += 1
            best_objective = min(best_objective, objective)
        if feasible and stage >= 1 and (settled or stall >= 3):
            status = "converged"
            break
        if stage == last_stage and not feasible:
            stall = stall + 1 if res.value > (1.0 - s.min_improvement) * best_e else 0
            best_e = min(best_e, res.value)
            if stall >= 3:
                status = "insufficient_improvement"
                break
        if stage < last_stage:
            limit = s.phase1_iterations
            # the nominal stage only prepares the cross products; phase 1 must also settle its cost
            ready = res.value <= 100.0 * s.tolerance and (settled or stage == 0)
            if stage_iter + 1 >= limit or ready:
                stage += 1
                stage_iter = 0
                stall = 0
                best_objective = np.inf
            else:
                stage_iter += 1
        else:
            stage_iter += 1
        x_val = x
        iteration += 1
    if best is None:
        raise SolverFailed(
            f"{spec.source}: no iterate within the time limit {s.time_limit_sec:g} s", "MaxTime"
        )
    e, x_best, components = best
    traj = problem.trajectory(x_best)
    solve_sec = time.perf_counter() - start
    report = DynamicsReport(
        status=status,
        iterations=len(history),
        iterations_per_phase=(stage_count[0] + stage_count[1], stage_count[2]),
        iterations_nominal_time=stage_count[0],
        residual_history=tuple(history),
        objective_history=tuple(objectives),
        residual=e,
        residual_components=components,
        objective=problem.task_objective(x_best),
        solve_sec=solve_sec,
        solve_cpu_sec=time.process_time() - cpu_start,
        sec_per_iteration=float(np.mean(iter_times)) if iter_times else 0.0,
        solver_statuses=tuple(statuses),
        tolerance=s.tolerance,
        heuristic=s.heuristic,
        time_optimization=s.time_optimization,
        contact_optimization=s.contact_optimization,
        knots=spec.knots,
        variables=problem.layout.n,
        constraints=problem.n_rows,
    )
    return DynamicsResult(traj, report)
