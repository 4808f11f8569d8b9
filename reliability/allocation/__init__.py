"""Reliability-based tolerance allocation with mean-value first-order (MVFO) reliability.

``n_v`` design variables have tolerances ``T_v`` (the decision variables, in the caller's units).
Variable ``v`` stands for one or more independent normal *components* ``c`` (e.g. the x, y, z
components of a clearance), all with the standard deviation

.. math::

    \\sigma_c = T_{v(c)} f_{v(c)} / k_{v(c)},

where ``f_v`` converts the caller's unit to the unit of the gradients and ``k_v`` is the sigma
rule (``T = 3 sigma`` by default; one for all variables, or one per variable). ``n_r``
responses are each evaluated at ``n_p`` positions, with first-order gradients ``a[r, p, c]``
at the mean design, mean values ``mu[r, p]`` and two-sided limits
``lower[r, p] < Y < upper[r, p]``. The MVFO reliability of response ``r`` at position ``p`` is

.. math::

    \\sigma_Y^2 = \\sum_c (a_{rpc} \\sigma_c)^2 = \\sum_v s_{rpv} T_v^2, \\quad
    s_{rpv} = \\sum_{c \\in v} (a_{rpc} f_v / k_v)^2,

    R_{rp} = \\Phi(\\beta_u) + \\Phi(\\beta_l) - 1, \\quad
    \\beta_u = (\\text{upper} - \\mu) / \\sigma_Y, \\quad
    \\beta_l = (\\mu - \\text{lower}) / \\sigma_Y,

with the exact gradient (chain rule through ``sigma_Y``)

.. math::

    \\frac{\\partial R_{rp}}{\\partial T_v}
    = -\\frac{\\beta_u \\varphi(\\beta_u) + \\beta_l \\varphi(\\beta_l)}{\\sigma_Y}
      \\frac{\\partial \\sigma_Y}{\\partial T_v}
    = -\\frac{\\beta_u \\varphi(\\beta_u) + \\beta_l \\varphi(\\beta_l)}{\\sigma_Y^2}
      s_{rpv} T_v \\le 0.

The mean lies strictly inside its band, so ``R`` decreases strictly with ``sigma_Y`` and
``R_rp >= target`` is *equivalent* to ``sigma_Y <= sigma*_rp`` with ``R(sigma*_rp) = target``
(``sigma* = b / Phi^-1((1 + target)/2)`` for a symmetric band ``+-b``). The cost is
``Cost(T) = sum_v w_v / T_v`` (production cost inversely proportional to the tolerance, eq. 34
of the RBDO suspension paper).

The target reliability is always the caller's (a required keyword ``target``): no application
default lives here.

Two formulations (one module each; :mod:`.problem`, :mod:`.results`, :mod:`.softmin`,
:mod:`.solver` and :mod:`.checks` hold what they share):

* :func:`allocate_min_cost`, the standard one: minimize ``Cost(T)`` subject to
  ``R_rp(T) >= target`` for every response and position (one smooth constraint each, exact) and
  the bounds. In ``x = log(T / T0)`` the cost is a sum of exponentials and the variance form of
  the constraints, ``log(sigma*^2) - log(sum_v s_v T_v^2) >= 0``, is concave: the problem is
  convex (a geometric program) and its KKT point is the global optimum.
* :func:`allocate_target_matching`, target matching under a cost cap (eq. 32-34 of the RBDO
  suspension paper): minimize the target-deviation index
  ``I(T) = sum_r ((Rmin_r(T) - target) / target)^2`` (:func:`target_deviation_index`) with
  ``Rmin_r = min_p R_rp`` subject to
  ``Cost(T) <= cap`` and the bounds. The non-smooth ``min`` is replaced by the
  Kreisselmeier-Steinhauser soft-min (:func:`ks_min`),
  ``min_p R_p - log(n_p)/rho <= KS_rho(R) <= min_p R_p``, with ``rho`` chosen so that the gap
  bound is ``ks_gap * target`` (``1e-6`` relative by default), solved by continuation in
  ``rho``; ``I`` is reported with the true ``min``. Where ``R`` rounds to 1 the objective is
  flat; a warm start in ``-log(1 - R)`` (same zero set) leaves such plateaus.
"""

from .min_cost import allocate_min_cost
from .problem import AllocationProblem
from .results import AllocationCheck, AllocationRecord, AllocationResult, verify_allocation
from .softmin import ks_min
from .target_matching import allocate_target_matching, target_deviation_index

__all__ = [
    "AllocationCheck",
    "AllocationProblem",
    "AllocationRecord",
    "AllocationResult",
    "allocate_min_cost",
    "allocate_target_matching",
    "ks_min",
    "target_deviation_index",
    "verify_allocation",
]
