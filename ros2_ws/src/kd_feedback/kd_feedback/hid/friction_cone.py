r"""Linearized Coulomb friction cones of the stance contacts, a hard inequality (rank 1).

For a contact with frame R = [t_1 t_2 n] (world) and force f (world), the cone
||f_t|| <= μ f_n is replaced by its inscribed pyramid with m facets (thesis
Table 1 "friction constraint"; the dynamics planner uses the same linearization):

    (cos θ_k t_1 + sin θ_k t_2)ᵀ f − μ cos(π/m) nᵀ f <= 0,  θ_k = 2πk/m, k = 0..m−1,
    f_min <= nᵀ f <= f_max.

cos(π/m) makes the pyramid inscribed, so every feasible force is inside the true
cone. m = 4 gives the usual square pyramid (rotated by 0); m is configurable.
"""

from __future__ import annotations

import numpy as np

from kd_core.errors import KdError
from kd_feedback.hid.base import ContactRows
from kd_feedback.hid.layout import VariableLayout

# proxsuite treats bounds beyond 1e20 as absent.
_INF = 1e20


class FrictionCone(ContactRows):
    """m facet rows plus one normal-force row per stance contact."""

    name = "friction_cone"

    def __init__(self, facets: int = 4) -> None:
        if facets < 3:
            raise KdError(f"friction cone: facets={facets} must be >= 3")
        super().__init__()
        self.facets = facets
        angles = 2.0 * np.pi * np.arange(facets) / facets
        self._directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (m, 2)
        self._inner = np.cos(np.pi / facets)

    def num_inequalities(self, layout: VariableLayout) -> int:
        return (self.facets + 1) * len(layout.stance)

    def _fill_rows(self, layout: VariableLayout, C: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        m = self.facets
        for i, name in enumerate(layout.stance):
            contact = self.contacts[name]
            R = contact.rotation
            cols = layout.force_slices[name]
            f_cols = slice(cols.start, cols.start + 3)
            block = slice(i * (m + 1), (i + 1) * (m + 1))
            tangents = self._directions @ R[:, :2].T  # (m, 3)
            C[block.start : block.start + m, f_cols] = tangents - (contact.friction * self._inner) * R[:, 2]
            lo[block.start : block.start + m] = -_INF
            hi[block.start : block.start + m] = 0.0
            C[block.stop - 1, f_cols] = R[:, 2]
            lo[block.stop - 1] = contact.min_normal_force
            hi[block.stop - 1] = contact.max_normal_force
