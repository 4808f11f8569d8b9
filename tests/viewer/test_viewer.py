"""Browser viewer: scene contents, transforms against Pinocchio, the animation, the static HTML
and the live server, the latter two checked in a real headless Chromium."""

from __future__ import annotations

import base64
import dataclasses
import json
import os
import re
import runpy
import subprocess
import sys
import time
from pathlib import Path

import meshcat
import meshcat.animation
import meshcat.path
import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from meshcat.servers.tree import find_node

import macpherson as mp
from macpherson import viewer as v
from macpherson.cli.main import main as view_main
from macpherson.cli.view import add_view_parser
from macpherson.exceptions import ViewerError

from ..browser import (
    ARTIFACTS,
    SKIP_REASON,
    Browser,
    changed_fraction,
    chromium,
    have_browser,
    in_ci,
    page_requests,
    pixel_stats,
    require_browser,
)
from ..procs import serve_until_ctrl_c

#: Skipped without the browser, except in CI where the ``browser`` fixture fails instead.
needs_browser = pytest.mark.skipif(not have_browser() and not in_ci(), reason=SKIP_REASON)
REPO = Path(__file__).resolve().parents[2]
#: The viewer's background, as 8-bit RGB.
BACKGROUND = np.round(np.array(v.BACKGROUND) * 255)


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def strut(strut_spec) -> mp.SuspensionModel:
    return mp.build_model(strut_spec)


@pytest.fixture(scope="module")
def coarse(strut) -> mp.SweepResult:
    """18 positions, -80..+90 mm."""
    return mp.sweep(strut, mp.travel_grid("-80:90:10"))


@pytest.fixture(scope="module")
def fine(strut) -> mp.SweepResult:
    """The default grid of the command: 171 positions."""
    return mp.sweep(strut, mp.travel_grid("-80:90:1"))


def _scaled(spec: mp.SuspensionSpec, factor: float) -> mp.SuspensionSpec:
    return dataclasses.replace(
        spec,
        bushings=tuple(
            dataclasses.replace(
                b,
                force_stiffness=tuple(k * factor for k in b.force_stiffness),
                torque_stiffness=tuple(k * factor for k in b.torque_stiffness),
            )
            for b in spec.bushings
        ),
    )


@pytest.fixture(scope="module")
def envelope(strut_spec, coarse) -> dict:
    """Ghosts: the strut with its bushings half and twice as stiff, swept on the same grid."""
    soft = mp.build_model(_scaled(strut_spec, 0.5))
    stiff = mp.build_model(_scaled(strut_spec, 2.0))
    return {
        "soft": mp.sweep(soft, coarse.travel),
        "stiff": (stiff, mp.sweep(stiff, coarse.travel)),
    }


def _recorded(model, result, **kw) -> tuple[v.SceneRecorder, meshcat.animation.Animation]:
    rec = v.SceneRecorder()
    anim = v.show_sweep(meshcat.Visualizer(window=rec), model, result, **kw)
    return rec, anim


def _clip(anim, path: str):
    return anim.clips[meshcat.path.Path(("meshcat", *path.split("/")))]


@pytest.fixture(scope="module")
def browser():
    require_browser()
    with chromium() as b:
        yield b


# ----------------------------------------------------------------------------- scene


@pytest.mark.parametrize("mode", ["compliant", "kinematic"])
def test_scene_has_a_node_for_every_element(strut_spec, mode):
    sm = mp.build_model(strut_spec, mode=mode)
    res = mp.sweep(sm, mp.travel_grid("-20:20:20"))
    rec, _ = _recorded(sm, res)
    drawn = set(rec.paths)
    base = "/meshcat/suspension"
    for link in strut_spec.links:
        for i in range(len(link.visuals)):
            assert f"{base}/links/{link.name}/{i}" in drawn
    for hp in strut_spec.hardpoints:
        assert f"{base}/hardpoints/{hp.name}/point" in drawn
        assert f"{base}/hardpoints/{hp.name}/label" in drawn
    for b in strut_spec.bushings:
        assert f"{base}/bushings/{b.name}/sleeve" in drawn
    for s in strut_spec.springs:
        assert f"{base}/springs/{s.name}" in drawn
    assert f"{base}/ball_joints/B" in drawn  # the spherical tree joint
    closures = {"H"} | ({"kinematic_C"} if mode == "kinematic" else set())
    for c in closures:
        assert f"{base}/closures/{c}" in drawn
    for node in ("steer_axis", "spin_axis", "ground/slab"):
        assert f"{base}/{node}" in drawn
    # every node of node_paths has a transform, and nothing else does
    assert set(v.frame_transforms(sm, None, sm.q0)) == set(v.node_paths(sm))


