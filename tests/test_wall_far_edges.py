"""A wall's foot seen along the wall (85°) runs to the corner 6-7 m away (walls7).

Its one long edge then ends beyond ``WallParams.max_range`` (6 m); the candidate step
used to drop every edge with an end out of range, and with the foot gone only the
floor's seams were left (held-out walls, seeds 61/97/98: a tile row's edge 4.6 m away
bound, or "no long edge on the floor").  ``clip_far_edges`` cuts such an edge to its
part in range.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bpcsp.detectors import WallParams, detect_wall
from bpcsp.errors import InputError
from bpcsp.detectors import _wall_boundary, _wall_view
from bpcsp.evaluate._wall_measure import wall_errors
from bpcsp.geometry import Pose
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

CAM = default_camera()
#: level camera 0.5 m up looking along +X (base_link), as the robot's at 85°
POSE = Pose([0.0, 0.0, 0.5], [0.5, -0.5, 0.5, -0.5])


def _view():
    return _wall_view._View(CAM, POSE)


@settings(max_examples=60, deadline=None)
@given(u0=st.floats(20, 620), v0=st.floats(300, 470), u1=st.floats(20, 620),
       v1=st.floats(242, 300))
def test_clip_keeps_the_part_in_range(u0, v0, u1, v1):
    """An edge from a near floor point to one near the horizon: cut, its near end is
    kept, its far end lies on the segment and within max_range (and not much nearer
    than the last in-range sample: 1/32 of the segment); an edge wholly in range is
    unchanged."""
    view, p = _view(), WallParams()
    p1, p2 = np.array([[u0, v0]]), np.array([[u1, v1]])
    L = np.hypot(*(p2 - p1).T)
    f12, ok12 = view.floor_points(np.stack([p1, p2]), p.max_range)
    q1, q2, L2, g12, okc = _wall_boundary._clip_to_range(view, p1, p2, L, f12, ok12, p)
    if ok12[0, 0] and ok12[1, 0]:
        assert np.array_equal(q2, p2) and np.array_equal(L2, L)
        return
    if not ok12[0, 0]:
        return                                       # the near end is out of range too
    assert np.array_equal(q1, p1)
    d = q2[0] - p1[0]
    seg = p2[0] - p1[0]
    t = float(d @ seg / (seg @ seg))
    assert -1e-9 <= t <= 1.0 + 1e-9
    assert abs(d[0] * seg[1] - d[1] * seg[0]) / max(np.hypot(*seg), 1e-9) < 1e-6
    if okc[1, 0]:
        r = np.hypot(*(g12[1, 0] - view.c2))
        assert r <= p.max_range + 1e-9
        # one more sample toward the far end would leave the range
        nxt = p1[0] + min(1.0, t + 1.0 / 32) * seg
        _, ok = view.floor_points(nxt[None, None], p.max_range)
        assert t >= 1.0 - 1e-9 or not ok[0, 0] or L2[0] < p.min_edge_px


def test_clip_drops_edges_wholly_out_of_range():
    """Both ends beyond range (near the horizon): still dropped."""
    view, p = _view(), WallParams()
    p1, p2 = np.array([[100.0, 243.0]]), np.array([[500.0, 243.5]])
    L = np.hypot(*(p2 - p1).T)
    f12, ok12 = view.floor_points(np.stack([p1, p2]), p.max_range)
    assert not ok12.any()
    *_, okc = _wall_boundary._clip_to_range(view, p1, p2, L, f12, ok12, p)
    assert not okc.any()


def _errors(img, gt, params):
    cam = parse_camera_pose(gt["camera_pose"])
    r = detect_wall(img, CAM, cam, params=params)
    if not r:
        return None
    a, d = wall_errors(r.pose, Pose(gt["wall"]["xyz"], gt["wall"]["quat_xyzw"]), cam)
    return float(np.degrees(a)), float(d)


def test_edge_on_foot_reaching_past_range_is_a_candidate():
    """A bare wall at 85°, 2.25 m (seed 313, repeat 1; found by sweeping seeds 311-313,
    both repeats, 2.0 / 2.25 m, three variants: the one render of 36 where it
    mattered): its foot's edge runs past 6 m.  With the cut the wall is within
    2 cm / 1°; without it (the edge dropped) it is not."""
    img, gt = render_scene(make_scene("wall-nobase", 85.0, 2.25, 1, seed=313))
    on = _errors(img, gt, WallParams())
    off = _errors(img, gt, WallParams(clip_far_edges=False))
    assert on is not None and on[0] <= 1.0 and on[1] <= 0.02, on
    assert off is None or off[0] > 1.0 or off[1] > 0.02, off


def test_cut_edges_add_candidates_without_displacing_the_in_range_ones():
    """More in-range lines than ``max_candidates`` and one edge cut to range: the first
    ``max_candidates`` lines are the in-range edges' own, then at most
    ``max_clipped_candidates`` more (the next best supported lines of all edges)."""
    view, p = _view(), WallParams()
    rows = np.arange(300.0, 466.0, 11.0)                 # 16 level edges, all in range
    p1 = np.stack([np.full_like(rows, 100.0), rows], -1)
    p2 = np.stack([np.full_like(rows, 540.0), rows], -1)
    far = np.array([[[320.0, 400.0], [600.0, 250.0]]])   # its far end ~25 m off
    L0 = np.hypot(*(p2 - p1).T)
    alone = _wall_boundary._candidates(p1, p2, L0, view, p)
    p1 = np.concatenate([p1, far[:, 0]])
    p2 = np.concatenate([p2, far[:, 1]])
    L = np.hypot(*(p2 - p1).T)
    assert len(rows) > p.max_candidates
    got = _wall_boundary._candidates(p1, p2, L, view, p)
    assert got[:p.max_candidates] == alone
    assert p.max_candidates < len(got) <= p.max_candidates + p.max_clipped_candidates
    off = replace(p, clip_far_edges=False)
    assert _wall_boundary._candidates(p1, p2, L, view, off) == alone
    for bad in (2.5, True, np.float64(3.0)):
        with pytest.raises(InputError):
            WallParams(max_clipped_candidates=bad)
    WallParams(max_candidates=np.int64(8))
