r"""Trust-region heuristic (thesis Sec. 3.2.0.2, Fig. 7b).

Q(p) = a_bar is replaced by Q(p) <= a_bar and the linear support constraint
Q(p_val) + grad Q(p_val) . (p - p_val) >= a_bar - sigma, with sigma shrinking as
sigma_i = sigma_0 c^i (Sec. 3.2.0.3). The first iteration has no support
constraint (the whole relaxed convex set). When a support constraint empties
the feasible set (the limitation noted in Sec. 3.5.0.2), sigma is enlarged
and the iteration repeated.
"""

from __future__ import annotations

SIGMA_RETRY_FACTOR = 10.0
SIGMA_RETRIES = 3


def trust_region_sigma(iteration: int, sigma0: float, decay: float) -> float:
    """sigma of iteration ``iteration`` >= 1 (iteration 0 is unconstrained)."""
    return sigma0 * decay ** max(iteration - 1, 0)