def test_cylinders_turned_from_y_to_z(strut):
    """URDF cylinders run along z, meshcat's along y: the visual's node turns y onto z."""
    rec = v.SceneRecorder()
    v.build_scene(meshcat.Visualizer(window=rec), strut)
    visual = strut.spec.link("wheel").visuals[0]  # rpy = (pi/2, 0, 0): axis along -y
    node = find_node(rec.tree, ["meshcat", "suspension", "links", "wheel", "0"])
    m = np.array(umsgpack.unpackb(node.transform)["matrix"]).reshape(4, 4).T
    axis_world = m[:3, :3] @ [0.0, 1.0, 0.0]  # meshcat's cylinder axis
    expected = pin.rpy.rpyToMatrix(*visual.rpy) @ [0.0, 0.0, 1.0]
    np.testing.assert_allclose(axis_world, expected, atol=1e-12)


# ----------------------------------------------------------------------------- transforms


@pytest.mark.parametrize("i", [0, 8, 17])
def test_frame_transforms_equal_pinocchio_placements(strut, coarse, i):
    q = coarse.q[i]
    data = strut.model.createData()
    pin.forwardKinematics(strut.model, data, q)
    got = v.frame_transforms(strut, strut.model.createData(), q)
    spec = strut.spec
    for link in spec.links:
        j, m = strut.link_frames[link.name]
        np.testing.assert_allclose(
            got[f"suspension/links/{link.name}"], (data.oMi[j] * m).homogeneous, atol=1e-12
        )

    def world(link, xyz, rpy=(0.0, 0.0, 0.0)) -> pin.SE3:
        j, m = strut.link_frames[link]
        local = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.asarray(xyz, float))
        return data.oMi[j] * m * local

    for hp in spec.hardpoints:
        t = got[f"suspension/hardpoints/{hp.name}"]
        np.testing.assert_allclose(t[:3, 3], world(hp.link, hp.xyz).translation, atol=1e-12)
        np.testing.assert_allclose(t[:3, :3], np.eye(3), atol=0)
    for b in spec.bushings:
        fa = spec.frame(b.frame_a)
        np.testing.assert_allclose(
            got[f"suspension/bushings/{b.name}"],
            world(fa.link, fa.xyz, fa.rpy).homogeneous,
            atol=1e-12,
        )
    (s,) = spec.springs
    a, b = world(s.link_a, s.point_a).translation, world(s.link_b, s.point_b).translation
    t = got["suspension/springs/spring"]
    np.testing.assert_allclose(t[:3, 3], a, atol=1e-12)
    np.testing.assert_allclose(t[:3, 2], b - a, atol=1e-12)  # local z, scaled, ends at seat B
    assert np.linalg.norm(t[:3, 2]) == pytest.approx(coarse.values["spring_length"][i], rel=1e-9)
    # ground: at the lowest point of the tyre circle
    w = strut.wheel_centre
    centre = data.oMi[w.joint].act(w.placement.translation)
    spin = data.oMi[w.joint].rotation @ strut.spin_axis
    e1 = np.cross(spin, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(spin, e1)
    phi = np.linspace(0, 2 * np.pi, 200001)
    rim_z = centre[2] + strut.tyre_radius * (np.cos(phi) * e1[2] + np.sin(phi) * e2[2])
    assert got["suspension/ground"][2, 3] == pytest.approx(rim_z.min(), abs=1e-9)
    # steer axis: through the lower and upper points, from the ground up
    st = got["suspension/steer_axis"]
    lo = world(spec.steer_axis.lower_link, spec.steer_axis.lower_xyz).translation
    up = world(spec.steer_axis.upper_link, spec.steer_axis.upper_xyz).translation
    d = st[:3, 2] / np.linalg.norm(st[:3, 2])
    np.testing.assert_allclose(d, (up - lo) / np.linalg.norm(up - lo), atol=1e-12)
    assert np.linalg.norm(np.cross(lo - st[:3, 3], d)) < 1e-12
    assert st[2, 3] == pytest.approx(got["suspension/ground"][2, 3], abs=1e-12)
    # spin axis along the spin axis, through the wheel centre
    sp = got["suspension/spin_axis"]
    np.testing.assert_allclose(sp[:3, 2] / np.linalg.norm(sp[:3, 2]), spin, atol=1e-12)
    assert np.linalg.norm(np.cross(centre - sp[:3, 3], spin)) < 1e-12


def test_frame_transforms_rejects_a_wrong_q(strut):
    with pytest.raises(ViewerError, match=r"q has shape \(3,\)"):
        v.frame_transforms(strut, None, np.zeros(3))


# ----------------------------------------------------------------------------- animation


def _track(clip, name: str):
    return clip.tracks[name]


def test_one_animation_frame_per_travel_position(strut, coarse):
    rec, anim = _recorded(strut, coarse, fps=12.5)
    n = coarse.travel.size
    moving = {p for p, t in v.sweep_transforms(strut, coarse).items() if np.ptp(t, axis=0).max()}
    assert {"suspension/links/knuckle", "suspension/springs/spring"} <= moving
    assert "suspension/links/chassis" not in moving  # fixed: placed, not animated
    assert len(anim.clips) == len(moving)
    for path in moving:
        clip = _clip(anim, path)
        assert clip.fps == 12.5
        for track in clip.tracks.values():
            assert track.frames == list(range(n))  # frame i = position i
    # the animation is the last command recorded, and loads paused
    cmd = umsgpack.unpackb(rec.commands()[-1])
    assert cmd["type"] == "set_animation" and cmd["options"]["play"] is False


def test_animated_poses_match_the_sweep(strut, coarse):
    _, anim = _recorded(strut, coarse)
    ref = v.sweep_transforms(strut, coarse)
    for path in ("suspension/links/knuckle", "suspension/links/wheel"):
        clip = _clip(anim, path)
        for i in (0, 9, coarse.travel.size - 1):
            pos = _track(clip, "position").values[i]
            x, y, z, w = _track(clip, "quaternion").values[i]
            np.testing.assert_allclose(pos, ref[path][i][:3, 3], atol=1e-12)
            rot = pin.Quaternion(w, x, y, z).toRotationMatrix()
            np.testing.assert_allclose(rot, ref[path][i][:3, :3], atol=1e-9)


def test_helix_length_follows_the_spring_length(strut, coarse):
    _, anim = _recorded(strut, coarse)
    clip = _clip(anim, "suspension/springs/spring")
    scale = np.array(_track(clip, "scale").values)
    np.testing.assert_allclose(scale[:, :2], 1.0, atol=1e-12)  # coil radius unchanged
    np.testing.assert_allclose(scale[:, 2], coarse.values["spring_length"], rtol=1e-9)
    assert np.ptp(scale[:, 2]) > 0.1  # it does move: 160 mm over the travel


def test_ghost_wheels_follow_their_own_sweeps(strut, coarse, envelope):
    ghosts = dict(envelope, raw=envelope["soft"].q)  # a bare (n, nq) array works too
    rec, anim = _recorded(strut, coarse, ghosts=ghosts)
    nominal = v.sweep_transforms(strut, coarse)["suspension/links/wheel"]
    for name in ghosts:
        assert f"/meshcat/suspension/ghosts/{name}" in rec.paths
    stiff_model, stiff = envelope["stiff"]
    for name, sm, res in (
        ("soft", strut, envelope["soft"]),
        ("stiff", stiff_model, stiff),
        ("raw", strut, envelope["soft"]),
    ):
        clip = _clip(anim, f"suspension/ghosts/{name}")
        pos = np.array(_track(clip, "position").values)
        assert len(pos) == coarse.travel.size
        wheel = v.sweep_transforms(sm, res)["suspension/links/wheel"]
        np.testing.assert_allclose(pos, wheel[:, :3, 3], atol=1e-12)
        assert np.abs(pos - nominal[:, :3, 3]).max() > 1e-5  # bushings do matter
    # magnified deviations: the relative placement's twist times ten
    big = v.ghost_transforms(strut, coarse, {"soft": envelope["soft"]}, scale=10.0)
    true = v.ghost_transforms(strut, coarse, {"soft": envelope["soft"]})
    for i in range(coarse.travel.size):
        nom = pin.SE3(nominal[i])
        xi = pin.log6(nom.actInv(pin.SE3(true["suspension/ghosts/soft"][i]))).vector
        xi_big = pin.log6(nom.actInv(pin.SE3(big["suspension/ghosts/soft"][i]))).vector
        np.testing.assert_allclose(xi_big, 10.0 * xi, rtol=1e-9, atol=1e-12)


def test_bad_arguments_raise_model_errors(strut, coarse, envelope, tmp_path, strut_spec):
    empty = dataclasses.replace(coarse, travel=coarse.travel[:0], q=coarse.q[:0])
    vis = meshcat.Visualizer(window=v.SceneRecorder())
    with pytest.raises(ViewerError, match="no travel positions"):
        v.animate_sweep(vis, strut, empty)
    with pytest.raises(ViewerError, match="no travel positions"):
        v.export_html(tmp_path / "e.html", strut, empty)
    with pytest.raises(ViewerError, match="fps = 0.0 must be a positive"):
        v.animate_sweep(vis, strut, coarse, fps=0)
    kin = mp.build_model(strut_spec, mode="kinematic")
    nk, nc = kin.model.nq, strut.model.nq
    with pytest.raises(ViewerError, match=rf"shape \(18, {nk}\), expected \(18, {nc}\)"):
        v.animate_sweep(vis, strut, mp.sweep(kin, coarse.travel))
    other = mp.sweep(strut, mp.travel_grid("-80:90:20"))
    with pytest.raises(ViewerError, match="ghost 'g': its sweep has other travel positions"):
        v.animate_sweep(vis, strut, coarse, ghosts={"g": other})
    with pytest.raises(ViewerError, match=rf"ghost 'g': configurations of shape \(9, {nc}\)"):
        v.animate_sweep(vis, strut, coarse, ghosts={"g": other.q})
    with pytest.raises(ViewerError, match="ghost scale = -1.0"):
        v.ghost_transforms(strut, coarse, envelope, scale=-1)
    with pytest.raises(ViewerError, match="is a directory"):
        v.export_html(tmp_path, strut, coarse)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ViewerError, match="cannot write the viewer page"):
        v.export_html(tmp_path / "file" / "v.html", strut, coarse)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # nothing half-written


