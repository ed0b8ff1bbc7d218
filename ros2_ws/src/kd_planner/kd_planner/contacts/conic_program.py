r"""Sparse mixed-integer conic programs in Clarabel's standard form.

The contact planner states its model with affine expressions of named
variables; ``ConicProgramBuilder`` turns them into the matrices that both the
branch and bound (Clarabel relaxations) and the SCIP peer read:

    minimize    1/2 x^T P x + q^T x + c0
    subject to  A x + s = b,   s in K = {0}^{n_eq} x R_+^{n_in} x SOC_{d_1} x ... x SOC_{d_m}
                x_i in {0, 1}  for i in ``binaries``

Binary variables are relaxed to 0 <= x_i <= 1 by two rows of the nonnegative
block; their right-hand sides (``binary_upper_rows``, ``binary_lower_rows``)
are what the branch and bound rewrites in every node, so that one Clarabel
solver object (and its symbolic KKT factorization) serves the whole tree.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp


class Affine:
    """A vector of affine expressions ``M x + c`` with sparse rows.

    ``rows[i]`` maps a variable index to its coefficient in expression i and
    ``const[i]`` is the constant. Expressions are small (a 3-vector, a scalar),
    so dictionaries are faster to combine than sparse matrices here.
    """

    __slots__ = ("const", "rows")
    __array_ufunc__ = None  # numpy operands defer to Affine's reflected operators

    def __init__(self, rows: list[dict[int, float]], const: np.ndarray) -> None:
        self.rows = rows
        self.const = np.asarray(const, dtype=float).reshape(len(rows))

    @staticmethod
    def variables(indices: Iterable[int]) -> Affine:
        idx = [int(i) for i in indices]
        return Affine([{i: 1.0} for i in idx], np.zeros(len(idx)))

    @staticmethod
    def constant(values: Sequence[float] | np.ndarray | float) -> Affine:
        c = np.atleast_1d(np.asarray(values, dtype=float))
        return Affine([{} for _ in range(c.shape[0])], c)

    @staticmethod
    def zeros(size: int) -> Affine:
        return Affine([{} for _ in range(size)], np.zeros(size))

    @staticmethod
    def stack(parts: Sequence[Affine]) -> Affine:
        rows: list[dict[int, float]] = []
        for p in parts:
            rows.extend(dict(r) for r in p.rows)
        const = np.concatenate([p.const for p in parts]) if parts else np.zeros(0)
        return Affine(rows, const)

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, item: int | slice | Sequence[int]) -> Affine:
        if isinstance(item, int):
            return Affine([dict(self.rows[item])], self.const[item : item + 1 if item != -1 else None])
        if isinstance(item, slice):
            idx = list(range(len(self.rows)))[item]
        else:
            idx = [int(i) for i in item]
        return Affine([dict(self.rows[i]) for i in idx], self.const[idx])

    def _combine(self, other: Affine | np.ndarray | float, sign: float) -> Affine:
        if not isinstance(other, Affine):
            other = Affine.constant(np.broadcast_to(np.asarray(other, dtype=float), (len(self),)).copy())
        if len(other) != len(self):
            raise ValueError(f"affine size mismatch: {len(self)} vs {len(other)}")
        rows = []
        for a, b in zip(self.rows, other.rows):
            r = dict(a)
            for k, v in b.items():
                r[k] = r.get(k, 0.0) + sign * v
            rows.append(r)
        return Affine(rows, self.const + sign * other.const)

    def __add__(self, other: Affine | np.ndarray | float) -> Affine:
        return self._combine(other, 1.0)

    def __radd__(self, other: np.ndarray | float) -> Affine:
        return self._combine(other, 1.0)

    def __sub__(self, other: Affine | np.ndarray | float) -> Affine:
        return self._combine(other, -1.0)

    def __rsub__(self, other: np.ndarray | float) -> Affine:
        return (-self)._combine(other, 1.0)

    def __neg__(self) -> Affine:
        return self * -1.0

    def __mul__(self, scalar: float) -> Affine:
        s = float(scalar)
        return Affine([{k: s * v for k, v in r.items()} for r in self.rows], s * self.const)

    __rmul__ = __mul__

    def transform(self, M: np.ndarray) -> Affine:
        """``M @ self`` for a constant matrix M of shape (m, len(self))."""
        M = np.atleast_2d(np.asarray(M, dtype=float))
        if M.shape[1] != len(self):
            raise ValueError(f"matrix with {M.shape[1]} columns applied to {len(self)} expressions")
        rows = []
        for i in range(M.shape[0]):
            r: dict[int, float] = {}
            for j in range(M.shape[1]):
                c = M[i, j]
                if c == 0.0:
                    continue
                for k, v in self.rows[j].items():
                    r[k] = r.get(k, 0.0) + c * v
            rows.append(r)
        return Affine(rows, M @ self.const)

    def dot(self, a: Sequence[float] | np.ndarray) -> Affine:
        """The scalar expression ``a^T self``."""
        return self.transform(np.asarray(a, dtype=float).reshape(1, -1))

    def total(self) -> Affine:
        return self.dot(np.ones(len(self)))

    def value(self, x: np.ndarray) -> np.ndarray:
        """Evaluate at a point x of the program's variables."""
        out = self.const.copy()
        for i, r in enumerate(self.rows):
            for k, v in r.items():
                out[i] += v * x[k]
        return out


