"""Exact design sensitivities of the axle's characteristics, by direct differentiation of
the coupled system (both corners and the anti-roll bar).

At an axle state (:class:`~macpherson.axle.solve.AxleState`) each corner ``i`` is an
equilibrium at its travel under its bar torque ``tau_i`` (``tau_L = tau``, ``tau_R =
-tau``): its design derivatives at fixed travel and torque are eq. 15 of the corner
(:func:`~macpherson.sensitivity.direct.design_assembly`, with the torque as the drop link's
input), ``dx_i/dp_i`` for the features and ``dphi_i/dp_i`` for the bar arm angle. The bar
closes the loop with ``g(tau, p_L, p_R) = tau - k_t (phi_L - phi_R) = 0``; differentiated,

    dtau/dp = -(dg/dtau)^-1 dg/dp = k_t (dphi_L/dp - dphi_R/dp) / (1 - k_t (e_L + e_R))

(``e_i = dphi_i/dtau_i``, from the corners' factorized KKT matrices as
:mod:`macpherson.axle.solve` has them), and the features of both sides follow:
``dx_L/dp = dx_L/dp|tau + (dx_L/dtau_L) dtau/dp``, ``dx_R/dp = dx_R/dp|tau - (dx_R/dtau_R)
dtau/dp``. Without a bar ``dtau/dp = 0``: each side's characteristics depend on its own
variables only; in kinematic mode the bar's torque does not move the corners
(``dx_i/dtau_i = 0``), so the same holds with a bar.

The gradients are over the axle's component vector (:class:`~macpherson.axle.tolerances.
AxleToleranceSpec`: the left corner's components, then the right's), SI per SI. The
characteristics: ``left.<name>`` and ``right.<name>`` for each side's toe, camber, caster
(and the other configuration characteristics with a gradient), ``total_toe = toe_L +
toe_R``, ``cross_camber`` and ``cross_caster`` (left minus right,
:mod:`macpherson.conventions`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from macpherson import conventions as cv
from macpherson.axle.description import AxleSpec
from macpherson.axle.events import event_states
from macpherson.axle.model import AxleModel, build_axle
from macpherson.axle.solve import AxleSolver, AxleState, CornerState
from macpherson.axle.tolerances import SIDES, AxleToleranceSpec
from macpherson.characteristics.features import (
    feature_context,
    features,
    geometric_gradients,
    geometric_values,
)
from macpherson.description.tolerances import ToleranceSpec
from macpherson.exceptions import ModelError
from macpherson.model.model import SuspensionModel
from macpherson.sensitivity.direct import (
    check_sites,
    design_assembly,
    feature_derivatives,
)
from macpherson.solve.equilibrium import evaluate
from reliability.results import freeze_fields

__all__ = [
    "AXLE_CHARACTERISTICS",
    "SIDE_CHARACTERISTICS",
    "AxleSensitivity",
    "CornerDesign",
    "CoupledDesign",
    "axle_gradients",
    "axle_sensitivity_sweep",
    "build_axle_sensitivity_model",
    "corner_design",
    "coupled_design",
]

#: The axle characteristics differentiated over parallel travel (SI: rad).
AXLE_CHARACTERISTICS = ("total_toe", "cross_camber", "cross_caster")
#: The per-side characteristics reported with them (``left.<name>``, ``right.<name>``).
SIDE_CHARACTERISTICS = ("toe", "camber", "caster")


def build_axle_sensitivity_model(
    spec: AxleSpec, atol: AxleToleranceSpec, *, mode: str = "compliant", bar: bool = True
) -> AxleModel:
    """The axle with each side's tolerance variables as parameter joints of its corner
    (options as :func:`~macpherson.axle.model.build_axle`)."""
    return build_axle(
        spec,
        mode=mode,
        bar=bar,
        parameter_sites=(atol.left.parameter_sites, atol.right.parameter_sites),
    )


@dataclass(frozen=True)
class CornerDesign:
    """One corner's design derivatives at fixed travel and bar torque (its own components).

    Attributes:
        x: Features (18,) at the solution; dx: their derivatives (18, n_components).
        dphi: The bar arm angle's (n_components,) [rad per SI] (zero without a bar).
        sol: The solution's (free coordinates, multipliers) (n_active + m, n_components).
        grad: d phi / d q over the whole tangent space (nv,) (zero without a bar).
        kinematics: ``(jw, rot, tr, factors)``: the assembly's kinematic inputs (a batch of
            one) and the LU factors of its KKT matrix.
    """

    x: np.ndarray
    dx: np.ndarray
    dphi: np.ndarray
    sol: np.ndarray
    grad: np.ndarray
    kinematics: tuple = field(repr=False)

    @property
    def dload(self) -> np.ndarray:
        """The wheel load's derivatives (n_components,) [N per SI]."""
        return -self.sol[-1]


