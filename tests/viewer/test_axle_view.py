"""The axle viewer: both corners, body, shared rack and anti-roll bar over any axle event,
checked against the solved configurations (forward kinematics here, not the viewer's), the
offline page, the command's ``--view`` and ``--serve`` and, in headless Chromium, the page
itself."""

from __future__ import annotations

import base64
import dataclasses
import json
import os
import re

import meshcat
import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from macpherson import viewer as v
from macpherson.axle.description import load_axle
from macpherson.axle.events import axle_event
from macpherson.axle.model import build_axle
from macpherson.cli.main import main
from macpherson.exceptions import ViewerError
from macpherson.viewer import axle_scene as ax
from macpherson.viewer.axle_page import axle_html, export_axle_html
from macpherson.viewer.static_html import SceneRecorder

from ..browser import SKIP_REASON, chromium, have_browser, in_ci, require_browser
from ..procs import serve_until_ctrl_c

needs_browser = pytest.mark.skipif(not have_browser() and not in_ci(), reason=SKIP_REASON)
MIRROR = np.diag([1.0, -1.0, 1.0])
#: Every event with a few steps (SI): (event, values, keyword arguments).
EVENTS = {
    "parallel": (np.array([-0.04, 0.0, 0.04]), {}),
    "opposite": (np.array([-0.03, 0.0, 0.03]), {}),
    "single": (np.array([0.0, 0.03, 0.05]), {"side": "right"}),
    "roll": (np.radians([-3.0, -1.5, 0.0, 1.5, 3.0]), {}),
    "steer": (np.array([-0.02, 0.0, 0.01, 0.02]), {}),
    "load": (np.array([-2000.0, 0.0, 2000.0]), {"load": "lateral"}),
}


@pytest.fixture(scope="module")
def axle():
    return build_axle(load_axle())


@pytest.fixture(scope="module")
def events(axle):
    return {name: axle_event(axle, name, v, **kw) for name, (v, kw) in EVENTS.items()}


def _recorded(am, ev, **kw):
    rec = SceneRecorder()
    anim = ax.show_axle_event(meshcat.Visualizer(window=rec), am, ev, **kw)
    return rec, anim


