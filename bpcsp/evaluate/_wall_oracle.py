"""What the wall costs the target search (``bpcsp measure-wall DIR --search``).

:func:`search_with_true_wall` runs the default (hierarchical) search on every image of a
synthesized data set twice: as a user runs it (the wall detected in the frame), and with
the renderer's wall given in its place (the hierarchy's first level made perfect, also
where the floor line is out of view and no detector could find it; images without a
wall in view run as they are).  Per cell it prints the true-positive,
strict and false-positive rates of both, and sorts every miss: one **only with the
detected wall** is the wall detector's (a wrong wall bound, none found), one **with the
true wall too** is the target sensing's (a faint cover, an occluder) -- the two are
different work.
"""

from __future__ import annotations

import sys

import numpy as np

__all__ = ["search_with_true_wall"]


def _true_wall(gt: dict, cam_pose, source: str):
    """The renderer's wall as a :class:`~bpcsp.detectors.WallResult` of confidence 1
    (1 cm, 0.5 degrees: a wall fit's own sigmas at 2 m)."""
    from ..detectors import WallResult
    from ._wall_measure import _pose_field

    pose = _pose_field(gt, "wall", source)
    n = pose.rotation.as_matrix()[:2, 0]
    c = np.asarray(cam_pose.xyz[:2], float)
    return WallResult(pose, score=1.0, reason="ground truth", confidence=1.0,
                      distance=abs(float(n @ (c - np.asarray(pose.xyz[:2], float)))),
                      distance_sigma=0.01, yaw_sigma=float(np.radians(0.5)),
                      details={"from": "ground truth"})


def search_with_true_wall(manifest_path, *, out=None, verbose: bool = False) -> dict:
    """Score the default search with the detected wall and with the true wall given.

    Parameters
    ----------
    manifest_path : path
        ``manifest.jsonl`` written by :func:`bpcsp.synth.write_dataset`, or its folder.
    out : file, optional
        Where to print (stdout); ``verbose`` prints every image whose two runs differ
        or that misses in both.

    Returns
    -------
    dict
        ``cells`` {(scenario, angle): {"n", "detected": (tp, strict, fp),
        "true": (tp, strict, fp)}}, ``wall_misses`` (missed only with the detected
        wall), ``sensing_misses`` (missed with the true wall too), ``true_wall_fp``
        (a false positive only with the true wall) and ``rows``.
    """
    from ..detectors import Detector
    from ..io import read_image
    from ._scoring import score_image
    from ._wall_measure import boundary_in_view, dataset_frames

    out = out or sys.stdout
    rows = []
    for root, m, gt, gt_source, camera, cam_pose in dataset_frames(manifest_path):
        target = m.get("target", gt.get("target"))
        if not isinstance(target, str) or not gt.get("objects"):
            continue                                # a scene without a target
        image = read_image(root / m["image"])      # in colour, as detect reads it
        det = Detector(target, camera, cam_pose)
        scores = []
        in_view = "wall" in gt and bool(gt.get("wall_in_view", boundary_in_view(gt)))
        for wall in (None, _true_wall(gt, cam_pose, gt_source) if in_view else None):
            res = det.detect(image, wall=wall)
            s = score_image([d.to_dict() for d in res.detections], gt, entity=target)
            scores.append((int(s.tp > 0), int(s.strict > 0), int(s.n_fp > 0)))
        row = dict(image=m["image"], scenario=str(m.get("scenario")),
                   angle=m.get("angle_deg"), detected=scores[0], true=scores[1])
        rows.append(row)
        if verbose and (row["detected"] != row["true"] or not row["true"][0]):
            print(f"{row['image']:50s} detected wall TP/strict/FP {row['detected']}  "
                  f"true wall {row['true']}", file=out)
    cells: dict = {}
    for r in rows:
        c = cells.setdefault((r["scenario"], r["angle"]), dict(n=0, detected=[0, 0, 0],
                                                                true=[0, 0, 0]))
        c["n"] += 1
        for k in ("detected", "true"):
            c[k] = [a + b for a, b in zip(c[k], r[k])]

    def pct(x, n):
        return f"{100 * x / n:5.1f}" if n else "    -"

    print(f"{'cell':24s} {'n':>4s}   {'detected wall: TP strict FP':>28s}   "
          f"{'true wall: TP strict FP':>24s}", file=out)
    for (sc, ang), c in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1] or 0)):
        n = c["n"]
        print(f"{sc + ' ' + format(ang or 0, 'g') + ' deg':24s} {n:4d}   "
              f"{pct(c['detected'][0], n):>12s} {pct(c['detected'][1], n)} "
              f"{pct(c['detected'][2], n)}   {pct(c['true'][0], n):>12s} "
              f"{pct(c['true'][1], n)} {pct(c['true'][2], n)}", file=out)
    n = len(rows)
    tot = {k: [sum(r[k][i] for r in rows) for i in range(3)] for k in ("detected", "true")}
    print(f"{'all':24s} {n:4d}   {pct(tot['detected'][0], n):>12s} "
          f"{pct(tot['detected'][1], n)} {pct(tot['detected'][2], n)}   "
          f"{pct(tot['true'][0], n):>12s} {pct(tot['true'][1], n)} {pct(tot['true'][2], n)}",
          file=out)
    wall_misses = [r["image"] for r in rows if r["true"][0] and not r["detected"][0]]
    sensing = [r["image"] for r in rows if not r["true"][0]]
    true_fp = [r["image"] for r in rows if r["true"][2] and not r["detected"][2]]
    print(f"misses only with the detected wall (the wall's): {len(wall_misses)}; "
          f"with the true wall too (the target sensing's): {len(sensing)}; "
          f"a false positive only with the true wall: {len(true_fp)}", file=out)
    return dict(cells=cells, wall_misses=wall_misses, sensing_misses=sensing,
                true_wall_fp=true_fp, rows=rows)
