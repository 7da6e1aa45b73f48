"""Bottom-up Canny vs top-down primed edge sensing on a cover seen edge-on (85 degrees).

Renders a low-contrast frame (a white cover on a white wall: a sliver 2-3 px wide),
predicts the plate's silhouette from the ground-truth pose (as a bound wall's
back-projection would), and draws side by side: the frame, what bottom-up Canny
(``extract_oriented_edges``) reports, and what top-down sensing measures along the
prediction.  With ``--sweep N`` it also counts, over N seeds per protocol distance, how
often each of the two long vertical edges is found either way.

    python examples/topdown_sensing.py [OUT.png] [--sweep N]
"""

from __future__ import annotations

import sys
import time

import cv2
import numpy as np

from bpcsp.features import (EdgeParams, FrameGradient, extract_oriented_edges, segment_coverage,
                            polarity_towards, sense_edges, silhouette_segments)
from bpcsp.features._draw import draw_edges, draw_sensing
from bpcsp.geometry import Pose
from bpcsp.features import to_gray
from bpcsp.model import ObjectModel
from bpcsp.synth import make_scene, render_scene

MODEL = ObjectModel.load("outlet_cover")


def frame(scenario="low-contrast", angle=85.0, distance=2.0, seed=0):
    scene = make_scene(scenario, angle, distance, seed % 10, seed=seed)
    img, gt = render_scene(scene)
    cib = Pose(gt["camera_pose"]["xyz"], gt["camera_pose"]["quat_xyzw"])
    o = gt["objects"][0]
    in_cam = cib.inverse().compose(Pose(o["xyz"], o["quat_xyzw"]))
    p1, p2, owner, edge = silhouette_segments(MODEL.points, MODEL.edges, MODEL.thickness,
                                              lambda q: scene.camera.project(q, in_cam))
    return img, to_gray(img), p1, p2, owner, edge


def measure(gray, p1, p2, owner):
    centre = 0.5 * (p1.mean(0) + p2.mean(0))
    grad = FrameGradient.from_gray(gray)
    return sense_edges(grad, p1, p2, owner=owner,
                       polarity=polarity_towards(p1, p2, centre, 1), choose_sign=True)


def picture(out="docs/topdown_sensing.png", seed=3, distance=2.0, scale=8):
    img, gray, p1, p2, owner, edge = frame(distance=distance, seed=seed)
    res = measure(gray, p1, p2, owner)
    edges = extract_oriented_edges(gray)
    ep = EdgeParams()
    canny = cv2.Canny(cv2.GaussianBlur(gray, (0, 0), ep.blur_sigma), ep.canny_low,
                      ep.canny_high, L2gradient=True)
    c = 0.5 * (p1.mean(0) + p2.mean(0))
    roi = (c[0] - 14, c[1] - 26, c[0] + 14, c[1] + 26)
    left = draw_edges(img, edges.subset(np.zeros(len(edges), bool)), roi=roi, scale=scale)
    mid = draw_edges(gray, edges, roi=roi, scale=scale, canny=canny)
    for a, b in zip(p1, p2):        # the prediction, for reference, thin
        cv2.line(mid, tuple(np.round((a - np.floor(roi[:2]) + 0.5) * scale).astype(int)),
                 tuple(np.round((b - np.floor(roi[:2]) + 0.5) * scale).astype(int)),
                 (255, 160, 0), 1, cv2.LINE_AA)
    right = draw_sensing(gray, p1, p2, res, roi=roi, scale=scale)
    panels = []
    titles = ("frame (85 deg, low contrast)", "bottom-up: Canny + edges",
              "top-down: sensed samples")
    for p, t in zip((left, mid, right), titles):
        bar = np.full((28, p.shape[1], 3), 255, np.uint8)
        cv2.putText(bar, t, (4, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        panels.append(np.vstack([bar, p]))
        panels.append(np.full((panels[-1].shape[0], 6, 3), 255, np.uint8))
    sheet = np.hstack(panels[:-1])
    legend = np.full((44, sheet.shape[1], 3), 255, np.uint8)
    cv2.putText(legend, "blue: predicted silhouette   green: supported   yellow: edge off the"
                " prediction   red: none", (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0),
                1, cv2.LINE_AA)
    cov = [segment_coverage(edges, p1[edge == k][0], p2[edge == k][0]) for k in (1, 3)]
    cv2.putText(legend, f"long edges: Canny covers {cov[0]:.0%} / {cov[1]:.0%}; top-down "
                f"support {res.support[edge == 1][0]:.0%} / {res.support[edge == 3][0]:.0%}"
                f" (sigma {res.sigma:.2f} gray/px)", (4, 36), cv2.FONT_HERSHEY_SIMPLEX, 0.38,
                (0, 0, 0), 1, cv2.LINE_AA)
    sheet = np.vstack([sheet, legend])
    cv2.imwrite(out, sheet)
    return out, cov, [float(res.support[edge == k][0]) for k in (1, 3)]


def sweep(n: int, scenario="low-contrast"):
    """Per distance: fraction of frames in which each long edge is found (support >= 0.5
    top-down; >= 50 % covered within 1 px bottom-up)."""
    rows = []
    for distance in (1.5, 1.75, 2.0, 2.25):
        found = []
        for seed in range(n):
            _, gray, p1, p2, owner, edge = frame(scenario, 85, distance, seed)
            t0 = time.perf_counter()
            grad = FrameGradient.from_gray(gray)
            t_grad = time.perf_counter() - t0
            centre = 0.5 * (p1.mean(0) + p2.mean(0))
            t0 = time.perf_counter()
            res = sense_edges(grad, p1, p2, owner=owner, choose_sign=True,
                              polarity=polarity_towards(p1, p2, centre, 1))
            t_top = time.perf_counter() - t0
            t0 = time.perf_counter()
            edges = extract_oriented_edges(gray)
            t_bottom = time.perf_counter() - t0
            found.append([res.support[edge == 1][0] >= 0.5, res.support[edge == 3][0] >= 0.5,
                          segment_coverage(edges, p1[edge == 1][0], p2[edge == 1][0]) >= 0.5,
                          segment_coverage(edges, p1[edge == 3][0], p2[edge == 3][0]) >= 0.5,
                          t_top, t_bottom, t_grad])
        f = np.array(found, float)
        rows.append((distance, *f[:, :4].mean(0), np.median(f[:, 4]), np.median(f[:, 5]),
                     np.median(f[:, 6])))
        print(f"{scenario} 85deg {distance:.2f} m: top-down right {rows[-1][1]:.0%} left "
              f"{rows[-1][2]:.0%} | Canny right {rows[-1][3]:.0%} left {rows[-1][4]:.0%} | "
              f"median ms: frame gradient {rows[-1][7] * 1e3:.1f}, sensing "
              f"{rows[-1][5] * 1e3:.2f}, Canny edges {rows[-1][6] * 1e3:.1f}", flush=True)
    return rows


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    n = 0
    if "--sweep" in argv:
        i = argv.index("--sweep")
        n = int(argv[i + 1])
        del argv[i:i + 2]
    out = argv[0] if argv else "docs/topdown_sensing.png"
    path, cov, sup = picture(out)
    print(f"wrote {path}: Canny covers the long edges {cov[0]:.0%} / {cov[1]:.0%}, "
          f"top-down support {sup[0]:.0%} / {sup[1]:.0%}")
    if n:
        sweep(n)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
