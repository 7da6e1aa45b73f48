"""A new object defined only in YAML: find a thermostat at 60 in, reject a copy at the
wrong height.

The thermostat is not part of bpcsp: its model (``thermostat_model.yaml``) and its
ontology entry (``thermostat.yaml``: on a wall, 60 in ± 4 in above the floor, facing
the camera) live next to this script. The script renders prop-wall scenes with the
synthesizer (``make_scene(extra_objects=...)``): the thermostat at 60 in, and the same
model 10 in too low (50 in, 0.35 m to its right) as a decoy. The robot's elevator is
raised 0.9 m (camera 1.4 m above the floor) and the arm pitched to centre both
in view (the camera looks about level). It then loads the bundled ontology merged with
the thermostat's, detects ``thermostat`` with :class:`bpcsp.detectors.Detector` and
prints the pose error against the ground truth and what became of the decoy.

Run::

    PYTHONPATH=. python examples/thermostat/detect_thermostat.py [--draw OUT_DIR] [--scenes N]

A copy far below the pose space (``--decoy-height "30 in"``) is never primed: the
sampler only places back-projections 56-64 in above the floor, so nothing is fitted to
it; the script then shows what the post-validator says about its true pose.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bpcsp.constraints import Ontology
from bpcsp.geometry import Pose, PoseArray
from bpcsp.detectors import Detector
from bpcsp.io import parse_camera_pose
from bpcsp.synth import default_camera, make_scene, render_scene

HERE = Path(__file__).resolve().parent
MODEL = HERE / "thermostat_model.yaml"
ONTOLOGY = HERE / "thermostat.yaml"
TARGET = "thermostat"

#: (viewing angle deg, distance m, repeat) of the scenes the script renders.
SCENES = ((0, 1.75, 0), (30, 2.0, 1), (45, 1.5, 2), (20, 2.25, 3))
#: Robot joints: elevator up 0.9 m; the arm pitched to centre thermostat and decoy.
JOINTS = {"elevator_joint": 0.9, "arm_joint": "centre"}
DECOY_HEIGHT = "50 in"
DECOY_OFFSET = 0.35           # metres to the viewer's right of the thermostat


def load_ontology() -> Ontology:
    """The bundled residential ontology with the thermostat's file merged in."""
    return Ontology.load("residential", ONTOLOGY)


def render(angle_deg: float, distance_m: float, repeat: int = 0, *, seed: int = 0,
           decoy_height=DECOY_HEIGHT, decoy_offset: float = DECOY_OFFSET):
    """One synthetic image (BGR) and its ground truth: the thermostat at 60 in on the
    prop wall and, unless ``decoy_height`` is None, the same model at that height as a
    decoy; the camera ``distance_m`` from the thermostat."""
    extra = [{"model": MODEL, "entity": TARGET, "height": "60 in"}]
    if decoy_height is not None:
        extra.append({"model": MODEL, "entity": TARGET, "height": decoy_height,
                      "offset": decoy_offset, "decoy": True})
    scene = make_scene("easy", angle_deg, distance_m, repeat, seed=seed, aim=TARGET,
                       extra_objects=extra, joints=dict(JOINTS))
    return render_scene(scene)


@dataclass
class Outcome:
    """What the detector made of one image."""

    result: object                    # bpcsp.engine.SenseResult
    detector: Detector
    truth: dict                       # ground truth of the thermostat
    decoy: dict | None                # ground truth of the decoy
    position_error_m: float = np.inf  # of the detection closest to the truth
    angle_error_deg: float = np.inf
    height_m: float = np.nan
    found: object = None              # that detection
    decoy_reported: bool = False
    decoy_rejections: list = field(default_factory=list)   # reasons of fits on the decoy
    decoy_pose_check: str = ""        # the post-validator on the decoy's true pose
    seconds: float = 0.0


def _pose(d: dict) -> Pose:
    return Pose(d["xyz"], d["quat_xyzw"])