def corner_design(
    sm: SuspensionModel, cs: CornerState, tol: ToleranceSpec, *, rates=None
) -> CornerDesign:
    """Eq. 15 of one corner of the axle at its state ``cs`` (bar torque ``cs.tau`` as the
    drop link's input): features and arm angle and their design derivatives (``rates``:
    the bushing rates of a perturbed design, as the state was solved with).

    Raises:
        ModelError: the corner was not built with ``tol``'s parameter sites.
    """
    check_sites(sm, tol)
    sd = sm.create_data()
    has_bar = "arb_link" in sm.elements
    ov = {"arb_link": np.array([cs.tau])} if has_bar else None
    eq = cs.eq
    jw, rot, tr, _, aux, sol, fac = design_assembly(
        sm, sd, eq.q[None], eq.lam[None], tol, rates=rates, overrides=ov, travel=[eq.travel]
    )
    dx = feature_derivatives(sm, jw, rot, aux, sol, tol)[0]
    x = features(sm, sd, eq.q)
    dphi = np.zeros(len(tol.components))
    grad = np.zeros(sm.nv)
    if has_bar:
        r = [  # the residual does not depend on the imposed height
            evaluate(
                sm, sd, eq.q, eq.lam, 0.0, tangent=False, overrides={"arb_link": np.array([t])}
            ).residual
            for t in (0.0, 1.0)
        ]
        grad = r[1] - r[0]  # d phi / d q over the whole tangent space (linear in tau)
        na = sm.n_active
        dphi = grad[sm.active] @ sol[0, :na] + grad[sm.parameters] @ tol.site_matrix()
    return CornerDesign(x, dx, dphi, sol[0], grad, (jw, rot, tr, fac))


@dataclass(frozen=True)
class CoupledDesign:
    """Both corners' design derivatives at an axle state, coupled through the bar, over the
    axle's component vector (n columns: the left corner's components, then the right's).

    Attributes:
        corners: The corners' own :class:`CornerDesign`.
        dtau: The bar torque's derivatives (n,) [N m per SI].
        dx: Each side's feature derivatives, ``(left, right)``, (18, n) each.
        dload: Each side's wheel-load derivatives, ``(left, right)``, (n,) each [N per SI].
    """

    corners: tuple[CornerDesign, CornerDesign]
    dtau: np.ndarray
    dx: tuple[np.ndarray, np.ndarray]
    dload: tuple[np.ndarray, np.ndarray]


def coupled_design(
    am: AxleModel, st: AxleState, atol: AxleToleranceSpec, *, rates=(None, None)
) -> CoupledDesign:
    """The corners' eq. 15 at an axle state and the bar's closure differentiated (the
    module docstring): the coupled derivatives at fixed wheel travels (``rates``: each
    corner's bushing rates of a perturbed design, or None)."""
    tols = (atol.left, atol.right)
    designs = tuple(
        corner_design(sm, cs, t, rates=r)
        for sm, cs, t, r in zip(am.corners, st.corners, tols, rates, strict=True)
    )
    nl, n = atol.n_left, len(atol.components)
    k = am.bar_rate
    dtau = np.zeros(n)
    if am.has_bar:
        den = 1.0 - k * (st.left.e + st.right.e)
        dtau[:nl] = k * designs[0].dphi / den
        dtau[nl:] = -k * designs[1].dphi / den
    dxs, dloads = [], []
    for i, (cs, d) in enumerate(zip(st.corners, designs, strict=True)):
        cols = slice(0, nl) if i == 0 else slice(nl, n)
        sgn = 1.0 if i == 0 else -1.0
        dx = np.zeros((18, n))
        dx[:, cols] = d.dx
        dx += sgn * cs.dx_tau[:, None] * dtau[None, :]
        dl = sgn * cs.b * dtau
        dl[cols] += d.dload
        dxs.append(dx)
        dloads.append(dl)
    return CoupledDesign(designs, dtau, (dxs[0], dxs[1]), (dloads[0], dloads[1]))


