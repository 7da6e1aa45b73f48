"""Walls whose foot shows in colour only, and floors with floor on both sides of every
line (issue 13 item 2): :mod:`bpcsp.detectors._colour_boundary` (the search rerun on
the frame's chroma channels) and :mod:`bpcsp.detectors._wall_surface` (a candidate
whose plane is seen with the floor's colour is no wall).

Drawn images check each measurement by construction; seeded rendered sweeps (seed 311,
not the tuning sets 5 and 21) check the bars with the tests on and that turning each
off loses what it buys.
"""

from __future__ import annotations

import numpy as np
import pytest

from bpcsp.detectors import WallParams
from bpcsp.detectors import _colour_boundary as CB
from bpcsp.detectors import _wall_surface as S
from bpcsp.detectors import _wall_view

from _walls import sweep, wall_rates

ANGLES = (0.0, 45.0, 85.0)
DISTANCES = (1.5, 1.75, 2.0, 2.25)
SEEDS = (311,)
BAR_WALLS = 0.85

# BGR pairs of one gray level (cv2: Y = 0.299 R + 0.587 G + 0.114 B) and distinct chroma
_BEIGE = (134.6, 151.9, 165.7)     # a floor
_GRAY = (150.6, 152.6, 155.1)      # a wall of about the floor's gray level


def _gray_level(bgr):
    b, g, r = bgr
    return 0.299 * r + 0.587 * g + 0.114 * b


def _noisy(img, sigma, seed):
    rng = np.random.default_rng(seed)
    return np.clip(img + rng.normal(0, sigma, img.shape), 0, 255).astype(np.uint8)


def test_colours_of_one_gray_level():
    """The drawn pair has (about) one gray level: the test images below are the case."""
    assert abs(_gray_level(_BEIGE) - _gray_level(_GRAY)) < 1.0


def test_layered_colours_split_and_give_contrast():
    """A wall of the floor's gray level above a floor of another colour: the band's
    chroma splits (eta near 1), the wall's class fills its top, and in one of the two
    channels the boundary has a step of several gray levels where the gray frame has
    under one."""
    img = np.empty((240, 320, 3), np.float64)
    img[:100] = _GRAY
    img[100:] = _BEIGE
    img = _noisy(img, 2.0, 1)
    st = CB.chroma_split(img, 0, 240)
    assert st["eta"] > 0.9 and abs(st["layered"]) > 0.9, st
    chans = CB.chroma_channels(img, 0, 240, gain=2.0)
    assert len(chans) == 2
    steps = [abs(ch[90:98].mean() - ch[102:110].mean()) for ch in chans]
    import cv2
    g = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(float)
    assert abs(g[90:98].mean() - g[102:110].mean()) < 1.5
    assert max(steps) > 8.0, steps
    assert all(ch.shape == (240, 320) and ch.dtype == np.uint8 for ch in chans)
    # a 16-bit or float copy of the frame splits the same way (scaled as to_gray scales)
    for other in (img.astype(np.uint16) * 257, (img / 255.0).astype(np.float32)):
        st2 = CB.chroma_split(other, 0, 240)
        assert st2 is not None and abs(st2["eta"] - st["eta"]) < 0.02, (st, st2)


def test_card_on_a_floor_is_not_layered():
    """A card of another colour lying inside the floor: two colours, but the floor's
    class fills both the top and the bottom of the band -- no channels (a floor card's
    edge is not a wall)."""
    img = np.empty((240, 320, 3), np.float64)
    img[:] = _BEIGE
    img[90:150, 100:220] = (200.0, 200.0, 200.0)
    img = _noisy(img, 2.0, 2)
    st = CB.chroma_split(img, 0, 240)
    assert abs(st["layered"]) < 0.25, st
    assert CB.chroma_channels(img, 0, 240) == []


def test_one_colour_and_gray_frames_give_nothing():
    """A floor of one colour (chroma noise only: one cluster, eta about 2/pi) and a gray
    frame give no channels."""
    img = np.empty((240, 320, 3), np.float64)
    img[:] = _BEIGE
    img = _noisy(img, 3.0, 3)
    st = CB.chroma_split(img, 0, 240)
    assert st["eta"] < 0.8, st
    assert CB.chroma_channels(img, 0, 240) == []
    assert CB.chroma_split(img[..., 0], 0, 240) is None
    assert CB.chroma_channels(img[..., 0], 0, 240) == []


