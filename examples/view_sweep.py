"""Look at the bundled MacPherson strut moving through its wheel travel, in a browser.

    python examples/view_sweep.py                 # writes examples/view_sweep.html and exits
    python examples/view_sweep.py out.html        # ... or that file
    python examples/view_sweep.py --display       # live viewer on 127.0.0.1 until Ctrl-C

The page shows the nominal sweep (-80..+90 mm, 1 mm steps, compliant mode) and, as a small
tolerance envelope, ghost tyre outlines of the same strut with its bushings 30 % softer and
30 % stiffer (their deviations from the nominal wheel drawn ten times magnified).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import macpherson as mp
from macpherson.viewer import export_html, serve


def scaled_bushings(spec: mp.SuspensionSpec, factor: float) -> mp.SuspensionSpec:
    """The same suspension with every bushing stiffness multiplied by ``factor``."""
    bushings = tuple(
        dataclasses.replace(
            b,
            force_stiffness=tuple(k * factor for k in b.force_stiffness),
            torque_stiffness=tuple(k * factor for k in b.torque_stiffness),
        )
        for b in spec.bushings
    )
    return dataclasses.replace(spec, bushings=bushings)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default=Path(__file__).with_name("view_sweep.html"))
    parser.add_argument("--display", action="store_true", help="serve live and open a browser")
    args = parser.parse_args(argv)

    spec = mp.load_spec(mp.bundled("macpherson.urdf"))
    model = mp.build_model(spec)
    travel = mp.travel_grid("-80:90:1")
    result = mp.sweep(model, travel)
    ghosts = {
        f"bushings x{f:g}": mp.sweep(mp.build_model(scaled_bushings(spec, f)), travel)
        for f in (0.7, 1.3)
    }

    if args.display:
        serve(model, result, ghosts=ghosts, ghost_scale=10, open_browser=True)
    else:
        path = export_html(args.out, model, result, ghosts=ghosts, ghost_scale=10)
        print(f"wrote {path}: open it in a browser (works offline)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