# ----------------------------------------------------------------------------- static HTML


def _embedded(text: str) -> dict:
    m = re.search(r'<script type="application/json" id="sus-data">(.*?)</script>', text, re.S)
    return json.loads(m.group(1))


def test_package_exports_load_lazily_and_the_template_is_package_data():
    """``macpherson.viewer`` exports its public names from its four modules, importing meshcat
    only when one is used (so ``python -m macpherson.viewer.server`` is not imported twice);
    the page template is a file declared as package data."""
    code = (
        "import sys, macpherson.viewer as v\n"
        "assert 'meshcat' not in sys.modules and 'macpherson.viewer.server' not in sys.modules\n"
        "assert v.serve.__module__ == 'macpherson.viewer.server'\n"
        "assert all(getattr(v, n) is not None for n in v.__all__)\n"
        "v.no_such_name\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert run.returncode == 1
    assert "AttributeError: module 'macpherson.viewer' has no attribute 'no_such_name'" in (
        run.stderr
    )
    page = REPO / "macpherson" / "viewer" / "template.html"
    assert "${meshcat_js}" in page.read_text() and "${data}" in page.read_text()
    pyproject = (REPO / "pyproject.toml").read_text()
    assert '"macpherson.viewer" = ["template.html"]' in pyproject


def test_static_html_is_self_contained_and_holds_the_animation(strut, fine, tmp_path):
    t0 = time.perf_counter()
    path = v.export_html(tmp_path / "view.html", strut, fine)
    elapsed = time.perf_counter() - t0
    text = path.read_text(encoding="utf-8")
    n = fine.travel.size
    assert n == 171
    # nothing a browser would fetch: no external scripts, styles, images or frames
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:|//|ws)""", text, re.I)
    assert not re.search(r"<(link|iframe|img)\b", text, re.I)
    assert "new WebSocket" not in text.split("<script>", 2)[2]  # our code never connects
    assert "MeshCat.Viewer" in text and len(text) > 800_000  # the bundle is inline
    data = _embedded(text)
    assert data["n_frames"] == n and len(data["travel_mm"]) == n
    cmds = [umsgpack.unpackb(base64.b64decode(c)) for c in data["commands"]]
    anim = cmds[-1]
    assert anim["type"] == "set_animation"
    for a in anim["animations"]:
        for track in a["clip"]["tracks"]:
            assert [k["time"] for k in track["keys"]] == list(range(n))
    print(f"static HTML, {n} positions: {len(text) / 1e6:.2f} MB in {elapsed:.2f} s")
    assert elapsed < 10.0


def test_cli_writes_html_and_rejects_bad_options(tmp_path, capsys):
    out = tmp_path / "v.html"
    assert view_main(["view", "--travel=-80:90:10", "--fps", "10", "--html", str(out)]) == 0
    assert "18 frames" in capsys.readouterr().out
    assert _embedded(out.read_text())["fps"] == 10.0
    assert view_main(["view", "--travel=-5:5:5", "--html", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    for bad, msg in (("--fps=0", "fps '0' is not a positive"), ("--port=0", "not in 1..65535")):
        with pytest.raises(SystemExit):
            view_main(["view", bad])
        assert msg in capsys.readouterr().err
    # defaults: the sweep command's grid and model options
    import argparse

    p = argparse.ArgumentParser()
    add_view_parser(p.add_subparsers(dest="command"))
    args = p.parse_args(["view"])
    assert args.travel.size == 171 and args.fps == 30.0 and not args.kinematic
    assert args.html is None and not args.no_browser and args.port is None


def test_example_writes_html(tmp_path):
    out = tmp_path / "example.html"
    ns = runpy.run_path(str(REPO / "examples" / "view_sweep.py"))
    assert ns["main"]([str(out)]) == 0
    data = _embedded(out.read_text())
    assert data["n_frames"] == 171
    assert "bushings x0.7" in out.read_text()


# ----------------------------------------------------------------------------- browser


def _canvas_check(img: np.ndarray) -> dict:
    stats = pixel_stats(img, background=BACKGROUND)
    assert stats["foreground"] > 0.03, stats  # the suspension covers a good part of the view
    assert stats["colours"] >= 5, stats  # arms, strut, wheel, bushings, ground...
    assert stats["std"] > 10.0, stats
    return stats


def _scene_pose(browser, path: str) -> tuple[list, list]:
    parts = json.dumps(["meshcat", *path.split("/")])
    return browser.js(
        f"var o = viewer.scene_tree.find({parts}).object;"
        "return [o.position.toArray(), o.scale.toArray()];"
    )


@pytest.mark.slow
@pytest.mark.browser
@needs_browser
def test_static_html_renders_offline_in_chromium(browser, strut, fine, tmp_path):
    path = v.export_html(tmp_path / "view.html", strut, fine)
    n = fine.travel.size
    browser.get(path.as_uri())
    browser.wait_for("window.suspensionViewer && window.suspensionViewer.ready")
    browser.next_frames(3)
    # (a) not blank
    first = browser.screenshot(ARTIFACTS / "static_first_frame.png")
    _canvas_check(first)
    canvas0 = browser.canvas()
    _canvas_check(canvas0)
    # offline: the page asked for nothing but itself (and data: URLs)
    urls = browser.requested_urls()
    assert urls and all(u.startswith(("file:", "data:")) for u in urls), urls
    assert browser.console_errors() == []
    # (c) one frame per travel position, read from the page
    info = browser.js(
        "var a = viewer.animator; return {n: suspensionViewer.nFrames, fps: suspensionViewer.fps,"
        " duration: a.duration, actions: a.actions.length,"
        " keys: a.actions.map(x => x.getClip().tracks.map(t => t.times.length))};"
    )
    assert info["n"] == n and info["actions"] > 0
    assert round(info["duration"] * info["fps"]) == n - 1
    assert {k for ks in info["keys"] for k in ks} == {n}
    # (d) the last frame is drawn elsewhere than the first, as the sweep says
    ref = v.sweep_transforms(strut, fine)
    for i, name in ((0, "first"), (n - 1, "last")):
        browser.js(f"suspensionViewer.seek({i});")
        browser.next_frames(3)
        assert browser.js("return suspensionViewer.frame();") == i
        pos, _ = _scene_pose(browser, "suspension/links/wheel")
        np.testing.assert_allclose(pos, ref["suspension/links/wheel"][i][:3, 3], atol=1e-6)
        _, scale = _scene_pose(browser, "suspension/springs/spring")
        assert scale[2] == pytest.approx(fine.values["spring_length"][i], rel=1e-6)
        if i:
            browser.screenshot(ARTIFACTS / f"static_{name}_frame.png")
            last = browser.canvas()
    assert changed_fraction(canvas0, last) > 0.005
    shown = browser.js("return document.getElementById('sus-values').rows[0].cells[1].textContent")
    assert float(shown) == pytest.approx(90.0)  # the overlay shows the travel of the frame


def _perf(webview: str, method: str, **params) -> dict:
    """One chromedriver performance-log entry."""
    message = {"message": {"method": method, "params": params}, "webview": webview}
    return {"level": "INFO", "message": json.dumps(message), "timestamp": 0}


def _sent(webview: str, url: str, frame: str, loader: str, kind: str = "Image") -> dict:
    return _perf(
        webview,
        "Network.requestWillBeSent",
        request={"url": url},
        frameId=frame,
        loaderId=loader,
        type=kind,
        documentURL=url,
    )


class _FakeDriver:
    """A chromedriver whose performance log is what Debian's Chromium 150 writes: the
    start-up tab keeps loading chrome://new-tab-page while the page is open elsewhere."""

    START, PAGE, PAGE_URL = "START0", "PAGE1", "file:///tmp/view%5B1%5D.html"

    def __init__(self):
        self.window_handles = [self.START]
        self.current_window_handle = self.START
        self.switch_to = self
        self.pending = [_sent(self.START, "chrome://new-tab-page/", self.START, "S0", "Document")]

    def new_window(self, kind):
        self.window_handles.append(self.PAGE)
        self.current_window_handle = self.PAGE

    def window(self, handle):
        self.current_window_handle = handle

    def close(self):
        self.window_handles.remove(self.current_window_handle)

    def get(self, url):
        tab = self.current_window_handle
        url = url.replace("%5B", "[").replace("%5D", "]")  # Chromium decodes some of it
        self.pending += [
            _sent(self.START, "chrome://new-tab-page/strings.m.js", self.START, "S0"),
            _sent(tab, "chrome://new-tab-page/", tab, "B0", "Document"),  # before the page
            _sent(tab, url, tab, "P1", "Document"),
            _sent(tab, "chrome://new-tab-page/late.js", tab, "B0", "Script"),  # late, not ours
            _perf(tab, "Page.frameAttached", frameId="CHILD", parentFrameId=tab),
            _sent(tab, "http://cdn.example/three.js", tab, "P1", "Script"),
            _sent(tab, "https://ads.example/frame.html", "CHILD", "C1", "Document"),
            _sent(tab, "chrome://new-tab-page/other-frame", "OTHER", "O1"),
            _perf(tab, "Network.webSocketCreated", requestId="9", url="ws://evil.example/"),
            _sent(self.START, "chrome://new-tab-page/icons.svg", self.START, "S0"),
        ]

    def get_log(self, kind):
        assert kind == "performance"
        out, self.pending = self.pending, []
        return out


def test_requested_urls_are_the_pages_own_not_the_start_tabs():
    browser = Browser(_FakeDriver())
    browser.get(_FakeDriver.PAGE_URL)
    assert browser.requested_urls() == [
        "file:///tmp/view[1].html",
        "http://cdn.example/three.js",
        "https://ads.example/frame.html",
        "ws://evil.example/",
    ]
    assert browser.driver.window_handles == [_FakeDriver.START, _FakeDriver.PAGE]
    log = [_sent("PAGE1", "file:///tmp/view.html", "PAGE1", "P1", "Document")]
    assert page_requests(log, "PAGE1", "file:///tmp/view.html") == ["file:///tmp/view.html"]
    with pytest.raises(AssertionError, match=r"file:///tmp/other.html was not loaded in tab"):
        page_requests(log, "PAGE1", "file:///tmp/other.html")  # never a silent pass


def test_browser_tests_fail_in_ci_without_the_browser(monkeypatch):
    from .. import browser as harness

    monkeypatch.setattr(harness, "CHROMEDRIVER", "/nonexistent/chromedriver")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match=r"CI='true' and .*chromedriver is absent"):
        require_browser()
    monkeypatch.setenv("CI", "")
    with pytest.raises(pytest.skip.Exception, match=r"chromedriver is absent"):
        require_browser()


@pytest.mark.browser
@needs_browser
def test_requested_urls_catch_the_pages_request_not_another_tabs(browser, tmp_path):
    noise = tmp_path / "noise.html"
    noise.write_text(
        "<script>var n = 0; setInterval(function () {"
        " new Image().src = 'http://127.0.0.1:9/noise-' + n++; }, 10);</script>"
    )
    page = tmp_path / "page.html"
    page.write_text('<p>page</p><img src="http://127.0.0.1:9/deliberate.png">')
    driver = browser.driver
    here = driver.current_window_handle
    driver.switch_to.new_window("tab")
    other = driver.current_window_handle
    driver.get(noise.as_uri())
    sent = [browser.wait_for("n > 2 && n")]
    driver.switch_to.window(here)
    try:
        browser.get(page.as_uri())
        page_tab = driver.current_window_handle
        browser.wait_for("document.readyState === 'complete'")
        time.sleep(0.3)
        urls = browser.requested_urls()
    finally:
        driver.switch_to.window(other)
        sent.append(browser.js("return n;"))
        driver.close()
        driver.switch_to.window(page_tab)
    assert sent[1] > sent[0]  # the other tab kept sending while the page was open
    assert urls == [page.as_uri(), "http://127.0.0.1:9/deliberate.png"]


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as fh:
            for line in fh.readlines()[1:]:
                local, _, state = line.split()[1:4]
                addr, _, p = local.partition(":")
                if state == "0A" and int(p, 16) == port:
                    out.append(addr)
    return out


@pytest.mark.slow
@pytest.mark.browser
@needs_browser
def test_live_viewer_in_chromium(browser, strut, coarse):
    n = coarse.travel.size
    with v.LiveViewer(strut, coarse, fps=10) as live:
        m = re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", live.url)
        assert m, live.url
        assert _listening(int(m.group(1))) == ["0100007F"]  # 127.0.0.1 only
        zmq_port = int(re.fullmatch(r"tcp://127\.0\.0\.1:(\d+)", live.zmq_url).group(1))
        assert _listening(zmq_port) == ["0100007F"]
        pid = live.pid
        browser.get(live.url)
        browser.wait_for(
            "window.viewer && viewer.animator.actions.length > 0 && "
            "Object.keys(viewer.scene_tree.find(['meshcat','suspension','links']).children)"
            ".length > 5"
        )
        browser.next_frames(5)
        browser.screenshot(ARTIFACTS / "live_first_frame.png")
        canvas0 = browser.canvas()
        _canvas_check(canvas0)
        keys = browser.js(
            "return viewer.animator.actions.map(x => x.getClip().tracks.map(t => t.times.length))"
        )
        assert {k for ks in keys for k in ks} == {n}
        browser.js(f"var a = viewer.animator; a.play(); a.pause(); a.seek({(n - 1) / 10});")
        browser.next_frames(3)
        browser.screenshot(ARTIFACTS / "live_last_frame.png")
        assert changed_fraction(canvas0, browser.canvas()) > 0.005
        # meshcat's own static export of the live scene carries the animation too
        blobs = re.findall(
            r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)',
            live.vis.static_html(),
        )
        types = [umsgpack.unpackb(base64.b64decode(b))["type"] for b in blobs]
        assert "set_animation" in types
    assert live.process.returncode is not None
    assert not os.path.exists(f"/proc/{pid}")  # ended and reaped


def test_live_viewer_reports_a_busy_port(strut, coarse):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ViewerError, match=rf"did not start on 127.0.0.1:{port}: .*in use"):
            v.LiveViewer(strut, coarse, port=port)


@pytest.mark.slow
def test_serve_stops_on_ctrl_c_and_leaves_no_server(tmp_path):
    code, out, err, servers = serve_until_ctrl_c(
        ["view", "--no-browser", "--travel=-80:90:20", "--kinematic"],
        tmp_path,
        name="macpherson view",
    )
    assert code == 130, err  # Ctrl-C is an interrupt (SIGTERM/SIGHUP: 0, stopped)
    assert "stopped" in out
    assert err.strip().splitlines()[-1] == "macpherson view: interrupted", err
    assert "Traceback" not in err
    assert not any(os.path.exists(f"/proc/{p}") for p in servers)