class _Chroma:
    """A stand-in for _wall_order.Chroma: rg by image row (above/below ``row``)."""

    ok = True

    def __init__(self, row, above, below):
        self.row, self.above, self.below = row, np.asarray(above), np.asarray(below)

    def median(self, uv):
        uv = np.asarray(uv, float).reshape(-1, 2)
        uv = uv[np.isfinite(uv).all(1)]
        if len(uv) < 8:
            return None
        frac = np.mean(uv[:, 1] < self.row)
        return self.above if frac > 0.5 else self.below


def _square_on_view():
    from bpcsp.geometry import Pose
    from bpcsp.synth import default_camera
    cam = default_camera()
    # level camera 0.5 m up looking along +X (optical Z forward, X right, Y down)
    pose = Pose([0.0, 0.0, 0.5], [0.5, -0.5, 0.5, -0.5])
    return _wall_view._View(cam, pose)


def _candidate(view, rho):
    # the floor line rho ahead (its normal toward the camera: phi = pi), s over +-0.8 m
    return dict(phi=np.pi, rho=rho, bottom=dict(s0=-0.8, s1=0.8))


def test_surface_floor_on_both_sides_by_construction():
    """Above the line's image the floor's colour (a seam): floor on both sides; the
    wall's colour (a wall): not; a gray floor: abstains; the strip in front of another
    colour than the floor near the camera (a baseboard's face): not floor-like."""
    view = _square_on_view()
    c = _candidate(view, 2.0)
    foot_row = float(view.project(_wall_view._line_points(view, np.pi, 2.0, np.array([0.0]), 0.0))[0, 1])
    floor = np.array([0.37, 0.33])
    wall = np.array([0.33, 0.335])
    seam = S.surface_above(view, _Chroma(foot_row, floor, floor), c, _wall_view._line_points, floor)
    assert seam["floor_like"] is True, seam
    foot = S.surface_above(view, _Chroma(foot_row, wall, floor), c, _wall_view._line_points, floor)
    assert foot["floor_like"] is False, foot
    gray = np.array([1 / 3, 1 / 3 + 0.005])
    plain = S.surface_above(view, _Chroma(foot_row, gray, gray), c, _wall_view._line_points, gray)
    assert plain["floor_like"] is None, plain
    face = np.array([0.30, 0.345])          # a coloured baseboard face and wall
    on_wall = S.surface_above(view, _Chroma(foot_row, face, face), c, _wall_view._line_points, floor)
    assert on_wall["floor_like"] is False, on_wall


@pytest.fixture(scope="module")
def walls():
    return {sc: sweep(sc, ANGLES, DISTANCES, SEEDS)
            for sc in ("wall-nobase", "wall-samecolour", "wall-darkfloor", "wall-darkwall")}


@pytest.fixture(scope="module")
def floors():
    return {sc: sweep(sc, ANGLES, DISTANCES, SEEDS) for sc in ("nowall-floor", "nowall-card")}


def _totals(data, params):
    n = ok = wrong = false = 0
    for d in data.values():
        a, b, c, e, _ = wall_rates(d, params)
        n, ok, wrong, false = n + a, ok + b, wrong + c, false + e
    return n, ok, wrong, false


def test_wall_variants_found(walls):
    """The four wall variants (48 renders): the wall within 2 cm / 1° in >= 85 % of those
    with the foot in view and at most 5 wrong walls (43 of 48 and 5 when written; with
    neither the colour retry nor the surface evidence 32 and 7); without the colour
    retry fewer are found (37: the sweep exercises it)."""
    n, ok, wrong, _ = _totals(walls, WallParams())
    assert ok >= BAR_WALLS * n and wrong <= 5, (n, ok, wrong)
    n0, ok0, _, _ = _totals(walls, WallParams(colour_retry=False))
    assert ok0 < ok, (ok0, ok)


def test_no_wall_on_bare_floors(floors):
    """Bare floors and floor cards (24 renders): at most one given a wall (1 when
    written); with the surface evidence off several are (9: the sweep exercises it)."""
    _, _, _, false = _totals(floors, WallParams())
    assert false <= 1, false
    _, _, _, false0 = _totals(floors, WallParams(surface_evidence=False))
    assert false0 >= false + 3, (false0, false)