def axle_gradients(
    am: AxleModel, st: AxleState, atol: AxleToleranceSpec, design: CoupledDesign | None = None
) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Values [SI] and exact gradients (n_axle_components,) of the side and axle
    characteristics at an axle state (see the module docstring), and of each side's
    ``wheel_load`` [N] and the ``bar_torque`` [N m].

    Args:
        am: Axle built by :func:`build_axle_sensitivity_model` with ``atol``.
        st: Its state.
        atol: The axle tolerances.
        design: :func:`coupled_design` at ``st`` (computed if not given).
    """
    cd = coupled_design(am, st, atol) if design is None else design
    values: dict[str, float] = {}
    grads: dict[str, np.ndarray] = {}
    for i, (side, sm, cs) in enumerate(zip(SIDES, am.corners, st.corners, strict=True)):
        x = cd.corners[i].x
        ctx = feature_context(sm, sm.create_data())
        g = geometric_gradients(x, ctx)
        v = geometric_values(x, ctx)
        for name in g:
            values[f"{side}.{name}"] = float(v[name])
            grads[f"{side}.{name}"] = g[name] @ cd.dx[i]
        values[f"{side}.wheel_load"] = cs.load
        grads[f"{side}.wheel_load"] = cd.dload[i]
    for name, fun, a in (
        ("total_toe", cv.total_toe, "toe"),
        ("cross_camber", cv.cross, "camber"),
        ("cross_caster", cv.cross, "caster"),
    ):
        la, rb = f"left.{a}", f"right.{a}"
        if la in values and rb in values:
            values[name] = float(fun(values[la], values[rb]))
            grads[name] = fun(grads[la], grads[rb])
    values["bar_torque"] = st.tau
    grads["bar_torque"] = cd.dtau
    return values, grads


@dataclass(frozen=True)
class AxleSensitivity:
    """The axle characteristics and their exact gradients over an event.

    Attributes:
        event: ``parallel`` (or another travel event of :mod:`macpherson.axle.events`), or
            ``roll`` (:mod:`macpherson.axle.roll_sensitivity`).
        mode: ``compliant`` or ``kinematic``.
        travel: The abscissa (n,): wheel travel [m], or roll angle [rad] for ``roll``.
        tolerances: The axle tolerances (component order of the gradients).
        values: Characteristic -> (n,) [SI].
        gradient: Characteristic -> (n, n_components), SI per SI.
    """

    event: str
    mode: str
    travel: np.ndarray
    tolerances: AxleToleranceSpec
    values: dict = field(repr=False)
    gradient: dict = field(repr=False)

    def __post_init__(self) -> None:
        freeze_fields(self)


def axle_sensitivity_sweep(
    am: AxleModel,
    atol: AxleToleranceSpec,
    travel: np.ndarray,
    *,
    event: str = "parallel",
    side: str = "left",
    options=None,
) -> AxleSensitivity:
    """Solve the axle over a travel event and differentiate every position.

    Args:
        am: Axle built by :func:`build_axle_sensitivity_model` with ``atol``.
        atol: The axle tolerances.
        travel: Wheel travel [m] (``parallel``: both wheels; ``opposite``: left ``+s``,
            right ``-s``; ``single``: the ``side`` wheel).
        options: Newton's rules for the corners.

    Raises:
        ModelError: an event that is not a travel event, no finite positions.
    """
    if event not in ("parallel", "opposite", "single"):
        raise ModelError(
            f"event '{event}': the axle sensitivities run over parallel, opposite or single travel"
        )
    travel = np.asarray(travel, float)
    if travel.ndim != 1 or travel.size == 0 or not np.all(np.isfinite(travel)):
        raise ModelError(f"the travel must be finite numbers, got {travel!r}")
    solver = AxleSolver(am, options=options)
    _, _, states = event_states(solver, event, travel, side=side)
    rows = [axle_gradients(am, st, atol) for st in states]
    names = list(rows[0][1])
    values = {nm: np.array([r[0][nm] for r in rows]) for nm in names}
    grads = {nm: np.array([r[1][nm] for r in rows]) for nm in names}
    return AxleSensitivity(event, am.mode, travel, atol, values, grads)
