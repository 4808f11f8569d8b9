"""Former home of the K&C events, kept so that ``from macpherson.events.kc import ...`` keeps
working: the events now live in :mod:`~macpherson.events.steering`,
:mod:`~macpherson.events.loads`, :mod:`~macpherson.events.compliance` and
:mod:`~macpherson.events.summary`, the instant-screw geometry in
:mod:`macpherson.characteristics.screw`, ``Vehicle`` in :mod:`macpherson.description.vehicle`.
New code imports from those modules."""

from __future__ import annotations

from macpherson.characteristics.screw import knuckle_twist, screw_arrays, screw_geometry
from macpherson.description.vehicle import Vehicle, load_vehicle
from macpherson.events.compliance import compliance_matrix, compliance_sensitivities
from macpherson.events.loads import LOAD_KINDS, LoadSweep, load_sensitivities, load_sweep
from macpherson.events.steering import (
    SteeringSweep,
    steering_ratio_sensitivities,
    steering_sensitivities,
    steering_sweep,
)
from macpherson.events.summary import kc_summary

__all__ = [
    "LOAD_KINDS",
    "Vehicle",
    "load_vehicle",
    "LoadSweep",
    "load_sweep",
    "SteeringSweep",
    "steering_sweep",
    "compliance_matrix",
    "steering_sensitivities",
    "kc_summary",
    "compliance_sensitivities",
    "steering_ratio_sensitivities",
    "load_sensitivities",
    "knuckle_twist",
    "screw_arrays",
    "screw_geometry",
]
