"""The K&C rig's common ground: the reference equilibrium every event starts from (body
fixed, wheel-centre height held) and the nominal design assembly of the event sensitivities."""

from __future__ import annotations

from macpherson.model.model import SuspensionData, SuspensionModel
from macpherson.sensitivity.direct import check_sites, design_assembly
from macpherson.solve.equilibrium import Equilibrium, solve_equilibrium, wheel_centre_height

__all__ = ["design_batch", "reference_equilibrium"]


def reference_equilibrium(
    sm: SuspensionModel, sd: SuspensionData, travel: float, q=None, rates=None, options=None
) -> tuple[Equilibrium, float]:
    """The equilibrium at ``travel`` (from ``q``, with bushing ``rates``, Newton ``options``)
    and the nominal design wheel-centre height it is measured from [m]."""
    z0 = wheel_centre_height(sm, sd, sm.q0)
    eq = solve_equilibrium(sm, sd, travel, q=q, z_design=z0, rates=rates, options=options)
    return eq, z0


def design_batch(sm: SuspensionModel, tol, travel: float):
    """The nominal equilibrium at ``travel`` as a batch of one, with its assembly and the
    solution's design derivatives (eq. 15), for the complex-step sensitivities below."""
    check_sites(sm, tol)
    sd = sm.create_data()
    eq, _ = reference_equilibrium(sm, sd, travel)
    lam = eq.lam[None]
    jw, rot, tr, _, aux, sol, _ = design_assembly(sm, sd, eq.q[None], lam, tol)
    return sd, eq, jw, rot, tr, lam, aux, sol
