r"""Bilinear terms as differences of convex quadratics (thesis Sec. 3.2.0.1-3.2.0.2).

Every bilinear term of problem (4) is a scalar product w = a . b of two
d-vectors of affine expressions (d = 2 for a component of a cross product
l x f, d = 1 for a product with a timestep). Eq. (6)-(10):

    a . b = 1/4 ||a + b||^2 - 1/4 ||a - b||^2.

The change of variables (11a) isolates the two convex quadratics,

    a_bar = ||a + b||^2,   b_bar = ||a - b||^2,   w = (a_bar - b_bar) / 4   (11b),

and each equality a_bar = Q(p) (p = a + b or a - b, Q = ||.||^2) is relaxed to
its convex side Q(p) <= a_bar, a rotated second-order cone written as the SOC
|| (2 p, a_bar - 1) || <= a_bar + 1. The heuristics pull a_bar back to the
boundary through the supporting hyperplane at the previous iterate p_val,

    lin(p) = Q(p_val) + grad Q(p_val) . (p - p_val) = 2 p_val . p - ||p_val||^2,

trust region: a_bar - lin(p) <= sigma (the linear support constraint of Fig. 7b);
soft constraint: an auxiliary variable eps = lin(p) - a_bar (<= 0 by convexity)
with the cost eta * eps^2 (the underestimator cost of Fig. 7c).
Both bound the relaxation gap a_bar - Q(p) <= |eps| and the step
||p - p_val||^2 <= |eps|.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_planner.dynamics.sparse import Affine


@dataclass
class BilinearTerms:
    """m products w_j = a_j . b_j of d-vectors, with their auxiliary variables.

    Attributes:
        a, b: factor expressions, (m d) rows, term j owns rows j d .. j d + d - 1.
        d: factor dimension.
        a_bar, b_bar: (m,) indices of the auxiliary variables of (11); eps_a, eps_b: (m,) indices
            of the soft-constraint slacks (empty for the trust region, which needs none).
    """

    a: Affine
    b: Affine
    d: int
    a_bar: np.ndarray
    b_bar: np.ndarray
    eps_a: np.ndarray
    eps_b: np.ndarray

    def __post_init__(self) -> None:
        self.plus = self.a + self.b  # p of a_bar
        self.minus = self.a - self.b  # p of b_bar

    @property
    def m(self) -> int:
        return int(self.a_bar.size)

    def cones(self) -> Affine:
        """2 m second-order cones of dimension d + 2: (a_bar + 1, 2 p, a_bar - 1), s = expr in SOC."""
        blocks = []
        for aux, p in ((self.a_bar, self.plus), (self.b_bar, self.minus)):
            size = self.d + 2
            # head and tail rows of every cone, then the 2 p rows in between
            head = Affine.variables(aux) + Affine.constant(np.ones(self.m))
            tail = Affine.variables(aux) + Affine.constant(-np.ones(self.m))
            body = p.scaled(2.0)
            rows = np.concatenate(
                [
                    head.rows * size,
                    tail.rows * size + size - 1,
                    (body.rows // self.d) * size + 1 + body.rows % self.d,
                ]
            )
            const = np.zeros(self.m * size)
            const[0::size] = head.const
            const[size - 1 :: size] = tail.const
            for k in range(self.d):
                const[1 + k :: size] = body.const[k :: self.d]
            blocks.append(
                Affine(rows, np.concatenate([head.cols, tail.cols, body.cols]),
                       np.concatenate([head.vals, tail.vals, body.vals]), const)
            )  # fmt: skip
        return Affine.stack(blocks)

    def support(self, x_val: np.ndarray) -> Affine:
        r"""2 m rows aux - lin(p) around x_val (>= 0 by convexity; same pattern for every x_val).

        Rows 0..m-1 for a_bar (p = a + b), rows m..2m-1 for b_bar (p = a - b).
        """
        out = []
        for aux, p in ((self.a_bar, self.plus), (self.b_bar, self.minus)):
            p_val = p.evaluate(x_val)  # (m d,)
            grad = Affine(p.rows // self.d, p.cols, -2.0 * p_val[p.rows] * p.vals, np.zeros(self.m))
            const = -(2.0 * p_val * p.const - p_val**2).reshape(self.m, self.d).sum(axis=1)
            out.append(Affine.variables(aux) + grad + Affine.constant(const))
        return Affine.stack(out)

    def linearization(self, x_val: np.ndarray) -> Affine:
        r"""2 m rows eps + aux - lin(p) = 0 around x_val (soft constraint: eps = lin - aux)."""
        return Affine.variables(np.concatenate([self.eps_a, self.eps_b])) + self.support(x_val)

    def product(self) -> Affine:
        """(m,) w = (a_bar - b_bar) / 4 (11b)."""
        return Affine.variables(self.a_bar, 0.25) - Affine.variables(self.b_bar, 0.25)

    def first_order_product(self, x_val: np.ndarray) -> Affine:
        """(m,) first-order model a_val . b + b_val . a - a_val . b_val (phase 2 time terms)."""
        a_val = self.a.evaluate(x_val)
        b_val = self.b.evaluate(x_val)
        ta = Affine(self.a.rows // self.d, self.a.cols, self.a.vals * b_val[self.a.rows], np.zeros(self.m))
        tb = Affine(self.b.rows // self.d, self.b.cols, self.b.vals * a_val[self.b.rows], np.zeros(self.m))
        const = (
            (b_val * self.a.const + a_val * self.b.const - a_val * b_val).reshape(self.m, self.d).sum(axis=1)
        )
        return ta + tb + Affine.constant(const)

    def exact_product(self, x: np.ndarray) -> np.ndarray:
        """(m,) a . b at x."""
        return (self.a.evaluate(x) * self.b.evaluate(x)).reshape(self.m, self.d).sum(axis=1)

    def complete(self, x: np.ndarray) -> None:
        """Set a_bar, b_bar to their exact values (11a) and eps to 0 at x (in place)."""
        x[self.a_bar] = (self.plus.evaluate(x) ** 2).reshape(self.m, self.d).sum(axis=1)
        x[self.b_bar] = (self.minus.evaluate(x) ** 2).reshape(self.m, self.d).sum(axis=1)
        if self.eps_a.size:
            x[self.eps_a] = 0.0
            x[self.eps_b] = 0.0
