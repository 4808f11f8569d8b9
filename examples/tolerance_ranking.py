"""Which tolerances spread toe, camber and caster most, from exact sensitivities (eq. 15).

python examples/tolerance_ranking.py [URDF [TOLERANCES]]
"""

from __future__ import annotations

import sys

import numpy as np

import macpherson as mp
from macpherson.description.tolerances import load_tolerances
from macpherson.sensitivity.direct import build_sensitivity_model, sensitivity_sweep


def main() -> None:
    urdf = sys.argv[1] if len(sys.argv) > 1 else mp.bundled("macpherson.urdf")
    tolf = sys.argv[2] if len(sys.argv) > 2 else mp.bundled("macpherson.tolerances.toml")
    spec = mp.load_spec(urdf)
    tol = load_tolerances(tolf, spec)
    res = sensitivity_sweep(build_sensitivity_model(spec, tol), tol, mp.travel_grid("-80:90:5"))
    for name in ("toe", "camber", "caster"):
        share = res.contributions(name).sum(axis=0)  # variance summed over the travel
        share = share / share.sum()
        top = np.argsort(-share)[:3]
        print(f"{name:>7}: " + ", ".join(f"{tol.names[i]} {share[i]:.0%}" for i in top))


if __name__ == "__main__":
    main()
