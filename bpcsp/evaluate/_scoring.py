"""Scoring detections against ground truth (thesis 5.5 and chapter 6).

A detection is a true positive when its 3-D distance to a ground-truth object of the
same entity is below the acceptance radius (0.3 m); when several detections fall in
one region the closest is the true positive and the others are false positives, as
are all detections outside every region. Pose errors of a true positive come from the
relative transform ``gt⁻¹ ∘ detection`` (what the thesis queried from tf).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..io import read_jsonl, read_manifest

__all__ = ["ImageScore", "Match", "ImageRecord", "RunResult", "score_image", "evaluate_run",
           "rotation_errors", "read_jsonl", "MANIFEST_KEYS", "ACCEPTANCE_RADIUS_M",
           "STRICT_TRANSLATION_M", "STRICT_ROTATION_RAD"]

#: Thesis 5.5: a detection within this 3-D distance of ground truth is a true positive.
ACCEPTANCE_RADIUS_M = 0.3
#: Strict accuracy (not in the thesis): a true positive within 2 cm ...
STRICT_TRANSLATION_M = 0.02
#: ... and 2° (geodesic angle of the relative rotation).
STRICT_ROTATION_RAD = math.radians(2.0)


# --------------------------------------------------------------------------- poses


def _vector(obj: Mapping[str, Any], key: str, n: int, where: str) -> np.ndarray:
    value = obj.get(key)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"expected {n} finite numbers, got {value!r}", source=where, field=key)
    return arr


def _pose(obj: Mapping[str, Any], where: str) -> tuple[np.ndarray, Rotation]:
    """Translation and rotation of a detection / ground-truth object / camera pose."""
    xyz = _vector(obj, "xyz", 3, where)
    if obj.get("quat_xyzw") is not None:
        q = _vector(obj, "quat_xyzw", 4, where)
        if np.linalg.norm(q) < 1e-9:
            raise InputError("zero quaternion", source=where, field="quat_xyzw")
        rot = Rotation.from_quat(q)
    elif obj.get("rpy") is not None:
        roll, pitch, yaw = _vector(obj, "rpy", 3, where)
        rot = Rotation.from_euler("ZYX", [yaw, pitch, roll])
    else:
        raise InputError("needs 'quat_xyzw' or 'rpy'", source=where, field="quat_xyzw")
    return xyz, rot


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap angles to (-pi, pi]."""
    out = np.mod(np.asarray(angle, dtype=float) + np.pi, 2 * np.pi) - np.pi
    return np.where(out <= -np.pi, out + 2 * np.pi, out)


def rotation_errors(gt: Rotation, det: Rotation) -> tuple[float, float, np.ndarray]:
    """Rotation error of a detection, thesis-style and geodesic.

    Parameters
    ----------
    gt, det : scipy Rotation
        Orientation of the ground-truth and the detection frame in the same parent frame.

    Returns
    -------
    thesis_rad : float
        ``|droll| + |dpitch| + |dyaw|`` of the relative rotation ``gt⁻¹ ∘ det``
        (rpy with R = Rz(yaw)·Ry(pitch)·Rx(roll), each wrapped to (-pi, pi]) — the
        thesis's "sum of pitch/roll/yaw difference".
    geodesic_rad : float
        Angle of the relative rotation, in [0, pi].
    rpy_rad : (3,) array
        The wrapped (roll, pitch, yaw) of the relative rotation.

    References
    ----------
    Thesis 5.5 and the introduction of chapter 6.
    """
    rel = gt.inv() * det
    yaw, pitch, roll = rel.as_euler("ZYX")
    rpy = _wrap(np.array([roll, pitch, yaw]))
    return float(np.abs(rpy).sum()), float(rel.magnitude()), rpy


# --------------------------------------------------------------------------- one image


@dataclass(frozen=True)
class Match:
    """A true positive: detection ``det_index`` matched to ground-truth object ``gt_index``.

    Errors are in metres and radians; ``rpy_err_rad`` is (roll, pitch, yaw) of
    ``gt⁻¹ ∘ detection``.
    """

    gt_index: int
    det_index: int
    trans_err: float
    rot_err_thesis_rad: float
    rot_err_geodesic_rad: float
    rpy_err_rad: tuple[float, float, float]
    strict: bool


