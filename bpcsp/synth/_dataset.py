"""Writing the protocol's data set: images, ground truth, manifest (thesis 5.4).

Layout of ``out_dir``::

    camera_info.yaml                  the intrinsics (ROS camera_info)
    dataset.json                      seed and parameters; guards against mixing seeds
    manifest.jsonl                    one line per image of this call
    <scenario>/<scenario>_a<angle>_d<distance>_r<repeat>.png   (+ .json ground truth)

Paths inside the ground-truth files and the manifest are relative to ``out_dir``.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import cv2

from ..errors import InputError
from ..io import write_camera_info
from ._render import render_scene
from ._scene import ALL_SCENARIOS, LENSES, SCENARIOS, _check_seed, lens_camera, make_scene

__all__ = ["write_dataset", "image_name", "RENDERER_VERSION"]

#: Bumped whenever a change to the renderer changes the pixels or ground truth.
RENDERER_VERSION = 1


def image_name(scenario: str, angle_deg: float, distance_m: float, repeat: int) -> str:
    """Relative path of one image, e.g. ``easy/easy_a45_d1.75_r03.png``."""
    return (f"{scenario}/{scenario}_a{float(angle_deg):02.0f}_d{float(distance_m):.2f}"
            f"_r{int(repeat):02d}.png")


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _dumps(obj) -> str:
    return json.dumps(obj, indent=1, sort_keys=False, allow_nan=False)


def write_dataset(out_dir, *, seed: int = 0, scenarios=SCENARIOS, angles=(0, 45, 85),
                  distances=(1.5, 1.75, 2.0, 2.25), per_position: int = 10, families=None,
                  progress: bool = True, lens: str = "default") -> Path:
    """Render the test protocol into ``out_dir`` and return the manifest's path.

    Parameters
    ----------
    out_dir : path
        Folder to write (created if missing).
    seed : int
        Dataset seed. Each image's randomness derives from (seed, scenario, angle,
        distance, repeat), so any subset renders byte-identically. A folder holds one
        seed: writing another seed into it raises :class:`~bpcsp.errors.InputError`.
    scenarios : iterable of str
        Wall configurations (``easy, decoy, low-contrast, occlusion, challenge``; also
        ``switch``, ``switch-high``, the rooms ``room, room-furniture, room-clutter,
        room-plates``, the walls ``wall-nobase, wall-samecolour, wall-darkfloor,
        wall-darkwall`` and the floors ``nowall-floor, nowall-card``).
    angles, distances : iterables of float
        Viewing angles (degrees) and camera distances (metres).
    per_position : int
        Images per (scenario, angle, distance).
    families : iterable of str, optional
        Extra families rendered after ``scenarios`` (``("switch",)``).
    progress : bool
        Show a progress bar on stderr.
    lens : str
        ``default`` (the protocol's 60 degree camera) or ``wide`` (f = 470 px,
        k1 = -0.1). The scenes (robot poses, jitter, noise) do not depend on the lens. A
        folder holds one lens.

    Images already present with their ground truth (same seed) are not rendered again.
    The manifest lists every image of this call, one JSON object per line:
    ``image, camera_info, camera_pose, target, ground_truth, scenario, angle_deg,
    distance_m, repeat``.
    """
    seed = _check_seed(seed)
    if lens not in LENSES:
        raise InputError(f"unknown lens {lens!r}; expected one of {', '.join(LENSES)}",
                         field="lens")
    scen = list(scenarios) + list(families or ())
    for s in scen:
        if s not in ALL_SCENARIOS:
            raise InputError(f"unknown scenario {s!r}; expected one of "
                             f"{', '.join(ALL_SCENARIOS)}", field="scenarios")
    scen = list(dict.fromkeys(scen))
    try:
        angles = [float(a) for a in angles]
        distances = [float(d) for d in distances]
    except (TypeError, ValueError) as exc:
        raise InputError(f"expected numbers ({exc})", field="angles/distances") from exc
    if isinstance(per_position, bool) or not isinstance(per_position, int) or per_position < 1:
        raise InputError(f"expected a positive integer, got {per_position!r}",
                         field="per_position")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta_path = out / "dataset.json"
    if meta_path.exists():
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read ({exc}); remove it or pick another folder",
                             source=str(meta_path)) from exc
        if meta.get("seed") != seed:
            raise InputError(f"this folder holds a data set rendered with seed "
                             f"{meta.get('seed')!r}; refusing to mix in seed {seed}. "
                             "Use another folder or the same seed.", source=str(meta_path))
        if meta.get("renderer_version") != RENDERER_VERSION:
            raise InputError(f"this folder was rendered by renderer version "
                             f"{meta.get('renderer_version')!r}, this is version "
                             f"{RENDERER_VERSION}; use a fresh folder", source=str(meta_path))
        if meta.get("lens", "default") != lens:
            raise InputError(f"this folder holds images of the {meta.get('lens', 'default')!r} "
                             f"lens; refusing to mix in {lens!r}. Use another folder.",
                             source=str(meta_path))
    camera = lens_camera(lens)
    meta = {"seed": seed, "renderer_version": RENDERER_VERSION, "scenarios": scen,
            "angles_deg": angles, "distances_m": distances, "per_position": per_position,
            "camera_info": "camera_info.yaml",
            "frames": "poses in base_link; wall frame: X wall normal into the room, Z up"}
    if lens != "default":
        meta["lens"] = lens
    _atomic_write(meta_path, (_dumps(meta) + "\n").encode())
    write_camera_info(camera, out / "camera_info.yaml")

    jobs = [(s, a, d, r) for s in scen for a in angles for d in distances
            for r in range(per_position)]
    bar = None
    if progress:
        try:
            from tqdm import tqdm
            bar = tqdm(total=len(jobs), desc="synth", unit="img", file=sys.stderr)
        except ImportError:  # pragma: no cover - tqdm is a dependency
            bar = None
    lines = []
    for s, a, d, r in jobs:
        rel = image_name(s, a, d, r)
        img_path = out / rel
        gt_rel = rel[:-4] + ".json"
        gt_path = out / gt_rel
        gt = None
        if img_path.exists() and gt_path.exists():
            try:
                gt = json.loads(gt_path.read_text())
                if gt.get("seed") != seed:
                    gt = None
            except (OSError, ValueError):
                gt = None
        if gt is None:
            img_path.parent.mkdir(parents=True, exist_ok=True)
            scene = make_scene(s, a, d, r, seed=seed, camera=camera)
            image, truth = render_scene(scene)
            ok, buf = cv2.imencode(".png", image)
            if not ok:  # pragma: no cover
                raise RuntimeError(f"PNG encoding failed for {rel}")
            gt = {"image": rel, "camera_info": "camera_info.yaml", **truth}
            _atomic_write(img_path, buf.tobytes())
            _atomic_write(gt_path, (_dumps(gt) + "\n").encode())
        lines.append({"image": rel, "camera_info": "camera_info.yaml",
                      "camera_pose": gt["camera_pose"], "target": gt["target"],
                      "ground_truth": gt_rel, "scenario": s, "angle_deg": a,
                      "distance_m": d, "repeat": r})
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    manifest = out / "manifest.jsonl"
    _atomic_write(manifest, "".join(json.dumps(x) + "\n" for x in lines).encode())
    return manifest
