r"""The strict two-rank cascade of QPs of the hierarchical inverse dynamics (thesis Sec. 5.5.3, Table 1).

Decision variables x = [q̈; λ] (see ``layout``). Hard rows, kept at every level:
the floating-base rows of the EoM (equality), the friction pyramids, the CoP boxes
of flat contacts and the torque limits on the recovered torques (inequalities).

Level 1 (rank 1, Table 1: stance effector acceleration task):

    x₁ = argmin  w₁ ||J_c q̈ − b_c||² + ε ||D x||²   s.t. hard rows,

Level 2 (rank 2, Table 1: force, momentum rate, base orientation, joint
acceleration and swing acceleration tasks, each weighted):

    x₂ = argmin  Σ_i ||W_i^{1/2} (J_i x − b_i)||² + ε ||D x||²
         s.t. hard rows,  J_c q̈ = J_c q̈₁.

Keeping J_c q̈ = J_c q̈₁ is exact strict priority: the level-1 objective is a strictly
convex function of J_c q̈, so its optimal set is {x feasible : J_c q̈ = J_c q̈₁}; level 2
cannot degrade rank 1 by any amount. When level 1 reaches its target (residual below
``exact_tolerance``, the usual case) the target itself, J_c q̈ = b_c, is used. The
regularization ε ||D x||² (D = diag(1 on q̈, 1/m on λ)) only selects the minimum-norm
point among equally good ones; ε defaults to 1e-6.

Fast path: rank 1 is first tried exactly — level 2 with J_c q̈ = b_c. If that QP is
solved with every row within ``exact_tolerance``, the level-1 optimum is zero and
this single QP *is* the cascade (the level-1 optimal set is then exactly
{x feasible : J_c q̈ = b_c}). Only when it fails (a stance acceleration that the
torque limits and friction cannot produce) are level 1 and level 2 solved in turn;
then the level-1 optimum is determined up to the O(ε) effect of the regularization.
Level 1 then also carries the rank-2 objective scaled by ``level1_task_blend`` (1e-3),
which only breaks ties among rank-1 optima; if proxsuite fails on the (degenerate)
level-2 feasible set, the level-1 point is returned: rank 1 optimal and every hard
row satisfied, rank 2 only approximately optimal (reported in ``status``).

Both QPs are dense proxsuite problems created once per contact configuration
(stance set, contact kinds, swing set) with all matrices preallocated, and warm
started from the previous tick of the same configuration. Torques are recovered
from the actuated rows: τ = M_a q̈ + n_a − J_{c,a}ᵀ λ.

Active-set shortcut of the fast path: before proxsuite, the fast-path QP is solved
as the linear KKT system of its equalities plus the inequalities that were active
at the previous tick of the configuration (none, usually), held at their bounds,

    [H  Eᵀ] [x]   [−g]
    [E  0 ] [y] = [ e],   E = [A₀; J_c 0; C_S],  e = [b₀; b_c; bound_S]

(one LU factorization, LAPACK ``dgesv``). Its solution is accepted only if it *is*
the QP optimum: every equality and inequality row holds to ``exact_tolerance`` and
every multiplier of C_S has the sign of its bound (the KKT conditions of the QP, so
nothing is approximated). Otherwise proxsuite solves the QP as before, and its
active set seeds the next tick. In steady stance no inequality is active and the
shortcut replaces the proxsuite solve.

The rank-2 Hessian is built from a per-configuration constant part (the selection
tasks with ``constant_hessian`` and the regularization, rebuilt when a weight
changes) plus the state-dependent tasks (momentum rate, swing); the contact-only
rows (friction pyramids, CoP boxes) are copied into the stacked C only when the
contacts change.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import proxsuite
import scipy.optimize
from scipy.linalg import lapack

from kd_core.errors import KdError
from kd_core.robots import RobotModel
from kd_feedback.hid.base import Constraint, ContactRows, Task
from kd_feedback.hid.base_orientation import BaseOrientationTask
from kd_feedback.hid.center_of_pressure import CenterOfPressure
from kd_feedback.hid.contact_force import ContactForceTask
from kd_feedback.hid.floating_base import FloatingBaseDynamics
from kd_feedback.hid.friction_cone import FrictionCone
from kd_feedback.hid.joint_posture import JointPostureTask
from kd_feedback.hid.layout import Contact, VariableLayout
from kd_feedback.hid.momentum_rate import MomentumRateTask
from kd_feedback.hid.stance_acceleration import StanceAccelerationTask
from kd_feedback.hid.state import DynamicsState
from kd_feedback.hid.swing_acceleration import SwingAccelerationTask
from kd_feedback.hid.torque_limits import TorqueLimits

_SOLVED = proxsuite.proxqp.PROXQP_SOLVED


@dataclass(frozen=True)
class HidSettings:
    """Weights, gains and solver settings of the inverse dynamics.

    Weights are per row of tasks whose rows are in m/s² (momentum and force rows
    are divided by the robot mass), so they compare across robots.
    ``active_set_shortcut``: try the fast-path QP as a KKT system first (module docstring);
    False always runs proxsuite.

    Rank-2 weights (``scripts/bench/execution.py``, every shipped motion executed by the
    controller in the library MuJoCo simulator): with ``weight_base_orientation`` = 0.3 and
    ``weight_momentum_angular`` = 0.5 the base-orientation accelerations win over the
    vertical momentum rate in Solo12's two-leg stances; 0.1 / 0.1 (with the controller's
    ``plan_swing_weight``) keep pace standing. ``weight_swing`` stays 1: the controller
    lowers it while a plan executes, and balance needs it to land airborne feet.

    ``weight_momentum_linear`` / ``weight_momentum_angular`` = None (the default) take the
    robot's value of ``ROBOT_MOMENTUM_WEIGHTS`` (``for_robot``; the inverse dynamics resolves
    them for its robot), an explicit number is used as given.
    """

    friction_facets: int = 4
    friction: float = 0.7
    torque_limit_scale: float = 1.0
    stance_velocity_gain: float = 10.0
    weight_force: float = 1e-2
    weight_momentum_linear: float | None = None
    weight_momentum_angular: float | None = None
    weight_base_orientation: float = 0.1
    weight_posture: float = 0.05
    weight_swing: float = 1.0
    base_kp: float = 100.0
    base_kd: float = 20.0
    posture_kp: float = 100.0
    posture_kd: float = 20.0
    swing_kp: float = 400.0
    swing_kd: float = 40.0
    regularization: float = 1e-6
    eps_abs: float = 1e-9
    max_iter: int = 2000
    fast_path_max_iter: int = 200
    level1_task_blend: float = 1e-3
    eps_primal_infeasibility: float = 1e-12
    fast_path_eps_primal_infeasibility: float = 1e-12
    exact_tolerance: float = 1e-7
    failure_violation: float = 1e-4
    saturation_tolerance: float = 1e-3
    infeasible_momentum_residual: float = 1.0
    active_set_shortcut: bool = True

    def __post_init__(self) -> None:
        for name in ("regularization", "eps_abs", "friction", "torque_limit_scale"):
            value = getattr(self, name)
            if not value > 0.0:
                raise KdError(f"HidSettings.{name}={value} must be > 0")
        if self.friction_facets < 3:
            raise KdError(f"HidSettings.friction_facets={self.friction_facets} must be >= 3")
        for name in ("weight_momentum_linear", "weight_momentum_angular"):
            value = getattr(self, name)
            if value is not None and not value >= 0.0:
                raise KdError(f"HidSettings.{name}={value} must be >= 0 or None (the robot's default)")

    def for_robot(self, robot_name: str) -> HidSettings:
        """These settings with the momentum-rate weights left at None set from
        ``ROBOT_MOMENTUM_WEIGHTS`` (robot ``robot_name``, else its ``"default"`` row)."""
        linear, angular = ROBOT_MOMENTUM_WEIGHTS.get(robot_name, ROBOT_MOMENTUM_WEIGHTS["default"])
        return dataclasses.replace(
            self,
            weight_momentum_linear=linear
            if self.weight_momentum_linear is None
            else self.weight_momentum_linear,
            weight_momentum_angular=(
                angular if self.weight_momentum_angular is None else self.weight_momentum_angular
            ),
        )


#: Rank-2 momentum-rate weights (linear, angular rows) per robot, the one place they are set.
#: The other rank-2 rows are joint (rad/s²) and base/foot accelerations; with the momentum rows
#: in m/s² (divided by the mass) the balance between them depends on the robot.
#: ``scripts/bench/execution.py`` (library MuJoCo loop, every shipped motion):
#: - default (Talos): (1.0, 0.1), see ``HidSettings``.
#: - solo12: (10.0, 10.0). Solo12's legs are light, so its plans move the joints at tens of
#:   rad/s² (bound, gallop up to ~100 rad/s² between knots); in the two-leg stances of bound,
#:   gallop and pace the plan's base pitch and joint accelerations do not match the plan's
#:   wrenches in the direction the two point contacts cannot act on (the moment about the line
#:   through the feet), so at (1.0, 0.1) the posture, base-orientation and swing rows (costs of
#:   10²-10³ on the plan's own state) win over the momentum rate: bound fell at 0.84 s, gallop at
#:   0.78 s. At (10, 10) both complete (CoM rms 3.8 / 4.4 cm) and jump, trot, walk, pace and
#:   step_over_box still do; at (30, 30) pace falls and the base-orientation rows lose too much
#:   (rearing tilts the base by 55 deg).
ROBOT_MOMENTUM_WEIGHTS: dict[str, tuple[float, float]] = {
    "default": (1.0, 0.1),
    "solo12": (10.0, 10.0),
}


@dataclass(frozen=True)
class HidSolution:
    """Result of one cascade solve.

    Attributes:
        success: both levels solved and every hard row holds to ``failure_violation``.
        status: "solved" or what failed.
        tau: (n_joints,) joint torques [N m]; qdd: (nv,) accelerations; wrenches: (n_force,)
            stacked contact wrenches (layout order, world axes, about the frame origins).
        stance: stance effectors in layout order; swing: swing effectors.
        stance_residual: ||J_c q̈ + J̇_c q̇ + K_v J_c q̇|| at the solution [m/s²] (rank 1).
        momentum_residual: ||(A q̈ + Ȧ q̇ − ḣ_des)/m|| [m/s²].
        violation: largest violation of the hard rows.
        torque_saturated: some |τ_j| within ``saturation_tolerance`` of its limit.
        saturated: torque saturated, or rank 1 not met exactly, or the momentum rate
            reference out of reach (residual above ``infeasible_momentum_residual``).
        iterations: proxsuite iterations of both levels (0: the fast path was solved by
            the active-set shortcut); solve_time_us: wall time of the whole solve
            (matrix building + QPs) [µs].
        levels: 1 (fast path) or 2 (level 1 then level 2 solved in turn).
        shortcut: the fast path was solved from its KKT system (module docstring).
    """

    success: bool
    status: str
    tau: np.ndarray
    qdd: np.ndarray
    wrenches: np.ndarray
    stance: tuple[str, ...]
    swing: tuple[str, ...]
    stance_residual: float
    momentum_residual: float
    violation: float
    torque_saturated: bool
    saturated: bool
    iterations: int
    solve_time_us: float
    levels: int = field(default=2)
    shortcut: bool = False


class _Problem:
    """Preallocated matrices and proxsuite solvers of one contact configuration."""

    def __init__(
        self, layout: VariableLayout, hard: tuple[Constraint, ...], settings: HidSettings, mass: float
    ) -> None:
        self.layout = layout
        nx = layout.nx
        # hard inequality rows: (constraint, its rows in C, rows depend on the contacts only)
        self.hard_rows: list[tuple[Constraint, slice, bool]] = []
        r = 0
        for constraint in hard:
            n = constraint.num_inequalities(layout)
            if n:
                self.hard_rows.append((constraint, slice(r, r + n), isinstance(constraint, ContactRows)))
                r += n
        self.n_in = n_in = r
        self.torque_rows = next(rows for c, rows, _ in self.hard_rows if isinstance(c, TorqueLimits))
        self.rows_contacts: tuple[Contact, ...] | None = None  # contacts of the contact-only rows in C
        self.C = np.zeros((n_in, nx))
        self.l = np.zeros(n_in)
        self.u = np.zeros(n_in)
        self.H = np.zeros((nx, nx))
        self.g = np.zeros(nx)
        self.H_static = np.zeros((nx, nx))  # constant-Hessian tasks + regularization
        self.static_key: tuple | None = None
        self.tasks: list[Task] | None = None  # the rank-2 tasks with rows in this layout
        n_eq2 = 6 + layout.n_force
        self.A2 = np.zeros((n_eq2, nx))
        self.b2 = np.zeros(n_eq2)
        self.reg = np.full(nx, settings.regularization)
        self.reg[layout.nv :] /= mass**2
        self.H1 = np.zeros((nx, nx))
        self.g1 = np.zeros(nx)
        self.diagonal = np.diag_indices(nx)
        self.qp1 = self._make(nx, 6, n_in, settings) if layout.n_force else None
        self.qp2 = self._make(nx, n_eq2, n_in, settings)
        self.started1 = False
        self.started2 = False
        self.healthy1 = True
        self.healthy2 = True
        # active-set shortcut (HierarchicalInverseDynamics._solve_kkt): the working set of the last
        # solution, linearly independent inequality rows held at a bound (True: the upper one)
        self.active = np.zeros(0, dtype=int)
        self.active_upper = np.zeros(0, dtype=bool)
        self._kkt: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.Cx = np.zeros(n_in)

    def kkt_buffers(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(n, n) matrix and (n,) right-hand side of a KKT system with n rows."""
        buffers = self._kkt.get(n)
        if buffers is None:
            buffers = (np.zeros((n, n)), np.zeros(n))
            self._kkt[n] = buffers
        return buffers

    @staticmethod
    def _make(nx: int, n_eq: int, n_in: int, settings: HidSettings):  # type: ignore[no-untyped-def]
        qp = proxsuite.proxqp.dense.QP(nx, n_eq, n_in)
        qp.settings.eps_abs = settings.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = settings.max_iter
        qp.settings.verbose = False
        qp.settings.compute_timings = False
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        # proxsuite's default primal-infeasibility threshold (1e-4) declares feasible problems of this
        # size and scaling infeasible (seen on Solo12 trot ticks whose free-fall point is feasible);
        # level 1 and the level-2 refinement are feasible by construction, so only a tiny threshold
        qp.settings.eps_primal_inf = settings.eps_primal_infeasibility
        return qp