@dataclass(frozen=True)
class ImageScore:
    """Score of one image for one target entity.

    Attributes
    ----------
    tp : bool
        At least one ground-truth object of the entity has a detection within the radius.
    n_fp : int
        Detections of the entity that are false positives (outside every acceptance
        region, or not the closest one inside a region).
    trans_err, rot_err_thesis_rad, rot_err_geodesic_rad : float or None
        Errors (m, rad) of the true positive; with several ground-truth objects, of the
        true positive with the smallest translation error. ``None`` without a TP.
    strict : bool
        A true positive within 2 cm and 2° (geodesic).
    n_tp, n_gt, n_det : int
        True positives, ground-truth objects and detections of the entity.
    matches : tuple of Match
        Every true positive.
    fp_indices : tuple of int
        Indices (into the detections given) of the false positives.
    """

    tp: bool
    n_fp: int
    trans_err: float | None = None
    rot_err_thesis_rad: float | None = None
    rot_err_geodesic_rad: float | None = None
    strict: bool = False
    n_tp: int = 0
    n_gt: int = 0
    n_det: int = 0
    matches: tuple[Match, ...] = ()
    fp_indices: tuple[int, ...] = ()

    @property
    def fp(self) -> bool:
        """At least one false positive."""
        return self.n_fp > 0


def _to_gt_frame(xyz: np.ndarray, rot: Rotation, frame: str, gt_frame: str,
                 ground_truth: Mapping[str, Any], where: str) -> tuple[np.ndarray, Rotation]:
    """Express a detection in the ground truth's frame (base_link) if it is in the camera's."""
    if frame == gt_frame:
        return xyz, rot
    cam = ground_truth.get("camera_pose") or {}
    if not isinstance(cam, Mapping):
        cam = {}
    if cam.get("child") == frame and cam.get("parent", gt_frame) == gt_frame:
        t, r = _pose(cam, where + ": camera_pose")
        return t + r.apply(xyz), r * rot
    raise InputError(f"detection frame {frame!r} is neither the ground truth's frame "
                     f"{gt_frame!r} nor the camera frame {cam.get('child')!r}",
                     source=where, field="frame")


