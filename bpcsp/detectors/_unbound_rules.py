"""What an outlet kept by the unbound search must still show (issue 16, item 3).

The wall-first search keeps a candidate of the unbound pose space when its wall is not
found and nothing contradicts a wall under it (:meth:`Detector._no_wall_under`).  In
rooms such candidates are mostly furniture (a chair's leg, a table's edge, plank seams):
what they have is the outline's score alone, and two of them in one frame may even
contradict each other.  Two rules, both on the search's final result when it came from
the unbound space (no wall the target was found on):

- **a minimum score** (:attr:`HierarchyParams.min_unbound_score`): an outlet that no wall
  holds rests on its outline alone; below the bar it is rejected
  (``on_wall: score 0.25 < 0.3 with no wall holding it``); so also an outlet the
  own-wall vote placed on the wall its own plane primed (``counts["wall_from_target"]``:
  the wall is found where the candidate put it, not independent evidence) unless that
  wall is confident (``min_confident_own_wall``: its foot found with the baseboard);
  its wall is then not reported either;
- **no two plates whose walls cannot both stand** (:attr:`HierarchyParams.front_of_better_m`,
  ``behind_weaker_m``, ``min_turn_deg``, ``max_corner_deg``): of two unbound plates
  turned at least ``min_turn_deg`` to each other, where one stands more than
  ``front_of_better_m`` in front of the other's wall, the weaker is rejected when the
  other is more than ``behind_weaker_m`` behind the front one's plane (the front one's
  wall, continued to its corner with the other's -- which it must meet -- would stand
  between the camera and the other plate) or, where the weaker is the one in front,
  when their walls would meet at a corner more than ``max_corner_deg`` off square (rooms are square: a chair leg's sliver 0.33 m
  in front of a cover, turned 140 degrees to it, would put a 40-degree corner there).
  Two plates on the two walls of a square corner are kept: each is in front of the
  other's plane.  (Near) parallel plates are not this rule's: a box's face, an alcove.

Pure geometry on the poses (base_link, the plate frame's +X its wall's normal into the
room); no image is read.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["unbound_verdicts"]


def _normal(pose) -> np.ndarray:
    """The plate's wall normal (its frame's +X), horizontal and unit."""
    n = np.asarray(pose.rotation.as_matrix()[:, 0], float).copy()
    n[2] = 0.0
    norm = float(np.linalg.norm(n))
    return n / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])


def _contradicts(d, b, hp) -> str | None:
    """Why plate ``d`` cannot be on a wall with the better plate ``b`` on its own (see
    the module notes), or None."""
    pd, nd = np.asarray(d.pose_base.xyz, float), _normal(d.pose_base)
    pb, nb = np.asarray(b.pose_base.xyz, float), _normal(b.pose_base)
    turn = math.degrees(math.acos(float(np.clip(nd @ nb, -1.0, 1.0))))
    if turn < hp.min_turn_deg:
        return None                    # (near) parallel: a box face, an alcove
    d_front = float((pd - pb)[:2] @ nb[:2])        # d in front of b's wall
    b_front = float((pb - pd)[:2] @ nd[:2])        # b in front of d's wall
    if b_front > hp.front_of_better_m and d_front < -hp.behind_weaker_m:
        return (f"the better one {b_front:.2f} m in front of this one's wall, turned "
                f"{turn:.0f} deg: its wall would hide this one")
    if d_front <= hp.front_of_better_m:
        return None
    if b_front < -hp.behind_weaker_m:
        return (f"this one {d_front:.2f} m in front of the better one's wall, turned "
                f"{turn:.0f} deg: its wall would hide the better one")
    if abs(turn - 90.0) > hp.max_corner_deg:
        return (f"this one {d_front:.2f} m in front of the better one's wall, turned "
                f"{turn:.0f} deg: their walls would meet at a {180.0 - turn:.0f} deg "
                "corner")
    return None                        # the two walls of a square corner


def unbound_verdicts(detections, hp, *, pairs: bool = True) -> dict:
    """{detection: reason} for the unbound detections ``hp`` (the detector's
    :class:`~._hierarchy.HierarchyParams`) rejects; see the module notes.  The minimum
    score first, then, best first, every plate that cannot be on a wall with a better
    one kept so far on its own (``pairs`` False: the score only -- plates on one wall,
    the one their own plane primed)."""
    out = {}
    if hp.min_unbound_score is not None:
        bar = float(hp.min_unbound_score)
        for d in detections:
            if not d.score >= bar:
                out[d] = (f"on_wall: score {d.score:.2f} < {bar} with no wall holding it"
                          if pairs else
                          f"on_wall: score {d.score:.2f} < {bar} on the wall its own "
                          "plane primed")
    if not pairs or any(getattr(hp, f) is None for f in (
            "front_of_better_m", "behind_weaker_m", "min_turn_deg", "max_corner_deg")):
        return out                     # None in any of the pair rule's fields: off
    kept = []
    for d in sorted((d for d in detections if d not in out), key=lambda d: -d.score):
        for b in kept:
            why = _contradicts(d, b, hp)
            if why:
                out[d] = (f"on_wall: not on a wall with a better unbound plate (score "
                          f"{b.score:.2f}): {why}")
                break
        else:
            kept.append(d)
    return out
