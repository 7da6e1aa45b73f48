"""Hierarchical search: the wall first, then what lives on it (thesis 4.1, chapter 7).

``search(image, ...)`` detects the wall from the floor-wall boundary, binds it into the
SceneGraph, re-primes every other target on its collapsed pose space (a line along the
wall at the target's height, yaw fixed to the wall's) and senses.  A target whose pose
space is empty (the camera cannot see where it may be) is reported as such, not as an
error.  Without a wall the targets are searched on their unbound pose spaces; with a
wall, a target not found on it may be searched again without it (``fallback``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..constraints import SceneGraph, load_ontology
from ..detectors import Detector, detect_wall
from ..errors import InputError
from ..features import to_gray
from ..geometry import Camera, Pose

__all__ = ["SearchResult", "search", "wall_detection_dict"]


@dataclass(eq=False)
class SearchResult:
    """Per-target results of a hierarchical search.

    Attributes
    ----------
    wall : object or None
        The wall detection (:class:`bpcsp.detectors.WallResult`), falsy if none.
    results : dict
        target -> :class:`~bpcsp.engine.SenseResult`.
    pose_spaces : dict
        target -> the PoseSpace it was primed on.
    backprojections : dict
        target -> number of back-projections primed.
    times_ms : dict
    """

    wall: object
    results: dict
    pose_spaces: dict
    backprojections: dict
    scene: SceneGraph
    times_ms: dict = field(default_factory=dict)

    @property
    def detections(self) -> list:
        out = []
        for r in self.results.values():
            out.extend(r.detections)
        return out

    def to_dicts(self) -> list:
        out = []
        if self.wall:
            out.append(wall_detection_dict(self.wall))
        out.extend(d.to_dict() for d in self.detections)
        return out


def wall_detection_dict(wall) -> dict:
    """A wall in the detection interchange format (entity "wall")."""
    p: Pose = wall.pose
    corners = getattr(wall, "image_line", None)
    corners = [] if corners is None else np.asarray(corners, float).reshape(-1, 2)
    return {"entity": "wall", "frame": "base_link",
            "xyz": [round(float(v), 6) for v in p.xyz],
            "quat_xyzw": [round(float(v), 8) for v in p.quat_xyzw],
            "rpy": [round(float(v), 6) for v in p.rpy],
            "score": round(float(getattr(wall, "score", 1.0)), 6),
            "corners_px": [[round(float(u), 3), round(float(v), 3)] for u, v in corners],
            "n_features": int(getattr(wall, "n_features", len(corners) // 2 or 1))}


def search(image, camera: Camera, camera_in_base: Pose, targets=("wall", "outlet"), *,
           ontology=None, params=None, fraction: float = 0.5, wall_params=None,
           fallback: str | bool = "no-wall") -> SearchResult:
    """Wall first, bind it, re-prime the other targets on the collapsed pose space, sense.

    Parameters
    ----------
    image : ndarray
    camera : Camera
    camera_in_base : Pose
        Pose of camera_optical_frame in base_link.
    targets : sequence of str
        ``"wall"`` and ontology entities with models (``outlet``, ``light_switch``...).
    ontology : Ontology, optional
    params : SenseParams, optional
    fraction : float
        Sampler density (see :meth:`PoseSpace.sample`).
    fallback : {"no-wall", "always", "never"}
        "no-wall" (default): a target is searched on its unbound pose space only when
        no wall was found.  "always" (or True): also when a wall was bound but the
        target is not found on it (the outlet may be on another wall than the one
        found); it costs the unbound search on every image without the target.
        "never" (or False): only on the wall.
    """

    fallback = {True: "always", False: "never"}.get(fallback, fallback)
    if fallback not in ("no-wall", "always", "never"):
        raise InputError(f"expected 'no-wall', 'always' or 'never', got "
                         f"{fallback!r}", field="fallback")
    onto = ontology or load_ontology()
    targets = list(targets)
    for t in targets:
        if t != "wall" and (t not in onto or onto[t].model_name is None):
            raise InputError(f"unknown target {t!r}; known targets: wall, "
                             f"{', '.join(onto.targets())}", field="targets")
    gray = to_gray(image)
    scene = SceneGraph(onto, camera, camera_in_base)
    times = {}
    wall = None
    if "wall" in targets:
        t0 = time.perf_counter()
        wall = detect_wall(gray, camera, camera_in_base, params=wall_params)
        times["wall"] = (time.perf_counter() - t0) * 1e3
        if wall:
            scene.bind("wall", wall.pose)
    results, spaces, nbp = {}, {}, {}
    for t in targets:
        if t == "wall":
            continue
        t0 = time.perf_counter()
        det = Detector(t, camera, camera_in_base, scene=scene, params=params, ontology=onto,
                       fraction=fraction)
        det.prime()
        results[t] = det.detect(gray)
        spaces[t] = det.pose_space
        nbp[t] = len(det.primed)
        if fallback == "always" and wall and not results[t].detections:
            # nothing on the wall we found: widen the search to the unbound pose space
            # (the wall may be a different one, or the target's edges too weak for
            # the few back-projections of the line)
            free_scene = SceneGraph(onto, camera, camera_in_base)
            det2 = Detector(t, camera, camera_in_base, scene=free_scene, params=params,
                            ontology=onto, fraction=fraction)
            det2.prime()
            first = results[t]
            results[t] = det2.detect(gray)
            results[t].counts["fallback"] = "unbound pose space"
            for k, v in first.times_ms.items():      # the time of both attempts counts
                results[t].times_ms[k] = results[t].times_ms.get(k, 0.0) + v
            spaces[t] = det2.pose_space
            nbp[t] += len(det2.primed)
        times[t] = (time.perf_counter() - t0) * 1e3
    return SearchResult(wall, results, spaces, nbp, scene, times)
