"""Ontology, SceneGraph, PoseSpace and sampler: schema errors, collapse, property tests."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _scenes import camera_pose, thesis_camera
from bpcsp.constraints import Ontology, SceneGraph
from bpcsp.errors import InputError
from bpcsp.geometry import Pose, PoseArray

from bpcsp.units import INCH


@pytest.fixture(scope="module")
def onto():
    return Ontology.load()


@pytest.fixture(scope="module")
def view():
    return thesis_camera(), camera_pose()


def test_residential_ontology_has_the_thesis_relations(onto):
    outlet = onto["outlet"]
    h = outlet.relation("height_above")
    assert h.value == pytest.approx(12 * INCH) and h.tolerance == pytest.approx(1 * INCH)
    assert outlet.relation("on").other == "wall"
    assert onto["light_switch"].relation("height_above").value == pytest.approx(48 * INCH)
    assert onto["wall"].relation("perpendicular_to").other == "floor"
    assert set(onto.targets()) >= {"outlet", "light_switch"}
    assert onto["outlet"].model().name == "outlet_cover"


@pytest.mark.parametrize("text, match", [
    ("name: x\nentities:\n  lamp:\n    kind: object\n    model: outlet_cover\n"
     "    colour: red\n", r"entities\.lamp\.colour: unknown key"),
    ("name: x\nentities:\n  lamp:\n    model: outlet_cover\n    relations:\n"
     "      - hangs_from: ceiling\n", r"entities\.lamp\.relations\[0\]: unknown relation"),
    ("name: x\nentities:\n  lamp:\n    model: outlet_cover\n    relations:\n"
     "      - height_above: {of: floor, value: 3 cubits}\n",
     r"entities\.lamp\.relations\[0\]\.height_above\.value: unknown unit"),
    ("name: x\nentities:\n  lamp:\n    model: outlet_cover\n    relations:\n"
     "      - on: ceiling\n", r"unknown entity 'ceiling'"),
    ("name: x\nentities:\n  lamp:\n    kind: object\n", r"entities\.lamp\.model: an object needs"),
])
def test_ontology_schema_errors_name_file_entity_key(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(InputError, match="bad.yaml") as info:
        Ontology.load(p)
    assert info.match(match)


def test_outlet_space_collapses_from_area_to_line(onto, view):
    cam, cib = view
    g = SceneGraph(onto, cam, cib)
    free_space = g.pose_space("outlet")
    assert free_space.free == ("x", "y", "yaw") and not free_space.empty
    assert free_space.fixed["z"] == pytest.approx(12 * INCH)
    area = free_space.sample()
    wall = Pose.from_euler([1.8, 0.1, 0.0], yaw=np.pi + np.radians(30))
    g.bind("wall", wall)
    line_space = g.pose_space("outlet")
    assert line_space.free == ("s",)
    line = line_space.sample()
    assert len(area) >= 5 * len(line) > 0
    # on the line: in the wall plane (front face at the cover's thickness), yaw = wall's
    n = wall.rotation.apply([1, 0, 0])
    np.testing.assert_allclose((line.xyz - wall.xyz) @ n, free_space.model.thickness, atol=1e-9)
    np.testing.assert_allclose(line.euler[:, 0], wall.euler[0], atol=1e-9)
    np.testing.assert_allclose(line.xyz[:, 2], 12 * INCH, atol=1e-12)
    g.unbind("wall")
    assert g.pose_space("outlet").free == ("x", "y", "yaw")


def test_empty_pose_space_is_an_answer_with_reason(onto, view):
    cam, cib = view
    g = SceneGraph(onto, cam, cib)
    g.bind("wall", Pose.from_euler([1.8, 0, 0], yaw=np.pi))
    ps = g.pose_space("light_switch")     # 48 in is above the 15°-down camera's view
    assert ps.empty and "48 in" in ps.reason
    assert len(ps.sample()) == 0


def test_camera_looking_at_the_ceiling_sees_no_outlet(onto):
    from bpcsp.geometry import CAMERA_OPTICAL_IN_LINK

    cam = thesis_camera()
    link = Pose.from_euler([0, 0, 0.5], pitch=-np.radians(80))      # nose 80° up
    up = link.compose(CAMERA_OPTICAL_IN_LINK)
    assert up.rotation.apply([0, 0, 1])[2] > 0.98                    # optical axis up
    ps = SceneGraph(onto, cam, up).pose_space("outlet")
    assert ps.empty and "12 in" in ps.reason


def test_binding_an_outlet_implies_its_wall(onto, view):
    cam, cib = view
    g = SceneGraph(onto, cam, cib)
    outlet = Pose.from_euler([1.7, 0.2, 12 * INCH], yaw=np.pi + 0.3)
    g.bind("outlet", outlet)
    wall = g.bound("wall")
    assert wall is not None and g.is_implied("wall")
    assert wall.xyz[2] == 0 and wall.euler[0] == pytest.approx(outlet.euler[0])
    g.unbind("outlet")
    assert g.bound("wall") is None


@settings(max_examples=25, deadline=None)
@given(st.floats(1.2, 2.6), st.floats(-40, 40), st.floats(-0.3, 0.3))
def test_every_sample_passes_check(onto, view, dist, angle, lateral):
    cam, cib = view
    g = SceneGraph(onto, cam, cib)
    s = g.pose_space("outlet").sample(fraction=1.0)
    assert len(s) and g.pose_space("outlet").check(s).ok.all()
    g.bind("wall", Pose.from_euler([cib.xyz[0] + dist, lateral, 0],
                                   yaw=np.pi + np.radians(angle)))
    ps = g.pose_space("outlet")
    line = ps.sample()
    assert len(line) and ps.check(line).ok.all()


@pytest.mark.parametrize("change, relation", [
    ({"dz": 0.2}, "height_above"),
    ({"pitch": 0.3}, "upright"),
    ({"yaw": np.pi}, "faces"),
    ({"dn": 0.2}, "on(wall)"),
])
def test_pose_breaking_one_relation_fails_naming_it(onto, view, change, relation):
    cam, cib = view
    g = SceneGraph(onto, cam, cib)
    wall = Pose.from_euler([1.8, 0.0, 0.0], yaw=np.pi)
    g.bind("wall", wall)
    ps = g.pose_space("outlet")
    good = ps.sample()[len(ps.sample()) // 2]
    assert ps.check(PoseArray.from_poses([good])).ok[0]
    xyz = good.xyz.copy()
    xyz[2] += change.get("dz", 0.0)
    xyz[0] -= change.get("dn", 0.0)
    yaw, pitch, roll = good.euler
    bad = Pose.from_euler(xyz, yaw=yaw + change.get("yaw", 0.0),
                          pitch=pitch + change.get("pitch", 0.0), roll=roll)
    res = ps.check(PoseArray.from_poses([bad]))
    assert not res.ok[0]
    assert relation in res.failed[0] and relation in res.reasons[0]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), far=st.floats(0.5, 4.0))
def test_line_space_in_closed_form_equals_the_convex_programs(seed, far):
    """A bound wall's pose space is an interval: its closed-form bounds and Chebyshev
    centre equal cvxpy's (the programs the plane case still solves)."""
    from bpcsp.constraints._pose_space import _Interval, _Programs

    rng = np.random.default_rng(seed)
    A = rng.normal(size=(5, 1))
    ang = rng.uniform(0, 2 * np.pi)
    vals = dict(A=A, b=rng.normal(size=5) + 1.0, norms=np.abs(A[:, 0]), a=rng.normal(size=2),
                d=np.array([[np.cos(ang)], [np.sin(ang)]]), c=rng.normal(size=2), far=far)
    ref, fast = _Programs(1, 5), _Interval()
    ref.set(**vals)
    fast.set(**vals)
    for which in ("centre", ("min", 0), ("max", 0)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            r = ref.solve(which)
        if any("inaccurate" in str(w.message) for w in caught):
            continue                      # the reference itself is unsure here
        f = fast.solve(which)
        if r is None or f is None:
            # both empty, or the solver's marginal case: a radius of ~0
            assert (r is None or r[1] < 1e-6) and (f is None or f[1] < 1e-6)
            continue
        if which == "centre":
            assert f[1] == pytest.approx(r[1], abs=1e-5)
        else:
            assert f[0][0] == pytest.approx(r[0][0], abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), far=st.floats(0.5, 4.0))
