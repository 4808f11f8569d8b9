"""Second-order design sensitivities: derivatives of the exact characteristic sensitivities
(eq. 15) with respect to the hardpoint coordinates, two ways.

* :func:`exact_second_order` (the default of ``macpherson design``): direct differentiation of
  eq. 15 along the solution's own design derivative. The derivatives of the KKT matrix, of the
  right-hand sides and of the feature Jacobian are complex steps of the batched assembly whose
  kinematic inputs are moved analytically (as the travel-derivative sensitivities of
  :mod:`macpherson.sensitivity.direct` do): exact to rounding. The one non-analytic piece is
  the curvature of the closed-form characteristic formulas in the 18 features, a central
  difference of their exact complex-step gradients (relative error ~1e-10). It holds the
  tolerance sites fixed; :class:`macpherson.analysis.design_geometry.DesignGeometry` adds the
  turn of a tie rod's length direction when its end moves and the move of a rotation
  tolerance's axis where it sits at a moved point (the parameter joint would turn the moved
  point about the old axis: ``DesignGeometry.rotation_turns``).
* :func:`central_second_order`: the central difference of the *exact* first-order
  sensitivities, each side an exact eq.-15 solve of the suspension rebuilt with the hardpoint
  moved and re-solved from scratch, ``d a / d h_j ~= (a(h + eps e_j) - a(h - eps e_j)) /
  (2 eps)``: a well-conditioned approximation (no characteristic differenced twice). Its error
  is the truncation ``eps^2 a'''/6`` plus the roundoff of the first-order sensitivities divided
  by ``eps``: with lever arms ``L ~ 0.1-0.4 m`` the truncation is ``~(eps / L)^2 ~ 1e-7`` at
  ``eps = 0.05 mm`` and the roundoff ``~1e-11 L / eps ~ 1e-7``, so :data:`DEFAULT_STEP_MM`
  balances the two.

``tests/analysis/test_design.py`` checks the two against each other (to 1e-6 relative on the
strut's tie-rod points), the constraint gradients against central differences of the full
nonlinear computation, and the central one's independence of its step (0.02 to 0.2 mm).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["DEFAULT_STEP_MM", "central_second_order", "exact_second_order"]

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


def exact_second_order(
    sm,
    sd,
    q: np.ndarray,
    lam: np.ndarray,
    tol,
    ctx,
    names: tuple[str, ...],
    b_cols: np.ndarray,
    j_cols: np.ndarray,
) -> np.ndarray:
    """Design derivatives of the characteristic sensitivities at fixed tolerance-site
    definitions, by direct differentiation of eq. 15.

    ``a_b = grad c(x) . dx_b`` with ``dx_b = J_x[:, active] q_b + J_x[:, params] S_b`` and
    ``KKT [q_b; lam_b] = -rhs_b``. Along the solution's own design derivative
    ``u_j = (q_j, lam_j, e_j)``:

        KKT d[q_b; lam_b] = -(dKKT_j [q_b; lam_b] + d rhs_b,j)
        d dx_b = dJ_x,j[:, active] q_b + J_x[:, active] d q_b + dJ_x,j[:, params] S_b
        d a_b  = (H_c dx_j) . dx_b + grad c . d dx_b

    ``dKKT_j``, ``d rhs_b,j`` and ``dJ_x,j`` are the complex-step derivatives of the batched
    assembly and feature Jacobian with their kinematic inputs moved along ``u_j`` analytically
    (:func:`macpherson.sensitivity.direct.design_inputs`): exact to rounding. The feature-level
    curvature ``H_c dx_j`` of the closed-form characteristic formulas is the central difference
    of their exact complex-step gradients (:func:`~macpherson.characteristics.features.
    geometric_gradients`) with a step of 1e-6 m per unit of ``dx_j``: relative error
    ~1e-10 (truncation 1e-12, roundoff 1e-10), the only non-analytic step.

    Args:
        sm, sd: Model built with ``tol`` and a workspace.
        q, lam: (n, nq), (n, m) converged equilibria.
        tol: Tolerance spec with both the tolerance components ``b_cols`` and the design
            components ``j_cols``.
        ctx: The model's feature context.
        names: Characteristics (of :data:`~macpherson.characteristics.features.GEOMETRIC`).

    Returns:
        (len(j_cols), len(names), n, len(b_cols)): ``d a[name][:, b] / d design_j``, SI.
    """
    from macpherson.characteristics.features import (
        feature_jacobian_batch,
        features_batch,
        geometric_gradients,
    )
    from macpherson.sensitivity.direct import design_assembly, design_inputs, design_rhs
    from macpherson.solve.assembly import assemble
    from macpherson.solve.newton import kkt_matrix

    h = 1e-30
    kern = sm.kernel
    a = sm.active
    na = a.size
    n = q.shape[0]
    params = sm.parameters
    jw, rot, tr, _, aux, sol, fac = design_assembly(sm, sd, q, lam, tol)
    site = tol.site_matrix()
    jx = feature_jacobian_batch(kern, jw, rot, aux["point_jacobians"])
    dx = jx[..., a] @ sol[:, :na, :] + jx[..., params] @ site  # (n, 18, n_components)
    x = features_batch(kern, rot, tr)
    grads = geometric_gradients(x, ctx)
    b_cols = np.asarray(b_cols, int)
    sol_b, site_b, dx_b = sol[:, :, b_cols], site[:, b_cols], dx[:, :, b_cols]
    out = np.zeros((len(j_cols), len(names), n, b_cols.size))
    for jj, j in enumerate(j_cols):
        jwc, rotc, trc, lamc, rates = design_inputs(sm, tol, jw, rot, tr, lam, sol, int(j))
        asm = assemble(kern, jwc, rotc, trc, lamc, np.zeros(n), rates=rates)
        dkkt = kkt_matrix(sm, asm.tangent, asm.phi_q).imag / h
        drhs = design_rhs(sm, asm.tangent, asm.phi_q, asm.aux, tol)[..., b_cols].imag / h
        dsol = -fac.solve(dkkt @ sol_b + drhs)
        djx = feature_jacobian_batch(kern, jwc, rotc, asm.aux["point_jacobians"]).imag / h
        ddx = djx[..., a] @ sol_b[:, :na] + jx[..., a] @ dsol[:, :na] + djx[..., params] @ site_b
        v = dx[:, :, int(j)]
        t = 1e-6 / max(1.0, float(np.max(np.abs(v))))
        gp, gm = geometric_gradients(x + t * v, ctx), geometric_gradients(x - t * v, ctx)
        for r, name in enumerate(names):
            hv = (gp[name] - gm[name]) / (2.0 * t)
            out[jj, r] = np.einsum("nf,nfb->nb", hv, dx_b) + np.einsum(
                "nf,nfb->nb", grads[name], ddx
            )
    return out