def score_image(detections: Sequence[Mapping[str, Any]], ground_truth: Mapping[str, Any], *,
                entity: str = "outlet", radius: float = ACCEPTANCE_RADIUS_M,
                strict_translation: float = STRICT_TRANSLATION_M,
                strict_rotation: float = STRICT_ROTATION_RAD) -> ImageScore:
    """Score the detections of one image (thesis 5.5).

    Parameters
    ----------
    detections : list of dict
        Detections as written by the detector (``entity``, ``frame``, ``xyz``,
        ``quat_xyzw`` or ``rpy``, ...). Detections of other entities are ignored.
        ``frame`` is ``base_link`` (default) or the ground truth's camera frame.
    ground_truth : dict
        The synthesizer's ground-truth record (``objects``, ``camera_pose``).
    entity : str, keyword-only
        Target entity.
    radius : float, keyword-only
        Acceptance radius in metres; a detection is a TP if its distance is < radius.
    strict_translation, strict_rotation : float, keyword-only
        Thresholds (m, rad, inclusive) of the strict accuracy.

    Returns
    -------
    ImageScore

    Notes
    -----
    1. Keep the detections and ground-truth objects of ``entity``.
    2. Assign each detection to the nearest ground-truth object within ``radius``;
       detections within no region are false positives.
    3. In each region the closest detection is the true positive, the others are
       false positives.
    4. Errors of a TP from ``gt⁻¹ ∘ detection`` (see :func:`rotation_errors`).

    References
    ----------
    Thesis 5.5 (metrics) and chapter 6 (TP/FP rates).

    Example
    -------
    >>> gt = {"objects": [{"entity": "outlet", "frame": "base_link", "xyz": [2, 0, 0.3],
    ...                    "quat_xyzw": [0, 0, 0, 1]}]}
    >>> det = {"entity": "outlet", "frame": "base_link", "xyz": [2.1, 0, 0.3],
    ...        "quat_xyzw": [0, 0, 0, 1]}
    >>> s = score_image([det], gt)
    >>> s.tp, s.n_fp, round(s.trans_err, 3)
    (True, 0, 0.1)
    """
    where = str(ground_truth.get("image", "ground truth"))
    gts = [(i, o) for i, o in enumerate(ground_truth.get("objects") or []) if o.get("entity") == entity]
    dets = [(i, d) for i, d in enumerate(detections) if d.get("entity") == entity]

    gt_poses = []
    for i, o in gts:
        gt_poses.append(_pose(o, f"{where}: objects[{i}]"))
    gt_frames = [o.get("frame", "base_link") for _, o in gts]
    gt_frame = gt_frames[0] if gt_frames else "base_link"

    det_poses = []
    for i, d in dets:
        xyz, rot = _pose(d, f"{where}: detections[{i}]")
        det_poses.append(_to_gt_frame(xyz, rot, d.get("frame", "base_link"), gt_frame,
                                      ground_truth, f"{where}: detections[{i}]"))

    # step 2: nearest region of each detection
    owner: list[int | None] = []
    dist: list[float] = []
    for xyz, _ in det_poses:
        best, best_d = None, math.inf
        for g, (gxyz, _) in enumerate(gt_poses):
            d = float(np.linalg.norm(xyz - gxyz))
            if d < radius and d < best_d:
                best, best_d = g, d
        owner.append(best)
        dist.append(best_d)

    # step 3: closest detection per region
    matches: list[Match] = []
    fps: list[int] = []
    for k, g in enumerate(owner):
        if g is None:
            fps.append(dets[k][0])
    for g, (_, grot) in enumerate(gt_poses):
        inside = [k for k, o in enumerate(owner) if o == g]
        if not inside:
            continue
        best = min(inside, key=lambda k: (dist[k], k))
        fps.extend(dets[k][0] for k in inside if k != best)
        thesis, geodesic, rpy = rotation_errors(grot, det_poses[best][1])
        trans = dist[best]
        matches.append(Match(gt_index=gts[g][0], det_index=dets[best][0], trans_err=trans,
                             rot_err_thesis_rad=thesis, rot_err_geodesic_rad=geodesic,
                             rpy_err_rad=(float(rpy[0]), float(rpy[1]), float(rpy[2])),
                             strict=bool(trans <= strict_translation and geodesic <= strict_rotation)))

    best_match = min(matches, key=lambda m: m.trans_err) if matches else None
    return ImageScore(
        tp=bool(matches), n_fp=len(fps),
        trans_err=best_match.trans_err if best_match else None,
        rot_err_thesis_rad=best_match.rot_err_thesis_rad if best_match else None,
        rot_err_geodesic_rad=best_match.rot_err_geodesic_rad if best_match else None,
        strict=any(m.strict for m in matches), n_tp=len(matches), n_gt=len(gts),
        n_det=len(dets), matches=tuple(matches), fp_indices=tuple(sorted(fps)))


# --------------------------------------------------------------------------- files

#: Keys every manifest line must map to a string to be scored (``read_manifest(require=)``).
MANIFEST_KEYS = ("image", "ground_truth")


# --------------------------------------------------------------------------- one run


@dataclass(frozen=True)
class ImageRecord:
    """One image of a run: where it was taken, its score and its timing.

    ``status`` is ``"ok"``, ``"error"`` (the detector reported an error: counted as a
    miss) or ``"missing"`` (no output line; only with ``missing="miss"``).
    """

    image: str
    scenario: str | None
    angle_deg: float | None
    distance_m: float | None
    repeat: int | None
    target: str
    score: ImageScore
    status: str = "ok"
    error: str | None = None
    timing_ms: Mapping[str, float] = field(default_factory=dict)
    backprojections: float | None = None


def _median(values: Iterable[float]) -> float | None:
    arr = np.asarray([v for v in values if v is not None], dtype=float)
    return float(np.median(arr)) if arr.size else None


