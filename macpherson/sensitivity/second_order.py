"""Second-order design sensitivities: derivatives of the exact characteristic sensitivities
(eq. 15) with respect to the hardpoint coordinates.

What this module computes is **not exact**: it is the central difference of the *exact*
first-order sensitivities (each side an exact eq.-15 solve of the suspension rebuilt with the
hardpoint moved and re-solved from scratch),

    d a(h) / d h_j  ~=  (a(h + eps e_j) - a(h - eps e_j)) / (2 eps),

a well-conditioned approximation: no characteristic is differenced twice, only its exact
gradient once. Its error is the truncation ``eps^2 a''' / 6`` plus the roundoff of the
first-order sensitivities divided by ``eps``. With the hardpoints' lever arms ``L ~ 0.1-0.4 m``
the truncation is ``~ (eps / L)^2 ~ 1e-7`` relative at ``eps = 0.05 mm``; the first-order
sensitivities are exact to the Newton tolerance and rounding (``~1e-11`` relative), so the
roundoff part is ``~1e-11 L / eps ~ 1e-7``: :data:`DEFAULT_STEP_MM` balances the two. The
step is checked in ``tests/analysis/test_design.py`` (the reliability-constraint gradient
against central differences of the full nonlinear computation, and the independence of the
result from the step between 0.02 and 0.2 mm).

An exact second-order derivation (the design derivative of the eq.-15 right-hand sides and of
the KKT matrix along the solution's own design derivative, as
:func:`macpherson.sensitivity.direct.travel_derivative_sensitivities` does for the travel
derivative) is not implemented: where it matters the step study above bounds the error.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["DEFAULT_STEP_MM", "central_second_order"]

#: Central-difference step [mm] on the hardpoint coordinates (module docstring).
DEFAULT_STEP_MM = 0.05


def central_second_order(
    first_order: Callable[[np.ndarray], dict[str, np.ndarray]],
    x: np.ndarray,
    directions: np.ndarray,
    *,
    step: float = DEFAULT_STEP_MM,
) -> dict[str, np.ndarray]:
    """Derivatives of exact first-order sensitivities along design directions.

    Args:
        first_order: ``x -> {name: array}``, the exact first-order sensitivities of the design
            ``x`` (e.g. characteristic gradients with respect to the tolerance components).
        x: Design point (n,) in the unit of ``step``.
        directions: (n, k) directions ``d_j`` (columns); the result is the derivative along
            each, per unit of ``x``.
        step: Central-difference step.

    Returns:
        ``{name: (k, *shape)}``: ``d first_order(x)[name] / d x . d_j`` for each direction.
    """
    x = np.asarray(x, float)
    d = np.asarray(directions, float)
    out: dict[str, list[np.ndarray]] = {}
    for j in range(d.shape[1]):
        plus = first_order(x + step * d[:, j])
        minus = first_order(x - step * d[:, j])
        for name, value in plus.items():
            out.setdefault(name, []).append((value - minus[name]) / (2.0 * step))
    return {name: np.stack(v) for name, v in out.items()}
