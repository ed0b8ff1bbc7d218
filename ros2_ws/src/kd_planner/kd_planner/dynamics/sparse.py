r"""Sparse assembly with a fixed pattern: build once, update values between iterations.

Problem (4) is assembled once per solve as blocks of COO triplets. Each block has
fixed (row, col) positions; its values may be replaced between sequential convex
iterations (linearization coefficients of (11), first-order time terms). The
scatter from COO order to CSC data is computed once (``np.unique`` over the
column-major keys) so an update is a single ``np.bincount``, and the CSC
pattern never changes, which is what Clarabel's data update requires.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp


@dataclass
class Affine:
    """K affine expressions M x + c of the n optimization variables (COO form).

    Attributes:
        rows, cols, vals: nonzeros of M (rows in [0, K)).
        const: (K,) offsets c.
    """

    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    const: np.ndarray

    @property
    def size(self) -> int:
        return int(self.const.shape[0])

    @staticmethod
    def zeros(size: int) -> Affine:
        e = np.zeros(0, dtype=np.int64)
        return Affine(e, e, np.zeros(0), np.zeros(size))

    @staticmethod
    def variables(indices: np.ndarray, coef: float | np.ndarray = 1.0) -> Affine:
        """Expressions coef_k * x[indices_k] (one per index)."""
        idx = np.asarray(indices, dtype=np.int64).ravel()
        vals = np.broadcast_to(np.asarray(coef, dtype=float), idx.shape).astype(float)
        return Affine(np.arange(idx.size, dtype=np.int64), idx, vals.copy(), np.zeros(idx.size))

    @staticmethod
    def constant(values: np.ndarray) -> Affine:
        v = np.asarray(values, dtype=float).ravel()
        e = np.zeros(0, dtype=np.int64)
        return Affine(e, e, np.zeros(0), v.copy())

    def __add__(self, other: Affine) -> Affine:
        assert self.size == other.size, (self.size, other.size)
        return Affine(
            np.concatenate([self.rows, other.rows]),
            np.concatenate([self.cols, other.cols]),
            np.concatenate([self.vals, other.vals]),
            self.const + other.const,
        )

    def __sub__(self, other: Affine) -> Affine:
        return self + other.scaled(-1.0)

    def scaled(self, factor: float | np.ndarray) -> Affine:
        """Row-wise scaling by a scalar or a (K,) array."""
        f = np.broadcast_to(np.asarray(factor, dtype=float), (self.size,))
        return Affine(self.rows, self.cols, self.vals * f[self.rows], self.const * f)

    def take(self, rows: np.ndarray) -> Affine:
        """Expressions ``rows`` (in that order)."""
        rows = np.asarray(rows, dtype=np.int64)
        new_index = np.full(self.size, -1, dtype=np.int64)
        new_index[rows] = np.arange(rows.size)
        if np.unique(rows).size != rows.size:
            # Repeated rows: expand through a selection matrix.
            sel = sp.csr_matrix(
                (np.ones(rows.size), (np.arange(rows.size), rows)), shape=(rows.size, self.size)
            )
            m = (sel @ self.matrix(int(self.cols.max(initial=-1)) + 1)).tocoo()
            return Affine(m.row.astype(np.int64), m.col.astype(np.int64), m.data, self.const[rows])
        keep = new_index[self.rows] >= 0
        return Affine(new_index[self.rows[keep]], self.cols[keep], self.vals[keep], self.const[rows])

    @staticmethod
    def stack(items: list[Affine]) -> Affine:
        offsets = np.cumsum([0] + [a.size for a in items])
        return Affine(
            np.concatenate([a.rows + o for a, o in zip(items, offsets)] + [np.zeros(0, dtype=np.int64)]),
            np.concatenate([a.cols for a in items] + [np.zeros(0, dtype=np.int64)]),
            np.concatenate([a.vals for a in items] + [np.zeros(0)]),
            np.concatenate([a.const for a in items] + [np.zeros(0)]),
        )

    def interleave(self, other: Affine) -> Affine:
        """Rows (self_0, other_0, self_1, other_1, ...) (two expressions of equal size)."""
        assert self.size == other.size
        return Affine(
            np.concatenate([2 * self.rows, 2 * other.rows + 1]),
            np.concatenate([self.cols, other.cols]),
            np.concatenate([self.vals, other.vals]),
            np.column_stack([self.const, other.const]).ravel(),
        )

    def matrix(self, n: int) -> sp.csr_matrix:
        return sp.csr_matrix((self.vals, (self.rows, self.cols)), shape=(self.size, n))

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        out = self.const.copy()
        np.add.at(out, self.rows, self.vals * x[self.cols])
        return out


@dataclass
class PatternAssembler:
    """Blocks of COO entries with fixed positions; values set per block, scattered to CSC once."""

    shape_rows: int = 0
    blocks_rows: list[np.ndarray] = field(default_factory=list)
    blocks_cols: list[np.ndarray] = field(default_factory=list)
    blocks_vals: list[np.ndarray] = field(default_factory=list)
    _offsets: np.ndarray | None = None
    _scatter: np.ndarray | None = None
    _indices: np.ndarray | None = None
    _indptr: np.ndarray | None = None
    _values: np.ndarray | None = None

    def add(self, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray) -> int:
        """Add a block; returns its id for ``set_values``."""
        self.blocks_rows.append(np.asarray(rows, dtype=np.int64))
        self.blocks_cols.append(np.asarray(cols, dtype=np.int64))
        self.blocks_vals.append(np.asarray(vals, dtype=float).copy())
        return len(self.blocks_rows) - 1

    def finalize(self, n_rows: int, n_cols: int) -> None:
        rows = np.concatenate(self.blocks_rows + [np.zeros(0, dtype=np.int64)])
        cols = np.concatenate(self.blocks_cols + [np.zeros(0, dtype=np.int64)])
        self._offsets = np.cumsum([0] + [r.size for r in self.blocks_rows])
        keys = cols * n_rows + rows
        unique, inverse = np.unique(keys, return_inverse=True)
        self._scatter = inverse
        self._indices = (unique % n_rows).astype(np.int64)
        counts = np.bincount(unique // n_rows, minlength=n_cols)
        self._indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.shape = (n_rows, n_cols)
        self._values = np.concatenate(self.blocks_vals + [np.zeros(0)])

    def set_values(self, block: int, vals: np.ndarray) -> None:
        assert self._offsets is not None and self._values is not None
        self._values[self._offsets[block] : self._offsets[block + 1]] = vals

    def data(self) -> np.ndarray:
        """CSC data array (duplicates summed) for the current block values."""
        assert self._scatter is not None and self._values is not None and self._indices is not None
        return np.bincount(self._scatter, weights=self._values, minlength=self._indices.size)

    def csc(self) -> sp.csc_matrix:
        assert self._indices is not None and self._indptr is not None
        return sp.csc_matrix((self.data(), self._indices, self._indptr), shape=self.shape)