def detect(image, gt: dict, ontology: Ontology | None = None) -> Outcome:
    """Detect the thermostat in ``image`` and compare with the ground truth ``gt``.

    A fit lies "on the decoy" when its outline's centre is within a quarter of the
    decoy's image width of the decoy's projected centre.
    """
    t0 = time.perf_counter()
    onto = ontology or load_ontology()
    camera_in_base = parse_camera_pose(gt["camera_pose"])
    # the raised camera looks at 60 in: the prop wall's foot is often below the image
    # while the room's far wall is in view, so a target not found on the wall seen is
    # also searched on its unbound pose space
    det = Detector(TARGET, default_camera(), camera_in_base, ontology=onto, fallback="always")
    res = det.detect(image)
    truth = next(o for o in gt["objects"] if o["entity"] == TARGET)
    decoy = next((d for d in gt["decoys"] if d.get("entity") == TARGET), None)
    out = Outcome(res, det, truth, decoy)
    true_pose = _pose(truth)
    if res.detections:
        best = min(res.detections,
                   key=lambda d: np.linalg.norm(d.pose_base.xyz - true_pose.xyz))
        out.found = best
        out.position_error_m = float(np.linalg.norm(best.pose_base.xyz - true_pose.xyz))
        out.angle_error_deg = float(np.degrees(best.pose_base.angle_to(true_pose)))
        out.height_m = float(best.pose_base.xyz[2])
    if decoy is not None:
        dpose = _pose(decoy)
        corners = np.asarray(decoy["corners_px"])
        centre = corners.mean(0)
        radius = 0.25 * float(np.ptp(corners[:, 0]))
        out.decoy_reported = any(np.linalg.norm(d.pose_base.xyz - dpose.xyz) < 0.3 or
                                 np.linalg.norm(d.corners_px.mean(0) - centre) < radius
                                 for d in res.detections)
        out.decoy_rejections = [r.reason for r in res.rejected
                                if np.linalg.norm(np.asarray(r.fitted_px).mean(0) - centre)
                                < radius]
        chk = det.pose_space.check(PoseArray.from_poses([dpose]))
        out.decoy_pose_check = chk.reasons[0] or "passes"
    out.seconds = time.perf_counter() - t0
    return out


def report(name: str, out: Outcome) -> str:
    lines = []
    if out.found is None:
        lines.append(f"{name}: thermostat NOT found ({len(out.result.rejected)} rejected fits)")
    else:
        d = out.found
        e = d.pose_base.xyz - np.asarray(out.truth["xyz"])
        lines.append(f"{name}: thermostat at xyz=({', '.join(f'{v:.3f}' for v in d.pose_base.xyz)})"
                     f" m, score {d.score:.2f}: error {out.position_error_m * 100:.1f} cm "
                     f"(dx {e[0] * 100:+.1f}, dy {e[1] * 100:+.1f}, dz {e[2] * 100:+.1f}), "
                     f"{out.angle_error_deg:.1f} deg  [{out.seconds * 1e3:.0f} ms]")
        others = [x for x in out.result.detections if x is not d]
        if others:
            lines.append(f"    also reported: {len(others)} other detection(s) at "
                         + ", ".join(f"z={x.pose_base.xyz[2]:.2f} m score {x.score:.2f}"
                                     for x in others))
    if out.decoy is not None:
        h = out.decoy["xyz"][2] / 0.0254
        verdict = "REPORTED (wrong)" if out.decoy_reported else "not reported"
        lines.append(f"    decoy at {h:.0f} in: {verdict}; fits on it rejected: "
                     f"{len(out.decoy_rejections)}")
        for r in dict.fromkeys(out.decoy_rejections):
            lines.append(f"      - {r}")
        if not out.decoy_rejections:
            lines.append(f"      (never primed; its true pose: {out.decoy_pose_check})")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--decoy-height", default=DECOY_HEIGHT,
                    help="height of the wrong-height copy, e.g. '50 in' or '30 in'; "
                         "'none' for no decoy")
    ap.add_argument("--draw", type=Path, help="folder for the images and annotated results")
    ap.add_argument("--scenes", type=int, default=len(SCENES),
                    help=f"render the first N of the {len(SCENES)} scenes")
    args = ap.parse_args(argv)
    decoy_h = None if args.decoy_height.lower() == "none" else args.decoy_height
    onto = load_ontology()
    kind = onto[TARGET]
    print(f"ontology {onto.name}: {TARGET} -> {kind.model()!r}; "
          + ", ".join(str(r) for r in kind.relations))
    t_all = time.perf_counter()
    errors, ok = [], True
    for angle, dist, rep in SCENES[:max(args.scenes, 1)]:
        image, gt = render(angle, dist, rep, seed=args.seed, decoy_height=decoy_h)
        out = detect(image, gt, onto)
        name = f"a{angle:02d}_d{dist:.2f}_r{rep}"
        print(report(name, out))
        errors.append(out.position_error_m)
        ok &= out.position_error_m <= 0.05 and not out.decoy_reported
        if args.draw:
            import cv2

            from bpcsp.cli._draw import draw_result

            args.draw.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(args.draw / f"{name}.png"), image)
            cv2.imwrite(str(args.draw / f"{name}_detected.png"),
                        draw_result(image, out.result, camera=out.detector.camera))
    e = np.array(errors) * 100
    print(f"position error: median {np.median(e):.1f} cm, max {e.max():.1f} cm over "
          f"{len(e)} images; {time.perf_counter() - t_all:.1f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
