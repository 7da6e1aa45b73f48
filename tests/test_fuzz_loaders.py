"""Property-based fuzzing of every loader (issue 12): random structures and random bytes
give a result or a :class:`bpcsp.errors.BpcspError`, never another exception (and never
a warning: pytest turns warnings into errors).

Loaders: camera_info, model, ontology, manifest line (and a whole manifest), camera
pose, URDF path handling, the YAML loader, the image reader.  The whole file runs in
well under a minute.
"""

from __future__ import annotations

import itertools
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bpcsp.constraints import Ontology
from bpcsp.errors import BpcspError
from bpcsp.geometry import Camera, FrameTree
from bpcsp.io import (check_manifest_line, iter_manifest, parse_camera_pose, parse_yaml,
                      read_camera_info, read_image, write_camera_info)
from bpcsp.model import ObjectModel

FUZZ = settings(max_examples=int(os.environ.get("BPCSP_FUZZ_EXAMPLES", 60)), deadline=None,
                derandomize="BPCSP_FUZZ_EXAMPLES" not in os.environ,
                suppress_health_check=[HealthCheck.too_slow])
_TMP = tempfile.TemporaryDirectory(prefix="bpcsp-fuzz-")
_COUNTER = itertools.count()


def _file(content, suffix=".yaml") -> Path:
    """A fresh file per example (the model cache keys on path, mtime and size)."""
    p = Path(_TMP.name) / f"f{next(_COUNTER)}{suffix}"
    (p.write_bytes if isinstance(content, bytes) else p.write_text)(content)
    return p


def _ok(fn, *args, **kwargs):
    """Run a loader: a result or BpcspError is fine, anything else fails the test."""
    try:
        return fn(*args, **kwargs)
    except BpcspError as exc:
        assert str(exc)
        return None


scalars = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 30, 10 ** 30),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                    st.sampled_from(["12 in", "-2 m", "1e300 m", "3 mm", "nan m", "front",
                                     "back", "wall", "floor", "camera", "outlet_cover",
                                     "plumb_bob", "rational_polynomial", "equidistant"]))
keys = st.one_of(st.text(max_size=8), st.integers(-3, 3), st.booleans())
json_like = st.recursive(scalars, lambda kids: st.one_of(
    st.lists(kids, max_size=6), st.dictionaries(keys, kids, max_size=5)), max_leaves=30)

# --------------------------------------------------------------------------------------
# camera_info
# --------------------------------------------------------------------------------------
_GOOD_CAMERA = None


def _good_camera_dict() -> dict:
    global _GOOD_CAMERA
    if _GOOD_CAMERA is None:
        p = Path(_TMP.name) / "good_camera.yaml"
        write_camera_info(Camera.from_fov(640, 480, 60.0), p)
        _GOOD_CAMERA = yaml.safe_load(p.read_text())
    return json.loads(json.dumps(_GOOD_CAMERA))


CAMERA_KEYS = ["image_width", "image_height", "camera_name", "camera_matrix",
               "distortion_model", "distortion_coefficients", "rectification_matrix",
               "projection_matrix"]


def _dump(data) -> str:
    return yaml.safe_dump(data, allow_unicode=True)


@FUZZ
@given(key=st.sampled_from(CAMERA_KEYS + ["junk"]), sub=st.sampled_from([None, "rows", "cols",
                                                                        "data"]),
       value=json_like)
def test_camera_info_with_one_field_replaced(key, sub, value):
    data = _good_camera_dict()
    if sub and isinstance(data.get(key), dict):
        data[key][sub] = value
    else:
        data[key] = value
    try:
        text = _dump(data)
    except yaml.YAMLError:
        return
    cam = _ok(read_camera_info, _file(text))
    if cam is not None:
        assert cam.width > 0 and np.all(np.isfinite(cam.K))


@FUZZ
@given(st.dictionaries(st.sampled_from(CAMERA_KEYS), json_like, max_size=8))
def test_camera_info_random_structure(data):
    _ok(read_camera_info, _file(_dump(data)))


@FUZZ
@given(st.binary(max_size=400))
def test_camera_info_random_bytes(data):
    _ok(read_camera_info, _file(data))


@FUZZ
@given(st.text(alphabet=st.sampled_from(list("[]{}:,-&*!|>'\"#? \n\tab01.")), max_size=200))
def test_yaml_loader_random_syntax(text):
    _ok(parse_yaml, text, "fuzz.yaml")


# --------------------------------------------------------------------------------------
# model
# --------------------------------------------------------------------------------------
MODEL_KEYS = ["name", "description", "units", "rectangle", "points", "edges", "appearance",
              "thickness"]
model_values = st.one_of(
    json_like,
    st.fixed_dictionaries({"width": scalars, "height": scalars},
                          optional={"at": scalars}),
    st.dictionaries(st.sampled_from(["a", "b", "c", "d"]),
                    st.lists(st.one_of(st.floats(-1, 1), scalars), min_size=2, max_size=4),
                    max_size=4),
    st.lists(st.lists(st.one_of(st.sampled_from(["a", "b", "c"]), st.integers(-1, 4)),
                      max_size=3), max_size=4))


@FUZZ
@given(st.dictionaries(st.sampled_from(MODEL_KEYS), model_values, max_size=6))
def test_model_random_structure(data):
    try:
        text = _dump(data)
    except yaml.YAMLError:
        return
    m = _ok(ObjectModel.load, _file(text))
    if m is not None:
        assert np.all(np.isfinite(m.points)) and m.thickness >= 0


@FUZZ
@given(st.binary(max_size=300))
def test_model_random_bytes(data):
    _ok(ObjectModel.load, _file(data))