class HierarchicalInverseDynamics:
    """Table 1 of the thesis as a strict cascade of two proxsuite QPs (module docstring).

    Usage per tick: ``state.update(q, v)``; set the task references
    (``force.set_reference``, ``momentum.set_reference``, ...); then
    ``solve(state, contacts, swing)``.

    Attributes (the tasks and constraints, for references and inspection):
        floating_base, friction_cone, center_of_pressure, torque_limits: hard rows.
        stance_acceleration: the rank-1 task.
        force, momentum, base_orientation, posture, swing: the rank-2 tasks.
    """

    def __init__(self, robot: RobotModel, settings: HidSettings | None = None) -> None:
        self.robot = robot
        self.settings = (settings or HidSettings()).for_robot(robot.name)
        s = self.settings
        assert s.weight_momentum_linear is not None and s.weight_momentum_angular is not None
        self.nv = robot.nv
        self.mass = robot.mass
        self.kinds = {e.name: e.contact for e in robot.end_effectors}
        self.floating_base = FloatingBaseDynamics()
        self.friction_cone = FrictionCone(s.friction_facets)
        self.center_of_pressure = CenterOfPressure()
        self.torque_limits = TorqueLimits(robot.tau_max, s.torque_limit_scale)
        self.stance_acceleration = StanceAccelerationTask(1.0, s.stance_velocity_gain)
        self.force = ContactForceTask(robot.mass, s.weight_force)
        self.momentum = MomentumRateTask(robot.mass, s.weight_momentum_linear, s.weight_momentum_angular)
        self.base_orientation = BaseOrientationTask(s.weight_base_orientation, s.base_kp, s.base_kd)
        self.posture = JointPostureTask(robot.num_joints, s.weight_posture, s.posture_kp, s.posture_kd)
        self.swing = SwingAccelerationTask(self.kinds, s.weight_swing, s.swing_kp, s.swing_kd)
        self.hard: tuple[Constraint, ...] = (self.friction_cone, self.center_of_pressure, self.torque_limits)
        self.rank2: tuple[Task, ...] = (
            self.force,
            self.momentum,
            self.base_orientation,
            self.posture,
            self.swing,
        )
        self._problems: dict[tuple, _Problem] = {}
        self._last: tuple[tuple[Contact, ...], tuple[str, ...], _Problem] | None = None
        self._zero_tau = np.zeros(self.nv)
        self._aba_data = robot.model.createData()  # free-fall guess without touching the tick's data

    # -- configuration -------------------------------------------------------------------------

    def layout_for(self, contacts: tuple[Contact, ...], swing: tuple[str, ...] = ()) -> VariableLayout:
        """The (cached) layout of a contact configuration."""
        return self._problem(contacts, swing).layout

    def _problem(self, contacts: tuple[Contact, ...], swing: tuple[str, ...]) -> _Problem:
        last = self._last
        if last is not None and contacts is last[0] and swing == last[1]:
            return last[2]
        stance = tuple(c.effector for c in contacts)
        kinds = tuple(c.kind for c in contacts)
        key = (stance, kinds, tuple(swing))
        problem = self._problems.get(key)
        if problem is None:
            for c in contacts:
                if c.effector not in self.kinds:
                    raise KdError(
                        f"contact {c.effector!r} is not an effector of {self.robot.name!r}; "
                        f"valid: {sorted(self.kinds)}"
                    )
            overlap = set(stance) & set(swing)
            if overlap or len(set(stance)) != len(stance):
                raise KdError(f"an effector is listed twice in stance={stance} / swing={swing}")
            layout = VariableLayout(self.nv, stance, kinds, tuple(swing))
            problem = _Problem(layout, self.hard, self.settings, self.mass)
            self._problems[key] = problem
        self._last = (contacts, tuple(swing), problem)
        return problem

    # -- solve ---------------------------------------------------------------------------------

    def build_hard_rows(
        self,
        state: DynamicsState,
        layout: VariableLayout,
        problem: _Problem,
        contacts: tuple[Contact, ...] | None = None,
    ) -> None:
        """Stack the hard inequalities into problem.C, l, u; rows that depend on the contacts
        only are copied when ``contacts`` is not the tuple they were copied for (always if None)."""
        fresh = contacts is None or contacts is not problem.rows_contacts
        for constraint, rows, contact_only in problem.hard_rows:
            if contact_only and not fresh:
                continue
            constraint.fill_qp_inequalities(state, layout, problem.C[rows], problem.l[rows], problem.u[rows])
        problem.rows_contacts = contacts

    def _build_rank2_objective(self, state: DynamicsState, layout: VariableLayout, problem: _Problem) -> None:
        """H = constant part (selection tasks + regularization, cached per weights) + state-dependent
        tasks; g from every task."""
        H, g = problem.H, problem.g
        tasks = problem.tasks
        if tasks is None:  # task dimensions depend on the layout only
            tasks = problem.tasks = [task for task in self.rank2 if task.dimension(layout)]
        key = tuple(task.weight for task in tasks if task.constant_hessian)
        if key != problem.static_key:
            static = problem.H_static
            static[:] = 0.0
            scratch = np.zeros(layout.nx)
            for task in tasks:
                if task.constant_hessian:
                    task.add_qp_objective(state, layout, static, scratch)
            static[problem.diagonal] += problem.reg
            problem.static_key = key
        np.copyto(H, problem.H_static)
        g[:] = 0.0
        for task in tasks:
            if task.constant_hessian:
                task.add_qp_gradient(state, layout, g)
            else:
                task.add_qp_objective(state, layout, H, g)

    def _solve_kkt(
        self, problem: _Problem, A: np.ndarray, b: np.ndarray, tolerance: float
    ) -> tuple[np.ndarray, float] | None:
        """The active-set shortcut (module docstring): (x, violation) if the KKT solution with the
        last working set is the optimum of the fast-path QP, else None."""
        H, g = problem.H, problem.g
        nx, n_eq = H.shape[0], A.shape[0]
        active = problem.active
        n_act = active.shape[0]
        n = nx + n_eq + n_act
        K, rhs = problem.kkt_buffers(n)
        K[:nx, :nx] = H
        K[nx : nx + n_eq, :nx] = A
        K[:nx, nx : nx + n_eq] = A.T
        K[nx:, nx:] = 0.0
        np.negative(g, out=rhs[:nx])
        rhs[nx : nx + n_eq] = b
        if n_act:
            rows = problem.C[active]
            K[nx + n_eq :, :nx] = rows
            K[:nx, nx + n_eq :] = rows.T
            rhs[nx + n_eq :] = np.where(problem.active_upper, problem.u[active], problem.l[active])
        # K is symmetric: its C-ordered buffer is its own Fortran-ordered transpose, factorized in place
        _, _, solution, info = lapack.dgesv(K.T, rhs, overwrite_a=1, overwrite_b=0)
        if info != 0:
            return None
        x = solution[:nx]
        y = solution[nx : nx + n_eq]
        # stationarity H x + g + Aᵀ y + C_Sᵀ z = 0 rechecked: an almost singular K must not slip through
        stationarity = H @ x
        stationarity += g
        stationarity += A.T @ y
        if n_act:
            z = solution[nx + n_eq :]  # multipliers: >= 0 at an upper bound, <= 0 at a lower one
            upper = problem.active_upper
            if (z[upper] < -tolerance).any() or (z[~upper] > tolerance).any():
                return None
            stationarity += rows.T @ z
        if not float(np.abs(stationarity).max()) <= tolerance * max(1.0, float(np.abs(g).max())):
            return None  # also catches NaN
        violation = self._violation(problem, A, b, x)
        if not violation <= tolerance:
            return None
        return x, violation

    def _record_active_set(self, problem: _Problem, z: np.ndarray) -> None:
        """Working set of a proxsuite solution for the next tick's shortcut: the rows whose multiplier
        is away from zero, made linearly independent. An unloaded contact (zero force) has every row
        of its cone active, dependent; of these only the support of a nonnegative combination giving
        the same multiplier (NNLS, at most one row per force component) is kept."""
        if not problem.n_in:
            return
        scale = max(1.0, float(np.max(np.abs(z))))
        active = np.flatnonzero(np.abs(z) > 1e-9 * scale)
        keep = np.ones(active.shape[0], dtype=bool)
        layout = problem.layout
        contact_only = np.zeros(problem.n_in, dtype=bool)
        for _, rows, only in problem.hard_rows:
            contact_only[rows] = only
        for name in layout.stance:
            cols = layout.force_slices[name]
            outside = np.ones(layout.nx, dtype=bool)
            outside[cols] = False
            group = [
                k
                for k, i in enumerate(active)
                if contact_only[i] and not np.any(problem.C[i, outside]) and np.any(problem.C[i, cols])
            ]
            if len(group) < 2:
                continue
            sub = problem.C[active[group]][:, cols]
            if np.linalg.matrix_rank(sub) == len(group):
                continue
            signed = np.sign(z[active[group]])[:, None] * sub
            mu = signed.T @ np.abs(z[active[group]])
            w, _ = scipy.optimize.nnls(signed.T, mu)
            support = w > 1e-9 * max(1.0, float(np.max(w)))
            keep[np.asarray(group)[~support]] = False
        problem.active = active[keep]
        problem.active_upper = z[problem.active] > 0.0

    @staticmethod
    def _violation(problem: _Problem, A: np.ndarray, b: np.ndarray, x: np.ndarray) -> float:
        """Largest violation of A x = b and of the hard inequalities at x."""
        worst = float(np.abs(A @ x - b).max())
        if problem.n_in:
            Cx = problem.C @ x
            worst = max(worst, float((problem.l - Cx).max()), float((Cx - problem.u).max()))
        return worst

    def _solve_qp(self, problem: _Problem, level: int, H, g, A, b, guess=None, cold=False):  # type: ignore[no-untyped-def]
        """Solve one level; warm start from the previous solve of this level if it succeeded,
        from ``guess`` (primal) if given, else cold (a failed result must not seed the next)."""
        qp = problem.qp1 if level == 1 else problem.qp2
        assert qp is not None
        C = problem.C if problem.n_in else None
        lo = problem.l if problem.n_in else None
        hi = problem.u if problem.n_in else None
        started = problem.started1 if level == 1 else problem.started2
        healthy = problem.healthy1 if level == 1 else problem.healthy2
        if started:
            qp.update(H, g, A, b, C, lo, hi, update_preconditioner=False)
        else:
            qp.init(H, g, A, b, C, lo, hi)
            if level == 1:
                problem.started1 = True
            else:
                problem.started2 = True
        guesses = proxsuite.proxqp.InitialGuess
        if guess is not None:
            qp.settings.initial_guess = guesses.WARM_START
            qp.solve(guess, None, None)
        elif cold or (started and not healthy):
            qp.settings.initial_guess = guesses.EQUALITY_CONSTRAINED_INITIAL_GUESS
            qp.solve()
        else:
            qp.solve()
        qp.settings.initial_guess = guesses.WARM_START_WITH_PREVIOUS_RESULT
        ok = qp.results.info.status == _SOLVED
        if level == 1:
            problem.healthy1 = ok
        else:
            problem.healthy2 = ok
        return qp.results

    def solve(
        self, state: DynamicsState, contacts: tuple[Contact, ...], swing: tuple[str, ...] = ()
    ) -> HidSolution:
        """Solve the cascade at the current state and task references.

        Never raises on numerical trouble: a failed level yields ``success=False`` with
        the status, and the caller (the controller) sends a safe command.
        """
        start = time.perf_counter()
        problem = self._problem(contacts, swing)
        layout = problem.layout
        s = self.settings
        layout.update(state)
        self.friction_cone.set_contacts(contacts)
        self.center_of_pressure.set_contacts(contacts)
        A2, b2 = problem.A2, problem.b2
        A0, b0 = A2[:6], b2[:6]  # the floating-base rows head the level-2 equalities
        self.floating_base.fill_qp_equalities(state, layout, A0, b0)
        self.build_hard_rows(state, layout, problem, contacts)
        iterations = 0
        status = "solved"
        success = True
        nv = layout.nv

        stance_target = np.zeros(0)
        if layout.n_force:
            stance_target = self.stance_acceleration.compute_target(state, layout)
            A2[6:, :nv] = layout.Jc
            b2[6:] = stance_target
        self._build_rank2_objective(state, layout, problem)
        levels = 1
        # Fast path: rank 1 met exactly (its optimum is zero), then one QP is the whole cascade.
        # First the active-set shortcut (its answer is the QP optimum, checked), else proxsuite.
        shortcut = self._solve_kkt(problem, A2, b2, s.exact_tolerance) if s.active_set_shortcut else None
        if shortcut is not None:
            x, fast_violation = shortcut
            x = x.copy()
            exact = True
        else:
            # the exact attempt may be infeasible for real (torque limits): bounded by fast_path_max_iter
            problem.qp2.settings.max_iter = s.fast_path_max_iter if layout.n_force else s.max_iter
            if layout.n_force:
                problem.qp2.settings.eps_primal_inf = s.fast_path_eps_primal_infeasibility
            res2 = self._solve_qp(problem, 2, problem.H, problem.g, A2, b2)
            problem.qp2.settings.max_iter = s.max_iter
            problem.qp2.settings.eps_primal_inf = s.eps_primal_infeasibility
            iterations += int(res2.info.iter)
            solved = res2.info.status == _SOLVED
            fast_violation = self._violation(problem, A2, b2, res2.x) if solved else math.inf
            exact = fast_violation <= s.exact_tolerance
            if exact:
                self._record_active_set(problem, res2.z)
        if layout.n_force and not exact:
            # Rank 1 not reachable exactly: level 1 (least squares) then level 2 keeping its optimum.
            levels = 2
            H, g = problem.H1, problem.g1
            J1 = self.stance_acceleration.compute_jacobian(state, layout)
            np.dot(J1.T, J1, out=H)
            H += s.level1_task_blend * problem.H
            H[problem.diagonal] += problem.reg
            np.dot(J1.T, stance_target, out=g)
            g *= -1.0
            g += s.level1_task_blend * problem.g
            # Level 1 is always feasible: free fall (q̈ = ABA(q, q̇, 0), λ = 0, τ = 0) satisfies every
            # hard row. Start from that point, so proxsuite never sees an infeasible warm start.
            feasible = np.zeros(layout.nx)
            feasible[:nv] = pin.aba(state.model, self._aba_data, state.q, state.v, self._zero_tau)
            res1 = self._solve_qp(problem, 1, H, g, A0, b0, guess=feasible)
            iterations += int(res1.info.iter)
            if res1.info.status != _SOLVED:  # retry once from the equality-constrained guess
                res1 = self._solve_qp(problem, 1, H, g, A0, b0, cold=True)
                iterations += int(res1.info.iter)
            if res1.info.status != _SOLVED:
                success, status = False, f"level 1: {res1.info.status.name}"
            x1 = res1.x.copy()
            b2[6:] = layout.Jc @ x1[:nv]
            res2 = self._solve_qp(problem, 2, problem.H, problem.g, A2, b2, guess=x1)
            iterations += int(res2.info.iter)
            if success and (res2.info.status != _SOLVED or self._violation(problem, A2, b2, res2.x) > 1e-6):
                # proxsuite can fail on the degenerate feasible set of level 2; x1 is then the answer:
                # rank 1 optimal, hard rows met, rank 2 only as the small blend of level 1.
                status = "solved (level 2 kept level 1: refinement failed)"
                x = x1
            else:
                x = res2.x.copy()
        elif shortcut is None:
            x = res2.x.copy()
            if res2.info.status != _SOLVED:
                success, status = False, f"level 2: {res2.info.status.name}"
        tau = problem.C[problem.torque_rows] @ x  # τ = T x + t₀, T: the torque-limit rows (torque_map)
        tau += state.nle[6:]

        # Checks on the returned solution (cheap: a few matrix-vector products).
        if not np.isfinite(x).all():
            success, status, violation = False, "non-finite solution", float("inf")
        elif exact:
            violation = max(fast_violation, 0.0)  # the fast-path rows include every hard row
        else:
            violation = max(self._violation(problem, A0, b0, x), 0.0)
            if success and violation > s.failure_violation:
                success, status = False, f"hard rows violated by {violation:.3g}"
        if layout.n_force:
            r1 = layout.Jc @ x[:nv] - stance_target
            stance_residual = math.sqrt(float(r1 @ r1))
        else:
            stance_residual = 0.0
        r2 = state.A @ x[:nv] + state.dA_v - self.momentum.reference
        momentum_residual = math.sqrt(float(r2 @ r2)) / self.mass
        limit = self.torque_limits.tau_max
        torque_saturated = bool((np.abs(tau) >= limit * (1.0 - s.saturation_tolerance)).any())
        # In flight the momentum rate is gravity whatever the reference: not a saturation.
        saturated = (
            torque_saturated
            or stance_residual > 1e3 * s.exact_tolerance
            or (layout.n_force > 0 and momentum_residual > s.infeasible_momentum_residual)
        )
        return HidSolution(
            success=success,
            status=status,
            tau=tau,
            qdd=x[:nv],
            wrenches=x[nv:],
            stance=layout.stance,
            swing=layout.swing,
            stance_residual=stance_residual,
            momentum_residual=momentum_residual,
            violation=violation,
            torque_saturated=torque_saturated,
            saturated=saturated,
            iterations=iterations,
            solve_time_us=(time.perf_counter() - start) * 1e6,
            levels=levels,
            shortcut=shortcut is not None,
        )
