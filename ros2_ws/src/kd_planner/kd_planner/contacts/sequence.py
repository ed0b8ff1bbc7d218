r"""The contact sequence to place (thesis Sec. 3.3.2.1) and the planner settings.

A ``ContactSequence`` lists N contacts p_n, n in [1, N], each with a
predefined effector and timing; the first N_0 are already active and carry
fixed poses, the remaining N - N_0 are placed by the planner, which chooses
the binaries H_{n,r} (contact n on surface r). It also holds the initial
centroidal state, the goal and the robot's reachability limits:

* linear reachability between successive contacts of one effector,
  Delta p_min <= p_n - p_{prev(n)} <= Delta p_max (world frame);
* SOC reachability [58]: ||p_n^{xy} - (p_{prev}^{xy} + R(theta_prev) c_j)|| <= d_j
  for the circles (c_j, d_j) of the effector, with the yaw theta and its
  piecewise-affine sine and cosine (see ``formulation``);
* effector-CoM distance ||p_n - r_t - o_e|| <= l_e at every knot t at which
  contact n is active. The thesis writes ||p_{e,t} - r_t|| <= l_e^max; the
  nominal offset o_e (the effector's position relative to the CoM in the
  robot's standing posture, rotated by the heading) turns that sphere into one
  per effector, which is what keeps each foot of a quadruped in its own
  corner. o_e = 0 recovers the thesis form.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kd_core.errors import InvalidMotion
from kd_core.validation import check_range

DYNAMICS_MODELS = ("none", "single_iteration", "iterative", "time_varying")
REACHABILITY_MODELS = ("linear", "soc")
FORMULATIONS = ("hull", "big_m")


@dataclass(frozen=True)
class ContactSpec:
    """One contact of the sequence.

    Attributes:
        effector: end-effector name of the robot model.
        t_start, t_end: contact interval [s].
        position: (3,) fixed contact point [m] for the first N_0 contacts, None if free.
        yaw: rotation about the surface normal [rad]; fixed contacts and the
            linear reachability model use it as given (None = the sequence heading).
        surface: surface name of a fixed contact ("" = the surface containing it).
    """

    effector: str
    t_start: float
    t_end: float
    position: np.ndarray | None = None
    yaw: float | None = None
    surface: str = ""

    def __post_init__(self) -> None:
        if self.position is not None:
            object.__setattr__(self, "position", np.asarray(self.position, dtype=float).reshape(3))

    @property
    def fixed(self) -> bool:
        return self.position is not None


@dataclass(frozen=True)
class EffectorLimits:
    """Reachability and force limits of one effector.

    Attributes:
        step_min, step_max: (3,) linear reachability box of p_n - p_prev [m].
        circles: SOC reachability [(center (2,) in the previous contact's yaw frame, radius)] [m].
        com_distance: l_e, max ||p - r - o_e|| [m].
        com_offset: (3,) nominal o_e [m]; None = from the robot's standing posture.
        max_force: max normal force, in units of the robot weight m g.
    """

    step_min: np.ndarray = field(default_factory=lambda: np.array([-0.3, -0.3, -0.3]))
    step_max: np.ndarray = field(default_factory=lambda: np.array([0.3, 0.3, 0.3]))
    circles: tuple[tuple[np.ndarray, float], ...] = ()
    com_distance: float = 0.3
    com_offset: np.ndarray | None = None
    max_force: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "step_min", np.asarray(self.step_min, dtype=float).reshape(3))
        object.__setattr__(self, "step_max", np.asarray(self.step_max, dtype=float).reshape(3))
        if self.com_offset is not None:
            object.__setattr__(self, "com_offset", np.asarray(self.com_offset, dtype=float).reshape(3))
        object.__setattr__(
            self,
            "circles",
            tuple((np.asarray(c, dtype=float).reshape(2), float(r)) for c, r in self.circles),
        )
        if np.any(self.step_min > self.step_max):
            raise InvalidMotion(
                f"step_min={self.step_min.tolist()} must be <= step_max={self.step_max.tolist()}"
            )
        if not self.com_distance > 0.0:
            raise InvalidMotion(f"com_distance={self.com_distance} must be > 0 [m]")
        if not self.max_force > 0.0:
            raise InvalidMotion(f"max_force={self.max_force} must be > 0 [m g]")
        for c, r in self.circles:
            if not r > 0.0:
                raise InvalidMotion(f"reachability circle at {c.tolist()}: radius={r} must be > 0 [m]")


@dataclass(frozen=True)
class Goal:
    """Final-state target: CoM [m] and CoM velocity [m/s], soft or within a tolerance.

    Attributes:
        com: (3,) target CoM at the end of the horizon, None = no target.
        com_velocity: (3,) target CoM velocity at the end, None = no target.
        com_tolerance: if set, ||r_T - com|| <= com_tolerance is a hard constraint [m].
        axes: (3,) mask of the CoM axes the goal applies to (e.g. (1, 1, 0): horizontal only).
    """

    com: np.ndarray | None = None
    com_velocity: np.ndarray | None = None
    com_tolerance: float | None = None
    axes: np.ndarray = field(default_factory=lambda: np.ones(3))

    def __post_init__(self) -> None:
        for name in ("com", "com_velocity", "axes"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, np.asarray(v, dtype=float).reshape(3))
        if self.com_tolerance is not None and not self.com_tolerance > 0.0:
            raise InvalidMotion(f"goal com_tolerance={self.com_tolerance} must be > 0 [m]")


@dataclass(frozen=True)
class ContactSequence:
    """N contacts, the first ``num_fixed`` with fixed poses, plus initial state, goal and limits.

    Attributes:
        contacts: the N contacts; fixed ones (with ``position``) come first.
        initial_com: (3,) r_0 [m]; initial_lmom: (3,) l_0 [kg m/s]; initial_amom: (3,) k_0 [kg m^2/s].
        goal: final-state target.
        limits: effector name -> limits; missing effectors use ``default_limits``.
        heading: nominal base yaw [rad], rotates the offsets o_e and the default contact yaw.
        yaw_range: (2,) bounds of the free contacts' yaw in the SOC model [rad].
        max_yaw_change: |theta_n - theta_prev| bound in the SOC model [rad].
    """

    contacts: tuple[ContactSpec, ...]
    initial_com: np.ndarray
    initial_lmom: np.ndarray = field(default_factory=lambda: np.zeros(3))
    initial_amom: np.ndarray = field(default_factory=lambda: np.zeros(3))
    goal: Goal = field(default_factory=Goal)
    limits: dict[str, EffectorLimits] = field(default_factory=dict)
    default_limits: EffectorLimits = field(default_factory=EffectorLimits)
    heading: float = 0.0
    yaw_range: tuple[float, float] = (-np.pi / 4, np.pi / 4)
    max_yaw_change: float = np.pi / 8

    def __post_init__(self) -> None:
        object.__setattr__(self, "contacts", tuple(self.contacts))
        for name in ("initial_com", "initial_lmom", "initial_amom"):
            v = np.asarray(getattr(self, name), dtype=float).reshape(3)
            if not np.all(np.isfinite(v)):
                raise InvalidMotion(f"{name}={v.tolist()} must be finite")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "yaw_range", (float(self.yaw_range[0]), float(self.yaw_range[1])))
        if not self.contacts:
            raise InvalidMotion("contact sequence: needs at least one contact")
        seen_free = -1
        for i, c in enumerate(self.contacts):
            where = f"contact #{i} ({c.effector}, t=[{c.t_start:g}, {c.t_end:g}])"
            if not (np.isfinite(c.t_start) and np.isfinite(c.t_end)) or c.t_start < 0.0:
                raise InvalidMotion(f"{where}: times must be finite and t_start >= 0")
            if c.t_end <= c.t_start:
                raise InvalidMotion(f"{where}: t_end={c.t_end} must be > t_start={c.t_start}")
            if c.fixed:
                if seen_free >= 0:
                    raise InvalidMotion(
                        f"{where} has a fixed position but comes after free contact #{seen_free}; "
                        f"the N_0 fixed contacts must be the first ones (indices 0..N_0-1)"
                    )
                if not np.all(np.isfinite(c.position)):  # type: ignore[arg-type]
                    raise InvalidMotion(f"{where}: position must be finite")
            elif seen_free < 0:
                seen_free = i
        if self.yaw_range[0] > self.yaw_range[1]:
            raise InvalidMotion(f"yaw_range={self.yaw_range} must have min <= max")
        by_effector: dict[str, list[ContactSpec]] = {}
        for c in self.contacts:
            by_effector.setdefault(c.effector, []).append(c)
        for e, items in by_effector.items():
            items = sorted(items, key=lambda c: c.t_start)
            for a, b in zip(items, items[1:]):
                if b.t_start < a.t_end:
                    raise InvalidMotion(
                        f"contacts of {e!r} overlap in time: [{a.t_start:g}, {a.t_end:g}] and "
                        f"[{b.t_start:g}, {b.t_end:g}]"
                    )

    @property
    def num_fixed(self) -> int:
        """N_0, the number of initially active contacts with fixed poses."""
        return sum(1 for c in self.contacts if c.fixed)

    @property
    def horizon(self) -> float:
        return max(c.t_end for c in self.contacts)

    def limits_of(self, effector: str) -> EffectorLimits:
        return self.limits.get(effector, self.default_limits)

    def previous_contact(self, index: int) -> int | None:
        """Index of the contact of the same effector that ends last before contact ``index`` starts."""
        c = self.contacts[index]
        best: int | None = None
        for j, o in enumerate(self.contacts):
            if j != index and o.effector == c.effector and o.t_end <= c.t_start + 1e-9:
                if best is None or o.t_end > self.contacts[best].t_end:
                    best = j
        return best


@dataclass(frozen=True)
class ContactWeights:
    """Weights of the objective phi^cnt (Sec. 3.3.2.2); every term is documented in ``formulation``."""

    com_goal: float = 100.0
    com_velocity_goal: float = 10.0
    angular_momentum_goal: float = 100.0
    com_velocity: float = 0.1
    com_height: float = 10.0
    angular_momentum: float = 100.0
    com_acceleration: float = 1.0
    force: float = 0.01
    angular_relaxation: float = 0.01
    step_length: float = 1.0
    time: float = 1.0
    soft_constraint: float = 10.0


@dataclass(frozen=True)
class ContactPlannerSettings:
    """How to model and solve the contact selection problem.

    Attributes:
        dynamics_model: "none" (kinematic reachability only), "single_iteration"
            (one convex relaxation of the light problem (4), fixed timings),
            "iterative" (sequential convex iterations, fixed timings) or
            "time_varying" (sequential convex iterations with the timesteps as variables).
        reachability: "linear" (box between successive contacts) or "soc" (circles + yaw sectors;
            an effector without circles keeps its linear box, with the yaw still free).
        formulation: "hull" (convex-hull / perspective disjunctions) or "big_m" (computed big-M).
        time_step: knot spacing Delta t of the dynamics model [s].
        time_step_range: (2,) Delta_min, Delta_max of the time-varying model [s]
            (None = (0.5, 1.5) x time_step).
        time_trust_region: max change of a timestep per iteration (time-varying) [s].
        iterations: sequential convex iterations of the iterative models (>= 1).
        friction_pyramid_facets: 4 (inscribed pyramid, the linear cone of the light model).
        surface_margin: distance kept between a contact and its surface boundary [m].
        yaw_sectors: pieces of the piecewise-affine sin/cos in the SOC model.
        angular_momentum: include the (relaxed) angular momentum dynamics.
        absolute_gap, relative_gap, node_limit, time_limit_sec: branch and bound limits.
        weights: objective weights.
    """

    dynamics_model: str = "single_iteration"
    reachability: str = "linear"
    formulation: str = "hull"
    time_step: float = 0.1
    time_step_range: tuple[float, float] | None = None
    time_trust_region: float = 0.02
    iterations: int = 3
    surface_margin: float = 0.01
    yaw_sectors: int = 4
    angular_momentum: bool = True
    absolute_gap: float = 1e-6
    relative_gap: float = 1e-4
    node_limit: int = 2000
    time_limit_sec: float = 30.0
    weights: ContactWeights = field(default_factory=ContactWeights)

    def __post_init__(self) -> None:
        if self.dynamics_model not in DYNAMICS_MODELS:
            raise InvalidMotion(f"dynamics_model={self.dynamics_model!r}; valid: {list(DYNAMICS_MODELS)}")
        if self.reachability not in REACHABILITY_MODELS:
            raise InvalidMotion(f"reachability={self.reachability!r}; valid: {list(REACHABILITY_MODELS)}")
        if self.formulation not in FORMULATIONS:
            raise InvalidMotion(f"formulation={self.formulation!r}; valid: {list(FORMULATIONS)}")
        check_range("time_step", self.time_step, 0.01, 0.5, unit="s", error=InvalidMotion)
        if self.time_step_range is None:
            object.__setattr__(self, "time_step_range", (0.5 * self.time_step, 1.5 * self.time_step))
        assert self.time_step_range is not None
        lo, hi = self.time_step_range
        object.__setattr__(self, "time_step_range", (float(lo), float(hi)))
        if not 0.0 < lo <= self.time_step <= hi:
            raise InvalidMotion(
                f"time_step_range={self.time_step_range} must satisfy 0 < min <= time_step={self.time_step} <= max"
            )
        if not self.time_trust_region > 0.0:
            raise InvalidMotion(f"time_trust_region={self.time_trust_region} must be > 0 s")
        check_range("iterations", self.iterations, 1, 50, error=InvalidMotion)
        check_range("surface_margin", self.surface_margin, 0, 0.2, unit="m", error=InvalidMotion)
        check_range("yaw_sectors", self.yaw_sectors, 2, 16, error=InvalidMotion)
        if self.absolute_gap < 0.0 or self.relative_gap < 0.0:
            raise InvalidMotion(f"gaps must be >= 0, got {self.absolute_gap=}, {self.relative_gap=}")
        if self.node_limit < 1:
            raise InvalidMotion(f"node_limit={self.node_limit} must be >= 1")
        if not self.time_limit_sec > 0.0:
            raise InvalidMotion(f"time_limit_sec={self.time_limit_sec} must be > 0")
