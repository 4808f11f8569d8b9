"""A workspace and its Pinocchio ``Data`` are freed once unused (no reference cycle).

A cache of ``data.oMi`` proxies on the ``Data`` made every workspace live for ever (~1.4 MB
each): the axle Monte Carlo, which builds workspaces per sample, grew by gigabytes.
"""

from __future__ import annotations

import gc
import weakref

import numpy as np

import macpherson as mp
from macpherson.solve.assembly import gather, placements


def test_a_gathered_workspace_is_freed(strut_spec):
    sm = mp.build_model(strut_spec)
    q = np.atleast_2d(mp.sweep(sm, [0.0, 0.01], checks=False).q[0])
    refs = []
    for fetch in (gather, placements):
        sd = sm.create_data()
        first = fetch(sm.kernel, sm.model, sd.data, q)
        again = fetch(sm.kernel, sm.model, sd.data, q)  # a second gather on the same Data
        for a, b in zip(first, again, strict=True):
            np.testing.assert_array_equal(a, b)
        refs += [weakref.ref(sd), weakref.ref(sd.data)]
        del sd, first, again
    gc.collect()
    assert [r() for r in refs] == [None] * len(refs)


def test_a_solved_sweep_frees_its_workspace(strut_spec):
    sm = mp.build_model(strut_spec)
    sd = sm.create_data()
    mp.sweep(sm, np.linspace(-0.02, 0.02, 5), data=sd)
    ref = weakref.ref(sd.data)
    del sd
    gc.collect()
    assert ref() is None
