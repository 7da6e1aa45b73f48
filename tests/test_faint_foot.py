"""The faint foot below a baseboard's top and the edge-on foot's priming (issue 13 item
2, walls6): unit tests of _faint_foot.faint_foot on synthetic profiles, of
_edge_foot.foot_rhos / foot_lines / foot_below, and the parameter checks."""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.detectors import WallParams
from bpcsp.detectors._edge_foot import EdgeFootParams, foot_below, foot_lines, foot_rhos
from bpcsp.detectors._faint_foot import FaintFootParams, faint_foot
from bpcsp.detectors._wall_surface import SurfaceParams
from bpcsp.errors import InputError

FP = FaintFootParams()


def _scene(step_at_px=30.0, step=4.0, face_tex=0.3, floor_tex=2.0, ramp=0.0, seed=0,
           extra_step_at=None, cap=30.0):
    """(h_grid, px, inten) of a wall (rows above 0), a baseboard's lit cap (``cap``
    gray levels brighter, within 1.5 px of 0), its face (rows 0..step_at_px, texture
    face_tex) over a floor (texture floor_tex) with a step of ``step`` gray levels
    between them and a shading ramp of ``ramp`` levels per pixel across the rows."""
    rng = np.random.default_rng(seed)
    px = np.arange(-10.0, 80.0, 0.5)
    h = px / 80.0 * 0.23
    J = 160
    base = 150.0 + ramp * px[:, None] + np.where(px[:, None] > step_at_px, step, 0.0)
    base = base + np.where(np.abs(px[:, None]) <= 1.5, cap, 0.0) - \
        np.where(px[:, None] < -1.5, 20.0, 0.0)
    if extra_step_at is not None:
        base = base + np.where(px[:, None] > extra_step_at, step, 0.0)
    tex = np.where(px[:, None] > step_at_px, floor_tex, face_tex)
    # the floor's texture runs across the rows (receding seams): columns, not rows
    cols = rng.normal(0.0, 1.0, (1, J))
    inten = base + tex * cols + 0.2 * rng.normal(0.0, 1.0, (len(px), J))
    return h, px, inten


def test_faint_step_under_a_plain_face_is_the_foot():
    h, px, inten = _scene()
    m = faint_foot(h, px, inten, FP, 0.04, 0.20)
    assert np.isfinite(m["h"]), m
    assert abs(m["h"] - h[np.argmin(np.abs(px - 30.0))]) < 0.005, m


@pytest.mark.parametrize("kw,why", [
    (dict(face_tex=3.0), "the face has the floor's texture"),     # more textured than the floor
    (dict(step=0.5), "no step seen along the run"),               # too faint on average
    (dict(step=0.0, ramp=0.4), "no step seen along the run"),     # the floor's shading only
    (dict(extra_step_at=15.0), "another step on the face"),       # a band of floor, two edges
    (dict(cap=0.0), "no baseboard cap on the line"),              # a bare wall's foot: a step
])
def test_no_foot(kw, why):
    h, px, inten = _scene(**kw)
    m = faint_foot(h, px, inten, FP, 0.04, 0.20)
    assert not np.isfinite(m["h"]) and m["why"] == why, m


def test_step_outside_the_baseboard_heights_is_not_taken():
    h, px, inten = _scene(step_at_px=75.0)        # h ~ 0.216 > 0.20
    m = faint_foot(h, px, inten, FP, 0.04, 0.20)
    assert not np.isfinite(m["h"]), m


def test_foot_rhos_heights_and_min_px():
    H, rho = 0.5, 2.0
    pos = lambda r: 100.0 * np.asarray(r)               # 1 px per cm of floor
    rs = foot_rhos(rho, H, (0.03, 0.21), pos, 5.0, step_m=0.005)
    hs = H * (1 - rs / rho)
    assert rs.size and np.all(hs >= 0.03 - 1e-9) and np.all(hs <= 0.21 + 1e-9)
    assert np.all(np.abs(pos(rs) - pos(rho)) >= 5.0)
    # a line 5 px (5 cm of floor) from the top is h = 1.25 cm: kept out by min_px at 3 cm
    assert foot_rhos(rho, H, (0.03, 0.21), pos, 200.0, step_m=0.005).size == 0
    assert foot_rhos(rho, 0.2, (0.03, 0.21), pos, 5.0, step_m=0.005).size == 0
    fl = foot_rhos(rho, H, (0.04, 0.20), pos, 6.0, floor_step_m=0.01)
    assert np.allclose(np.diff(fl), 0.01)
    assert fl[0] == pytest.approx(rho * (H - 0.20) / H)


def test_foot_lines_and_foot_below():
    ep = EdgeFootParams()
    near = dict(phi=0.3, rho=2.0, bottom=dict(n_sup=300.0))
    lines = foot_lines(near, 0.5, lambda r: 100.0 * np.asarray(r), ep)
    assert lines and all(l[0] == 0.3 and l[1] < 2.0 for l in lines)
    sensed = [None] * len(lines)
    assert foot_below(near, lines, sensed, ep) is None
    sensed[3] = dict(n_sup=200.0)             # below min_support (0.8 of 300)
    sensed[5] = dict(n_sup=250.0)
    sensed[7] = dict(n_sup=280.0)
    best = foot_below(near, lines, sensed, ep)
    assert best["rho"] == lines[7][1] and best["bottom"]["n_sup"] == 280.0
    sensed[7] = None
    assert foot_below(near, lines, sensed, ep)["rho"] == lines[5][1]


@pytest.mark.parametrize("kw,field", [
    (dict(min_step="2"), "min_step"), (dict(min_agree=1.5), "min_agree"),
    (dict(n_segments=2.5), "n_segments"), (dict(enabled=1), "enabled"),
    (dict(max_face_texture=-1.0), "max_face_texture")])
def test_faint_params_checked(kw, field):
    with pytest.raises(InputError) as e:
        FaintFootParams(**kw)
    assert e.value.field == field


@pytest.mark.parametrize("kw,field", [
    (dict(heights_m=(0.05, "x")), "heights_m"), (dict(front_m=()), "front_m"),
    (dict(max_same=0.0), "max_same"), (dict(same_frac=2.0), "same_frac"),
    (dict(min_floor_sat=float("nan")), "min_floor_sat"), (dict(heights_m=[0.1]), "heights_m")])
def test_surface_params_checked(kw, field):
    with pytest.raises(InputError) as e:
        SurfaceParams(**kw)
    assert e.value.field == field
    SurfaceParams(low_heights_m=())               # the low band off: allowed


def test_wall_params_names_a_wrong_faint():
    with pytest.raises(InputError) as e:
        WallParams(faint=dict(min_step=2.0))
    assert e.value.field == "faint"
