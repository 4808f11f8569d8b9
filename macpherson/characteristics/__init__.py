"""Stage 4, characteristics: what is read off an equilibrium (toe, camber, caster, ...), with
their exact gradients.

:mod:`.registry` holds every characteristic (name, unit, key, sign, kind, formula, gradient);
:mod:`.features` the feature vector and its Jacobian; :mod:`.wheel`, :mod:`.steer_axis` and
:mod:`.screw` define and register the characteristics of each kind. Importing the package
registers them all.
"""

from macpherson.characteristics import screw, steer_axis, wheel  # noqa: F401  (registration)
