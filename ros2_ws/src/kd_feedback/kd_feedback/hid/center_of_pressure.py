r"""Center of pressure inside the sole rectangle of flat contacts, a hard inequality (rank 1).

With the contact frame R = [x y n] (world), force f and torque τ about the frame
origin (world axes), the local wrench is f_l = Rᵀ f, τ_l = Rᵀ τ and the CoP in the
sole frame is p = (−τ_{l,y} / f_{l,z}, τ_{l,x} / f_{l,z}). Inside the rectangle
|p_x| <= X, |p_y| <= Y (``Contact.half_size``) reads, linear in the wrench,

    |yᵀ τ| <= X nᵀ f,   |xᵀ τ| <= Y nᵀ f,

(thesis Table 1 "center of pressure constraint", the CoP box of problem (4)), plus
a torsional friction bound |nᵀ τ| <= μ_z nᵀ f with μ_z = μ min(X, Y) (conservative:
the yaw torque a rectangle of that half-size can transmit by friction).
"""

from __future__ import annotations

import numpy as np

from kd_feedback.hid.base import ContactRows
from kd_feedback.hid.layout import VariableLayout

# proxsuite treats bounds beyond 1e20 as absent.
_INF = 1e20

_ROWS_PER_CONTACT = 6


class CenterOfPressure(ContactRows):
    """Six rows per flat stance contact (four CoP edges, two torsion bounds)."""

    name = "center_of_pressure"
    lower_default = -_INF

    def num_inequalities(self, layout: VariableLayout) -> int:
        return _ROWS_PER_CONTACT * sum(1 for k in layout.kinds if k == "flat")

    def _fill_rows(self, layout: VariableLayout, C: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        r = 0
        for name, kind in zip(layout.stance, layout.kinds):
            if kind != "flat":
                continue
            contact = self.contacts[name]
            R = contact.rotation
            x_axis, y_axis, normal = R[:, 0], R[:, 1], R[:, 2]
            X, Y = contact.half_size
            torsion = contact.friction * min(X, Y)
            cols = layout.force_slices[name]
            f_cols = slice(cols.start, cols.start + 3)
            t_cols = slice(cols.start + 3, cols.start + 6)
            for sign in (1.0, -1.0):
                C[r, t_cols] = sign * y_axis
                C[r, f_cols] = -X * normal
                C[r + 1, t_cols] = sign * x_axis
                C[r + 1, f_cols] = -Y * normal
                C[r + 2, t_cols] = sign * normal
                C[r + 2, f_cols] = -torsion * normal
                r += 3