@dataclass(frozen=True)
class RunResult:
    """Scores of one method over a data set (:func:`evaluate_run`).

    Rates are fractions in [0, 1]; the TP rate counts only images that contain the
    target (all of them in the thesis protocol).
    """

    method_name: str
    records: tuple[ImageRecord, ...]
    manifest_path: str = ""
    detections_path: str = ""
    n_unmatched_lines: int = 0

    @property
    def n_images(self) -> int:
        return len(self.records)

    @property
    def n_errors(self) -> int:
        """Images whose output line carries an ``error`` (scored as misses)."""
        return sum(r.status == "error" for r in self.records)

    @property
    def n_missing(self) -> int:
        """Images without an output line (scored as misses)."""
        return sum(r.status == "missing" for r in self.records)

    def _with_target(self) -> list[ImageRecord]:
        return [r for r in self.records if r.score.n_gt > 0]

    @property
    def tp_rate(self) -> float | None:
        recs = self._with_target()
        return sum(r.score.tp for r in recs) / len(recs) if recs else None

    @property
    def fp_rate(self) -> float | None:
        return sum(r.score.fp for r in self.records) / len(self.records) if self.records else None

    @property
    def strict_rate(self) -> float | None:
        recs = self._with_target()
        return sum(r.score.strict for r in recs) / len(recs) if recs else None

    def errors(self, name: str) -> np.ndarray:
        """Errors of the true positives: ``name`` is ``trans_err``, ``rot_err_thesis_rad``
        or ``rot_err_geodesic_rad``."""
        if name not in ("trans_err", "rot_err_thesis_rad", "rot_err_geodesic_rad"):
            raise ValueError(f"unknown error name {name!r}")
        return np.asarray([getattr(r.score, name) for r in self.records if r.score.tp], dtype=float)

    @property
    def median_trans_err(self) -> float | None:
        return _median(self.errors("trans_err"))

    @property
    def median_rot_err_thesis_rad(self) -> float | None:
        return _median(self.errors("rot_err_thesis_rad"))

    @property
    def median_rot_err_geodesic_rad(self) -> float | None:
        return _median(self.errors("rot_err_geodesic_rad"))

    def timing_stages(self) -> list[str]:
        """Timing keys in order of first appearance, ``total`` last."""
        keys: dict[str, None] = {}
        for r in self.records:
            keys.update(dict.fromkeys(r.timing_ms))
        out = [k for k in keys if k != "total"]
        return out + (["total"] if "total" in keys else [])

    def timing_median_ms(self) -> dict[str, float]:
        """Median of each ``timing_ms`` key over the images that report it."""
        out = {}
        for key in self.timing_stages():
            m = _median(r.timing_ms[key] for r in self.records if key in r.timing_ms)
            if m is not None:
                out[key] = m
        return out


def _number(value: Any, source: str = "", field: str | None = None) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"expected a number, got {value!r:.40}", source=source or None,
                         field=field) from None
    return v


def read_ground_truth(path) -> dict:
    """A ground-truth JSON record (``bpcsp synth``'s): a regular file within 16 MB, a JSON
    object whose ``objects`` (if any) is a list of mappings.  Errors name the file."""
    from .._files import read_text

    source = str(path)
    text = read_text(path, "ground_truth", what="ground truth")
    try:
        gt = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise InputError(f"cannot read ground truth (not valid JSON: {exc})",
                         source=source) from None
    if not isinstance(gt, dict):
        raise InputError(f"expected a JSON object, got {type(gt).__name__}", source=source)
    objects = gt.get("objects")
    if objects is not None and not (isinstance(objects, list)
                                    and all(isinstance(o, dict) for o in objects)):
        raise InputError("expected a list of objects (mappings)", source=source,
                         field="objects")
    return gt


