"""The coarse-to-fine wall search (detectors/_wall_pyramid.py) and the lazy floor
gradient on frames whose height is not a multiple of its strip."""

import numpy as np
import pytest
from dataclasses import fields, replace

from bpcsp.detectors import WallParams
from bpcsp.detectors import _wall_evidence as _ev
from bpcsp.detectors import _wall_pyramid as _pyr
from bpcsp.geometry import Camera


@pytest.mark.parametrize("h", [240, 250, 480, 77])
def test_floor_gradient_strips_equal_the_whole_frame(h):
    # every strip a sample reads is computed, the last partial one included: the lazy
    # values equal the whole frame's (on 240 rows the last strip, 224-239, was read
    # uninitialised)
    rng = np.random.default_rng(h)
    gray = rng.integers(0, 255, (h, 96), dtype=np.uint8)
    lazy = _ev.FloorGradient(gray, 1.0, sensor=1.0)
    assert lazy._gray is not None
    whole = _ev.FloorGradient(gray, 1.0)
    xy = np.stack([rng.uniform(0, 95, 400), rng.uniform(h - 20, h - 0.5, 400)], -1)
    np.testing.assert_array_equal(lazy.sample(xy), whole.sample(xy))
    q = xy.astype(np.float32).reshape(1, -1, 2)
    np.testing.assert_array_equal(lazy.smooth_at(q)[h - 20:], whole._smooth[h - 20:])


def test_half_camera_projects_as_the_halved_frame():
    cam = Camera(np.array([[500.0, 0, 319.5], [0, 505.0, 239.5], [0, 0, 1]]), 640, 480)
    half = _pyr.half_camera(cam)
    assert (half.width, half.height) == (320, 240)
    # the pixel-centre convention: full pixel x covers half pixel (x + 0.5) / 2 - 0.5
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-1, 1, (50, 2)), rng.uniform(1, 5, 50)]
    uv, uvh = cam.project_points(pts), half.project_points(pts)
    np.testing.assert_allclose(uvh, (uv + 0.5) / 2 - 0.5, atol=1e-9)


def test_scaled_params_scale_every_pixel_field_and_only_those():
    p = WallParams()
    s = _pyr.scaled_params(p, 0.5)
    for f in fields(p):
        a, b = getattr(p, f.name), getattr(s, f.name)
        if f.name in _pyr.PX_FIELDS:
            assert b == pytest.approx(0.5 * a), f.name
        elif f.name in _pyr.NESTED_PX_FIELDS:
            for g in fields(a):
                x, y = getattr(a, g.name), getattr(b, g.name)
                assert y == (0.5 * x if g.name in _pyr.NESTED_PX_FIELDS[f.name] else x), g.name
        elif f.name == "candidate_scale":
            assert b == 1.0
        else:
            assert b == a, f.name
    # every field named in pixels is listed
    named = {f.name for f in fields(p) if f.name.endswith("_px")}
    assert named <= set(_pyr.PX_FIELDS)
    for name, sub in ((n, getattr(p, n)) for n in _pyr.NESTED_PX_FIELDS):
        px = {g.name for g in fields(sub) if "_px" in g.name}
        assert px <= set(_pyr.NESTED_PX_FIELDS[name]), name


def test_search_scale_is_checked():
    from bpcsp.errors import InputError
    with pytest.raises(InputError):
        WallParams(search_scale=0.3)
    assert replace(WallParams(), search_scale=0.5).search_scale == 0.5


def test_half_frame_search_finds_the_rendered_walls():
    # searched on the frame halved and refined on the full frame (no fallback to the
    # full search): the walls of a seeded sweep at 0 and 45 degrees within 2 cm / 1 deg
    from _walls import sweep, wall_rates
    data = sweep("easy", (0.0, 45.0), (1.5, 2.25), (0, 1))
    old = _pyr.FALLBACK
    try:
        _pyr.FALLBACK = False
        n, ok, wrong, false, results = wall_rates(data, WallParams(search_scale=0.5))
    finally:
        _pyr.FALLBACK = old
    assert n == 8 and ok >= 7 and wrong <= 1 and false == 0
    # refined on full-frame rows: the band is a strip around the foot inside the full
    # frame's band, not the half frame's rows (<= 240)
    from _walls import CAM
    from bpcsp.detectors import detect_wall
    from bpcsp.io import parse_camera_pose
    for r, (img, gt) in zip(results, data):
        if r:
            y0, y1 = r.details["band_rows"]
            f0, f1 = detect_wall(img, CAM, parse_camera_pose(gt["camera_pose"])).details["band_rows"]
            assert y1 > 240 and f0 <= y0 and y1 <= f1 and y1 - y0 < f1 - f0, (y0, y1, f0, f1)
