"""The axle at one roll angle for the nonlinear reliability methods: roll steer and its
exact gradient at any design of both sides' tolerance components (the interface of
:class:`~macpherson.axle.position_model.AxlePositionModel` that
:func:`~macpherson.analysis.position_reliability.form_at` uses: FORM of the roll-steer
specification on the full nonlinear axle).

A design ``x`` is the axle's component vector (SI: offsets of the kinematic components,
absolute bushing rates), the left corner's then the right's. Each design runs its own roll
event, as the axle's Monte Carlo does (:mod:`macpherson.axle.monte_carlo`): its design state,
its half tracks and its axle load, the heave found by Newton at the roll angle
(:func:`~macpherson.axle.events.event_states` with the design's
:class:`~macpherson.axle.solve.AxleSolver`); its gradient is
:func:`~macpherson.axle.roll_sensitivity.roll_steer_sensitivity` at that design (the design's
bushing rates in every derivative).
"""

from __future__ import annotations

import numpy as np

from macpherson.axle.events import axle_values, event_states
from macpherson.axle.model import AxleModel
from macpherson.axle.position_model import AxleDesignMap
from macpherson.axle.roll_sensitivity import roll_steer_sensitivity
from macpherson.axle.solve import AxleSolver
from macpherson.axle.tolerances import AxleToleranceSpec
from macpherson.sensitivity.perturbed import DesignMap

__all__ = ["AxleRollModel"]


class AxleRollModel:
    """The axle's roll event at roll angle ``roll`` [rad] for the nonlinear methods.

    Args:
        am: Axle built by :func:`~macpherson.axle.sensitivity.build_axle_sensitivity_model`
            with ``atol``.
        atol: Both sides' tolerances (``self.tol``).
        roll: The roll angle [rad] (``self.travel``, the abscissa of the estimates).
        options: Newton's rules for the corners.
    """

    def __init__(
        self, am: AxleModel, atol: AxleToleranceSpec, roll: float, *, options=None
    ) -> None:
        self.am, self.tol, self.travel = am, atol, float(roll)
        self.options = options
        self.map = AxleDesignMap(
            DesignMap.build(am.left, atol.left), DesignMap.build(am.right, atol.right)
        )
        self._last: tuple[np.ndarray, tuple] | None = None  # the last design's roll event

    def _event(self, x: np.ndarray) -> tuple:
        """Design ``x``'s roll event at the angle (FORM differentiates the design it has
        just evaluated: the last one is kept)."""
        x = np.array(x, float)
        if self._last is not None and np.array_equal(self._last[0], x):
            return self._last[1]
        solver = AxleSolver(self.am, options=self.options, designs=self.map.apply(self.am, x))
        ev = event_states(solver, "roll", np.array([self.travel]))
        self._last = (x, ev)
        return ev

    def values(self, x: np.ndarray) -> dict[str, float]:
        """Roll steer [rad/rad] of design ``x`` (its roll event re-solved).

        Raises:
            AssemblyError, ConvergenceError: the design's axle does not reach the roll angle.
        """
        _, half, states = self._event(x)
        value = axle_values(self.am, states[0], half)[0]["roll_steer_deg_per_deg"]
        return {"roll_steer": float(value)}

    def values_and_gradients(self, x: np.ndarray) -> tuple[dict, dict]:
        """Roll steer [rad/rad] and its exact gradient (n_components,) at design ``x``."""
        sens = roll_steer_sensitivity(
            self.am,
            self.tol,
            np.array([self.travel]),
            options=self.options,
            designs=self.map.apply(self.am, x),
            event=self._event(x),
        )
        return (
            {"roll_steer": float(sens.values["roll_steer"][0])},
            {"roll_steer": np.array(sens.gradient["roll_steer"][0])},
        )