def _ends(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end [m] of a rod node: local z from 0 to 1, scaled to the length."""
    return t[..., :3, 3], t[..., :3, 3] + t[..., :3, 2]


def _fk(sm, q):
    data = sm.model.createData()
    pin.forwardKinematics(sm.model, data, q)
    return data


# ----------------------------------------------------------------------------- scene


def test_scene_holds_both_corners_the_body_the_rack_and_the_bar(axle, events):
    rec, _ = _recorded(axle, events["parallel"])
    paths = set(rec.paths)
    for side in ax.SIDES:
        for node in ("links/wheel/0", "links/knuckle/0", "springs/spring"):
            assert f"/meshcat/axle/{side}/{node}" in paths, (side, node)
        hps = [p for p in paths if p.startswith(f"/meshcat/axle/{side}/hardpoints/")]
        assert len(hps) == 2 * len(axle.left.spec.hardpoints)  # point and label each
    # one ground slab for the axle, none per corner
    assert [p for p in paths if "ground" in p and p.endswith("slab")] == [
        "/meshcat/axle/ground/slab"
    ]
    for node in ("body/plate", "centre_line", "rack/rod", "bar/tube/rod"):
        assert f"/meshcat/axle/{node}" in paths, node
    for side in ax.SIDES:
        assert f"/meshcat/axle/bar/arm_{side}/rod" in paths
        assert f"/meshcat/axle/bar/link_{side}/rod" in paths
    assert ax.axle_node_paths(axle) == [
        "axle/body",
        "axle/ground",
        "axle/rack",
        *(f"axle/bar/{n}" for n in ("tube", "arm_left", "arm_right", "link_left", "link_right")),
        *(f"axle/bar/twist_{k}" for k in range(5)),
    ]
    assert not any("/loads/" in p for p in paths)  # arrows: the load event only
    # without the bar: no bar nodes, and asking for its points is an error
    bare = build_axle(axle.spec, bar=False)
    assert not any("/bar/" in p for p in ax.axle_node_paths(bare))
    with pytest.raises(ViewerError, match="has no anti-roll bar"):
        ax.bar_points(bare, (None, None), (bare.left.q0, bare.right.q0))


def test_the_left_corner_is_the_mirror_of_the_right_in_a_parallel_event(axle, events):
    ev = events["parallel"]
    frames = ax.event_transforms(axle, ev)
    n_checked = 0
    for path, t_left in frames.items():
        if not path.startswith("axle/left/") or "/hardpoints/" not in path:
            continue
        t_right = frames[path.replace("axle/left/", "axle/right/", 1)]
        np.testing.assert_allclose(t_left[:, :3, 3], t_right[:, :3, 3] @ MIRROR, atol=1e-9)
        n_checked += 1
    assert n_checked == len(axle.left.spec.hardpoints)
    # the left corner's hardpoints are the left model's own placements (forward kinematics)
    for i, q in enumerate(ev.q_left):
        data = _fk(axle.left, q)
        for h in axle.left.spec.hardpoints:
            a = axle.left.attachment(h.link, h.xyz)
            want = data.oMi[a.joint].act(a.placement.translation)
            got = frames[f"axle/left/hardpoints/{h.name}"][i, :3, 3]
            np.testing.assert_allclose(got, want, atol=1e-12)
    # ...on the left side (y < 0) and never drawn through a reflection (no face inside out)
    assert frames["axle/left/links/wheel"][:, 1, 3].max() < -0.5
    assert frames["axle/right/links/wheel"][:, 1, 3].min() > 0.5
    for path, t in frames.items():
        assert np.all(np.linalg.det(t[:, :3, :3]) >= 0.0), path


def test_no_visual_is_placed_through_a_reflection(axle, events):
    rec, _ = _recorded(axle, events["parallel"])
    for cmd in rec.commands():
        data = umsgpack.unpackb(cmd)
        if data["type"] == "set_transform":
            m = np.reshape(data["matrix"], (4, 4)).T
            assert np.linalg.det(m[:3, :3]) >= 0.0, data["path"]


@pytest.mark.parametrize("name", list(EVENTS))
def test_one_animation_frame_per_event_step(axle, events, name):
    ev = events[name]
    n = EVENTS[name][0].size
    _, anim = _recorded(axle, ev, fps=4.0)
    tracks = 0
    for clip in anim.clips.values():
        for track in clip.tracks.values():
            assert list(track.frames) == list(range(n))
            tracks += 1
    assert tracks > 0 and ev.q_left.shape[0] == n
    moving = {p.lower().removeprefix("/meshcat/") for p in anim.clips}
    assert any(p.startswith("axle/left/") for p in moving)
    assert any(p.startswith("axle/right/") for p in moving)
    if name in ("parallel", "opposite", "single", "roll"):  # the wheels move the bar's arms
        assert {"axle/bar/arm_left", "axle/bar/arm_right", "axle/bar/link_right"} <= moving


@pytest.mark.parametrize("name", ["roll", "single", "opposite", "steer"])
def test_bar_arm_tips_meet_the_drop_links_at_every_frame(axle, events, name):
    """Independent of the viewer's geometry: the drop link's lower end by forward kinematics
    of each corner's solved configuration, and the arm angle the axle solve reports."""
    ev = events[name]
    frames = ax.event_transforms(axle, ev)
    for side, sm, qs in zip(ax.SIDES, axle.corners, (ev.q_left, ev.q_right), strict=True):
        link = sm.elements["arb_link"][0]
        axis = np.cross(link.e1, link.e2)
        base, tip = _ends(frames[f"axle/bar/arm_{side}"])
        top, bottom = _ends(frames[f"axle/bar/link_{side}"])
        for i, q in enumerate(qs):
            p = _fk(sm, q).oMi[link.p.joint].act(link.p.point)
            np.testing.assert_allclose(tip[i], top[i], atol=1e-9)  # arm tip = link's upper end
            np.testing.assert_allclose(bottom[i], p, atol=1e-9)  # link's lower end on the corner
            assert np.linalg.norm(tip[i] - p) == pytest.approx(link.length, abs=1e-9)
            np.testing.assert_allclose(base[i], link.centre, atol=1e-12)
            r = tip[i] - link.centre
            assert np.linalg.norm(r) == pytest.approx(link.radius, abs=1e-9)
            assert abs(float(r @ axis)) < 1e-9  # in the arm's plane
            phi = np.degrees(np.arctan2(r @ link.e2, r @ link.e1))
            assert phi == pytest.approx(ev.axle[f"bar_angle_{side}_deg"][i], abs=1e-7)
    # the tube joins both arms along the bar axis
    start, end = _ends(frames["axle/bar/tube"])
    np.testing.assert_allclose(start, frames["axle/bar/arm_left"][:, :3, 3], atol=1e-12)
    np.testing.assert_allclose(end, frames["axle/bar/arm_right"][:, :3, 3], atol=1e-12)
    if name in ("roll", "opposite"):  # the arms turn, opposite ways in their mirrored frames
        assert np.ptp(ev.axle["bar_angle_left_deg"]) > 0.5


def test_the_shared_rack_carries_both_tie_rods(axle, events):
    ev = events["steer"]
    frames = ax.event_transforms(axle, ev)
    start, end = _ends(frames["axle/rack"])
    for side, ends in (("left", start), ("right", end)):
        np.testing.assert_allclose(
            ends, frames[f"axle/{side}/links/tie_rod"][:, :3, 3], atol=1e-12
        )  # both tie rods' inner joints are the rack's ends
    # one rigid rack: both ends move by the rack travel along the rack axis (+y here)
    k0 = int(np.flatnonzero(ev.x == 0.0)[0])
    for ends in (start, end):
        np.testing.assert_allclose(ends - ends[k0], np.outer(ev.x, [0.0, 1.0, 0.0]), atol=1e-9)


@pytest.mark.parametrize("axle_file", ["double_wishbone.axle.toml"])
def test_the_double_wishbone_axle_is_drawn_mirrored(axle_file):
    am = build_axle(load_axle(axle_file), mode="kinematic")
    ev = axle_event(am, "parallel", np.array([-0.03, 0.0, 0.03]))
    frames = ax.event_transforms(am, ev)
    left = [p for p in frames if p.startswith("axle/left/hardpoints/")]
    assert left
    for p in left:
        right = frames[p.replace("axle/left/", "axle/right/", 1)]
        np.testing.assert_allclose(frames[p][:, :3, 3], right[:, :3, 3] @ MIRROR, atol=1e-9)
    assert "axle/bar/arm_left" in frames and "axle/rack" in frames


# ----------------------------------------------------------------------------- errors


def test_bad_events_and_paths_raise_viewer_errors(axle, events, tmp_path):
    ev = events["parallel"]
    with pytest.raises(ViewerError, match="holds no configurations"):
        ax.event_transforms(axle, dataclasses.replace(ev, q_left=None))
    with pytest.raises(ViewerError, match=r"left configurations have shape \(3, 10\), expected"):
        ax.event_transforms(axle, dataclasses.replace(ev, q_left=ev.q_left[:, :10]))
    with pytest.raises(ViewerError, match="expected"):
        ax.event_transforms(axle, dataclasses.replace(ev, q_right=ev.q_right[:2]))
    with pytest.raises(ViewerError, match="fps = 0.0 must be a positive"):
        _recorded(axle, ev, fps=0.0)
    with pytest.raises(ViewerError, match="it is a directory"):
        export_axle_html(tmp_path, axle, ev)


# ----------------------------------------------------------------------------- page, CLI


def _embedded(text: str) -> dict:
    m = re.search(r'<script type="application/json" id="sus-data">(.*?)</script>', text, re.S)
    return json.loads(m.group(1))


def test_page_labels_each_frame_with_the_event_value(axle, events):
    text = axle_html(axle, events["roll"], fps=2.0)
    data = _embedded(text)
    assert data["n_frames"] == 5 and data["fps"] == 2.0 and data["event"] == "roll"
    assert data["abscissa"] == ["roll", "deg", [-3.0, -1.5, 0.0, 1.5, 3.0], 2]
    rows = {r[0]: r for r in data["values"]}
    assert rows["travel left"][1] == "mm" and len(rows["toe right"][2]) == 5
    assert rows["bar torque"][2][2] == pytest.approx(0.0, abs=1e-6)
    assert "roll event, compliant mode" in text
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:|//|ws)""", text, re.I)


def test_cli_view_writes_the_page_with_json_and_refuses_bad_paths(tmp_path, capsys):
    page, js = tmp_path / "roll.html", tmp_path / "roll.json"
    argv = ["axle", "--event", "roll", "--roll=-2:2:2", "--kinematic", "--fps", "3"]
    assert main([*argv, "--view", str(page), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert f"# wrote {page}" in out and f"# wrote {js}" in out
    data = _embedded(page.read_text())
    assert data["n_frames"] == 3 and data["fps"] == 3.0
    assert data["abscissa"][2] == json.loads(js.read_text())["roll_deg"] == [-2.0, 0.0, 2.0]
    # the load event's page names the load
    page2 = tmp_path / "load.html"
    load = ["--event", "load", "--kinematic", "--lateral=0:1:1", "--view", str(page2)]
    assert main(["axle", *load]) == 0
    assert "lateral load event" in page2.read_text()
    assert main(["axle", "--event", "parallel", "--travel=0:10:10", "--view", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--view" in err and "is a directory" in err
    for bad in (["--fps=0", "--view", str(page)], ["--event=sideways"]):
        with pytest.raises(SystemExit) as exc:
            main(["axle", "--event", "parallel", *bad])
        assert exc.value.code == 2


# ----------------------------------------------------------------------------- browser


@pytest.mark.slow
@pytest.mark.browser
@needs_browser
def test_axle_page_loads_offline_in_chromium(axle, events, tmp_path):
    require_browser()
    ev = events["roll"]
    path = export_axle_html(tmp_path / "axle.html", axle, ev)
    frames = ax.event_transforms(axle, ev)
    with chromium() as browser:
        browser.get(path.as_uri())
        browser.wait_for("window.suspensionViewer && window.suspensionViewer.ready")
        browser.next_frames(3)
        urls = browser.requested_urls()
        assert urls and all(u.startswith(("file:", "data:")) for u in urls), urls
        assert browser.console_errors() == []
        assert browser.js("return suspensionViewer.nFrames;") == ev.x.size
        for node in (
            "axle/left/links/wheel/0",
            "axle/right/links/wheel/0",
            "axle/rack/rod",
            "axle/bar/tube/rod",
            "axle/bar/arm_left/rod",
            "axle/bar/link_right/rod",
        ):
            parts = json.dumps(["meshcat", *node.split("/")])
            kinds = browser.js(
                f"var o = viewer.scene_tree.find({parts}).object;"
                "return o.children.map(c => c.type);"
            )
            assert "Mesh" in kinds, (node, kinds)
        last = ev.x.size - 1
        browser.js(f"suspensionViewer.seek({last});")
        browser.next_frames(3)
        parts = json.dumps(["meshcat", "axle", "bar", "arm_left"])
        pos = browser.js(
            f"var o = viewer.scene_tree.find({parts}).object;"
            "var q = o.quaternion; return [q.x, q.y, q.z, q.w];"
        )
        want = pin.Quaternion(
            frames["axle/bar/arm_left"][last][:3, :3]
            / np.linalg.norm(frames["axle/bar/arm_left"][last][:3, :3], axis=0)
        ).normalized()
        assert abs(float(np.dot(pos, [want.x, want.y, want.z, want.w]))) == pytest.approx(
            1.0, abs=1e-6
        )
        shown = browser.js(
            "return document.getElementById('sus-values').rows[0].cells[1].textContent"
        )
        assert float(shown) == pytest.approx(3.0)  # the frame's roll angle [deg]


# ----------------------------------------------------------------------------- live server


@pytest.mark.slow
def test_live_viewer_draws_the_axle_event(axle, events):
    ev = events["roll"]
    with v.LiveViewer(draw=lambda vis: ax.show_axle_event(vis, axle, ev, fps=2.0)) as live:
        pid = live.pid
        assert live.url.startswith("http://127.0.0.1:")
        blobs = re.findall(
            r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)',
            live.vis.static_html(),
        )  # meshcat's own export of the scene the server holds
        cmds = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
        paths = {c["path"] for c in cmds if c["type"] == "set_object"}
        for node in ("left/links/wheel/0", "right/links/wheel/0", "bar/arm_left/rod", "rack/rod"):
            assert f"/meshcat/axle/{node}" in paths, node
        anim = [c for c in cmds if c["type"] == "set_animation"]
        assert anim and {
            len(t["keys"]) for a in anim[0]["animations"] for t in a["clip"]["tracks"]
        } == {ev.x.size}
    assert not os.path.exists(f"/proc/{pid}")  # ended and reaped


@pytest.mark.slow
def test_axle_serve_stops_on_ctrl_c_and_leaves_no_server(tmp_path):
    argv = ["axle", "--event", "parallel", "--kinematic", "--travel=-20:20:20", "--serve"]
    code, out, err, servers = serve_until_ctrl_c(
        [*argv, "--no-browser"], tmp_path, name="macpherson axle"
    )
    assert code == 130, err
    assert "macpherson axle: stopped" in out
    assert err.strip().splitlines()[-1] == "macpherson axle: interrupted", err
    assert "Traceback" not in err
    assert not any(os.path.exists(f"/proc/{p}") for p in servers)


# ------------------------------------------------------ ground, load arrows, bar twist


@pytest.mark.parametrize("name", ["parallel", "opposite", "roll"])
def test_one_ground_slab_through_both_contact_patches(axle, events, name):
    """The axle's one ground is centred between both contact patches (each by forward
    kinematics of its corner's own contact-patch point) and its plane holds both; in roll it
    tilts with the rig's pads, by about the roll angle (the body is fixed)."""
    ev = events[name]
    g = ax.event_transforms(axle, ev)["axle/ground"]
    patches = [
        np.array([_fk(sm, q).oMi[sm.contact_patch.joint].act(sm.contact_patch.point) for q in qs])
        for sm, qs in zip(axle.corners, (ev.q_left, ev.q_right), strict=True)
    ]
    for i in range(ev.x.size):
        for p in patches:  # the contact patch (fixed in the wheel) is on the slab's plane
            assert abs(float((p[i] - g[i, :3, 3]) @ g[i, :3, 2])) < 2e-3
        np.testing.assert_allclose(g[i, :3, :3] @ g[i, :3, :3].T, np.eye(3), atol=1e-12)
    tilt = np.degrees(np.arctan2(g[:, 2, 1], g[:, 1, 1]))  # local y about world x
    if name == "roll":  # the pads tilt relative to the fixed body: right side up
        np.testing.assert_allclose(tilt, np.degrees(ev.x), atol=0.1)
    if name == "parallel":
        np.testing.assert_allclose(tilt, 0.0, atol=1e-9)


@pytest.fixture(scope="module")
def load_events(axle, events):
    out = {"lateral": events["load"]}
    for kind in ("longitudinal", "aligning"):
        out[kind] = axle_event(axle, "load", np.array([-1000.0, 0.0, 1000.0]), load=kind)
    return out


#: Per load kind: the load's direction per unit positive load (vehicle axes: x rearward,
#: y right, z up; ISO: lateral + to the left, longitudinal + forward, aligning + about z).
_DIRECTIONS = {"lateral": [0.0, -1.0, 0.0], "longitudinal": [-1.0, 0.0, 0.0]}
_DIRECTIONS["aligning"] = [0.0, 0.0, 1.0]


@pytest.mark.parametrize("kind", ["lateral", "longitudinal", "aligning"])
def test_load_arrows_point_along_the_applied_load_on_both_wheels(axle, load_events, kind):
    """Each wheel's arrow starts where the load acts (contact patch; traction: the wheel
    centre), points along the load's sign (ISO signs in vehicle axes) and is as long as
    the load times the scale (the largest load 0.3 m); the label names the scale's unit."""
    from macpherson.viewer import axle_loads as al

    ev = load_events[kind]
    frames = ax.event_transforms(axle, ev)
    scale = al.arrow_scale(ev)
    assert scale * float(np.max(np.abs(ev.x))) == pytest.approx(al.ARROW_LENGTH)
    unit = "kN m" if kind == "aligning" else "kN"
    assert al.scale_text(ev) == f"{scale * 1e6:.3g} mm/{unit}"
    for side, sm, qs in zip(ax.SIDES, axle.corners, (ev.q_left, ev.q_right), strict=True):
        start, end = _ends(frames[f"axle/loads/{side}/arrow"])
        for i, (value, q) in enumerate(zip(ev.x, qs, strict=True)):
            at = sm.wheel_centre if kind == "longitudinal" and value > 0 else sm.contact_patch
            np.testing.assert_allclose(start[i], _fk(sm, q).oMi[at.joint].act(at.point), atol=1e-12)
            want = scale * value * np.array(_DIRECTIONS[kind])
            np.testing.assert_allclose(end[i] - start[i], want, atol=1e-12)
    rec, _ = _recorded(axle, ev)
    assert {f"/meshcat/axle/loads/{s}/arrow/{n}" for s in ax.SIDES for n in ("shaft", "head")} | {
        f"/meshcat/axle/loads/{s}/label/text" for s in ax.SIDES
    } <= set(rec.paths)
    page = axle_html(axle, ev)
    assert f"arrows: {kind} {'moment vector' if kind == 'aligning' else 'force'}" in page
    assert f"mm per {unit}" in page


def test_load_arrows_refuse_another_event(axle, events):
    from macpherson.viewer import axle_loads as al

    with pytest.raises(ViewerError, match="the roll event applies no load to draw"):
        al.arrow_scale(events["roll"])


@pytest.mark.parametrize("name", ["parallel", "roll", "opposite"])
def test_bar_twist_fins_fan_out_by_the_bar_twist(axle, events, name):
    """The end fins lie along their arms (unit directions from the axis), the fins sit on
    the tube at quarters of its length, and the angle between the end fins is the bar's
    twist the solve reports (phi_L - phi_R); parallel travel: no twist, all aligned."""
    ev = events[name]
    frames = ax.event_transforms(axle, ev)
    c0, c1 = _ends(frames["axle/bar/tube"])
    fins = [_ends(frames[f"axle/bar/twist_{k}"]) for k in range(5)]
    for k, (start, _) in enumerate(fins):
        np.testing.assert_allclose(start, c0 + k / 4 * (c1 - c0), atol=1e-12)
    for (start, end), side in ((fins[0], "left"), (fins[-1], "right")):
        base, tip = _ends(frames[f"axle/bar/arm_{side}"])
        d_arm = (tip - base) / np.linalg.norm(tip - base, axis=1)[:, None]
        d_fin = (end - start) / np.linalg.norm(end - start, axis=1)[:, None]
        np.testing.assert_allclose(d_fin, d_arm, atol=1e-9)
    d0, d4 = ((e - s) / np.linalg.norm(e - s, axis=1)[:, None] for s, e in (fins[0], fins[-1]))
    angle = np.degrees(np.arccos(np.clip(np.sum(d0 * d4, axis=1), -1.0, 1.0)))
    np.testing.assert_allclose(angle, np.abs(ev.axle["bar_twist_deg"]), atol=1e-5)
    if name == "parallel":
        assert np.max(angle) < 1e-5
    else:
        assert np.max(angle) > 0.5
