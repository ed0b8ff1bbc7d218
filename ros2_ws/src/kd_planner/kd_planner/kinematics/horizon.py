r"""Time-horizon optimization of the whole trajectory, problem (18), as sequential convex QPs.

Starting from a trajectory q^{k-1} (problem (17)'s), each iteration linearizes
every residual block of ``KinematicProblem`` around q^{k-1} in the steps
dq = (dq_1, ..., dq_{N-1}) and solves one sparse QP

    min_dq  sum_t sum_b ||rho_b,t + sum_{s in {t-2, t-1, t}} J_b,t,s dq_s||^2 + lambda ||dq||^2   (18a)
    s.t.    q_min - q_t,j <= dq_t,j <= q_max - q_t,j                                      (18f)
            -v_max Delta_t <= q_t,j - q_{t-1},j + dq_t,j - dq_{t-1},j <= v_max Delta_t

then sets q^k_t = q^{k-1}_t (+) dq_t, the step refined by chord corrections
and, if it does not decrease the true (nonlinear) cost, backtracked (alpha in
{1, 1/2, 1/4}); lambda is raised when no alpha decreases the cost (see
``solve_horizon``). Each residual touches at most three consecutive knots
(accelerations), so the Hessian J^T J is block-banded with bandwidth 2 knots:
it is assembled in knot blocks (``normal_equations``, from the batched
residuals of ``linearization``) straight into LAPACK band storage, and the QP is
solved by a primal active-set method on that band (``solve_banded_qp``: bounds
by identity rows, joint-speed rows by their Schur complement; exact when it
settles, cost linear in N), falling back to a sparse interior-point method
(Clarabel) when it does not. Iterations stop when the relative cost decrease
falls below ``horizon_tolerance`` (the sequential convex method of Sec. 4.2.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import pinocchio as pin
import scipy.sparse as sp
from scipy.linalg import LinAlgError, lapack, solveh_banded

from kd_planner.kinematics.linearization import Linearization, StructuredJacobians, linearize
from kd_planner.kinematics.problem import KinematicProblem


@dataclass(frozen=True)
class HorizonReport:
    """Sequential convex iterations of problem (18)."""

    iterations: int
    cost_initial: float
    cost_final: float
    qp_failures: int
    # (N - 1, nv) bounds active in the last QP (a warm start for the next solve), or None.
    active_lower: np.ndarray | None = None
    active_upper: np.ndarray | None = None


@dataclass
class BandedNormalEquations:
    """Gauss-Newton normal equations of (18a) in knot blocks (i = t - 1 indexes dq_t).

    Attributes:
        diag: (T, nv, nv) H_{i,i} (damping included); sub1: (T, nv, nv) H_{i,i-1};
        sub2: (T, nv, nv) H_{i,i-2} (zero where the knot does not exist); g: (T, nv).
        cost: the cost at the linearization point.
    """

    diag: np.ndarray
    sub1: np.ndarray
    sub2: np.ndarray
    g: np.ndarray
    cost: float

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """H x for x (T, nv)."""
        y = np.einsum("kij,kj->ki", self.diag, x)
        y[1:] += np.einsum("kij,kj->ki", self.sub1[1:], x[:-1])
        y[:-1] += np.einsum("kji,kj->ki", self.sub1[1:], x[1:])
        y[2:] += np.einsum("kij,kj->ki", self.sub2[2:], x[:-2])
        y[:-2] += np.einsum("kji,kj->ki", self.sub2[2:], x[2:])
        return y

    def to_sparse(self) -> sp.csc_matrix:
        t_count, nv, _ = self.diag.shape
        rows, cols, vals = [], [], []
        local_r, local_c = np.meshgrid(np.arange(nv), np.arange(nv), indexing="ij")
        for shift, blocks in ((0, self.diag), (1, self.sub1), (2, self.sub2)):
            for i in range(shift, t_count):
                r0, c0 = i * nv, (i - shift) * nv
                rows.append((r0 + local_r).ravel())
                cols.append((c0 + local_c).ravel())
                vals.append(blocks[i].ravel())
                if shift:
                    rows.append((c0 + local_c).ravel())
                    cols.append((r0 + local_r).ravel())
                    vals.append(blocks[i].ravel())
        n = t_count * nv
        H = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
        H = H.tocsc()
        H.eliminate_zeros()
        return H


# A block-diagonal matrix per knot: (K, 6, 6) base block and (K, nj) joint diagonal.
_BlockDiag = tuple[np.ndarray, np.ndarray]


def _bd_scale(x: _BlockDiag, c: np.ndarray) -> _BlockDiag:
    """c (K,) * x."""
    return c[:, None, None] * x[0], c[:, None] * x[1]


def _bd_rows(x: _BlockDiag, w: np.ndarray) -> _BlockDiag:
    """diag(w) x for the (nv,) row weights w."""
    return w[None, :6, None] * x[0], w[None, 6:] * x[1]


def _bd_tt(x: _BlockDiag, y: _BlockDiag) -> _BlockDiag:
    """x^T y."""
    return x[0].transpose(0, 2, 1) @ y[0], x[1] * y[1]


def _bd_tvec(x: _BlockDiag, r: np.ndarray) -> np.ndarray:
    """x^T r for r (K, nv)."""
    return np.concatenate([(r[:, None, :6] @ x[0])[:, 0], x[1] * r[:, 6:]], axis=1)


def _bd_add(out: np.ndarray, x: _BlockDiag) -> None:
    """out (K, nv, nv) += x."""
    out[:, :6, :6] += x[0]
    j = np.arange(6, out.shape[1])
    out[:, j, j] += x[1]


def _factored_rows(st: StructuredJacobians) -> dict[str, _BlockDiag]:
    """The posture/velocity/acceleration Jacobians of every knot (slot 0: dq_t, 1: dq_{t-1}, 2: dq_{t-2})."""
    k = st.inv_dt.shape[0]
    nj = st.wv.shape[0] - 6
    ones = np.ones((k, nj))
    V1 = (st.B1, st.inv_dt[:, None] * ones)
    V0 = (st.B0, -st.inv_dt[:, None] * ones)
    P1 = (st.P1, st.inv_dtp[:, None] * ones)
    P0 = (st.P0, -st.inv_dtp[:, None] * ones)
    return {
        "p0": _bd_rows((st.Bp, ones), st.wpost),
        "v0": _bd_rows(V1, st.wv),
        "v1": _bd_scale(_bd_rows(V0, st.wv), st.m1),
        "a0": _bd_scale(V1, st.wa),
        "a1": _bd_scale((V0[0] - P1[0], V0[1] - P1[1]), st.wa * st.m1),
        "a2": _bd_scale(P0, -st.wa * st.m2),
    }


def _structured_normal_equations(lin: Linearization, nv: int, damping: float) -> BandedNormalEquations:
    st = lin.structured
    assert st is not None
    r = lin.residual
    Jd = st.Jd
    JdT = Jd.transpose(0, 2, 1)
    mom = slice(Jd.shape[1] - 6, Jd.shape[1])  # the momentum rows are the last dense rows
    diag = JdT @ Jd
    diag[:-1] += st.Jm1[1:].transpose(0, 2, 1) @ st.Jm1[1:]
    sub1 = JdT[:, :, mom] @ st.Jm1
    sub2 = np.zeros_like(diag)
    f = _factored_rows(st)
    for x, y in (("p0", "p0"), ("v0", "v0"), ("a0", "a0")):
        _bd_add(diag, _bd_tt(f[x], f[y]))
    nxt = {key: (val[0][1:], val[1][1:]) for key, val in f.items()}
    nxt2 = {key: (val[0][2:], val[1][2:]) for key, val in f.items()}
    _bd_add(diag[:-1], _bd_tt(nxt["v1"], nxt["v1"]))
    _bd_add(diag[:-1], _bd_tt(nxt["a1"], nxt["a1"]))
    _bd_add(diag[:-2], _bd_tt(nxt2["a2"], nxt2["a2"]))
    _bd_add(sub1, _bd_tt(f["v0"], f["v1"]))
    _bd_add(sub1, _bd_tt(f["a0"], f["a1"]))
    _bd_add(sub1[:-1], _bd_tt(nxt["a1"], nxt["a2"]))
    _bd_add(sub2, _bd_tt(f["a0"], f["a2"]))
    diag += damping * np.eye(nv)
    g = _structured_gradient(lin, r, f)
    return BandedNormalEquations(diag, sub1, sub2, g, float(np.sum(lin.cost)))


def _structured_gradient(
    lin: Linearization, residual: np.ndarray, f: dict[str, _BlockDiag] | None = None
) -> np.ndarray:
    st = lin.structured
    assert st is not None
    f = _factored_rows(st) if f is None else f
    rd = residual[:, st.dense_rows]
    rp, rv, ra = residual[:, st.posture], residual[:, st.velocity], residual[:, st.acceleration]
    g = (rd[:, None, :] @ st.Jd)[:, 0]
    g += _bd_tvec(f["p0"], rp) + _bd_tvec(f["v0"], rv) + _bd_tvec(f["a0"], ra)
    rm = rd[:, -6:]
    g[:-1] += (rm[1:, None, :] @ st.Jm1[1:])[:, 0]
    g[:-1] += _bd_tvec((f["v1"][0][1:], f["v1"][1][1:]), rv[1:]) + _bd_tvec(
        (f["a1"][0][1:], f["a1"][1][1:]), ra[1:]
    )
    g[:-2] += _bd_tvec((f["a2"][0][2:], f["a2"][1][2:]), ra[2:])
    return g


def normal_equations(lin: Linearization, nv: int, damping: float) -> BandedNormalEquations:
    """J^T J + damping I and J^T rho of a linearization of knots 1 ... N-1 (``linearize``)."""
    if lin.structured is not None:
        return _structured_normal_equations(lin, nv, damping)
    assert lin.J0 is not None and lin.J1 is not None and lin.J2 is not None
    J0, J1, J2, r = lin.J0, lin.J1, lin.J2, lin.residual
    m1 = J1.shape[1]
    J0T = J0.transpose(0, 2, 1)
    J1T = J1.transpose(0, 2, 1)
    J2T = J2.transpose(0, 2, 1)
    diag = J0T @ J0
    diag[:-1] += J1T[1:] @ J1[1:]
    diag[:-2] += J2T[2:] @ J2[2:]
    diag += damping * np.eye(nv)
    sub1 = J0T[:, :, -m1:] @ J1
    sub1[:-1] += J1T[1:, :, -nv:] @ J2[1:]
    sub2 = J0T[:, :, -nv:] @ J2
    return BandedNormalEquations(diag, sub1, sub2, _gradient(lin, r), float(np.sum(lin.cost)))


def build_horizon_qp(
    problem: KinematicProblem, q: np.ndarray
) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, np.ndarray, np.ndarray, float]:
    """Linearize (18) at q: returns (H, g, C, l, u, cost) for min 1/2 x^T H x + g^T x, l <= C x <= u.

    The variable x stacks dq_1 ... dq_{N-1} (each nv). (Inspection form; the
    solver works on the ``BandedNormalEquations`` directly.)
    """
    lin = linearize(problem, q, np.arange(1, problem.num_knots))
    ne = normal_equations(lin, problem.nv, problem.settings.damping)
    C, lower, upper = _constraints(problem, q)
    return ne.to_sparse(), ne.g.ravel(), C, lower, upper, ne.cost


def _constraints(problem: KinematicProblem, q: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
    n = problem.num_knots
    nv = problem.nv
    nj = nv - 6
    nx = (n - 1) * nv
    blocks = []
    lowers = []
    uppers = []
    joint_rows = sp.hstack([sp.csc_matrix((nj, 6)), sp.identity(nj)]).tocsc()
    # Joint limits (18f).
    blocks.append(sp.kron(sp.identity(n - 1), joint_rows))
    for t in range(1, n):
        lo, hi = problem.joint_bounds(q, t)
        lowers.append(lo)
        uppers.append(hi)
    if problem.settings.enforce_velocity_limits:
        # Joint speed: dq_t - dq_{t-1} on the joints (the t=1 row only has dq_1).
        diff = sp.identity(n - 1) - sp.eye(n - 1, k=-1)
        blocks.append(sp.kron(diff, joint_rows))
        for t in range(1, n):
            vlim = problem.velocity_limit(t)
            dj = q[t, 7:] - q[t - 1, 7:]
            lowers.append(np.minimum(-vlim - dj, 0.0))
            uppers.append(np.maximum(vlim - dj, 0.0))
    C = sp.vstack(blocks).tocsc()
    assert C.shape[1] == nx
    return C, np.concatenate(lowers), np.concatenate(uppers)


def solve_banded_spd(H: sp.spmatrix, rhs: np.ndarray) -> np.ndarray:
    """Solve H x = rhs for the banded symmetric positive definite H by banded Cholesky.

    With knot-major variables the bandwidth is below 3 nv, so this costs
    O(N nv^3), linear in the horizon.
    """
    upper = sp.triu(H, format="coo")
    bandwidth = int(np.max(upper.col - upper.row)) if upper.nnz else 0
    ab = np.zeros((bandwidth + 1, H.shape[0]))
    ab[bandwidth + upper.row - upper.col, upper.col] = upper.data
    return np.asarray(solveh_banded(ab, rhs, lower=False, check_finite=False))


def _box_active_set(
    H: sp.csc_matrix,
    g: np.ndarray,
    C: sp.csc_matrix,
    lower: np.ndarray,
    upper: np.ndarray,
    max_rounds: int = 12,
) -> np.ndarray | None:
    """Primal active-set method on the rows of C that are plain bounds (a single 1).

    Most (18) iterations have no active constraint, or only joints resting on a
    limit (e.g. grippers at their stop): fix the violated bounded variables at
    their bound, re-solve the reduced banded system, release the fixed ones
    whose multiplier has the wrong sign, and repeat. Returns the exact QP
    solution when the active set settles and every row of C holds, else None
    (then the interior point handles the general rows).
    """
    n = H.shape[0]
    Cr = C.tocsr()
    counts = np.diff(Cr.indptr)
    single = np.nonzero(counts == 1)[0]
    single = single[Cr.data[Cr.indptr[single]] == 1.0]
    var = Cr.indices[Cr.indptr[single]]
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    np.maximum.at(lo, var, lower[single])
    np.minimum.at(hi, var, upper[single])
    at_lower = np.zeros(n, dtype=bool)
    at_upper = np.zeros(n, dtype=bool)
    Hc = H.tocsc()
    x = np.zeros(n)
    for _ in range(max_rounds):
        fixed = at_lower | at_upper
        free = ~fixed
        x[:] = 0.0
        x[at_lower] = lo[at_lower]
        x[at_upper] = hi[at_upper]
        rhs = -(g[free] + (Hc[free][:, fixed] @ x[fixed] if np.any(fixed) else 0.0))
        try:
            x[free] = solve_banded_spd(Hc[free][:, free], rhs)
        except (LinAlgError, ValueError):
            return None
        if not np.all(np.isfinite(x)):
            return None
        grad = Hc @ x + g
        release_lower = at_lower & (grad < -1e-9)
        release_upper = at_upper & (grad > 1e-9)
        new_lower = free & (x < lo - 1e-12)
        new_upper = free & (x > hi + 1e-12)
        if not (release_lower.any() or release_upper.any() or new_lower.any() or new_upper.any()):
            r = Cr @ x
            if np.all(r <= upper + 1e-9) and np.all(r >= lower - 1e-9):
                return x
            return None
        at_lower = (at_lower & ~release_lower) | new_lower
        at_upper = (at_upper & ~release_upper) | new_upper
    return None


def solve_sparse_qp(
    H: sp.csc_matrix, g: np.ndarray, C: sp.csc_matrix, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, bool]:
    """min 1/2 x^T H x + g^T x s.t. lower <= C x <= upper.

    First the banded active-set solve (``_box_active_set``); if it does not
    settle or a general row is violated, Clarabel's sparse interior point.
    Why not proxsuite here: on the banded (18) QPs of Talos (2280 variables,
    265k Hessian non-zeros) proxsuite 0.8's sparse backend did not finish in
    minutes in our trials, while Clarabel (interior point, as the thesis used
    for (18)) solves them in about 20 iterations. The dense per-knot QPs of (17)
    use proxsuite.
    """
    g = np.asarray(g, dtype=float)
    x_active = _box_active_set(H, g, C, lower, upper)
    if x_active is not None:
        return x_active, True
    return _clarabel_qp(H, g, C, lower, upper)


def _band_storage(diag: np.ndarray, sub1: np.ndarray, sub2: np.ndarray) -> np.ndarray:
    """LAPACK upper band storage ab[kd + i - j, j] = H[i, j] (kd = 3 nv - 1) of the block matrix."""
    t_count, nv, _ = diag.shape
    kd = 3 * nv - 1
    # Column block i holds rows of blocks i-2, i-1, i: U_i = [H_{i-2,i}; H_{i-1,i}; H_{i,i}].
    U = np.concatenate([sub2.transpose(0, 2, 1), sub1.transpose(0, 2, 1), diag], axis=1)
    rr, cc = np.meshgrid(np.arange(3 * nv), np.arange(nv), indexing="ij")
    keep = rr - cc <= 2 * nv
    ab = np.zeros((kd + 1, t_count, nv))
    ab[(nv - 1 + rr - cc)[keep], :, cc[keep]] = U[:, keep].T
    return ab.reshape(kd + 1, t_count * nv)


@dataclass
class BoxQpSolution:
    """Solution of ``solve_banded_qp`` and the factorization of its last working set.

    ``factor`` is the LAPACK band Cholesky factor of H with the rows and columns
    of the fixed variables replaced by the identity; ``rows`` are the active
    joint-speed rows (t, j, side), ``Y`` = H_f^-1 C_a^T and ``S`` = C_a Y their
    Schur complement. ``solve_reduced`` applies the inverse of the reduced KKT
    matrix: fixed variables and active rows held at zero change (used by the
    corrections of ``solve_horizon``).
    """

    x: np.ndarray
    at_lower: np.ndarray
    at_upper: np.ndarray
    factor: np.ndarray
    rows: list[tuple[int, int, int, int]]
    Y: np.ndarray | None = None
    S: np.ndarray | None = None

    @property
    def fixed(self) -> np.ndarray:
        return self.at_lower | self.at_upper

    def solve_reduced(self, rhs: np.ndarray) -> np.ndarray | None:
        """x = 0 on the fixed variables and on the active rows, H_f x + C_a^T lambda = rhs_f."""
        fixed = self.fixed
        out, info = lapack.dpbtrs(self.factor, np.where(fixed, 0.0, rhs).ravel(), lower=0)
        if info != 0 or not np.all(np.isfinite(out)):
            return None
        x = out.reshape(rhs.shape)
        if self.rows and self.Y is not None and self.S is not None:
            lam = np.linalg.solve(self.S, _row_values(x, self.rows))
            x = x - (self.Y @ lam).reshape(rhs.shape)
        return np.where(fixed, 0.0, x)


# A working-set row (t, j, side, kind): kind SPEED_ROW is the joint-speed row
# x[t, 6 + j] - x[t - 1, 6 + j] (x[-1] = 0); kind BOUND_ROW the bound on x[t, j] of a variable
# fixed after the last factorization. side +1: at its upper value, -1: at its lower value.
SPEED_ROW = 0
BOUND_ROW = 1
Row = tuple[int, int, int, int]


def _row_values(x: np.ndarray, rows: list[Row]) -> np.ndarray:
    """c_r x of the working-set rows; x (T, nv, ...) gives (m_a, ...)."""
    t = np.array([r[0] for r in rows])
    speed = np.array([r[3] == SPEED_ROW for r in rows])
    j = np.array([r[1] for r in rows]) + 6 * speed
    has_prev = (speed & (t >= 1)).astype(float).reshape((-1,) + (1,) * (x.ndim - 2))
    return x[t, j] - has_prev * x[np.maximum(t - 1, 0), j]


def _row_matrix(rows: list[Row], shape: tuple[int, int], fixed: np.ndarray) -> np.ndarray:
    """Dense C_a^T (n, m_a) of the working-set rows, zero on the factor's fixed variables."""
    t_count, nv = shape
    Ct = np.zeros((t_count, nv, len(rows)))
    for i, (t, j, _, kind) in enumerate(rows):
        if kind == BOUND_ROW:
            Ct[t, j, i] = 1.0
            continue
        Ct[t, 6 + j, i] = 1.0
        if t >= 1:
            Ct[t - 1, 6 + j, i] = -1.0
    Ct[fixed] = 0.0
    return Ct.reshape(t_count * nv, len(rows))


