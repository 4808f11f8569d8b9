"""Intermediates shared by several characteristics (``shared_intermediate``): evaluated once
per features array within one ``geometric_values`` call, read-only there, and the plain
function elsewhere; the values are those of the unshared function."""

from __future__ import annotations

import numpy as np
import pytest

import macpherson as mp
from macpherson.characteristics import features as F
from macpherson.characteristics import wheel


def test_contact_evaluated_once_per_call_and_values_unchanged(monkeypatch, strut_spec):
    sm = mp.build_model(strut_spec)
    res = mp.sweep(sm, mp.travel_grid("-80:90:10"))
    ctx = F.feature_context(sm, sm.create_data())
    x = np.array(res.features)
    calls = []
    real = wheel.contact.__wrapped__

    def counted(xx, cc):
        calls.append(xx.shape)
        return real(xx, cc)

    ref = {k: np.array(v) for k, v in F.geometric_values(x, ctx).items()}
    shared = F.shared_intermediate(counted)
    monkeypatch.setattr(wheel, "contact", shared)
    import macpherson.characteristics.steer_axis as sa

    monkeypatch.setattr(sa, "contact", shared)
    plain = shared(x, ctx)  # outside geometric_values: the plain function, writable
    assert plain.flags.writeable and len(calls) == 1
    calls.clear()
    vals = F.geometric_values(x, ctx)  # track, scrub radius, trail (x2), ground point (x4)
    assert calls == [x.shape]
    for key, val in ref.items():
        assert np.array_equal(val, vals[key]), key


def test_shared_result_is_read_only_inside_a_call(strut_spec):
    sm = mp.build_model(strut_spec)
    ctx = F.feature_context(sm, sm.create_data())
    x = mp.sweep(sm, mp.travel_grid("-80:90:10")).features
    seen = []

    @F.shared_intermediate
    def probe(xx, cc):
        return np.zeros(3)

    def value(xx, cc):
        a, b = probe(xx, cc), probe(xx, cc)
        seen.append((a is b, a.flags.writeable))
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1.0
        return np.zeros(xx.shape[:-1])

    from macpherson.characteristics.registry import CHARACTERISTICS

    name = next(iter(F.feature_names(ctx)))
    ch = CHARACTERISTICS[name]
    original = ch.value
    try:
        object.__setattr__(ch, "value", value)
        F.geometric_values(np.asarray(x), ctx)
    finally:
        object.__setattr__(ch, "value", original)
    assert seen == [(True, False)]
