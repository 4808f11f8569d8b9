"""The axle at one parallel-travel position for the nonlinear reliability methods: the
values and exact gradients of the axle characteristics at any design of both sides' tolerance
components (the interface of :class:`~macpherson.sensitivity.perturbed.PositionModel` that
:func:`~macpherson.analysis.position_reliability.form_at` uses: FORM and SORM of the axle
specifications on the full nonlinear axle).

A design ``x`` is the axle's component vector (SI: offsets of the kinematic components,
absolute bushing rates), the left corner's then the right's. Each design is solved from the
nominal axle state at the position (both corners and the bar,
:class:`~macpherson.axle.solve.AxleSolver` with ``designs``), and differentiated there by
:func:`~macpherson.axle.sensitivity.coupled_design` with the design's bushing rates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from macpherson.axle.events import event_states
from macpherson.axle.model import AxleModel
from macpherson.axle.monte_carlo import axle_state_values
from macpherson.axle.sensitivity import axle_gradients, coupled_design
from macpherson.axle.solve import AxleSolver, AxleState
from macpherson.axle.tolerances import AxleToleranceSpec
from macpherson.characteristics.features import feature_context
from macpherson.sensitivity.perturbed import DesignMap

__all__ = ["AxleDesignMap", "AxlePositionModel"]

#: The axle characteristics of a parallel-travel position.
NAMES = ("total_toe", "cross_camber", "cross_caster")


@dataclass(frozen=True)
class AxleDesignMap:
    """Both corners' :class:`~macpherson.sensitivity.perturbed.DesignMap` and the axle's
    nominal component vector (left then right)."""

    left: DesignMap
    right: DesignMap

    @property
    def nominal(self) -> np.ndarray:
        return np.concatenate([self.left.nominal, self.right.nominal])

    def apply(self, am: AxleModel, x: np.ndarray) -> tuple[tuple, tuple]:
        """Each corner's ``(q, rates)`` of axle design ``x`` (the left corner's components,
        then the right's; :meth:`~macpherson.sensitivity.perturbed.DesignMap.apply`), as
        :class:`~macpherson.axle.solve.AxleSolver` takes ``designs``."""
        x = np.asarray(x, float)
        nl = self.left.nominal.size
        return (self.left.apply(am.left.q0, x[:nl]), self.right.apply(am.right.q0, x[nl:]))


class AxlePositionModel:
    """The axle at parallel travel ``travel`` [m] (both wheels) for the nonlinear methods.

    Args:
        am: Axle built by :func:`~macpherson.axle.sensitivity.build_axle_sensitivity_model`
            with ``atol``.
        atol: Both sides' tolerances (``self.tol``).
        travel: The position [m].
    """

    def __init__(self, am: AxleModel, atol: AxleToleranceSpec, travel: float) -> None:
        self.am, self.tol, self.travel = am, atol, float(travel)
        self.map = AxleDesignMap(
            DesignMap.build(am.left, atol.left), DesignMap.build(am.right, atol.right)
        )
        _, _, states = event_states(AxleSolver(am), "parallel", np.array([self.travel]))
        self.nominal_state = states[0]
        self.contexts = tuple(feature_context(sm, sm.create_data()) for sm in am.corners)

    def _solve(self, x: np.ndarray) -> tuple[AxleState, tuple]:
        designs = self.map.apply(self.am, x)
        solver = AxleSolver(self.am, designs=designs)
        solver.last = self.nominal_state
        return solver.solve(self.travel, self.travel), designs

    def values(self, x: np.ndarray) -> dict[str, float]:
        """The axle characteristics [rad] of design ``x``.

        Raises:
            AssemblyError, ConvergenceError: the design's axle does not assemble.
        """
        st, _ = self._solve(x)
        return axle_state_values(self.am, st, self.contexts)

    def values_and_gradients(self, x: np.ndarray) -> tuple[dict, dict]:
        """Values [rad] and exact gradients (n_components,) of the axle characteristics of
        design ``x`` (direct differentiation of the coupled axle at that design)."""
        st, designs = self._solve(x)
        cd = coupled_design(self.am, st, self.tol, rates=(designs[0][1], designs[1][1]))
        vals, grads = axle_gradients(self.am, st, self.tol, cd)
        return {n: vals[n] for n in NAMES}, {n: grads[n] for n in NAMES}
