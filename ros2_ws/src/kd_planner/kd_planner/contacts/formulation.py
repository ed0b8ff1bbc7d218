r"""The mixed-integer contact selection problem (thesis Sec. 3.3.2).

Knots t_k = k Delta, k = 0..K, span the horizon of the sequence; contact n is
active at the knots inside [t_start, t_end]. Variables are scaled so that the
problem is well conditioned for any robot mass m: the CoM r_k [m], the CoM
velocity v_k = l_k / m [m/s], the angular momentum per unit mass
h_k = k_k / m [m^2/s] and contact forces in units of the weight,
f^_{n,k} = f_{n,k} / (m g).

**Disjunctions (Sec. 3.3.2.1).** For each free contact n and candidate
surface r, H_{n,r} in {0,1}; feet have sum_r H_{n,r} = 1, hands <= 1. The
implications H_{n,r} => p_n in mu(S_r) (13) and H_{n,r} => F_cone S_r^rot f <= 0
are written in the convex-hull (perspective) form of Balas: every contact
position and force is split into copies per surface,

    p_n = sum_r P_{n,r},   f_{n,k} = sum_r F_{n,r,k},
    Lambda_r P_{n,r} <= lambda_r' H_{n,r},   n_r^T P_{n,r} = (n_r^T p_r) H_{n,r},
    C_r F_{n,r,k} <= 0,   n_r^T F_{n,r,k} <= f_max H_{n,r},

which is the convex hull of the union of the bounded polyhedra {p in S_r,
f_k in cone_r, n_r^T f_k <= f_max} (each scaled by H_{n,r}), i.e. the tightest
convex relaxation of one contact's disjunction. A hand's "no surface" option
is one more copy P_{n,0} in H_{n,0} * B (B a box around the whole
workspace, H_{n,0} = 1 - sum_r H_{n,r}) with no force, so a hand with no
surface carries f = 0 exactly. ``formulation="big_m"`` writes the same
implications with big-M constants computed from the reach box of each
contact (M_i = max over the box of Lambda_i p - lambda_i) for comparison.
lambda_r' = lambda_r - margin shrinks the surface so that the whole sole
(flat feet: half-sizes rotated by the yaw) stays on it.

**Reachability.** Linear: Delta p_min <= p_n - p_prev <= Delta p_max. SOC [58]:
per circle j, ||p_n^{xy} - p_prev^{xy} - [[c, -s], [s, c]]_prev c_j|| <= d_j,
where (c, s) approximate (cos, sin) of the previous contact's yaw by the
chords of H sectors of the yaw range; the sector binaries S_{n,h} (one set
serves both functions, sum_h S_{n,h} = 1) select the chord, again in hull
form (theta = sum_h theta_h, phi_h S_h <= theta_h <= phi_{h+1} S_h), and
c^2 + s^2 <= 1 tightens the relaxation. Effector-CoM distance:
||p_n - r_k - o_e|| <= l_e at every active knot (for a hand, + M H_{n,0}: an unused hand
does not constrain the CoM; M is the diameter of the workspace box).

**Surface compatibility (valid inequalities).** Two feet n, m are related when m is the previous
step of n (p_n - p_m in the reach box) or both are constrained at a common knot
(||(p_n - o_n) - (p_m - o_m)|| <= l_n + l_m). On the exact bounding boxes of the candidate regions
(shrunk surface within the reach box), surface r of n and r' of m are compatible when the boxes
can satisfy the relation. Arc consistency removes the candidates no surface of a related foot
supports (a surface unreachable from every candidate of the previous step is dropped before
branching), and for the pairs left H_{n,r} <= sum_{r' compatible with r} H_{m,r'}. Both only remove
assignments that violate the reach or distance rows, so the optimum is unchanged; the
inequalities cut fractional points that mix far surfaces of consecutive steps. Aggregates
p_n = sum_r P_{n,r} and f_{n,k} = sum_r F_{n,r,k} are variables of their own (one equality each):
the same program with a sparser KKT system.

**Dynamics (light problem (4), Sec. 3.3.2.2)**, point contacts, inscribed
pyramids |t_i^T f| <= mu/sqrt(2) n^T f:

    v_k = v_{k-1} + (g_vec + g sum f^_{n,k}) Delta_k
    r_k = r_{k-1} + v_k Delta_k
    h_k = h_{k-1} + g sum_n kappa_{n,k} Delta_k,  kappa = (p_n - r_k) x f^_{n,k}

Each component of the cross product is a bilinear form a_i^T b_i, written as
the difference of convex quadratics (8)-(9), a_i^T b_i = 1/4 (a_bar_i - b_bar_i),
with the convex sides a_bar_i >= ||a_i + b_i||^2, b_bar_i >= ||a_i - b_i||^2 kept as
rotated second-order cones, and the concave sides replaced by their tightest
convex (linear) over-estimator on the box of u = a_i +- b_i, the secant
a_bar_i <= sum_j (lo_j + hi_j) u_j - lo_j hi_j, with the boxes computed exactly from
the distance limits (|p - r - o_e| <= l_e) and the force pyramids. Without
the secant the relaxation could create any torque by inflating a_bar and
b_bar together; with it the relaxation of a_bar = ||u||^2 is its convex hull over the box. ``single_iteration`` is this one convex
relaxation; ``iterative`` adds, from the previous iterate's values u_bar, the
soft-constraint pull of Sec. 3.2.0.2 towards the supporting hyperplane,
eta (a_bar - (2 u_bar^T u - ||u_bar||^2)) >= 0 (linear, exact at the boundary). A
trust region (the other heuristic of Sec. 3.2.0.2) would confine every
contact to the previous iterate's neighbourhood and so remove the surface
choice from all but the first iteration; the soft constraint only biases.
``time_varying`` makes Delta_k variables in [Delta_min, Delta_max] and,
as the second phase of Sec. 3.2.0.3 does, uses first-order approximations of
the products with time around the previous iterate,
x Delta ~ x_bar Delta + x Delta_bar - x_bar Delta_bar, inside the trust region
|Delta_k - Delta_bar_k| <= rho. ``none`` keeps only kinematics: r_k are free
except for the distance limits (a kinematically consistent CoM path).

**Objective phi^cnt**, every term weighted by ``ContactWeights``:
com_goal ||A_goal (r_K - r_goal)||^2 + com_velocity_goal ||v_K - v_goal||^2
+ angular_momentum_goal ||h_K||^2 (with a velocity goal)
+ sum_k Delta [com_velocity ||v_k||^2 + angular_momentum ||h_k||^2
+ com_acceleration ||g_vec / g + sum_n f^_{n,k}||^2 (the momentum rate l_dot / (m g))
+ force sum_n ||f^_{n,k}||^2 + angular_relaxation sum (a_bar + b_bar)]
+ com_height sum_k Delta (r_k^z - mean_{n active foot} (p_n^z - o_e^z))^2 (nominal height)
+ step_length sum_n ||p_n - p_prev(n)||^2 + time sum_k ((Delta_k - Delta)/Delta)^2.
In ``none``, v_k is the finite difference (r_k - r_{k-1}) / Delta.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from kd_core.errors import InfeasibleProblem, InvalidMotion, InvalidSurface
from kd_core.robots.model import RobotModel
from kd_core.terrain import Surface, Terrain
from kd_planner.contacts.conic_program import Affine, ConicProgramBuilder, MixedIntegerConicProgram
from kd_planner.contacts.sequence import ContactPlannerSettings, ContactSequence, EffectorLimits

GRAVITY = 9.81
_KNOT_TOL = 1e-6
_ELASTIC_WEIGHT = 1e4


@dataclass(frozen=True)
class Linearization:
    """Values of the previous iterate of the sequential convex models.

    Attributes:
        positions: contact index -> (3,) p_n [m].
        com, velocity: (K+1, 3) r_k [m], v_k [m/s].
        forces: (contact, knot) -> (3,) f^ [m g].
        timesteps: (K,) Delta_k [s].
        yaw: contact index -> theta_n [rad].
    """

    positions: dict[int, np.ndarray]
    com: np.ndarray
    velocity: np.ndarray
    forces: dict[tuple[int, int], np.ndarray]
    timesteps: np.ndarray
    yaw: dict[int, float] = field(default_factory=dict)


@dataclass
class ContactProblem:
    """An assembled problem plus the expressions needed to read a solution.

    Attributes:
        program: the mixed-integer conic program.
        knot_times: (K+1,) nominal knot times [s].
        active: contact index -> active knots.
        candidates: free contact index -> candidate surface indices (into ``terrain.surfaces``).
        surface_binaries: free contact index -> [(surface index or -1 for "none", binary expression)].
        positions, yaw: contact index -> expression of p_n (3) / theta_n (1).
        com, velocity, amom: per knot expressions (3) of r_k, v_k, h_k.
        forces: (contact, knot) -> expression of f^ (3).
        timesteps: per interval expression of Delta_k (1).
        dc_terms: (contact, knot, component) -> (a_bar, b_bar) expressions.
        fixed_surfaces: fixed contact index -> surface index.
        elastic: free contact index -> displacement expression (elastic diagnosis only).
        yaw_cos_sin: contact index -> expressions of (cos theta, sin theta) (chords in the SOC model).
        pull_terms, pull_weight: per DC epigraph (contact, knot, component indices, epigraph, u, sign
            of b in u = a +- b) and eta Delta: what ``relinearize`` needs for the soft constraint.
    """

    program: MixedIntegerConicProgram
    terrain: Terrain
    sequence: ContactSequence
    settings: ContactPlannerSettings
    mass: float
    knot_times: np.ndarray
    active: dict[int, list[int]]
    candidates: dict[int, list[int]]
    surface_binaries: dict[int, list[tuple[int, Affine]]]
    positions: dict[int, Affine]
    yaw: dict[int, Affine]
    com: list[Affine]
    velocity: list[Affine]
    amom: list[Affine]
    forces: dict[tuple[int, int], Affine]
    timesteps: list[Affine]
    dc_terms: dict[tuple[int, int, int], tuple[Affine, Affine]]
    fixed_surfaces: dict[int, int]
    offsets: dict[str, np.ndarray]
    elastic: dict[int, Affine] = field(default_factory=dict)
    yaw_cos_sin: dict[int, tuple[Affine, Affine]] = field(default_factory=dict)
    pull_terms: list[tuple[int, int, tuple[int, int, int, int], Affine, Affine, float]] = field(
        default_factory=list
    )
    pull_weight: float = 0.0

    @property
    def dynamic(self) -> bool:
        return self.settings.dynamics_model != "none"


def rotation_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def contact_rotation(normal: np.ndarray, yaw: float) -> np.ndarray:
    r"""Contact frame R = R_align(n) R_z(yaw): z along the surface normal n, x the yawed heading.

    R_align is the smallest rotation taking the world z axis onto n (Rodrigues).
    """
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, n)
    s = float(np.linalg.norm(axis))
    c = float(z @ n)
    if s < 1e-12:
        align = np.eye(3)
    else:
        k = axis / s
        K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        align = np.eye(3) + s * K + (1.0 - c) * (K @ K)
    return align @ rotation_z(yaw)


@functools.cache
def _standing_offsets(robot_name: str, model_id: int) -> dict[str, tuple[float, float, float]]:
    del model_id
    from kd_core.robots import load_robot

    robot = load_robot(robot_name)
    return _compute_offsets(robot)


def _compute_offsets(robot: RobotModel) -> dict[str, tuple[float, float, float]]:
    q = robot.standing_configuration()
    com = robot.com(q)
    return {
        name: tuple(float(v) for v in placement.translation - com)  # type: ignore[misc]
        for name, placement in robot.effector_placements(q).items()
    }


def effector_offsets(robot: RobotModel, sequence: ContactSequence) -> dict[str, np.ndarray]:
    """o_e per effector: the limits' com_offset, else standing posture offset rotated by the heading."""
    try:
        standing = _standing_offsets(robot.name, id(robot.model))
    except Exception:  # a robot not from the registry
        standing = _compute_offsets(robot)
    R = rotation_z(sequence.heading)
    out = {}
    for e in robot.end_effectors:
        limits = sequence.limits_of(e.name)
        out[e.name] = (
            limits.com_offset.copy() if limits.com_offset is not None else R @ np.array(standing[e.name])
        )
    return out


