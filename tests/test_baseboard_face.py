"""A boundary-only line with a baseboard's face below it is that baseboard's top
(bpcsp.detectors._baseboard_face; issue 16, walls: the true wall or none).

By construction (the face's texture contrast: a painted face against a floor, a floor
band in shadow against the lit floor; hypothesis: invariant to the light) and on
rendered rooms of the synthesizer (a seeded sweep not tuned on: fewer wrong walls than
with the test off, no true wall lost; the prop wall and the wall variants unchanged)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bpcsp.detectors import WallParams
from bpcsp.detectors._baseboard_face import FaceParams, face_contrast
from bpcsp.errors import InputError
from bpcsp.synth import make_scene, render_scene

from _walls import sweep, wall_rates

FP = WallParams().faint
ON = WallParams()
OFF = replace(ON, face=replace(ON.face, enabled=False))


def _rows(level_face, tex_face, level_floor, tex_floor, seed=0, n=160):
    """(px, inten, k): rows 0..30 px below a candidate; the step at 20 px; the face
    rows' intensity ``level_face`` with a texture of amplitude ``tex_face`` along the
    line, the floor's below the step likewise."""
    rng = np.random.default_rng(seed)
    px = np.arange(0.0, 40.0, 0.5)
    k = int(np.argmin(np.abs(px - 20.0)))
    grain = rng.normal(size=n)                 # the floor's grain, along the line
    inten = np.empty((px.size, n))
    for i, x in enumerate(px):
        if x < px[k]:
            inten[i] = level_face * (1.0 + tex_face * grain)
        else:
            inten[i] = level_floor * (1.0 + tex_floor * grain)
    return px, inten, k


def test_a_painted_face_is_smoother_than_the_floor_and_a_shadowed_floor_is_not():
    # a painted face (1 % texture) above a floor of 8 %: far below the threshold
    px, inten, k = _rows(120.0, 0.01, 140.0, 0.08)
    assert face_contrast(px, inten, k, FP) < 0.3
    # the same floor in a table's shadow (half the light, the same grain): the raw
    # variation halves, its contrast does not
    px, inten, k = _rows(70.0, 0.08, 140.0, 0.08)
    raw = np.abs(np.diff(inten, axis=1)).mean(1)
    assert raw[:k].mean() / raw[k + 10:].mean() < 0.6
    assert face_contrast(px, inten, k, FP) == pytest.approx(1.0, abs=0.05)
    assert face_contrast(px, inten, k, FP) > ON.face.max_face_texture


@settings(max_examples=40, deadline=None)
@given(light=st.floats(0.2, 1.0), tex=st.floats(0.02, 0.2), seed=st.integers(0, 99))
def test_the_contrast_does_not_depend_on_the_light(light, tex, seed):
    # a floor band in any shadow (light 0.2-1 of the floor's): the face's contrast is
    # the floor's, never a painted face's
    px, inten, k = _rows(150.0 * light, tex, 150.0, tex, seed=seed)
    assert face_contrast(px, inten, k, FP) == pytest.approx(1.0, abs=0.08)


def test_too_few_rows_give_nan():
    px, inten, _ = _rows(120.0, 0.01, 140.0, 0.08)
    assert np.isnan(face_contrast(px, inten, 1, FP))


def test_the_params_are_checked():
    with pytest.raises(InputError):
        FaceParams(max_face_texture=1.5)
    with pytest.raises(InputError):
        FaceParams(min_step=-1.0)
    with pytest.raises(InputError):
        FaceParams(enabled=1)
    with pytest.raises(InputError):
        WallParams(face=dict(enabled=False))


#: rendered rooms whose bound wall (with the test off) is a baseboard's top 11-35 cm
#: behind the true foot, a darker trim without a cap over a floor of its colour: one of
#: the tuning set (seed 3) and three of two held-out sets (seeds 23, 45)
TOPS = (("room-plates", 45, 1.75, 0, 3), ("room-plates", 45, 1.5, 0, 23),
        ("room", 0, 1.75, 0, 23), ("room-plates", 0, 2.25, 0, 45))


@pytest.fixture(scope="module")
def tops():
    return [render_scene(make_scene(sc, a, d, r, seed=s)) for sc, a, d, r, s in TOPS]


@pytest.mark.slow
def test_a_baseboards_top_is_not_bound(tops):
    # with the test off all four bind the top (wrong); on, at most two (two when
    # written: rendered in memory, not read from the data sets' PNG files, the seed-3
    # room's face step is not seen and the seed-23 plates room binds another line
    # 9 cm off), one binds no wall (the record says why) and the seed-45 room its
    # true wall, found on the colour channels once the gray top is not bound
    n, ok, wrong, _, res = wall_rates(tops, ON)
    n_off, ok_off, wrong_off, _, _ = wall_rates(tops, OFF)
    assert n == n_off == len(TOPS) and wrong_off == len(TOPS), (ok_off, wrong_off)
    assert wrong <= 2 < wrong_off and ok >= ok_off + 1, (ok, wrong)
    assert all("baseboard's face below it" in r.reason for r in res if not r)
    assert all(r.alternatives for r in res if not r)        # kept for the target's vote


def test_the_protocol_and_the_wall_variants_are_unchanged():
    # the prop wall at every angle and the variants with a faint or no baseboard (whose
    # true feet have steps and a floor in front): the same walls found with the test on
    data = sweep("easy", (0, 45, 85), (1.5, 2.25), (0,)) + \
        sweep("wall-nobase", (0, 45), (1.5, 2.0), (7,)) + \
        sweep("wall-darkwall", (0, 45), (1.5, 2.0), (7,))
    got = wall_rates(data, ON)
    assert got[:4] == wall_rates(data, OFF)[:4]
    assert got[2] == 0, got[:4]
