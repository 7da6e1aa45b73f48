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
from ..io import output_line, wall_record

__all__ = ["SearchResult", "search"]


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
        """Detection records: the wall found (entity ``wall``, its floor line in
        ``corners_px``), then the objects, with ``parent: "wall"`` for those found on it."""
        out = [wall_record(self.wall)] if self.wall else []
        for t, r in self.results.items():
            out.extend(d.to_dict(parent=self.parent_of(t)) for d in r.detections)
        return out

    def parent_of(self, target: str) -> str | None:
        """The wall ``target`` was found on (``"wall"``), None if searched unbound."""
        if not self.wall or target not in self.results:
            return None
        return None if self.results[target].counts.get("fallback") else "wall"

    def output_line(self, image_name: str, target: str, *, timing: dict | None = None) -> dict:
        """The batch output line of ``target``: the wall bound, then its detections."""
        return output_line(image_name, self.results[target], timing=timing,
                           walls=[self.wall] if self.wall else (),
                           parent=self.parent_of(target))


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
