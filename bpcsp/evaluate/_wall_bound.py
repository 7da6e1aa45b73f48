"""The wall the search bound, scored (``bpcsp measure-wall DIR --records OUT.jsonl``).

:func:`bpcsp.evaluate.measure_wall` scores :func:`~bpcsp.detectors.detect_wall`'s best
hypothesis.  Where the frame shows two walls -- at 85° along the wall the outlet is on,
the room's end wall 4-7 m ahead, seen square on -- both are hypotheses, and the
hierarchical search binds the one the target's own evidence picks (the best, else the
alternatives in rank order: ``HierarchyParams.alternatives_last``).  :func:`measure_bound`
scores that wall instead: the ``wall`` detection of each record written by ``bpcsp
detect --batch`` (no image is read and nothing is detected again), against the
renderer's wall of the target (``wall`` in the ground truth), with the same tolerances
and the same lines as ``measure-wall``.  A record without a wall detection counts as
no wall found; an image without a wall in view that got one is a false wall.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import Pose
from ._wall_measure import _pose_field, boundary_in_view, dataset_frames, wall_errors

__all__ = ["measure_bound", "bound_wall"]


def bound_wall(record: dict, source: str = "records") -> "tuple[Pose, str] | None":
    """(pose, accepted_because) of the ``wall`` detection in one record, or None."""
    dets = record.get("detections")
    if dets is None and "error" in record:
        return None     # an image detect --batch could not read: no wall found
    if not isinstance(dets, list):
        raise InputError("expected a list of detections", source=source, field="detections")
    for d in dets:
        if isinstance(d, dict) and d.get("entity") == "wall":
            try:
                return Pose(d["xyz"], d["quat_xyzw"]), str(d.get("accepted_because", ""))
            except (KeyError, TypeError, ValueError):
                raise InputError("a wall detection without a pose", source=source,
                                 field="detections") from None
    return None


def measure_bound(manifest_path, records_path, *, yaw_tol_deg: float = 1.0,
                  dist_tol_m: float = 0.02, out=None) -> dict:
    """Score the wall each record bound (see the module notes).

    Returns ``n, n_found, n_ok`` (images with the boundary in view), ``per_angle``
    {angle: (n_ok, n)}, ``no_wall`` (``n``, ``n_false``) and ``rows``."""
    from ..io import read_jsonl

    out = out or sys.stdout
    path = Path(records_path)
    if not path.is_file():
        raise InputError("no such records file", source=str(path))
    recs = {}
    for _, r in read_jsonl(path):
        if isinstance(r, dict) and isinstance(r.get("image"), str):
            recs[r["image"]] = r
    rows, empty = [], []
    for root, m, gt, gt_source, cam, cam_pose in dataset_frames(manifest_path):
        has_wall = boundary_in_view(gt)
        if not has_wall and "wall" in gt:
            continue
        rec = recs.get(m["image"])
        if rec is None:
            raise InputError(f"no record for {m['image']}", source=str(path))
        w = bound_wall(rec, str(path))
        row = dict(image=m["image"], angle=m.get("angle_deg"), scenario=m.get("scenario"),
                   found=w is not None, reason=w[1] if w else "no wall bound")
        if not has_wall:
            empty.append(row)
            continue
        if w is not None:
            ang, dd = wall_errors(w[0], _pose_field(gt, "wall", gt_source), cam_pose)
            row.update(yaw_deg=float(np.degrees(ang)), dist_m=float(dd),
                       ok=bool(np.degrees(ang) <= yaw_tol_deg and dd <= dist_tol_m))
        else:
            row.update(yaw_deg=float("nan"), dist_m=float("nan"), ok=False)
        rows.append(row)

    def line(name, sel):
        k = sum(r["ok"] for r in sel)
        n = len(sel)
        return (f"{name:>14s}: {k:3d}/{n:3d} bound walls within {100 * dist_tol_m:g} cm and "
                f"{yaw_tol_deg:g}° ({100 * k / max(n, 1):5.1f} %), found "
                f"{sum(r['found'] for r in sel):3d}")

    print(line("all", rows), file=out)
    angles = sorted({r["angle"] for r in rows if r["angle"] is not None})
    for a in angles:
        print(line(f"angle {a:g}°", [r for r in rows if r["angle"] == a]), file=out)
    n_false = sum(r["found"] for r in empty)
    if empty:
        print(f"{'no wall':>14s}: {n_false:3d}/{len(empty):3d} images without a wall in "
              f"view got one bound", file=out)
    for r in rows:
        if not r["ok"]:
            print(f"  miss {r['image']}: " + (r["reason"] if not r["found"] else
                  f"yaw {r['yaw_deg']:.3f}°, dist {100 * r['dist_m']:.2f} cm ({r['reason']})"),
                  file=out)
    for r in empty:
        if r["found"]:
            print(f"  false wall {r['image']}: {r['reason']}", file=out)
    return dict(n=len(rows), n_found=sum(r["found"] for r in rows),
                n_ok=int(sum(r["ok"] for r in rows)),
                per_angle={a: (int(sum(r["ok"] for r in rows if r["angle"] == a)),
                               sum(r["angle"] == a for r in rows)) for a in angles},
                no_wall=dict(n=len(empty), n_false=int(n_false)), rows=rows + empty)