@dataclass
class MixedIntegerConicProgram:
    """The assembled program (see module docstring); every array is owned by it.

    Attributes:
        P: (n, n) upper-triangular CSC, q: (n,), c0: objective constant.
        A: (m, n) CSC, b: (m,), cones: [("zero"|"nonneg"|"soc", dim)] in row order.
        binaries: (nb,) indices of binary variables.
        binary_upper_rows, binary_lower_rows: (nb,) rows of ``x_i <= hi`` and ``-x_i <= -lo``.
        groups: lists of positions in ``binaries`` whose sum is 1 (``exact``) or <= 1.
        group_keys: per group, one order key per position (the branch and bound splits a group
            into the positions below / above a key, SOS1 branching); empty = the list order.
        names: (n,) variable names (for debugging and the SCIP peer).
        F, g, q_linear, c_linear: the same objective as a sum of squares,
            ||F x + g||^2 + q_linear^T x + c_linear (P = 2 F^T F), for solvers that want
            convexity spelled out (SCIP).
    """

    P: sp.csc_matrix
    q: np.ndarray
    c0: float
    A: sp.csc_matrix
    b: np.ndarray
    cones: list[tuple[str, int]]
    binaries: np.ndarray
    binary_upper_rows: np.ndarray
    binary_lower_rows: np.ndarray
    groups: list[tuple[list[int], bool]]
    names: list[str] = field(default_factory=list)
    F: sp.csr_matrix | None = None
    g: np.ndarray | None = None
    q_linear: np.ndarray | None = None
    c_linear: float = 0.0
    group_keys: list[list[float]] = field(default_factory=list)

    @property
    def num_variables(self) -> int:
        return int(self.q.shape[0])

    @property
    def num_rows(self) -> int:
        return int(self.b.shape[0])

    def objective(self, x: np.ndarray) -> float:
        """1/2 x^T P x + q^T x + c0 with P stored as its upper triangle."""
        Px = self.P @ x + self.P.T @ x - self.P.diagonal() * x
        return float(0.5 * x @ Px + self.q @ x + self.c0)

    def bounds_vector(self, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """Right-hand side b with the binaries restricted to [lower, upper]."""
        b = self.b.copy()
        b[self.binary_upper_rows] = upper
        b[self.binary_lower_rows] = -lower
        return b

    def max_violation(self, x: np.ndarray, b: np.ndarray | None = None) -> float:
        """Largest violation of the conic constraints at x (0 when feasible)."""
        s = (self.b if b is None else b) - self.A @ x
        worst = 0.0
        row = 0
        for kind, dim in self.cones:
            block = s[row : row + dim]
            if kind == "zero":
                worst = max(worst, float(np.max(np.abs(block))) if dim else 0.0)
            elif kind == "nonneg":
                worst = max(worst, float(np.max(-block, initial=0.0)))
            else:
                worst = max(worst, float(np.linalg.norm(block[1:]) - block[0]))
            row += dim
        return worst


class ConicProgramBuilder:
    """Collect variables, constraints and costs, then ``build()`` the program."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self._lower: list[float] = []
        self._upper: list[float] = []
        self._binary: list[int] = []
        self._eq: list[Affine] = []
        self._le: list[Affine] = []
        self._soc: list[Affine] = []
        self._quad: list[tuple[Affine, float]] = []
        self._lin: list[tuple[Affine, float]] = []
        self.groups: list[tuple[list[int], bool]] = []
        self.group_keys: list[list[float]] = []

    @property
    def num_variables(self) -> int:
        return len(self.names)

    def add_variables(
        self, name: str, size: int, lower: float = -np.inf, upper: float = np.inf, binary: bool = False
    ) -> Affine:
        start = len(self.names)
        for i in range(size):
            self.names.append(f"{name}[{i}]" if size > 1 else name)
            self._lower.append(0.0 if binary else lower)
            self._upper.append(1.0 if binary else upper)
            if binary:
                self._binary.append(start + i)
        return Affine.variables(range(start, start + size))

    def add_group(self, binaries: Affine, exact: bool, keys: Sequence[float] | None = None) -> None:
        """Declare that the binaries of ``binaries`` sum to 1 (exact) or at most 1.

        ``keys`` orders the binaries for branching (e.g. the surfaces along the walking direction);
        None = their order here.
        """
        indices = [next(iter(r)) for r in binaries.rows]
        position = {v: i for i, v in enumerate(self._binary)}
        self.groups.append(([position[i] for i in indices], exact))
        if keys is None:
            keys = range(len(indices))
        if len(keys) != len(indices):
            raise ValueError(f"group of {len(indices)} binaries given {len(keys)} keys")
        self.group_keys.append([float(k) for k in keys])
        total = binaries.total()
        if exact:
            self.add_equality(total - 1.0)
        else:
            self.add_inequality(total - 1.0)

    def add_equality(self, expr: Affine) -> None:
        """expr == 0."""
        self._eq.append(expr)

    def add_inequality(self, expr: Affine) -> None:
        """expr <= 0 (elementwise)."""
        self._le.append(expr)

    def add_second_order_cone(self, bound: Affine, vector: Affine) -> None:
        """||vector||_2 <= bound (bound a scalar expression)."""
        self._soc.append(Affine.stack([bound, vector]))

    def add_quadratic_epigraph(self, epigraph: Affine, vector: Affine) -> None:
        r"""||vector||^2 <= epigraph, as the cone ||(2 vector, epigraph - 1)|| <= epigraph + 1."""
        self.add_second_order_cone(epigraph + 1.0, Affine.stack([vector * 2.0, epigraph - 1.0]))

    def add_quadratic_cost(self, expr: Affine, weight: float) -> None:
        """weight * ||expr||^2."""
        if weight != 0.0:
            self._quad.append((expr, float(weight)))

    def add_linear_cost(self, expr: Affine, weight: float = 1.0) -> None:
        """weight * sum(expr)."""
        if weight != 0.0:
            self._lin.append((expr, float(weight)))

    def build(self) -> MixedIntegerConicProgram:
        n = len(self.names)
        row_i: list[int] = []
        col_i: list[int] = []
        val: list[float] = []
        b: list[float] = []
        cones: list[tuple[str, int]] = []

        def emit(expr: Affine, sign: float) -> None:
            # A x + s = b with s = sign * (M x + c):  A = -sign M, b = sign c.
            for r, c in zip(expr.rows, expr.const):
                row = len(b)
                for k, v in r.items():
                    if v != 0.0:
                        row_i.append(row)
                        col_i.append(k)
                        val.append(-sign * v)
                b.append(sign * c)

        n_eq = 0
        for e in self._eq:
            emit(e, -1.0)  # s = -(Mx + c) in {0}
            n_eq += len(e)
        if n_eq:
            cones.append(("zero", n_eq))
        n_in = 0
        for e in self._le:
            emit(e, -1.0)  # s = -(Mx + c) >= 0
            n_in += len(e)
        bound_rows_upper = np.full(n, -1, dtype=int)
        bound_rows_lower = np.full(n, -1, dtype=int)
        for i in range(n):
            if np.isfinite(self._upper[i]):
                bound_rows_upper[i] = len(b)
                emit(Affine([{i: 1.0}], np.array([-self._upper[i]])), -1.0)
                n_in += 1
            if np.isfinite(self._lower[i]):
                bound_rows_lower[i] = len(b)
                emit(Affine([{i: -1.0}], np.array([self._lower[i]])), -1.0)
                n_in += 1
        if n_in:
            cones.append(("nonneg", n_in))
        for e in self._soc:
            emit(e, 1.0)  # s = Mx + c in SOC
            cones.append(("soc", len(e)))
        m = len(b)
        A = sp.csc_matrix((val, (row_i, col_i)), shape=(m, n))
        A.sum_duplicates()

        # Quadratic costs: w ||Mx + c||^2 = x^T (w M^T M) x + 2 w c^T M x + w c^T c.
        q = np.zeros(n)
        c0 = 0.0
        p_rows: list[int] = []
        p_cols: list[int] = []
        p_vals: list[float] = []
        for expr, w in self._quad:
            for r, c in zip(expr.rows, expr.const):
                items = list(r.items())
                for k1, v1 in items:
                    q[k1] += 2.0 * w * c * v1
                    for k2, v2 in items:
                        p_rows.append(k1)
                        p_cols.append(k2)
                        p_vals.append(2.0 * w * v1 * v2)  # P = 2 w M^T M (objective is 1/2 x^T P x)
                c0 += w * c * c
        f_rows: list[int] = []
        f_cols: list[int] = []
        f_vals: list[float] = []
        g: list[float] = []
        for expr, w in self._quad:
            sw = float(np.sqrt(w))
            for r, c in zip(expr.rows, expr.const):
                for k, v in r.items():
                    f_rows.append(len(g))
                    f_cols.append(k)
                    f_vals.append(sw * v)
                g.append(sw * c)
        q_linear = np.zeros(n)
        c_linear = 0.0
        for expr, w in self._lin:
            for r, c in zip(expr.rows, expr.const):
                for k, v in r.items():
                    q[k] += w * v
                    q_linear[k] += w * v
                c0 += w * c
                c_linear += w * c
        P = sp.coo_matrix((p_vals, (p_rows, p_cols)), shape=(n, n)).tocsc()
        P = sp.triu(P, format="csc")
        P.sum_duplicates()
        binaries = np.array(self._binary, dtype=int)
        return MixedIntegerConicProgram(
            P=P,
            q=q,
            c0=c0,
            A=A,
            b=np.array(b, dtype=float),
            cones=cones,
            binaries=binaries,
            binary_upper_rows=bound_rows_upper[binaries] if binaries.size else np.zeros(0, dtype=int),
            binary_lower_rows=bound_rows_lower[binaries] if binaries.size else np.zeros(0, dtype=int),
            groups=[(list(g), e) for g, e in self.groups],
            group_keys=[list(k) for k in self.group_keys],
            names=list(self.names),
            F=sp.csr_matrix((f_vals, (f_rows, f_cols)), shape=(len(g), n)),
            g=np.array(g),
            q_linear=q_linear,
            c_linear=c_linear,
        )