def _row_gradient(grad: np.ndarray, rows: list[Row], lam: np.ndarray) -> None:
    """grad += C_a^T lambda (in place)."""
    for (t, j, _, kind), mult in zip(rows, lam):
        if kind == BOUND_ROW:
            grad[t, j] += mult
            continue
        grad[t, 6 + j] += mult
        if t >= 1:
            grad[t - 1, 6 + j] -= mult


def _fix_in_band(ab: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """Copy of the upper band storage with the rows and columns of the variables ``fixed`` (flat
    indices) replaced by those of the identity."""
    kd = ab.shape[0] - 1
    n = ab.shape[1]
    out = ab.copy()
    out[:, fixed] = 0.0  # columns: H[i, p], i <= p
    d = np.arange(1, kd + 1)
    cols = fixed[:, None] + d[None, :]  # row p: H[p, p + d] at ab[kd - d, p + d]
    valid = cols < n
    out[np.broadcast_to(kd - d, cols.shape)[valid], cols[valid]] = 0.0
    out[kd, fixed] = 1.0
    return out


def solve_banded_qp(
    ne: BandedNormalEquations,
    lo: np.ndarray,
    hi: np.ndarray,
    vlo: np.ndarray | None = None,
    vhi: np.ndarray | None = None,
    warm: BoxQpSolution | None = None,
    max_rounds: int = 24,
    max_bound_rows: int = 48,
) -> BoxQpSolution | None:
    """min 1/2 x^T H x + g^T x s.t. lo <= x <= hi (T, nv) and, with vlo/vhi (T, nj),
    vlo <= x[t, 6:] - x[t-1, 6:] <= vhi (x[-1] = 0), H block banded (the QP of (18)).

    Primal active-set method. The variables fixed at a bound are eliminated by
    replacing their rows and columns of H with the identity (the band survives:
    one banded Cholesky); active joint-speed rows, and bounds that become active
    after that factorization (up to ``max_bound_rows``), enter through their Schur
    complement S = C H_f^-1 C^T (one multi-column banded back-substitution), so
    adding constraints does not refactorize; releasing a factorized bound does.
    Violated bounds/rows are added, those whose multiplier has the wrong sign
    released, until nothing changes. ``warm`` (the previous sequential
    iteration's solution) gives the first working set. Returns None when it does
    not settle or a factorization fails (the caller falls back to the interior point).
    """
    shape = lo.shape
    if warm is not None and warm.at_lower.shape == shape:
        # (a wrong guess costs rounds, never correctness)
        at_lower = warm.at_lower & np.isfinite(lo)
        at_upper = warm.at_upper & np.isfinite(hi) & ~at_lower
        rows = [r for r in warm.rows if r[3] == SPEED_ROW] if vlo is not None else []
    else:
        # Cold start: the joints resting on a limit (a zero-width side) that the gradient at
        # x = 0 pushes against it are the likely active bounds.
        at_lower = (lo == 0.0) & (ne.g > 0.0)
        at_upper = (hi == 0.0) & (ne.g < 0.0) & ~at_lower
        rows = []
    ab_full: np.ndarray | None = None
    factor_key: bytes | None = None
    factor = np.zeros((0, 0))
    for _ in range(max_rounds):
        fixed = at_lower | at_upper
        x_fixed = np.where(at_lower, lo, np.where(at_upper, hi, 0.0))
        key = np.packbits(fixed).tobytes()
        if key != factor_key:
            if ab_full is None:
                ab_full = _band_storage(ne.diag, ne.sub1, ne.sub2)
            ab = _fix_in_band(ab_full, np.flatnonzero(fixed)) if np.any(fixed) else ab_full
            factor, info = lapack.dpbtrf(ab, lower=0)
            if info != 0:
                return None
            factor_key = key
        rhs = np.where(fixed, x_fixed, -(ne.g + ne.matvec(x_fixed))) if np.any(fixed) else -ne.g
        x0, info = lapack.dpbtrs(factor, rhs.ravel(), lower=0)
        if info != 0 or not np.all(np.isfinite(x0)):
            return None
        x = np.where(fixed, x_fixed, x0.reshape(shape))
        Y = S = None
        if rows:
            Ct = _row_matrix(rows, shape, fixed)
            determined = ~np.any(Ct != 0.0, axis=0)
            if np.any(determined):
                # Rows on fixed variables only are set by the bounds: not constraints of this solve.
                rows = [r for r, d in zip(rows, determined) if not d]
                Ct = Ct[:, ~determined]
        lam = np.zeros(len(rows))
        if rows:
            Y, info = lapack.dpbtrs(factor, Ct, lower=0)
            if info != 0:
                return None
            S = _row_values(Y.reshape(shape + (len(rows),)), rows)
            target = np.array(
                [
                    (hi[t, j] if side > 0 else lo[t, j])
                    if kind == BOUND_ROW
                    else (vhi[t, j] if side > 0 else vlo[t, j])  # type: ignore[index]
                    for t, j, side, kind in rows
                ]
            )
            try:
                lam = np.linalg.solve(S, _row_values(x, rows) - target)
            except np.linalg.LinAlgError:
                return None
            x = x - (Y @ lam).reshape(shape)
            if not np.all(np.isfinite(x)):
                return None
        grad = ne.matvec(x) + ne.g
        _row_gradient(grad, rows, lam)
        release_lower = at_lower & (grad < -1e-9)
        release_upper = at_upper & (grad > 1e-9)
        keep = [r for r, mult in zip(rows, lam) if mult * r[2] >= -1e-9]
        changed = len(keep) != len(rows)
        held = fixed.copy()
        for t, j, _, kind in keep:
            if kind == BOUND_ROW:
                held[t, j] = True
        new_lower = ~held & (x < lo - 1e-12)
        new_upper = ~held & (x > hi + 1e-12)
        for side, new in ((-1, new_lower), (1, new_upper)):
            for t, j in zip(*np.nonzero(new)):
                keep.append((int(t), int(j), side, BOUND_ROW))
                changed = True
        if vlo is not None and vhi is not None:
            speed = x[:, 6:].copy()
            speed[1:] -= x[:-1, 6:]
            present = {(t, j) for t, j, _, kind in rows if kind == SPEED_ROW}
            for side, bad in ((1, speed > vhi + 1e-12), (-1, speed < vlo - 1e-12)):
                for t, j in zip(*np.nonzero(bad)):
                    if (int(t), int(j)) not in present:
                        keep.append((int(t), int(j), side, SPEED_ROW))
                        changed = True
        released = bool(release_lower.any() or release_upper.any())
        if not (changed or released):
            # Report every active bound in the masks (bound rows folded in).
            out_lower, out_upper = at_lower.copy(), at_upper.copy()
            for t, j, side, kind in rows:
                if kind == BOUND_ROW:
                    (out_upper if side > 0 else out_lower)[t, j] = True
            return BoxQpSolution(x, out_lower, out_upper, factor, rows, Y, S)
        at_lower = at_lower & ~release_lower
        at_upper = at_upper & ~release_upper
        bound_rows = [r for r in keep if r[3] == BOUND_ROW]
        if released or len(bound_rows) > max_bound_rows:
            # A refactorization anyway: fold the bound rows into the fixed set.
            for t, j, side, _ in bound_rows:
                (at_upper if side > 0 else at_lower)[t, j] = True
            keep = [r for r in keep if r[3] == SPEED_ROW]
        rows = keep
    return None


def solve_banded_box_qp(
    ne: BandedNormalEquations,
    lo: np.ndarray,
    hi: np.ndarray,
    active_lower: np.ndarray | None = None,
    active_upper: np.ndarray | None = None,
) -> BoxQpSolution | None:
    """``solve_banded_qp`` with bounds only; the active set warm-started from the given masks."""
    warm = None
    if active_lower is not None and active_upper is not None:
        warm = BoxQpSolution(np.zeros(lo.shape), active_lower, active_upper, np.zeros((0, 0)), [])
    return solve_banded_qp(ne, lo, hi, warm=warm)


def _clarabel_qp(
    H: sp.csc_matrix, g: np.ndarray, C: sp.csc_matrix, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, bool]:
    """Clarabel's interior point on min 1/2 x^T H x + g^T x s.t. lower <= C x <= upper; (x, solved)."""
    n = H.shape[0]
    P = sp.triu(H, format="csc")
    A = sp.vstack([C, -C]).tocsc()
    b = np.concatenate([upper, -lower])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = 100
    solver = clarabel.DefaultSolver(
        P, np.asarray(g, dtype=float), A, b, [clarabel.NonnegativeConeT(A.shape[0])], settings
    )
    solution = solver.solve()
    ok = str(solution.status) in ("Solved", "AlmostSolved")
    x = np.array(solution.x) if len(solution.x) == n else np.zeros(n)
    if not np.all(np.isfinite(x)):
        return np.zeros(n), False
    return x, ok


def _bounds(
    problem: KinematicProblem, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-variable bounds (18f) (T, nv) and the joint-speed row bounds (T, nj) of dq_t - dq_{t-1}."""
    robot = problem.robot
    nv = problem.nv
    qj = q[1:, 7:]
    t_count = qj.shape[0]
    lo = np.full((t_count, nv), -np.inf)
    hi = np.full((t_count, nv), np.inf)
    lo[:, 6:] = np.minimum(robot.q_lower - qj, 0.0)
    hi[:, 6:] = np.maximum(robot.q_upper - qj, 0.0)
    # (1 - 1e-9): an active speed row then stays within v_max after the Lie-group round trip.
    vlim = (1.0 - 1e-9) * problem.settings.velocity_limit_scale * robot.v_max[None, :] * problem.dts[:, None]
    dj = q[1:, 7:] - q[:-1, 7:]
    return lo, hi, np.minimum(-vlim - dj, 0.0), np.maximum(vlim - dj, 0.0)


def apply_step(problem: KinematicProblem, q: np.ndarray, x: np.ndarray, alpha: float) -> np.ndarray:
    nv = problem.nv
    model = problem.robot.model
    out = q.copy()
    for t in range(1, problem.num_knots):
        out[t] = pin.integrate(model, q[t], alpha * x[(t - 1) * nv : t * nv])
    out[1:, 7:] = np.clip(out[1:, 7:], problem.robot.q_lower, problem.robot.q_upper)
    return out


def _speed_ok(x: np.ndarray, vlo: np.ndarray, vhi: np.ndarray) -> bool:
    """Joint-speed rows of (18): vlo <= dq_t,j - dq_{t-1},j <= vhi (x (T, nv), dq_0 = 0)."""
    speed = x[:, 6:].copy()
    speed[1:] -= x[:-1, 6:]
    return bool(np.all(speed <= vhi + 1e-9) and np.all(speed >= vlo - 1e-9))


def _speed_fraction(x: np.ndarray, d: np.ndarray, vlo: np.ndarray, vhi: np.ndarray) -> float:
    """Largest beta in [0, 1] with x + beta d within the joint-speed rows (x assumed within them)."""
    sx = x[:, 6:].copy()
    sx[1:] -= x[:-1, 6:]
    sd = d[:, 6:].copy()
    sd[1:] -= d[:-1, 6:]
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(sd > 0.0, (vhi - sx) / sd, np.inf)
        down = np.where(sd < 0.0, (vlo - sx) / sd, np.inf)
    return float(np.clip(min(np.min(up), np.min(down)), 0.0, 1.0))


def solve_horizon(
    problem: KinematicProblem,
    q: np.ndarray,
    active: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, HorizonReport]:
    """Problem (18) from the trajectory q (N, nq); returns the improved q and the report.

    ``active`` = (at_lower, at_upper), (N - 1, nv) masks of the bounds expected
    active (the per-knot IK's last QPs, or a previous horizon solve), warm-starts
    the first QP's active set.

    Each sequential iteration linearizes at q, solves the QP for the step x and
    then refines it with up to ``settings.horizon_corrections`` chord corrections: with
    the residuals rho(q (+) x) at the trial point and the same Jacobians and
    factorization, x <- x + c with (J^T J + lambda I) c = -(J^T rho(q (+) x) + lambda x)
    on the free variables. The large contact and CoM weights make the plain
    Gauss-Newton step overshoot (its second-order effect on the stance feet);
    the corrections pull the trial point back onto the linearized constraints at
    the cost of one residual evaluation and one banded back-substitution each.
    A correction is kept only if it lowers the true cost (and is shortened to
    keep the joint-speed rows); if the refined step does not decrease the cost,
    the step is backtracked (alpha in {1/2, 1/4}, each refined the same way) and
    finally the damping raised.
    """
    s = problem.settings
    damping_scale = 1.0
    cost0 = None
    failures = 0
    iterations = 0
    cost = np.inf
    if problem.num_knots < 2:
        return q, HorizonReport(0, 0.0, 0.0, 0)
    knots = np.arange(1, problem.num_knots)
    nv = problem.nv
    warm: BoxQpSolution | None = None
    if active is not None and active[0].shape == (problem.num_knots - 1, nv):
        warm = BoxQpSolution(np.zeros((0, nv)), active[0], active[1], np.zeros((0, 0)), [])
    for _ in range(s.horizon_max_iterations):
        lin = linearize(problem, q, knots, structured=True)
        damping = damping_scale * s.damping
        ne = normal_equations(lin, nv, damping)
        cost = ne.cost
        if cost0 is None:
            cost0 = cost
        lo, hi, vlo, vhi = _bounds(problem, q)
        if s.enforce_velocity_limits:
            solved = solve_banded_qp(ne, lo, hi, vlo, vhi, warm=warm)
        else:
            solved = solve_banded_qp(ne, lo, hi, warm=warm)
        if solved is not None:
            warm = solved
            x, ok = solved.x, True
        else:
            # The active set did not settle: sparse interior point.
            warm = None
            C, lower, upper = _constraints(problem, q)
            x_flat, ok = _clarabel_qp(ne.to_sparse(), ne.g.ravel(), C, lower, upper)
            x = x_flat.reshape(-1, nv)
        if not ok:
            failures += 1
        iterations += 1
        accepted = False
        for alpha in (1.0, 0.5, 0.25):
            candidate, new_cost = _corrected_step(problem, q, lin, solved, alpha * x, damping, vlo, vhi)
            if new_cost < cost:
                accepted = True
                break
        if not accepted:
            damping_scale *= 1e3
            continue
        decrease = (cost - new_cost) / max(cost, 1e-12)
        q, cost = candidate, new_cost
        if decrease < s.horizon_tolerance:
            break
    masks = (warm.at_lower, warm.at_upper) if warm is not None else (None, None)
    return q, HorizonReport(iterations, float(cost0 or 0.0), float(cost), failures, *masks)


def _corrected_step(
    problem: KinematicProblem,
    q: np.ndarray,
    lin: Linearization,
    solved: BoxQpSolution | None,
    step: np.ndarray,
    damping: float,
    vlo: np.ndarray,
    vhi: np.ndarray,
) -> tuple[np.ndarray, float]:
    """q (+) step refined by up to ``settings.horizon_corrections`` chord corrections; (q_new, true cost)."""
    s = problem.settings
    knots = lin.knots
    candidate = apply_step(problem, q, step.ravel(), 1.0)
    trial = linearize(problem, candidate, knots, derivatives=False)
    new_cost = float(np.sum(trial.cost))
    for _ in range(s.horizon_corrections if solved is not None else 0):
        assert solved is not None
        dc = solved.solve_reduced(-(_gradient(lin, trial.residual) + damping * step))
        if dc is None:
            break
        corrected = step + dc
        if s.enforce_velocity_limits and not _speed_ok(corrected, vlo, vhi):
            # Keep the joint-speed rows: the largest fraction of the correction that does.
            beta = _speed_fraction(step, dc, vlo, vhi)
            if beta <= 0.0:
                break
            corrected = step + beta * dc
        cand = apply_step(problem, q, corrected.ravel(), 1.0)
        tr = linearize(problem, cand, knots, derivatives=False)
        c_cost = float(np.sum(tr.cost))
        if not c_cost < new_cost:
            break
        improvement = (new_cost - c_cost) / max(new_cost, 1e-12)
        step, candidate, trial, new_cost = corrected, cand, tr, c_cost
        if improvement < 0.1 * s.horizon_tolerance:
            break
    return candidate, new_cost


def _gradient(lin: Linearization, residual: np.ndarray) -> np.ndarray:
    """J^T residual (T, nv) with the Jacobians of ``lin`` (knots 1 ... N-1)."""
    if lin.structured is not None:
        return _structured_gradient(lin, residual)
    assert lin.J0 is not None and lin.J1 is not None and lin.J2 is not None
    m1 = lin.J1.shape[1]
    nv = lin.J2.shape[1]
    g = (residual[:, None, :] @ lin.J0)[:, 0]
    g[:-1] += (residual[1:, None, -m1:] @ lin.J1[1:])[:, 0]
    g[:-2] += (residual[2:, None, -nv:] @ lin.J2[2:])[:, 0]
    return g
