"""The element registry: every kind present, the assembly built from the registered kinds,
and a new kind added by one class and one registration (read from its own sus: tag, built,
assembled, drawn) giving the same curves as the equivalent model without it."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

import macpherson as mp
from macpherson.elements import KINDS, register, unregister
from macpherson.elements.base import Attachment, ElementKind
from macpherson.elements.line import LineElementKind

from ..conftest import URDF_DIR

BUNDLED = (URDF_DIR / "macpherson.urdf").read_text()


def test_registered_kinds_and_the_kernel():
    assert list(KINDS) == [
        "spring",
        "bump_stop",
        "ball_closure",
        "drive",
        "bushing",
        "kinematic_lock",
        "arb_link",
    ]
    sm = mp.build_model(mp.parse_spec(BUNDLED))
    k = sm.kernel
    # the kinds present (the strut's stops: urdf/macpherson.hardpoints.toml)
    assert set(k.kinds) == {"spring", "bump_stop", "ball_closure", "drive", "bushing"}
    assert [e.kind for e in k.point_kinds] == ["spring", "bump_stop"]
    assert [e.kind for e in k.wrench_kinds] == ["bushing"]
    assert k.m == 3 * len(sm.closures) + 1 and k.incidence[3 * k.wheel + 2, -1] == 1.0
    kin = mp.build_model(mp.parse_spec(BUNDLED), mode="kinematic")
    assert "bushing" not in kin.kernel.kinds and kin.bushings == ()


def test_register_refuses_duplicates():
    with pytest.raises(ValueError, match="element kind 'spring' is already registered"):
        register(type("Again", (ElementKind,), {"kind": "spring"}))
    with pytest.raises(ValueError, match="the tag sus:coil_spring is already read"):
        register(type("Tagged", (ElementKind,), {"kind": "x", "tag": "coil_spring"}))
    with pytest.raises(ValueError, match="is not an ElementKind subclass"):
        register(object)


@dataclass(frozen=True)
class _ExtraSpec:
    name: str
    link_a: str
    point_a: tuple
    link_b: str
    point_b: tuple
    rate: float
    free_length: float
    kind: str = "extra_spring"


@dataclass(frozen=True)
class _Extra:
    name: str
    a: Attachment
    b: Attachment
    rate: float
    free_length: float


class _ExtraSprings(LineElementKind):
    """A throwaway kind: a second linear spring, read from <sus:extra_spring>."""

    kind = "extra_spring"
    tag = "extra_spring"
    attributes = {
        "extra_spring": ("name", "rate", "free_length"),
        "end_A": ("link", "xyz"),
        "end_B": ("link", "xyz"),
    }
    children = {"extra_spring": ("end_A", "end_B")}

    def __init__(self, instances, kernel, point):
        super().__init__(instances, kernel, point)
        self.k = np.array([s.rate for s in self.instances])
        self.l0 = np.array([s.free_length for s in self.instances])

    @classmethod
    def read(cls, rd, el, ctx):
        name = rd.attr(el, "name", "<sus:extra_spring>")
        ends = [
            (ctx.need_link(rd.attr(e, "link", name), name), rd.point(e.get("xyz"), "xyz", name))
            for e in (rd.child(el, ctx.ns + t, name) for t in ("end_A", "end_B"))
        ]
        return _ExtraSpec(
            name,
            *ends[0],
            *ends[1],
            rd.number(el, "rate", name, positive=True),
            rd.number(el, "free_length", name, positive=True),
        )

    @classmethod
    def build(cls, ctx):
        return tuple(
            _Extra(
                s.name,
                ctx.attach(s.link_a, s.point_a),
                ctx.attach(s.link_b, s.point_b),
                s.rate,
                s.free_length,
            )
            for s in cls.specs(ctx.spec)
        )

    def axial(self, length):
        return self.k * (self.l0 - length), -self.k


def test_a_new_kind_is_one_class_and_one_registration():
    """Two parallel springs on the same seats (k1, L1) and (k2, L2) act as one of rate
    k1 + k2 and free length (k1 L1 + k2 L2)/(k1 + k2): the new kind, read from its tag,
    built, assembled and drawn, gives the single-spring model's curves."""
    k2, l2 = 15000.0, 0.25
    xml = (
        f'<sus:extra_spring name="helper" rate="{k2}" free_length="{l2}">'
        '<sus:end_A link="chassis" xyz="0.9982 0.567 0.558"/>'
        '<sus:end_B link="knuckle" xyz="0.0173 -0.0883 0.444"/></sus:extra_spring>'
    )
    register(_ExtraSprings, before="ball_closure")
    try:
        spec = mp.parse_spec(BUNDLED.replace("</robot>", xml + "</robot>"))
        sm = mp.build_model(spec)
        assert "extra_spring" in sm.kernel.kinds
        from macpherson.viewer.scene import node_paths

        assert "suspension/elements/helper" in node_paths(sm)
        grid = mp.travel_grid("-80:90:10")
        both = mp.sweep(sm, grid)
    finally:
        unregister("extra_spring")
    with pytest.raises(mp.exceptions.FormatError, match="unknown extension element"):
        mp.parse_spec(BUNDLED.replace("</robot>", xml + "</robot>"))
    base = mp.parse_spec(BUNDLED)
    (s,) = base.springs
    k1, l1 = s.stiffness, s.free_length
    one = replace(s, stiffness=k1 + k2, free_length=(k1 * l1 + k2 * l2) / (k1 + k2))
    single = mp.sweep(mp.build_model(replace(base, springs=(one,))), grid)
    for key in ("wheel_load", "toe", "camber", "wheel_rate"):
        assert np.allclose(both.values[key], single.values[key], rtol=1e-9, atol=1e-12), key
