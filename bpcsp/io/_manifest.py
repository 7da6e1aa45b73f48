"""Manifest lines (``detect --batch``): one JSON object per line, checked field by field.

A manifest line::

    {"image": "a.png", "camera_info": "cam.yaml", "target": "outlet",
     "camera_pose": {"parent": "base_link", "child": "camera_optical_frame",
                     "xyz": [x, y, z], "quat_xyzw": [qx, qy, qz, qw]}}

Other keys (ground truth, scenario, ...) are kept and ignored.  Every wrong type or
value raises :class:`~bpcsp.errors.InputError` whose message reads
``MANIFEST:LINE: field: reason``; :func:`iter_manifest` turns it into an error marker so
a batch goes on.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError
from .._files import MAX_LINE_BYTES, decode_utf8, iter_lines, read_bytes

__all__ = ["MAX_CAMERA_DISTANCE_M", "camera_pose_values", "check_manifest_line",
           "iter_manifest", "ManifestError", "read_manifest", "read_jsonl", "manifest_error",
           "MANIFEST_ERROR_KEY"]

MANIFEST_ERROR_KEY = "_error"
"""Key of the error marker :func:`read_manifest` puts in place of an unreadable line."""

#: Largest |x|, |y|, |z| of the camera in base_link, metres (the camera is on the robot).
MAX_CAMERA_DISTANCE_M = 1000.0
_FRAMES = ("camera_optical_frame", "camera_link")


def _numbers(v, n: int, field: str, source) -> list[float]:
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__len__"):
        raise InputError(f"expected a list of {n} numbers, got {_show(v)}", source=source,
                         field=field)
    if len(v) != n:
        raise InputError(f"expected {n} numbers, got {len(v)}", source=source, field=field)
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise InputError(f"expected a number, got {_show(x)}", source=source, field=field)
        try:
            f = float(x)
        except OverflowError:
            f = math.inf
        if not math.isfinite(f):
            raise InputError(f"expected a finite number, got {_show(x)}", source=source,
                             field=field)
        out.append(f)
    return out


def _show(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, (dict, list, tuple)):
        kind = "an object" if isinstance(v, dict) else "a list"
        return f"{kind} {json.dumps(v, default=str)[:40]}"
    return f"{type(v).__name__} {v!r:.40}"


def camera_pose_values(data, *, source: str | None = None, frame: str = "camera_optical_frame"
                       ) -> tuple[list[float], str]:
    """``([x, y, z, qx, qy, qz, qw], frame)`` from a pose string, list or manifest mapping.

    Types and magnitudes are checked here (field ``camera_pose``); the quaternion's
    norm is checked by :class:`~bpcsp.geometry.Pose`.
    """
    f = "camera_pose"
    if isinstance(data, dict):
        unknown = set(data) - {"parent", "child", "xyz", "quat_xyzw"}
        if unknown:
            raise InputError(f"unknown key(s) {', '.join(sorted(map(str, unknown)))}; expected "
                             "parent, child, xyz, quat_xyzw", source=source, field=f)
        parent = data.get("parent", "base_link")
        frame = data.get("child", frame)
        if parent != "base_link":
            raise InputError(f"expected 'base_link', got {_show(parent)}", source=source,
                             field=f"{f}.parent")
        if frame not in _FRAMES:
            raise InputError(f"expected camera_optical_frame or camera_link, got "
                             f"{_show(frame)}", source=source, field=f"{f}.child")
        for k in ("xyz", "quat_xyzw"):
            if k not in data:
                raise InputError("missing key", source=source, field=f"{f}.{k}")
        values = _numbers(data["xyz"], 3, f"{f}.xyz", source) + \
            _numbers(data["quat_xyzw"], 4, f"{f}.quat_xyzw", source)
    elif isinstance(data, str):
        try:
            values = [float(v) for v in data.replace(",", " ").split()]
        except ValueError:
            raise InputError(f"expected 7 numbers 'x y z qx qy qz qw', got {data!r:.60}",
                             source=source, field=f) from None
        if len(values) != 7:
            raise InputError(f"expected 7 numbers (x y z qx qy qz qw), got {len(values)}",
                             source=source, field=f)
        values = _numbers(values, 7, f, source)
    elif isinstance(data, (list, tuple)) or hasattr(data, "__array__"):
        values = _numbers(list(data), 7, f, source)
    else:
        raise InputError(f"expected an object with xyz and quat_xyzw, got {_show(data)}",
                         source=source, field=f)
    norm = math.hypot(*values[3:])            # no overflow, whatever the magnitudes
    if not 0.5 < norm < 2.0:
        raise InputError(f"expected a unit quaternion (x, y, z, w), got one of norm {norm:.6g}",
                         source=source, field=f"{f}.quat_xyzw" if isinstance(data, dict) else f)
    far = [v for v in values[:3] if abs(v) > MAX_CAMERA_DISTANCE_M]
    if far:
        raise InputError(f"absurd camera position {far[0]:g} m (the limit is "
                         f"{MAX_CAMERA_DISTANCE_M:g} m from base_link)", source=source,
                         field=f"{f}.xyz" if isinstance(data, dict) else f)
    return values, frame


def _string(line: dict, key: str, source, *, default=None) -> str:
    v = line.get(key, default)
    if not isinstance(v, str) or not v or "\x00" in v:
        raise InputError(f"expected a non-empty string, got {_show(v)}", source=source,
                         field=key)
    return v


def check_manifest_line(line, source: str | None = None) -> dict:
    """Validate a decoded manifest line; returns it (raises InputError naming the field)."""
    if not isinstance(line, dict):
        raise InputError(f"expected a JSON object, got {_show(line)}", source=source)
    for key in ("image", "camera_info", "camera_pose"):
        if key not in line:
            raise InputError("missing key", source=source, field=key)
    _string(line, "image", source)
    _string(line, "camera_info", source)
    _string(line, "target", source, default="outlet")
    camera_pose_values(line["camera_pose"], source=source)
    return line


class ManifestError(dict):
    """A manifest line that cannot be run: ``{"image": name or None, "error": message}``."""


def _reject_constant(name):
    raise ValueError(f"{name} is not valid JSON")


def iter_manifest(path):
    """``(line number, line dict or ManifestError)`` for each non-blank manifest line.

    The file must be a regular file (at most ``LIMITS["manifest"]``); it is read one line
    at a time.
    """
    name = os.fspath(path)
    for n, raw in iter_lines(path, "manifest", what="manifest"):
        where = f"{name}:{n}"
        if raw is None:
            yield n, ManifestError(image=None, error=f"{where}: line longer than "
                                                     f"{MAX_LINE_BYTES} bytes")
            continue
        if not raw.strip():
            continue
        image = None
        try:
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise InputError(f"not UTF-8 (byte offset {exc.start})", source=where) from None
            if n == 1 and text.startswith("\ufeff"):       # a BOM (Windows editors), as
                text = text[1:]                               # decode_utf8 drops it
            try:
                line = json.loads(text, parse_constant=_reject_constant)
            except (ValueError, RecursionError) as exc:
                msg = getattr(exc, "msg", None) or str(exc).splitlines()[0][:80] \
                    if not isinstance(exc, RecursionError) else "nested too deeply"
                raise InputError(f"not valid JSON ({msg})", source=where) from None
            if isinstance(line, dict) and isinstance(line.get("image"), str):
                image = line["image"]
            yield n, check_manifest_line(line, where)
        except InputError as exc:
            yield n, ManifestError(image=image, error=str(exc))


# --- whole-file readers: the scorer's (strict) and the batch's (lenient) ---------------
def _lines(path: Path, what: str) -> Iterator[tuple[int, Any]]:
    """``(line_number, parsed JSON or the JSONDecodeError)`` for each non-blank line."""
    # a regular file within the manifest cap, UTF-8 (messages name the file and line)
    text = decode_utf8(read_bytes(path, "manifest", what=what), str(path))
    for n, raw in enumerate(text.split("\n"), 1):
        if not raw.strip():
            continue
        try:
            obj = json.loads(raw)
        except json.JSONDecodeError as exc:
            obj = exc
        except (ValueError, RecursionError) as exc:     # 5000-digit ints, deep nesting
            obj = json.JSONDecodeError(str(exc).splitlines()[0][:80] if isinstance(
                exc, ValueError) else "nested too deeply", "", 0)
        yield n, obj


def _object(path: Path, n: int, obj: Any) -> dict:
    """``obj`` if line ``n`` held a JSON object, else the InputError naming the line."""
    if isinstance(obj, json.JSONDecodeError):
        raise InputError(f"line {n} is not valid JSON ({obj.msg})", source=str(path))
    if not isinstance(obj, dict):
        raise InputError(f"line {n} is not a JSON object", source=str(path))
    return obj


def read_jsonl(path: str | Path) -> Iterator[tuple[int, dict[str, Any]]]:
    """Yield ``(line_number, object)`` for each non-blank line of a JSONL file.

    Raises
    ------
    InputError
        The file cannot be read, or a line is not a JSON object (the message names the
        file and line).
    """
    path = Path(path)
    for n, obj in _lines(path, "file"):
        yield n, _object(path, n, obj)


def read_manifest(path: str | Path, *, strict: bool = False,
                  require: Sequence[str] = ()) -> list:
    """The lines of a manifest JSONL, in order (blank lines skipped).

    Parameters
    ----------
    path : path
        The manifest; relative paths inside it are the caller's to resolve (against its
        folder).
    strict : bool, keyword-only
        ``False`` (the batch runner): a line that is not JSON becomes an error marker
        ``{"_error": "<path>:<line>: not valid JSON (...)", "_line": <line>}`` (see
        :func:`manifest_error`) and any other JSON value is returned as it is, for the
        caller to report per line.  ``True`` (the scorer): raise on the first line that
        is not a JSON object, lacks a string under a key of ``require``, or names an
        ``image`` listed before.
    require : sequence of str, keyword-only
        With ``strict``: keys each line must map to a string (e.g. ``("image",
        "ground_truth")`` to score).

    Raises
    ------
    InputError
        The file cannot be read; with ``strict``, a bad line (message names file, line
        and key).
    """
    path = Path(path)
    out: list = []
    seen: set[str] = set()
    for n, obj in _lines(path, "manifest"):
        if not strict:
            if isinstance(obj, json.JSONDecodeError):
                obj = {MANIFEST_ERROR_KEY: f"{path}:{n}: not valid JSON ({obj.msg})", "_line": n}
            out.append(obj)
            continue
        obj = _object(path, n, obj)
        for key in require:
            if not isinstance(obj.get(key), str):
                raise InputError(f"line {n}: expected a string", source=str(path), field=key)
        image = obj.get("image")
        if isinstance(image, str):
            if image in seen:
                raise InputError(f"line {n}: image {image!r} listed twice", source=str(path),
                                 field="image")
            seen.add(image)
        out.append(obj)
    return out


def manifest_error(entry: Any) -> str | None:
    """The message of an error marker from :func:`read_manifest`, else ``None``."""
    if isinstance(entry, dict) and MANIFEST_ERROR_KEY in entry:
        return str(entry[MANIFEST_ERROR_KEY])
    return None
