"""What the camera sees of a model: the ``bevel`` and ``outline_band`` fields, the
silhouette the refinement fits (:func:`bpcsp.engine.visible_outline`), and the unbound
range they fix (ground truth from bpcsp.synth)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bpcsp.detectors import Detector
from bpcsp.detectors.priming import Target, get_target
from bpcsp.engine import front_face_points, project_params, visible_outline
from bpcsp.errors import InputError
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.model import MAX_OUTLINE_BAND, ObjectModel
from bpcsp.synth import default_camera, make_scene, render_scene
from bpcsp.units import INCH

MM = 0.001


def rect(**extra):
    return {"name": "plate", "rectangle": {"width": "3 in", "height": "4.75 in", "at": "back"},
            "thickness": "6 mm", **extra}


# ---------------------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------------------

def test_bundled_outlet_declares_what_the_camera_sees():
    m = ObjectModel.load("outlet_cover")
    assert m.bevel == pytest.approx(4 * MM)
    # edge order of a rectangle: top, right, bottom, left
    np.testing.assert_allclose(m.outline_band, [-2 * MM, 1 * MM, 4 * MM, 1 * MM])
    # the rectangle itself stays the model: 3 in x 4.75 in, 6 mm behind the front face
    np.testing.assert_allclose(m.size[1:], [3 * INCH, 4.75 * INCH], atol=1e-12)
    np.testing.assert_allclose(m.points[:, 0], -6 * MM)
    top, bottom = m.outline_points[:, 2].max(), m.outline_points[:, 2].min()
    assert top == pytest.approx(2.375 * INCH - 2 * MM)
    assert bottom == pytest.approx(-2.375 * INCH - 4 * MM)
    assert np.ptp(m.outline_points[:, 1]) == pytest.approx(3 * INCH + 2 * MM)


def test_model_without_the_fields_fits_its_own_points():
    m = ObjectModel.from_dict(rect())
    assert m.bevel == 0.0 and m.outline_band is None
    assert m.outline_points is m.points
    pts, edges = visible_outline(m, default_camera(), Pose.identity(),
                                 np.array([[2.0, 0.0, 0.3, np.pi]]))
    assert pts is m.points and edges is m.edges


length_mm = st.floats(-20.0, 20.0, allow_nan=False).map(lambda v: round(v, 3))
unit = st.sampled_from([("mm", 1.0), ("cm", 10.0), ("in", 25.4)])


@settings(max_examples=60, deadline=None)
@given(top=length_mm, bottom=length_mm, left=length_mm, right=length_mm, u=unit)
def test_outline_band_moves_each_side_outward(top, bottom, left, right, u):
    name, per = u
    band = {k: f"{v / per!r} {name}" for k, v in
            (("top", top), ("bottom", bottom), ("left", left), ("right", right))}
    m = ObjectModel.from_dict(rect(outline_band=band))
    o, p = m.outline_points, m.points
    np.testing.assert_allclose(o[:, 0], p[:, 0])                 # in the outline's plane
    names = m.point_names
    tl, br = o[names.index("top_left")], o[names.index("bottom_right")]
    tl0, br0 = p[names.index("top_left")], p[names.index("bottom_right")]
    np.testing.assert_allclose([tl[2] - tl0[2], br0[2] - br[2], tl0[1] - tl[1], br[1] - br0[1]],
                               np.array([top, bottom, left, right]) * MM, atol=1e-12)
    np.testing.assert_allclose(m.outline_band, np.array([top, right, bottom, left]) * MM,
                               atol=1e-12)


def test_sides_is_left_and_right():
    a = ObjectModel.from_dict(rect(outline_band={"sides": "1 mm", "bottom": "2 mm"}))
    b = ObjectModel.from_dict(rect(outline_band={"left": "1 mm", "right": "1 mm",
                                                 "bottom": "2 mm"}))
    np.testing.assert_array_equal(a.outline_points, b.outline_points)


@pytest.mark.parametrize("extra, field", [
    ({"outline_band": {"upper": "1 mm"}}, "outline_band.upper"),
    ({"outline_band": {"top": "1 kg"}}, "outline_band.top"),
    ({"outline_band": {"top": f"{MAX_OUTLINE_BAND * 1000 + 1} mm"}}, "outline_band.top"),
    ({"outline_band": {"sides": "1 mm", "left": "1 mm"}}, "outline_band.sides"),
    ({"outline_band": "2 mm"}, "outline_band"),
    ({"outline_band": {}}, "outline_band"),
    ({"outline_band": {"sides": "-40 mm"}}, "outline_band"),        # nothing left
    ({"bevel": "-1 mm"}, "bevel"),
    ({"bevel": "40 mm"}, "bevel"),                                   # no flat face left
    ({"bevel": "4 qq"}, "bevel"),
])
def test_bad_fields_name_themselves(extra, field):
    with pytest.raises(InputError) as err:
        ObjectModel.from_dict(rect(**extra), source="plate.yaml")
    assert err.value.field == field


def test_bevel_needs_the_outline_at_the_wall():
    d = rect(bevel="4 mm")
    d["rectangle"] = {"width": "3 in", "height": "4.75 in"}           # at: front
    with pytest.raises(InputError) as err:
        ObjectModel.from_dict(d)
    assert err.value.field == "bevel"


def test_outline_band_needs_a_rectangle():
    with pytest.raises(InputError) as err:
        ObjectModel.from_dict({"name": "tri", "points": [[0, 0, 0], [0, 0.1, 0], [0, 0, 0.1]],
                               "edges": [[0, 1], [1, 2], [2, 0]], "units": "m",
                               "outline_band": {"top": "1 mm"}})
    assert err.value.field == "outline_band"


def test_model_yaml_file_round_trip(tmp_path):
    path = tmp_path / "plate.yaml"
    path.write_text("name: plate\nunits: in\nrectangle: {width: 3, height: 4.75, at: back}\n"
                    "thickness: 0.25\nbevel: 0.125\noutline_band: {bottom: 0.125, sides: 1 mm}\n")
    m = ObjectModel.load(path)
    assert m.thickness == pytest.approx(0.25 * INCH)
    assert m.bevel == pytest.approx(0.125 * INCH)
    np.testing.assert_allclose(m.outline_band, [0, 1 * MM, 0.125 * INCH, 1 * MM])


# ---------------------------------------------------------------------------------------
# the silhouette
# ---------------------------------------------------------------------------------------

def _camera_and_plate(view_deg, distance=1.5):
    """A level camera (optical frame in base_link) looking along +X at a plate whose
    wall normal is turned ``view_deg`` from the line of sight."""
    cib = Pose.from_matrix(np.array([[0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0.3],
                                     [0, 0, 0, 1]], float))
    theta = np.array([[distance, 0.0, 0.3, np.pi + np.radians(view_deg)]])
    return cib, theta


def test_front_face_is_the_outline_inset_by_the_bevel():
    m = ObjectModel.from_dict(rect(bevel="4 mm"))
    f = front_face_points(m)
    np.testing.assert_allclose(f[:, 0], 0.0, atol=1e-15)             # the front face
    np.testing.assert_allclose(np.abs(f[:, 1:]), np.abs(m.points[:, 1:]) - 4 * MM)


@settings(max_examples=40, deadline=None)
@given(view=st.floats(-80.0, 80.0), distance=st.floats(1.0, 3.0))
def test_silhouette_is_the_outer_of_base_and_front_edge(view, distance):
    m = ObjectModel.from_dict(rect(bevel="4 mm"))
    cam = default_camera()
    cib, theta = _camera_and_plate(view, distance)
    pts, edges = visible_outline(m, cam, cib, theta)
    assert pts.shape == (1, 8, 3)
    uv_vis = project_params(cam, cib, pts[0], theta)[0]
    uv_base = project_params(cam, cib, m.points, theta)[0]
    uv_front = project_params(cam, cib, front_face_points(m), theta)[0]
    centre = uv_base.mean(0)
    for e, (i, j) in enumerate(m.edges):
        mids = [0.5 * (u[i] + u[j]) for u in (uv_base, uv_front)]
        d = uv_base[j] - uv_base[i]
        n = np.array([-d[1], d[0]])
        n *= np.sign(np.dot(mids[0] - centre, n))
        vis_mid = 0.5 * (uv_vis[edges[e, 0]] + uv_vis[edges[e, 1]])
        assert np.dot(vis_mid - centre, n) >= max(np.dot(mid - centre, n) for mid in mids) - 1e-9
    # square on the rim hides nothing: the silhouette is the outline at the wall;
    # past atan(bevel / thickness) = 34 degrees the far side is the front face's edge
    if abs(view) < 30:
        np.testing.assert_allclose(pts[0].reshape(4, 2, 3)[:, 0], m.points, atol=1e-15)
    if abs(view) > 40:
        assert np.sum(pts[0][:, 0] == 0.0) == 2                      # one edge: the front


# ---------------------------------------------------------------------------------------
# ground truth: the unbound range
# ---------------------------------------------------------------------------------------

def _range_errors(model, scenes):
    """Signed range error (m, along the horizontal line of sight) of the unbound search
    per scene; NaN where nothing is found within 10 cm."""
    kind = get_target("outlet").kind
    out = []
    for img, gt in scenes:
        cib = parse_camera_pose(gt["camera_pose"])
        truth = [np.array(o["xyz"]) for o in gt["objects"] if o["entity"] == "outlet"][0]
        det = Detector(Target("outlet", model, kind), default_camera(), cib, method="priming")
        found = [np.array(d.pose_base.xyz) for d in det.detect(img).detections]
        found = [x for x in found if np.linalg.norm(x - truth) < 0.10]
        if not found:
            out.append(np.nan)
            continue
        los = (truth - cib.xyz)[:2] / np.linalg.norm((truth - cib.xyz)[:2])
        out.append(float((found[0] - truth)[:2] @ los))
    return np.array(out)


@pytest.fixture(scope="module")
def sweep():
    # a seeded sweep the band's values were not chosen on (seed 41; the protocol sets
    # are seed 0): easy and decoy covers square on and at 45 degrees, 1.5 and 2.0 m
    return [render_scene(make_scene(s, a, d, 0, seed=41 + k))
            for k, (s, a, d) in enumerate((s, a, d) for s in ("easy", "decoy")
                                          for a in (0, 45) for d in (1.5, 2.0))]


def test_unbound_range_with_what_the_camera_sees(sweep):
    # the bundled model (bevel + outline band) against the same rectangle without them:
    # the plain rectangle fits the shadowed, rim-lit outline short (measured on this
    # sweep: median -3.2 cm, all 8 short by 2.6-4.0 cm); with the fields the median
    # error is within 1.5 cm (measured 0.5 cm, all 8 within 1 cm) and no cover is lost
    bundled = ObjectModel.load("outlet_cover")
    plain = dataclasses.replace(bundled, bevel=0.0, outline_band=None)
    err_b, err_p = _range_errors(bundled, sweep), _range_errors(plain, sweep)
    assert np.isfinite(err_b).sum() >= np.isfinite(err_p).sum() - 1
    assert np.isfinite(err_b).sum() >= 7
    assert np.nanmedian(np.abs(err_b)) <= 0.015, err_b
    assert np.nanmedian(err_p) < -0.02, err_p
    assert np.nanmedian(np.abs(err_b)) < 0.5 * np.nanmedian(np.abs(err_p))
