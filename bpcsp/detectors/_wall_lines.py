"""A wall's yaw from its horizontal lines, where its foot is out of view (issue 13, item 6).

A camera raised to a light switch often does not see the floor: the wall detector has no
foot to find, and the plate's own outline does not fix its yaw seen square on (its width
changes by cos(yaw), to second order; at 2 m a 2.75 in plate's trapezoid differs by a
tenth of a pixel for a few degrees).  What else the frame shows of the wall often does:
the ceiling line, a chair rail, a picture frame's top -- straight image lines that are
horizontal lines on the wall.

The back-projection of an image segment is a plane through the camera centre.  A
horizontal 3-D line in it has direction ``d = n x up`` (``n`` the plane's normal), so
its yaw follows from the segment alone -- well conditioned when the plane is steep (a
ceiling line well above the horizon), not at all when the plane is nearly horizontal
(a line at eye level) or vertical (the plane then also holds vertical lines: a corner, a
casing).  Each long segment votes, weighted by its length, for the yaw of the wall
through the plate; segments near the plate's own yaw (``max_yaw_diff``) and whose line,
put on that wall, lies above the floor and away from the plate count.  The peak is the
wall's yaw; the plate's position fixes the plane's distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import Camera, Pose

__all__ = ["WallLineParams", "wall_yaw_from_lines"]

#: ``WallResult.details["from"]`` of a wall taken from the frame's horizontal lines
FROM_LINES = "horizontal wall lines"


@dataclass(frozen=True)
class WallLineParams:
    """What a horizontal wall line must be to give the wall's yaw.

    min_length_px : float
        Shortest image segment that votes (40 px; the plate's own edges are shorter
        at the ranges a switch is looked for).
    min_tilt_deg, max_tilt_deg : float
        The segment's back-projected plane must be tilted from the horizontal by at
        least ``min_tilt_deg`` (20: below that a pixel of the segment's direction is
        degrees of yaw) and at most ``max_tilt_deg`` (80: nearly vertical planes hold
        vertical lines too).
    max_yaw_diff_deg : float
        A vote counts within this of the plate's own yaw (30: the plate's yaw seen
        square on is this uncertain; another wall's lines are 90 degrees off).
    any_yaw : bool
        When no vote lies within ``max_yaw_diff_deg``, take the peak of all of them
        (True): a candidate fitted to one long side of a plate seen at 45 degrees, its
        yaw turned ~90 degrees (a sliver), is the plate's evidence all the same, and the
        search on the wall the lines give finds the plate itself.  What it costs where
        the lines are another wall's (a corner): one search on that wall, which then
        finds nothing and leaves the candidate as it was (``Detector._own_wall_vote``).
    bin_deg : float
        Votes within this of the peak make it (1 degree).
    min_support_px : float
        Total segment length behind the peak (80 px).
    min_clearance_m : float
        The line on the wall lies at least this from the plate's centre (0.1 m: not the
        plate's own edges) and above the floor.
    """

    min_length_px: float = 40.0
    min_tilt_deg: float = 20.0
    max_tilt_deg: float = 80.0
    max_yaw_diff_deg: float = 30.0
    any_yaw: bool = True
    bin_deg: float = 1.0
    min_support_px: float = 80.0
    min_clearance_m: float = 0.1


def _wrap(a):
    return (np.asarray(a, float) + np.pi) % (2 * np.pi) - np.pi


def wall_yaw_from_lines(p1: np.ndarray, p2: np.ndarray, camera: Camera, camera_in_base: Pose,
                        plate: Pose, params: WallLineParams | None = None) -> dict | None:
    """The yaw of the wall under ``plate`` from the horizontal lines among image
    segments ``p1``-``p2`` (pixels), or None when none supports one.

    Returns a dict: ``yaw`` (rad, the wall normal's, toward the camera, as a plate's
    yaw), ``support_px`` (segment length behind it), ``n_segments`` and ``wall``, the
    wall's pose (origin on the floor under the plate, +X into the room).
    """
    p = params or WallLineParams()
    p1 = np.asarray(p1, float).reshape(-1, 2)
    p2 = np.asarray(p2, float).reshape(-1, 2)
    length = np.linalg.norm(p2 - p1, axis=1)
    keep = length >= p.min_length_px
    if not keep.any():
        return None
    p1, p2, length = p1[keep], p2[keep], length[keep]
    rot = camera_in_base.rotation.as_matrix()
    c = np.asarray(camera_in_base.xyz, float)
    r1 = camera.rays(p1) @ rot.T
    r2 = camera.rays(p2) @ rot.T
    n = np.cross(r1, r2)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    tilt = np.degrees(np.arccos(np.clip(np.abs(n[:, 2]), 0.0, 1.0)))
    ok = (tilt >= p.min_tilt_deg) & (tilt <= p.max_tilt_deg)
    # the line's horizontal direction, and the wall normal perpendicular to it that
    # faces the camera from the plate
    d = np.cross(n, [0.0, 0.0, 1.0])
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    w = np.stack([-d[:, 1], d[:, 0], np.zeros(len(d))], 1)
    centre = np.asarray(plate.xyz, float)
    to_cam = c - centre
    w *= np.where(w @ to_cam >= 0, 1.0, -1.0)[:, None]
    yaw = np.arctan2(w[:, 1], w[:, 0])
    plate_yaw = float(plate.euler[0])
    near_own = np.abs(_wrap(yaw - plate_yaw)) <= np.radians(p.max_yaw_diff_deg)
    # on the wall through the plate at that yaw: both ends in front of the camera,
    # above the floor, away from the plate
    for r in (r1, r2):
        den = np.einsum("ij,ij->i", r, w)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,j->i", w, centre - c) / den
        pts = c + t[:, None] * r
        ok &= np.isfinite(t) & (t > 0) & (pts[:, 2] > 0.0)
        ok &= np.linalg.norm(pts - centre, axis=1) >= p.min_clearance_m
    if (ok & near_own).any() or not p.any_yaw:
        ok &= near_own
    if not ok.any():
        return None
    yaw, length = yaw[ok], length[ok]
    # the peak: the vote with the most length within bin_deg
    diff = np.abs(_wrap(yaw[:, None] - yaw[None, :]))
    near = diff <= np.radians(p.bin_deg)
    support = near @ length
    best = int(np.argmax(support))
    if support[best] < p.min_support_px:
        return None
    sel = near[best]
    ref = yaw[best]
    est = ref + float(np.average(_wrap(yaw[sel] - ref), weights=length[sel]))
    est = float(_wrap(est))
    wall = Pose.from_euler([centre[0], centre[1], 0.0], yaw=est)
    return {"yaw": est, "support_px": float(support[best]), "n_segments": int(sel.sum()),
            "wall": wall}
