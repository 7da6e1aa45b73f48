"""Accuracy of the wall detector on a synthesized data set (``bpcsp measure-wall DIR``).

:func:`measure` runs :func:`bpcsp.detectors.detect_wall` over a data set written by
:func:`bpcsp.synth.write_dataset` and prints the fraction of images (with the floor–wall
boundary in view) whose wall plane is within 2 cm and 1° of the renderer's, per angle
and per scenario, and how many images *without* a wall in view got one anyway.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import Pose

__all__ = ["wall_errors", "measure", "boundary_in_view", "dataset_frames"]


def wall_errors(estimate: Pose, truth: Pose, camera_in_base: Pose) -> tuple[float, float]:
    """(yaw error in radians, distance error in metres) between two wall planes.

    The yaw error is the angle between the two horizontal normals; the distance error is
    the difference of the horizontal distances from the camera centre to the planes.
    The origins' positions along the wall do not enter.
    """
    c = np.array(camera_in_base.xyz[:2])
    out = []
    for w in (estimate, truth):
        nx = w.rotation.as_matrix()[:2, 0]
        nx = nx / np.linalg.norm(nx)
        out.append((nx, float(nx @ (c - np.array(w.xyz[:2])))))
    (n1, d1), (n2, d2) = out
    ang = float(np.arccos(np.clip(n1 @ n2, -1.0, 1.0)))
    return ang, abs(d1 - d2)


def _pose_field(gt: dict, key: str, source: str) -> Pose:
    """``gt[key]`` as a Pose (a mapping with ``xyz`` and ``quat_xyzw``), or an InputError
    naming the ground-truth file and the key."""
    d = gt.get(key)
    if not isinstance(d, dict):
        raise InputError(f"expected a mapping with xyz and quat_xyzw, got {d!r:.40}",
                         source=source, field=key)
    try:
        return Pose(d["xyz"], d["quat_xyzw"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"not a pose ({str(exc).splitlines()[0] if str(exc) else exc!r})",
                         source=source, field=key) from None


def boundary_in_view(gt: dict) -> bool:
    """Whether a ground-truth record has a wall whose floor line is in view.

    Reads ``floor_line_visible`` (of the main wall) when the renderer writes it, else
    ``baseboard_visible`` (the protocol's renderer: the baseboard stands on the floor
    line)."""
    if "wall" not in gt:
        return False
    return bool(gt.get("floor_line_visible", gt.get("baseboard_visible", True)))


def dataset_frames(manifest_path):
    """The frames of a data set written by :func:`bpcsp.synth.write_dataset`: yields
    (root folder, manifest line, ground truth, its file name, Camera, camera pose).

    Strict: every line a JSON object naming its image and ground truth (errors name the
    file and line); the ground truth read as the scorer reads it; each camera_info read
    once.  ``manifest_path`` is ``manifest.jsonl`` or its folder."""
    from ..io import read_camera_info, read_manifest
    from ._scoring import read_ground_truth

    path = Path(manifest_path)
    if path.is_dir():
        path = path / "manifest.jsonl"
    if not path.is_file():
        raise InputError("no such manifest", source=str(path))
    root = path.parent
    cams: dict = {}
    for m in read_manifest(path, strict=True, require=("image", "ground_truth")):
        gt_source = str(root / m["ground_truth"])
        gt = read_ground_truth(root / m["ground_truth"])
        ci = m.get("camera_info", gt.get("camera_info"))
        if not isinstance(ci, str):
            raise InputError(f"expected a camera_info file name, got {ci!r:.40}",
                             source=gt_source, field="camera_info")
        if ci not in cams:
            cams[ci] = read_camera_info(root / ci)
        yield root, m, gt, gt_source, cams[ci], _pose_field(gt, "camera_pose", gt_source)


def measure(manifest_path, *, params=None, yaw_tol_deg: float = 1.0,
            dist_tol_m: float = 0.02, out=None, verbose: bool = False) -> dict:
    """Run :func:`~bpcsp.detectors.detect_wall` over a synthesized data set and print the accuracy.

    Parameters
    ----------
    manifest_path : path
        ``manifest.jsonl`` written by :func:`bpcsp.synth.write_dataset`, or its folder.
    params : WallParams, optional
    yaw_tol_deg, dist_tol_m : float
        A wall is correct when its yaw and plane distance are within these.
    out : file, optional
        Where to print (stdout).  ``verbose`` prints one line per image.

    Returns
    -------
    dict
        ``n, n_found, n_ok, fraction`` overall (images with the boundary in view),
        ``per_angle`` and ``per_scenario`` {key: same}, ``median_yaw_deg,
        median_dist_m`` (over detections), ``median_ms``, ``no_wall`` (``n`` images
        without a wall in view, ``n_false`` of them with a wall reported), ``n_wrong``
        (walls found that are not the true one within the tolerance) and ``rows``.
    """
    from ..io import read_image
    from ..detectors.wall import detect_wall

    out = out or sys.stdout
    rows, empty = [], []
    for root, m, gt, gt_source, cam, cam_pose in dataset_frames(manifest_path):
        has_wall = boundary_in_view(gt)
        if not has_wall and "wall" in gt:
            continue          # a wall, but its foot out of view: neither kind
        res = detect_wall(read_image(root / m["image"]), cam, cam_pose, params=params)
        row = dict(image=m["image"], scenario=m.get("scenario"), angle=m.get("angle_deg"),
                   distance=m.get("distance_m"), found=bool(res), reason=res.reason,
                   ms=res.timing_ms, confidence=float(res.confidence))
        if not has_wall:
            empty.append(row)
            if verbose:
                print(f"{row['image']:45s} {'FALSE WALL' if res else 'no wall ok'} "
                      f"{row['ms']:5.1f} ms {row['reason']}", file=out)
            continue
        truth = _pose_field(gt, "wall", gt_source)
        if res:
            ang, dd = wall_errors(res.pose, truth, cam_pose)
            row.update(yaw_deg=float(np.degrees(ang)), dist_m=dd,
                       ok=bool(np.degrees(ang) <= yaw_tol_deg and dd <= dist_tol_m),
                       height=res.baseboard_height)
            # another real wall of the room (a corner wall) rather than a box's edge
            walls = gt.get("walls") or ()
            others = [_pose_field({f"walls[{k}]": w}, f"walls[{k}]", gt_source)
                      for k, w in enumerate(walls if isinstance(walls, list) else ())
                      if not isinstance(w, dict) or (w.get("name") != "main" and w.get("in_view"))]
            row["other_wall"] = any(
                np.degrees(e[0]) <= yaw_tol_deg and e[1] <= dist_tol_m
                for e in (wall_errors(res.pose, o, cam_pose) for o in others))
        else:
            row.update(yaw_deg=float("nan"), dist_m=float("nan"), ok=False)
        rows.append(row)
        if verbose:
            print(f"{row['image']:45s} {'ok ' if row['ok'] else 'BAD'} "
                  f"yaw {row['yaw_deg']:6.3f}° dist {100 * row['dist_m']:6.2f} cm "
                  f"conf {row['confidence']:.2f} {row['ms']:5.1f} ms {row['reason']}", file=out)

    def summary(sel):
        n = len(sel)
        found = [r for r in sel if r["found"]]
        ok = sum(r["ok"] for r in sel)
        return dict(n=n, n_found=len(found), n_ok=int(ok), fraction=ok / n if n else float("nan"),
                    median_yaw_deg=float(np.median([r["yaw_deg"] for r in found])) if found
                    else float("nan"),
                    median_dist_m=float(np.median([r["dist_m"] for r in found])) if found
                    else float("nan"))

    result = summary(rows)
    result["per_angle"] = {a: summary([r for r in rows if r["angle"] == a])
                           for a in sorted({r["angle"] for r in rows if r["angle"] is not None})}
    result["per_scenario"] = {s: summary([r for r in rows if r["scenario"] == s])
                              for s in sorted({str(r["scenario"]) for r in rows})}
    times = [r["ms"] for r in rows + empty]
    result["median_ms"] = float(np.median(times)) if times else float("nan")
    result["no_wall"] = dict(n=len(empty), n_false=sum(r["found"] for r in empty))
    result["rows"] = rows

    def fmt(name, s):
        return (f"{name:>14s}: {s['n_ok']:3d}/{s['n']:3d} within {dist_tol_m * 100:g} cm and "
                f"{yaw_tol_deg:g}° ({100 * s['fraction']:5.1f} %), found {s['n_found']:3d}, "
                f"median |yaw| {s['median_yaw_deg']:.3f}°, median |dist| "
                f"{100 * s['median_dist_m']:.2f} cm")

    print(fmt("all", result), file=out)
    for a, s in result["per_angle"].items():
        print(fmt(f"angle {a:g}°", s), file=out)
    for sc, s in result["per_scenario"].items():
        print(fmt(sc, s), file=out)
    n_other = sum(bool(r.get("other_wall")) and not r["ok"] for r in rows)
    result["n_other_wall"] = n_other
    if n_other:
        print(f"{'other wall':>14s}: {n_other:3d} of the misses are another wall of the "
              f"room in view (within the same tolerance)", file=out)
    # what a search that binds every wall found gets: the right wall, or a wrong one
    n_found = result["n_found"]
    n_wrong = sum(r["found"] and not r["ok"] for r in rows)
    result["n_wrong"] = n_wrong
    if n_found:
        print(f"{'bound':>14s}: {n_found - n_wrong:3d}/{n_found:3d} walls found are the "
              f"true one ({100 * (n_found - n_wrong) / n_found:5.1f} %), {n_wrong:3d} wrong "
              f"({100 * n_wrong / len(rows):5.1f} % of the images)", file=out)
    if empty:
        print(f"{'no wall':>14s}: {result['no_wall']['n_false']:3d}/{len(empty):3d} images "
              f"without a wall in view got one", file=out)
    print(f"{'median time':>14s}: {result['median_ms']:.1f} ms per image", file=out)
    for r in rows:
        if not r["ok"]:
            print(f"  miss {r['image']}: " + (r["reason"] if not r["found"] else
                  f"yaw {r['yaw_deg']:.3f}°, dist {100 * r['dist_m']:.2f} cm"), file=out)
    for r in empty:
        if r["found"]:
            print(f"  false wall {r['image']}: {r['reason']}", file=out)
    return result