def test_plane_space_in_closed_form_equals_the_convex_programs(seed, far):
    """The unbound plane's domain (half-planes and the range circle): the closed-form
    bounds and Chebyshev centre equal cvxpy's."""
    from bpcsp.constraints._pose_space import _Polygon, _Programs

    rng = np.random.default_rng(seed)
    A = rng.normal(size=(5, 2))
    vals = dict(A=A, b=rng.normal(size=5) + 1.0, norms=np.linalg.norm(A, axis=1),
                a=np.zeros(2), d=np.eye(2), c=rng.normal(size=2), far=far)
    ref, fast = _Programs(2, 5), _Polygon(5)
    ref.set(**vals)
    fast.set(**vals)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = ref.solve("centre")
    fc = fast.solve("centre")
    if any("inaccurate" in str(w.message) for w in caught):
        return                            # the reference itself is unsure here
    ref_empty, fast_empty = rc is None or rc[1] < 1e-6, fc is None or fc[1] < 1e-6
    if ref_empty or fast_empty:
        # both empty, or the marginal case of a sliver
        assert ref_empty == fast_empty or min(x[1] for x in (rc, fc) if x) < 1e-4
        return
    assert fc[1] == pytest.approx(rc[1], abs=1e-6)
    for which in (("min", 0), ("max", 0), ("min", 1), ("max", 1)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = ref.solve(which)
        f = fast.solve(which)
        assert f[0][which[1]] == pytest.approx(r[0][which[1]], abs=1e-6)
