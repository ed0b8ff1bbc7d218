r"""Trust-region heuristic (thesis Sec. 3.2.0.2, Fig. 7b).

Q(p) = a_bar is replaced by Q(p) <= a_bar and the linear support constraint
Q(p_val) + grad Q(p_val) . (p - p_val) >= a_bar - sigma, with sigma shrinking as
sigma_i = sigma_0 c^i (Sec. 3.2.0.3). The first iteration has no support
constraint (the whole relaxed convex set). When a support constraint empties
the feasible set (the limitation noted in Sec. 3.5.0.2), sigma is enlarged
(x SIGMA_RETRY_FACTOR, at most SIGMA_RETRIES times) and the iteration
repeated; the enlargement is kept for the following iterations (the adaptive
sigma of Sec. 3.5.0.2), which then keep shrinking it by c.
"""

from __future__ import annotations

SIGMA_RETRY_FACTOR = 10.0
SIGMA_RETRIES = 3


def trust_region_sigma(iteration: int, sigma0: float, decay: float) -> float:
    """sigma of iteration ``iteration`` >= 1 (iteration 0 is unconstrained)."""
    return sigma0 * decay ** max(iteration - 1, 0)
