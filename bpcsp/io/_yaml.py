"""The one YAML loader of bpcsp (camera_info, models, ontologies).

It builds plain Python data (dict, list, str, int, float, bool, None) from libyaml's
event stream (``CSafeLoader`` where PyYAML has it) with an explicit stack, so:

* anchors and aliases are refused (no "billion laughs");
* nesting deeper than :data:`MAX_DEPTH` is refused (no ``RecursionError``);
* a list or mapping longer than :data:`MAX_ITEMS`, or more than :data:`MAX_NODES`
  values in all, is refused;
* tags other than the standard scalar / list / mapping ones are refused;
* duplicate mapping keys are refused;
* the file is a regular file within its kind's size cap, UTF-8 (``_files``).

Errors are :class:`~bpcsp.errors.InputError` naming the file and line.
"""

from __future__ import annotations

import os

import yaml

from ..errors import InputError
from .._files import decode_utf8, read_bytes

__all__ = ["load_yaml", "parse_yaml", "MAX_DEPTH", "MAX_ITEMS", "MAX_NODES"]

MAX_DEPTH = 64
MAX_ITEMS = 10_000
MAX_NODES = 20_000

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_SEQ, _MAP = "tag:yaml.org,2002:seq", "tag:yaml.org,2002:map"
_STR = "tag:yaml.org,2002:str"
#: the standard scalar tags and SafeConstructor's method for each (called directly: the
#: generic construct_object's bookkeeping costs more than the parsing)
_CONSTRUCT = {f"tag:yaml.org,2002:{t}": f"construct_yaml_{t}" for t in
              ("int", "float", "bool", "null", "timestamp", "binary")}
_SCALAR_TAGS = set(_CONSTRUCT) | {_STR}


def _line(mark) -> int | None:
    return None if mark is None else mark.line + 1


def _err(reason: str, source: str, mark) -> InputError:
    line = _line(mark)
    return InputError(f"{reason} (line {line})" if line else reason, source=source)


def parse_yaml(text: str, source: str = "<yaml>"):
    """Parse one YAML document from ``text`` under the limits above."""
    loader = _Loader(text)
    try:
        return _build(loader, source)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        reason = exc.problem or exc.context or "syntax error"
        if "nesting depth" in reason:      # libyaml >= 0.2.5 stops deep nesting itself
            raise _err(f"nested deeper than {MAX_DEPTH} levels", source, mark) from None
        line = _line(mark)
        raise InputError(f"not valid YAML (line {line}): {reason}" if line else
                         f"not valid YAML: {reason}", source=source) from None
    except yaml.YAMLError as exc:
        raise InputError(f"not valid YAML: {str(exc).splitlines()[0]}", source=source) from None
    finally:
        loader.dispose()


def _build(loader, source: str):
    stack: list = []            # [container, pending key or _NOKEY]
    root = _NOROOT = object()
    _NOKEY = object()
    nodes = 0
    docs = 0

    def add(value, mark):
        nonlocal root
        if not stack:
            root = value
            return
        top = stack[-1]
        c = top[0]
        if isinstance(c, list):
            if len(c) >= MAX_ITEMS:
                raise _err(f"a list longer than {MAX_ITEMS} items", source, mark)
            c.append(value)
        elif top[1] is _NOKEY:
            try:
                hash(value)
            except TypeError:
                raise _err("a mapping key must be a scalar", source, mark) from None
            if value in c:
                raise _err(f"duplicate key {value!r:.60}", source, mark)
            top[1] = value
        else:
            if len(c) >= MAX_ITEMS:
                raise _err(f"a mapping with more than {MAX_ITEMS} keys", source, mark)
            c[top[1]] = value
            top[1] = _NOKEY

    while loader.check_event():
        ev = loader.get_event()
        if isinstance(ev, (yaml.StreamStartEvent, yaml.StreamEndEvent,
                           yaml.DocumentEndEvent)):
            continue
        if isinstance(ev, yaml.DocumentStartEvent):
            docs += 1
            if docs > 1:
                raise _err("expected one YAML document, found a second ('---')", source,
                           ev.start_mark)
            continue
        if isinstance(ev, yaml.AliasEvent):
            raise _err("YAML aliases (*name) are not allowed", source, ev.start_mark)
        if getattr(ev, "anchor", None) is not None:
            raise _err("YAML anchors (&name) are not allowed", source, ev.start_mark)
        nodes += 1
        if nodes > MAX_NODES:
            raise _err(f"more than {MAX_NODES} values", source, ev.start_mark)
        if isinstance(ev, yaml.ScalarEvent):
            tag = ev.tag
            if tag is None or tag == "!":
                tag = loader.resolve(yaml.ScalarNode, ev.value, ev.implicit)
            if tag not in _SCALAR_TAGS:
                raise _err(f"YAML tag {tag!r:.60} is not allowed", source, ev.start_mark)
            try:
                if tag == _STR:
                    value = ev.value
                else:
                    node = yaml.ScalarNode(tag, ev.value, ev.start_mark, ev.end_mark,
                                           style=ev.style)
                    value = getattr(loader, _CONSTRUCT[tag])(node)
            except (yaml.YAMLError, ValueError, OverflowError) as exc:
                raise _err(f"bad {tag.rsplit(':', 1)[-1]} value {ev.value!r:.40} "
                                 f"({str(exc).splitlines()[0]:.80})", source, ev.start_mark) from None
            add(value, ev.start_mark)
        elif isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            is_seq = isinstance(ev, yaml.SequenceStartEvent)
            if ev.tag not in (None, "!", _SEQ if is_seq else _MAP):
                raise _err(f"YAML tag {ev.tag!r:.60} is not allowed", source, ev.start_mark)
            if len(stack) >= MAX_DEPTH:
                raise _err(f"nested deeper than {MAX_DEPTH} levels", source, ev.start_mark)
            c = [] if is_seq else {}
            add(c, ev.start_mark)
            stack.append([c, _NOKEY])
        elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            stack.pop()
    return None if root is _NOROOT else root


def load_yaml(path, kind: str = "yaml", *, what: str | None = None) -> dict:
    """Read a YAML mapping from a file of ``kind`` (size cap, see ``_files.LIMITS``)."""
    source = os.fspath(path)
    text = decode_utf8(read_bytes(path, kind, what=what), source)
    data = parse_yaml(text, source)
    if not isinstance(data, dict):
        raise InputError(f"expected a mapping at the top level, got {type(data).__name__}",
                         source=source)
    return data
