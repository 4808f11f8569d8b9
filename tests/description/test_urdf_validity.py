"""Every bundled URDF is a valid URDF for a second, independent reader (yourdfpy): it loads,
passes yourdfpy's validation, forms one tree, and yourdfpy sees the same links and joints
(names, types, parents, children, origins, axes) as our parser. The ``sus:`` extension
elements are ignored by a plain URDF reader, as they must be."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import macpherson as mp

from ..conftest import URDFS

yourdfpy = pytest.importorskip(
    "yourdfpy",
    reason="yourdfpy is not installed (pip install yourdfpy): the second URDF reader",
)

#: Our tree-joint type -> the URDF type it is written as (a ball joint is a floating joint
#: with sus:joint_type spherical, which a plain reader does not see).
URDF_TYPE = {"spherical": "floating"}


@pytest.fixture(scope="module", params=URDFS, ids=[p.stem for p in URDFS])
def both(request):
    path = request.param
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    return path, urdf, mp.load_spec(path)


def test_yourdfpy_validates(both):
    path, urdf, _ = both
    assert urdf.validate(), f"{path.name}: yourdfpy validation errors: {urdf.errors}"


def test_same_links_and_joints(both):
    path, urdf, spec = both
    assert urdf.robot.name == spec.name
    assert [lk.name for lk in urdf.robot.links] == [lk.name for lk in spec.links]
    assert [j.name for j in urdf.robot.joints] == [j.name for j in spec.joints]
    assert set(urdf.link_map) == {lk.name for lk in spec.links}
    assert set(urdf.joint_map) == {j.name for j in spec.joints}


def test_same_tree(both):
    path, urdf, spec = both
    children = [j.child for j in urdf.robot.joints]
    assert len(children) == len(set(children)), f"{path.name}: a link with two parents"
    roots = [lk.name for lk in urdf.robot.links if lk.name not in children]
    assert roots == [spec.root]
    for j in spec.joints:
        y = urdf.joint_map[j.name]
        assert (y.type, y.parent, y.child) == (URDF_TYPE.get(j.type, j.type), j.parent, j.child)


def test_same_origins_and_axes(both):
    _, urdf, spec = both
    for j in spec.joints:
        y = urdf.joint_map[j.name]
        origin = np.eye(4) if y.origin is None else np.asarray(y.origin, float)
        ours = np.eye(4)
        ours[:3, :3] = pin.rpy.rpyToMatrix(*j.rpy)
        ours[:3, 3] = j.xyz
        assert np.allclose(origin, ours, atol=1e-12), j.name
        if j.type in ("revolute", "continuous", "prismatic"):
            axis = np.asarray(y.axis, float)
            assert np.allclose(axis / np.linalg.norm(axis), j.axis, atol=1e-12), j.name


def test_same_visuals(both):
    """Our parser keeps the primitive shapes (meshes are not drawn by our viewer)."""
    _, urdf, spec = both
    for lk in spec.links:
        shapes = [v for v in urdf.link_map[lk.name].visuals if v.geometry.mesh is None]
        assert len(shapes) == len(lk.visuals), lk.name
        for v, ours in zip(shapes, lk.visuals, strict=True):
            g = v.geometry
            kind = next(k for k in ("box", "cylinder", "sphere") if getattr(g, k) is not None)
            assert kind == ours.kind, lk.name
