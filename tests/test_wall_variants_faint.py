"""The faint foot below a baseboard's top on rendered wall variants (issue 13 item 2,
walls6; :mod:`bpcsp.detectors._faint_foot`).

A baseboard painted like the wall, or a white one on a light floor, shows its top as
the wall's strongest line and its foot as a step of a few gray levels: without the
faint-foot test the wall is bound on the top, 30-60 cm behind its foot.  Seeded
rendered sweeps (seeds 311, 312; not the tuning sets 5, 21, 49) with success bars, and
the bare walls (no baseboard: no foot below) not made worse."""

from __future__ import annotations

from dataclasses import replace

import pytest

from bpcsp.detectors import WallParams

from _walls import sweep, wall_rates

DISTANCES = (1.5, 1.75, 2.0, 2.25)
SEEDS = (311, 312)
ON = WallParams()
OFF = replace(ON, faint=replace(ON.faint, enabled=False))


@pytest.fixture(scope="module")
def baseboards():
    return sweep("wall-samecolour", (0.0, 45.0), DISTANCES, SEEDS) + \
        sweep("wall-darkwall", (0.0, 45.0), DISTANCES, SEEDS)


@pytest.fixture(scope="module")
def bare():
    return sweep("wall-nobase", (0.0, 45.0), DISTANCES, SEEDS) + \
        sweep("nowall-floor", (0.0, 45.0), DISTANCES, SEEDS[:1])


def test_faint_foot_binds_the_foot(baseboards):
    """Samecolour and darkwall at 0° / 45°: at least 27 of 32 walls within 2 cm / 1°,
    at most 5 wrong, and more right than without the test, none more wrong (when
    written: 28 right and 4 wrong with it, 27 and 5 without; since the light-seam test,
    which turns down baseboards' lips bound as feet: 29 and 1 with it, 28 and 1
    without)."""
    n, ok, wrong, _, _ = wall_rates(baseboards, ON)
    n0, ok0, wrong0, _, _ = wall_rates(baseboards, OFF)
    assert n == 32
    assert ok >= 27 and wrong <= 5, (ok, wrong, ok0, wrong0)
    assert ok > ok0 and wrong <= wrong0, (ok, ok0, wrong, wrong0)


def test_bare_walls_not_worse(bare):
    """Walls without a baseboard (nothing below the foot but floor) and bare floors:
    the test moves no true wall and gives no floor a wall."""
    n, ok, wrong, false, _ = wall_rates(bare, ON)
    n0, ok0, wrong0, false0, _ = wall_rates(bare, OFF)
    assert ok >= ok0 and wrong <= wrong0 and false <= false0, (ok, ok0, wrong, wrong0,
                                                              false, false0)


def test_detect_walls_lists_the_bound_foot_first(baseboards):
    """detect_walls' first hypothesis is the wall detect_wall binds -- the faint foot,
    not the baseboard top it was found below (before, it listed the top first: 28 cm
    behind on a samecolour wall; the tops are 30-60 cm behind their feet, the
    hypothesis' unrefined line up to ~5 cm from the refined wall)."""
    from bpcsp.detectors import detect_wall, detect_walls
    from bpcsp.io import parse_camera_pose

    from _walls import CAM

    checked = 0
    for img, gt in baseboards[:16]:
        cam = parse_camera_pose(gt["camera_pose"])
        r = detect_wall(img, CAM, cam)
        hyps = detect_walls(img, CAM, cam)
        if not r:
            continue
        checked += 1
        assert hyps and abs(hyps[0].distance - r.distance) < 0.10, \
            (gt.get("scenario"), hyps[0].distance, r.distance)
    assert checked >= 12
