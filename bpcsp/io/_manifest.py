"""JSONL files: manifests (one image per line) and detection outputs.

One reader for both consumers of a manifest: the batch runner, which turns a bad line
into an error line of its output and goes on, and the scorer, which refuses a manifest
it cannot score.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError

__all__ = ["read_manifest", "read_jsonl", "manifest_error", "MANIFEST_ERROR_KEY"]

MANIFEST_ERROR_KEY = "_error"
"""Key of the error marker :func:`read_manifest` puts in place of an unreadable line."""


def _lines(path: Path, what: str) -> Iterator[tuple[int, Any]]:
    """``(line_number, parsed JSON or the JSONDecodeError)`` for each non-blank line."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read {what} ({exc.strerror})", source=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"cannot read {what} (not UTF-8: {exc.reason})",
                         source=str(path)) from exc
    for n, raw in enumerate(text.split("\n"), 1):
        if not raw.strip():
            continue
        try:
            yield n, json.loads(raw)
        except json.JSONDecodeError as exc:
            yield n, exc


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