def evaluate_run(manifest_path: str | Path, detections_jsonl_path: str | Path, *,
                 method_name: str, radius: float = ACCEPTANCE_RADIUS_M,
                 missing: Literal["raise", "miss", "skip"] = "raise") -> RunResult:
    """Score a detector's output over a data set.

    Parameters
    ----------
    manifest_path : path
        Manifest JSONL; its relative paths resolve against its folder. Each line's
        ``target`` (default ``outlet``) is the entity scored.
    detections_jsonl_path : path
        Detector output, one line per image, ``image`` as in the manifest (an absolute
        path to the same file is accepted too). A line with ``error`` counts as a miss.
    method_name : str, keyword-only
        Name of the method (the key of the tables).
    radius : float, keyword-only
        Acceptance radius (m).
    missing : {"raise", "miss", "skip"}, keyword-only
        What to do with manifest images that have no output line: raise an
        :class:`~bpcsp.InputError`, score them as misses, or leave them out.

    Returns
    -------
    RunResult
        One :class:`ImageRecord` per image, in manifest order. When an image has
        several output lines the last one counts.
    """
    if missing not in ("raise", "miss", "skip"):
        raise ValueError(f"missing must be 'raise', 'miss' or 'skip', not {missing!r}")
    manifest_path = Path(manifest_path)
    detections_jsonl_path = Path(detections_jsonl_path)
    base = manifest_path.parent
    manifest = read_manifest(manifest_path, strict=True, require=MANIFEST_KEYS)

    by_key: dict[str, int] = {}
    for i, line in enumerate(manifest):
        by_key[line["image"]] = i
        by_key.setdefault(str((base / line["image"]).resolve()), i)
    outputs: dict[int, tuple[int, dict[str, Any]]] = {}
    unmatched = 0
    for n, obj in read_jsonl(detections_jsonl_path):
        key = obj.get("image")
        if not isinstance(key, str):
            raise InputError(f"line {n}: expected a string", source=str(detections_jsonl_path),
                             field="image")
        i = by_key.get(key)
        if i is None:
            i = by_key.get(str((base / key).resolve()))
        if i is None:
            unmatched += 1
            continue
        outputs[i] = (n, obj)

    absent = [manifest[i]["image"] for i in range(len(manifest)) if i not in outputs]
    if absent and missing == "raise":
        raise InputError(f"{len(absent)} of {len(manifest)} images of {manifest_path} have no "
                         f"output line (first: {absent[0]!r}); finish the run or pass "
                         "missing='miss' or 'skip'", source=str(detections_jsonl_path))

    records = []
    for i, line in enumerate(manifest):
        target = line.get("target", "outlet")
        gt_path = base / line["ground_truth"]
        ground_truth = read_ground_truth(gt_path)
        ground_truth.setdefault("camera_pose", line.get("camera_pose"))
        ground_truth.setdefault("image", line["image"])
        status, error, timing, n_bp = "ok", None, {}, None
        if i not in outputs:
            if missing == "skip":
                continue
            status, dets = "missing", []
        else:
            n, obj = outputs[i]
            timing = {str(k): float(v) for k, v in (obj.get("timing_ms") or {}).items()
                      if isinstance(v, (int, float))}
            if isinstance(obj.get("backprojections"), (int, float)):
                n_bp = float(obj["backprojections"])
            if obj.get("error") is not None:
                status, error, dets = "error", str(obj["error"]), []
            else:
                dets = obj.get("detections")
                if not isinstance(dets, list) or not all(isinstance(d, dict) for d in dets):
                    raise InputError(f"line {n}: expected a list of detections (mappings)",
                                     source=str(detections_jsonl_path), field="detections")
        score = score_image(dets, ground_truth, entity=target, radius=radius)
        scenario = line.get("scenario", ground_truth.get("scenario"))
        angle = line.get("angle_deg", ground_truth.get("angle_deg"))
        distance = line.get("distance_m", ground_truth.get("distance_m"))
        repeat = line.get("repeat", ground_truth.get("repeat"))
        where = f"{manifest_path} (image {line['image']!r:.80})"
        if repeat is not None:
            repeat = _number(repeat, where, "repeat")
            if not repeat.is_integer():
                raise InputError(f"expected an integer, got {repeat!r}", source=where,
                                 field="repeat")
        if not isinstance(target, str):
            raise InputError(f"expected a string, got {target!r:.40}", source=where,
                             field="target")
        records.append(ImageRecord(image=line["image"], scenario=scenario,
                                   angle_deg=_number(angle, where, "angle_deg"),
                                   distance_m=_number(distance, where, "distance_m"),
                                   repeat=None if repeat is None else int(repeat), target=target,
                                   score=score, status=status, error=error, timing_ms=timing,
                                   backprojections=n_bp))
    return RunResult(method_name=method_name, records=tuple(records),
                     manifest_path=str(manifest_path), detections_path=str(detections_jsonl_path),
                     n_unmatched_lines=unmatched)
