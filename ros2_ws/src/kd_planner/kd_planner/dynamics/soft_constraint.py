r"""Soft-constraint heuristic (thesis Sec. 3.2.0.2, Fig. 7c).

Q(p) = a_bar is replaced by Q(p) <= a_bar and the cost
eta || Q(p_val) + grad Q(p_val) . (p - p_val) - a_bar ||^2, which rewards
a_bar close to the supporting hyperplane built at the previous iterate. eta is
constant within a phase and chosen per phase in [1e4, 1e6] (Sec. 3.2.0.3),
above the task costs (whose weights are O(1e-2 .. 1e3) in normalized units).
The first iteration uses eta = 0 (the whole relaxed convex set).
"""

from __future__ import annotations


def soft_constraint_eta(iteration: int, phase: int, eta_phase1: float, eta_phase2: float) -> float:
    """eta of ``iteration`` in ``phase`` (1 or 2); 0 for the initial relaxation."""
    if iteration == 0:
        return 0.0
    return eta_phase1 if phase == 1 else eta_phase2
