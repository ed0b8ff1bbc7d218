r"""Problem (4) assembled once as a sparse conic program (Clarabel form).

Variables (normalized units, see ``settings``), knots t = 1..N (knot 0 is the
given initial state), active pairs a = (t, e) from the nominal contact plan:

    r_t, l_t = l/m, k_t = k/m            (3 each)     centroidal state
    delta_t = Delta_t / dt               (time optimization only, (4f))
    f_a = f / (m g0)                     (3)          contact force, world frame
    z_a (2), tau_a = tau / m (1)         flat contacts: CoP offset in the sole frame, normal torque
    p_j (3)                              contact frame origin of contact phase j
    a_bar, b_bar                         per bilinear term, (11)
    eps_a, eps_b                         per bilinear term, soft-constraint slacks (that heuristic only)

Constraints:

    (4b)  r_t = r_{t-1} + dt (l_t delta_t)
          l_t = l_{t-1} + dt (g + f_ext/m) delta_t + dt g0 ((sum_e f_a) delta_t)
          k_t = k_{t-1} + dt (tau_ext/m) delta_t + dt (kappa_t delta_t)
    (4c)-(4d) kappa_t = sum_e g0 (c_a - r_t) x f_a + tau_a n_e,  c_a = p_j + R_j^{xy} z_a (flat)
          or p_j - radius n (point), i.e. the two cross products of (4c)-(4d) with one lever
          (p_j + R^{xy} z_a - r_t): the same bilinear form, half the auxiliary variables.
    (4e)  p_j on its surface (13) (contact optimization; the four sole corners for flat feet),
          else p_j fixed to the contact plan
    (4f)  dt_min <= dt delta_t <= dt_max, sum_t dt delta_t = duration (fixed horizon)
    (4g)  |z_a| <= cop_box_scale * half_size
    (4h)  ||p_j - r_t|| <= l_max
    (4i)  ||(t1.f, t2.f)|| <= mu n.f (SOC) or the inscribed pyramid (linear), in the surface
          frame; optionally n.f <= max_normal_force
    Sec. 3.4.1.4: optional joint torque rows (``torque_limits``), linearized in z x f.

The normal torque tau is bounded only through its regularization (problem (4)
has no torsional friction limit).

Each product (x) delta and each component of (c - r) x f is a ``BilinearTerms``
item (DC split (6)-(11)). With fixed time, delta = 1 and (4b) is linear. In
phase 2 the time products use their first-order model around the previous
iterate with a box |delta - delta_val| <= rho (Sec. 3.2.0.3).

Clarabel form: min 1/2 x'Px + q'x s.t. A x + s = b, s in K. Every constraint
group is an affine expression s = M x + c in a cone (A = -M, b = c); groups whose
coefficients change between iterations are rebuilt with the same pattern and
scattered into the fixed CSC arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import clarabel
import numpy as np
import pinocchio as pin
import scipy.sparse as sp

from kd_core.errors import InvalidMotion
from kd_core.plan import ContactPhase
from kd_core.robots import RobotModel
from kd_core.terrain import Surface
from kd_planner.dynamics.bilinear import BilinearTerms
from kd_planner.dynamics.consensus import ConsensusTarget
from kd_planner.dynamics.settings import DynamicsSettings
from kd_planner.dynamics.sparse import Affine, PatternAssembler
from kd_planner.dynamics.torque_limits import TorqueLimitRows
from kd_planner.dynamics.trajectory import CentroidalTrajectory

if TYPE_CHECKING:
    from kd_planner.motion_file import MotionSpec

G0 = 9.81
GRAVITY = np.array([0.0, 0.0, -G0])
_FREE = 1.0e4  # a bound that does not bind (normalized units)


@dataclass
class IterationState:
    """What the iteration-dependent rows are built from.

    Attributes:
        x_val: previous iterate (linearization point).
        time_mode: "dc" (full quadratic approximation) or "first_order" (phase 2).
        sigma: trust-region sigma (or _FREE); rho: bound on |delta - delta_val|; eta: soft weight.
    """

    x_val: np.ndarray
    time_mode: str = "dc"
    sigma: float = _FREE
    rho: float = _FREE
    eta: float = 0.0


@dataclass
class _Group:
    cone: str  # "zero" | "nonneg" | "soc"
    build: Callable[[IterationState], Affine]
    dynamic: bool
    soc_dims: list[int] = field(default_factory=list)
    tag: str = ""
    block: int = -1
    row0: int = 0
    size: int = 0


def _fixed(expr: Affine) -> Callable[[IterationState], Affine]:
    """A group builder for rows that do not change between iterations."""

    def build(state: IterationState) -> Affine:
        return expr

    return build


class Layout:
    """Index allocator for the optimization vector."""

    def __init__(self) -> None:
        self.n = 0
        self.names: dict[str, np.ndarray] = {}

    def add(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        size = int(np.prod(shape)) if shape else 1
        idx = np.arange(self.n, self.n + size, dtype=np.int64).reshape(shape)
        self.n += size
        self.names[name] = idx
        return idx


class DynamicsProblem:
    """Problem (4) for one motion: built once (``build_dynamics_problem``), updated per iteration."""

    def __init__(
        self,
        spec: MotionSpec,
        robot: RobotModel,
        settings: DynamicsSettings,
        consensus: ConsensusTarget | None,
        torque_limits: TorqueLimitRows | None,
    ) -> None:
        self.spec = spec
        self.robot = robot
        self.settings = settings
        self.mass = robot.mass
        self.N = N = spec.knots
        self.dt = spec.dt
        self.time_opt = settings.time_optimization
        self.soft = settings.heuristic == "soft_constraint"
        plan = spec.contact_plan
        unknown = sorted(set(plan.effectors()) - set(robot.effector_names))
        if unknown:
            raise InvalidMotion(
                f"{spec.source}: contact plan names unknown effectors {unknown}; valid: {robot.effector_names}"
            )
        if not plan.phases:
            raise InvalidMotion(f"{spec.source}: the contact plan is empty; problem (4) needs contacts")
        self.effectors = tuple(e for e in robot.effector_names if plan.phases_of(e))
        E = len(self.effectors)
        self.phases = [p for e in self.effectors for p in plan.phases_of(e)]
        phase_effector = np.array([self.effectors.index(p.effector) for p in self.phases], dtype=np.int64)
        self.phase_effector = phase_effector
        self.phase_rotation = np.array(
            [pin.Quaternion(np.asarray(p.orientation)).toRotationMatrix() for p in self.phases]
        ).reshape(-1, 3, 3)
        ee = [robot.effector(e) for e in self.effectors]
        self.phase_surface = [self._surface_of(p) for p in self.phases]
        self.is_flat = np.array([x.contact == "flat" for x in ee], dtype=bool)
        self.radius = np.array([x.radius if x.contact == "point" else 0.0 for x in ee])
        self.half_size = np.array([x.half_size for x in ee], dtype=float).reshape(E, 2)

        # Activity per knot from the nominal time of the interval midpoint (t - 1/2) dt.
        mids = (np.arange(1, N + 1) - 0.5) * self.dt
        phase_at = np.full((N + 1, E), -1, dtype=np.int64)
        for j, p in enumerate(self.phases):
            inside = (mids >= p.t_start - 1e-9) & (mids <= p.t_end + 1e-9)
            if not inside.any():
                raise InvalidMotion(
                    f"{spec.source}: contact phase {p.effector}[{p.t_start:g}, {p.t_end:g}] is shorter "
                    f"than one timestep dt={self.dt:g} s and covers no knot; lengthen it or use more knots"
                )
            phase_at[1:][inside, phase_effector[j]] = j
            if p.t_start <= 1e-9:
                phase_at[0, phase_effector[j]] = j
        self.phase_at = phase_at
        t_idx, e_idx = np.nonzero(phase_at[1:] >= 0)
        self.pair_t = t_idx + 1  # knot 1..N
        self.pair_e = e_idx
        self.pair_phase = phase_at[self.pair_t, self.pair_e]
        A_ = self.pair_t.size
        self.n_pairs = A_
        self.pair_flat = self.is_flat[self.pair_e]
        flat_pairs = np.nonzero(self.pair_flat)[0]
        self.flat_pairs = flat_pairs
        self.flat_index = np.full(A_, -1, dtype=np.int64)
        self.flat_index[flat_pairs] = np.arange(flat_pairs.size)
        self.contact_knots = np.unique(self.pair_t)  # knots with >= 1 contact

        # ---- variables
        L = Layout()
        self.layout = L
        self.r = L.add("r", (N, 3))
        self.l = L.add("l", (N, 3))
        self.k = L.add("k", (N, 3))
        self.delta = L.add("delta", (N,)) if self.time_opt else None
        self.f = L.add("f", (A_, 3))
        self.z = L.add("z", (flat_pairs.size, 2))
        self.tau = L.add("tau", (flat_pairs.size,))
        self.p = L.add("p", (len(self.phases), 3))

        self.r0 = np.asarray(spec.com0, dtype=float)
        self.l0 = np.asarray(spec.lmom0, dtype=float) / self.mass
        self.k0 = np.asarray(spec.amom0, dtype=float) / self.mass
        self.p_nominal = np.array([p.position for p in self.phases]).reshape(-1, 3)
        self.ext_force, self.ext_torque = self._external(settings)

        # ---- bilinear terms: cross products (always), time products (time optimization)
        lever = self._lever()  # (3A,)
        force = Affine.variables(self.f.ravel())
        # component i of l x f = a_i . b_i (Sec. 3.2.0.1)
        a_rows = np.array([[2, 1], [2, 0], [0, 1]])
        a_sign = np.array([[-1.0, 1.0], [1.0, -1.0], [1.0, -1.0]])
        b_rows = np.array([[1, 2], [0, 2], [1, 0]])
        base = 3 * np.arange(A_)[:, None, None]
        self.cross = self._bilinear(
            "cross",
            lever.take((base + a_rows[None]).ravel()).scaled(np.tile(a_sign.ravel(), A_)),
            force.take((base + b_rows[None]).ravel()),
            d=2,
        )
        self.kappa = self._kappa()  # (3 C,) affine, C = contact knots
        if self.time_opt:
            assert self.delta is not None
            C = self.contact_knots.size
            delta_all = Affine.variables(np.repeat(self.delta, 3))
            delta_c = Affine.variables(np.repeat(self.delta[self.contact_knots - 1], 3))
            self.ldelta = self._bilinear("ldelta", Affine.variables(self.l.ravel()), delta_all, d=1)
            fsum = Affine(
                np.searchsorted(self.contact_knots, self.pair_t)[:, None].repeat(3, 1).ravel() * 3
                + np.tile(np.arange(3), A_),
                self.f.ravel(),
                np.ones(3 * A_),
                np.zeros(3 * C),
            )
            self.fdelta = self._bilinear("fdelta", fsum, delta_c, d=1)
            self.kdelta = self._bilinear("kdelta", self.kappa, delta_c, d=1)
            self.time_terms = [self.ldelta, self.fdelta, self.kdelta]
        else:
            self.time_terms = []
        self.bilinear = [self.cross, *self.time_terms]

        self.groups: list[_Group] = []
        self._constraints(consensus, torque_limits)
        self._costs(consensus)

    # ------------------------------------------------------------------ helpers
    def _surface_of(self, phase: ContactPhase) -> Surface:
        """The phase's terrain surface: by name, else the one under its contact point (13)."""
        terrain = self.spec.terrain
        where = f"{self.spec.source}: contact phase {phase.effector}[{phase.t_start:g}, {phase.t_end:g}]"
        if phase.surface:
            if phase.surface not in terrain.names():
                raise InvalidMotion(
                    f"{where}: surface {phase.surface!r} is not in the terrain {terrain.names()}"
                )
            return terrain.surface(phase.surface)
        effector = self.robot.effector(phase.effector)
        radius = effector.radius if effector.contact == "point" else 0.0
        for surface in terrain.surfaces:
            if surface.contains((phase.position - radius * surface.normal).tolist(), 1e-3):
                return surface
        raise InvalidMotion(
            f"{where}: no surface given and none of {terrain.names()} contains its contact point "
            f"{np.round(phase.position, 4).tolist()}"
        )

    def _external(self, settings: DynamicsSettings) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) external force / m and torque / m per knot (normalized)."""
        mids = (np.arange(1, self.N + 1) - 0.5) * self.dt
        force = np.zeros((self.N, 3))
        torque = np.zeros((self.N, 3))
        for ext in settings.external_forces:
            on = (mids >= ext.t_start) & (mids <= ext.t_end)
            force[on] += np.asarray(ext.force) / self.mass
            torque[on] += np.asarray(ext.torque) / self.mass
        return force, torque

    def _bilinear(self, name: str, a: Affine, b: Affine, d: int) -> BilinearTerms:
        m = a.size // d
        L = self.layout
        return BilinearTerms(
            a, b, d, L.add(f"{name}_abar", (m,)), L.add(f"{name}_bbar", (m,)),
            L.add(f"{name}_eps_a", (m if self.soft else 0,)), L.add(f"{name}_eps_b", (m if self.soft else 0,)),
        )  # fmt: skip

    def cop_offset_matrix(self) -> np.ndarray:
        """(A, 3, 2) R^{xy} of each pair's phase (zero for point contacts)."""
        R = self.phase_rotation[self.pair_phase][:, :, :2].copy()
        R[~self.pair_flat] = 0.0
        return R

    def pair_normal(self) -> np.ndarray:
        """(A, 3) surface normal of each pair."""
        return np.array([self.phase_surface[j].normal for j in self.pair_phase]).reshape(-1, 3)

    def _lever(self) -> Affine:
        """(3A,) c_a - r_t with c_a = p_j + R^{xy} z_a (flat) or p_j - radius n (point)."""
        A_ = self.n_pairs
        expr = Affine.variables(self.p[self.pair_phase].ravel()) - Affine.variables(
            self.r[self.pair_t - 1].ravel()
        )
        const = -(self.radius[self.pair_e][:, None] * self.pair_normal()).ravel()
        expr = expr + Affine.constant(const)
        fp = self.flat_pairs
        if fp.size:
            R = self.phase_rotation[self.pair_phase[fp]][:, :, :2]  # (F, 3, 2)
            zr = (3 * fp[:, None, None] + np.arange(3)[None, :, None]).repeat(2, axis=2)
            zc = np.broadcast_to(self.z[:, None, :], (fp.size, 3, 2))
            expr = expr + Affine(zr.ravel(), zc.ravel(), R.ravel(), np.zeros(3 * A_))
        return expr

    def _kappa(self) -> Affine:
        """(3C,) kappa_t = sum_e g0 (c - r) x f + tau n (normalized), C contact knots."""
        C = self.contact_knots.size
        slot = np.searchsorted(self.contact_knots, self.pair_t)  # (A,)
        w = self.cross.product().scaled(G0)  # (3A,)
        term_slot = np.repeat(slot, 3) * 3 + np.tile(np.arange(3), self.n_pairs)
        kappa = Affine(term_slot[w.rows], w.cols, w.vals, np.zeros(3 * C))
        fp = self.flat_pairs
        if fp.size:
            n = self.phase_rotation[self.pair_phase[fp]][:, :, 2]  # (F, 3)
            rows = (slot[fp][:, None] * 3 + np.arange(3)).ravel()
            cols = np.repeat(self.tau, 3)
            kappa = kappa + Affine(rows, cols, n.ravel(), np.zeros(3 * C))
        return kappa

    def _product(self, terms: BilinearTerms | None, fixed: Affine, state: IterationState) -> Affine:
        """Product expression of a time term: DC (11b) or first order (phase 2); fixed time: a(x)."""
        if terms is None:
            return fixed
        dc = terms.product()
        first = terms.first_order_product(state.x_val)
        alpha = 1.0 if state.time_mode == "dc" else 0.0
        return dc.scaled(alpha) + first.scaled(1.0 - alpha)

    # ------------------------------------------------------------------ constraints
    def _add(self, tag: str, cone: str, build: Callable[[IterationState], Affine], dynamic: bool = False,
             soc_dims: list[int] | None = None) -> None:  # fmt: skip
        """A constraint group s = M x + c in ``cone``; ``tag`` says which part of (4) it is."""
        self.groups.append(_Group(cone, build, dynamic, soc_dims or [], tag=tag))

    def _dynamics_rows(self, state: IterationState) -> Affine:
        """(4b) as 9N equality rows ordered (r, l, k) x (t, i)."""
        N, dt = self.N, self.dt
        C = self.contact_knots.size
        cslot = np.full(N + 1, -1, dtype=np.int64)
        cslot[self.contact_knots] = np.arange(C)

        def diff(var: np.ndarray, init: np.ndarray) -> Affine:
            prev_rows = np.arange(3, 3 * N)
            return (
                Affine.variables(var.ravel())
                - Affine(prev_rows, var[:-1].ravel(), np.ones(prev_rows.size), np.zeros(3 * N))
                - Affine.constant(np.concatenate([init, np.zeros(3 * (N - 1))]))
            )

        def spread(expr: Affine) -> Affine:
            """(3C,) contact-knot rows -> (3N,) knot rows (zero at flight knots)."""
            rows3 = (self.contact_knots[:, None] - 1) * 3 + np.arange(3)
            rows3 = rows3.ravel()
            const = np.zeros(3 * N)
            const[rows3] = expr.const
            return Affine(rows3[expr.rows], expr.cols, expr.vals, const)

        if self.time_opt:
            assert self.delta is not None
            lprod = self._product(self.ldelta, Affine.zeros(3 * N), state)
            fprod = spread(self._product(self.fdelta, Affine.zeros(3 * C), state))
            kprod = spread(self._product(self.kdelta, Affine.zeros(3 * C), state))
            d3 = np.repeat(self.delta, 3)
            grav = Affine.variables(d3, (GRAVITY[None, :] + self.ext_force).ravel())
            text = Affine.variables(d3, self.ext_torque.ravel())
        else:
            lprod = Affine.variables(self.l.ravel())
            fsum_rows = (self.pair_t[:, None] - 1) * 3 + np.arange(3)
            fprod = Affine(fsum_rows.ravel(), self.f.ravel(), np.ones(self.f.size), np.zeros(3 * N))
            kprod = spread(self.kappa)
            grav = Affine.constant((GRAVITY[None, :] + self.ext_force).ravel())
            text = Affine.constant(self.ext_torque.ravel())
        r_rows = diff(self.r, self.r0) - lprod.scaled(dt)
        l_rows = diff(self.l, self.l0) - grav.scaled(dt) - fprod.scaled(dt * G0)
        k_rows = diff(self.k, self.k0) - text.scaled(dt) - kprod.scaled(dt)
        return Affine.stack([r_rows, l_rows, k_rows])

    def _constraints(self, consensus: ConsensusTarget | None, limits: TorqueLimitRows | None) -> None:
        s = self.settings
        N, dt = self.N, self.dt
        J = len(self.phases)
        self._add("dynamics", "zero", self._dynamics_rows, dynamic=self.time_opt)
        for terms in self.bilinear:
            if self.soft:
                self._add("heuristic", "zero", self._linearization_builder(terms), dynamic=True)
            else:
                self._add("heuristic", "nonneg", self._support_builder(terms), dynamic=True)
            cones = terms.cones()
            self._add("dc_cone", "soc", _fixed(cones), soc_dims=[terms.d + 2] * (2 * terms.m))
        # (4e) contact locations
        if s.contact_optimization:
            eq_rows, ineq_rows = self._membership()
            if eq_rows.size:
                self._add("membership", "zero", _fixed(eq_rows))
            if ineq_rows.size:
                self._add("membership", "nonneg", _fixed(ineq_rows))
        elif J:
            fixed = Affine.variables(self.p.ravel()) - Affine.constant(self.p_nominal.ravel())
            self._add("fixed_contacts", "zero", _fixed(fixed))
        # (4f) timesteps
        if self.time_opt:
            assert self.delta is not None
            lo, hi = self.spec.dt_min / dt, self.spec.dt_max / dt
            box = Affine.stack(
                [Affine.variables(self.delta) - Affine.constant(np.full(N, lo)),
                 Affine.constant(np.full(N, hi)) - Affine.variables(self.delta)]
            )  # fmt: skip
            self._add("timestep_bounds", "nonneg", _fixed(box))
            if self.spec.fixed_duration:
                total = Affine(np.zeros(N, dtype=np.int64), self.delta, np.ones(N), np.array([-float(N)]))
                self._add("duration", "zero", _fixed(total))
            delta = self.delta

            def trust(st: IterationState) -> Affine:
                dv = st.x_val[delta]
                return Affine.stack(
                    [Affine.variables(delta) + Affine.constant(st.rho - dv),
                     Affine.constant(st.rho + dv) - Affine.variables(delta)]
                )  # fmt: skip

            self._add("time_trust_region", "nonneg", trust, dynamic=True)
        # (4g) CoP box
        fp = self.flat_pairs
        if fp.size:
            half = self.half_size[self.pair_e[fp]] * s.cop_box_scale  # (F, 2)
            zv = Affine.variables(self.z.ravel())
            box = Affine.stack([Affine.constant(half.ravel()) - zv, Affine.constant(half.ravel()) + zv])
            self._add("cop_box", "nonneg", _fixed(box))
        # (4i) friction cones
        A_ = self.n_pairs
        if A_:
            Rs = np.array([self.phase_surface[j].rotation for j in self.pair_phase]).reshape(A_, 3, 3)
            mu = np.array([self.phase_surface[j].friction for j in self.pair_phase])
            fidx = self.f  # (A, 3)
            # local components: (t1.f, t2.f, n.f)
            comps = []
            for c in range(3):
                comps.append(
                    Affine(np.repeat(np.arange(A_), 3), fidx.ravel(), Rs[:, :, c].ravel(), np.zeros(A_))
                )
            t1, t2, nf = comps
            if s.friction_cone == "soc":
                cone = Affine.stack([nf.scaled(mu), t1, t2])
                order = np.arange(3 * A_).reshape(3, A_).T.ravel()  # cone-contiguous
                cone = cone.take(order)
                self._add("friction", "soc", _fixed(cone), soc_dims=[3] * A_)
            else:
                m2 = mu / np.sqrt(2.0)
                pyramid = Affine.stack(
                    [nf.scaled(m2) - t1, nf.scaled(m2) + t1, nf.scaled(m2) - t2, nf.scaled(m2) + t2, nf]
                )
                self._add("friction", "nonneg", _fixed(pyramid))
            if s.max_normal_force > 0.0:
                cap = Affine.constant(np.full(A_, s.max_normal_force)) - nf
                self._add("normal_force", "nonneg", _fixed(cap))
        # (4h) effector - CoM distance
        limits_l = np.array([s.distance_limit(e) or 0.0 for e in self.effectors])
        sel = np.nonzero(limits_l[self.pair_e] > 0.0)[0] if A_ else np.zeros(0, dtype=np.int64)
        if sel.size:
            diff = Affine.variables(self.p[self.pair_phase[sel]].ravel()) - Affine.variables(
                self.r[self.pair_t[sel] - 1].ravel()
            )
            head = Affine.constant(limits_l[self.pair_e[sel]])
            cone = Affine.stack([head, diff])
            order = np.concatenate([np.arange(sel.size)[:, None], sel.size + 3 * np.arange(sel.size)[:, None]
                                    + np.arange(3)[None]], axis=1).ravel()  # fmt: skip
            cone = cone.take(order)
            self._add("distance", "soc", _fixed(cone), soc_dims=[4] * sel.size)
        if limits is not None:
            self._add("torque_limits", "nonneg", self._torque_builder(limits), dynamic=True)

    def _support_builder(self, terms: BilinearTerms) -> Callable[[IterationState], Affine]:
        """Trust region: sigma - (aux - lin(p)) >= 0; time terms under their first-order model
        (phase 2, nominal stage) are left free."""
        is_time = terms is not self.cross

        def build(state: IterationState) -> Affine:
            sigma = _FREE if (is_time and state.time_mode != "dc") else state.sigma
            return Affine.constant(np.full(2 * terms.m, sigma)) - terms.support(state.x_val)

        return build

    @staticmethod
    def _linearization_builder(terms: BilinearTerms) -> Callable[[IterationState], Affine]:
        def build(state: IterationState) -> Affine:
            return terms.linearization(state.x_val)

        return build

    def _torque_builder(self, limits: TorqueLimitRows) -> Callable[[IterationState], Affine]:
        def build(state: IterationState) -> Affine:
            return self._torque_rows(state, limits)

        return build

    def _membership(self) -> tuple[Affine, Affine]:
        """(13): plane equality and edge inequalities of each contact phase (sole corners if flat)."""
        eqs, ineqs = [], []
        for j in range(len(self.phases)):
            sf = self.phase_surface[j]
            e = self.phase_effector[j]
            pj = Affine.variables(self.p[j])
            point = pj - Affine.constant(self.radius[e] * sf.normal)
            eqs.append(Affine(np.zeros(3, dtype=np.int64), point.cols, sf.normal.copy(),
                              np.array([float(sf.normal @ point.const) - sf.offset])))  # fmt: skip
            if self.is_flat[e]:
                hx, hy = self.half_size[e]
                R = self.phase_rotation[j]
                corners = [R @ np.array([sx * hx, sy * hy, 0.0]) for sx in (-1, 1) for sy in (-1, 1)]
            else:
                corners = [np.zeros(3)]
            for c in corners:
                # b - A (p + c) >= 0
                rows = np.repeat(np.arange(sf.A.shape[0]), 3)
                cols = np.tile(self.p[j], sf.A.shape[0])
                ineqs.append(Affine(rows, cols, -sf.A.ravel(), sf.b - sf.A @ (c + point.const)))
        return Affine.stack(eqs), Affine.stack(ineqs)

    def _torque_rows(self, st: IterationState, lim: TorqueLimitRows) -> Affine:
        """tau_min <= bias - sum_e J^T [f; gamma] <= tau_max at knots 1..N (Sec. 3.4.1.4)."""
        m, g0 = self.mass, G0
        nj = lim.joints.size
        e_map = np.array([lim.effectors.index(e) for e in self.effectors], dtype=np.int64)
        A_ = self.n_pairs
        Jt = lim.jacobians[self.pair_t, e_map[self.pair_e]]  # (A, 6, nj)
        x = st.x_val
        # moment about the frame origin: gamma = o x f + tau n, o = c - p
        n_surf = self.pair_normal()
        o_const = -(self.radius[self.pair_e][:, None] * n_surf)  # point contacts
        Rxy = self.cop_offset_matrix()
        fval = x[self.f]  # (A, 3)
        zval = np.zeros((A_, 2))
        fp = self.flat_pairs
        if fp.size:
            zval[fp] = x[self.z]
        o_val = o_const + np.einsum("aij,aj->ai", Rxy, zval)

        # d gamma / d f = skew(o_val) ; d gamma / d z = -skew(f_val) Rxy ; constant from linearization
        def skew(v: np.ndarray) -> np.ndarray:
            S = np.zeros(v.shape[:-1] + (3, 3))
            S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
            S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
            return S

        # tau_joint contribution of pair a: -Jt_f^T f - Jt_m^T gamma (physical units: f = m g0 fh)
        Jf = Jt[:, :3, :]  # (A, 3, nj)
        Jm = Jt[:, 3:, :]
        # simpler and explicit: dtau/df (nj x 3) = -(Jf^T + Jm^T skew(o))
        dtau_df = -(np.transpose(Jf, (0, 2, 1)) + np.einsum("aki,akl->ail", Jm, skew(o_val)))
        dtau_df *= m * g0
        rows_t = self.pair_t - 1  # knot row block
        rows = (rows_t[:, None, None] * nj + np.arange(nj)[None, :, None]).repeat(3, 2)
        cols = np.broadcast_to(self.f[:, None, :], (A_, nj, 3))
        expr = Affine(rows.ravel(), cols.ravel(), dtau_df.ravel(), np.zeros(self.N * nj))
        const = np.zeros((self.N, nj))
        const += lim.bias[1:]
        if fp.size:
            # gamma flat part: (Rxy z) x f linearized: o_val x f + (Rxy z) x f_val - o_val x f_val
            # d/dz [(Rxy z) x f_val] = -skew(f_val) Rxy
            dg_dz = -np.einsum("aij,ajk->aik", skew(fval[fp]), Rxy[fp])  # (F, 3, 2)
            dtau_dz = -np.einsum("aki,akl->ail", Jm[fp], dg_dz) * m * g0  # (F, nj, 2)
            zrows = (rows_t[fp][:, None, None] * nj + np.arange(nj)[None, :, None]).repeat(2, 2)
            zcols = np.broadcast_to(self.z[:, None, :], (fp.size, nj, 2))
            expr = expr + Affine(zrows.ravel(), zcols.ravel(), dtau_dz.ravel(), np.zeros(self.N * nj))
            # constant correction + o_val x f_val (the bilinear part counted twice)
            flat_term = np.cross(o_val[fp] - o_const[fp], fval[fp])  # (Rxy z_val) x f_val
            corr = np.einsum("aki,ak->ai", Jm[fp], flat_term) * m * g0  # add back once
            np.add.at(const, rows_t[fp], corr)
            # normal torque: gamma += tau n (tau = m tau_hat)
            nrm = self.phase_rotation[self.pair_phase[fp]][:, :, 2]
            dtau_dt = -np.einsum("aki,ak->ai", Jm[fp], nrm) * m  # (F, nj)
            trows = rows_t[fp][:, None] * nj + np.arange(nj)[None, :]
            tcols = np.broadcast_to(self.tau[:, None], (fp.size, nj))
            expr = expr + Affine(trows.ravel(), tcols.ravel(), dtau_dt.ravel(), np.zeros(self.N * nj))
        tau = expr + Affine.constant(const.ravel())
        tau_max, tau_min = np.tile(lim.tau_max, self.N), np.tile(lim.tau_min, self.N)
        # A row no active contact wrench enters (a joint of a swinging limb, every joint in flight) is
        # the constant [M qdd + N]^a of the kinematic trajectory: no force can change it, so a limit it
        # breaks would only make (4) infeasible. Its bounds are widened to its value; the loop's
        # full-limit check (kinodynamic._torque_excess) still reports such an excess.
        coupling = np.zeros(tau.size)
        np.add.at(coupling, tau.rows, np.abs(tau.vals))
        free = coupling == 0.0
        tau_max[free] = np.maximum(tau_max[free], tau.const[free])
        tau_min[free] = np.minimum(tau_min[free], tau.const[free])
        hi = Affine.constant(tau_max) - tau
        lo = tau - Affine.constant(tau_min)
        return Affine.stack([hi, lo])

    # ------------------------------------------------------------------ costs
    def _costs(self, consensus: ConsensusTarget | None) -> None:
        """Least-squares cost rows sum_k w_k (M_k x + c_k)^2 of (4a) (+ heuristic terms)."""
        s = self.settings
        w = s.weights
        N = self.N
        m = self.mass
        terms: list[tuple[Affine, np.ndarray]] = []

        def add(expr: Affine, weight: float | np.ndarray) -> None:
            wt = np.broadcast_to(np.asarray(weight, dtype=float), (expr.size,)).copy()
            if expr.size and np.any(wt > 0.0):
                terms.append((expr, wt))

        tg = self.spec.targets
        last = N - 1
        if tg.com is not None:
            add(Affine.variables(self.r[last]) - Affine.constant(tg.com), w.com_final)
        if tg.lmom is not None:
            add(Affine.variables(self.l[last]) - Affine.constant(np.asarray(tg.lmom) / m), w.lmom_final)
        if tg.amom is not None:
            add(Affine.variables(self.k[last]) - Affine.constant(np.asarray(tg.amom) / m), w.amom_final)
        for via in tg.via_points:
            kv = int(np.clip(round(via.time / self.dt), 1, N)) - 1
            if via.com is not None:
                add(Affine.variables(self.r[kv]) - Affine.constant(via.com), via.weight)
            if via.lmom is not None:
                add(Affine.variables(self.l[kv]) - Affine.constant(np.asarray(via.lmom) / m), w.lmom_via)
        if w.com_track > 0.0:
            end = tg.com if tg.com is not None else self.r0
            line = self.r0 + np.outer(np.arange(1, N + 1) / N, end - self.r0)
            add(Affine.variables(self.r.ravel()) - Affine.constant(line.ravel()), w.com_track)
        if w.com_height > 0.0:
            end = tg.com if tg.com is not None else self.r0
            line_z = self.r0[2] + np.arange(1, N + 1) / N * (end[2] - self.r0[2])
            add(Affine.variables(self.r[:, 2]) - Affine.constant(line_z), w.com_height)
        add(Affine.variables(self.l.ravel()), w.lmom)
        add(Affine.variables(self.k.ravel()), w.amom)
        add(Affine.variables(self.f.ravel()), w.force)
        # force rate between consecutive knots of the same contact phase
        if self.n_pairs:
            key = self.pair_phase * (N + 2) + self.pair_t
            order = np.argsort(key)
            ks = key[order]
            nxt = np.nonzero(np.diff(ks) == 1)[0]
            if nxt.size:
                a0, a1 = order[nxt], order[nxt + 1]
                add(Affine.variables(self.f[a1].ravel()) - Affine.variables(self.f[a0].ravel()), w.force_rate)
        add(Affine.variables(self.z.ravel()), w.cop)
        add(Affine.variables(self.tau), w.torque)
        if self.delta is not None:
            add(Affine.variables(self.delta) - Affine.constant(np.ones(N)), w.time)
        if s.contact_optimization and len(self.phases):
            add(
                Affine.variables(self.p.ravel()) - Affine.constant(self.p_nominal.ravel()), w.contact_location
            )
        if consensus is not None:
            consensus.validate(N, len(self.effectors))
            add(Affine.variables(self.r.ravel()) - Affine.constant(np.asarray(consensus.com)[1:].ravel()),
                consensus.com_weight)  # fmt: skip
            add(Affine.variables(self.l.ravel()) - Affine.constant(np.asarray(consensus.lmom)[1:].ravel() / m),
                consensus.lmom_weight)  # fmt: skip
            add(Affine.variables(self.k.ravel()) - Affine.constant(np.asarray(consensus.amom)[1:].ravel() / m),
                consensus.amom_weight)  # fmt: skip
            if consensus.effector_positions is not None and s.contact_optimization and self.n_pairs:
                des = np.asarray(consensus.effector_positions)[self.pair_t, self.pair_e]  # (A, 3)
                add(Affine.variables(self.p[self.pair_phase].ravel()) - Affine.constant(des.ravel()),
                    consensus.effector_weight)  # fmt: skip
        self.cost_terms = Affine.stack([t for t, _ in terms]) if terms else Affine.zeros(0)
        self.cost_weights = np.concatenate([wt for _, wt in terms]) if terms else np.zeros(0)
        n = self.layout.n
        M = self.cost_terms.matrix(n)
        W = sp.diags(self.cost_weights)
        P_task = (2.0 * (M.T @ W @ M)).tocsc()
        self.q_task = 2.0 * (M.T @ (self.cost_weights * self.cost_terms.const))
        self.c_task = float(np.sum(self.cost_weights * self.cost_terms.const**2))
        # Tie-breaker: w * (a_bar - lin(p)) >= 0, the height of the auxiliary variables above
        # their supporting hyperplane (= -w eps for the soft constraint); at x_val = 0 it is
        # w * a_bar (push the relaxation to its boundary), later it adds the relaxation gap and
        # the tiny proximal term w ||p - p_val||^2, without biasing the factors' magnitudes (a
        # plain w * (a_bar + b_bar) would penalize 2 w (|a|^2 + |b|^2)). Time terms under their
        # first-order model get none: their auxiliary variables are then unused.
        self.relaxation_weight = w.relaxation
        self.q_relax = np.zeros(n)
        self.q_relax_time = np.zeros(n)
        self.time_mode = "dc"
        self.eps_cross = np.concatenate([self.cross.eps_a, self.cross.eps_b])
        self.eps_time = np.concatenate(
            [np.concatenate([t.eps_a, t.eps_b]) for t in self.time_terms] + [np.zeros(0, dtype=np.int64)]
        )
        triu = sp.triu(P_task).tocoo()
        self.P_assembler = PatternAssembler()
        self.P_assembler.add(triu.row, triu.col, triu.data)
        diag = np.arange(n)
        self._P_diag_block = self.P_assembler.add(diag, diag, np.zeros(n))
        self.P_assembler.finalize(n, n)

    def task_objective(self, x: np.ndarray) -> float:
        """Cost (4a) at x (without the heuristic terms)."""
        r = self.cost_terms.evaluate(x) if self.cost_terms.size else np.zeros(0)
        return float(np.sum(self.cost_weights * r**2))

    # ------------------------------------------------------------------ assembly
    def initial_state(self) -> IterationState:
        """Linearization point of iteration 0: zeros, nominal timesteps (delta = 1)."""
        x = np.zeros(self.layout.n)
        if self.delta is not None:
            x[self.delta] = 1.0
        return IterationState(x_val=x)

    def assemble(self, state: IterationState) -> None:
        """Build every group once and fix the CSC patterns."""
        order = {"zero": 0, "nonneg": 1, "soc": 2}
        self.groups.sort(key=lambda g: order[g.cone])
        self.A_assembler = PatternAssembler()
        row = 0
        consts = []
        for g in self.groups:
            expr = g.build(state)
            g.row0, g.size = row, expr.size
            g.block = self.A_assembler.add(expr.rows + row, expr.cols, -expr.vals)
            consts.append(expr.const)
            row += expr.size
        self.n_rows = row
        self.A_assembler.finalize(row, self.layout.n)
        self.b = np.concatenate(consts) if consts else np.zeros(0)
        self.time_mode = state.time_mode
        self._update_relaxation_cost(state)
        self.cones = []
        for cone in ("zero", "nonneg"):
            size = sum(g.size for g in self.groups if g.cone == cone)
            if size:
                self.cones.append(
                    clarabel.ZeroConeT(size) if cone == "zero" else clarabel.NonnegativeConeT(size)
                )
        for g in self.groups:
            if g.cone == "soc":
                assert sum(g.soc_dims) == g.size, (sum(g.soc_dims), g.size)
                self.cones.extend(clarabel.SecondOrderConeT(d) for d in g.soc_dims)
        self._set_eta(state)

    def update(self, state: IterationState) -> None:
        """Rebuild the iteration-dependent groups (same pattern) and the eta diagonal."""
        for g in self.groups:
            if g.dynamic:
                expr = g.build(state)
                self.A_assembler.set_values(g.block, -expr.vals)
                self.b[g.row0 : g.row0 + g.size] = expr.const
        self._set_eta(state)
        self.time_mode = state.time_mode
        self._update_relaxation_cost(state)

    def _set_eta(self, state: IterationState) -> None:
        """Soft-constraint cost eta eps^2 (time terms only under their DC model)."""
        d = np.zeros(self.layout.n)
        d[self.eps_cross] = 2.0 * state.eta
        if state.time_mode == "dc":
            d[self.eps_time] = 2.0 * state.eta
        self.P_assembler.set_values(self._P_diag_block, d)

    def P(self) -> sp.csc_matrix:
        return self.P_assembler.csc()

    def A(self) -> sp.csc_matrix:
        return self.A_assembler.csc()

    def _update_relaxation_cost(self, state: IterationState) -> None:
        """Linear tie-breaker cost w (aux - lin(p)) at the current linearization point."""
        w = self.relaxation_weight
        self.q_relax[:] = 0.0
        self.q_relax_time[:] = 0.0
        for terms in self.bilinear:
            q = self.q_relax if terms is self.cross else self.q_relax_time
            if self.soft:
                q[terms.eps_a] -= w
                q[terms.eps_b] -= w
            else:
                support = terms.support(state.x_val)
                q += np.bincount(support.cols, weights=w * support.vals, minlength=q.size)

    def q(self) -> np.ndarray:
        q = self.q_task + self.q_relax
        return q + self.q_relax_time if self.time_mode == "dc" else q

    # ------------------------------------------------------------------ values
    def complete_auxiliary(self, x: np.ndarray) -> np.ndarray:
        """x with every auxiliary variable set to its exact value (cross terms first)."""
        x = x.copy()
        for t in self.bilinear:
            t.complete(x)
        return x

    def timesteps(self, x: np.ndarray) -> np.ndarray:
        """(N,) Delta_t [s]."""
        if self.delta is None:
            return np.full(self.N, self.dt)
        return self.dt * x[self.delta]

    def vector_from_trajectory(self, traj: CentroidalTrajectory) -> np.ndarray:
        """Optimization vector of a previous solution (warm start); knots matched by index."""
        if traj.num_knots != self.N + 1:
            raise InvalidMotion(f"warm start has {traj.num_knots} knots, expected {self.N + 1}")
        x = np.zeros(self.layout.n)
        m = self.mass
        x[self.r] = traj.com[1:]
        x[self.l] = traj.lmom[1:] / m
        x[self.k] = traj.amom[1:] / m
        if self.delta is not None:
            x[self.delta] = np.clip(np.diff(traj.times) / self.dt, self.spec.dt_min / self.dt,
                                    self.spec.dt_max / self.dt)  # fmt: skip
        cols = [traj.effectors.index(e) if e in traj.effectors else -1 for e in self.effectors]
        ci = np.array(cols)[self.pair_e]
        ok = ci >= 0
        x[self.f[ok]] = traj.forces[self.pair_t[ok], ci[ok]] / (m * G0)
        x[self.p] = self.p_nominal
        for a in self.flat_pairs:
            if ci[a] < 0:
                continue
            R = self.phase_rotation[self.pair_phase[a]]
            x[self.z[self.flat_index[a]]] = (
                R.T @ (traj.cops[self.pair_t[a], ci[a]] - self.p_nominal[self.pair_phase[a]])
            )[:2]
            x[self.tau[self.flat_index[a]]] = float(R[:, 2] @ traj.torques[self.pair_t[a], ci[a]]) / m
        return self.complete_auxiliary(x)

    def trajectory(self, x: np.ndarray) -> CentroidalTrajectory:
        """The centroidal trajectory (N + 1 knots) of an optimization vector."""
        N, E, m = self.N, len(self.effectors), self.mass
        times = np.concatenate([[0.0], np.cumsum(self.timesteps(x))])
        com = np.vstack([self.r0, x[self.r]])
        lmom = np.vstack([self.l0, x[self.l]]) * m
        amom = np.vstack([self.k0, x[self.k]]) * m
        forces = np.zeros((N + 1, E, 3))
        cops = np.zeros((N + 1, E, 3))
        torques = np.zeros((N + 1, E, 3))
        positions = np.zeros((N + 1, E, 3))
        orientations = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (N + 1, E, 1))
        active = np.zeros((N + 1, E), dtype=bool)
        p = x[self.p].reshape(-1, 3)
        contact_points = p - self.radius[self.phase_effector][:, None] * np.array(
            [sf.normal for sf in self.phase_surface]
        ).reshape(-1, 3)
        t, e, j = self.pair_t, self.pair_e, self.pair_phase
        forces[t, e] = x[self.f] * m * G0
        cops[t, e] = contact_points[j]
        fp = self.flat_pairs
        if fp.size:
            R = self.phase_rotation[j[fp]]
            cops[t[fp], e[fp]] += np.einsum("aij,aj->ai", R[:, :, :2], x[self.z])
            torques[t[fp], e[fp]] = R[:, :, 2] * (x[self.tau] * m)[:, None]
        active[t, e] = True
        # positions / orientations: phase pose in contact, last (else next) contact otherwise
        quats = np.array([np.asarray(ph.orientation) for ph in self.phases]).reshape(-1, 4)
        # forward fill (last contact), then back fill before the first one (next contact)
        knots = np.arange(N + 1)[:, None]
        has = self.phase_at >= 0  # (N + 1, E)
        last = np.maximum.accumulate(np.where(has, knots, -1), axis=0)
        first = np.where(has.any(axis=0), np.argmax(has, axis=0), 0)
        source = np.where(last >= 0, last, first[None, :])  # knot whose phase is used
        fill = self.phase_at[source, np.arange(E)[None, :]]  # (N + 1, E), -1 if never in contact
        used = fill >= 0
        safe = np.where(used, fill, 0)
        positions[used] = p[safe][used]
        orientations[used] = quats[safe][used]
        inactive = used & ~active
        cops[inactive] = contact_points[safe][inactive]
        # knot 0: wrenches of knot 1 where the effector is in contact at t = 0
        active[0] = self.phase_at[0] >= 0
        forces[0] = np.where(active[0][:, None], forces[1], 0.0)
        torques[0] = np.where(active[0][:, None], torques[1], 0.0)
        cops[0] = np.where(active[0][:, None] & active[1][:, None], cops[1], cops[0])
        return CentroidalTrajectory(
            times=times, com=com, lmom=lmom, amom=amom, effectors=self.effectors, forces=forces,
            cops=cops, torques=torques, effector_positions=positions,
            effector_orientations=orientations, contact_active=active, mass=m,
            nominal_times=np.arange(N + 1) * self.dt,
        )  # fmt: skip


def build_dynamics_problem(
    spec: MotionSpec,
    robot: RobotModel,
    settings: DynamicsSettings | None = None,
    consensus: ConsensusTarget | None = None,
    torque_limits: TorqueLimitRows | None = None,
) -> DynamicsProblem:
    """Problem (4) for ``spec`` (settings default to the file's), assembled around x = 0."""
    problem = DynamicsProblem(spec, robot, settings or spec.dynamics, consensus, torque_limits)
    problem.assemble(problem.initial_state())
    return problem