def _friction_rows(surface: Surface) -> np.ndarray:
    """(4, 3) rows C with C f <= 0 iff f is in the inscribed pyramid of the surface's cone."""
    t1, t2, n = surface.rotation.T
    mu = surface.friction / math.sqrt(2.0)
    return np.array([t1 - mu * n, -t1 - mu * n, t2 - mu * n, -t2 - mu * n])


def _surface_margins(surface: Surface, half_size: tuple[float, float], yaw: float | None, margin: float):
    """Per edge row, the distance to keep from the boundary (sole support + margin) [m]."""
    hx, hy = half_size
    if hx == 0.0 and hy == 0.0:
        return np.full(surface.A.shape[0], margin)
    if yaw is None:
        return np.full(surface.A.shape[0], math.hypot(hx, hy) + margin)
    R = contact_rotation(surface.normal, yaw)
    return hx * np.abs(surface.A @ R[:, 0]) + hy * np.abs(surface.A @ R[:, 1]) + margin


def _region_feasible(surface: Surface, b_shrunk: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Is {p : A p <= b', n^T p = d, lower <= p <= upper} non-empty (a small LP)?"""
    res = scipy.optimize.linprog(
        np.zeros(3),
        A_ub=surface.A,
        b_ub=b_shrunk,
        A_eq=surface.normal.reshape(1, 3),
        b_eq=[surface.offset],
        bounds=list(zip(lower, upper)),
        method="highs",
    )
    return bool(res.status == 0)


def _region_bounds(
    surface: Surface, b_shrunk: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """Bounding box of {p : A p <= b', n^T p = d, lower <= p <= upper}, None if it is empty.

    The region is a convex polygon in the surface plane: with p = c + T y (T = in-plane axes),
    every constraint is a half-plane G_i y <= h_i and the vertices are the feasible pairwise
    intersections of their boundary lines.
    """
    T = surface.rotation[:, :2]
    c = surface.offset * surface.normal
    rows = [surface.A @ T]
    rhs = [b_shrunk - surface.A @ c]
    for axis in range(3):
        t = T[axis]
        if float(np.linalg.norm(t)) < 1e-12:  # the plane is orthogonal to this axis: p[axis] = c[axis]
            if c[axis] > upper[axis] + 1e-9 or c[axis] < lower[axis] - 1e-9:
                return None
            continue
        rows.append(np.vstack([t, -t]))
        rhs.append(np.array([upper[axis] - c[axis], c[axis] - lower[axis]]))
    G = np.vstack(rows)
    h = np.concatenate(rhs)
    scale = np.linalg.norm(G, axis=1)
    G, h = G / scale[:, None], h / scale
    i, j = np.triu_indices(G.shape[0], 1)
    det = G[i, 0] * G[j, 1] - G[i, 1] * G[j, 0]
    ok = np.abs(det) > 1e-12
    i, j, det = i[ok], j[ok], det[ok]
    y = np.column_stack([(h[i] * G[j, 1] - h[j] * G[i, 1]) / det, (G[i, 0] * h[j] - G[j, 0] * h[i]) / det])
    y = y[np.all(y @ G.T <= h + 1e-9, axis=1)]
    if y.shape[0] == 0:
        return None
    points = c + y @ T.T
    return points.min(axis=0), points.max(axis=0)


def _boxes_compatible(
    a: tuple[np.ndarray, np.ndarray],
    b: tuple[np.ndarray, np.ndarray],
    relation: tuple[str, np.ndarray, float],
) -> bool:
    """Can p_a in box a and p_b in box b satisfy the relation on p_a - p_b?

    ("box", [lo; hi], 0): lo <= p_a - p_b <= hi; ("ball", shift, radius): ||p_a - p_b - shift|| <= radius.
    Exact for the boxes, so conservative for the regions they bound.
    """
    d_lo, d_hi = a[0] - b[1], a[1] - b[0]
    kind, data, radius = relation
    if kind == "box":
        return bool(np.all(d_lo <= data[1] + 1e-7) and np.all(d_hi >= data[0] - 1e-7))
    closest = np.clip(data, d_lo, d_hi)
    return bool(np.linalg.norm(closest - data) <= radius + 1e-7)


def _surface_keys(terrain: Terrain, options: list[tuple[int, Affine]]) -> list[float]:
    """Branching order of one contact's surfaces: their centroids along the axis of largest spread
    (neighbouring surfaces are similar choices); the "no surface" option of a hand last."""
    centroids = {r: terrain.surfaces[r].vertices.mean(axis=0) for r, _ in options if r >= 0}
    if not centroids:
        return [0.0 for _ in options]
    pts = np.array(list(centroids.values()))
    axis = int(np.argmax(pts.max(axis=0) - pts.min(axis=0)))
    last = float(pts[:, axis].max()) + 1.0
    return [float(centroids[r][axis]) if r >= 0 else last for r, _ in options]


def _describe(sequence: ContactSequence, n: int) -> str:
    c = sequence.contacts[n]
    return f"contact #{n} ({c.effector}, t=[{c.t_start:g}, {c.t_end:g}] s)"


_Relation = tuple[str, np.ndarray, float]


def _reverse(relation: _Relation) -> _Relation:
    """The relation on p_b - p_a from the one on p_a - p_b."""
    kind, data, radius = relation
    if kind == "box":
        return kind, np.vstack([-data[1], -data[0]]), radius
    return kind, -data, radius


def _compatible(
    a: tuple[np.ndarray, np.ndarray] | None, b: tuple[np.ndarray, np.ndarray] | None, relation: _Relation
) -> bool:
    """``_boxes_compatible``, keeping a pair whose region box is unknown (None)."""
    if a is None or b is None:
        return True
    return _boxes_compatible(a, b, relation)


def _step_box(lim: EffectorLimits, use_soc: bool) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo, hi) of the step p_n - p_prev: the linear step limits, or with the SOC
    reachability the square around the yaw-sector circles (z from the linear limits)."""
    if use_soc and lim.circles:
        radius = min(float(np.linalg.norm(cc)) + d for cc, d in lim.circles)
        return np.array([-radius, -radius, lim.step_min[2]]), np.array([radius, radius, lim.step_max[2]])
    return lim.step_min, lim.step_max


def _pair_relations(
    contacts: tuple,
    free: list[int],
    previous: dict[int, int | None],
    is_hand: dict[int, bool],
    limits: dict[int, EffectorLimits],
    active: dict[int, list[int]],
    offsets: dict[str, np.ndarray],
    use_soc: bool,
) -> list[tuple[int, int, _Relation]]:
    """Necessary conditions on p_n - p_m between feet (n free): (n, m, relation on p_n - p_m).

    Successive contacts of a foot: the reach box (for the SOC model, the box of the smallest circle
    bound |c_j| + d_j, as ``reach_box`` uses). Feet constrained at a common knot k: both lie within
    l of r_k + o, so ||(p_n - o_n) - (p_m - o_m)|| <= l_n + l_m.
    """
    out: list[tuple[int, int, _Relation]] = []

    def constrained(i: int) -> set[int]:
        return {k for k in active[i] if not (k == 0 and contacts[i].fixed)}

    for n in free:
        if is_hand[n]:
            continue
        p = previous[n]
        if p is not None and not is_hand[p]:
            step_lo, step_hi = _step_box(limits[n], use_soc)
            out.append((n, p, ("box", np.vstack([step_lo, step_hi]), 0.0)))
        for m in range(len(contacts)):
            if m == n or is_hand[m] or (not contacts[m].fixed and m < n):
                continue
            if constrained(n) & constrained(m):
                shift = offsets[contacts[n].effector] - offsets[contacts[m].effector]
                radius = limits[n].com_distance + limits[m].com_distance
                out.append((n, m, ("ball", shift, radius)))
    return out


def _propagate_compatibility(
    sequence: ContactSequence,
    candidates: dict[int, list[int]],
    regions: dict[int, dict[int, tuple[np.ndarray, np.ndarray] | None]],
    relations: list[tuple[int, int, _Relation]],
    is_hand: dict[int, bool],
) -> None:
    """Arc consistency: drop each foot candidate that no candidate of a related foot supports.

    Every contact of a relation is a foot (it must be placed), so a surface of contact a with no
    compatible surface of contact b is in no feasible assignment. Raises InfeasibleProblem naming
    the contact left without a surface.
    """
    changed = True
    while changed:
        changed = False
        for n, m, relation in relations:
            for a, b, rel in ((n, m, relation), (m, n, _reverse(relation))):
                if sequence.contacts[a].fixed or is_hand[a]:
                    continue
                b_cands = list(regions[b]) if sequence.contacts[b].fixed else candidates[b]
                keep = [
                    r
                    for r in candidates[a]
                    if any(_compatible(regions[a][r], regions[b][rb], rel) for rb in b_cands)
                ]
                if len(keep) == len(candidates[a]):
                    continue
                if not keep:
                    reason = "reach" if rel[0] == "box" else "CoM distance"
                    raise InfeasibleProblem(
                        f"{_describe(sequence, a)} cannot be placed: none of its reachable surfaces is "
                        f"compatible ({reason} limits) with any surface left for {_describe(sequence, b)}",
                        status="no_reachable_surface",
                    )
                candidates[a] = keep
                changed = True


def validate_inputs(terrain: Terrain, robot: RobotModel, sequence: ContactSequence) -> None:
    """Raise InvalidSurface / InvalidMotion for inputs the planner cannot use."""
    if not isinstance(terrain, Terrain) or len(terrain) == 0:
        raise InvalidSurface("terrain has no surfaces; the contact planner needs at least one convex surface")
    for s in terrain.surfaces:
        if not (np.all(np.isfinite(s.A)) and np.all(np.isfinite(s.b))):
            raise InvalidSurface(
                f"surface {s.name!r}: repeated consecutive vertices (an edge of zero length); "
                f"give each corner of the convex polygon once"
            )
    names = robot.effector_names
    for i, c in enumerate(sequence.contacts):
        if c.effector not in names:
            raise InvalidMotion(
                f"contact #{i}: robot {robot.name!r} has no effector {c.effector!r}; valid: {names}"
            )
        if c.surface and c.surface not in terrain.names():
            raise InvalidMotion(f"contact #{i}: unknown surface {c.surface!r}; valid: {terrain.names()}")
    if sequence.num_fixed == len(sequence.contacts):
        raise InvalidMotion("contact sequence: every contact is fixed; at least one must be free to plan")


def _workspace_box(terrain: Terrain, sequence: ContactSequence, pad: float) -> tuple[np.ndarray, np.ndarray]:
    pts = [s.vertices for s in terrain.surfaces] + [sequence.initial_com.reshape(1, 3)]
    allp = np.vstack(pts)
    return allp.min(axis=0) - pad, allp.max(axis=0) + pad


def build_contact_problem(
    terrain: Terrain,
    robot: RobotModel,
    sequence: ContactSequence,
    settings: ContactPlannerSettings,
    linearization: Linearization | None = None,
    elastic: bool = False,
    fixed_assignment: dict[int, int] | None = None,
    compatibility_cuts: bool = True,
) -> ContactProblem:
    """Assemble the problem of the module docstring.

    Args:
        linearization: previous iterate (iterative and time-varying models); None = first iteration.
        elastic: let every free contact leave its surface (displacement d_n), its reachability box
            (slack sigma_n) and its CoM distance limit (slack rho_n), at cost 1e4 (||d||^2 + ||sigma||^2
            + rho^2); the contact that needs the largest slack is the one that cannot be placed.
        fixed_assignment: free contact -> the only surface index allowed (-1 = none, hands);
            used to evaluate a given surface choice (exhaustive enumeration, tests).
        compatibility_cuts: remove the surfaces no choice of a related foot (previous step, foot in
            contact at the same knot) can reach, and add H_{n,r} <= sum_{r' compatible} H_{m,r'} for
            the pairs left; valid for every integral assignment, so the optimum is unchanged (off:
            the plain formulation, to check exactly that).

    Raises:
        InvalidSurface, InvalidMotion: unusable input.
        InfeasibleProblem: a foot contact with no surface within reach (names the contact).
    """
    validate_inputs(terrain, robot, sequence)
    model = settings.dynamics_model
    dynamic = model != "none"
    weights = settings.weights
    mass = robot.mass
    horizon = sequence.horizon
    K = max(1, round(horizon / settings.time_step))
    dt = horizon / K
    knot_times = np.arange(K + 1) * dt
    use_soc = settings.reachability == "soc"
    hull = settings.formulation == "hull"
    time_varying = model == "time_varying" and linearization is not None
    iterative_pull = model in ("iterative", "time_varying") and linearization is not None

    contacts = sequence.contacts
    N = len(contacts)
    effectors = {e.name: e for e in robot.end_effectors}
    offsets = effector_offsets(robot, sequence)
    limits: dict[int, EffectorLimits] = {n: sequence.limits_of(contacts[n].effector) for n in range(N)}
    previous = {n: sequence.previous_contact(n) for n in range(N)}
    is_hand = {n: effectors[contacts[n].effector].role == "hand" for n in range(N)}

    active: dict[int, list[int]] = {}
    for n, c in enumerate(contacts):
        ks = [k for k in range(K + 1) if c.t_start - _KNOT_TOL <= knot_times[k] <= c.t_end + _KNOT_TOL]
        if not ks:
            ks = [min(K, max(0, round(0.5 * (c.t_start + c.t_end) / dt)))]
        active[n] = ks

    # Fixed contacts: their surface and yaw.
    fixed_surfaces: dict[int, int] = {}
    yaw_value: dict[int, float] = {}
    for n, c in enumerate(contacts):
        if not c.fixed:
            continue
        assert c.position is not None
        if c.surface:
            idx = terrain.names().index(c.surface)
        else:
            found = [i for i, s in enumerate(terrain.surfaces) if s.contains(c.position.tolist(), 1e-3)]
            if not found:
                raise InvalidMotion(
                    f"{_describe(sequence, n)}: fixed position {np.round(c.position, 4).tolist()} lies on no "
                    f"terrain surface (tolerance 1 mm); surfaces: {terrain.names()}"
                )
            idx = found[0]
        fixed_surfaces[n] = idx
        yaw_value[n] = sequence.heading if c.yaw is None else float(c.yaw)
    for n, c in enumerate(contacts):
        if c.fixed:
            continue
        if c.yaw is not None:
            yaw_value[n] = float(c.yaw)
        else:
            p = previous[n]
            yaw_value[n] = yaw_value.get(p, sequence.heading) if p is not None else sequence.heading

    # Reach boxes (interval propagation from the fixed contacts) and candidate surfaces.
    ws_lo, ws_hi = _workspace_box(terrain, sequence, pad=1.0)
    boxes: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def reach_box(n: int) -> tuple[np.ndarray, np.ndarray]:
        if n in boxes:
            return boxes[n]
        c = contacts[n]
        if c.fixed:
            assert c.position is not None
            boxes[n] = (c.position.copy(), c.position.copy())
            return boxes[n]
        p = previous[n]
        lo, hi = ws_lo.copy(), ws_hi.copy()
        if p is not None and not is_hand[n]:
            plo, phi = reach_box(p)
            step_lo, step_hi = _step_box(limits[n], use_soc)
            lo, hi = np.maximum(lo, plo + step_lo), np.minimum(hi, phi + step_hi)
        boxes[n] = (lo, hi)
        return boxes[n]

    def hand_box(n: int) -> tuple[np.ndarray, np.ndarray]:
        """Hands: within l_h of r + o_h while a foot m is within l_m of r + o_m, for every
        foot contact m active at the same time, so p_n - p_m lies in (o_h - o_m) +- (l_h + l_m)."""
        lo, hi = ws_lo.copy(), ws_hi.copy()
        c = contacts[n]
        reach_n = limits[n].com_distance
        for m in range(N):
            o = contacts[m]
            if is_hand[m] or o.t_end < c.t_start or o.t_start > c.t_end:
                continue
            mlo, mhi = reach_box(m)
            shift = offsets[c.effector] - offsets[o.effector]
            radius = reach_n + limits[m].com_distance
            lo = np.maximum(lo, mlo + shift - radius)
            hi = np.minimum(hi, mhi + shift + radius)
        return lo, hi

    free = [n for n in range(N) if not contacts[n].fixed]
    # Refine the feet's boxes with every contact that shares a knot with them: both are within
    # reach of the same CoM there, so p_n - p_m lies in (o_n - o_m) +- (l_n + l_m).
    for _ in range(2):
        for n in free:
            if is_hand[n]:
                continue
            lo, hi = reach_box(n)
            for m in range(N):
                if m == n or is_hand[m] or not set(active[n]) & set(active[m]):
                    continue
                mlo, mhi = reach_box(m)
                shift = offsets[contacts[n].effector] - offsets[contacts[m].effector]
                radius = limits[n].com_distance + limits[m].com_distance
                lo = np.maximum(lo, mlo + shift - radius)
                hi = np.minimum(hi, mhi + shift + radius)
            boxes[n] = (lo, np.maximum(hi, lo))
    candidates: dict[int, list[int]] = {}
    shrunk_b: dict[tuple[int, int], np.ndarray] = {}
    for n in sorted(free, key=lambda i: is_hand[i]):  # feet first: hand boxes use the feet's
        if is_hand[n]:
            boxes[n] = hand_box(n)
        lo, hi = reach_box(n)
        eff = effectors[contacts[n].effector]
        half = eff.half_size if eff.contact == "flat" else (0.0, 0.0)
        cands = []
        for r, s in enumerate(terrain.surfaces):
            if fixed_assignment is not None and fixed_assignment.get(n, r) != r:
                continue
            if contacts[n].surface and s.name != contacts[n].surface:
                continue
            vmin, vmax = s.vertices.min(axis=0), s.vertices.max(axis=0)
            if np.any(vmin > hi + 1e-9) or np.any(vmax < lo - 1e-9):
                continue
            b = s.b - _surface_margins(s, half, None if use_soc else yaw_value[n], settings.surface_margin)
            if not _region_feasible(s, b, lo - 1e-9, hi + 1e-9):
                continue
            cands.append(r)
            shrunk_b[(n, r)] = b
        if not cands and not is_hand[n] and not elastic:
            raise InfeasibleProblem(
                f"{_describe(sequence, n)} cannot be placed: no terrain surface lies within its reach box "
                f"{np.round(lo, 3).tolist()} .. {np.round(hi, 3).tolist()} (after the {settings.surface_margin} m "
                f"margin and the sole size); surfaces: {terrain.names()}",
                status="no_reachable_surface",
            )
        if elastic and not cands and not is_hand[n]:
            # keep every surface so the diagnosis can measure how far the contact must move
            for r, s in enumerate(terrain.surfaces):
                cands.append(r)
                shrunk_b[(n, r)] = s.b - settings.surface_margin
        if cands:
            vmin = np.min([terrain.surfaces[r].vertices.min(axis=0) for r in cands], axis=0)
            vmax = np.max([terrain.surfaces[r].vertices.max(axis=0) for r in cands], axis=0)
            if not is_hand[n]:
                boxes[n] = (np.maximum(lo, vmin), np.minimum(hi, vmax))
        candidates[n] = cands

    # Pairwise surface compatibility (reachability between successive steps of a foot, CoM distance
    # between feet in contact at the same knot), on exact bounding boxes of each candidate region;
    # arc consistency removes candidates no choice of the related contact supports, and the
    # remaining incompatibilities become valid inequalities H_{n,r} <= sum_{r' ~ r} H_{m,r'}.
    relations: list[tuple[int, int, _Relation]] = []
    regions: dict[int, dict[int, tuple[np.ndarray, np.ndarray] | None]] = {}
    if compatibility_cuts and not elastic:
        relations = _pair_relations(contacts, free, previous, is_hand, limits, active, offsets, use_soc)
        regions = {
            n: {r: _region_bounds(terrain.surfaces[r], shrunk_b[(n, r)], *boxes[n]) for r in candidates[n]}
            for n in free
        }
        for n in range(N):
            point = contacts[n].position
            if contacts[n].fixed and point is not None:
                regions[n] = {fixed_surfaces[n]: (point.copy(), point.copy())}
        _propagate_compatibility(sequence, candidates, regions, relations, is_hand)
        for n in free:
            if is_hand[n] or not candidates[n]:
                continue
            known = [regions[n][r] for r in candidates[n]]
            if all(bb is not None for bb in known):
                lo, hi = boxes[n]
                vmin = np.min([bb[0] for bb in known if bb is not None], axis=0)
                vmax = np.max([bb[1] for bb in known if bb is not None], axis=0)
                boxes[n] = (np.maximum(lo, vmin - 1e-9), np.maximum(np.minimum(hi, vmax + 1e-9), lo))

    B = ConicProgramBuilder()
    g = GRAVITY

    # --- Contact positions, yaw and surface binaries -------------------------------------
    positions: dict[int, Affine] = {}
    yaw_expr: dict[int, Affine] = {}
    surface_binaries: dict[int, list[tuple[int, Affine]]] = {}
    cos_sin: dict[int, tuple[Affine, Affine]] = {}
    elastic_terms: dict[int, Affine] = {}
    for n in range(N):
        c = contacts[n]
        if c.fixed:
            assert c.position is not None
            positions[n] = Affine.constant(c.position)
            yaw_expr[n] = Affine.constant([yaw_value[n]])
            cos_sin[n] = (
                Affine.constant([math.cos(yaw_value[n])]),
                Affine.constant([math.sin(yaw_value[n])]),
            )
            continue
        cands = candidates[n]
        options: list[tuple[int, Affine]] = []
        copies: list[Affine] = []
        hand_none = is_hand[n] and (fixed_assignment is None or fixed_assignment.get(n, -1) == -1)
        lo, hi = boxes[n]
        if hull:
            for r in cands:
                s = terrain.surfaces[r]
                H = B.add_variables(f"H[{n},{s.name}]", 1, binary=True)
                P = B.add_variables(f"P[{n},{s.name}]", 3)
                B.add_inequality(P.transform(s.A) - H.transform(shrunk_b[(n, r)].reshape(-1, 1)))
                B.add_equality(P.dot(s.normal) - H * s.offset)
                options.append((r, H))
                copies.append(P)
            if hand_none:
                H0 = B.add_variables(f"H[{n},none]", 1, binary=True)
                P0 = B.add_variables(f"P[{n},none]", 3)
                B.add_inequality(P0 - H0.transform(hi.reshape(3, 1)))
                B.add_inequality(H0.transform(lo.reshape(3, 1)) - P0)
                options.append((-1, H0))
                copies.append(P0)
            total = copies[0] if copies else Affine.zeros(3)
            for P in copies[1:]:
                total = total + P
            # p_n as its own variable (p_n = sum_r P_{n,r}): the reach, distance and torque rows then
            # read 3 columns instead of 3 per surface, a sparser KKT system for the same program
            pos = B.add_variables(f"p[{n}]", 3)
            B.add_equality(pos - total)
        else:
            pos = B.add_variables(f"p[{n}]", 3)
            B.add_inequality(pos - hi)
            B.add_inequality(lo - pos)
            span_lo, span_hi = lo, hi
            for r in cands:
                s = terrain.surfaces[r]
                H = B.add_variables(f"H[{n},{s.name}]", 1, binary=True)
                b = shrunk_b[(n, r)]
                # M_i = max over the box of (a_i pos - b_i): the tightest valid constant.
                center, half = 0.5 * (span_lo + span_hi), 0.5 * (span_hi - span_lo)
                M_edges = np.maximum(s.A @ center + np.abs(s.A) @ half - b, 0.0)
                M_plane = float(abs(s.normal @ center - s.offset) + np.abs(s.normal) @ half)
                B.add_inequality(pos.transform(s.A) - b - (1.0 - H).transform(M_edges.reshape(-1, 1)))
                B.add_inequality(pos.dot(s.normal) - s.offset - (1.0 - H) * M_plane)
                B.add_inequality(s.offset - pos.dot(s.normal) - (1.0 - H) * M_plane)
                options.append((r, H))
            if hand_none:
                H0 = B.add_variables(f"H[{n},none]", 1, binary=True)
                options.append((-1, H0))
        if elastic:
            d = B.add_variables(f"elastic[{n}]", 3)
            B.add_quadratic_cost(d, _ELASTIC_WEIGHT)
            pos = pos + d
            elastic_terms[n] = d
        if options:
            B.add_group(
                Affine.stack([h for _, h in options]), exact=True, keys=_surface_keys(terrain, options)
            )
        positions[n] = pos
        surface_binaries[n] = options

        if use_soc and not is_hand[n]:
            theta = B.add_variables(f"yaw[{n}]", 1, lower=sequence.yaw_range[0], upper=sequence.yaw_range[1])
            breaks = np.linspace(sequence.yaw_range[0], sequence.yaw_range[1], settings.yaw_sectors + 1)
            sectors = []
            thetas = []
            cos_e = Affine.zeros(1)
            sin_e = Affine.zeros(1)
            for h in range(settings.yaw_sectors):
                a0, a1 = breaks[h], breaks[h + 1]
                S = B.add_variables(f"S[{n},{h}]", 1, binary=True)
                th = B.add_variables(f"theta[{n},{h}]", 1)
                B.add_inequality(S * a0 - th)
                B.add_inequality(th - S * a1)
                gc = (math.cos(a1) - math.cos(a0)) / (a1 - a0)
                gs = (math.sin(a1) - math.sin(a0)) / (a1 - a0)
                cos_e = cos_e + th * gc + S * (math.cos(a0) - gc * a0)
                sin_e = sin_e + th * gs + S * (math.sin(a0) - gs * a0)
                sectors.append(S)
                thetas.append(th)
            B.add_group(Affine.stack(sectors), exact=True)
            total = thetas[0]
            for th in thetas[1:]:
                total = total + th
            B.add_equality(theta - total)
            B.add_second_order_cone(Affine.constant([1.0]), Affine.stack([cos_e, sin_e]))
            yaw_expr[n] = theta
            cos_sin[n] = (cos_e, sin_e)
        else:
            yaw_expr[n] = Affine.constant([yaw_value[n]])
            cos_sin[n] = (
                Affine.constant([math.cos(yaw_value[n])]),
                Affine.constant([math.sin(yaw_value[n])]),
            )

    for n, m, relation in relations:
        if contacts[n].fixed or contacts[m].fixed:
            continue  # arc consistency already removed every candidate the fixed contact rules out
        for ca, cb in ((n, m), (m, n)):
            rel = relation if ca == n else _reverse(relation)
            b_options = [(r, H) for r, H in surface_binaries[cb] if r >= 0]
            for r, H in surface_binaries[ca]:
                if r < 0:
                    continue
                support = [Hb for rb, Hb in b_options if _compatible(regions[ca][r], regions[cb][rb], rel)]
                if len(support) == len(b_options):
                    continue
                expr = H
                for Hb in support:
                    expr = expr - Hb
                B.add_inequality(expr)

    # --- Reachability between successive contacts of a foot ------------------------------
    for n in free:
        p_ref = previous[n]
        if p_ref is None or is_hand[n]:
            continue
        lim = limits[n]
        delta = positions[n] - positions[p_ref]
        if use_soc and lim.circles:
            c_ref, s_ref = cos_sin[p_ref]
            for center, radius in lim.circles:
                rotated = Affine.stack(
                    [c_ref * center[0] - s_ref * center[1], s_ref * center[0] + c_ref * center[1]]
                )
                B.add_second_order_cone(Affine.constant([radius]), delta[0:2] - rotated)
            B.add_inequality(delta[2] - lim.step_max[2])
            B.add_inequality(lim.step_min[2] - delta[2])
            B.add_inequality(yaw_expr[n] - yaw_expr[p_ref] - sequence.max_yaw_change)
            B.add_inequality(yaw_expr[p_ref] - yaw_expr[n] - sequence.max_yaw_change)
        else:
            step_slack: Affine | float = 0.0
            if elastic:
                sigma = B.add_variables(f"step_slack[{n}]", 3, lower=0.0)
                B.add_quadratic_cost(sigma, _ELASTIC_WEIGHT)
                elastic_terms[n] = elastic_terms[n] + sigma
                step_slack = sigma
            B.add_inequality(delta - lim.step_max - step_slack)
            B.add_inequality(lim.step_min - delta - step_slack)
        B.add_quadratic_cost(delta, weights.step_length)

    # --- Timesteps, CoM, momentum -------------------------------------------------------
    timesteps: list[Affine] = []
    dt_range = settings.time_step_range or (0.5 * dt, 1.5 * dt)
    for k in range(1, K + 1):
        if time_varying:
            assert linearization is not None
            d = B.add_variables(f"dt[{k}]", 1, lower=dt_range[0], upper=dt_range[1])
            bar = float(linearization.timesteps[k - 1])
            B.add_inequality(d - (bar + settings.time_trust_region))
            B.add_inequality((bar - settings.time_trust_region) - d)
            B.add_quadratic_cost((d - dt) * (1.0 / dt), weights.time)
            timesteps.append(d)
        else:
            timesteps.append(Affine.constant([dt]))
    com: list[Affine] = [Affine.constant(sequence.initial_com)]
    velocity: list[Affine] = [Affine.constant(sequence.initial_lmom / mass)]
    amom: list[Affine] = [Affine.constant(sequence.initial_amom / mass)]
    for k in range(1, K + 1):
        com.append(B.add_variables(f"r[{k}]", 3))
        if dynamic:
            velocity.append(B.add_variables(f"v[{k}]", 3))
            if settings.angular_momentum:
                amom.append(B.add_variables(f"h[{k}]", 1 * 3))
            else:
                amom.append(Affine.zeros(3))
        else:
            velocity.append((com[k] - com[k - 1]) * (1.0 / dt))
            amom.append(Affine.zeros(3))

    # --- Forces with friction cones ------------------------------------------------------
    forces: dict[tuple[int, int], Affine] = {}
    if dynamic:
        for n in range(N):
            f_max = limits[n].max_force
            knots = [k for k in active[n] if k >= 1]
            if not knots:
                continue
            if contacts[n].fixed:
                s = terrain.surfaces[fixed_surfaces[n]]
                C = _friction_rows(s)
                for k in knots:
                    f = B.add_variables(f"f[{n},{k}]", 3)
                    B.add_inequality(f.transform(C))
                    B.add_inequality(f.dot(s.normal) - f_max)
                    forces[(n, k)] = f
                continue
            options = [(r, H) for r, H in surface_binaries[n] if r >= 0]
            # Surfaces with the same force set K_r = {C_r f <= 0, n_r^T f <= f_max} (same normal,
            # pyramid axes and friction: flat stones, the treads of a stair) share one copy,
            # F in (sum_r H_r) K: for identical convex K containing 0, sum_r H_r K = (sum_r H_r) K, so
            # this is the same hull (same relaxation, same integral points) with fewer variables.
            force_classes: dict[tuple[float, ...], tuple[int, Affine]] = {}
            for r, H in options:
                s = terrain.surfaces[r]
                key = tuple(np.round(np.concatenate([_friction_rows(s).ravel(), s.normal]), 12).tolist())
                if key in force_classes:
                    first, used = force_classes[key]
                    force_classes[key] = (first, used + H)
                else:
                    force_classes[key] = (r, H)
            for k in knots:
                if hull:
                    parts = []
                    for r, used in force_classes.values():
                        s = terrain.surfaces[r]
                        F = B.add_variables(f"F[{n},{s.name},{k}]", 3)
                        B.add_inequality(F.transform(_friction_rows(s)))
                        B.add_inequality(F.dot(s.normal) - used * f_max)
                        parts.append(F)
                    if not parts:
                        forces[(n, k)] = Affine.zeros(3)
                        continue
                    total_f = parts[0]
                    for F in parts[1:]:
                        total_f = total_f + F
                    f = B.add_variables(f"f[{n},{k}]", 3)  # f = sum_r F_{n,r}, as p_n above
                    B.add_equality(f - total_f)
                else:
                    if not options:
                        forces[(n, k)] = Affine.zeros(3)
                        continue
                    f = B.add_variables(f"f[{n},{k}]", 3)
                    mu_max = max(terrain.surfaces[r].friction for r, _ in options)
                    box = f_max * (1.0 + mu_max)
                    used = options[0][1]
                    for _, H in options[1:]:
                        used = used + H
                    B.add_inequality(f - used.transform(np.full((3, 1), box)))
                    B.add_inequality(-f - used.transform(np.full((3, 1), box)))
                    for r, H in options:
                        s = terrain.surfaces[r]
                        C = _friction_rows(s)
                        M_cone = np.abs(C) @ np.full(3, box)
                        B.add_inequality(f.transform(C) - (1.0 - H).transform(M_cone.reshape(-1, 1)))
                        M_n = float(np.abs(s.normal) @ np.full(3, box))
                        B.add_inequality(f.dot(s.normal) - f_max - (1.0 - H) * M_n)
                forces[(n, k)] = f

    # Exact box of each contact's force over its candidate pyramids, conv{0, f_max (n + mu'(+-t1 +-t2))}.
    force_box: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for n in range(N):
        surf_ids = (
            [fixed_surfaces[n]]
            if contacts[n].fixed
            else [r for r, _ in surface_binaries.get(n, []) if r >= 0]
        )
        lo_f, hi_f = np.zeros(3), np.zeros(3)
        for r in surf_ids:
            s = terrain.surfaces[r]
            t1, t2, nn = s.rotation.T
            mu = s.friction / math.sqrt(2.0)
            for a1 in (-1.0, 1.0):
                for a2 in (-1.0, 1.0):
                    corner = limits[n].max_force * (nn + mu * (a1 * t1 + a2 * t2))
                    lo_f, hi_f = np.minimum(lo_f, corner), np.maximum(hi_f, corner)
        force_box[n] = (lo_f, hi_f)

    # --- Effector-CoM distance -----------------------------------------------------------
    for n in range(N):
        lim = limits[n]
        o = offsets[contacts[n].effector]
        reach_radius = Affine.constant([lim.com_distance])
        none_option = [h for r, h in surface_binaries.get(n, []) if r < 0]
        if none_option:
            # A hand on no surface has no reach constraint: ||p - r_k - o|| <= l + M H_none, with M the
            # diameter of the workspace box (p and r_k both lie in it), so H_none = 1 frees it.
            reach_radius = reach_radius + none_option[0] * float(np.linalg.norm(ws_hi - ws_lo))
        if elastic and n in elastic_terms:
            rho = B.add_variables(f"distance_slack[{n}]", 1, lower=0.0)
            B.add_quadratic_cost(rho, _ELASTIC_WEIGHT)
            elastic_terms[n] = elastic_terms[n] + Affine.stack([rho, rho, rho])
            reach_radius = reach_radius + rho
        for k in active[n]:
            if k == 0 and contacts[n].fixed:
                continue
            B.add_second_order_cone(reach_radius, positions[n] - com[k] - o)

    # --- Dynamics -------------------------------------------------------------------------
    dc_terms: dict[tuple[int, int, int], tuple[Affine, Affine]] = {}
    pull_terms: list[tuple[int, int, tuple[int, int, int, int], Affine, Affine, float]] = []
    gvec = np.array([0.0, 0.0, -g])
    if dynamic:
        lin = linearization

        def times_dt(expr: Affine, bar: np.ndarray, k: int) -> Affine:
            """expr * Delta_k, first-order around (bar, Delta_bar) when the timestep is a variable."""
            if not time_varying:
                return expr * dt
            assert lin is not None
            d_bar = float(lin.timesteps[k - 1])
            d = timesteps[k - 1]
            return expr * d_bar + d.transform(bar.reshape(-1, 1)) - bar * d_bar

        for k in range(1, K + 1):
            contributing = [n for n in range(N) if (n, k) in forces and len(forces[(n, k)].rows)]
            total_f = Affine.zeros(3)
            for n in contributing:
                total_f = total_f + forces[(n, k)]
            accel = total_f * g + gvec
            if time_varying:
                assert lin is not None
                f_bar = np.zeros(3)
                for n in contributing:
                    f_bar = f_bar + lin.forces.get((n, k), np.zeros(3))
                accel_bar = f_bar * g + gvec
                B.add_equality(velocity[k] - velocity[k - 1] - times_dt(accel, accel_bar, k))
                B.add_equality(com[k] - com[k - 1] - times_dt(velocity[k], lin.velocity[k], k))
            else:
                B.add_equality(velocity[k] - velocity[k - 1] - accel * dt)
                B.add_equality(com[k] - com[k - 1] - velocity[k] * dt)
            if settings.angular_momentum:
                kappa_total = Affine.zeros(3)
                kappa_bar_total = np.zeros(3)
                for n in contributing:
                    f = forces[(n, k)]
                    lever = positions[n] - com[k]
                    o = offsets[contacts[n].effector]
                    lever_lo, lever_hi = o - limits[n].com_distance, o + limits[n].com_distance
                    f_lo, f_hi = force_box[n]
                    kappa = []
                    if lin is not None:
                        lever_bar = lin.positions.get(n, np.zeros(3)) - lin.com[k]
                        f_bar_n = lin.forces.get((n, k), np.zeros(3))
                        kappa_bar_total += np.cross(lever_bar, f_bar_n)
                    pairs = ((1, 2, 2, 1), (2, 0, 0, 2), (0, 1, 1, 0))
                    for i, (ia, ib, fa, fb) in enumerate(pairs):
                        # component i of lever x f = lever[ia] f[fa] - lever[ib] f[fb] = a^T b
                        a = Affine.stack([lever[ia], lever[ib]])
                        bvec = Affine.stack([f[fa], -f[fb]])
                        abar = B.add_variables(f"abar[{n},{k},{i}]", 1)
                        bbar = B.add_variables(f"bbar[{n},{k},{i}]", 1)
                        u_plus, u_minus = a + bvec, a - bvec
                        B.add_quadratic_epigraph(abar, u_plus)
                        B.add_quadratic_epigraph(bbar, u_minus)
                        a_lo = np.array([lever_lo[ia], lever_lo[ib]])
                        a_hi = np.array([lever_hi[ia], lever_hi[ib]])
                        b_lo = np.array([f_lo[fa], -f_hi[fb]])
                        b_hi = np.array([f_hi[fa], -f_lo[fb]])
                        for epi, u, lo_u, hi_u in (
                            (abar, u_plus, a_lo + b_lo, a_hi + b_hi),
                            (bbar, u_minus, a_lo - b_hi, a_hi - b_lo),
                        ):
                            # secant (concave envelope) of ||u||^2 over the box of u:
                            # u_j^2 <= (lo_j + hi_j) u_j - lo_j hi_j
                            B.add_inequality(epi - u.dot(lo_u + hi_u) + float(lo_u @ hi_u))
                        B.add_linear_cost(abar + bbar, weights.angular_relaxation * dt)
                        if iterative_pull:
                            assert lin is not None
                            a_val = np.array([lever_bar[ia], lever_bar[ib]])
                            b_val = np.array([f_bar_n[fa], -f_bar_n[fb]])
                            for epi, u, ub in ((abar, u_plus, a_val + b_val), (bbar, u_minus, a_val - b_val)):
                                # eta (epi - (2 ub^T u - ||ub||^2)) >= 0, the gap to the supporting plane
                                B.add_linear_cost(
                                    epi - u.dot(2.0 * ub) + float(ub @ ub), weights.soft_constraint * dt
                                )
                        kappa.append((abar - bbar) * 0.25)
                        dc_terms[(n, k, i)] = (abar, bbar)
                        pull_terms.append((n, k, (ia, ib, fa, fb), abar, u_plus, 1.0))
                        pull_terms.append((n, k, (ia, ib, fa, fb), bbar, u_minus, -1.0))
                    kappa_total = kappa_total + Affine.stack(kappa)
                B.add_equality(amom[k] - amom[k - 1] - times_dt(kappa_total * g, kappa_bar_total * g, k))
            # costs
            B.add_quadratic_cost(velocity[k], weights.com_velocity * dt)
            if settings.angular_momentum:
                B.add_quadratic_cost(amom[k], weights.angular_momentum * dt)
            for n in contributing:
                B.add_quadratic_cost(forces[(n, k)], weights.force * dt)
            B.add_quadratic_cost(accel * (1.0 / g), weights.com_acceleration * dt)
    else:
        for k in range(1, K + 1):
            B.add_quadratic_cost(velocity[k], weights.com_velocity * dt)

    # --- Posture: CoM height over the active contacts ------------------------------------
    for k in range(1, K + 1):
        stance = [n for n in range(N) if k in active[n] and not is_hand[n]]
        if not stance:
            continue
        nominal = Affine.zeros(1)
        for n in stance:
            nominal = nominal + (positions[n][2] - offsets[contacts[n].effector][2]) * (1.0 / len(stance))
        B.add_quadratic_cost(com[k][2] - nominal, weights.com_height * dt)

    # --- Goal -----------------------------------------------------------------------------
    goal = sequence.goal
    if goal.com is not None:
        mask = np.diag(goal.axes)
        err = (com[K] - goal.com).transform(mask)
        B.add_quadratic_cost(err, weights.com_goal)
        if goal.com_tolerance is not None:
            B.add_second_order_cone(Affine.constant([goal.com_tolerance]), err)
    if goal.com_velocity is not None:
        B.add_quadratic_cost(velocity[K] - goal.com_velocity, weights.com_velocity_goal)
        if dynamic and settings.angular_momentum:
            # coming to rest also means no residual spin: h_K -> 0
            B.add_quadratic_cost(amom[K], weights.angular_momentum_goal)

    program = B.build()
    return ContactProblem(
        program=program,
        terrain=terrain,
        sequence=sequence,
        settings=settings,
        mass=mass,
        knot_times=knot_times,
        active=active,
        candidates=candidates,
        surface_binaries=surface_binaries,
        positions=positions,
        yaw=yaw_expr,
        com=com,
        velocity=velocity,
        amom=amom,
        forces=forces,
        timesteps=timesteps,
        dc_terms=dc_terms,
        fixed_surfaces=fixed_surfaces,
        offsets=offsets,
        elastic=elastic_terms,
        yaw_cos_sin=cos_sin,
        pull_terms=pull_terms,
        pull_weight=weights.soft_constraint * dt,
    )


def relinearize(problem: ContactProblem, linearization: Linearization) -> MixedIntegerConicProgram:
    r"""The iterative model's program around ``linearization`` without rebuilding the problem.

    Only the objective changes between iterations of the fixed-timing iterative model: each
    epigraph a_bar >= ||u||^2 gets the soft-constraint cost eta Delta (a_bar - 2 u_bar^T u + ||u_bar||^2)
    (Sec. 3.2.0.2), linear in x, so q and c0 are updated and every matrix is shared.
    ``problem`` must have been built with ``linearization=None``.
    """
    prog = problem.program
    q = prog.q.copy()
    c0 = prog.c0
    c_linear = prog.c_linear
    q_linear = None if prog.q_linear is None else prog.q_linear.copy()
    w = problem.pull_weight
    for n, k, (ia, ib, fa, fb), epi, u, sign in problem.pull_terms:
        lever_bar = linearization.positions.get(n, np.zeros(3)) - linearization.com[k]
        f_bar = linearization.forces.get((n, k), np.zeros(3))
        u_bar = np.array([lever_bar[ia], lever_bar[ib]]) + sign * np.array([f_bar[fa], -f_bar[fb]])
        expr = epi - u.dot(2.0 * u_bar) + float(u_bar @ u_bar)
        for col, coef in expr.rows[0].items():
            q[col] += w * coef
            if q_linear is not None:
                q_linear[col] += w * coef
        c0 += w * float(expr.const[0])
        c_linear += w * float(expr.const[0])
    return dataclasses.replace(prog, q=q, c0=c0, q_linear=q_linear, c_linear=c_linear)
