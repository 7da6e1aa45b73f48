"""The detection record (DESIGN.md section 6): one schema for every command.

Every detection -- an outlet, a switch, a wall, a rejected candidate -- goes out as one
JSON object with these keys, in this order:

========== ===================================================================
entity     ontology entity (``outlet``, ``light_switch``, ``wall``, ...)
frame      frame of the pose (``base_link``; the fixed frame in streams)
xyz        position of the object frame, metres
quat_xyzw  orientation of the object frame (x, y, z, w)
rpy        the same as intrinsic Z-Y-X Euler angles, written (roll, pitch, yaw), rad
score      0..1 (wave-2 strength at the final pose; a wall's support)
corners_px model points projected at the final pose, pixels; a wall: its floor line
n_features image features supporting it (a wall: ridge points fitted)
========== ===================================================================

and, where they apply: ``parent`` (the wall an object was found on), ``covariance``
(6x6 row-major, translation then rotation), ``track`` (stream track id), ``valid`` and
``reason`` (a rejected candidate: which constraint it broke), and entity-specific
extras after them (a wall's ``confidence``, ``distance_m``...).

An output line of ``detect`` / ``detect --batch`` / ``search`` is
``{"image", "detections": [records...], "timing_ms": {...}}``, or
``{"image", "error"}`` for an input that could not be processed.
"""

from __future__ import annotations

import numpy as np

__all__ = ["detection_record", "wall_record", "rejected_record", "output_line",
           "RECORD_KEYS"]

#: The keys every detection record has, in order.
RECORD_KEYS = ("entity", "frame", "xyz", "quat_xyzw", "rpy", "score", "corners_px",
               "n_features")


def _round(values, digits):
    return [round(float(v), digits) for v in values]


def detection_record(entity: str, pose, *, score: float, corners_px, n_features: int,
                     frame: str = "base_link", parent: str | None = None,
                     covariance=None, track=None, extra: dict | None = None) -> dict:
    """One detection as a JSON-ready dict (the schema in the module notes)."""
    corners = np.asarray(corners_px if corners_px is not None else np.zeros((0, 2)),
                         float).reshape(-1, 2)
    rec = {"entity": entity, "frame": frame,
           "xyz": _round(pose.xyz, 6), "quat_xyzw": _round(pose.quat_xyzw, 8),
           "rpy": _round(pose.rpy, 6), "score": round(float(score), 6),
           "corners_px": [[round(float(u), 3), round(float(v), 3)] for u, v in corners],
           "n_features": int(n_features)}
    if parent is not None:
        rec["parent"] = parent
    if covariance is not None:
        rec["covariance"] = _round(np.asarray(covariance, float).ravel(), 9)
    if track is not None:
        rec["track"] = track
    if extra:
        rec.update(extra)
    return rec


def rejected_record(det) -> dict:
    """A rejected candidate: its record plus ``valid: false`` and the ``reason``."""
    return detection_record(det.entity, det.pose_base, score=det.score,
                            corners_px=det.corners_px, n_features=det.n_features,
                            extra={"valid": False, "reason": det.reason,
                                   "strength": round(float(det.strength), 4)})


def wall_record(wall, *, entity: str = "wall") -> dict:
    """A found wall (:class:`~bpcsp.detectors.WallResult`, or one of its alternative
    hypotheses) as a detection record: its frame in base_link, the measured floor line
    in ``corners_px`` (empty for an unrefined hypothesis), its ``confidence`` and why it
    was accepted."""
    extra = {"distance_m": round(float(wall.distance), 6)}
    confidence = getattr(wall, "confidence", None)
    if confidence is not None:
        extra["confidence"] = round(float(confidence), 6)
    because = getattr(wall, "accepted_because", None) or getattr(wall, "reason", None)
    if because:
        extra["accepted_because"] = because
    considered = (getattr(wall, "details", None) or {}).get("considered")
    if considered:                   # the hierarchical search's wall hypotheses
        extra["considered"] = considered
    return detection_record(entity, wall.pose, score=getattr(wall, "score", confidence or 0.0),
                            corners_px=getattr(wall, "bottom_line_px", None),
                            n_features=getattr(wall, "n_points", 0), extra=extra)


def output_line(image_name: str, result, *, timing: dict | None = None) -> dict:
    """A detect / batch output line: the image's detections (the wall they were
    searched on first, when there is one) and the time of each step."""
    t = dict(result.times_ms)
    if timing:
        t.update(timing)
    t["total"] = sum(v for k, v in t.items() if k != "total")
    wall = getattr(result, "wall", None)
    detections = [wall_record(wall)] if wall else []
    parent = getattr(result, "parent", None)
    detections += [d.to_dict(parent=parent) for d in result.detections]
    return {"image": image_name, "detections": detections,
            "timing_ms": {k: round(float(v), 3) for k, v in t.items()}}