# --------------------------------------------------------------------------------------
# ontology
# --------------------------------------------------------------------------------------
relation = st.dictionaries(
    st.sampled_from(["on", "stands_on", "perpendicular_to", "height_above", "faces",
                     "same_orientation_as", "near"]),
    st.one_of(st.sampled_from(["wall", "floor", "camera", "e0", "e1", "nowhere"]),
              st.fixed_dictionaries({}, optional={"of": st.sampled_from(["floor", "e0", "x"]),
                                                  "value": scalars, "tolerance": scalars}),
              json_like), min_size=1, max_size=2)
entity = st.dictionaries(
    st.sampled_from(["kind", "model", "description", "relations", "known", "sampling", "x"]),
    st.one_of(st.sampled_from(["plane", "object", "strip", "opening", "outlet_cover"]),
              st.lists(relation, max_size=3), json_like), max_size=5)


@FUZZ
@given(st.dictionaries(st.sampled_from(["e0", "e1", "wall", "floor", "outlet"]), entity,
                       max_size=4), st.booleans())
def test_ontology_random_structure(entities, as_extension):
    try:
        text = _dump({"name": "fuzz", "entities": entities})
    except yaml.YAMLError:
        return
    path = _file(text)
    args = ("residential", path) if as_extension else (path,)
    _ok(Ontology.load, *args)


@FUZZ
@given(st.binary(max_size=300))
def test_ontology_random_bytes(data):
    _ok(Ontology.load, _file(data))


# --------------------------------------------------------------------------------------
# manifest lines, camera poses
# --------------------------------------------------------------------------------------
pose_like = st.one_of(
    json_like,
    st.fixed_dictionaries({"xyz": json_like, "quat_xyzw": json_like},
                          optional={"parent": scalars, "child": scalars}),
    st.fixed_dictionaries({"xyz": st.lists(st.floats(), min_size=3, max_size=3),
                           "quat_xyzw": st.lists(st.floats(-1, 1), min_size=4, max_size=4)}),
    st.lists(st.floats(), min_size=7, max_size=7), st.text(max_size=40))


@FUZZ
@given(pose_like)
def test_camera_pose_random(data):
    _ok(parse_camera_pose, data, source="fuzz")


manifest_line = st.one_of(json_like, st.fixed_dictionaries(
    {"image": json_like, "camera_info": json_like, "camera_pose": pose_like},
    optional={"target": json_like}))


@FUZZ
@given(manifest_line)
def test_manifest_line_random(line):
    _ok(check_manifest_line, line, "m.jsonl:1")


@FUZZ
@given(st.lists(st.one_of(st.binary(max_size=60), manifest_line.map(
    lambda v: json.dumps(v).encode())), max_size=6))
def test_manifest_file_every_line_is_a_record(lines):
    """iter_manifest never raises on a line; each non-blank line gives one entry."""
    path = _file(b"\n".join(x.replace(b"\n", b" ") for x in lines) + b"\n", ".jsonl")
    entries = list(iter_manifest(path))
    expected = sum(1 for x in lines if x.replace(b"\n", b" ").strip())
    assert len(entries) == expected
    for _n, e in entries:
        assert isinstance(e, dict)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(manifest_line)
def test_batch_detector_turns_any_line_into_a_record(line):
    from bpcsp.search import BatchDetector

    rec = BatchDetector(method="baseline").process(line, _TMP.name)
    assert isinstance(rec, dict) and ("error" in rec or "detections" in rec)
    assert rec.get("image") is None or isinstance(rec["image"], str)
    json.dumps(rec)


# --------------------------------------------------------------------------------------
# URDF paths and contents, images
# --------------------------------------------------------------------------------------
@FUZZ
@given(st.one_of(st.text(max_size=30), st.sampled_from(["/dev/null", "/dev/zero", "/", ".",
                                                         "/proc/self/mem", "\x00", ""])))
def test_urdf_path_random(path):
    _ok(FrameTree.from_urdf, path)


@FUZZ
@given(st.one_of(st.binary(max_size=300), st.text(max_size=300).map(
    lambda t: f'<?xml version="1.0"?><robot name="r">{t}</robot>')))
def test_urdf_random_content(content):
    _ok(FrameTree.from_urdf, _file(content, ".urdf"))


@FUZZ
@given(st.one_of(st.binary(max_size=300),
                 st.binary(max_size=200).map(lambda b: b"\x89PNG\r\n\x1a\n" + b),
                 st.binary(max_size=200).map(lambda b: b"\xff\xd8" + b),
                 st.binary(max_size=200).map(lambda b: b"BM" + b),
                 st.binary(max_size=200).map(lambda b: b"P5\n" + b)))
def test_image_random_bytes(data):
    img = _ok(read_image, _file(data, ".png"), size=(640, 480))
    if img is not None:
        assert img.shape[:2] == (480, 640)


@FUZZ
@given(st.lists(st.one_of(st.binary(max_size=60), manifest_line.map(
    lambda v: json.dumps(v).encode()), st.just(b"[" * 50000), st.just(b"9" * 5000)),
    max_size=5), st.booleans())
def test_whole_file_manifest_readers(lines, strict):
    """read_manifest (batch: lenient; scorer: strict) and read_jsonl: entries or
    BpcspError, on any bytes."""
    from bpcsp.io._manifest import read_jsonl, read_manifest

    path = _file(b"\n".join(lines) + b"\n", ".jsonl")
    _ok(read_manifest, path, strict=strict, require=("image",) if strict else ())
    _ok(lambda p: list(read_jsonl(p)), path)
