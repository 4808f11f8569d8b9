"""Geometry ghosts in the static viewer: the initial geometry drawn translucent beside the
shown one, at its own configurations; the design report's viewer page (no browser)."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest
import umsgpack

from macpherson.analysis.variants import apply_overrides
from macpherson.description.load import load_suspension, suspension_tolerance_data
from macpherson.exceptions import ViewerError
from macpherson.model.model import build_model
from macpherson.solve.sweep import sweep
from macpherson.viewer.geometry_ghost import GEOMETRY_GHOST_OPACITY, geometry_ghost_transforms
from macpherson.viewer.scene import frame_transforms
from macpherson.viewer.static_html import static_html


def _commands(text: str) -> list[dict]:
    m = re.search(r'<script type="application/json" id="sus-data">(.*?)</script>', text, re.S)
    data = json.loads(m.group(1))
    return [umsgpack.unpackb(base64.b64decode(c)) for c in data["commands"]]


@pytest.fixture(scope="module")
def two_geometries():
    susp = load_suspension("macpherson")
    data, _ = suspension_tolerance_data(susp)
    moved, _ = apply_overrides(susp.spec, data, {"T.z+=": 12.0, "H.x+=": -8.0})
    travel = np.linspace(-0.04, 0.04, 5)
    out = {}
    for key, spec in (("initial", susp.spec), ("moved", moved)):
        sm = build_model(spec)
        out[key] = (sm, sweep(sm, travel))
    return out


def test_ghost_nodes_follow_their_own_geometry(two_geometries):
    """The ghost's hardpoint and link nodes are the initial model's frames at its own swept
    configurations (not the shown model's): T differs by the move."""
    sm, res = two_geometries["moved"]
    g_sm, g_res = two_geometries["initial"]
    mats = geometry_ghost_transforms(res, {"initial": (g_sm, g_res)})
    for i, q in enumerate(g_res.q):
        own = frame_transforms(g_sm, None, q)
        shown = frame_transforms(sm, None, res.q[i])
        for node in ("hardpoints/T", "links/knuckle"):
            np.testing.assert_allclose(
                mats[f"suspension/geometry_ghosts/initial/{node}"][i],
                own[f"suspension/{node}"],
                atol=1e-12,
            )
        dz = shown["suspension/hardpoints/T"][2, 3] - own["suspension/hardpoints/T"][2, 3]
        assert dz == pytest.approx(0.012, abs=1e-9)


def test_page_holds_both_geometries(two_geometries):
    sm, res = two_geometries["moved"]
    text = static_html(sm, res, geometry_ghosts={"initial": two_geometries["initial"]})
    cmds = _commands(text)
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    assert "/meshcat/suspension/hardpoints/T/point" in objects  # the shown geometry
    ghost = [p for p in objects if p.startswith("/meshcat/suspension/geometry_ghosts/initial/")]
    assert "/meshcat/suspension/geometry_ghosts/initial/hardpoints/T/point" in ghost
    assert any("/geometry_ghosts/initial/links/knuckle/" in p for p in ghost)
    for p in ghost:  # translucent
        mat = objects[p]["object"]["materials"][0]
        assert mat["transparent"] and mat["opacity"] == pytest.approx(GEOMETRY_GHOST_OPACITY)
    anim = cmds[-1]
    tracks = {a["path"] for a in anim["animations"]}
    assert "/meshcat/suspension/geometry_ghosts/initial/links/knuckle" in tracks  # it moves
    assert "initial (translucent)" in text


def test_ghost_on_another_travel_grid_is_refused(two_geometries):
    sm, res = two_geometries["moved"]
    g_sm = two_geometries["initial"][0]
    with pytest.raises(ViewerError, match=r"geometry ghost 'initial': its sweep has other travel"):
        geometry_ghost_transforms(res, {"initial": (g_sm, sweep(g_sm, [0.0, 0.01]))})
    with pytest.raises(ViewerError, match=r"geometry ghost 'x': expected \(model, sweep\)"):
        geometry_ghost_transforms(res, {"x": g_sm})
